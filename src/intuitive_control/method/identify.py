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
    goes through ``cond(H)``; drawing keeps it exact to second order. The draws are solved
    together, as one batch of least-squares problems.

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
    # all draws at once, in the order of one draw after the other (phase by phase inside one)
    Z = rng.standard_normal((draws, sum(len(f[0]) for f in factors)))
    Ps, Ks, start = [], [], 0
    for theta, L, K in factors:
        drawn = theta + Z[:, start : start + len(theta)] @ L.T
        start += len(theta)
        Ps.append(_sym_batch(drawn[:, :nr], n))
        Ks.append(drawn[:, nr:].reshape((draws,) + K.shape) if len(theta) > nr else K[None])
    samples_A, samples_B = _identify_batch(Ps, Ks, Q_list, R_list, B=B, A=A, shift=shift)
    se_J = None
    if samples_B.shape[1] == samples_B.shape[2]:
        J = np.linalg.inv(samples_B)
        se_J = np.std(0.5 * (J + np.swapaxes(J, 1, 2)), axis=0, ddof=1)
    se_A = np.zeros((n, n)) if A is not None else np.std(samples_A, axis=0, ddof=1)
    se_B = np.zeros(np.shape(B)) if B is not None else np.std(samples_B, axis=0, ddof=1)
    return se_A, se_B, se_J


def _sym_batch(pbar: np.ndarray, n: int) -> np.ndarray:
    """:func:`~.windows.sym_from_reduced` of every row of ``pbar``."""
    iu = np.triu_indices(n)
    P = np.zeros((pbar.shape[0], n, n))
    P[:, iu[0], iu[1]] = np.where(iu[0] == iu[1], 1.0, 0.5) * pbar
    return P + np.triu(P, 1).transpose(0, 2, 1)


def _identify_batch(Ps, Ks, Q_list, R_list, *, B, A, shift):
    """``A`` and ``B`` of :func:`identify` for a batch of draws (``Ps[i]``: ``(d, n, n)``)."""
    d, n = Ps[0].shape[0], Ps[0].shape[1]
    if B is None:
        ests = [
            np.linalg.solve(P, np.swapaxes(K, 1, 2) @ R)
            for P, K, R in zip(Ps, Ks, R_list, strict=True)
        ]
        B_hat = np.mean(ests, axis=0)
    else:
        B_hat = np.broadcast_to(np.asarray(B, dtype=float), (d,) + np.shape(B))
    if A is not None:
        return np.broadcast_to(np.asarray(A, dtype=float), (d, n, n)), np.array(B_hat)
    eye, Pi = np.eye(n), commutation_matrix(n)
    # kron(P, I) Pi + kron(I, P) for every draw, and the stacked right-hand sides
    H = np.concatenate(
        [
            np.einsum("dij,kl->dikjl", P, eye).reshape(d, n * n, n * n) @ Pi
            + np.einsum("ij,dkl->dikjl", eye, P).reshape(d, n * n, n * n)
            for P in Ps
        ],
        axis=1,
    )
    Y = np.concatenate(
        [
            np.swapaxes(
                P @ B_hat @ np.linalg.solve(R, np.swapaxes(B_hat, 1, 2)) @ P - Q, 1, 2
            ).reshape(d, -1)
            for P, Q, R in zip(Ps, Q_list, R_list, strict=True)
        ],
        axis=1,
    )
    vecA = (np.linalg.pinv(H) @ Y[..., None])[..., 0]
    M = np.swapaxes(vecA.reshape(d, n, n), 1, 2)
    return M - shift * eye, np.array(B_hat)
