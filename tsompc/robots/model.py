"""Robots for n-joint control: a :class:`Robot` wraps a pinocchio model with its limits.

    robot = two_link()                       # the paper's arm (Eq 11), horizontal plane: no gravity
    robot = two_link(vertical=True)          # the same arm in a vertical plane (gravity on)
    robot = ur5(3)                           # UR5, first three joints, wrist locked at the start pose
    robot = ur5(6, payload=2.0)              # full UR5 with 2 kg at its tool frame
    M = mass_matrix(robot, q); C = coriolis_matrix(robot, q, qd); g = gravity_vector(robot, q)
    qdd = forward_dynamics(robot, q, qd, tau)

The paper's arm is built in code as a pinocchio model: two revolute joints about z, massless
links carrying point masses ``m1`` at ``(l1, 0, 0)`` of the first joint frame and ``m2`` at
``(l2, 0, 0)`` of the second, the model Eq 11 writes down; its D and C equal those of
:mod:`tsompc.arm` (still the paper's home of Eq 11) to rounding.  In the vertical plane the
gravity vector is ``(0, -9.81, 0)``, in the plane of motion.

The UR5 comes from ``example-robot-data`` (``ur_description/urdf/ur5_robot.urdf`` under its
cmeel prefix), loaded mesh-free with ``pinocchio.buildModelFromUrdf``; its URDF carries the
effort limits 150/150/150/28/28/28 N m, velocity limits 3.15/3.15/3.15/3.2/3.2/3.2 rad/s and
position limits +-2 pi (elbow +-pi).  The three-joint UR5 is ``pinocchio.buildReducedModel``
with the wrist joints locked at the nominal start (the wrist links become part of the
forearm).  A payload is a point mass added to the body that carries the tool frame, at the
tool frame's origin (``tool0`` for the UR5, the tip for the two-link arm).

These functions call pinocchio (about 10 us a call); the compiled fast path used inside the
controllers and the plant is :mod:`tsompc.robots.fast`, checked against these to 1e-10.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from .._validation import finite_array, flag, nonnegative_scalar, scalar_in
from ..arm import LENGTH_RANGE, MASS_RANGE
from ..names import ROBOT_NAMES

__all__ = ["Robot", "two_link", "ur5", "robot_by_name", "ROBOTS", "mass_matrix", "coriolis_matrix",
           "gravity_vector", "forward_dynamics", "example_robot_data_path", "UR5_START", "GRAVITY"]

#: Standard gravity in m/s^2.
GRAVITY = 9.81
#: Nominal start of the UR5 (rad): shoulder lifted to the vertical, the forearm level, the wrist
#: pointing down; every joint can step +1 rad from here within its position limits.
UR5_START = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])
#: Rated payload of the UR5 in kg (Universal Robots' data sheet).
UR5_RATED_PAYLOAD = 5.0

#: Allowed payloads in kg: 0 to 100 kg, the top of the arm's point masses (:data:`tsompc.arm.MASS_RANGE`,
#: inside which D(q) is inverted accurately) and 20 times the UR5's rated 5 kg; beyond it no joint's
#: torque limit holds the arm and the inertia's condition number leaves the model's accuracy.
PAYLOAD_RANGE = (0.0, 100.0)


def _payload(value) -> float:
    nonnegative_scalar("payload", value)
    return scalar_in("payload", value, *PAYLOAD_RANGE, "kg")
#: Names accepted by :func:`robot_by_name`.
ROBOTS = ROBOT_NAMES


def _pin():
    import pinocchio
    return pinocchio


def example_robot_data_path(relative: str) -> Path:
    """Path of a file of ``example-robot-data`` under its cmeel prefix, e.g.
    ``"ur_description/urdf/ur5_robot.urdf"``; ``FileNotFoundError`` if it is not installed."""
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data==6.0.0)") \
            from None
    tail = "share/example-robot-data/robots/" + relative
    for f in files:
        if str(f).endswith(tail):
            return Path(f.locate())
    raise FileNotFoundError(f"example-robot-data has no file robots/{relative}")


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial manipulator of revolute joints: a pinocchio model, its limits and a start pose.

    Build one with :func:`two_link` or :func:`ur5` (or :func:`robot_by_name`).

    Attributes
    ----------
    name : str
    model : pinocchio.Model
        With gravity set (``model.gravity``) when ``gravity`` is True and zero otherwise, and the
        payload already added.
    q_min, q_max : ndarray, shape (dof,)
        Joint position limits in rad (``-inf``/``inf`` where the model states none).
    qd_max : ndarray, shape (dof,)
        Joint velocity limits in rad/s (``inf`` where none).
    u_max : ndarray, shape (dof,)
        Joint effort limits in N m: the torque bound of every controller on this robot.
    q0 : ndarray, shape (dof,)
        Nominal start configuration.
    gravity : bool
    payload : float
        Point mass in kg added at ``tool_frame``.
    tool_frame : str
        Name of the model frame of the end effector.
    rated_payload : float
        The payload the robot is rated for, in kg (the top of a payload scan).
    """

    name: str
    model: object = field(repr=False)
    q_min: np.ndarray = field(repr=False)
    q_max: np.ndarray = field(repr=False)
    qd_max: np.ndarray = field(repr=False)
    u_max: np.ndarray = field(repr=False)
    q0: np.ndarray = field(repr=False)
    gravity: bool = False
    payload: float = 0.0
    tool_frame: str = "tool"
    rated_payload: float = 0.0

    @property
    def dof(self) -> int:
        """Number of joints ``n`` (the state is ``[q, qd]``, 2n)."""
        return int(self.model.nv)

    @property
    def x0(self) -> np.ndarray:
        """The start state ``[q0, 0]`` (2 dof,)."""
        return np.concatenate([self.q0, np.zeros(self.dof)])

    @cached_property
    def dyn(self) -> np.ndarray:
        """Kinematic and inertial parameters of the chain for :mod:`tsompc.robots.fast`, (dof, 28)."""
        from .fast import chain_parameters
        return chain_parameters(self.model)

    @cached_property
    def grav(self) -> np.ndarray:
        """Linear gravity vector of the model in m/s^2, (3,)."""
        return np.array(self.model.gravity.linear, dtype=float)

    def with_payload(self, payload: float) -> "Robot":
        """The same robot with ``payload`` kg at its tool frame instead of its current payload.

        Raises ``ValueError`` if ``payload`` is not a finite number in :data:`PAYLOAD_RANGE` (kg).
        """
        payload = _payload(payload)
        model = _pin().Model(self.model)
        _add_point_mass(model, self.tool_frame, payload - self.payload)
        return Robot(self.name, model, self.q_min, self.q_max, self.qd_max, self.u_max, self.q0, self.gravity,
                     payload, self.tool_frame, self.rated_payload)

    def check_q(self, name: str, q) -> np.ndarray:
        """``q`` as a finite float array of shape (..., dof), or ``ValueError`` naming ``name``."""
        return finite_array(name, q, (self.dof,))

    def __repr__(self) -> str:
        return (f"Robot({self.name!r}, dof={self.dof}, gravity={self.gravity}, payload={self.payload:g} kg, "
                f"u_max={self.u_max.tolist()})")


def _add_point_mass(model, frame: str, mass: float) -> None:
    if mass == 0.0:
        return
    pin = _pin()
    fid = model.getFrameId(frame)
    if fid >= len(model.frames):
        raise ValueError(f"the model has no frame {frame!r}")
    f = model.frames[fid]
    lever = np.array(f.placement.translation, dtype=float)
    model.inertias[f.parentJoint] = model.inertias[f.parentJoint] + pin.Inertia(mass, lever, np.zeros((3, 3)))


def _limits(model):
    n = model.nv
    lo = np.array(model.lowerPositionLimit, dtype=float)[:n]
    hi = np.array(model.upperPositionLimit, dtype=float)[:n]
    vmax = np.array(model.velocityLimit, dtype=float)[:n]
    umax = np.array(model.effortLimit, dtype=float)[:n]
    return lo, hi, vmax, umax


def _set_gravity(model, gravity: bool, vector) -> None:
    pin = _pin()
    g = np.asarray(vector, dtype=float) if gravity else np.zeros(3)
    model.gravity = pin.Motion(g, np.zeros(3))


def two_link(vertical: bool = False, payload: float = 0.0, *, l1: float = 0.8, l2: float = 0.4, m1: float = 0.1,
             m2: float = 0.1, u_max: float = 500.0) -> Robot:
    """The paper's two-link arm (§2.1, Eq 11) as a pinocchio model built in code.

    Parameters
    ----------
    vertical : bool, optional
        False (default): the horizontal plane of the paper, no gravity.  True: the arm in a
        vertical plane, gravity ``(0, -9.81, 0)`` m/s^2 in the plane of motion (``q = 0``
        points the arm horizontally, ``q1 = -pi/2`` hangs it down).
    payload : float, optional
        Point mass in kg at the tip (added to ``m2``), default 0, in :data:`PAYLOAD_RANGE` ``[0, 100]`` kg.
    l1, l2, m1, m2 : float, optional
        Link lengths (m) and point masses (kg) of :class:`tsompc.arm.TwoLinkArm` (defaults 0.8,
        0.4, 0.1, 0.1), in the same ranges.
    u_max : float, optional
        Torque bound of both joints in N m (default 500, §4.1).

    The paper states no position or velocity limits: they are infinite here.  The start
    pose is ``q = 0`` in both planes (in the vertical plane the horizontal arm, where gravity
    loads the shoulder most).  The rated payload is ``m2`` (doubling the tip mass).
    """
    vertical = flag("vertical", vertical)
    payload = _payload(payload)
    lengths = [scalar_in(n, v, *LENGTH_RANGE, "m") for n, v in (("l1", l1), ("l2", l2))]
    masses = [scalar_in(n, v, *MASS_RANGE, "kg") for n, v in (("m1", m1), ("m2", m2))]
    u_max = scalar_in("u_max", u_max, 0.0, 1e9, "N m", low_open=True)
    pin = _pin()
    model = pin.Model()
    model.name = "two-link"
    parent = 0
    offset = np.zeros(3)
    for i, (length, mass) in enumerate(zip(lengths, masses), start=1):
        jid = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), offset), f"joint{i}",
                             np.array([u_max]), np.array([np.inf]), np.array([-np.inf]), np.array([np.inf]))
        model.appendBodyToJoint(jid, pin.Inertia(mass, np.array([length, 0.0, 0.0]), np.zeros((3, 3))),
                                pin.SE3.Identity())
        parent, offset = jid, np.array([length, 0.0, 0.0])
    model.addFrame(pin.Frame("tool", parent, pin.SE3(np.eye(3), offset), pin.FrameType.OP_FRAME))
    _set_gravity(model, vertical, (0.0, -GRAVITY, 0.0))
    payload = _payload(payload)
    _add_point_mass(model, "tool", payload)
    lo, hi, vmax, umax = _limits(model)
    name = "two-link-vertical" if vertical else "two-link"
    return Robot(name, model, lo, hi, vmax, umax, np.zeros(2), bool(vertical), payload, "tool", masses[1])


def ur5(joints: int = 6, payload: float = 0.0, gravity: bool = True) -> Robot:
    """The UR5 of ``example-robot-data`` (``ur5_robot.urdf``), all six joints or the first three.

    Parameters
    ----------
    joints : {3, 6}, optional
        6 (default): the full arm.  3: shoulder pan, shoulder lift and elbow, with the wrist
        joints locked at :data:`UR5_START` (``pinocchio.buildReducedModel``).
    payload : float, optional
        Point mass in kg at the ``tool0`` frame (default 0; rated 5 kg), in :data:`PAYLOAD_RANGE` ``[0, 100]`` kg.
    gravity : bool, optional
        Gravity ``(0, 0, -9.81)`` on (default) or off.
    """
    if isinstance(joints, (bool, np.bool_)) or not isinstance(joints, (int, np.integer)) or joints not in (3, 6):
        raise ValueError(f"joints must be 3 or 6 (an integer); got {joints!r}")
    joints = int(joints)
    payload = _payload(payload)
    gravity = flag("gravity", gravity)
    pin = _pin()
    model = pin.buildModelFromUrdf(str(example_robot_data_path("ur_description/urdf/ur5_robot.urdf")))
    if joints == 3:
        locked = [model.getJointId(n) for n in ("wrist_1_joint", "wrist_2_joint", "wrist_3_joint")]
        model = pin.buildReducedModel(model, locked, UR5_START.copy())
    model.name = f"ur5-{joints}"
    _set_gravity(model, gravity, (0.0, 0.0, -GRAVITY))
    _add_point_mass(model, "tool0", payload)
    lo, hi, vmax, umax = _limits(model)
    return Robot(f"ur5-{joints}", model, lo, hi, vmax, umax, UR5_START[:joints].copy(), bool(gravity), payload,
                 "tool0", UR5_RATED_PAYLOAD)


def robot_by_name(name: str, payload: float = 0.0) -> Robot:
    """One of :data:`ROBOTS`: ``"two-link"``, ``"two-link-vertical"``, ``"ur5-3"``, ``"ur5-6"``."""
    if name == "two-link":
        return two_link(False, payload)
    if name == "two-link-vertical":
        return two_link(True, payload)
    if name in ("ur5-3", "ur5-6"):
        return ur5(int(name[-1]), payload)
    raise ValueError(f"name must be one of {ROBOTS}; got {name!r}")


# --------------------------------------------------------------------------------------
# Dynamics through pinocchio (the reference of the fast path)
def _check_robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a tsompc.robots.Robot; got {type(robot).__name__}")
    return robot


def _each(robot, arrays, fn, out_tail):
    lead = np.broadcast_shapes(*(a.shape[:-1] for a in arrays))
    arrays = [np.broadcast_to(a, lead + a.shape[-1:]).reshape(-1, a.shape[-1]) for a in arrays]
    data = robot.model.createData()
    out = np.empty((arrays[0].shape[0],) + out_tail)
    for i in range(out.shape[0]):
        out[i] = fn(robot.model, data, *(np.ascontiguousarray(a[i]) for a in arrays))
    return out.reshape(lead + out_tail)


def mass_matrix(robot: Robot, q) -> np.ndarray:
    """Joint-space inertia matrix ``M(q)`` (``pinocchio.crba``, symmetrised), shape (..., n, n)."""
    robot = _check_robot(robot)
    pin, n = _pin(), robot.dof

    def fn(model, data, qi):
        M = pin.crba(model, data, qi)
        return np.triu(M) + np.triu(M, 1).T
    return _each(robot, [robot.check_q("q", q)], fn, (n, n))


def coriolis_matrix(robot: Robot, q, qd) -> np.ndarray:
    """Coriolis matrix ``C(q, qd)`` with ``Mdot - 2C`` skew (``pinocchio.computeCoriolisMatrix``), (..., n, n)."""
    robot = _check_robot(robot)
    pin, n = _pin(), robot.dof
    return _each(robot, [robot.check_q("q", q), robot.check_q("qd", qd)],
                 lambda model, data, qi, vi: pin.computeCoriolisMatrix(model, data, qi, vi), (n, n))


def gravity_vector(robot: Robot, q) -> np.ndarray:
    """Generalized gravity ``g(q)`` (``pinocchio.computeGeneralizedGravity``), (..., n); zero without gravity."""
    robot = _check_robot(robot)
    pin, n = _pin(), robot.dof
    return _each(robot, [robot.check_q("q", q)],
                 lambda model, data, qi: pin.computeGeneralizedGravity(model, data, qi), (n,))


def forward_dynamics(robot: Robot, q, qd, tau) -> np.ndarray:
    """Joint accelerations ``M^-1 (tau - C qd - g)`` (``pinocchio.aba``), (..., n)."""
    robot = _check_robot(robot)
    pin, n = _pin(), robot.dof
    return _each(robot, [robot.check_q("q", q), robot.check_q("qd", qd), robot.check_q("tau", tau)],
                 lambda model, data, qi, vi, ti: pin.aba(model, data, qi, vi, ti), (n,))
