"""Robustness: the experiment of §4.4 (Figures 6-7) and, beyond it, error surfaces over
(mass error, length error), measurement noise and torque disturbances, for the TSO-MPC and the TSO-CTC.

    protocol, designs = Protocol(), paper_designs()
    rob = robustness(designs, protocol)                 # §4.4: lengths or masses +-50 %, Figures 6-7
    robustness_summary(rob, protocol); robustness_scan(designs, protocol)
    surf = surfaces(designs, protocol)                  # step and Eq 12 metrics on a 17 x 17 grid
    grid = surface_matrix(surf, "TSO-MPC", "fod")       # mass error x length error, for a heatmap
    noisy = noise_study(designs, protocol, sigmas=[0, 1e-4, 1e-3, 1e-2])
    loads = disturbance_study(designs, protocol, amplitudes=[0, 0.1, 1.0])

§4.4 perturbs the plant's link lengths or its link masses by ±50 %, one at a time, while
the controller keeps the nominal model.  Here both are perturbed jointly, over a wider
range, for each controller, on the unit step (FoD of Eq 9, overshoot, settling time,
steady-state error) and on the Fourier trajectory of Eq 12 (RMS and largest tracking
error after ``protocol.transient``).

Why the surfaces are one-dimensional.  D and C of Eq 11 are sums of terms
``m l^2`` (a mass times two lengths): scaling every length by ``1 + e_l`` and every mass
by ``1 + e_m`` multiplies both by :func:`inertia_scale` ``c = (1 + e_m)(1 + e_l)^2``.  The
perturbed plant is the nominal one with its torques divided by ``c``, so every closed-loop
quantity depends on ``(e_m, e_l)`` only through ``c`` (to rounding), and a whole surface
is a curve over ``c``.

Undefined metrics are never NaN.  Each row has a ``status``: ``"settled"`` (or
``"tracking"`` on Eq 12), ``"unsettled"`` (finite but the step response is still outside
the 2 % band at the end, or never rose), ``"diverged"`` (the state left its bounds:
:attr:`tsompc.closed_loop.Response.diverged`) or ``"failed"`` (the MPC's QP solve failed and the
loop stopped: :attr:`~tsompc.closed_loop.Response.failed`).  Times that do not exist are ``inf``, as
is every metric of a stopped loop and the FoD of an unsettled one.

Every loop runs through :func:`tsompc.protocol.closed_loop` (re-exported here as
:func:`closed_loop`): the MPC through its compiled loop when there is neither noise nor
disturbance, otherwise through the reference loop :func:`tsompc.closed_loop.simulate`,
which the compiled one equals bit for bit.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ._validation import finite_array, nonnegative_scalar, positive_int, positive_scalar
from .arm import TwoLinkArm
from .closed_loop import Response
from .disturbances import DifferencedNoise, MeasurementNoise, StepTorque
from .plant import Plant
from .protocol import Protocol, closed_loop, controller_kind, demerit, design_controller, design_params, measure
from .tracking import response_frame, select_loops, tracking_summary
from .trajectories import fourier, step

__all__ = [
    "DEFAULT_ERRORS", "ROBUSTNESS_CONTROLLERS", "STATUSES", "inertia_scale", "error_grid", "design_controller",
    "closed_loop", "robustness_cells", "surfaces", "surface_matrix", "noise_study", "disturbance_study",
    "robustness", "robustness_cases", "robustness_scan", "robustness_summary", "robustness_frame", "stopped_values",
]

#: Relative plant errors of the default grid, for the masses and the lengths: -60 % to +100 % in steps of 10 %.
DEFAULT_ERRORS = tuple((np.round(np.arange(-0.6, 1.0 + 1e-9, 0.1), 10) + 0.0).tolist())
#: The controllers compared by default: the paper's tuned MPC and its TSO-tuned CTC (Table 1).
ROBUSTNESS_CONTROLLERS = ("TSO-MPC", "TSO-CTC")
#: Values of the ``status`` columns.
STATUSES = ("settled", "tracking", "unsettled", "diverged", "failed")


def inertia_scale(mass_error, length_error):
    """The factor ``c = (1 + e_m)(1 + e_l)^2`` by which the errors scale D and C of Eq 11.

    Parameters
    ----------
    mass_error, length_error : float or array_like
        Relative errors of both masses and both lengths (as in
        :meth:`tsompc.arm.TwoLinkArm.perturbed`), each > -1; broadcast together.

    Returns
    -------
    ndarray or float
        ``c``; the perturbed arm obeys ``c (D q'' + C q') = u`` with the nominal D and C.

    Examples
    --------
    >>> float(inertia_scale(-0.5, 0.0)), float(inertia_scale(0.0, -0.5))
    (0.5, 0.25)
    """
    m = finite_array("mass_error", mass_error)
    length = finite_array("length_error", length_error)
    for name, v, given in (("mass_error", m, mass_error), ("length_error", length, length_error)):
        if np.any(v <= -1.0):
            raise ValueError(f"{name} must be finite numbers > -1; got {given!r}")
    c = (1.0 + m) * (1.0 + length) ** 2
    return float(c) if c.ndim == 0 else c


def _errors(name: str, value) -> np.ndarray:
    v = finite_array(name, value)
    if v.ndim != 1 or v.size == 0 or np.any(v <= -1.0):
        raise ValueError(f"{name} must be a non-empty 1-D array of numbers > -1; got {value!r}")
    return v.astype(float)


def error_grid(mass_errors=DEFAULT_ERRORS, length_errors=DEFAULT_ERRORS) -> pd.DataFrame:
    """Every pair of a mass error and a length error, mass-major.

    Returns
    -------
    pandas.DataFrame
        Columns mass_error, length_error, inertia_scale; ``len(mass_errors) * len(length_errors)`` rows.
    """
    me, le = _errors("mass_errors", mass_errors), _errors("length_errors", length_errors)
    M, L = np.meshgrid(me, le, indexing="ij")
    return pd.DataFrame({"mass_error": M.ravel(), "length_error": L.ravel(),
                         "inertia_scale": inertia_scale(M.ravel(), L.ravel())})


def _controllers(controllers) -> list[str]:
    """``controllers`` as a non-empty list of names (a lone string is refused, not split into letters)."""
    if isinstance(controllers, str) or not hasattr(controllers, "__iter__"):
        raise ValueError(f"controllers must be a non-empty sequence of names such as ['TSO-MPC']; got {controllers!r}")
    names = list(controllers)
    if not names or not all(isinstance(n, str) for n in names):
        raise ValueError(f"controllers must be a non-empty sequence of names such as ['TSO-MPC']; got {controllers!r}")
    for n in names:
        controller_kind(n)
    return names


def _stopped_status(resp: Response, running: str) -> np.ndarray:
    """Per loop ``"failed"`` (a solver failure stopped it), ``"diverged"`` or ``running``."""
    return np.where(resp.failed, "failed", np.where(resp.diverged, "diverged", running))


def _step_columns(resp: Response, protocol: Protocol) -> dict:
    """Status, FoD and per-link step metrics, NaN-free (inf where undefined)."""
    m = measure(resp, protocol)
    fod = demerit(resp, protocol, m)
    div = np.asarray(resp.stopped)
    defined = np.isfinite(m.settling_time).all(axis=1) & np.isfinite(m.rise_time).all(axis=1)
    status = np.where(resp.failed, "failed", np.where(resp.diverged, "diverged",
                                                      np.where(defined, "settled", "unsettled")))
    out = {"step_status": status, "fod": fod}
    for name, values in (("ts", m.settling_time), ("tr", m.rise_time), ("os", m.overshoot),
                         ("ess", m.steady_state_error)):
        v = np.where(np.isnan(values), np.inf, values)
        v = np.where(div[:, None], np.inf, v)
        for j in range(2):
            out[f"{name}_link{j + 1}"] = v[:, j]
    return out


def _window_rms(resp: Response, after: float) -> tuple[np.ndarray, np.ndarray]:
    keep = resp.t >= after - 1e-9
    e = resp.error[:, keep]
    rms = np.sqrt((e ** 2).mean(axis=1))
    peak = np.abs(e).max(axis=1)
    div = np.asarray(resp.stopped)[:, None]
    return np.where(div, np.inf, rms), np.where(div, np.inf, peak)


def _fourier_columns(resp: Response, after: float) -> dict:
    rms, peak = _window_rms(resp, after)
    out = {"fourier_status": _stopped_status(resp, "tracking")}
    for j in range(2):
        out[f"rms_link{j + 1}"] = rms[:, j]
    for j in range(2):
        out[f"max_link{j + 1}"] = peak[:, j]
    return out


def robustness_cells(designs: pd.DataFrame, protocol: Protocol, cells, controllers=ROBUSTNESS_CONTROLLERS) -> pd.DataFrame:
    """Step and Eq 12 metrics of each controller on plants with the given (mass, length) errors.

    Each controller keeps the nominal model; all cells run as one population per
    controller and reference (one arm per loop).

    Parameters
    ----------
    designs : pandas.DataFrame
        See :func:`design_controller`.
    protocol : Protocol
        Plant integrator, step duration, ``trajectory_duration``, ``transient`` and every metric convention.
    cells : array_like, shape (n, 2)
        Pairs ``(mass_error, length_error)``, each > -1.
    controllers : sequence of str, optional
        Names in ``designs`` (default :data:`ROBUSTNESS_CONTROLLERS`).

    Returns
    -------
    pandas.DataFrame
        One row per controller and cell: controller, mass_error, length_error,
        inertia_scale, step_status, fod, ts/tr/os/ess per link (``os`` in %), fourier_status,
        rms_link1/2 and max_link1/2 (tracking error in rad after ``protocol.transient``).
        No NaN: see the module docstring.
    """
    controllers = _controllers(controllers)
    cells = finite_array("cells", cells)
    if cells.ndim != 2 or cells.shape[1] != 2 or cells.shape[0] == 0 or np.any(cells <= -1.0):
        raise ValueError(f"cells must be a non-empty (n, 2) array of (mass_error, length_error) > -1; "
                         f"got shape {cells.shape}")
    arms = [TwoLinkArm().perturbed(length_error=float(le), mass_error=float(me)) for me, le in cells]
    plant = protocol.plant(arms)
    frames = []
    for name in controllers:
        ctrl = design_controller(designs, name, protocol, len(arms))
        st = closed_loop(ctrl, plant, step(), protocol.duration)
        fo = closed_loop(ctrl, plant, fourier(**protocol.fourier), protocol.trajectory_duration)
        frames.append(pd.DataFrame({"controller": name, "mass_error": cells[:, 0], "length_error": cells[:, 1],
                                    "inertia_scale": inertia_scale(cells[:, 0], cells[:, 1]),
                                    **_step_columns(st, protocol), **_fourier_columns(fo, protocol.transient)}))
    return pd.concat(frames, ignore_index=True)


def surfaces(designs: pd.DataFrame, protocol: Protocol, mass_errors=DEFAULT_ERRORS, length_errors=DEFAULT_ERRORS,
             controllers=ROBUSTNESS_CONTROLLERS) -> pd.DataFrame:
    """:func:`robustness_cells` on every pair of :func:`error_grid` (default 17 x 17, -60 % to +100 %)."""
    grid = error_grid(mass_errors, length_errors)
    return robustness_cells(designs, protocol, grid[["mass_error", "length_error"]].to_numpy(), controllers)


def surface_matrix(frame: pd.DataFrame, controller: str, column: str) -> pd.DataFrame:
    """One column of :func:`surfaces` as a matrix: rows mass error, columns length error (both in %).

    Raises
    ------
    ValueError
        If ``frame`` holds no row of ``controller`` or no ``column``.
    """
    if column not in frame:
        raise ValueError(f"column must be a column of frame; got {column!r}")
    g = frame[frame["controller"] == controller]
    if g.empty:
        raise ValueError(f"frame holds no row for controller {controller!r}")
    out = g.pivot(index="mass_error", columns="length_error", values=column)
    out.index = np.round(100 * out.index.to_numpy(), 6)
    out.columns = np.round(100 * out.columns.to_numpy(), 6)
    out.index.name, out.columns.name = "mass error (%)", "length error (%)"
    return out


def _reference(name: str, protocol: Protocol):
    if name == "step":
        return step(), protocol.duration
    if name == "fourier":
        return fourier(**protocol.fourier), protocol.trajectory_duration
    raise ValueError(f"reference must be 'step' or 'fourier'; got {name!r}")


def _tail_start(name: str, window: float, duration: float, protocol: Protocol) -> float:
    window = positive_scalar(name, window)
    if window > duration + 1e-12:
        raise ValueError(f"{name} must be at most the run's duration {duration}; got {window}")
    if window < protocol.Ts - 1e-12:
        raise ValueError(f"{name} must be at least one sample Ts = {protocol.Ts} s; got {window}")
    return round((duration - window) / protocol.Ts) * protocol.Ts


def noise_study(designs: pd.DataFrame, protocol: Protocol, sigmas, *, rates: str = "white", rate_ratio: float = 0.0,
                replicates: int = 5, seed: int = 0, reference: str = "step", window: float = 2.0,
                controllers=ROBUSTNESS_CONTROLLERS) -> pd.DataFrame:
    """Each controller on the nominal plant with Gaussian noise on the measured state.

    The angles are measured with white noise of standard deviation ``sigma`` (rad).  With
    ``rates="white"`` the rates carry independent white noise of ``rate_ratio * sigma``
    (rad/s; :class:`~tsompc.disturbances.MeasurementNoise`); with ``rates="differenced"``
    they are differenced from the noisy angles (:class:`~tsompc.disturbances.DifferencedNoise`
    at ``protocol.Ts``).  All levels and replicates run as one population per controller,
    with one noise model of the given ``seed``: every controller sees the same realisation
    in the same row.

    Parameters
    ----------
    designs, protocol
        As for :func:`robustness_cells`.
    sigmas : array_like
        Noise levels on the angles, >= 0 (rad).
    rates : {"white", "differenced"}, optional
        How the rates are measured (default "white").
    rate_ratio : float, optional
        With ``rates="white"``: standard deviation of the rate noise per unit of ``sigma``
        (1/s, default 0: exact rates).  Must be 0 with ``rates="differenced"``.
    replicates : int, optional
        Independent realisations per level (default 5).
    seed : int, optional
        Seed of the noise generator (default 0).
    reference : {"step", "fourier"}, optional
        The unit step (``protocol.duration``; FoD and step metrics reported) or Eq 12
        (``protocol.trajectory_duration``).
    window : float, optional
        The RMS errors and torques are taken over the last ``window`` seconds (default 2.0),
        at least ``protocol.Ts`` and at most the run's duration.
    controllers : sequence of str, optional
        Names in ``designs`` (default :data:`ROBUSTNESS_CONTROLLERS`).

    Returns
    -------
    pandas.DataFrame
        One row per controller, level and replicate: controller, sigma, sigma_rate (the
        standard deviation of the rate noise, ``sqrt(2) sigma / Ts`` when differenced), replicate,
        status (step_status or fourier_status), fod (step only, inf otherwise), rms_link1/2
        (true angle error, rad), max_link1/2, u_rms_link1/2 (N m), over the window.
    """
    s = finite_array("sigmas", sigmas)
    if s.ndim != 1 or s.size == 0 or np.any(s < 0.0):
        raise ValueError(f"sigmas must be a non-empty 1-D array of numbers >= 0; got {sigmas!r}")
    if rates not in ("white", "differenced"):
        raise ValueError(f"rates must be 'white' or 'differenced'; got {rates!r}")
    rate_ratio = nonnegative_scalar("rate_ratio", rate_ratio)
    if rates == "differenced" and rate_ratio != 0.0:
        raise ValueError(f"rate_ratio must be 0 with rates='differenced' (the rate noise follows from sigma); "
                         f"got {rate_ratio}")
    replicates = positive_int("replicates", replicates)
    controllers = _controllers(controllers)
    ref, duration = _reference(reference, protocol)
    after = _tail_start("window", window, duration, protocol)
    sig = np.repeat(s, replicates)
    if rates == "white":
        noise = MeasurementNoise(np.c_[sig, sig, rate_ratio * sig, rate_ratio * sig], seed=seed)
        sig_rate = rate_ratio * sig
    else:
        noise = DifferencedNoise(np.c_[sig, sig], Ts=protocol.Ts, seed=seed)
        sig_rate = np.sqrt(2.0) * sig / protocol.Ts
    frames = []
    for name in controllers:
        ctrl = design_controller(designs, name, protocol, sig.size)
        resp = closed_loop(ctrl, protocol.plant(), ref, duration, noise=noise)
        frames.append(_tail_frame(resp, protocol, reference, after, {
            "controller": name, "sigma": sig, "sigma_rate": sig_rate,
            "replicate": np.tile(np.arange(replicates), s.size)}))
    return pd.concat(frames, ignore_index=True)


def _tail_frame(resp: Response, protocol: Protocol, reference: str, after: float, labels: dict) -> pd.DataFrame:
    cols = dict(labels)
    if reference == "step":
        sc = _step_columns(resp, protocol)
        cols["status"], cols["fod"] = sc["step_status"], sc["fod"]
    else:
        cols["status"] = _stopped_status(resp, "tracking")
        cols["fod"] = np.full(len(resp), np.inf)
    rms, peak = _window_rms(resp, after)
    keep = resp.t[:-1] >= after - 1e-9
    u_rms = np.sqrt((resp.u[:, keep] ** 2).mean(axis=1))
    for j in range(2):
        cols[f"rms_link{j + 1}"] = rms[:, j]
    for j in range(2):
        cols[f"max_link{j + 1}"] = peak[:, j]
    for j in range(2):
        cols[f"u_rms_link{j + 1}"] = np.where(resp.stopped, np.inf, u_rms[:, j])
    return pd.DataFrame(cols)


def disturbance_study(designs: pd.DataFrame, protocol: Protocol, amplitudes, *, at: float = 1.0,
                      reference: str = "step", window: float = 1.0, controllers=ROBUSTNESS_CONTROLLERS) -> pd.DataFrame:
    """Each controller on the nominal plant with a step load torque from ``at`` seconds on.

    The load (:class:`~tsompc.disturbances.StepTorque`) acts on both joints; all
    amplitudes run as one population per controller.  The deviation is the difference
    between the loaded and the unloaded response of the same controller.

    Parameters
    ----------
    designs, protocol
        As for :func:`robustness_cells`.
    amplitudes : array_like, shape (n,) or (n, 2)
        Load torques in N m, the same on both joints or one per joint.
    at : float, optional
        Onset in s, >= 0 and before the end of the run (default 1.0; 0 is a constant bias).
    reference : {"step", "fourier"}, optional
    window : float, optional
        The offset is the mean deviation over the last ``window`` seconds (default 1.0), at
        least ``protocol.Ts`` and at most the run's duration.
    controllers : sequence of str, optional
        Names in ``designs`` (default :data:`ROBUSTNESS_CONTROLLERS`).

    Returns
    -------
    pandas.DataFrame
        One row per controller and amplitude: controller, load_link1/2 (N m), status, fod
        (step only), peak_dev_link1/2 (largest ``|q - q_unloaded|`` from ``at`` on, rad),
        offset_link1/2 (mean ``q_unloaded - q`` over the window, rad), u_rms_link1/2 over the window.
    """
    A = finite_array("amplitudes", amplitudes)
    if A.ndim == 1:
        A = np.c_[A, A]
    if A.ndim != 2 or A.shape[1] != 2 or A.shape[0] == 0:
        raise ValueError(f"amplitudes must be (n,) or (n, 2) torques in N m; got shape {np.shape(amplitudes)}")
    controllers = _controllers(controllers)
    ref, duration = _reference(reference, protocol)
    at = nonnegative_scalar("at", at)
    if at >= duration:
        raise ValueError(f"at must be before the end of the run, {duration} s; got {at}")
    after = _tail_start("window", window, duration, protocol)
    load = StepTorque(A, at=at)
    frames = []
    for name in controllers:
        ctrl = design_controller(designs, name, protocol, A.shape[0])
        plant = protocol.plant()
        base = closed_loop(ctrl, plant, ref, duration)
        resp = closed_loop(ctrl, plant, ref, duration, disturbance=load)
        df = _tail_frame(resp, protocol, reference, after, {"controller": name, "load_link1": A[:, 0],
                                                            "load_link2": A[:, 1]})
        dev = base.q - resp.q
        on = resp.t >= at - 1e-9
        tail = resp.t >= after - 1e-9
        bad = np.asarray(resp.stopped | base.stopped)[:, None]
        peak = np.where(bad, np.inf, np.abs(dev[:, on]).max(axis=1))
        offset = np.where(bad, np.inf, dev[:, tail].mean(axis=1))
        for j in range(2):
            df[f"peak_dev_link{j + 1}"] = peak[:, j]
        for j in range(2):
            df[f"offset_link{j + 1}"] = offset[:, j]
        frames.append(df.drop(columns=[c for c in df if c.startswith(("rms_", "max_"))]))
    return pd.concat(frames, ignore_index=True)


# ------------------------------------------------------------------------------------------
# §4.4: the nominal TSO-MPC on plants with link-length or link-mass errors (Figures 6-7)
def robustness(designs: pd.DataFrame, protocol: Protocol) -> dict[tuple[str, str], Response]:
    """§4.4: the nominal TSO-MPC on plants with link-length or link-mass errors (Figures 6-7).

    For each parameter (``"length"``, ``"mass"``) and reference (``"step"``,
    ``"fourier"``) one population of three loops: the nominal plant, and the plant with
    that parameter scaled by ``1 + e`` and ``1 - e`` (``e = protocol.robustness_error``)
    while the controller keeps the nominal model.

    Returns
    -------
    dict
        ``(parameter, reference) -> Response`` of three loops, in the order of
        :func:`robustness_cases`.
    """
    X = design_params(designs, "TSO-MPC")
    out = {}
    for parameter in ("length", "mass"):
        arms = [TwoLinkArm().perturbed(**{f"{parameter}_error": e}) for e in robustness_cases(protocol)]
        plant = Plant(arms, Ts=protocol.Ts, integrator=protocol.integrator)
        ctrl = protocol.mpc(np.repeat(X, len(arms), axis=0))
        for ref_name, ref, dur in (("step", step(), protocol.duration),
                                   ("fourier", fourier(**protocol.fourier), protocol.trajectory_duration)):
            out[(parameter, ref_name)] = closed_loop(ctrl, plant, ref, dur)
    return out


def robustness_cases(protocol: Protocol) -> tuple[float, float, float]:
    """The relative plant errors of §4.4: ``(0, +e, -e)``."""
    e = protocol.robustness_error
    return (0.0, e, -e)


def robustness_scan(designs: pd.DataFrame, protocol: Protocol, errors=None, where: str = "plant") -> pd.DataFrame:
    """Unit-step FoD, settling, overshoot and divergence of TSO-MPC against a range of errors.

    Parameters
    ----------
    designs : DataFrame
        Holds a ``"TSO-MPC"`` row with the parameters (the first is used).
    protocol : Protocol
    errors : array_like, optional
        Relative errors of the lengths or masses, each in (-1, 1) (default -0.5 to 0.5
        in steps of 0.05).
    where : {"plant", "model"}, optional
        Which side carries the error: the plant, with the controller keeping the nominal
        model (default, §4.4 as this book reads it), or the controller's model, with the
        nominal plant.

    Returns
    -------
    pandas.DataFrame
        One row per parameter (``"length"``, ``"mass"``) and error: where, diverged,
        fod, ts_link1/2, os_link1/2 (%), ess_link1/2.
    """
    if where not in ("plant", "model"):
        raise ValueError(f"where must be 'plant' or 'model'; got {where!r}")
    errors = np.round(np.linspace(-0.5, 0.5, 21), 12) if errors is None else np.asarray(errors, dtype=float)
    if errors.ndim != 1 or errors.size == 0 or not np.all((errors > -1.0) & (errors < 1.0)):
        raise ValueError(f"errors must be a non-empty 1-D array of numbers in (-1, 1); got {errors!r}")
    X = design_params(designs, "TSO-MPC")
    rows = []
    for parameter in ("length", "mass"):
        arms = [TwoLinkArm().perturbed(**{f"{parameter}_error": float(e)}) for e in errors]
        if where == "plant":
            ctrl, plant = protocol.mpc(np.repeat(X, errors.size, axis=0)), protocol.plant(arms)
        else:
            ctrl, plant = protocol.mpc(np.repeat(X, errors.size, axis=0), arm=arms), protocol.plant()
        resp = closed_loop(ctrl, plant, step(), protocol.duration)
        m = measure(resp, protocol)
        J = demerit(resp, protocol, m)
        for i, e in enumerate(errors):
            rows.append({"parameter": parameter, "where": where, "error": float(e), "diverged": bool(resp.diverged[i]),
                         "failed": bool(resp.failed[i]),
                         "fod": J[i], "ts_link1": m.settling_time[i, 0], "ts_link2": m.settling_time[i, 1],
                         "os_link1": m.overshoot[i, 0], "os_link2": m.overshoot[i, 1],
                         "ess_link1": m.steady_state_error[i, 0], "ess_link2": m.steady_state_error[i, 1]})
    return pd.DataFrame(rows)


def robustness_summary(rob: dict, protocol: Protocol) -> pd.DataFrame:
    """Per parameter, error and joint: step settling time, overshoot, steady-state error and
    FoD, and the Fourier run's largest error after ``protocol.transient`` and final error."""
    rows = []
    for parameter in ("length", "mass"):
        st, fo = rob[(parameter, "step")], rob[(parameter, "fourier")]
        m = measure(st, protocol)
        J = demerit(st, protocol, m)
        for p, e in enumerate(robustness_cases(protocol)):
            tr = tracking_summary(select_loops(fo, [p]), after=protocol.transient)
            for j in range(2):
                rows.append({"parameter": parameter, "error": e, "joint": j + 1,
                             "step_ts": m.settling_time[p, j], "step_os": m.overshoot[p, j],
                             "step_ess": m.steady_state_error[p, j], "step_fod": J[p],
                             "step_diverged": bool(st.diverged[p]), "step_failed": bool(st.failed[p]),
                             "fourier_max_abs_error": tr["max_abs_error"][j], "fourier_final_error": tr["final_error"][j],
                             "fourier_diverged": bool(fo.diverged[p]), "fourier_failed": bool(fo.failed[p])})
    return pd.DataFrame(rows)


def robustness_frame(rob: dict, protocol: Protocol) -> pd.DataFrame:
    """The responses of :func:`robustness` as one tidy frame (figure, parameter, error, reference, ...)."""
    frames = []
    for (parameter, ref_name), resp in rob.items():
        for p, e in enumerate(robustness_cases(protocol)):
            frames.append(response_frame(select_loops(resp, [p]), figure=6 if parameter == "length" else 7,
                                         parameter=parameter, error=e, reference=ref_name))
    return pd.concat(frames, ignore_index=True)


def stopped_values(table: pd.DataFrame) -> dict:
    """The values of a robustness table (:func:`robustness_summary` or :func:`robustness_scan`) that come
    from a loop that diverged or stopped on a solver failure: ``{column: boolean row mask}``.  A diverging
    loop amplifies round-off, so the reproducibility contract never counts them as well-conditioned
    (:func:`tsompc.reproducibility.conditioning`)."""
    masks = {}
    for prefix in ("step_", "fourier_", ""):
        flags = [f"{prefix}diverged", f"{prefix}failed"]
        if not all(f in table.columns for f in flags):
            continue
        stopped = (table[flags[0]].astype(bool) | table[flags[1]].astype(bool)).to_numpy()
        for c in table.columns:
            if (c.startswith(prefix) if prefix else not c.startswith(("step_", "fourier_"))) and c not in flags:
                masks[c] = stopped
    return masks
