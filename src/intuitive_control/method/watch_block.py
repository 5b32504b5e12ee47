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

from .watch_score import MAX_SCORE, ROWS_PER_INSTRUMENT, Reference, block_rows, departure_score

__all__ = ["JOIN_SCORE", "WatchState", "next_state"]

#: Largest normal score of a block that joins the reference: under the null nearly every
#: block does (the cut removes 0.13 % of them, too few to bias the noise fit, whose rows
#: include the instruments'), so each block is compared with all before it (recursive
#: residuals, independent); a block that a change scores this high is kept out of it.
JOIN_SCORE = 3.0


@dataclass(frozen=True)
class WatchState:
    """What the watch carries from block to block.

    Parameters
    ----------
    statistic : float
        The CUSUM ``S`` after the last block.
    blocks : int
        Blocks closed (the calibration's included).
    reference : Reference or None
        The sums of the reference blocks (the calibration and every later block that looked
        unchanged, :data:`JOIN_SCORE`): the rows' noise shape and the model's own misfit
        along the instruments.
    response : ndarray or None
        The model's closed-loop response to the exploration at the block's end (the next
        block's instruments start from it).
    last : tuple
        ``(c, w)`` of the last tested block (``()`` before any).
    """

    statistic: float = 0.0
    blocks: int = 0
    reference: Reference | None = None
    response: np.ndarray | None = None
    last: tuple = ()


def _instruments(data, F, G, sines, scale, z0) -> tuple:
    """Per window, the exploration and the model's closed-loop response to it, at the
    window's middle; the response at the block's end."""
    d = scale * sines.at(data.t0 + 0.5 * data.duration)
    z = np.empty((len(d) + 1, len(z0)))
    z[0] = z0
    for j, dj in enumerate(d):  # z_(j+1) = F z_j + G d_j
        z[j + 1] = F @ z[j] + G @ dj
    return np.hstack([d, 0.5 * (z[:-1] + z[1:])]), z[-1]


def next_state(view, A, B, F, G, sines, scale, settings, state: WatchState) -> WatchState:
    """The watch's state after one closed block.

    The first ``calibration`` seconds of blocks only form the reference; every later block's
    residuals along the instruments are tested against it
    (:func:`~.watch_score.departure_score`), its normal score drives the CUSUM, and a block
    whose score is below :data:`JOIN_SCORE` joins the reference.

    Parameters
    ----------
    view : WindowRecorder
        The block's windows (a frozen view).
    A, B : ndarray
        The model watched.
    F, G : ndarray
        Its closed loop under its gain, sampled over one window.
    sines : SumOfSines
        The exploration (before ``scale``).
    scale : ndarray
        Each input's exploration scale while the block was recorded.
    settings : WatchSettings
        Calibration, drift and floor.
    state : WatchState
        The state after the block before.
    """
    data = view.data()
    z0 = np.zeros(A.shape[0]) if state.response is None else state.response
    instruments, z_end = _instruments(data, F, G, sines, scale, z0)
    count = ROWS_PER_INSTRUMENT * (A.shape[0] + B.shape[1])
    rows = block_rows(data, A, B, instruments, count)
    blocks = state.blocks + 1
    if rows is None:
        return replace(state, blocks=blocks, response=z_end, last=(0.0, -MAX_SCORE))
    W, r, pred = rows
    joins, S, last = True, 0.0, ()
    calibrating = blocks <= math.ceil(settings.calibration / settings.block - 1e-9)
    if not calibrating and state.reference is not None:
        c, w = departure_score(W, r, pred, state.reference, settings.floor)
        S, last = max(0.0, state.statistic + w - settings.reference), (c, w)
        joins = w < JOIN_SCORE
    reference = state.reference
    if joins:  # looks unchanged: its noise and its misfit join the reference
        reference = Reference.of(W, r) if reference is None else reference.plus(W, r)
    return WatchState(S, blocks, reference, z_end, last)
