"""Reference models for model reference adaptive control.

``xm' = Am xm + Bm r`` with a Hurwitz ``Am``. The Lyapunov matrix ``P`` solves
``Am' P + P Am = -N`` for a chosen symmetric positive definite ``N`` (identity by default).

For a plant with a Lipschitz perturbation of known constant ``alpha`` (seed Ch. 5) the
reference model runs on ``Am + alpha I`` and ``P`` solves the Riccati equation
``Am' P + P Am + P^2 = -N - alpha^2 I`` instead (Eq. 5.11). It has a positive definite
stabilizing solution only when ``N + alpha^2 I`` is small against the robustness of ``Am``
(``||(N + alpha^2 I)^(1/2) (sI - Am)^-1||_inf < 1``); without a given ``N`` the largest
``N = nu I`` that works is found by bisection and half of it is used.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm, solve_continuous_are, solve_continuous_lyapunov

from ..checks import ConfigError, as_matrix, check_hurwitz, check_positive_definite

__all__ = ["ReferenceModel", "zoh_discretize", "lipschitz_riccati"]


def zoh_discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretization of ``xdot = A x + B u`` over ``dt``.

    Parameters
    ----------
    A, B : ndarray
        Continuous-time state and input matrices.
    dt : float
        Step length.

    Returns ``(Phi, Gamma)`` with ``x(t + dt) = Phi x(t) + Gamma u(t)`` for ``u`` held
    constant over the step.
    """
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def lipschitz_riccati(Am: np.ndarray, M: np.ndarray) -> np.ndarray | None:
    """Stabilizing solution of ``Am' P + P Am + P^2 + M = 0``, or ``None`` when there is none.

    Parameters
    ----------
    Am : ndarray
        Hurwitz state matrix of the reference model.
    M : ndarray
        Constant term, ``N + alpha^2 I``.

    Notes
    -----
    Solved as a Riccati equation with ``B = I`` and ``R = -I``; the solution is accepted when
    it is symmetric positive definite, ``Am + P`` is Hurwitz and the residual is small.
    """
    n = Am.shape[0]
    try:
        P = solve_continuous_are(Am, np.eye(n), M, -np.eye(n))
    except (ValueError, np.linalg.LinAlgError):
        return None
    P = 0.5 * (P + P.T)
    resid = np.abs(Am.T @ P + P @ Am + P @ P + M).max()
    if (
        not np.all(np.isfinite(P))
        or np.linalg.eigvalsh(P).min() <= 0
        or np.linalg.eigvals(Am + P).real.max() >= 0
        or resid > 1e-8 * max(1.0, np.abs(M).max())
    ):
        return None
    return P


def _largest_nu(Am: np.ndarray, alpha: float) -> float:
    """Supremum of ``nu`` for which ``N = nu I`` gives a solution (bisection), or 0."""
    n = Am.shape[0]
    eye = np.eye(n)
    lo, hi = 0.0, 1.0
    while lipschitz_riccati(Am, (hi + alpha**2) * eye) is not None and hi < 1e12:
        lo, hi = hi, 2 * hi
    if lo == 0.0 and lipschitz_riccati(Am, (1e-12 + alpha**2) * eye) is None:
        return 0.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if lipschitz_riccati(Am, (mid + alpha**2) * eye) is None:
            hi = mid
        else:
            lo = mid
    return lo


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
    alpha : float, optional
        Lipschitz constant of the plant's perturbation (0 for a linear plant). With
        ``alpha > 0`` the model runs on ``Am + alpha I`` and ``P`` solves Eq. 5.11.

    Raises
    ------
    ConfigError
        When ``Am`` (or ``Am + alpha I``) is not Hurwitz, or the Riccati equation of a Lipschitz
        model has no positive definite solution.
    """

    Am: np.ndarray
    Bm: np.ndarray | None = None
    N: np.ndarray | None = None
    xm0: np.ndarray | None = None
    alpha: float = 0.0
    P: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        Am = as_matrix(self.Am, "Am")
        n = Am.shape[0]
        if Am.shape[1] != n:
            raise ConfigError(f"Am must be square, got {Am.shape[0]}x{Am.shape[1]}")
        alpha = float(self.alpha)
        if not np.isfinite(alpha) or alpha < 0:
            raise ConfigError("alpha must be a finite number >= 0")
        check_hurwitz(Am + alpha * np.eye(n), "Am + alpha I" if alpha else "Am")
        Bm = None if self.Bm is None else as_matrix(self.Bm, "Bm", (n, None))
        N = None if self.N is None else check_positive_definite(as_matrix(self.N, "N"), "N")
        if N is not None and N.shape != (n, n):
            raise ConfigError(f"N must be {n}x{n}")
        xm0 = np.zeros(n) if self.xm0 is None else np.array(self.xm0, dtype=float).reshape(n)
        if alpha == 0:
            N = np.eye(n) if N is None else N
            P = solve_continuous_lyapunov(Am.T, -N)
            P = 0.5 * (P + P.T)
        else:
            if N is None:
                nu = _largest_nu(Am, alpha)
                if nu <= 0:
                    raise ConfigError(
                        f"the Riccati equation Am'P + P Am + P^2 = -N - alpha^2 I has no positive "
                        f"definite solution for any N: Am is not robust enough for alpha = "
                        f"{alpha:g} (choose a faster, better damped Am)"
                    )
                N = 0.5 * nu * np.eye(n)
            P = lipschitz_riccati(Am, N + alpha**2 * np.eye(n))
            if P is None:
                raise ConfigError(
                    "the Riccati equation Am'P + P Am + P^2 = -N - alpha^2 I has no positive "
                    "definite solution for the given N and alpha (try a smaller N)"
                )
        object.__setattr__(self, "Am", Am)
        object.__setattr__(self, "Bm", Bm)
        object.__setattr__(self, "N", N)
        object.__setattr__(self, "xm0", xm0)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "P", P)

    @property
    def n_states(self) -> int:
        """Dimension of the reference state."""
        return self.Am.shape[0]

    @property
    def A_run(self) -> np.ndarray:
        """The matrix the reference state runs on: ``Am + alpha I``."""
        return self.Am + self.alpha * np.eye(self.n_states)
