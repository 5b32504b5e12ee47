"""Reference models for model reference adaptive control.

``xm' = Am xm + Bm r`` with a Hurwitz ``Am``. The Lyapunov matrix ``P`` solves
``Am' P + P Am = -N`` for a chosen symmetric positive definite ``N`` (identity by default).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov

from .validation import ConfigError, as_matrix, check_hurwitz, check_positive_definite

__all__ = ["ReferenceModel", "zoh_discretize"]


def zoh_discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization of ``xdot = A x + B u`` over ``dt``.

    Returns ``(Phi, Gamma)`` with ``x(t + dt) = Phi x(t) + Gamma u(t)`` for ``u`` held
    constant over the step.
    """
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


@dataclass(frozen=True)
class ReferenceModel:
    """A stable reference model ``xm' = Am xm + Bm r``.

    Parameters
    ----------
    Am : array_like, shape (n, n)
        Hurwitz state matrix.
    Bm : array_like, shape (n, m), optional
        Input matrix; required for the unknown-B adaptive law, which adapts along ``Bm``.
    N : array_like, shape (n, n), optional
        Right-hand side of the Lyapunov equation (identity by default).
    xm0 : array_like, shape (n,), optional
        Initial state of the reference model (the origin by default).
    """

    Am: np.ndarray
    Bm: np.ndarray | None = None
    N: np.ndarray | None = None
    xm0: np.ndarray | None = None
    P: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        Am = as_matrix(self.Am, "Am")
        n = Am.shape[0]
        if Am.shape[1] != n:
            raise ConfigError(f"Am must be square, got {Am.shape[0]}x{Am.shape[1]}")
        check_hurwitz(Am, "Am")
        Bm = None if self.Bm is None else as_matrix(self.Bm, "Bm", (n, None))
        N = np.eye(n) if self.N is None else check_positive_definite(as_matrix(self.N, "N"), "N")
        if N.shape != (n, n):
            raise ConfigError(f"N must be {n}x{n}")
        xm0 = np.zeros(n) if self.xm0 is None else np.array(self.xm0, dtype=float).reshape(n)
        P = solve_continuous_lyapunov(Am.T, -N)
        P = 0.5 * (P + P.T)
        object.__setattr__(self, "Am", Am)
        object.__setattr__(self, "Bm", Bm)
        object.__setattr__(self, "N", N)
        object.__setattr__(self, "xm0", xm0)
        object.__setattr__(self, "P", P)

    @property
    def n_states(self) -> int:
        """Dimension of the reference state."""
        return self.Am.shape[0]
