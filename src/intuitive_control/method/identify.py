"""Stage 3, Identify: the plant's matrices from learned Riccati solutions (seed Sec. 3.5, 4.4).

Each optimize phase ``i`` yields ``P_i`` and ``K_i`` satisfying the algebraic Riccati equation
``A'P_i + P_i A = P_i B R_i^-1 B'P_i - Q_i``. For a known (or estimated) ``B`` this is linear
in ``A``; with column-major ``vec`` and the commutation matrix ``Pi`` (``vec(A') = Pi vec(A)``)
::

    [(P_i kron I) Pi + (I kron P_i)] vec(A) = vec(P_i B R_i^-1 B'P_i - Q_i)      (Eq. 3.31)

One phase gives only ``n(n+1)/2`` independent equations (the equation is symmetric), so phases
are stacked into ``H vec(A) = Y`` and solved by least squares once ``rank(H) = n^2``
(Eq. 3.34). When ``B`` is unknown it is estimated first from ``K_i = R_i^-1 B'P_i`` as
``B_hat = mean_i P_i^-1 K_i' R_i`` (Eq. 4.35).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .windows import sym_from_reduced

__all__ = [
    "propagate_errors",
    "Identification",
    "commutation_matrix",
    "riccati_operator",
    "estimate_B",
    "identify",
]


def commutation_matrix(n: int) -> np.ndarray:
    """The ``n^2 x n^2`` permutation ``Pi`` with ``vec(M') = Pi vec(M)`` (column-major vec).

    Parameters
    ----------
    n : int
        Size of the square matrices.
    """
    Pi = np.zeros((n * n, n * n))
    for i in range(n):
        for j in range(n):
            # vec(M)[i + j n] = M[i, j];  vec(M')[j + i n] = M[i, j]
            Pi[j + i * n, i + j * n] = 1.0
    return Pi


def riccati_operator(P: np.ndarray) -> np.ndarray:
    """``H = (P kron I) Pi + (I kron P)``: the matrix of ``A -> A'P + P A`` on ``vec(A)``.

    Parameters
    ----------
    P : ndarray, shape (n, n)
        Symmetric matrix.
    """
    n = P.shape[0]
    eye = np.eye(n)
    return np.kron(P, eye) @ commutation_matrix(n) + np.kron(eye, P)


def estimate_B(
    P_list: Sequence[np.ndarray], K_list: Sequence[np.ndarray], R_list: Sequence[np.ndarray]
) -> np.ndarray:
    """``B_hat = mean_i P_i^-1 K_i' R_i`` (seed Eq. 4.35).

    Parameters
    ----------
    P_list, K_list, R_list : sequence of ndarray
        Learned cost matrices and gains, and the input weights of their phases.
    """
    ests = [np.linalg.solve(P, K.T @ R) for P, K, R in zip(P_list, K_list, R_list, strict=True)]
    return np.mean(ests, axis=0)


@dataclass(frozen=True)
class Identification:
    """Result of the Kronecker least squares.

    Attributes
    ----------
    A, B : ndarray
        Estimates (``B`` is the given matrix when it was known; ``A`` the given one when ``A``
        was known, e.g. ``A = 0`` for a rigid body).
    rank : int
        Numerical rank of ``H``; identification needs ``n^2``.
    condition : float
        Condition number of ``H``.
    residual : float
        Relative residual ``||H vec(A) - Y|| / ||Y||``; zero for exact data, so the rank test
        ``rank([H Y]) = n^2`` of the seed becomes "small residual" for measured data.
    A_unshifted : ndarray or None
        With ``shift``: the least-squares solution itself, an estimate of ``A + shift I``
        (``A`` is then this minus ``shift I``, seed Sec. 5.6).
    se_A, se_B, se_inverse_B : ndarray or None
        Standard errors of the entries of ``A``, ``B`` and, for square ``B``, of the
        symmetric part of ``B^-1`` (the inertia of a rigid body, seed Eq. 6.35), propagated
        from those of the learned ``P_i, K_i`` (:func:`propagate_errors`); zeros for a matrix
        that was known.
    """

    A: np.ndarray
    B: np.ndarray
    rank: int
    condition: float
    residual: float
    A_unshifted: np.ndarray | None = None
    se_A: np.ndarray | None = None
    se_B: np.ndarray | None = None
    se_inverse_B: np.ndarray | None = None

    @property
    def complete(self) -> bool:
        """``True`` when ``rank(H) = n^2`` (``A`` is determined)."""
        return self.rank == self.A.shape[0] ** 2


def identify(
    P_list: Sequence[np.ndarray],
    K_list: Sequence[np.ndarray],
    Q_list: Sequence[np.ndarray],
    R_list: Sequence[np.ndarray],
    *,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
    rank_tol: float = 1e-10,
) -> Identification:
    """Identify ``A`` (and ``B`` when it is not given) from the phases' ``P_i, K_i``.

    Parameters
    ----------
    P_list, K_list, Q_list, R_list : sequence of ndarray
        Learned cost matrices and gains, and the weights they belong to.
    B : ndarray, optional
        The known input matrix; estimated by Eq. 4.35 when omitted.
    A : ndarray, optional
        The known state matrix (e.g. zero for a rigid body): only ``B`` is estimated, and one
        phase is enough.
    shift : float
        The phases solved the Riccati equation of ``(A + shift I, B)`` (Lipschitz worst case);
        the estimate of ``A`` is the solution minus ``shift I``.
    rank_tol : float
        Singular values below ``rank_tol * s_max`` count as zero in the rank test.
    """
    B_hat = estimate_B(P_list, K_list, R_list) if B is None else np.asarray(B, dtype=float)
    n = P_list[0].shape[0]
    if A is not None:
        return Identification(np.asarray(A, dtype=float), B_hat, n * n, 1.0, 0.0)
    H = np.vstack([riccati_operator(P) for P in P_list])
    Y = np.concatenate(
        [
            (P @ B_hat @ np.linalg.solve(R, B_hat.T) @ P - Q).ravel(order="F")
            for P, Q, R in zip(P_list, Q_list, R_list, strict=True)
        ]
    )
    s = np.linalg.svd(H, compute_uv=False)
    rank = int(np.sum(s > rank_tol * s[0]))
    vecA, *_ = np.linalg.lstsq(H, Y, rcond=None)
    residual = float(np.linalg.norm(H @ vecA - Y) / max(np.linalg.norm(Y), np.finfo(float).tiny))
    condition = float(s[0] / s[-1]) if s[-1] > 0 else np.inf
    M = vecA.reshape(n, n, order="F")
    if shift:
        return Identification(M - shift * np.eye(n), B_hat, rank, condition, residual, M)
    return Identification(M, B_hat, rank, condition, residual)


def propagate_errors(
    P_list: Sequence[np.ndarray],
    K_list: Sequence[np.ndarray],
    covariances: Sequence[np.ndarray],
    Q_list: Sequence[np.ndarray],
    R_list: Sequence[np.ndarray],
    *,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
    draws: int = 200,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Standard errors of :func:`identify`'s ``A``, ``B`` and ``sym(B^-1)`` by simulation.

    Each draw takes every phase's unknowns ``[Pbar, K]`` (``Pbar`` alone when B is known, ``K``
    then following from the known B) from a normal distribution with the covariance of its
    regression, and identifies again; the standard deviations over the draws are the errors.
    The entries of one phase are strongly correlated (``P`` and ``K`` come from one
    regression), and their errors partly cancel in ``A``: drawing them independently
    overstated the errors of ``A`` and ``B`` (100 % coverage of their 95 % intervals). The map
    goes through ``cond(H)``; drawing keeps it exact to second order and costs ``draws`` small
    least-squares solves.

    Parameters
    ----------
    P_list, K_list : sequence of ndarray
        Learned cost matrices and gains.
    covariances : sequence of ndarray
        Covariance of each phase's regression unknowns
        (:attr:`~.optimize.IterationResult.covariance`).
    Q_list, R_list : sequence of ndarray
        The phases' weights.
    B : ndarray, optional
        The known input matrix, as for :func:`identify`.
    A : ndarray, optional
        The known state matrix, as for :func:`identify`.
    shift : float
        The phases' worst-case shift, as for :func:`identify`.
    draws : int
        Number of perturbed identifications.
    seed : int
        Seed of the draws (``numpy.random.SeedSequence``).

    Returns
    -------
    tuple
        ``(se_A, se_B, se_inverse_B)``; the last is ``None`` unless ``B`` is square.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    n = P_list[0].shape[0]
    nr = n * (n + 1) // 2
    factors = []
    for P, K, C in zip(P_list, K_list, covariances, strict=True):
        iu = np.triu_indices(n)
        theta = np.where(iu[0] == iu[1], 1.0, 2.0) * P[iu]
        if C.shape[0] > nr:
            theta = np.concatenate([theta, K.ravel()])
        w, V = np.linalg.eigh(0.5 * (C + C.T))
        factors.append((theta, V * np.sqrt(np.maximum(w, 0.0)), K))
    samples_A, samples_B, samples_J = [], [], []
    for _ in range(draws):
        Ps, Ks = [], []
        for theta, L, K in factors:
            draw = theta + L @ rng.standard_normal(len(theta))
            Ps.append(sym_from_reduced(draw[:nr], n))
            Ks.append(draw[nr:].reshape(K.shape) if len(theta) > nr else K)
        ident = identify(Ps, Ks, Q_list, R_list, B=B, A=A, shift=shift)
        samples_A.append(ident.A)
        samples_B.append(ident.B)
        if ident.B.shape[0] == ident.B.shape[1]:
            J = np.linalg.inv(ident.B)
            samples_J.append(0.5 * (J + J.T))
    se_J = np.std(samples_J, axis=0, ddof=1) if samples_J else None
    return np.std(samples_A, axis=0, ddof=1), np.std(samples_B, axis=0, ddof=1), se_J
