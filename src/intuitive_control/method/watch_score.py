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
    "sine_rows",
]

#: Largest normal score of one block (a changed plant's F statistic underflows its tail).
MAX_SCORE = 40.0

#: Sine test functions per block and instrument (:func:`block_rows`): the rows beyond the
#: instruments' fix the noise's shape over the rows.
ROWS_PER_INSTRUMENT = 3


def sine_rows(data: WindowData, count: int) -> tuple | None:
    """The block's equations under ``count`` sine test functions over its whole span.

    ``phi_k`` interpolates ``sin(k pi (t - t_0) / D)`` linearly inside each window (``k`` = 1 to
    ``count``), so that integrating ``phi_k xdot = phi_k (A x + B u)`` by parts is exact on the
    windows' integrals and first moments, as the hats of :meth:`~.windows.WindowData.modulated`.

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
    k = np.arange(1, count + 1)[:, None]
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
    the rows' noise shape and the model's misfit along the instruments follow.

    Parameters
    ----------
    WW : ndarray, shape (count, q, q)
        ``sum_b W_bk W_bk'`` per row ``k``.
    Wr : ndarray, shape (count, q, n)
        ``sum_b W_bk r_bk'``.
    rr : ndarray, shape (count, n)
        ``sum_b r_bk^2``.
    blocks : int
        Blocks summed.
    """

    WW: np.ndarray
    Wr: np.ndarray
    rr: np.ndarray
    blocks: int = 1
    _fit: list = field(default_factory=list, compare=False, repr=False)

    @classmethod
    def of(cls, W: np.ndarray, r: np.ndarray) -> Reference:
        """The sums of one block.

        Parameters
        ----------
        W, r : ndarray
            Its instruments and residuals (:func:`block_rows`).
        """
        return cls(W[:, :, None] * W[:, None, :], W[:, :, None] * r[:, None, :], r**2)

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
        """``(v, G_plus, theta, dof)``: each row's noise variance per state ``(count, n)``
        (``a_i + b_i / k^2``, fitted to the residual energy left by the misfit), and per state
        the weighted ``G^+``, the misfit ``theta_i`` along the instruments, and the fit's
        degrees of freedom (module docstring of :mod:`~.watch`)."""
        if not self._fit:
            self._fit.append(_fit(self))
        return self._fit[0]


def _misfit(ref: Reference, weights: np.ndarray) -> tuple:
    """Per state, ``G^+`` and ``theta`` of the rows weighed by ``weights`` ``(count, n)``."""
    G_plus = [_pseudo_inverse(np.tensordot(w, ref.WW, axes=1)) for w in weights.T]
    theta = [
        Gp @ np.tensordot(w, ref.Wr[:, :, i], axes=1)
        for i, (w, Gp) in enumerate(zip(weights.T, G_plus, strict=True))
    ]
    return G_plus, theta


def _left(ref: Reference, theta: list) -> np.ndarray:
    """Each row's residual energy per state less the misfit ``theta``, ``(count, n)``."""
    out = np.empty_like(ref.rr)
    for i, th in enumerate(theta):
        quadratic = np.einsum("kpq,p,q->k", ref.WW, th, th)
        out[:, i] = ref.rr[:, i] - 2 * ref.Wr[:, :, i] @ th + quadratic
    return out


def _fit(ref: Reference) -> tuple:
    count, q, n = ref.Wr.shape
    k = np.arange(1, count + 1)
    X = np.column_stack([np.ones(count), 1.0 / k**2])
    _, theta = _misfit(ref, np.ones((count, n)))  # unweighted first, then weighed by the fit
    v = np.empty((count, n))
    for _ in range(2):
        left = np.maximum(_left(ref, theta), 0.0) / ref.blocks
        for i in range(n):
            coef = _nonnegative_fit(X, left[:, i])
            v[:, i] = np.maximum(X @ coef, np.finfo(float).tiny)
        G_plus, theta = _misfit(ref, 1.0 / v)
    dof = ref.blocks * count - q - 2  # rows less the misfit's and the shape's unknowns
    # the misfit was fitted to the same rows: their energy reads low by its share
    v = v * (ref.blocks * count) / max(dof, 1)
    return v, G_plus, theta, dof


def _nonnegative_fit(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares ``coef >= 0`` of ``y ~ X coef`` with two columns."""
    coef = np.linalg.lstsq(X, y, rcond=None)[0]
    if np.all(coef >= 0):
        return coef
    best = None
    for j in range(X.shape[1]):  # one column alone
        c = np.zeros(X.shape[1])
        c[j] = max(float(X[:, j] @ y) / float(X[:, j] @ X[:, j]), 0.0)
        r = float(((X @ c - y) ** 2).sum())
        if best is None or r < best[0]:
            best = (r, c)
    return best[1]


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
    Each state's rows are whitened by the reference's fitted noise ``v_ik``; in those units
    the block's departure ``d_i = U_i'(r_i - W theta_i)`` (``U_i`` an orthonormal basis of
    the whitened instruments) is its own noise less the reference's error along its
    instruments, ``N(0, I + U_i'W G_i^+ W'U_i)``, so ``E_i = d_i' M_i^-1 d_i`` with that
    ``M_i`` is ``chi^2_p`` (a two-sample statistic: the reference's estimation error
    counted), uncorrelated with earlier blocks' departures (recursive residuals: each block
    is compared with the blocks before it only). ``c = sum_i E_i / (n p)``, with the noise
    fitted on ``dof`` rows, is about ``F(n p, dof)``.
    """
    v, G_plus, theta, dof = reference.fit()
    n = r.shape[1]
    total, parts = 0.0, 0
    for i in range(n):
        # each row's noise, at least the floor's share of the model's prediction
        var = np.maximum(v[:, i], floor**2 * float((pred[:, i] ** 2).sum()) / W.shape[1])
        s = 1.0 / np.sqrt(var)
        Wi = W * s[:, None]
        U = _basis(Wi)
        if U.shape[1] == 0:
            continue
        L = U.T @ Wi
        d = U.T @ (r[:, i] * s) - L @ theta[i]
        M = np.eye(len(d)) + L @ G_plus[i] @ L.T
        total += float((np.linalg.solve(np.linalg.cholesky(M), d) ** 2).sum())
        parts += len(d)
    if parts == 0:
        return 0.0, -MAX_SCORE
    c = total / parts
    logsf = float(f_logsf(c, parts, dof))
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
