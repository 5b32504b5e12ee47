"""The window recorder: samples collected window by window and integrated, when asked for,
into the rows of the learning regression (:class:`~.windows.WindowData`).
"""

from __future__ import annotations

import copy

import numpy as np

from ..checks import ConfigError
from .fresh import FreshFactor
from .noise import covariance_from_moments, noise_to_signal, second_difference_moments
from .quadrature import window_integrals
from .rates import derived_states
from .regression import (
    GRAM_RESOLVED,
    gram_condition,
    regression_condition,
    regressors,
    singular_condition,
)
from .store import new_store
from .windows import WindowData

__all__ = [
    "KEEP_BOUND",
    "WindowRecorder",
    "exceeds",
    "fresh_factor",
    "recorder_for",
]

#: :meth:`WindowRecorder.condition` keeps the Gram matrix's extreme eigenvectors for
#: :func:`exceeds` when it finds a condition number beyond this factor times
#: the limit: nearer the limit the kept vectors would prove nothing at the next window.
KEEP_BOUND = 2.0


class WindowRecorder:
    """Collects samples window by window and integrates them into the rows of Eqs. 4.24-4.26.

    The input is held constant over blocks of ``hold`` samples, and every block is integrated
    with the closed Newton-Cotes rule exact over it (:mod:`~intuitive_control.method.quadrature`:
    the product of the linear interpolants for ``hold=1``, Simpson for ``hold=2``, Boole for
    ``hold=4``). Measured on
    ``harrier-unknown-ab`` at 1 kHz (``python benchmarks/bench_convergence.py``, quoted in
    docs/method.md): ``||P1 - P1*||_F`` is 1.8e-3 with hold 1, 1.7e-8 with hold 2 and 3.9e-13
    with hold 4.

    :meth:`add`, called once per sample, only stores the sample and counts blocks and windows,
    so that it costs a few microseconds on the sampling path. The integrals of every window
    closed since the last request are computed together, vectorized over the windows, when
    the windows are asked for (:meth:`data`, :meth:`condition`, :meth:`noise_covariance`);
    a request for the first ``upto`` windows touches nothing :meth:`add` writes later, so it
    may run in another thread while samples keep arriving.

    Parameters
    ----------
    n, m : int
        State and input dimensions.
    window : float
        Window length in seconds (rounded to whole blocks).
    hold : int
        Samples per input block: 1, 2 or 4.
    delay : int
        Samples between the sample an input is computed at and the sample it acts from
        (``ControllerSettings.input_delay``): 0 or 1. With 1, a window (re)opens at the sample
        after :meth:`start` or :meth:`reopen`, so that every block is held by one input.
    derivatives : sequence of (int, int), optional
        Pairs ``(i, j)``: state ``i`` is the time derivative of state ``j`` (a rate
        synthesized by the rig from a measured angle, through a filter whose lag would bias
        every learned matrix). The windows replace the measured ``x_i`` by the derivative of
        a cubic fitted by least squares to ``x_j`` over ``span`` seconds either side of each
        sample (:func:`~.rates.local_derivative`), which has no lag; a window therefore closes
        only once ``span`` seconds of samples follow it.
    span : float
        Half-width of the fit in seconds (> 0 when ``derivatives`` are given).
    shared : bool
        Keep the samples in shared memory, for solves in a worker process
        (:mod:`~.samples`).
    """

    def __init__(
        self,
        n: int,
        m: int,
        window: float,
        hold: int = 2,
        delay: int = 0,
        *,
        derivatives=(),
        span: float = 0.0,
        shared: bool = False,
    ):
        if hold not in (1, 2, 4):
            raise ConfigError("the learning input hold must be 1, 2 or 4 samples")
        if delay not in (0, 1):
            raise ConfigError("the input delay must be 0 or 1 samples")
        self.n, self.m, self.window, self.hold, self.delay = n, m, window, hold, delay
        self.derivatives = tuple((int(i), int(j)) for i, j in derivatives)
        if self.derivatives and not span > 0:
            raise ConfigError("derived rates need a fit span > 0 seconds")
        self._lag = float(span) if self.derivatives else 0.0
        self.shared = shared
        self._opening = False
        self._clear()

    def _clear(self):
        # a fresh store, never cleared in place: a frozen view in another thread may hold it
        # (one that holds no sample yet is kept: no view can read anything of it; a store in
        # shared memory costs its segments)
        if getattr(self, "_s", None) is None or self._s.t.size:
            self._s = new_store(self.n, self.m, self.shared)
        self._upto: int | None = None  # fixed window count of a frozen view
        self._samples: int | None = None  # and its sample count

    def frozen(self) -> WindowRecorder:
        """A read-only view of the windows closed so far, for a solve in another thread.

        It reads the same store, but only the windows closed now: samples added later, and a
        later :meth:`start`, do not change what it returns.
        """
        view = copy.copy(self)
        view._upto, view._samples = self.n_windows, self._s.t.size
        return view

    def start(self, t: float, x: np.ndarray) -> None:
        """Begin the first window at sample ``(t, x)`` (at the next sample with a delay);
        discards earlier data."""
        self._clear()
        self._open(t, x, continues=False)

    def reopen(self, t: float, x: np.ndarray) -> None:
        """Drop the window in progress and begin a new one at ``(t, x)``; keeps completed ones.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        """
        self._open(t, x, continues=False)

    def _open(self, t, x, *, continues):
        if self.delay and not continues and not self._opening:
            self._opening = True  # the input computed now acts from the next sample
            self._in_block = 0
            return
        self._opening = False
        s = self._s
        self._first = s.t.size
        if not continues:  # a new run of samples: windows still waiting for theirs are lost
            s.runs.append(self._first)
            s.pending.clear()
        self._continues = continues
        s.append(t, x, np.nan)  # no interval ends at an opening sample
        self._t_last = self._t_open = float(t)
        self._in_block = 0

    @property
    def block_start(self) -> bool:
        """``True`` when the input computed at the last sample acts from the start of a block
        (without a delay: the last sample closed a block)."""
        if self.delay:
            return self._opening or self._in_block == self.hold - 1
        return self._in_block == 0

    def add(self, t: float, x: np.ndarray, u_held: np.ndarray) -> bool:
        """Add the sample ``(t, x)``; ``u_held`` was applied since the previous sample.

        Returns ``True`` when this sample closed a window.
        """
        if self._opening:
            self._open(t, x, continues=False)
            return False
        in_block = self._in_block
        if in_block == 0 and t <= self._t_last:
            return False  # the sample that (re)opened the window
        s = self._s
        s.append(t, x, u_held)
        self._t_last = t
        settled = False
        if s.pending and t >= s.pending[0][3]:  # derived rates: windows followed by enough
            settled = True  # samples for the fit
            while s.pending and t >= s.pending[0][3]:
                s.windows.append(s.pending.pop(0)[:3])
        in_block += 1
        if in_block < self.hold:
            self._in_block = in_block
            return settled
        self._in_block = 0
        if t - self._t_open + 1e-6 * self.window < self.window:
            return settled
        last = s.t.size - 1
        if self._lag:
            settle = float(t) + self._lag * (1 - 1e-9)  # times are sums: allow rounding
            s.pending.append((self._first, last, self._continues, settle))
        else:
            s.windows.append((self._first, last, self._continues))
        # the closing sample opens the next window, continuing the run
        self._first, self._continues, self._t_open = last, True, float(t)
        return settled or not self._lag

    @property
    def n_windows(self) -> int:
        """Number of completed windows (of a frozen view: when it was made)."""
        return self._s.windows.size if self._upto is None else self._upto

    def _integrate(self, upto: int | None) -> int:
        """Integrate the windows closed before the first ``upto`` (by default all that this
        recorder or view can see) that are not integrated yet; return ``upto``."""
        s = self._s
        upto = self.n_windows if upto is None else min(upto, self.n_windows)
        if upto <= s.done:
            return upto
        todo = s.windows.array[s.done : upto]
        lo, hi = int(todo[0, 0]), int(todo[-1, 1])
        lo_prev = max(lo - 1, 0)  # hold 1 differences reach one sample back
        k = s.t.size if self._samples is None else self._samples  # samples this view sees
        times = s.t.array[:k]
        T = times[lo_prev : hi + 1].copy()
        X = derived_states(times, s.x.array[:k], s.runs, lo_prev, hi, self.derivatives, self._lag)
        U = s.u.array[lo_prev : hi + 1].copy()
        offset = lo_prev
        starts = todo[:, 0] - offset
        ends = todo[:, 1] - offset
        continues = todo[:, 2].astype(bool)
        lengths = ends - starts
        new: list[tuple] = []
        for L in np.unique(lengths):  # windows of equal sample counts, vectorized
            sel = np.flatnonzero(lengths == L)
            idx = starts[sel, None] + np.arange(L + 1)
            new += self._add_rows(sel, window_integrals(T[idx], X[idx], U[idx], self.hold))
            dd, count = second_difference_moments(
                T, X, U, starts[sel], int(L), continues[sel], self.hold
            )
            s.dd_sum += dd
            s.dd_count += count
        s.rows += sorted(new, key=lambda r: r[0])
        s.done = upto
        return upto

    def _add_rows(self, sel, r) -> list[tuple]:
        """Add windows ``sel`` (indices into the batch) to the sums; return their rows."""
        s = self._s
        s.trace_sum += float(np.einsum("wii->", r["Ixx"]))
        R = regressors(r["Ixx"], r["Iux"], True)
        s.gram += R.T @ R
        fields = [r[f] for f in ("dxx", "Ixx", "Iux", "dx", "Ix", "Iu")]
        fields += list(r["moments"]) + [r["t0"], r["duration"]]
        # row k: (its window's index, f[k] for every field f)
        return list(zip((s.done + int(j) for j in sel), *fields, strict=True))

    def relative_noise(self, upto: int | None = None) -> float:
        """:attr:`~.windows.WindowData.relative_noise` of the first ``upto`` windows (all by
        default).

        Parameters
        ----------
        upto : int, optional
            Number of windows; by default every closed one.
        """
        self._integrate(upto)
        S = self.noise_covariance(upto)
        return noise_to_signal(S, self._s.trace_sum, self._s.done, self.window)

    def noise_covariance(self, upto: int | None = None) -> np.ndarray:
        """Covariance of white measurement noise estimated from the samples so far.

        The second differences inside the windows keep only the noise once they are fitted on
        ``[y_k, u_k, u_k-1]`` (:func:`~.noise.covariance_from_moments`). Zeros until there are
        more second differences than regressors.

        Parameters
        ----------
        upto : int, optional
            Use the samples of the first ``upto`` windows; by default every closed one.
        """
        self._integrate(upto)
        return covariance_from_moments(self._s.dd_sum, self._s.dd_count, self.n)

    def condition(
        self, *, with_input: bool = True, upto: int | None = None, limit: float = np.inf
    ) -> tuple[int, float]:
        """Rank and condition number of the column-scaled regression of the first ``upto``
        windows (all by default), resolved as far as a decision against ``limit`` needs.

        From the running Gram matrix, or, where that cannot resolve them (a condition beyond
        :data:`~.regression.GRAM_RESOLVED` or a deficient rank) and ``limit`` lies beyond
        that resolution, from the data matrix's singular values
        (:func:`~.regression.regression_condition`; of all integrated windows, through a
        triangular factor updated with the windows added since the last such call).

        Parameters
        ----------
        with_input : bool
            Include the ``I_xu`` columns.
        upto : int, optional
            Number of windows; by default every closed one.
        limit : float
            The condition limit the caller decides against: a Gram figure beyond
            ``GRAM_RESOLVED`` already decides against a smaller one.
        """
        self._integrate(upto)
        k = self._s.gram.shape[0] if with_input else self.n * (self.n + 1) // 2
        rank, cond = gram_condition(self._s.gram[:k, :k])
        if (rank == k and cond <= GRAM_RESOLVED) or limit <= GRAM_RESOLVED:
            if KEEP_BOUND * limit < cond and limit <= GRAM_RESOLVED:
                self._s.bound(k).keep(self._s.gram[:k, :k])
            return rank, cond
        if (self.n_windows if upto is None else min(upto, self.n_windows)) != self._s.done:
            return regression_condition(self.data(upto), with_input=with_input)
        return singular_condition(self._s.triangular()[:k, :k], self._s.done)

    def data(self, upto: int | None = None) -> WindowData:
        """The first ``upto`` completed windows (all by default) as arrays.

        Parameters
        ----------
        upto : int, optional
            Number of windows; by default every closed one.
        """
        upto = self._integrate(upto)
        n, m = self.n, self.m
        shapes = [(n * (n + 1) // 2,), (n, n), (m, n), (n,), (n,), (m,)]
        shapes += [(n, n), (m, n), (n,), (m,), (), ()]
        stacked = self._s.columns(upto, len(shapes))
        cols = [c.reshape((-1,) + shape) for c, shape in zip(stacked, shapes, strict=True)]
        return WindowData(
            *cols[:6],
            self.noise_covariance(upto),
            self.window,
            tuple(cols[6:10]),
            cols[10],
            cols[11],
        )


def exceeds(recorder: WindowRecorder, *, with_input: bool = True, limit: float) -> bool:
    """Whether the running Gram matrix of every window ``recorder`` has closed proves,
    without an eigenvalue problem, that :meth:`WindowRecorder.condition` would exceed
    ``limit`` (:class:`~.rayleigh.ConditionBound`, from the eigenvectors kept by the last
    :meth:`~WindowRecorder.condition` that found the data beyond :data:`KEEP_BOUND` times a
    limit); ``False`` when it proves nothing or ``limit`` lies beyond the Gram matrix's
    resolution (:data:`~.regression.GRAM_RESOLVED`).

    Parameters
    ----------
    recorder : WindowRecorder
        The recorder (or a frozen view of it).
    with_input : bool
        Include the ``I_xu`` columns.
    limit : float
        The condition limit.
    """
    if limit > GRAM_RESOLVED:
        return False
    recorder._integrate(None)
    s = recorder._s
    k = s.gram.shape[0] if with_input else recorder.n * (recorder.n + 1) // 2
    return s.bound(k).exceeds(s.gram[:k, :k], limit)


def fresh_factor(recorder: WindowRecorder) -> FreshFactor:
    """The triangular factor of validation's full fresh regression over the windows of
    ``recorder`` (:class:`~.fresh.FreshFactor`), kept with its store (a view shares it), so
    that each check factors only the windows added since the last; a
    :meth:`~WindowRecorder.start` begins a new one.

    Parameters
    ----------
    recorder : WindowRecorder
        The validation stage's recorder (or a frozen view of it).
    """
    return recorder._s.fresh


def recorder_for(settings, n: int, m: int, hold: int, *, solved: bool = True) -> WindowRecorder:
    """A :class:`WindowRecorder` for a controller's ``settings``
    (:class:`~intuitive_control.method.settings.ControllerSettings`): its window length,
    input delay and derived rates, with ``hold`` samples per input block.

    Parameters
    ----------
    settings : ControllerSettings
        The controller's settings.
    n, m : int
        State and input dimensions.
    hold : int
        Samples per input block.
    solved : bool
        Its windows go to the controller's solver (in shared memory with
        ``solves="process"``); ``False`` for windows used only on the sampling path, whose
        shared segments would cost a few hundred microseconds at every start.
    """
    return WindowRecorder(
        n,
        m,
        settings.optimize.window,
        hold,
        settings.input_delay,
        derivatives=settings.derivatives,
        span=settings.derivative_span,
        shared=solved and settings.solves == "process",
    )
