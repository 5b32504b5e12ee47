"""The watch's test of one block: sine test functions over it, and the projection of their
residuals on instruments the measurement noise does not enter (:mod:`~.watch`; docs/method.md,
"Watching the identified plant")."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special

from .linalg import thin_svd
from .tails import f_logsf
from .windows import WindowData

__all__ = [
    "MAX_SCORE",
    "ROWS_PER_INSTRUMENT",
    "BlockEvidence",
    "block_evidence",
    "departure_score",
    "sine_rows",
]

#: Largest normal score of one block (a changed plant's F statistic underflows its tail).
MAX_SCORE = 40.0

#: Sine test functions per block and instrument (:func:`block_evidence`): one for the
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


@dataclass(frozen=True)
class BlockEvidence:
    """What one block says about the model, before any comparison with earlier blocks
    (:func:`block_evidence`).

    Parameters
    ----------
    projection : ndarray, shape (p, n)
        The residuals projected on an orthonormal basis ``U`` of the instruments' rows.
    loading : ndarray, shape (p, q)
        ``U'W``: the instruments' rows ``W`` in that basis.
    gram : ndarray, shape (q, q)
        ``W'W``.
    cross : ndarray, shape (q, n)
        ``W'r``.
    rss : ndarray, shape (n,)
        Each state's residual energy along the placebos (beyond the instruments).
    dof : int
        The placebos' degrees of freedom.
    predicted : ndarray, shape (n,)
        Each state's energy of the model's prediction over the rows.
    """

    projection: np.ndarray
    loading: np.ndarray
    gram: np.ndarray
    cross: np.ndarray
    rss: np.ndarray
    dof: int
    predicted: np.ndarray


def block_evidence(
    data: WindowData,
    A: np.ndarray,
    B: np.ndarray,
    instruments: np.ndarray,
    placebos: np.ndarray,
    count: int,
) -> BlockEvidence | None:
    """The block's residuals along its instruments and its placebos (module docstring).

    Parameters
    ----------
    data : WindowData
        The block's windows, consecutive, with their moments.
    A, B : ndarray
        The model watched.
    instruments : ndarray, shape (l, q)
        Per window, signals independent of the noise (the exploration and the model's
        response to it), averaged over the window.
    placebos : ndarray, shape (l, q)
        Signals of the same kind and spectrum that the plant never saw (an exploration not
        applied, and the model's response to it).
    count : int
        Sine test functions over the block (:func:`sine_rows`), more than ``2 q``.

    Returns
    -------
    BlockEvidence or None
        ``None`` for a block that determines nothing (a gap, no exploration).

    Notes
    -----
    The rows are scaled by their noise shape, so that white measurement noise gives every row
    of a state the same variance, and neighbouring sines' noises are orthogonal
    (``int phi_k' phi_l' dt = 0``). The instruments do not see the noise, so under the null
    the residuals along them are the model's misfit ``W theta`` (``theta`` the same in every
    block while plant and model stay) plus noise of each state's variance per row, whatever
    the feedback does with the noise. The placebos weigh the rows as the instruments do, so
    their energy estimates that noise in the same band, whatever its shape over the rows:
    white measurement noise is flat in them, a process disturbance's grows as ``1 / k^2``
    with the sine's order. A changed plant moves ``theta``; it does not correlate the
    residuals with the placebos.
    """
    rows = sine_rows(data, count)
    if rows is None:
        return None
    dx, Ix, Iu, phi, norm = rows
    weight = (phi * data.duration) / norm[:, None]
    pred = (Ix @ A.T + Iu @ B.T) / norm[:, None]
    resid = dx / norm[:, None] - pred
    W = weight @ instruments
    U = _basis(W)
    p = U.shape[1]
    if p == 0 or count <= 2 * p:
        return None
    Wp = weight @ placebos
    V = _basis(Wp - U @ (U.T @ Wp))
    if V.shape[1] == 0:
        return None
    return BlockEvidence(
        U.T @ resid,
        U.T @ W,
        W.T @ W,
        W.T @ resid,
        ((V.T @ resid) ** 2).sum(axis=0),
        V.shape[1],
        (pred**2).sum(axis=0),
    )


def departure_score(
    evidence: BlockEvidence,
    reference: tuple | None,
    pooled: tuple | None,
    floor: float,
) -> tuple[float, float]:
    """The block's statistic ``c`` and its normal score ``w``: how far its residuals along
    the instruments depart from the reference's misfit.

    Parameters
    ----------
    evidence : BlockEvidence
        The block.
    reference : tuple or None
        ``(G, C)``: ``sum W'W`` and ``sum W'r`` over the reference blocks; without one the
        residuals are compared with zero.
    pooled : tuple or None
        ``(rss, dof)`` of the placebos over earlier blocks that looked unchanged; without them
        the block's own.
    floor : float
        Relative model error counted as the null mean on clean samples.

    Returns
    -------
    tuple
        ``(c, w)``.

    Notes
    -----
    The reference's least-squares misfit is ``theta_hat = G^+ C``. Under the null the block's
    departure ``d_i = U'r_i - U'W theta_hat_i`` is its own noise less the reference's error
    along its instruments: ``N(0, s_i^2 (I + U'W G^+ W'U))``, so ``E_i = d_i' M^-1 d_i`` with
    that ``M`` is ``s_i^2 chi^2_p`` (a two-sample statistic: the reference's estimation error
    counted), independent of earlier blocks' departures (recursive residuals: each block is
    compared with the blocks before it only). ``c = sum_i E_i / s_i^2 / (n p)`` with the
    placebos' ``s_i^2`` is ``F(n p, dof)``-distributed, or lighter in the tail.
    """
    e = evidence
    p, n = e.projection.shape
    if reference is None:
        d, M = e.projection, np.eye(p)
    else:
        G_plus = _pseudo_inverse(reference[0])
        d = e.projection - e.loading @ (G_plus @ reference[1])
        M = np.eye(p) + e.loading @ G_plus @ e.loading.T
    z = np.linalg.solve(np.linalg.cholesky(M), d)
    explained = (z**2).sum(axis=0)
    rss_all, dof_all = (e.rss, e.dof) if pooled is None else pooled
    # each state's noise per row, from the energy along the placebos, at least the floor's
    # share of the model's prediction
    scale = np.maximum(rss_all / dof_all, floor**2 * e.predicted / p)
    scale = np.maximum(scale, np.finfo(float).tiny)
    c = float((explained / scale).sum() / (n * p))
    logsf = float(f_logsf(c, n * p, dof_all))
    w = -float(special.ndtri_exp(logsf)) if logsf < 0 else MAX_SCORE
    return c, float(np.clip(w, -MAX_SCORE, MAX_SCORE))


def _pseudo_inverse(G: np.ndarray) -> np.ndarray:
    """``G^+`` of a Gram matrix, its columns equilibrated first (the instruments' units
    differ: inputs and states)."""
    d = np.sqrt(np.diag(G))
    d = np.where(d > 0, d, 1.0)
    inner = np.linalg.pinv(G / np.outer(d, d), rcond=G.shape[0] * np.finfo(float).eps, hermitian=True)
    return inner / np.outer(d, d)


def _basis(W: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the column space of ``W`` (columns scaled first)."""
    scales = np.linalg.norm(W, axis=0)
    if not np.any(scales > 0):
        return W[:, :0]
    U, sv, _ = thin_svd(W[:, scales > 0] / scales[scales > 0])
    return U[:, sv > sv[0] * max(W.shape) * np.finfo(float).eps]
