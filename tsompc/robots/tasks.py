"""The paper's two tasks for an n-joint robot: the step of §4.1 and the Fourier trajectory of Eq 12.

    ref = robot_step(robot)                  # every joint from robot.q0 to q0 + 1 rad
    ref = robot_fourier(robot)               # Eq 12's profiles scaled to the robot's joint ranges
    scale = fourier_scale(robot)             # the per-joint factor that scaling applied

The Fourier trajectory keeps Eq 12's form (:func:`tsompc.trajectories.fourier`, its one home) and
its five harmonics of 0.5 rad/s: joint ``i`` follows the paper's joint ``1 + (i mod 2)`` (the two
printed profiles alternate along the chain), centred on the robot's start ``q0`` with the paper's
offsets, all of it (amplitudes and offsets) multiplied by a per-joint factor

.. math::

    s_i = \\min\\Bigl(1,\\; F_q \\frac{(q_{max,i} - q_{min,i})/2}{e_i},\\; F_{\\dot q} \\frac{\\dot q_{max,i}}{v_i}\\Bigr)

with ``e_i`` and ``v_i`` the largest excursion ``|q_i - q0_i|`` and rate of the unscaled profile
over a period, :data:`RANGE_FRACTION` ``F_q = 0.25`` of the joint's half range and
:data:`RATE_FRACTION` ``F_qd = 0.5`` of its velocity limit.  A joint without limits (the paper's
arm) keeps the paper's trajectory unchanged (``s_i = 1``): on :func:`~tsompc.robots.two_link` the
robot's trajectory *is* Eq 12 of §4.3.  The robot starts at rest at ``q0``, off the reference, as
the arm of §4.3 starts at rest at zero.

**Tasks a table-mounted arm can run** (robots with ``task="safe"``: the UR5s named ``-erd``/``-cyl`` and
the Panda).  From the UR5's start :data:`~tsompc.robots.UR5_START` the paper's step (+1 rad on every
joint) swings the forearm down past the horizontal and folds the wrist under it: at the target
``wrist_1`` lies 0.04 m and ``tool0`` 0.09 m below the base plane on the three-joint UR5, ``wrist_1``
0.04 m, ``wrist_3`` 0.05 m and ``tool0`` 0.007 m below it on the six-joint one, and ``wrist_3`` passes
0.12 m and 0.07 m below it on the way (:func:`lowest_link`) — a real arm would hit its mount.  :func:`safe_step` keeps the step's *size*, 1 rad per joint (:data:`STEP_SIZE`): the size
of the paper's step of §4.1, large enough that the velocity limits shape the move (a stiff computed-torque
loop tracking the step itself, kp = 2500 and kd = 100 on every joint, drives the UR5's and the Panda's joints
to 2.5-3.3 times their velocity limits; the move within the limits, :func:`tsompc.robots.reference.limited_step`,
reaches 0.97 of them and takes 0.42-0.44 s on the UR5, 0.76 s on the Panda), and
small enough to stay within every joint's range from the start pose (the Panda's joints 2 and 4 have
only 0.98 and 0.72 rad below their ready angles: they can step only up); it chooses each joint's
*direction* so that every link
frame stays :data:`MOUNT_CLEARANCE` (0.05 m) above the mounting plane ``z = 0`` along the whole
joint-space line from the start to the target (which is also the path of the rate-limited reference,
:mod:`tsompc.robots.reference`, whose joints move in phase), within the position limits and free of
self-collision (pinocchio with coal on example-robot-data's collision meshes; the pairs the robot's SRDF
disables, adjacent links, left out): of the ``2^n`` directions, the one with the fewest joints reversed
from the paper's +1 rad, ties broken by the largest clearance.  :func:`safe_fourier` chooses the
direction of each joint's Fourier profile over one period by the same rule, and, since the profiles swing
both ways about the start, the largest factor (in steps of 0.05) of their excursions that keeps the
period above the mount.  :func:`check_task` is
the check, and a test runs it on every task of every robot.
"""

from __future__ import annotations

import functools
import itertools

import numpy as np

from .._validation import finite_array
from ..paper import PAPER_FOURIER
from ..trajectories import Trajectory, fourier
from .model import Robot

__all__ = ["robot_step", "robot_fourier", "fourier_scale", "RANGE_FRACTION", "RATE_FRACTION", "MOUNT_CLEARANCE",
           "STEP_SIZE", "link_heights", "lowest_link", "self_collisions", "check_task", "safe_step",
           "safe_fourier", "step_path", "task_samples", "FOURIER_FACTORS"]

#: Largest excursion of a scaled Fourier joint, as a fraction of its half range.
RANGE_FRACTION = 0.25
#: Largest rate of a scaled Fourier joint, as a fraction of its velocity limit.
RATE_FRACTION = 0.5


def _robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a tsompc.robots.Robot; got {type(robot).__name__}")
    return robot


#: Height in m every link frame keeps above the mounting plane on every task of a ``task="safe"`` robot.
MOUNT_CLEARANCE = 0.05
#: Size of the safe step of every joint in rad (the paper's step, §4.1).
STEP_SIZE = 1.0
#: Points per joint-space line and per Fourier period at which a task is checked.
_PATH_POINTS, _PERIOD_POINTS = 101, 401


def robot_step(robot: Robot, amplitude=None) -> Trajectory:
    """The paper's step for a robot: every joint from its start ``robot.q0`` to ``q0 + amplitude``
    (a number or one per joint, rad) at ``t = 0``, zero rate and acceleration; ``ValueError`` if a
    target lies beyond a joint's position limits.  The default amplitude is the robot's task's: 1 rad
    on every joint (``task="paper"``) or :func:`safe_step` (``task="safe"``)."""
    n = _robot(robot).dof
    if amplitude is None:
        amplitude = safe_step(robot) if robot.task == "safe" else 1.0
    amp = finite_array("amplitude", amplitude)
    amp = np.full(n, float(amp)) if amp.ndim == 0 else amp
    if amp.shape != (n,):
        raise ValueError(f"amplitude must be a number or one per joint, shape ({n},); got {amp.shape}")
    target = robot.q0 + amp
    bad = (target < robot.q_min) | (target > robot.q_max)
    if bad.any():
        raise ValueError(f"amplitude takes joints {np.flatnonzero(bad).tolist()} beyond their position limits")

    def fn(t):
        z = np.zeros(np.shape(t) + (n,))
        return z + target, z.copy(), z.copy()
    return Trajectory(f"step {robot.name}", fn)


def _profiles(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 12's coefficients for joint ``i`` = the paper's joint ``i mod 2``: a, b (n, 5), offsets (n,)."""
    rows = np.arange(n) % 2
    return (np.asarray(PAPER_FOURIER["a"], float)[rows], np.asarray(PAPER_FOURIER["b"], float)[rows],
            np.asarray(PAPER_FOURIER["q0"], float)[rows])


def _extremes(a, b, q0, wf):
    """Largest |q - q_start| (from the offsets' origin) and |qd| of the unscaled profiles over a period."""
    t = np.linspace(0.0, 2 * np.pi / wf, 20001)      # extremes to ~1e-7 relative
    q, qd, _ = fourier(a, b, q0, wf)(t)
    return np.abs(q).max(axis=0), np.abs(qd).max(axis=0)


def fourier_scale(robot: Robot) -> np.ndarray:
    """The per-joint factors ``s_i`` (n,) of the module docstring, in (0, 1]."""
    n = _robot(robot).dof
    a, b, q0 = _profiles(n)
    wf = float(PAPER_FOURIER["wf"])
    excursion, rate = _extremes(a, b, q0, wf)
    half_range = (robot.q_max - robot.q_min) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        by_range = np.where(np.isfinite(half_range), RANGE_FRACTION * half_range / excursion, np.inf)
        by_rate = np.where(np.isfinite(robot.qd_max), RATE_FRACTION * robot.qd_max / rate, np.inf)
    return np.minimum(1.0, np.minimum(by_range, by_rate))


def robot_fourier(robot: Robot, signs=None, factor=None) -> Trajectory:
    """Eq 12 for ``robot``: the paper's profiles, scaled per joint by :func:`fourier_scale`, about ``q0``;
    each joint's excursion from ``q0`` multiplied by ``signs`` (n,) of +-1 and by ``factor`` in (0, 1]
    (defaults: all +1 and 1 for ``task="paper"``, :func:`safe_fourier`'s for ``task="safe"``)."""
    n = _robot(robot).dof
    if signs is None and factor is None and robot.task == "safe":
        signs, factor = safe_fourier(robot)
    signs = _signs(np.ones(n) if signs is None else signs, n)
    factor = 1.0 if factor is None else float(factor)
    if not 0.0 < factor <= 1.0:
        raise ValueError(f"factor must lie in (0, 1]; got {factor}")
    a, b, q0 = _profiles(n)
    s = fourier_scale(robot) * signs * factor
    ref = fourier(a * s[:, None], b * s[:, None], robot.q0 + q0 * s, float(PAPER_FOURIER["wf"]))
    return Trajectory(f"fourier {robot.name}", ref._fn)


def _signs(signs, n) -> np.ndarray:
    sg = finite_array("signs", signs)
    if sg.shape != (n,) or not np.all(np.abs(sg) == 1.0):
        raise ValueError(f"signs must hold +1 or -1 per joint, shape ({n},); got {sg.tolist()}")
    return sg


# ------------------------------------------------------------------------------------------
# checking a task: forward kinematics above the mounting plane, self-collision, position limits
def _pin():
    import pinocchio
    return pinocchio


def link_heights(robot: Robot, q) -> np.ndarray:
    """Height ``z`` (m, in the base frame) of every frame of the robot's model that moves with a joint, at
    every configuration of ``q`` (m, n) -> (m, frames)."""
    pin = _pin()
    Q = np.atleast_2d(robot.check_q("q", q))
    model = robot.model
    data = model.createData()
    moving = [i for i, f in enumerate(model.frames) if f.parentJoint > 0]
    out = np.empty((len(Q), len(moving)))
    for k, qk in enumerate(Q):
        pin.framesForwardKinematics(model, data, np.ascontiguousarray(qk))
        out[k] = [data.oMf[i].translation[2] for i in moving]
    return out


def lowest_link(robot: Robot, q, lowered: bool = False) -> tuple[str, float]:
    """The lowest moving frame over the configurations ``q`` (m, n) and its height in m; with ``lowered``, among
    the frames whose height changes over ``q`` (not those at the base's height, which turn in place)."""
    h = link_heights(robot, q)
    moving = [f.name for f in robot.model.frames if f.parentJoint > 0]
    low = h.min(axis=0)
    k = int(np.argmin(np.where(np.ptp(h, axis=0) > 1e-9, low, np.inf) if lowered else low))
    return moving[k], float(h[:, k].min())


@functools.lru_cache(maxsize=16)
def _collision_setup(urdf: str, locked: tuple):
    """The model and collision model of ``urdf`` with the ``locked`` joints (name, angle) fixed, every pair
    of geometries but those the SRDF disables and those on one body."""
    from .model import _urdf_path, example_robot_data_path

    pin = _pin()
    path, share = _urdf_path(urdf)
    model = pin.buildModelFromUrdf(path)
    geom = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION, package_dirs=[share])
    if locked:
        q = pin.neutral(model)
        for name, angle in locked:
            q[model.idx_qs[model.getJointId(name)]] = angle
        model, geom = pin.buildReducedModel(model, geom, [model.getJointId(n) for n, _ in locked], q)
    geom.addAllCollisionPairs()
    srdf = {"ur_description/urdf/ur5_robot.urdf": "ur_description/srdf/ur5.srdf",
            "panda_description/urdf/panda.urdf": "panda_description/srdf/panda.srdf"}[urdf]
    pin.removeCollisionPairs(model, geom, str(example_robot_data_path(srdf)))
    for k in reversed(range(len(geom.collisionPairs))):
        p = geom.collisionPairs[k]
        a, b = geom.geometryObjects[p.first], geom.geometryObjects[p.second]
        if a.parentJoint == b.parentJoint or a.parentJoint == 0 and b.parentJoint == 1 \
                or b.parentJoint == 0 and a.parentJoint == 1:
            geom.removeCollisionPair(p)             # one rigid body, or the base and the first link on it
    return model, geom


def self_collisions(robot: Robot, q) -> list[tuple[int, str, str]]:
    """Colliding pairs of links ``(k, link, link)`` at the configurations ``q`` (m, n) of a robot built from an
    example-robot-data file (empty for the two-link arm, which has no geometry)."""
    if not robot.urdf:
        return []
    pin = _pin()
    model, geom = _collision_setup(robot.urdf, tuple(sorted(robot.locked.items())))
    data, gdata = model.createData(), geom.createData()
    out = []
    for k, qk in enumerate(np.atleast_2d(robot.check_q("q", q))):
        if pin.computeCollisions(model, data, geom, gdata, np.ascontiguousarray(qk), False):
            for i, p in enumerate(geom.collisionPairs):
                if gdata.collisionResults[i].isCollision():
                    out.append((k, geom.geometryObjects[p.first].name, geom.geometryObjects[p.second].name))
    return out


def step_path(robot: Robot, amplitude, points: int = _PATH_POINTS) -> np.ndarray:
    """The joint-space line of a step from ``robot.q0`` to ``q0 + amplitude`` at ``points`` points, (points, n)."""
    s = np.linspace(0.0, 1.0, points)[:, None]
    return robot.q0 + s * np.asarray(amplitude, dtype=float)


def task_samples(robot: Robot) -> dict:
    """The configurations of every task of ``robot``: ``{"step": the step's line (start to target),
    "fourier": one period of its Fourier trajectory}``, each (m, n)."""
    from ..paper import PAPER_FOURIER

    target = robot_step(robot)(np.zeros(1))[0][0]
    period = 2 * np.pi / float(PAPER_FOURIER["wf"])
    return {"step": step_path(robot, target - robot.q0),
            "fourier": robot_fourier(robot)(np.linspace(0.0, period, _PERIOD_POINTS))[0]}


def check_task(robot: Robot, q, clearance: float = MOUNT_CLEARANCE) -> dict:
    """Whether the configurations ``q`` (m, n) are a task the robot can run: ``lowest`` (frame, height in m),
    ``above`` (every moving frame at least ``clearance`` m above the mounting plane; always True for the
    paper's planar arm, which has no mount below it), ``within`` (the position limits), ``collisions``
    (colliding link pairs) and ``ok`` (all three)."""
    q = np.atleast_2d(robot.check_q("q", q))
    within = bool(np.all((q >= robot.q_min) & (q <= robot.q_max)))
    if robot.name.startswith("two-link"):
        lowest, above = ("", np.nan), True
    else:
        lowest = lowest_link(robot, q)
        above = lowest[1] >= clearance
    hits = self_collisions(robot, q) if above and within else []
    return {"lowest": lowest, "above": bool(above), "within": within, "collisions": hits,
            "ok": bool(above and within and not hits)}


def _patterns(n):
    """Every sign pattern of n joints, the fewest -1 first (then in lexicographic order of their positions)."""
    rows = np.array(list(itertools.product((1.0, -1.0), repeat=n)))
    order = np.lexsort((np.arange(len(rows)), (rows < 0).sum(axis=1)))
    return rows[order]


@functools.lru_cache(maxsize=32)
def _safe_step(name: str, payload: float) -> tuple:
    from .model import robot_by_name

    robot = robot_by_name(name, payload)
    best, best_h = None, -np.inf
    for count in range(robot.dof + 1):
        for sg in (p for p in _patterns(robot.dof) if int((p < 0).sum()) == count):
            amp = STEP_SIZE * sg
            res = check_task(robot, step_path(robot, amp))
            if res["ok"] and res["lowest"][1] > best_h:
                best, best_h = amp, res["lowest"][1]
        if best is not None:
            return tuple(best.tolist())
    raise ValueError(f"no step of {STEP_SIZE} rad per joint of {name} keeps every link {MOUNT_CLEARANCE} m "
                     "above the mount within the position limits and free of self-collision")


def _kinematic_name(robot: Robot) -> str:
    """The name of a robot with the same kinematics and geometry (the tasks depend on nothing else): the
    ``-cyl`` UR5s have the ``-erd`` ones'."""
    return robot.name.replace("-cyl", "-erd")


def safe_step(robot: Robot) -> np.ndarray:
    """The amplitudes (n,) of the step of a table-mounted arm (the module docstring): +-:data:`STEP_SIZE` per
    joint, the fewest joints reversed from the paper's +1 rad for which the line from ``q0`` keeps every link
    frame :data:`MOUNT_CLEARANCE` above the mount, within the limits and free of self-collision (ties: the
    largest clearance); ``ValueError`` if none does."""
    _robot(robot)
    return np.array(_safe_step(_kinematic_name(robot), 0.0))


#: The factors of the Fourier excursions :func:`safe_fourier` tries, largest first.
FOURIER_FACTORS = tuple(round(1.0 - 0.05 * k, 2) for k in range(20))


@functools.lru_cache(maxsize=32)
def _safe_fourier(name: str, payload: float) -> tuple:
    from ..paper import PAPER_FOURIER
    from .model import robot_by_name

    robot = robot_by_name(name, payload)
    period = 2 * np.pi / float(PAPER_FOURIER["wf"])
    t, coarse = np.linspace(0.0, period, _PERIOD_POINTS), np.linspace(0.0, period, _PATH_POINTS)
    patterns = _patterns(robot.dof)
    for factor in FOURIER_FACTORS:
        for sg in patterns:
            ref = robot_fourier(robot, sg, factor)
            if lowest_link(robot, ref(coarse)[0])[1] >= MOUNT_CLEARANCE and check_task(robot, ref(t)[0])["ok"]:
                return tuple(sg.tolist()), factor
    raise ValueError(f"no direction and size of the Fourier profiles of {name} keeps every link {MOUNT_CLEARANCE} m "
                     "above the mount within the position limits and free of self-collision")


def safe_fourier(robot: Robot) -> tuple[np.ndarray, float]:
    """The signs (n,) and the factor of the Fourier profiles of a table-mounted arm: the largest factor of
    :data:`FOURIER_FACTORS` (the excursions of :func:`fourier_scale` times it) for which some direction keeps
    one period :data:`MOUNT_CLEARANCE` above the mount, within the limits and free of self-collision, the
    direction with the fewest joints reversed first; ``ValueError`` if none does."""
    _robot(robot)
    signs, factor = _safe_fourier(_kinematic_name(robot), 0.0)
    return np.array(signs), factor
