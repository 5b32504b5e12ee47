"""The watch's test of one block: sine test functions over it, and the projection of their
residuals on instruments the measurement noise does not enter (:mod:`~.watch`; docs/method.md,
"Watching the identified plant")."""

from __future__ import annotations

import numpy as np
from scipy import special

from .linalg import thin_svd
from .tails import f_logsf
from .windows import WindowData

__all__ = ["MAX_SCORE", "ROWS_PER_INSTRUMENT", "block_score", "sine_rows"]

#: Largest normal score of one block (a changed plant's F statistic underflows its tail).
MAX_SCORE = 40.0

#: Sine test functions per block and instrument (:func:`block_score`): one for the
#: instrument, one for its placebo, one left over.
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


def block_score(
    data: WindowData,
    A: np.ndarray,
    B: np.ndarray,
    floor: float,
    instruments: np.ndarray,
    placebos: np.ndarray,
    count: int,
    pooled: tuple | None = None,
    misfit: np.ndarray | None = None,
) -> tuple:
    """The block's statistic ``c``, its normal score ``w`` and its noise evidence (module
    docstring).

    Parameters
    ----------
    data : WindowData
        The block's windows, consecutive, with their moments.
    A, B : ndarray
        The model watched.
    floor : float
        Relative model error counted as the null mean on clean samples.
    instruments : ndarray, shape (l, q)
        Per window, signals independent of the noise (the exploration and the model's
        response to it), averaged over the window.
    placebos : ndarray, shape (l, q)
        Signals of the same kind and spectrum that the plant never saw (an exploration not
        applied, and the model's response to it).
    count : int
        Sine test functions over the block (:func:`sine_rows`), more than ``2 q``.
    pooled : tuple, optional
        ``(rss, dof)``: each state's energy along the placebos (beyond the instruments), and
        its degrees of freedom, summed over earlier blocks that looked unchanged; without
        them the block's own.
    misfit : ndarray, shape (n,), optional
        Each state's misfit energy per instrument that the model showed while calibrating
        (:class:`~.watch.WatchStage`), added to its noise.

    Returns
    -------
    tuple
        ``(c, w, energy, rss, dof)``: the statistic, its normal score, each state's explained
        sum of squares per instrument, and this block's energy along the placebos and its
        degrees of freedom; ``(0, -MAX_SCORE, None, 0, 0)`` for a block
        that determines nothing.

    Notes
    -----
    The rows are scaled by their noise shape, so that white measurement noise gives every row
    of a state the same variance, and neighbouring sines' noises are orthogonal
    (``int phi_k' phi_l' dt = 0``). The instruments do not see the noise, so under the null
    the projection on them is ``chi^2_q`` times each state's noise per row whatever the
    feedback does with the noise. The placebos weigh the rows as the instruments do, so their
    energy estimates that noise in the same band, whatever its shape over the rows: white
    measurement noise is flat in them, a process disturbance's grows as ``1 / k^2`` with the
    sine's order. A changed plant correlates its residuals with the exploration, not with the
    placebos.
    """
    none = 0.0, -MAX_SCORE, None, 0.0, 0
    rows = sine_rows(data, count)
    if rows is None:
        return none
    dx, Ix, Iu, phi, norm = rows
    weight = (phi * data.duration) / norm[:, None]
    pred = (Ix @ A.T + Iu @ B.T) / norm[:, None]
    resid = dx / norm[:, None] - pred
    U = _basis(weight @ instruments)
    p = U.shape[1]
    if p == 0 or count <= 2 * p:
        return none
    proj = U.T @ resid
    explained = (proj**2).sum(axis=0)
    Wp = weight @ placebos
    V = _basis(Wp - U @ (U.T @ Wp))
    dof = V.shape[1]
    if dof == 0:
        return none
    rss = ((V.T @ resid) ** 2).sum(axis=0)
    rss_all, dof_all = (rss, dof) if pooled is None else pooled
    # each state's noise per row, from the energy along the placebos, at least the floor's
    # share of the model's prediction, and the calibration's misfit
    scale = np.maximum(rss_all / dof_all, floor**2 * (pred**2).sum(axis=0) / p)
    scale = np.maximum(scale, np.finfo(float).tiny) + (0.0 if misfit is None else misfit)
    n = resid.shape[1]
    c = float((explained / scale).sum() / (n * p))
    logsf = float(f_logsf(c, n * p, dof_all))
    w = -float(special.ndtri_exp(logsf)) if logsf < 0 else MAX_SCORE
    return c, float(np.clip(w, -MAX_SCORE, MAX_SCORE)), explained / p, rss, dof


def _basis(W: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the column space of ``W`` (columns scaled first)."""
    scales = np.linalg.norm(W, axis=0)
    if not np.any(scales > 0):
        return W[:, :0]
    U, sv, _ = thin_svd(W[:, scales > 0] / scales[scales > 0])
    return U[:, sv > sv[0] * max(W.shape) * np.finfo(float).eps]
