"""Nonlinear MPC of the arm: the cost of Eq 4-6 with the full nonlinear model of Eq 1 and Eq 11.

    mpc = NonlinearMPC(Q, R)                  # same weights, horizon, Ts, bound as the LPV-MPC
    u = mpc.control(x, r)                     # x (1, 4), r (Hp + 1, 4) -> u (1, 2)
    resp = simulate(mpc, Plant(), step())     # the closed loop of tsompc.closed_loop
    mpc.stats                                 # per solve: wall time, iterations, solver status

The paper motivates its LPV-MPC by the cost of nonlinear MPC (§1).  This module is that
alternative, on the same task: at every sample it solves

.. math::

    \\min_{x_0..x_{H_p},\\, u_0..u_{H_p-1}} \\sum_{i=1}^{H_p} (x_i - r_i)^\\top Q (x_i - r_i)
        + \\sum_{i=0}^{H_p-1} u_i^\\top R u_i
    \\quad\\text{s.t.}\\quad x_0 = x(k),\\; x_{i+1} = F(x_i, u_i),\\;
    -u_{max} \\le u_i \\le u_{max},

the problem of :class:`tsompc.mpc.CvxpyMPC` (Eq 6) with the frozen linear model replaced by
``F``, one sample of the nonlinear arm (Eq 1 with the ``D`` and ``C`` of Eq 11) under a
zero-order hold, discretised by classical Runge-Kutta 4 (``model="rk4"``, ``substeps`` RK4
steps per sample) or by one forward-Euler step (``model="euler"``, which is exactly the
paper's Euler plant of :class:`tsompc.plant.Plant`).  The states are decision variables
(multiple shooting), so the NLP is sparse and block-banded.

The NLP is built once per controller, as a CasADi ``nlpsol`` whose parameters are the
measured state and the reference window; each sample only changes parameter values.  It is
solved by IPOPT (``solver="ipopt"``, exact Hessian, MUMPS), by FATROP (``solver="fatrop"``,
the same kind of interior-point method exploiting the optimal-control structure), or by
CasADi's ``sqpmethod`` (``solver="sqp"``) with its active-set QP solver qrqp, all bundled with
CasADi.  With ``R = 0`` the Hessian of the Lagrangian is indefinite in the inputs, so the SQP
method needs its ``eigen-clip`` convexification: without it (``regularize``) it converged
linearly and stopped at 100 iterations on the first step towards the unit step; with it,
one SQP iteration per sample usually suffices after the warm start.  qpOASES works too but
prints a banner, and DAQP stopped at the iteration cap.  With ``model="euler"`` the SQP
method fails on the first step towards the unit step (its QP fails and CasADi reports no
status; the failure policy below catches it): use IPOPT or FATROP there.  On the Fourier
trajectory of Eq 12 it also needed cold retries and left a problem unsolved
(``benchmarks/nmpc_step.py``), whereas IPOPT and FATROP solved every problem of the book's runs.

Model.  :func:`casadi_dynamics` evaluates the Python body of :func:`tsompc.arm.dynamics_terms`
(the single home of Eq 11) on CasADi symbols, so the entries of ``D`` and ``C`` are not typed
a second time; it then solves Eq 1 for the accelerations as :func:`tsompc.arm.accelerations`
does.  ``tests/test_nmpc.py`` checks the two against each other to 1e-12.

Warm start.  :meth:`NonlinearMPC.control` starts each solve from the previous solution
shifted by one sample (the last input repeated, the last state held), with the first state
set to the measurement; :meth:`NonlinearMPC.reset` (called by the closed loop) forgets it.
IPOPT ignores most of a primal warm start (it restarts its barrier parameter at 0.1 and
pushes the start away from the bounds: about 6 iterations per sample either way on the unit
step), so for IPOPT the multipliers are shifted too and the warm solves use a second solver
instance with :data:`IPOPT_WARM_OPTIONS` (``warm_start_init_point``, ``mu_init = 1e-6``, bound
pushes 1e-9); on the unit step that brings the mean to about 1.5 iterations.  ``warm_start="primal"``
keeps the shifted primal guess only (the cold solver's options), for comparison.

Failure policy.  After every solve the solver's return status is checked: only CasADi's
``success`` flag with the unified status ``"SOLVER_RET_SUCCESS"`` counts, for IPOPT and the
SQP method also the status ``"Solve_Succeeded"`` (IPOPT's "Solved_To_Acceptable_Level" is a
failure here; FATROP reports the integer flag 0), and the optimal inputs must
respect the bound to ``1e-9 u_max``.  Otherwise no move derived from that solution is
applied: ``on_failure="raise"`` (default) raises :class:`~tsompc.mpc.MPCSolverError` naming
the solve and the status, ``on_failure="nan"`` returns NaN torques, which
:func:`tsompc.closed_loop.simulate` reports as a failed loop (``Response.failed``).  In both cases the failure
is recorded in :attr:`NonlinearMPC.stats` and the warm start is dropped.  Before that, a
failed warm-started solve is retried once from the cold start (zero inputs, the measured
state held); the failed attempt stays in the statistics, marked ``retried``.  A solution that
passes is clipped to the bound (an interior point lies strictly inside it anyway, because
IPOPT's ``bound_relax_factor`` is set to 0).

Output.  IPOPT's banner and iteration log are switched off (``print_level 0``, ``sb yes``,
``print_time False``), so a closed loop prints nothing.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ._validation import finite_array, positive_int, positive_scalar
from .arm import TwoLinkArm, dynamics_terms
from .closed_loop import Response, simulate
from .mpc import MPCSolverError, check_window, mpc_design, paper_weights
from .trajectories import fourier, step

__all__ = ["MODELS", "SOLVERS", "IPOPT_WARM_OPTIONS", "casadi_dynamics", "NonlinearMPC", "nmpc_for", "TimedController",
           "one_sample_errors", "Comparison", "compare"]

#: Discretisations of the prediction model.
MODELS = ("rk4", "euler")
#: NLP solvers (all bundled with CasADi): IPOPT, FATROP, and CasADi's SQP method with its qrqp QP solver.
SOLVERS = ("ipopt", "fatrop", "sqp")
#: IPOPT options of the warm-started solves (:meth:`NonlinearMPC.control`).
IPOPT_WARM_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-6,
                      "ipopt.warm_start_bound_push": 1e-9, "ipopt.warm_start_mult_bound_push": 1e-9}
#: Return status accepted as a solved NLP (IPOPT, sqpmethod), and CasADi's unified status required of all.
_ACCEPTED = "Solve_Succeeded"
_ACCEPTED_UNIFIED = "SOLVER_RET_SUCCESS"


def _casadi():
    import casadi

    return casadi


def casadi_dynamics(arm: TwoLinkArm, x, u):
    """State derivative ``[qd, D(q)^-1 (u - C(q, qd) qd)]`` of Eq 1 as a CasADi expression.

    The entries of ``D`` and ``C`` (Eq 11) come from the Python body of
    :func:`tsompc.arm.dynamics_terms` evaluated on the symbols, and the 2 x 2 solve is
    written as in :func:`tsompc.arm.accelerations`.

    Parameters
    ----------
    arm : TwoLinkArm
        The model's arm (its lengths and masses enter as numbers).
    x : casadi.SX or casadi.MX, shape (4, 1)
        State ``[q1, q2, qd1, qd2]``.
    u : casadi.SX or casadi.MX, shape (2, 1)
        Joint torques in N m.

    Returns
    -------
    casadi.SX or casadi.MX, shape (4, 1)

    Raises
    ------
    ValueError
        If ``arm`` is not a TwoLinkArm or ``x``, ``u`` do not have 4 and 2 entries.
    """
    ca = _casadi()
    if not isinstance(arm, TwoLinkArm):
        raise ValueError(f"arm must be a TwoLinkArm; got {type(arm).__name__}")
    if x.numel() != 4 or u.numel() != 2:
        raise ValueError(f"x must have 4 entries and u 2; got {x.numel()} and {u.numel()}")
    with warnings.catch_warnings():                  # numpy's cos/sin dispatched to CasADi
        warnings.simplefilter("ignore", FutureWarning)
        d11, d12, d22, c11, c12, c21 = dynamics_terms.py_func(arm.params, x[1], x[2], x[3])
    b1 = u[0] - (c11 * x[2] + c12 * x[3])
    b2 = u[1] - c21 * x[2]
    det = d11 * d22 - d12 * d12
    return ca.vertcat(x[2], x[3], (d22 * b1 - d12 * b2) / det, (d11 * b2 - d12 * b1) / det)


def _step_function(arm: TwoLinkArm, Ts: float, model: str, substeps: int):
    """CasADi function ``F(x, u)``: one sample of Eq 1 with ``u`` held, by RK4 or forward Euler."""
    ca = _casadi()
    x = ca.SX.sym("x", 4)
    u = ca.SX.sym("u", 2)
    if model == "euler":
        xn = x + Ts * casadi_dynamics(arm, x, u)
    else:
        h = Ts / substeps
        xn = x
        for _ in range(substeps):
            k1 = casadi_dynamics(arm, xn, u)
            k2 = casadi_dynamics(arm, xn + 0.5 * h * k1, u)
            k3 = casadi_dynamics(arm, xn + 0.5 * h * k2, u)
            k4 = casadi_dynamics(arm, xn + h * k3, u)
            xn = xn + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return ca.Function("F", [x, u], [xn], ["x", "u"], ["x_next"])


class NonlinearMPC:
    """Nonlinear MPC with the cost and bounds of Eq 4-6 and the nonlinear arm as model.

    Parameters
    ----------
    Q : array_like, shape (4,)
        Diagonal of the state weight ``[q_angle, q_angle, q_velocity, q_velocity]``
        (see :func:`tsompc.mpc.paper_weights`); entries > 0.  One design only.
    R : array_like, shape (2,)
        Diagonal of the input weight; entries >= 0.
    arm : TwoLinkArm, optional
        The controller's model of the arm (default the nominal arm).
    horizon : int, optional
        Prediction and control horizon ``Hp`` (default 10, §4.1); >= 1.
    Ts : float, optional
        Sampling period in s (default 0.01).
    u_max : float, optional
        Torque bound ``-u_max <= u <= u_max`` (default 500 N m).
    model : {"rk4", "euler"}, optional
        Discretisation of the model over one sample (default ``"rk4"``).
    substeps : int, optional
        RK4 steps per sample (default 1); must be 1 for ``"euler"``.
    solver : {"ipopt", "fatrop", "sqp"}, optional
        NLP solver (default ``"ipopt"``; ``"sqp"`` is CasADi's ``sqpmethod`` with qrqp).
    tol : float, optional
        The solver's convergence tolerance (default 1e-8, IPOPT's default).
    max_iter : int, optional
        Iteration cap per solve (default 200).
    warm_start : bool or "primal", optional
        Start each solve of :meth:`control` from the previous solution shifted by one
        sample (default True); otherwise from zero inputs and the measured state held.
        For IPOPT, True shifts the multipliers too and uses :data:`IPOPT_WARM_OPTIONS`,
        ``"primal"`` shifts the primal solution only, with the cold solver's options (for
        FATROP and the SQP method, True and ``"primal"`` are the same: primal only).
    on_failure : {"raise", "nan"}, optional
        Failure policy (module docstring): raise :class:`~tsompc.mpc.MPCSolverError`
        (default) or return NaN torques.
    solver_options : dict, optional
        Extra options for ``casadi.nlpsol`` (override the defaults); keys are str.  An
        option CasADi or the solver rejects raises ValueError naming ``solver_options``.

    Attributes
    ----------
    n_agents : int
        Always 1: one design drives one closed loop.
    preview : int
        ``horizon`` (closed-loop protocol).
    stats : list of dict
        One entry per solver call since the last :meth:`reset`: ``wall_s`` (wall time of
        the call), ``iterations``, ``status`` (the solver's return status), ``success``,
        ``warm`` (started from the previous solution) and, for a failed warm start that was
        retried from the cold start, ``retried``.
    n_plans, n_failures : int
        Problems posed (calls of :meth:`plan` or :meth:`control`) and problems left
        unsolved after the retry, since the last :meth:`reset`.
    n_solves : int
        Solver calls since construction (retries included).

    Raises
    ------
    ValueError
        On an invalid argument, including weights for more than one design.
    """

    def __init__(self, Q, R, arm: TwoLinkArm | None = None, horizon: int = 10, Ts: float = 0.01,
                 u_max: float = 500.0, model: str = "rk4", substeps: int = 1, solver: str = "ipopt",
                 tol: float = 1e-8, max_iter: int = 200, warm_start: bool = True, on_failure: str = "raise",
                 solver_options: dict | None = None):
        arm = TwoLinkArm() if arm is None else arm
        if not isinstance(arm, TwoLinkArm):
            raise ValueError(f"arm must be a TwoLinkArm (NonlinearMPC has one model); got {type(arm).__name__}")
        (Qa, Ra, _, self.horizon, self.Ts, self.u_max, _, P) = mpc_design(Q, R, arm, horizon, Ts, u_max, "zoh")
        if P != 1:
            raise ValueError(f"NonlinearMPC drives one closed loop (n_agents = 1); got weights for {P} designs: "
                             "build one controller per design")
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}; got {model!r}")
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}; got {solver!r}")
        substeps = positive_int("substeps", substeps)
        if model == "euler" and substeps != 1:
            raise ValueError(f"substeps must be 1 for model='euler' (one Euler step per sample); got {substeps}")
        if on_failure not in ("raise", "nan"):
            raise ValueError(f"on_failure must be 'raise' or 'nan'; got {on_failure!r}")
        self.Q, self.R, self.arm = Qa[0].copy(), Ra[0].copy(), arm
        self.model, self.substeps, self.solver = model, substeps, solver
        self.tol = positive_scalar("tol", tol)
        self.max_iter = positive_int("max_iter", max_iter)
        if isinstance(warm_start, str):
            if warm_start != "primal":
                raise ValueError(f"warm_start must be True, False or 'primal'; got {warm_start!r}")
            self.warm_start = "primal"
        elif isinstance(warm_start, (bool, np.bool_)):
            self.warm_start = bool(warm_start)
        else:
            raise ValueError(f"warm_start must be True, False or 'primal'; got {warm_start!r}")
        if solver_options is None:
            solver_options = {}
        if not isinstance(solver_options, dict) or not all(isinstance(k, str) for k in solver_options):
            raise ValueError(f"solver_options must be a dict with str keys (options of casadi.nlpsol); "
                             f"got {solver_options!r}")
        self.on_failure = on_failure
        self.n_agents = 1
        self.preview = self.horizon
        self.n_solves = 0
        self._F = _step_function(arm, self.Ts, model, substeps)
        try:
            self._nlp_solver = self._build(dict(solver_options))
        except (RuntimeError, TypeError, NotImplementedError) as exc:
            msg = str(exc).strip().splitlines()
            raise ValueError(f"solver_options were rejected by casadi.nlpsol ({solver!r}): "
                             f"{msg[-1] if msg else type(exc).__name__}; got {solver_options!r}") from None
        self.reset()

    # -- the NLP, built once ---------------------------------------------------------------
    def _build(self, extra: dict):
        """Multiple-shooting NLP in ``w = [x_0, u_0, x_1, u_1, ..., u_{Hp-1}, x_Hp]``, parameters ``[x(k), r_1..r_Hp]``."""
        ca = _casadi()
        N = self.horizon
        X = [ca.SX.sym(f"x{i}", 4) for i in range(N + 1)]
        U = [ca.SX.sym(f"u{i}", 2) for i in range(N)]
        p = ca.SX.sym("p", 4 + 4 * N)
        Q, R = ca.DM(self.Q), ca.DM(self.R)
        cost = 0
        g = [X[0] - p[:4]]                                       # x_0 = x(k)
        for i in range(N):
            g.append(X[i + 1] - self._F(X[i], U[i]))             # x_{i+1} = F(x_i, u_i)
            e = X[i + 1] - p[4 + 4 * i:8 + 4 * i]                # e_{i+1} = x_{i+1} - r_{i+1}
            cost += ca.dot(Q * e, e) + ca.dot(R * U[i], U[i])    # Eq 6 terms
        w = ca.vertcat(*[ca.vertcat(X[i], U[i]) for i in range(N)], X[N])
        nlp = {"x": w, "p": p, "f": cost, "g": ca.vertcat(*g)}
        if self.solver == "ipopt":
            opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": self.tol,
                    "ipopt.max_iter": self.max_iter, "ipopt.bound_relax_factor": 0.0}
        elif self.solver == "sqp":
            opts = {"print_time": False, "qpsol": "qrqp", "convexify_strategy": "eigen-clip",
                    "print_header": False, "print_iteration": False, "print_status": False,
                    "tol_pr": self.tol, "tol_du": self.tol, "max_iter": self.max_iter,
                    "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False}}
        else:
            opts = {"print_time": False, "structure_detection": "auto", "expand": True, "debug": False,
                    "equality": [True] * (4 * (N + 1)), "fatrop.print_level": 0, "fatrop.tol": self.tol,
                    "fatrop.max_iter": self.max_iter}
        opts.update(extra)
        plugin = {"sqp": "sqpmethod"}.get(self.solver, self.solver)
        solver = ca.nlpsol("nmpc", plugin, nlp, opts)
        # IPOPT restarts its barrier at mu_init and pushes the start away from the bounds, which
        # undoes a primal warm start; a second instance starts from the shifted primal-dual
        # solution with a small barrier parameter instead.
        self._warm_solver = solver if self.solver != "ipopt" else \
            ca.nlpsol("nmpc_warm", plugin, nlp, {**opts, **IPOPT_WARM_OPTIONS, **extra})
        nw = 6 * N + 4
        self._lbw = np.full(nw, -np.inf)
        self._ubw = np.full(nw, np.inf)
        for i in range(N):
            self._lbw[6 * i + 4:6 * i + 6] = -self.u_max
            self._ubw[6 * i + 4:6 * i + 6] = self.u_max
        self._ng = 4 * (N + 1)
        return solver

    def reset(self) -> None:
        """Forget the warm start and the statistics (the closed loop calls this first)."""
        self._w = None
        self._lam = None
        self.stats = []
        self.n_failures = 0
        self.n_plans = 0

    # -- solving ---------------------------------------------------------------------------
    def _guess(self, x, warm: bool) -> np.ndarray:
        N = self.horizon
        if warm and self._w is not None:
            w = self._w
            guess = np.concatenate([w[6:], w[-6:-4], w[-4:]])    # shift by one sample
        else:
            guess = np.concatenate([np.tile(np.r_[x, 0.0, 0.0], N), x])
        guess[:4] = x
        return guess

    def _solve(self, x, r, warm: bool) -> tuple[np.ndarray | None, str]:
        """One solver call for state ``x`` (4,) and window ``r`` (Hp + 1, 4).

        Returns the optimal ``w`` (None if the call failed) and a description of the failure;
        appends the call's statistics to :attr:`stats`.
        """
        p = np.concatenate([x, r[1:].ravel()])
        warm = bool(warm and self._w is not None)
        args = {"x0": self._guess(x, warm), "p": p, "lbx": self._lbw, "ubx": self._ubw,
                "lbg": np.zeros(self._ng), "ubg": np.zeros(self._ng)}
        solver = self._nlp_solver
        if warm and self.solver == "ipopt" and self.warm_start != "primal":
            lam_x, lam_g = self._lam                  # multipliers shifted like the primal guess
            args["lam_x0"] = np.concatenate([lam_x[6:], lam_x[-6:]])
            args["lam_g0"] = np.concatenate([lam_g[4:], lam_g[-4:]])
            solver = self._warm_solver
        t0 = time.perf_counter()
        sol = solver(**args)
        wall = time.perf_counter() - t0
        try:
            st = solver.stats()
        except RuntimeError as exc:                  # sqpmethod after a failed QP leaves no status
            st = {"return_status": f"no status ({str(exc).splitlines()[-1].strip()})", "success": False}
        status = str(st.get("return_status", "unknown"))
        unified = str(st.get("unified_return_status", "unknown"))
        w = np.asarray(sol["x"], dtype=float).ravel()
        u = w[:6 * self.horizon].reshape(self.horizon, 6)[:, 4:]
        solved = bool(st.get("success", False)) and unified == _ACCEPTED_UNIFIED and \
            (status == _ACCEPTED if self.solver != "fatrop" else True)
        ok = solved and bool(np.all(np.isfinite(w))) and float(np.abs(u).max()) <= self.u_max * (1.0 + 1e-9)
        self.n_solves += 1
        iters = int(st.get("iter_count", -1))
        self.stats.append({"wall_s": wall, "iterations": iters, "status": status, "success": ok, "warm": warm})
        if ok:
            self._lam = (np.asarray(sol["lam_x"], dtype=float).ravel(), np.asarray(sol["lam_g"], dtype=float).ravel())
            return w, ""
        reason = f"{status} ({unified})" if not solved else \
            f"solved, but inputs beyond the bound or not finite (max |u| = {np.abs(u).max()!r})"
        return None, f"{self.solver} status {reason!r} (expected {_ACCEPTED!r}) after {iters} iterations"

    def plan(self, x, r, warm: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Optimal inputs and predicted states of the NLP.

        A warm-started solve that fails is retried once from the cold start; if that fails
        too, the failure policy applies (module docstring).

        Parameters
        ----------
        x : array_like, shape (1, 4) or (4,)
            Measured state ``x(k)``.
        r : array_like, shape (horizon + 1, 4)
            Reference states from ``k`` to ``k + horizon``; ``r[0]`` is not used.
        warm : bool, optional
            Start from the stored previous solution (default False: a cold start).

        Returns
        -------
        U : ndarray, shape (horizon, 2)
            NaN if the solve failed and ``on_failure="nan"``.
        X : ndarray, shape (horizon + 1, 4)
            Predicted states ``x_0 = x(k), ..., x_Hp``.

        Raises
        ------
        ValueError
            On a wrong shape or a non-finite state or reference.
        MPCSolverError
            If the solve fails and ``on_failure="raise"``.
        """
        x, r = check_window(x, r, 1, self.horizon)
        self.n_plans += 1
        w, why = self._solve(x[0], r, warm)
        if w is None and self.stats[-1]["warm"]:       # one retry from the cold start
            self.stats[-1]["retried"] = True
            w, why = self._solve(x[0], r, False)
        if w is None:
            self.n_failures += 1
            self._w = None
            if self.on_failure == "raise":
                raise MPCSolverError(f"the NMPC problem of plan {self.n_plans} (since reset) was not solved: "
                                     f"{why}; no move is applied")
        N = self.horizon
        if w is None:
            return np.full((N, 2), np.nan), np.full((N + 1, 4), np.nan)
        self._w = w
        body = w[:6 * N].reshape(N, 6)
        U = np.clip(body[:, 4:], -self.u_max, self.u_max)
        X = np.vstack([body[:, :4], w[6 * N:]])
        return U, X

    def control(self, x, r, a=None) -> np.ndarray:
        """First move ``u(k)``, shape (1, 2) (closed-loop protocol; ``a`` is unused)."""
        U, _ = self.plan(x, r, warm=bool(self.warm_start))
        return U[:1].copy()

    def predict(self, x, U) -> np.ndarray:
        """States ``x_0..x_n`` (n + 1, 4) predicted by the model ``F`` from ``x`` under inputs ``U`` (n, 2)."""
        x = finite_array("x", x)
        if x.shape != (4,):
            raise ValueError(f"x has the wrong shape; expected (4,), got {x.shape}")
        U = finite_array("U", U)
        if U.ndim != 2 or U.shape[1] != 2:
            raise ValueError(f"U has the wrong shape; expected (n, 2), got {U.shape}")
        out = [x]
        for u in U:
            out.append(np.asarray(self._F(out[-1], u), dtype=float).ravel())
        return np.array(out)

    @property
    def solve_times(self) -> np.ndarray:
        """Wall time in s of each solver call since the last reset."""
        return np.array([s["wall_s"] for s in self.stats])


def nmpc_for(protocol, params, arm: TwoLinkArm | None = None, **kwargs) -> NonlinearMPC:
    """The NMPC matching ``protocol.mpc(params)``: same weights, horizon, Ts and bound.

    The model follows the protocol's plant: ``"euler"`` for the paper's Euler plant (the
    model is then that plant exactly), ``"rk4"`` for the accurate plant.

    Parameters
    ----------
    protocol : tsompc.protocol.Protocol
    params : array_like, shape (4,)
        The paper's ``(Q1, Q2, R1, R2)``, read by ``protocol.weight_reading``.
    arm : TwoLinkArm, optional
        Model arm (default nominal).
    **kwargs
        Passed to :class:`NonlinearMPC` (``model``, ``solver``, ...).

    Raises
    ------
    ValueError
        If ``params`` is not four numbers, or on an invalid argument of :class:`NonlinearMPC`.
    """
    try:
        prm = np.asarray(params, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"params must be the four numbers (Q1, Q2, R1, R2); got {params!r}") from None
    if prm.shape != (4,):
        raise ValueError(f"params must be the four numbers (Q1, Q2, R1, R2); got shape {prm.shape}")
    Q, R = paper_weights(*prm, reading=protocol.weight_reading)
    kwargs.setdefault("model", "euler" if protocol.integrator == "euler" else "rk4")
    return NonlinearMPC(Q, R, arm=TwoLinkArm() if arm is None else arm, horizon=protocol.horizon,
                        Ts=protocol.Ts, u_max=protocol.u_max, **kwargs)


class TimedController:
    """Wrap a controller of the closed-loop protocol and record the wall time of each ``control`` call.

    Parameters
    ----------
    controller : object
        Any controller with ``n_agents``, ``preview`` and ``control``.

    Attributes
    ----------
    times : list of float
        Seconds per call since the last :meth:`reset`.
    n_nonfinite : int
        Calls since the last :meth:`reset` that returned a non-finite torque (a problem the
        controller left unsolved under ``on_failure="nan"``).
    """

    def __init__(self, controller):
        for name in ("n_agents", "preview", "control"):
            if not hasattr(controller, name):
                raise ValueError(f"controller must have the attribute {name!r} (closed-loop protocol)")
        self.controller = controller
        self.n_agents = controller.n_agents
        self.preview = controller.preview
        self.Ts = getattr(controller, "Ts", None)
        self.times = []
        self.n_nonfinite = 0

    def reset(self) -> None:
        """Reset the wrapped controller, the recorded times and :attr:`n_nonfinite`."""
        if hasattr(self.controller, "reset"):
            self.controller.reset()
        self.times = []
        self.n_nonfinite = 0

    def control(self, x, r, a=None):
        """The wrapped controller's ``control``, timed."""
        t0 = time.perf_counter()
        u = self.controller.control(x, r, a)
        self.times.append(time.perf_counter() - t0)
        if not np.all(np.isfinite(u)):
            self.n_nonfinite += 1
        return u

    def summary(self) -> dict:
        """``{"calls", "median_ms", "p95_ms"}`` of the recorded times."""
        t = np.asarray(self.times) * 1e3
        if t.size == 0:
            raise ValueError("no control call was timed yet")
        return {"calls": int(t.size), "median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95))}


def one_sample_errors(resp: Response, model, loop: int = 0) -> np.ndarray:
    """Error of a prediction model over one sample along a recorded closed loop.

    For every sample ``k`` the model predicts ``x(k + 1)`` from the recorded ``x(k)`` and
    the applied ``u(k)``; the error is the largest absolute entry of the difference from
    the recorded ``x(k + 1)`` (angles in rad, rates in rad/s).

    Parameters
    ----------
    resp : Response
    model : NonlinearMPC or LPV-MPC
        A :class:`NonlinearMPC` (its discrete model ``F``) or any controller with a
        ``model(x) -> (Ad, Bd)`` method for one agent (:class:`tsompc.condensed.CondensedMPC`,
        :class:`tsompc.mpc.CvxpyMPC`: the LPV model of Eq 2-3 frozen at ``x(k)``).
    loop : int, optional
        Which closed loop of ``resp`` (default 0); ``0 <= loop < resp.x.shape[0]``.

    Returns
    -------
    ndarray, shape (K,)

    Raises
    ------
    ValueError
        If ``resp`` is not a Response, ``loop`` is out of range, or ``model`` is neither kind.
    """
    if not isinstance(resp, Response):
        raise ValueError(f"resp must be a tsompc.closed_loop.Response; got {type(resp).__name__}")
    n_loops = resp.x.shape[0]
    if isinstance(loop, (bool, np.bool_)) or not isinstance(loop, (int, np.integer)) or not 0 <= loop < n_loops:
        raise ValueError(f"loop must be an integer with 0 <= loop < {n_loops} (closed loops in resp); got {loop!r}")
    x, u = resp.x[loop], resp.u[loop]
    K = u.shape[0]
    out = np.empty(K)
    for k in range(K):
        if isinstance(model, NonlinearMPC):
            pred = model.predict(x[k], u[k:k + 1])[1]
        elif hasattr(model, "model") and getattr(model, "n_agents", None) == 1:
            Ad, Bd = model.model(x[k:k + 1])
            pred = Ad[0] @ x[k] + Bd[0] @ u[k]
        else:
            raise ValueError("model must be a NonlinearMPC or a one-agent LPV-MPC with a model(x) method")
        out[k] = np.abs(pred - x[k + 1]).max()
    return out


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    step : pandas.DataFrame
        Per controller: FoD (Eq 9), overshoot (%), settling and rise times (s) per link on
        the unit step, largest ``|u|``, divergence (``diverged``: the state left the
        bounds), ``failed`` (the loop was stopped by a failed solve) and ``unsolved``: the
        control calls that returned a NaN torque, i.e. problems left unsolved (both
        controllers run with ``on_failure="nan"`` unless ``nmpc_kwargs`` says otherwise; the
        first such call stops the loop as failed).
    tracking : pandas.DataFrame
        Per controller and joint on the Fourier trajectory (Eq 12): largest and RMS
        tracking error after the transient, final error, IAE.
    cost : pandas.DataFrame
        Per controller and task: calls, median and 95th percentile of the wall time of one
        ``control`` call in ms (machine-dependent).
    responses : dict
        ``(controller, task) -> Response``.
    solver_stats : dict
        ``task -> list of the NMPC's per-call statistics`` (:attr:`NonlinearMPC.stats`).
    """

    step: pd.DataFrame
    tracking: pd.DataFrame
    cost: pd.DataFrame
    responses: dict
    solver_stats: dict


def compare(protocol, params=None, *, tasks=("step", "fourier"), **nmpc_kwargs) -> Comparison:
    """LPV-MPC (:class:`tsompc.condensed.CondensedMPC`) against :class:`NonlinearMPC` on the book's tasks.

    Both controllers use the same design (default Table 1's TSO-MPC optimum), horizon, Ts and
    bound, and run through :func:`tsompc.closed_loop.simulate` on ``protocol.plant()``: the
    unit step for ``protocol.duration`` and the Fourier trajectory of Eq 12 for
    ``protocol.trajectory_duration`` from rest (errors summarised after
    ``protocol.transient``), with every metric convention of the protocol.

    Parameters
    ----------
    protocol : tsompc.protocol.Protocol
    params : array_like, shape (4,), optional
        ``(Q1, Q2, R1, R2)``; default the paper's TSO-MPC optimum.
    tasks : sequence of {"step", "fourier"}, optional
    **nmpc_kwargs
        Passed to :func:`nmpc_for` (``on_failure`` defaults to ``"nan"`` here, as in
        ``Protocol.mpc``).

    Returns
    -------
    Comparison
    """
    from .paper import PAPER_TABLE1_MPC
    from .protocol import demerit, measure
    from .tracking import tracking_summary

    tasks = tuple(tasks)
    if not tasks or any(t not in ("step", "fourier") for t in tasks):
        raise ValueError(f"tasks must be a non-empty subset of ('step', 'fourier'); got {tasks!r}")
    if params is None:
        params = [PAPER_TABLE1_MPC["TSO-MPC"][k] for k in ("Q1", "Q2", "R1", "R2")]
    try:
        params = np.asarray(params, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"params must be the four numbers (Q1, Q2, R1, R2); got {params!r}") from None
    nmpc_kwargs.setdefault("on_failure", "nan")                 # as Protocol.mpc: a failure stops the loop
    controllers = {"LPV-MPC": TimedController(protocol.mpc(params)),
                   "NMPC": TimedController(nmpc_for(protocol, params, **nmpc_kwargs))}
    refs = {"step": (step(), protocol.duration), "fourier": (fourier(**protocol.fourier), protocol.trajectory_duration)}
    responses, cost, stats, unsolved = {}, [], {}, {}
    for task in tasks:
        ref, duration = refs[task]
        for name, ctrl in controllers.items():
            resp = simulate(ctrl, protocol.plant(), ref, duration)
            responses[(name, task)] = resp
            cost.append({"controller": name, "task": task, **ctrl.summary()})
            unsolved[(name, task)] = ctrl.n_nonfinite
            if name == "NMPC":
                stats[task] = list(ctrl.controller.stats)
    step_rows, track_rows = [], []
    for name in controllers:
        if "step" in tasks:
            r = responses[(name, "step")]
            m = measure(r, protocol)
            step_rows.append({"controller": name, "fod": float(demerit(r, protocol, m)[0]),
                              "os_link1": m.overshoot[0, 0], "os_link2": m.overshoot[0, 1],
                              "ts_link1": m.settling_time[0, 0], "ts_link2": m.settling_time[0, 1],
                              "tr_link1": m.rise_time[0, 0], "tr_link2": m.rise_time[0, 1],
                              "max_abs_u": float(np.abs(r.u).max()), "diverged": bool(r.diverged[0]),
                              "failed": bool(r.failed[0]), "unsolved": unsolved[(name, "step")]})
        if "fourier" in tasks:
            ts = tracking_summary(responses[(name, "fourier")], after=protocol.transient)
            ts.insert(0, "controller", name)
            track_rows.append(ts)
    return Comparison(step=pd.DataFrame(step_rows),
                      tracking=pd.concat(track_rows, ignore_index=True) if track_rows else pd.DataFrame(),
                      cost=pd.DataFrame(cost), responses=responses, solver_stats=stats)
