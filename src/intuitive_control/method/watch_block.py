"""One block of the watch as a solve: its instruments, its test against the reference, and
the CUSUM's next state (:mod:`~.watch`; docs/method.md, "Watching the identified plant").

:func:`next_state` is a function of data frozen when the block closed (a view of its
windows, the model, the exploration's sines and scale, the watch's state after the block
before), so the controller's :class:`~.solver.Solver` can run it on the sampling path or
off it: the answer is the state after the block, the same in every mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .excitation import SumOfSines
from .watch_score import MAX_SCORE, ROWS_PER_INSTRUMENT, block_evidence, departure_score

__all__ = ["WatchState", "next_state", "sines_at"]


@dataclass(frozen=True)
class WatchState:
    """What the watch carries from block to block.

    Parameters
    ----------
    statistic : float
        The CUSUM ``S`` after the last block.
    blocks : int
        Blocks closed (the calibration's included).
    pooled : tuple or None
        ``(rss, dof)``: each state's energy along the placebos and its degrees of freedom,
        summed over the blocks that looked unchanged.
    reference : tuple or None
        ``(G, C)``: ``sum W'W`` and ``sum W'r`` of the reference blocks (the calibration and
        every later block after which the CUSUM stayed at zero), whose least-squares
        coefficients are the model's own misfit along the instruments.
    response : ndarray, shape (n, 2)
        The model's closed-loop response to the exploration and to the placebo at the
        block's end (the next block's instruments start from it).
    last : tuple
        ``(c, w)`` of the last tested block (``()`` before any).
    """

    statistic: float = 0.0
    blocks: int = 0
    pooled: tuple | None = None
    reference: tuple | None = None
    response: np.ndarray | None = None
    last: tuple = ()


def sines_at(sines: SumOfSines, ts: np.ndarray) -> np.ndarray:
    """``sines`` at an array of times, shape ``(len, n_channels)``.

    Parameters
    ----------
    sines : SumOfSines
        The signal.
    ts : ndarray
        Times.
    """
    arg = sines.omega * ts[:, None, None] + sines.phase
    return sines.amplitude * np.sin(arg).sum(axis=-1)


def _instruments(data, F, G, signals, scale, z0) -> tuple:
    """Per window, the exploration and the model's closed-loop response to it, at the
    window's middle; the same of the placebo, which the plant never sees; the responses at
    the block's end."""
    m = G.shape[1]
    mid = data.t0 + 0.5 * data.duration
    both = np.hstack([scale * sines_at(signals[0], mid), scale * sines_at(signals[1], mid)])
    z = np.empty((len(both) + 1,) + z0.shape)
    z[0] = z0
    for j, dj in enumerate(both):  # z_(j+1) = F z_j + G d_j, for both signals at once
        z[j + 1] = F @ z[j] + G @ dj.reshape(2, m).T
    half = 0.5 * (z[:-1] + z[1:])
    return np.hstack([both[:, :m], half[..., 0]]), np.hstack([both[:, m:], half[..., 1]]), z[-1]


def next_state(view, A, B, F, G, signals, scale, settings, state: WatchState) -> WatchState:
    """The watch's state after one closed block.

    The first ``calibration`` seconds of blocks only form the reference; every later block's
    residual projections are tested against it (:func:`~.watch_score.departure_score`), its
    normal score drives the CUSUM, and a block after which the CUSUM is at zero joins the
    reference and the pooled noise.

    Parameters
    ----------
    view : WindowRecorder
        The block's windows (a frozen view).
    A, B : ndarray
        The model watched.
    F, G : ndarray
        Its closed loop under its gain, sampled over one window.
    signals : tuple of SumOfSines
        The exploration and its placebo (never applied).
    scale : ndarray
        Each input's exploration scale while the block was recorded.
    settings : WatchSettings
        Calibration, drift and floor.
    state : WatchState
        The state after the block before.
    """
    data = view.data()
    z0 = np.zeros((A.shape[0], 2)) if state.response is None else state.response
    instruments, placebos, z_end = _instruments(data, F, G, signals, scale, z0)
    count = ROWS_PER_INSTRUMENT * (A.shape[0] + B.shape[1])
    evidence = block_evidence(data, A, B, instruments, placebos, count)
    blocks = state.blocks + 1
    if evidence is None:
        return replace(state, blocks=blocks, response=z_end, last=(0.0, -MAX_SCORE))
    if blocks <= math.ceil(settings.calibration / settings.block - 1e-9):
        S, last = 0.0, ()
    else:
        c, w = departure_score(evidence, state.reference, state.pooled, settings.floor)
        S, last = max(0.0, state.statistic + w - settings.reference), (c, w)
    pooled, reference = state.pooled, state.reference
    if S == 0.0:  # looks unchanged: its noise and its misfit join the reference
        rss, dof = evidence.rss, evidence.dof
        pooled = (rss, dof) if pooled is None else (pooled[0] + rss, pooled[1] + dof)
        GC = evidence.gram, evidence.cross
        reference = GC if reference is None else (reference[0] + GC[0], reference[1] + GC[1])
    return WatchState(S, blocks, pooled, reference, z_end, last)
