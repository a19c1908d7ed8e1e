"""The ask/tell interface shared by every optimizer, and the result it returns.

    opt = TSO(lb, ub, n_agents=30, n_iter=50, seed=0)
    while not opt.stop():
        X = opt.ask()            # (m, d) candidates, always inside [lb, ub]
        opt.tell(X, f(X))        # f: (m, d) -> (m,), one call per batch
    res = opt.result             # res.x, res.f, res.history, res.n_evals

or in one call ``res = opt.optimize(f)``. The objective is *population-vectorised*:
it receives a whole batch of candidates as an (m, d) array and returns m values, so
a population of closed loops can be simulated together.

Conventions shared by all optimizers (modelled on pycma's ``OOOptimizer`` and on
nevergrad's split into public bookkeeping and private hooks):

* **Randomness** -- one ``numpy.random.Generator`` made from ``seed`` is the only
  source of randomness; the same seed gives the same candidates, bit for bit.
* **Bounds** -- every candidate returned by :meth:`Optimizer.ask` lies in
  ``[lb, ub]`` (the algorithms clip where their authors' code clips, and the base
  class clips once more, which is a no-op for them). A NaN or infinite candidate
  is never repaired: :meth:`Optimizer.ask` raises ``RuntimeError``. Algorithm
  parameters are checked when the optimizer is made (:func:`check_param`).
* **Budget** -- ``n_iter`` iterations of the algorithm. An iteration may need one
  or several batches (HHO's rapid dives, Mayfly's mating); what an iteration costs
  in evaluations is documented by each class, and ``n_evals`` counts every row that
  was actually evaluated.  :meth:`Optimizer.optimize` also takes ``max_evals``, a cap
  on objective evaluations: the batch that would cross it is evaluated on its first
  rows only, so the run spends exactly ``min(max_evals, schedule)`` evaluations and its
  best is the best among the first ``max_evals`` evaluations of the uncapped run with
  the same seed.
* **Non-finite values** -- NaN, +inf and -inf returned by the objective are all
  replaced by +inf, the worst value, before the algorithm sees them (a diverged
  closed loop is simply the worst candidate). ``result.n_nonfinite`` counts them.
* **Best so far** -- ``result.x`` / ``result.f`` is the best point over *all*
  evaluations (strict ``<``, so the first of equal values is kept); an algorithm's
  internal leader may follow its own rule (see each class).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import OptimizeResult

from .._validation import positive_int

__all__ = ["Optimizer", "OptimizeResult", "check_bounds", "check_param", "make_rng"]


def check_bounds(lb, ub) -> tuple[np.ndarray, np.ndarray]:
    """Return ``lb, ub`` as 1-D float arrays, or raise ``ValueError``.

    Both must be 1-D, of the same length >= 1, finite, with ``lb < ub`` in every
    coordinate.
    """
    lo = np.asarray(lb, dtype=float)
    hi = np.asarray(ub, dtype=float)
    if lo.ndim != 1 or lo.size == 0:
        raise ValueError(f"lb must be a 1-D array with at least one entry; got shape {lo.shape}")
    if hi.shape != lo.shape:
        raise ValueError(f"lb and ub must have the same shape; got lb {lo.shape} and ub {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
        raise ValueError("lb and ub must be finite (no NaN or inf)")
    bad = np.flatnonzero(lo >= hi)
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"lb must be < ub in every coordinate; got lb[{i}] = {lo[i]} >= ub[{i}] = {hi[i]}")
    return lo, hi


def check_param(name: str, value, low: float = -np.inf, high: float = np.inf, *,
                low_open: bool = False, high_open: bool = False) -> float:
    """Return the algorithm parameter ``value`` as a float, or raise ``ValueError``.

    ``value`` must be a finite real number in the interval from ``low`` to ``high``
    (closed unless ``low_open`` / ``high_open``); the message names ``name`` and
    the interval, e.g. ``k must be a finite number in [0, inf); got nan``.
    """
    interval = (("(" if low_open or low == -np.inf else "[") + f"{low:g}, {high:g}"
                + (")" if high_open or high == np.inf else "]"))
    message = f"{name} must be a finite number in {interval}; got {value!r}"
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(message)
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(message) from None
    if (not np.isfinite(v) or v < low or v > high
            or (low_open and v == low) or (high_open and v == high)):
        raise ValueError(message)
    return v


def make_rng(seed) -> np.random.Generator:
    """Return a ``numpy.random.Generator`` from an int >= 0 or a Generator (used as is)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0 or a numpy.random.Generator; got {seed!r}")
    return np.random.default_rng(int(seed))


class Optimizer:
    """Base class: bookkeeping, validation and the ask/tell protocol.

    Subclasses implement two hooks: ``_ask()`` returns the next batch of
    candidates (an (m, d) array, m >= 1), and ``_tell(X, f)`` receives their
    sanitised values and returns True when it completes an iteration of the
    algorithm.

    Parameters
    ----------
    lb, ub : array_like, shape (d,)
        Box bounds, ``lb < ub`` in every coordinate.
    n_agents : int, optional
        Population size (search agents), at least 2. Default 30 (the paper's §4.1).
    n_iter : int, optional
        Iterations of the algorithm, at least 1. Default 50 (the paper's §4.1).
    seed : int or numpy.random.Generator, optional
        Seed of the only random generator used. Default 0.

    Attributes
    ----------
    nit : int
        Completed iterations.
    n_evals : int
        Objective values received so far (rows of all told batches).
    """

    #: Registry name, e.g. ``"tso"``.
    name = "base"
    #: Smallest population the algorithm accepts.
    min_agents = 2

    def __init__(self, lb, ub, n_agents: int = 30, n_iter: int = 50, seed=0):
        self.lb, self.ub = check_bounds(lb, ub)
        self.dim = self.lb.size
        self.n_agents = positive_int("n_agents", n_agents, minimum=self.min_agents)
        self.n_iter = positive_int("n_iter", n_iter, minimum=1)
        self.rng = make_rng(seed)
        self.nit = 0
        self.n_evals = 0
        self.n_nonfinite = 0
        self.x_best: np.ndarray | None = None
        self.f_best = np.inf
        self._history: list[float] = []
        self._history_nfev: list[int] = []
        self._pending: np.ndarray | None = None
        self._finished = False  # set by subclasses whose library driver stops by itself
        self._message = ""
        self._stopped_by: dict = {}  # set by optimize(): {"max_evals": n} or {"callback": True}

    # -- public protocol ------------------------------------------------------------
    def ask(self) -> np.ndarray:
        """Return the next batch of candidates, an (m, d) array inside ``[lb, ub]``.

        Raises ``RuntimeError`` if the previous batch was not told, the budget is
        exhausted, or the algorithm produced a non-finite (NaN or infinite)
        candidate -- never repaired, since that is a bug or an invalid setting.
        """
        if self._pending is not None:
            raise RuntimeError("ask() called twice: tell() the values of the previous batch first")
        if self.stop():
            raise RuntimeError("the optimizer has stopped (see stop()); no more candidates")
        X = self._ask()
        if self._finished:  # a library driver may end while asked for a batch
            raise RuntimeError("the optimizer has stopped (see stop()); no more candidates")
        X = np.asarray(X, dtype=float)
        self._check_finite(X)
        X = np.clip(X, self.lb, self.ub)
        self._pending = X
        return X.copy()

    def tell(self, X, f) -> None:
        """Report the objective values ``f`` (shape (m,)) of the batch ``X`` just asked.

        Non-finite values are replaced by +inf (the worst). Raises ``ValueError``
        if ``X`` is not the asked batch or ``f`` has the wrong shape.
        """
        if self._pending is None:
            raise RuntimeError("tell() called without a pending ask()")
        X = np.asarray(X, dtype=float)
        if X.shape != self._pending.shape or not np.array_equal(X, self._pending, equal_nan=True):
            raise ValueError("X must be the batch returned by the last ask() (same shape and values)")
        values = self._record(X, f)
        X = self._pending
        self._pending = None
        if self._tell(X, values):
            self.nit += 1
            self._history.append(self.f_best)
            self._history_nfev.append(self.n_evals)

    def stop(self) -> dict:
        """Return the termination conditions met (an empty dict, i.e. False, while running)."""
        if self.nit >= self.n_iter:
            return {"n_iter": self.n_iter}
        if self._finished:
            return {"finished": self._message or "the library driver stopped"}
        return dict(self._stopped_by)

    @property
    def result(self) -> OptimizeResult:
        """The result so far, an ``OptimizeResult`` (a dict with attribute access).

        Fields: ``x`` best point, ``f`` (= ``fun``) its value, ``history`` best-so-far
        value after each completed iteration, ``history_nfev`` evaluations made by
        then, ``n_evals`` (= ``nfev``) evaluations made, ``nit`` iterations,
        ``n_nonfinite`` non-finite values replaced by +inf, ``success`` (True when
        the iteration budget was completed and a finite value found), ``message``,
        ``name`` the optimizer.
        """
        done = self.nit >= self.n_iter
        finite = bool(np.isfinite(self.f_best))
        if done:
            message = f"completed {self.nit} iterations"
        elif "max_evals" in self._stopped_by:
            message = (f"stopped after max_evals = {self._stopped_by['max_evals']} evaluations "
                       f"({self.nit} of {self.n_iter} iterations completed)")
        elif "callback" in self._stopped_by:
            message = f"stopped by the callback after {self.nit} of {self.n_iter} iterations"
        elif self._finished:
            message = f"stopped after {self.nit} of {self.n_iter} iterations: {self._message}"
        else:
            message = f"running: {self.nit} of {self.n_iter} iterations"
        if not finite:
            message += "; no finite objective value was found"
        x = self.x_best.copy() if self.x_best is not None else np.full(self.dim, np.nan)
        return OptimizeResult(
            x=x, f=self.f_best, fun=self.f_best,
            history=np.array(self._history), history_nfev=np.array(self._history_nfev, dtype=int),
            n_evals=self.n_evals, nfev=self.n_evals, nit=self.nit, n_nonfinite=self.n_nonfinite,
            success=(done or self._finished or bool(self._stopped_by)) and finite, message=message,
            name=self.name,
        )

    def optimize(self, fun, max_evals: int | None = None, callback=None) -> OptimizeResult:
        """Run ``ask``/``tell`` with ``fun`` until :meth:`stop`; return :attr:`result`.

        Parameters
        ----------
        fun : callable
            Maps an (m, d) array to m values.
        max_evals : int, optional
            Cap on objective evaluations, counted from the start of the run (>= 1; default
            None: the algorithm's whole schedule).  The batch that would cross the cap is
            passed to ``fun`` on its first ``max_evals - n_evals`` rows only, those values
            enter the best-so-far, and the run stops there (the algorithm never sees the
            cut batch; :meth:`stop` reports ``{"max_evals": max_evals}``).  The result is
            then the best among the first ``max_evals`` evaluations of the uncapped run with
            the same seed (first of equal values, NaN and inf as +inf), and ``n_evals`` is
            ``max_evals``; a schedule shorter than the cap ends as without it, with fewer
            evaluations.  ``history`` lists completed iterations only.
        callback : callable, optional
            Called as ``callback(result)`` with :attr:`result` after every batch told (the
            cut batch included); returning True stops the run (:meth:`stop` reports
            ``{"callback": True}``).

        Returns
        -------
        OptimizeResult
            As :attr:`result`.

        Raises
        ------
        ValueError
            If ``max_evals`` is not an integer >= 1, ``callback`` is not callable, or ``fun``
            returns the wrong number of values.
        """
        if max_evals is not None:
            max_evals = positive_int("max_evals", max_evals)
            if self.n_evals >= max_evals:
                raise ValueError(f"max_evals must exceed the {self.n_evals} evaluations already made; "
                                 f"got {max_evals}")
        if callback is not None and not callable(callback):
            raise ValueError(f"callback must be callable or None; got {type(callback).__name__}")
        try:
            while not self.stop():
                X = self.ask()
                left = None if max_evals is None else max_evals - self.n_evals
                if left is not None and X.shape[0] > left:
                    self._tell_cut(X[:left], fun(X[:left].copy()))
                    self._stopped_by = {"max_evals": max_evals}
                else:
                    self.tell(X, fun(X))
                    if max_evals is not None and self.n_evals >= max_evals and not self.stop():
                        self._stopped_by = {"max_evals": max_evals}
                if callback is not None and callback(self.result) is True and not self.stop():
                    self._stopped_by = {"callback": True}
        finally:
            self.close()
        return self.result

    def _tell_cut(self, X: np.ndarray, f) -> None:
        """Take the values of the first rows ``X`` of the pending batch into the best-so-far
        (not into the algorithm) and drop the batch: the end of a capped run."""
        self._record(X, f)
        self._pending = None

    def _record(self, X: np.ndarray, f) -> np.ndarray:
        """Count the values ``f`` of the rows ``X`` (non-finite as +inf) into the evaluations and the
        best-so-far (first of equal values); return them."""
        values = _as_values(f, X.shape[0])
        bad = ~np.isfinite(values)
        if bad.any():
            values = np.where(bad, np.inf, values)
            self.n_nonfinite += int(bad.sum())
        self.n_evals += values.size
        i = int(np.argmin(values))
        if self.x_best is None or values[i] < self.f_best:
            self.x_best = X[i].copy()
            self.f_best = float(values[i])
        return values

    def close(self) -> None:
        """Release resources (a library driver's thread); a no-op for most optimizers."""

    # -- hooks ------------------------------------------------------------------------
    def _ask(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _tell(self, X: np.ndarray, f: np.ndarray) -> bool:  # pragma: no cover - abstract
        raise NotImplementedError

    # -- helpers for subclasses ---------------------------------------------------------
    def _uniform(self, n: int) -> np.ndarray:
        """n points drawn uniformly in the box."""
        return self.lb + (self.ub - self.lb) * self.rng.random((n, self.dim))

    def _clip(self, X: np.ndarray) -> np.ndarray:
        """``X`` clipped to the box; a NaN or inf in ``X`` raises instead of being clipped."""
        self._check_finite(X)
        return np.clip(X, self.lb, self.ub)

    def _check_finite(self, X: np.ndarray) -> None:
        bad = ~np.isfinite(X)
        if bad.any():
            raise RuntimeError(f"{type(self).__name__} produced {int(bad.sum())} non-finite candidate "
                               f"coordinate(s) (NaN or inf) in iteration {self.nit}; its parameters or "
                               "the bounds make the update overflow")

    @property
    def _progress(self) -> float:
        """Fraction of the iteration budget completed, ``nit / n_iter`` (the ``t / T`` of the papers)."""
        return self.nit / self.n_iter

    def __repr__(self) -> str:
        return (f"{type(self).__name__}(dim={self.dim}, n_agents={self.n_agents}, "
                f"n_iter={self.n_iter}, nit={self.nit}, n_evals={self.n_evals})")


def _as_values(f, m: int) -> np.ndarray:
    """The objective's output as a float array of shape (m,), or ``ValueError``."""
    try:
        values = np.asarray(f, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"the objective must return {m} numbers; got {type(f).__name__}") from None
    if values.shape != (m,):
        raise ValueError(f"the objective must return an array of shape ({m},) for a batch of {m} "
                         f"candidates; got shape {values.shape}")
    return values
