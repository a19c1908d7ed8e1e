"""The LPV-MPC of §2.2 (Eq 4-6), written as a CVXPY problem: the reference definition.

    Q, R = paper_weights(Q1=0.101, Q2=50.0, R1=0.0, R2=0.0, reading="as-printed")
    mpc = CvxpyMPC(Q, R)                     # Hp = 10, Ts = 0.01 s, |u| <= 500 N m
    u = mpc.control(x, r)                    # x (P, 4) measured states, r (Hp + 1, 4) reference
    resp = simulate(mpc, Plant(), step())    # the closed loop of tsompc.closed_loop

At sample ``k`` the prediction model is the LPV model of Eq 2 frozen at the measured
state ``x(k)`` and discretised by Eq 3 (:func:`tsompc.lpv.lpv_matrices`,
:func:`tsompc.lpv.discretize`), and the controller solves Eq 6,

.. math::

    \\min_{u_0..u_{H_p-1}} \\sum_{i=1}^{H_p} (x_i - r_i)^\\top Q (x_i - r_i)
        + \\sum_{i=0}^{H_p-1} u_i^\\top R u_i
    \\quad\\text{s.t.}\\quad x_0 = x(k),\\; x_{i+1} = A_d x_i + B_d u_i,\\;
    -u_{max} \\le u_i \\le u_{max},

with ``r_i = r[i]`` the reference state (angles *and* rates) ``i`` samples ahead, and
applies the first move ``u_0``.  ``Q = diag(q_angle, q_angle, q_velocity, q_velocity)``
and ``R = diag(R1, R2)`` are given by their diagonals, one design or one per agent of
a population (:func:`paper_weights` maps the paper's ``Q1, Q2, R1, R2``).

:class:`CvxpyMPC` is the readable definition; :class:`tsompc.condensed.CondensedMPC`
solves the same problem several hundred times faster, and the tests prove they agree.

Solver: Clarabel (an interior-point method).  OSQP refuses CVXPY's parameter updates when
the sparsity of ``A_d`` changes between samples (``A_d`` has exact zeros at rest only) and
stops at its iteration cap for badly scaled weights; Clarabel has neither problem and
reaches the tight tolerances set in :data:`CLARABEL_OPTIONS` (1e-12), so that its first
moves agree with the exact active-set solution of the fast engine to about 1e-10
relative (largest seen over 3600 random problems: 4e-10).

CVXPY is imported when the first :class:`CvxpyMPC` is built, so the fast engine can
share this module's definitions without paying for CVXPY's import.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ._validation import bounded_positive, finite_array, kernel_rows, positive_int, sample_time
from .arm import TORQUE_LIMIT, TwoLinkArm
from .lpv import DISCRETIZATIONS, discretize, lpv_matrices

__all__ = ["paper_weights", "WEIGHT_READINGS", "MPCSolverError", "MPCNumericalError", "CvxpyMPC", "mpc_design",
           "MAX_HORIZON", "MAX_WEIGHT"]

#: Longest prediction horizon ``Hp`` (samples): the condensed engine holds ``Gamma``
#: (4 Hp x 2 Hp) and ``H`` (2 Hp x 2 Hp), 96 MB at the limit; the paper's is 10.
MAX_HORIZON = 1000
#: Largest entry of the weight diagonals ``Q`` and ``R``.  Only the ratios of the weights shape
#: the optimal move, so the bound costs nothing, and it keeps the QP data (weights times
#: ``|Gamma|^2``) from overflowing.
MAX_WEIGHT = 1e12

#: Readings accepted by :func:`paper_weights`.
WEIGHT_READINGS = ("as-printed", "swapped")

#: Clarabel settings of the reference: tolerances far below the defaults (1e-8), so that
#: the reference is accurate enough to check the fast engine at 1e-6 relative, and no
#: equilibration: with it, about one problem in a thousand ended in "InsufficientProgress"
#: when CVXPY reused the solver for new parameter values (its ``update`` path); without it,
#: none of 3600 test problems failed and solves are faster.
CLARABEL_OPTIONS = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12,
                    "tol_ktratio": 1e-10, "max_iter": 200, "equilibrate_enable": False}


class MPCSolverError(RuntimeError):
    """An MPC problem was not solved to optimality (solver status, iteration cap, or a
    Hessian that is not positive definite); no move is returned."""


class MPCNumericalError(MPCSolverError):
    """The solver gave up on an MPC problem for numerical reasons (a Hessian that overflows the
    working precision) and reported a status such as ``"infeasible"`` that the problem, always
    feasible, cannot have; the message names the weights and the size of the QP data."""


def paper_weights(Q1, Q2, R1, R2, *, reading: str) -> tuple[np.ndarray, np.ndarray]:
    """Diagonals of Q and R from the paper's four tuning parameters (§4.1).

    §4.1 sets ``Q = diag(Q1 I2, Q2 I2)`` and ``R = diag(R1, R2)``.  With ``x = [q, qd]``
    that makes ``Q1`` the angle weight (``reading="as-printed"``).  §5 concludes that a
    larger angle weight and a smaller speed weight are better while Table 1's optimum is
    ``Q1 = 0.101, Q2 = 50``, which fits only if ``Q1`` weights the speeds
    (``reading="swapped"``).  The reading is a required argument: the reproduction
    decides it, not this function.

    Parameters
    ----------
    Q1, Q2, R1, R2 : float or array_like, shape (P,)
        The paper's weights, one design or one per agent (broadcast together).
    reading : {"as-printed", "swapped"}
        Which diagonal block of Q the parameter ``Q1`` weights (see above).

    Returns
    -------
    Q : ndarray, shape (4,) or (P, 4)
        ``[q_angle, q_angle, q_velocity, q_velocity]``.
    R : ndarray, shape (2,) or (P, 2)
        ``[R1, R2]``.

    Raises
    ------
    ValueError
        If ``reading`` is unknown or a weight is negative or not finite.

    Examples
    --------
    >>> Q, R = paper_weights(0.101, 50.0, 0.0, 0.0, reading="swapped")
    >>> Q.tolist(), R.tolist()
    ([50.0, 50.0, 0.101, 0.101], [0.0, 0.0])
    """
    if reading not in WEIGHT_READINGS:
        raise ValueError(f"reading must be one of {WEIGHT_READINGS}; got {reading!r}")
    arrays = [finite_array(n, v) for n, v in (("Q1", Q1), ("Q2", Q2), ("R1", R1), ("R2", R2))]
    try:
        vals = np.broadcast_arrays(*arrays)
    except ValueError:
        raise ValueError("Q1, Q2, R1, R2 must be numbers or arrays of one value per agent of one length; got shapes "
                         + ", ".join(f"{n} {a.shape}" for n, a in zip(("Q1", "Q2", "R1", "R2"), arrays))) from None
    for name, v in zip(("Q1", "Q2", "R1", "R2"), vals):
        if v.ndim > 1:
            raise ValueError(f"{name} must be a number or a 1-D array of one value per agent; got shape {v.shape}")
        if np.any(v < 0):
            raise ValueError(f"{name} must be >= 0; got {v.tolist()!r}")
    q1, q2, r1, r2 = vals
    angle, speed = (q1, q2) if reading == "as-printed" else (q2, q1)
    Q = np.stack([angle, angle, speed, speed], axis=-1)
    R = np.stack([r1, r2], axis=-1)
    return Q, R


def mpc_design(Q, R, arm, horizon: int, Ts: float, u_max: float, discretization: str):
    """Validate one controller design (shared by both engines); see :class:`CvxpyMPC`.

    Returns ``(Q (P, 4), R (P, 2), arms (list of P or 1 TwoLinkArm), horizon, Ts, u_max,
    discretization, P)``.  The state weights must be in ``(0, MAX_WEIGHT]`` (> 0 so that the
    condensed Hessian is positive definite even with ``R = 0``), the input weights in
    ``[0, MAX_WEIGHT]`` (:data:`MAX_WEIGHT` = 1e12), ``horizon`` an integer in
    ``[1, MAX_HORIZON]`` (1000), ``Ts`` in ``[1e-6, 10]`` s
    (:data:`tsompc._validation.TS_RANGE`) and ``u_max`` in ``(0, TORQUE_LIMIT]``
    (:data:`tsompc.arm.TORQUE_LIMIT` = 1e9 N m).  Raises ``ValueError`` naming the argument
    and its range otherwise.
    """
    Q = finite_array("Q", Q, (4,))
    R = finite_array("R", R, (2,))
    for name, w in (("Q", Q), ("R", R)):
        if w.ndim > 2:
            raise ValueError(f"{name} must have shape ({w.shape[-1]},) or (P, {w.shape[-1]}); got {w.shape}")
    if np.any(Q <= 0):
        raise ValueError(f"Q (the diagonal of the state weight) must be > 0 in every entry; got {Q.tolist()!r}")
    if np.any(R < 0):
        raise ValueError(f"R (the diagonal of the input weight) must be >= 0 in every entry; got {R.tolist()!r}")
    for name, w in (("Q", Q), ("R", R)):
        if np.any(w > MAX_WEIGHT):
            raise ValueError(f"{name} must be at most MAX_WEIGHT = {MAX_WEIGHT:g} in every entry (only the ratios "
                             f"of the weights matter); got {w.tolist()!r}")
    arms = [arm] if isinstance(arm, TwoLinkArm) else list(arm) if isinstance(arm, Sequence) else None
    if not arms or not all(isinstance(a, TwoLinkArm) for a in arms):
        raise ValueError("arm must be a TwoLinkArm or a non-empty sequence of TwoLinkArm")
    sizes = {n for n in (Q.shape[0] if Q.ndim == 2 else 1, R.shape[0] if R.ndim == 2 else 1,
                         len(arms)) if n != 1}
    if len(sizes) > 1:
        raise ValueError(f"Q, R and arm disagree on the number of agents: {sorted(sizes)}")
    P = sizes.pop() if sizes else 1
    Q = kernel_rows(Q.reshape(-1, 4), (P, 4))
    R = kernel_rows(R.reshape(-1, 2), (P, 2))
    horizon = positive_int("horizon", horizon)
    if horizon > MAX_HORIZON:
        raise ValueError(f"horizon must be an integer in [1, {MAX_HORIZON}] (MAX_HORIZON); got {horizon}")
    Ts = sample_time(Ts)
    u_max = bounded_positive("u_max", u_max, TORQUE_LIMIT, "N m")
    if discretization not in DISCRETIZATIONS:
        raise ValueError(f"discretization must be one of {DISCRETIZATIONS}; got {discretization!r}")
    return Q, R, arms, horizon, Ts, u_max, discretization, P


def check_window(x, r, n_agents: int, horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate the measured states ``x`` (P, 4) and the reference window ``r`` (Hp + 1, 4)."""
    x = as_states(x, n_agents)
    r = finite_array("r", r, (4,))
    if r.shape != (horizon + 1, 4):
        raise ValueError(f"r has the wrong shape; expected ({horizon + 1}, 4) (the reference from k to "
                         f"k + horizon), got {r.shape}")
    return x, np.ascontiguousarray(r)


def as_states(x, n_agents: int) -> np.ndarray:
    """``x`` as a finite (n_agents, 4) array (a (4,) state is accepted for one agent)."""
    x = finite_array("x", x, (4,))
    if x.ndim == 1:
        x = x[None, :]
    if x.shape != (n_agents, 4):
        raise ValueError(f"x has the wrong shape; expected ({n_agents}, 4), got {x.shape}")
    return np.ascontiguousarray(x)


#: CVXPY statuses that Eq 6 (always feasible, bounded below) cannot have: numerical breakdowns.
_IMPOSSIBLE = ("infeasible", "infeasible_inaccurate", "unbounded", "unbounded_inaccurate")


class CvxpyMPC:
    """LPV-MPC of Eq 4-6 as one parameterised (DPP) CVXPY problem, solved by Clarabel.

    Parameters
    ----------
    Q : array_like, shape (4,) or (P, 4)
        Diagonal of the state weight, ``[q_angle, q_angle, q_velocity, q_velocity]``
        (see :func:`paper_weights`); every entry in ``(0, MAX_WEIGHT]`` (1e12).
    R : array_like, shape (2,) or (P, 2)
        Diagonal of the input weight; entries in ``[0, MAX_WEIGHT]`` (``R = 0`` is allowed).
    arm : TwoLinkArm or sequence of TwoLinkArm, optional
        The controller's *model* of the arm (default the nominal arm); it may differ
        from the plant's (§4.4).  One for all agents or one per agent.
    horizon : int, optional
        Prediction and control horizon ``Hp`` (default 10, §4.1); in ``[1, MAX_HORIZON]`` (1000).
    Ts : float, optional
        Sampling period in s (default 0.01), in ``[1e-6, 10]``.
    u_max : float, optional
        Torque bound, ``-u_max <= u <= u_max`` (default 500 N m), in ``(0, 1e9]``.
    discretization : {"zoh", "paper", "paper-pinv-Ad", "euler"}, optional
        Method of :func:`tsompc.lpv.discretize` for Eq 3 (default ``"zoh"``).
    solver_options : dict, optional
        Clarabel settings overriding :data:`CLARABEL_OPTIONS`.

    Attributes
    ----------
    n_agents : int
        Number of designs ``P`` (closed loops driven).
    preview : int
        ``horizon``: the closed loop passes ``r`` of shape (horizon + 1, 4).
    problem : cvxpy.Problem
        The problem, compiled once on the first solve; its Parameters are ``Ad``, ``Bd``,
        ``x0``, ``r`` (the reference ``r[1..Hp]`` as columns), ``sqrt_Q`` and ``sqrt_R``
        (square roots of the weight diagonals, so that the cost is DPP).

    Notes
    -----
    The agents of a population are solved one problem at a time on the same compiled
    problem.  Every solve is checked: a status other than ``"optimal"`` raises
    :class:`MPCSolverError`.  Eq 6 is always feasible (``U = 0`` meets every constraint), so
    a status ``"infeasible"`` (or ``"unbounded"``) is a numerical breakdown, typically a
    frozen model that grows by many orders of magnitude over the horizon (a loop already
    running away) so that the condensed Hessian overflows what the solver resolves; it
    raises :class:`MPCNumericalError`, naming the weights and the size of that Hessian.
    """

    def __init__(self, Q, R, arm: TwoLinkArm | Sequence[TwoLinkArm] = TwoLinkArm(), horizon: int = 10,
                 Ts: float = 0.01, u_max: float = 500.0, discretization: str = "zoh",
                 solver_options: dict | None = None):
        (self.Q, self.R, self.arms, self.horizon, self.Ts, self.u_max, self.discretization,
         self.n_agents) = mpc_design(Q, R, arm, horizon, Ts, u_max, discretization)
        self.preview = self.horizon
        self.solver_options = {**CLARABEL_OPTIONS, **(solver_options or {})}
        self.n_solves = 0
        self.problem = self._build()

    def _build(self):
        """The problem of Eq 6 with the model, the state, the reference and the weights as Parameters."""
        import cvxpy as cp

        Hp, u_max = self.horizon, self.u_max
        Ad = cp.Parameter((4, 4), name="Ad")
        Bd = cp.Parameter((4, 2), name="Bd")
        x0 = cp.Parameter(4, name="x0")
        r = cp.Parameter((4, Hp), name="r")                    # r[:, i - 1] = r(k + i | k)
        sqrt_Q = cp.Parameter(4, nonneg=True, name="sqrt_Q")
        sqrt_R = cp.Parameter(2, nonneg=True, name="sqrt_R")
        X = cp.Variable((4, Hp + 1), name="X")                 # X[:, i] = x(k + i | k)
        U = cp.Variable((2, Hp), name="U")                     # U[:, i] = u(k + i | k)
        E = cp.Variable((4, Hp), name="E")                     # E[:, i - 1] = x(k + i | k) - r(k + i | k)
        cost = (cp.sum_squares(cp.diag(sqrt_Q) @ E)            # sum_{i=1}^{Hp} e^T Q e
                + cp.sum_squares(cp.diag(sqrt_R) @ U))         # sum_{i=0}^{Hp-1} u^T R u
        constraints = [
            X[:, 0] == x0,
            X[:, 1:] == Ad @ X[:, :-1] + Bd @ U,               # Eq 3, frozen at x(k)
            E == X[:, 1:] - r,
            -u_max <= U, U <= u_max,
        ]
        self._params = {"Ad": Ad, "Bd": Bd, "x0": x0, "r": r, "sqrt_Q": sqrt_Q, "sqrt_R": sqrt_R}
        self._U = U
        return cp.Problem(cp.Minimize(cost), constraints)

    def reset(self) -> None:
        """Nothing to forget (each sample is solved from scratch); part of the closed-loop protocol."""

    def model(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Prediction model ``Ad, Bd`` (P, 4, 4), (P, 4, 2) of each agent frozen at its state ``x``."""
        x = as_states(x, self.n_agents)
        arms = self.arms if len(self.arms) == self.n_agents else self.arms * self.n_agents
        A = np.empty((self.n_agents, 4, 4))
        B = np.empty((self.n_agents, 4, 2))
        for p, arm in enumerate(arms):
            A[p], B[p] = lpv_matrices(arm, x[p])
        return discretize(A, B, self.Ts, self.discretization)

    def plan(self, x, r) -> np.ndarray:
        """Optimal input sequences ``U`` of Eq 6, shape (P, horizon, 2).

        Parameters
        ----------
        x : array_like, shape (P, 4)
            Measured states ``x(k)`` (a (4,) state is accepted when P = 1).
        r : array_like, shape (horizon + 1, 4)
            Reference states from ``k`` to ``k + horizon``; ``r[0]`` is not used by Eq 6.

        Raises
        ------
        ValueError
            On a wrong shape or a non-finite state or reference.
        MPCSolverError
            If the solver does not report ``"optimal"``.
        MPCNumericalError
            If it reports a status Eq 6 cannot have (``"infeasible"``, ``"unbounded"``):
            a numerical overflow, see the class notes.
        """
        import cvxpy as cp

        x, r = check_window(x, r, self.n_agents, self.horizon)
        Ad, Bd = self.model(x)
        prm = self._params
        prm["r"].value = r[1:].T
        out = np.empty((self.n_agents, self.horizon, 2))
        for p in range(self.n_agents):
            prm["Ad"].value = Ad[p]
            prm["Bd"].value = Bd[p]
            prm["x0"].value = x[p]
            prm["sqrt_Q"].value = np.sqrt(self.Q[p])
            prm["sqrt_R"].value = np.sqrt(self.R[p])
            try:
                self.problem.solve(solver=cp.CLARABEL, enforce_dpp=True, **self.solver_options)
            except cp.error.SolverError as exc:
                raise MPCSolverError(f"CVXPY/Clarabel failed on agent {p}: {exc}") from exc
            self.n_solves += 1
            if self.problem.status in _IMPOSSIBLE:
                raise self._numerical_error(p, x[p], r)
            if self.problem.status != cp.OPTIMAL:
                raise MPCSolverError(f"the MPC problem of agent {p} was not solved to optimality: solver "
                                     f"status {self.problem.status!r} (expected 'optimal')")
            out[p] = np.clip(self._U.value.T, -self.u_max, self.u_max)
        return out

    def control(self, x, r, a=None) -> np.ndarray:
        """First moves ``u(k)`` (P, 2) of :meth:`plan`: the closed-loop protocol (``a`` is unused)."""
        return self.plan(x, r)[:, 0, :].copy()

    def _numerical_error(self, p: int, x: np.ndarray, r: np.ndarray) -> MPCNumericalError:
        """The error for agent ``p`` whose always-feasible problem was declared impossible."""
        from .condensed import condensed_qp

        arm = self.arms[p] if len(self.arms) > 1 else self.arms[0]
        with np.errstate(all="ignore"):
            H, _ = condensed_qp(arm, x, r, self.Q[p], self.R[p], self.Ts, self.discretization)
            Ad = np.asarray(self._params["Ad"].value)
            growth = float(np.abs(np.linalg.matrix_power(Ad, self.horizon)).max())
            h_max = float(np.abs(H).max())
            cond = float(np.linalg.cond(H)) if np.all(np.isfinite(H)) else np.inf
        return MPCNumericalError(
            f"the MPC problem of agent {p} broke down numerically (overflow), it is not infeasible: "
            f"Clarabel reported status {self.problem.status!r}, but U = 0 satisfies every constraint of Eq 6. "
            f"At the state x = {np.round(x, 6).tolist()} the frozen model grows by max|Ad^Hp| = {growth:.3g} "
            f"over Hp = {self.horizon} samples and the condensed Hessian reaches max|H| = {h_max:.3g} "
            f"(condition number {cond:.3g}) with the weights Q = {self.Q[p].tolist()}, R = {self.R[p].tolist()}; "
            "a loop already running away, or weights too large")

