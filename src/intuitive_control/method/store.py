"""What a window recorder collects (samples, window bounds, integrated rows and their sums),
in private or shared memory, and the shared stores made ahead of the stages that take them.
"""

from __future__ import annotations

import numpy as np

from .fresh import FreshFactor
from .rayleigh import ConditionBound
from .regression import regressors
from .samples import GrowingArray

__all__ = ["SAMPLE_CAPACITY", "SHARED_CAPACITY", "new_store", "refill_shared_stores"]

#: Shared stores made ahead, by state and input dimensions (:func:`refill_shared_stores`).
_SPARES: dict[tuple[int, int], list] = {}


def new_store(n: int, m: int, shared: bool) -> _Store:
    """A fresh store: one made ahead where there is one (shared memory).

    Parameters
    ----------
    n, m : int
        State and input dimensions.
    shared : bool
        In shared memory (solves in a worker process).
    """
    if not shared:
        return _Store(n, m)
    spares = _SPARES.setdefault((n, m), [])
    return spares.pop() if spares else _Store(n, m, True)


def refill_shared_stores() -> None:
    """Make now, for each state and input dimension a shared recorder has used, the store
    that the next one to start takes (four segments registered with the resource tracker,
    0.25-0.5 ms on a busy machine, which a stage change paid on its sampling path); called in
    a sample's slack by :func:`~intuitive_control.realtime.run_realtime`."""
    for (n, m), spares in _SPARES.items():
        if not spares:
            spares.append(_Store(n, m, True))


#: Samples and windows a recorder's arrays hold before they first grow: 2 s at 1 kHz.
SAMPLE_CAPACITY = (2048, 256)
#: The same in shared memory (``solves="process"``): 65 s at 1 kHz. A growth there is a new
#: segment whose every page is written at once (a first write to a page of shared memory
#: costs about 4 us, ten times one of private memory), which held a sample for milliseconds;
#: a segment's pages are allocated only as they are first written, one every 128 samples of
#: a 4-state plant.
SHARED_CAPACITY = (65536, 8192)


class _Store:
    """What a recorder collects: samples, window bounds, integrated rows and their sums.

    Pickled (a request to a worker process), it carries the samples and the window bounds,
    by reference when they are in shared memory, and no integrated rows: the worker
    integrates the windows itself.
    """

    def __init__(self, n: int, m: int, shared: bool = False):
        self.n, self.m = n, m
        k, w = SHARED_CAPACITY if shared else SAMPLE_CAPACITY
        self.t = GrowingArray((), shared=shared, capacity=k)
        self.x = GrowingArray((n,), shared=shared, capacity=k)
        self.u = GrowingArray((m,), shared=shared, capacity=k)  # input held until there
        # (first, last sample, continues a run) of every closed window
        self.windows = GrowingArray((3,), np.int64, shared=shared, capacity=w)
        # windows waiting for the samples a derived rate's fit needs, with the time it ends
        self.pending: list[tuple[int, int, bool, float]] = []
        self.runs: list[int] = []  # first sample of every run of samples without a gap
        self._room = k  # samples t, x and u all have room for
        self._integrated()

    def append(self, t: float, x: np.ndarray, u) -> None:
        """Append one sample: its time, state and the input held over the interval ending at
        it (three rows written, one capacity check)."""
        ts = self.t
        k = ts.size
        if k < self._room:
            xs, us = self.x, self.u
            ts.array[k], xs.array[k], us.array[k] = t, x, u
            ts.size = xs.size = us.size = k + 1
            return
        ts.append(t)
        self.x.append(x)
        self.u.append(u)
        self._room = min(len(self.t.array), len(self.x.array), len(self.u.array))

    def _integrated(self) -> None:
        n, m = self.n, self.m
        self.rows: list[tuple] = []  # integrated windows, in order
        self.done = 0  # windows integrated into rows
        self.stacked: list[np.ndarray] = []  # the rows' fields as arrays (stacked_rows rows)
        self.stacked_rows = 0
        # moments of the second differences d and their regressors z = [y_k, u_after, u_before]
        self.dd_sum = np.zeros((2 * n + 2 * m, 2 * n + 2 * m))
        self.dd_count = 0
        self.trace_sum = 0.0
        nr = n * (n + 1) // 2
        self.gram = np.zeros((nr + n * m, nr + n * m))
        self.tri = np.zeros((0, nr + n * m))  # triangular factor of the first tri_rows rows
        self.tri_rows = 0
        self.bounds: dict[int, ConditionBound] = {}  # by the Gram block's size
        self.fresh = FreshFactor()  # validation's full fresh regression, factored

    def bound(self, k: int) -> ConditionBound:
        """The kept eigenvectors of the Gram matrix's leading ``k x k`` block."""
        return self.bounds.setdefault(k, ConditionBound())

    def triangular(self) -> np.ndarray:
        """Triangular factor ``R`` of ``[I_xx, I_xu]`` over every integrated window, updated
        (a QR of ``[R; new rows]``) rather than refactored."""
        if self.tri_rows < self.done:
            new = self.rows[self.tri_rows : self.done]
            M = regressors(np.array([r[2] for r in new]), np.array([r[3] for r in new]), True)
            self.tri = np.linalg.qr(np.vstack([self.tri, M]), mode="r")
            self.tri_rows = self.done
        return self.tri

    def columns(self, upto: int, fields: int) -> list[np.ndarray]:
        """Each of the ``fields`` entries after a row's index, stacked over the first ``upto``
        integrated rows (copies): the rows added since the last call are stacked and appended,
        the others were stacked before (the same floats as stacking them all again)."""
        if self.stacked_rows < upto:
            new = self.rows[self.stacked_rows : upto]
            fresh = [np.array([r[i + 1] for r in new], dtype=float) for i in range(fields)]
            if self.stacked_rows:
                fresh = [np.concatenate([a, b]) for a, b in zip(self.stacked, fresh, strict=True)]
            self.stacked, self.stacked_rows = fresh, upto
        if not self.stacked:
            return [np.empty(0) for _ in range(fields)]
        return [c[:upto].copy() for c in self.stacked]

    def __getstate__(self):
        keep = ("n", "m", "t", "x", "u", "windows", "pending", "runs")
        return {key: getattr(self, key) for key in keep}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._room = 0  # an append checks the arrays' capacity
        self._integrated()
