"""The LPV form of the arm (Eq 2) and its discretisation (Eq 3).

    A, B = lpv_matrices(arm, x)                    # Eq 2, frozen at the scheduling point x
    Ad, Bd = discretize(A, B, Ts=0.01)             # Eq 3, exact zero-order hold
    Ad, Bd = discretize(A, B, 0.01, method="paper")  # Eq 3 as printed: Bd = A^+ (e^{Ts A} - I) B

With ``x = [q, qd]`` the arm of Eq 1 is ``xdot = A(p) x + B(p) u`` with
``A = [[0, I], [0, -D^-1 C]]`` and ``B = [[0], [D^-1]]``; the scheduling parameter
``p`` is the state itself (D depends on q2, C on q2 and qd).

``A`` is always singular (its first two columns are zero), so the paper's
``Bd = A^+ (e^{Ts A} - I) B`` is not the zero-order-hold input matrix: at rest it
drops the ``Ts^2 / 2 D^-1`` term by which a held torque moves the angles within a
sample.  The exact ZOH discretisation is the default; the printed formula and the
literal reading of the sentence after it (A^+ the pseudo-inverse of A_d) are kept
as named methods so that the book can show what each changes.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from ._validation import finite_array, positive_scalar
from .arm import TwoLinkArm

__all__ = ["lpv_matrices", "discretize", "DISCRETIZATIONS", "DISCRETIZATION_WORDS", "output_matrix"]

#: Names accepted by :func:`discretize`.
DISCRETIZATIONS = ("zoh", "paper", "paper-pinv-Ad", "euler")
#: The readers' names of :data:`DISCRETIZATIONS`, for tables.
DISCRETIZATION_WORDS = {"zoh": "exact hold", "paper": "Eq 3 as printed", "paper-pinv-Ad": "Eq 3 read literally",
                        "euler": "forward Euler"}


def lpv_matrices(arm: TwoLinkArm, x) -> tuple[np.ndarray, np.ndarray]:
    """Continuous LPV matrices ``A(p), B(p)`` of Eq 2 frozen at the state ``x``.

    Parameters
    ----------
    arm : TwoLinkArm
    x : array_like, shape (..., 4)
        Scheduling state ``[q1, q2, qd1, qd2]``.

    Returns
    -------
    A : ndarray, shape (..., 4, 4)
    B : ndarray, shape (..., 4, 2)
    """
    x = finite_array("x", x, (4,))
    D = arm.inertia(x[..., :2])
    C = arm.coriolis(x[..., :2], x[..., 2:])
    Dinv = np.linalg.inv(D)
    lead = x.shape[:-1]
    A = np.zeros(lead + (4, 4))
    A[..., 0, 2] = A[..., 1, 3] = 1.0
    A[..., 2:, 2:] = -Dinv @ C
    B = np.zeros(lead + (4, 2))
    B[..., 2:, :] = Dinv
    return A, B


def output_matrix() -> np.ndarray:
    """Output matrix of Eq 2, ``y = q``: ``[I, 0]`` (2 x 4). The paper prints its transpose."""
    return np.hstack([np.eye(2), np.zeros((2, 2))])


def discretize(A, B, Ts: float, method: str = "zoh") -> tuple[np.ndarray, np.ndarray]:
    """Discrete matrices ``Ad, Bd`` of Eq 3 for a sample ``Ts``.

    Parameters
    ----------
    A : array_like, shape (..., n, n)
    B : array_like, shape (..., n, m)
    Ts : float
        Sampling period in s, > 0.
    method : {"zoh", "paper", "paper-pinv-Ad", "euler"}, optional
        ``"zoh"`` (default): exact zero-order hold, ``Ad = e^{Ts A}``,
        ``Bd = int_0^Ts e^{s A} ds B``, from the exponential of ``[[A, B], [0, 0]] Ts``.
        ``"paper"``: Eq 3 as printed, ``Bd = pinv(A) (e^{Ts A} - I) B``.
        ``"paper-pinv-Ad"``: the sentence after Eq 3 taken literally,
        ``Bd = pinv(Ad) (Ad - I) B``.  ``"euler"``: ``Ad = I + Ts A``, ``Bd = Ts B``.
        All share ``Ad = e^{Ts A}`` except ``"euler"``.

    Returns
    -------
    Ad : ndarray, shape (..., n, n)
    Bd : ndarray, shape (..., n, m)
    """
    A = finite_array("A", A)
    B = finite_array("B", B)
    Ts = positive_scalar("Ts", Ts)
    if A.ndim < 2 or A.shape[-1] != A.shape[-2]:
        raise ValueError(f"A must be square in its last two axes; got shape {A.shape}")
    if B.ndim < 2 or B.shape[-2] != A.shape[-1]:
        raise ValueError(f"B must have {A.shape[-1]} rows; got shape {B.shape}")
    if method not in DISCRETIZATIONS:
        raise ValueError(f"method must be one of {DISCRETIZATIONS}; got {method!r}")
    n, m = A.shape[-1], B.shape[-1]
    lead = np.broadcast_shapes(A.shape[:-2], B.shape[:-2])
    A = np.broadcast_to(A, lead + (n, n))
    B = np.broadcast_to(B, lead + (n, m))
    if method == "euler":
        return np.eye(n) + Ts * A, Ts * B
    if method == "zoh":
        M = np.zeros(lead + (n + m, n + m))
        M[..., :n, :n] = A
        M[..., :n, n:] = B
        E = scipy.linalg.expm(Ts * M)
        return E[..., :n, :n].copy(), E[..., :n, n:].copy()
    Ad = scipy.linalg.expm(Ts * A)
    P = np.linalg.pinv(A) if method == "paper" else np.linalg.pinv(Ad)
    return Ad, P @ (Ad - np.eye(n)) @ B
