"""The watch's test of one block: sine test functions over it, the rows' noise shape fitted
over the reference blocks, and the projection of the whitened residuals on instruments the
measurement noise does not enter, less the model's own misfit along them (:mod:`~.watch`;
docs/method.md, "Watching the identified plant")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import special

from .linalg import thin_svd
from .tails import f_logsf
from .windows import WindowData

__all__ = [
    "MAX_SCORE",
    "ROWS_PER_INSTRUMENT",
    "Reference",
    "block_rows",
    "departure_score",
    "orders",
    "sine_rows",
]

#: Largest normal score of one block (a changed plant's F statistic underflows its tail).
MAX_SCORE = 40.0

#: Passes of the rows' noise fit (:meth:`Reference.fit`): unweighted, then weighed by the
#: fitted noise.
FIT_PASSES = 3

#: Sine test functions per block and instrument (:func:`block_rows`): the rows beyond the
#: instruments' fix the noise's shape over the rows.
ROWS_PER_INSTRUMENT = 3


def orders(count: int) -> np.ndarray:
    """The orders ``k`` of the block's ``count`` sine test functions: the odd ones, 1, 3, ...

    Parameters
    ----------
    count : int
        Test functions.

    Notes
    -----
    Integrated by parts, a row carries the noise ``-int phi_k' e`` and the model's
    ``-A int phi_k e``; for sines over ``[0, D]`` ``int phi_k phi_l = int phi_k' phi_l' = 0`` for
    ``k != l``, but ``int phi_k' phi_l = 2 k l / (l^2 - k^2)`` where ``k + l`` is odd: rows of
    both parities would be correlated (by up to ``0.2 A_ii`` per second of block between
    the first two), and only sines of one parity leave every row's noise uncorrelated with
    every other's.
    """
    return 2 * np.arange(count) + 1


def sine_rows(data: WindowData, count: int) -> tuple | None:
    """The block's equations under ``count`` sine test functions over its whole span.

    ``phi_k`` interpolates ``sin(k pi (t - t_0) / D)`` linearly inside each window (``k`` the
    odd orders of :func:`orders`), so that integrating ``phi_k xdot = phi_k (A x + B u)`` by
    parts is exact on the windows' integrals and first moments, as the hats of
    :meth:`~.windows.WindowData.modulated`.

    Parameters
    ----------
    data : WindowData
        The block's windows, consecutive, with their moments.
    count : int
        Test functions.

    Returns
    -------
    tuple or None
        ``(dx, Ix, Iu, phi, norm)``: ``-int phi_k' x``, ``int phi_k x``, ``int phi_k u`` per row,
        each window's ``phi_k`` at its middle, and ``sqrt(sum_w phi_k'^2 |w|)``, the shape of the
        row's white-noise deviation; ``None`` when the windows have a gap.
    """
    t0, dur = data.t0, data.duration
    if data.moments is None or np.any(np.abs(t0[1:] - t0[:-1] - dur[:-1]) > 1e-6 * dur[1:]):
        return None
    edges = np.append(t0, t0[-1] + dur[-1]) - t0[0]
    k = orders(count)[:, None]
    at = np.sin(np.pi * k * edges / edges[-1])
    at[:, [0, -1]] = 0.0
    slope = np.diff(at, axis=1) / dur
    Mxx, Mux, Mx, Mu = data.moments
    lo = at[:, :-1]
    return (
        -slope @ data.Ix,
        lo @ data.Ix + slope @ Mx,
        lo @ data.Iu + slope @ Mu,
        0.5 * (at[:, :-1] + at[:, 1:]),
        np.sqrt((slope**2) @ dur),
    )


def block_rows(
    data: WindowData, A: np.ndarray, B: np.ndarray, instruments: np.ndarray, count: int
) -> tuple | None:
    """The block's rows: its instruments, its residuals and the model's prediction.

    Parameters
    ----------
    data : WindowData
        The block's windows, consecutive, with their moments.
    A, B : ndarray
        The model watched.
    instruments : ndarray, shape (l, q)
        Per window, signals independent of the noise (the exploration and the model's
        response to it), at the window's middle.
    count : int
        Sine test functions over the block (:func:`sine_rows`).

    Returns
    -------
    tuple or None
        ``(W, r, pred)``, each row scaled by its white-noise shape: the instruments under the
        test functions ``(count, q)``, the residuals ``-int phi' y - A int phi y - B int phi u``
        ``(count, n)`` and the model's prediction ``(count, n)``; ``None`` for a block with
        a gap or without exploration.
    """
    rows = sine_rows(data, count)
    if rows is None:
        return None
    dx, Ix, Iu, phi, norm = rows
    weight = (phi * data.duration) / norm[:, None]
    pred = (Ix @ A.T + Iu @ B.T) / norm[:, None]
    W = weight @ instruments
    if not np.any(W):
        return None
    return W, dx / norm[:, None] - pred, pred


@dataclass(frozen=True)
class Reference:
    """Sums over the reference blocks, row by row (the same sine in every block), from which
    the rows' noise covariance and the model's misfit along the instruments follow.

    Parameters
    ----------
    WW : ndarray, shape (count, q, q)
        ``sum_b W_bk W_bk'`` per row ``k``.
    Wr : ndarray, shape (count, q, n)
        ``sum_b W_bk r_bk'``.
    rr : ndarray, shape (count, n, n)
        ``sum_b r_bk r_bk'``.
    blocks : int
        Blocks summed.
    """

    WW: np.ndarray
    Wr: np.ndarray
    rr: np.ndarray
    blocks: int = 1
    _fit: list = field(default_factory=list, init=False, compare=False, repr=False)

    @classmethod
    def of(cls, W: np.ndarray, r: np.ndarray) -> Reference:
        """The sums of one block.

        Parameters
        ----------
        W, r : ndarray
            Its instruments and residuals (:func:`block_rows`).
        """
        return cls(
            W[:, :, None] * W[:, None, :],
            W[:, :, None] * r[:, None, :],
            r[:, :, None] * r[:, None, :],
        )

    def plus(self, W: np.ndarray, r: np.ndarray) -> Reference:
        """The sums with one more block.

        Parameters
        ----------
        W, r : ndarray
            Its instruments and residuals (:func:`block_rows`).
        """
        one = Reference.of(W, r)
        return Reference(self.WW + one.WW, self.Wr + one.Wr, self.rr + one.rr, self.blocks + 1)

    def fit(self) -> tuple:
        """``(S, G_plus, theta, spread)``: each row's noise covariance across the states
        ``(count, n, n)`` (``S_0 + S_1 / k^2``, fitted to the residuals the misfit leaves,
        each row's counted over the blocks less its leverage in the misfit's fit and
        weighed by its precision), the generalized least-squares misfit ``theta`` ``(q, n)``
        along the instruments with the pseudo-inverse of its normal matrix, and
        ``spread`` ``(count, count)``: row ``k``'s fitted noise, relative to its own, as a
        sum of the rows' samples, each in units of its own relative standard deviation
        over ``sqrt(2)`` (a weighted mean ``rho`` of the rows' fitted noise has
        ``1 / |rho' spread|^2`` degrees of freedom)."""
        if not self._fit:
            self._fit.append(_fit(self))
        return self._fit[0]


def _misfit(ref: Reference, S_inv: np.ndarray) -> tuple:
    """``G^+`` and ``theta`` (``q, n``) of the rows weighed by ``S_inv`` ``(count, n, n)``:
    ``G = sum_k WW_k (x) S_k^-1``, ``theta = G^+ sum_k vec(Wr_k S_k^-1)``."""
    G = sum(np.kron(WW, Si) for WW, Si in zip(ref.WW, S_inv, strict=True))
    C = np.einsum("kqi,kij->qj", ref.Wr, S_inv).reshape(-1)
    G_plus = _pseudo_inverse(G)
    return G_plus, (G_plus @ C).reshape(ref.Wr.shape[1:])


def _fit(ref: Reference) -> tuple:
    count, q, n = ref.Wr.shape
    k = orders(count)
    X = np.column_stack([np.ones(count), 1.0 / k**2])
    S_inv = np.broadcast_to(np.eye(n), (count, n, n))
    scale = np.ones(count)  # each row's noise scale (for the weights of the shape's fit)
    G_plus, theta = _misfit(ref, S_inv)  # unweighted first, then weighed by the fit
    for _ in range(FIT_PASSES):
        Wt = np.einsum("kqi,qj->kij", ref.Wr, theta)
        left = ref.rr - Wt - Wt.transpose(0, 2, 1)
        left = left + np.einsum("qi,kqp,pj->kij", theta, ref.WW, theta)
        # the misfit was fitted to these rows, and it lies where the instruments do: each
        # row's residuals keep the blocks less its leverage, sum_b (W_bk' (x) I) G^+ (W_bk (x)
        # I) in units of its noise (per state)
        share = np.einsum("kqp,qipj->kij", ref.WW, G_plus.reshape(q, n, q, n))
        rest = ref.blocks - np.einsum("kij,kji->k", share, S_inv) / n
        rest = np.maximum(rest, 1e-3 * ref.blocks)
        left = left / rest[:, None, None]
        # a row's sample covariance spreads as its noise squared over its rows left
        weight = np.sqrt(rest) / scale
        Xw = X * weight[:, None]
        hat = X @ np.linalg.solve(Xw.T @ Xw, Xw.T) * weight[None, :]
        coef = np.linalg.lstsq(Xw, left.reshape(count, -1) * weight[:, None], rcond=None)[0]
        S0, S1 = _semidefinite(coef[0].reshape(n, n)), _semidefinite(coef[1].reshape(n, n))
        S = _positive(S0[None] + S1[None] / k[:, None, None] ** 2, np.trace(left, axis1=1, axis2=2))
        S_inv = np.linalg.inv(S)
        G_plus, theta = _misfit(ref, S_inv)
        scale = np.trace(S, axis1=1, axis2=2)
        scale = scale / scale.max()
    # each row's fitted noise relative to its own, as a sum of the rows' samples (each
    # spread as its noise over its rows left)
    dof = hat * scale[None, :] / scale[:, None] / np.sqrt(rest)[None, :]
    return S, G_plus, theta, dof


def _semidefinite(S: np.ndarray) -> np.ndarray:
    """The symmetric part of ``S`` with its negative eigenvalues set to zero."""
    lam, V = np.linalg.eigh(0.5 * (S + S.T))
    return (V * np.maximum(lam, 0.0)) @ V.T


def _positive(S: np.ndarray, energy: np.ndarray) -> np.ndarray:
    """Each covariance with its eigenvalues at least ``1e-9`` of the largest (and of the
    rows' mean measured energy ``energy`` where all vanish)."""
    lam, V = np.linalg.eigh(S)
    low = 1e-9 * np.maximum(lam.max(axis=1, initial=0.0), energy.mean() / S.shape[1])
    lam = np.maximum(lam, np.maximum(low, np.finfo(float).tiny)[:, None])
    return (V * lam[:, None, :]) @ V.transpose(0, 2, 1)


def departure_score(
    W: np.ndarray, r: np.ndarray, pred: np.ndarray, reference: Reference, floor: float
) -> tuple[float, float]:
    """The block's statistic ``c`` and its normal score ``w``: how far its residuals along
    the instruments depart from the reference's misfit, in units of the rows' noise.

    Parameters
    ----------
    W, r, pred : ndarray
        The block's rows (:func:`block_rows`).
    reference : Reference
        The blocks before that looked unchanged.
    floor : float
        Relative model error counted as the null mean on clean samples.

    Returns
    -------
    tuple
        ``(c, w)``.

    Notes
    -----
    Row ``k``'s residuals ``r_k = theta' W_k + e_k`` (``n`` states) are whitened by the
    reference's fitted noise covariance ``S_k``; in those units the rows ``W_k' (x)
    S_k^-1/2`` of ``vec theta`` span ``P = q n`` directions, and the block's departure along
    them, ``d = U'(z - X theta_hat)``, is its own noise less the reference's error,
    ``N(0, I + U'X G^+ X'U)``, so ``E = d' M^-1 d`` with that ``M`` is ``chi^2_P`` (a
    two-sample statistic: the reference's estimation error counted), uncorrelated with
    earlier blocks' departures (recursive residuals: each block is compared with the blocks
    before it only). ``c = E / P`` is about ``F(P, nu)``: the noise it reads is the fit's
    at the instruments' rows, a mean of the rows' fitted noise with their share ``rho`` of
    the instruments as weights, whose degrees of freedom are ``blocks / (rho' H rho)`` (``H``
    the shape fit's hat matrix; Satterthwaite): about one per block where the instruments
    lie in the slowest row, whose noise the ``1 / k^2`` term fits alone. The reference's
    misfit was fitted to the instruments' rows and took their degrees of freedom: each
    row's noise is counted over its blocks less its leverage there (without that, a
    process disturbance, whose noise lies in the slow rows alone, read 100x low there).
    """
    S, G_plus, theta, dof = reference.fit()
    count, n = r.shape
    # each state's noise, at least the floor's share of the model's prediction
    least = floor**2 * (pred**2).sum(axis=0) / W.shape[1]
    idx = np.arange(n)
    S = S.copy()
    S[:, idx, idx] = np.maximum(S[:, idx, idx], least)
    lam, V = np.linalg.eigh(S)
    root = (V / np.sqrt(lam)[:, None, :]) @ V.transpose(0, 2, 1)  # S_k^-1/2
    X = np.einsum("kq,kij->kiqj", W, root).reshape(count * n, -1)
    z = np.einsum("kij,kj->ki", root, r).reshape(-1)
    U = _basis(X)
    P = U.shape[1]
    if P == 0:
        return 0.0, -MAX_SCORE
    L = U.T @ X
    # the noise the statistic reads is the fit's at the instruments' rows: its degrees of
    # freedom those of that weighted mean (Satterthwaite), the rows' weights rho
    rho = (U**2).reshape(count, n, P).sum(axis=(1, 2)) / P
    spread = rho @ dof
    dof = 1.0 / float(spread @ spread)
    d = U.T @ z - L @ theta.reshape(-1)
    M = np.eye(P) + L @ G_plus @ L.T
    c = float((np.linalg.solve(np.linalg.cholesky(M), d) ** 2).sum()) / P
    logsf = float(f_logsf(c, P, dof))
    w = -float(special.ndtri_exp(logsf)) if logsf < 0 else MAX_SCORE
    return c, float(np.clip(w, -MAX_SCORE, MAX_SCORE))


def _pseudo_inverse(G: np.ndarray) -> np.ndarray:
    """``G^+`` of a Gram matrix, its columns equilibrated first (the instruments' units
    differ: inputs and states)."""
    d = np.sqrt(np.diag(G))
    d = np.where(d > 0, d, 1.0)
    eps = G.shape[0] * np.finfo(float).eps
    inner = np.linalg.pinv(G / np.outer(d, d), rcond=eps, hermitian=True)
    return inner / np.outer(d, d)


def _basis(W: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the column space of ``W`` (columns scaled first)."""
    scales = np.linalg.norm(W, axis=0)
    if not np.any(scales > 0):
        return W[:, :0]
    U, sv, _ = thin_svd(W[:, scales > 0] / scales[scales > 0])
    return U[:, sv > sv[0] * max(W.shape) * np.finfo(float).eps]
