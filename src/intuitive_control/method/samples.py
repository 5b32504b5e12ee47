"""Growing arrays of samples, in shared memory where a worker process reads them.

A :class:`~.recorder.WindowRecorder` appends one row per sample (the time, the state, the
input) to a :class:`GrowingArray`: a preallocated array that doubles its capacity when full,
so that a sample costs one assignment and no allocation. With ``shared=True`` the array lives
in :mod:`multiprocessing.shared_memory`: pickled (a solve sent to the worker process of
:mod:`~.worker`) it travels as the segment's name and its length, not as its data, and the
worker copies the rows it may read out of the segment. A segment outgrown stays until the
array is collected, since a request sent before the growth still names it.
"""

from __future__ import annotations

import sys
import weakref
from multiprocessing import resource_tracker, shared_memory

import numpy as np

__all__ = ["GrowingArray", "SquareSum"]


class GrowingArray:
    """Rows appended one at a time to a preallocated array that doubles when full.

    Parameters
    ----------
    row_shape : tuple of int
        Shape of one row (``()`` for scalars).
    dtype : dtype
        Element type.
    shared : bool
        Keep the rows in shared memory (read by a worker process after pickling).
    capacity : int
        Rows allocated at first.

    Attributes
    ----------
    array : ndarray
        The allocated rows; the first :attr:`size` hold data.
    size : int
        Rows appended.
    """

    def __init__(self, row_shape=(), dtype=np.float64, *, shared: bool = False, capacity=256):
        self.row_shape, self.dtype, self.shared = tuple(row_shape), np.dtype(dtype), shared
        self.size = 0
        self._segments: list = []  # every segment allocated, released when this is collected
        self.array = self._allocate(max(int(capacity), 1))
        if shared:
            weakref.finalize(self, _release, self._segments)

    def _allocate(self, capacity: int) -> np.ndarray:
        shape = (capacity,) + self.row_shape
        if not self.shared:
            return np.zeros(shape, self.dtype)
        size = max(int(np.prod(shape)) * self.dtype.itemsize, 1)
        segment = shared_memory.SharedMemory(create=True, size=size)
        self._segments.append(segment)
        return np.ndarray(shape, self.dtype, buffer=segment.buf)

    def append(self, row) -> None:
        """Append one row.

        Parameters
        ----------
        row : scalar or array_like
            Of shape ``row_shape``.
        """
        k = self.size
        if k == len(self.array):
            self._grow()
        self.array[k] = row
        self.size = k + 1

    def _grow(self) -> None:
        grown = self._allocate(2 * len(self.array))
        grown[: self.size] = self.array[: self.size]
        self.array = grown  # one attribute write: a reader sees the old rows or the new

    def __len__(self) -> int:
        return self.size

    def __reduce__(self):
        if not self.shared:
            return _copied, (self.array[: self.size].copy(), self.row_shape, self.dtype.str)
        name = self._segments[-1].name
        return _attached, (name, self.array.shape, self.dtype.str, self.size)


class SquareSum:
    """Per-channel sum of the squares of rows added one at a time, summed in batches.

    :meth:`add` only keeps the row (a reference appended to a list, where squaring and adding
    cost two NumPy calls per row, and copying it one); a full batch, or a read of
    :attr:`total`, stacks the kept rows, squares them and adds them in order with a
    cumulative sum, which rounds exactly as adding one row's squares at a time does. A row
    must not change after it was added (the inputs a controller returns are fresh arrays).

    Parameters
    ----------
    m : int
        Channels per row.
    batch : int
        Rows stored before they are summed.

    Attributes
    ----------
    count : int
        Rows added.
    """

    def __init__(self, m: int, batch: int = 256):
        self._sum = np.zeros((1, m))
        self._kept: list[np.ndarray] = []
        self._batch, self.count = batch, 0

    def add(self, row: np.ndarray) -> None:
        """Add one row.

        Parameters
        ----------
        row : ndarray, shape (m,)
            The row whose squares are added; kept until its batch is summed.
        """
        kept = self._kept
        kept.append(row)
        self.count += 1
        if len(kept) == self._batch:
            self._flush()

    def _flush(self) -> None:
        if self._kept:
            rows = np.vstack([self._sum, *self._kept])
            rows[1:] *= rows[1:]
            self._sum[0] = np.cumsum(rows, axis=0)[-1]
            self._kept.clear()

    @property
    def total(self) -> np.ndarray:
        """The sum of the squares of every row added, per channel."""
        self._flush()
        return self._sum[0].copy()


def _copied(rows: np.ndarray, row_shape, dtype) -> GrowingArray:
    out = GrowingArray(row_shape, dtype, capacity=len(rows))
    out.array[: len(rows)] = rows
    out.size = len(rows)
    return out


def _attached(name: str, shape, dtype, size: int) -> GrowingArray:
    """The first ``size`` rows of the segment ``name``, copied into a private array (in the
    worker process; the creator of the segment unlinks it)."""
    segment = _open(name)
    try:
        rows = np.ndarray(shape, np.dtype(dtype), buffer=segment.buf)[:size].copy()
    finally:
        segment.close()
    return _copied(rows, tuple(shape[1:]), dtype)


def _open(name: str):
    """Attach the segment ``name`` without handing it to the resource tracker, which would
    unlink it when this process ends (before Python 3.13 attaching registers it too)."""
    if sys.version_info >= (3, 13):
        return shared_memory.SharedMemory(name, track=False)
    register = resource_tracker.register
    resource_tracker.register = lambda *args, **kwargs: None
    try:
        return shared_memory.SharedMemory(name)
    finally:
        resource_tracker.register = register


def _release(segments: list) -> None:
    for segment in segments:
        try:
            segment.close()
        except BufferError:  # a view of its rows is still alive: the mapping goes with it
            pass
        try:
            segment.unlink()
        except FileNotFoundError:
            pass
