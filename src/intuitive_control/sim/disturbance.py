"""Process disturbances of a simulated plant: white noise that pushes the state (truth only).

The plant becomes ``dx = f(t, x, u) dt + S G dw``, with ``w`` a standard Wiener process of
dimension ``q``, ``G`` an ``n x q`` matrix (the identity by default) and ``S = diag(s)`` the
intensity of each state's increments per square root of a second. A
:class:`DisturbanceModel` is a factory like :class:`~.measurement.MeasurementModel`: each
call gives a fresh :class:`DisturbanceStream` with its own generator, drawn from
``numpy.random.SeedSequence(seed)``. The controller never sees the model nor its draws; it
only sees the state they push.

Linear plants are integrated exactly: over one sample interval ``h`` with the input held, the
state moves by ``Phi x + Gamma u + e`` with ``e ~ N(0, Qd)`` and
``Qd = int_0^h exp(A s) S G G' S exp(A' s) ds``, computed by Van Loan's method (1978, IEEE
TAC 23(3)): with ``M = [[-A, W], [0, A']] h`` and ``W = S G G' S``, ``expm(M) = [[., F12],
[0, F22]]`` and ``Qd = F22' F12``. Other plants take Euler-Maruyama increments
``S G sqrt(hs) N(0, I)`` after each Runge-Kutta substep of length ``hs`` (additive noise: the
scheme's strong order is one).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from ..checks import ConfigError

__all__ = ["DisturbanceModel", "DisturbanceStream", "discrete_covariance"]


def discrete_covariance(A: np.ndarray, W: np.ndarray, h: float) -> np.ndarray:
    """Covariance of the state increment over ``h`` of ``dx = A x dt + dv``, ``E dv dv' = W dt``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        Continuous-time state matrix.
    W : ndarray, shape (n, n)
        Intensity of the white noise (symmetric, positive semidefinite).
    h : float
        Interval length.

    Returns
    -------
    ndarray, shape (n, n)
        ``int_0^h exp(A s) W exp(A' s) ds`` (Van Loan's method), symmetrized.
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = W
    M[n:, n:] = A.T
    F = expm(M * h)
    Qd = F[n:, n:].T @ F[:n, n:]
    return (Qd + Qd.T) / 2


def _factor(C: np.ndarray) -> np.ndarray:
    """A square root ``L`` with ``L L' = C`` for a positive semidefinite ``C``."""
    w, V = np.linalg.eigh(C)
    return V * np.sqrt(np.clip(w, 0.0, None))


@dataclass(frozen=True)
class DisturbanceModel:
    """White process noise ``S G dw`` added to a simulated plant's dynamics.

    Parameters
    ----------
    intensity : ndarray, shape (n,)
        ``s``: standard deviation of each state's increment over one second, in the state's
        units per square root of a second (0 leaves a state undisturbed).
    G : ndarray, shape (n, q), optional
        How the ``q`` independent Wiener processes enter the states; the identity by default.
    seed : int
        Seed of the ``SeedSequence`` of the increments.
    """

    intensity: np.ndarray
    G: np.ndarray | None = field(default=None)
    seed: int = 0

    def __post_init__(self):
        s = np.asarray(self.intensity, dtype=float)
        if s.ndim != 1 or not np.all(np.isfinite(s)) or np.any(s < 0):
            raise ConfigError("disturbance intensity must be finite and >= 0 per state")
        G = np.eye(s.size) if self.G is None else np.asarray(self.G, dtype=float)
        if G.ndim != 2 or G.shape[0] != s.size or not np.all(np.isfinite(G)):
            raise ConfigError(f"disturbance G must be a finite matrix with {s.size} rows")
        object.__setattr__(self, "intensity", s)
        object.__setattr__(self, "G", G)

    @property
    def diffusion(self) -> np.ndarray:
        """``S G``, shape ``(n, q)``: the state's increments are ``S G dw``."""
        return self.intensity[:, None] * self.G

    def __call__(self) -> DisturbanceStream:
        """A fresh stream of increments with its own generator."""
        rng = np.random.default_rng(np.random.SeedSequence(self.seed))
        return DisturbanceStream(self.diffusion, rng)


class DisturbanceStream:
    """The increments of one run.

    Parameters
    ----------
    diffusion : ndarray, shape (n, q)
        ``S G``.
    rng : numpy.random.Generator
        The run's generator.
    """

    def __init__(self, diffusion: np.ndarray, rng: np.random.Generator):
        self._D = diffusion
        self._W = diffusion @ diffusion.T
        self._rng = rng
        # (A, h, factor, A's bytes) of the last linear plant: the same array object is not
        # compared again (the simulation passes a new array at a change, never alters one)
        self._exact: tuple[np.ndarray, float, np.ndarray, bytes] | None = None

    def increments(self, A, h: float, substeps: int) -> np.ndarray:
        """The increments to add over one sample interval.

        Parameters
        ----------
        A : ndarray or None
            The state matrix of a linear plant now (a plant whose ``A`` changes gets the
            covariance of its new ``A``: pass a new array, an array altered in place is not
            noticed); ``None`` for a nonlinear plant.
        h : float
            Sample interval.
        substeps : int
            Runge-Kutta substeps of a nonlinear plant.

        Returns
        -------
        ndarray
            Shape ``(1, n)`` for a linear plant (the exact increment of the whole interval,
            added after ``Phi x + Gamma u``), ``(substeps, n)`` otherwise (one per substep).
        """
        n = self._D.shape[0]
        if A is not None:
            exact = self._exact
            if (
                exact is None
                or exact[1] != h
                or (exact[0] is not A and exact[3] != np.asarray(A, dtype=float).tobytes())
            ):
                A = np.asarray(A, dtype=float)
                factor = _factor(discrete_covariance(A, self._W, h))
                exact = self._exact = (A, h, factor, A.tobytes())
            return (exact[2] @ self._rng.standard_normal(n))[None, :]
        q = self._D.shape[1]
        z = self._rng.standard_normal((substeps, q))
        return np.sqrt(h / substeps) * z @ self._D.T
