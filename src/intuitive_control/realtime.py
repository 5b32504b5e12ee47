"""A fixed-rate loop that runs a controller against real hardware (or a plant in real time).

:func:`run_realtime` reads the state, calls ``controller.step(t, x)``, writes the input, and
waits for the next sample time, at a fixed rate. A sample whose work ends after the next
sample time is an *overrun*: the loop counts it and skips to the next sample time still ahead
(it never runs late samples back to back). The heavy solves must run off the sampling path so
that no ``step`` takes longer than a sample period: by default the loop moves a
:class:`~intuitive_control.method.controller.HybridController` that has taken no sample yet to
``solves="process"`` (a worker process, whose solves never hold the sampling thread's
interpreter) and closes that worker when it ends.

The learning rests on the input switching exactly at the sample times: an input written a
few microseconds after its state was read acts partly over the wrong interval, and on the
Harrier at 1 kHz a 10 us delay already stops the phases from ending (a diagnostic run, not in
the repository). With ``ControllerSettings(input_delay=1)`` the loop writes each input at the
next sample time, just before reading the next state, and the controller pairs every interval
with the input that acted over it.

Two interpreter settings decide how long the sampling thread can be kept from running while a
solve runs in another thread: the thread switch interval, which bounds how long the sampling
thread waits for the solver thread to give way (``switch_interval``), and the garbage
collector, whose automatic collections hold every thread, in whichever thread they start, for
milliseconds (``collect_in_slack``). A third is the BLAS library's threads (``blas_threads``):
a small LAPACK call (the matrix exponential of a re-discretization after an overrun, an SVD)
that hands work to a second BLAS thread waits until the scheduler runs that thread, and on a
busy machine a 6 x 6 exponential took 32 ms at the median with two threads against 22 us
with one. All are restored when the loop ends.
"""

from __future__ import annotations

import gc
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from .checks import ConfigError
from .method.solver import SOLVE_MODES
from .method.store import refill_shared_stores

__all__ = ["LoopStats", "run_realtime"]


@dataclass(frozen=True)
class LoopStats:
    """Timing of a :func:`run_realtime` loop.

    Attributes
    ----------
    rate : float
        Samples per second asked for.
    samples : int
        Samples taken.
    overruns : int
        Samples whose work ended after the next sample time.
    skipped : int
        Sample times left out after overruns.
    step_us : ndarray
        Wall time of each ``controller.step`` call in microseconds.
    late_us : ndarray
        How late each read began after its sample time, in microseconds.
    """

    rate: float
    samples: int
    overruns: int
    skipped: int
    step_us: np.ndarray
    late_us: np.ndarray

    def summary(self) -> str:
        """Two lines: step latency and lateness percentiles, and the overrun count."""
        if not self.samples:
            return "no samples"
        s, lat = self.step_us, self.late_us
        return (
            f"{self.samples} samples at {self.rate:g} Hz: step() p50 {np.median(s):.1f} us, "
            f"p99 {np.percentile(s, 99):.1f} us, max {s.max():.0f} us\n"
            f"reads began late by p50 {np.median(lat):.1f} us, "
            f"p99 {np.percentile(lat, 99):.1f} us, max {lat.max():.0f} us; "
            f"{self.overruns} overruns, {self.skipped} samples skipped"
        )


def run_realtime(
    controller,
    read_state: Callable[[], np.ndarray],
    write_input: Callable[[np.ndarray], None],
    rate: float,
    *,
    duration: float | None = None,
    stop: Callable[[object], bool] | None = None,
    spin: float = 2e-4,
    switch_interval: float | None = 5e-5,
    collect_in_slack: bool = True,
    blas_threads: int | None = 1,
    solves: str | None = "process",
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> LoopStats:
    """Run ``controller`` at ``rate`` samples per second until ``duration`` or ``stop``.

    In the slack of a sample (while at least half a period is left) the loop makes the young
    garbage collections (``collect_in_slack``) and the shared-memory store that the next stage
    of a controller with its solves in a process will take
    (:func:`~intuitive_control.method.store.refill_shared_stores`), which that stage's first
    sample made before.

    Parameters
    ----------
    controller : object
        Has ``step(t, x) -> u`` (a :class:`~intuitive_control.method.controller.HybridController`
        or anything with the same method). When its ``settings.input_delay`` is 1, each input
        is written at the next sample time instead of at once.
    read_state : callable
        ``read_state() -> x``, the measured state now; or ``-> (t, x)`` with ``t`` the
        sampling instant on ``clock``'s time scale, when the reader knows it (a time stamp
        off by a microsecond acts like measurement noise of ``|dx/dt|`` times 1e-6).
    write_input : callable
        ``write_input(u)``, applies the input until the next call.
    rate : float
        Samples per second.
    duration : float, optional
        Seconds to run; without it the loop runs until ``stop`` says so.
    stop : callable, optional
        ``stop(controller) -> bool``, asked after every sample.
    spin : float
        Seconds before a sample time at which the loop stops sleeping and spins, since
        ``sleep`` wakes up late by tens to hundreds of microseconds.
    switch_interval : float or None
        Python's thread switch interval during the loop (seconds): how long the sampling
        thread may wait for a solver thread to give way. ``None`` keeps the interpreter's.
    collect_in_slack : bool
        Switch the automatic garbage collection off during the loop and collect the young
        generations in the loop instead, after a sample's work and only while at least half a
        period is left before the next sample time, when the collector's own thresholds say a
        collection is due. The objects that exist when the loop starts are frozen out of these
        collections (``gc.freeze``, unless some already are), and full collections wait until
        the loop ends. Nothing changes when the collector is already off.
    blas_threads : int or None
        Threads of the BLAS and OpenMP libraries of this process during the loop
        (``threadpoolctl``); ``None`` keeps them. The default 1 keeps the sampling path's small
        solves on its own thread.
    solves : str or None
        Where a :class:`~intuitive_control.method.controller.HybridController` that has taken
        no sample yet runs its heavy solves from now on (:data:`~.method.solver.SOLVE_MODES`;
        it is reset to them), its worker closed when the loop ends. ``None`` keeps the
        controller's own ``solves``, as does a controller that has taken samples.
    clock, sleep : callable
        Time source and sleep; replaceable for tests.

    Returns
    -------
    LoopStats
        Step latencies, lateness and overruns.
    """
    if not rate > 0:
        raise ConfigError("rate must be > 0")
    if duration is None and stop is None:
        raise ConfigError("give a duration or a stop condition")
    if solves is not None and solves not in SOLVE_MODES:
        raise ConfigError(f"solves must be one of {', '.join(SOLVE_MODES)}, got {solves!r}")
    switched = _use_solves(controller, solves)
    period = 1.0 / rate
    delayed = getattr(getattr(controller, "settings", None), "input_delay", 0) == 1
    n_max = None if duration is None else int(round(duration * rate))
    steps, late = [], []
    overruns = skipped = 0
    old_interval = sys.getswitchinterval()
    if switch_interval is not None:
        sys.setswitchinterval(switch_interval)
    collect = collect_in_slack and gc.isenabled()
    freeze = collect and gc.get_freeze_count() == 0
    limits = None if blas_threads is None else threadpool_limits(blas_threads)
    if collect:
        gc.disable()
    if freeze:
        gc.freeze()  # the objects of before the loop stay out of its collections
    try:
        t0 = clock()
        k = 0
        pending = None  # with a delay, the input to write at the next sample time
        while n_max is None or k < n_max:
            target = t0 + k * period
            while True:
                now = clock()
                if now >= target:
                    break
                if target - now > spin:
                    sleep(target - now - spin)
            if pending is not None:
                write_input(pending)
            t_read = clock()  # the sampling instant: a read takes the state as of its start
            x = read_state()
            if isinstance(x, tuple):  # (t, x): the reader knows its sampling instant
                t_read, x = x
            t_step = clock()
            u = controller.step(t_read - t0, x)
            t_done = clock()
            if delayed:
                pending = u
            else:
                write_input(u)
            steps.append(t_done - t_step)
            late.append(t_read - target)
            if stop is not None and stop(controller):
                break
            k += 1
            end = clock()
            if end > t0 + k * period:  # the work ran past the next sample time
                overruns += 1
                ahead = int(np.ceil((end - t0) / period))
                if n_max is not None:  # sample times past the end are not skipped samples
                    ahead = min(ahead, n_max)
                skipped += ahead - k
                k = ahead
            elif end < t0 + (k - 0.5) * period:  # a sample's slack: what can wait for it
                if collect:
                    _collect_young()
                if clock() < t0 + (k - 0.5) * period:
                    refill_shared_stores()  # the next stage's samples in shared memory
    finally:
        if limits is not None:
            limits.restore_original_limits()
        if switched:
            controller.close()
        sys.setswitchinterval(old_interval)
        if freeze:
            gc.unfreeze()
        if collect:
            gc.enable()
    return LoopStats(
        float(rate),
        len(steps),
        overruns,
        skipped,
        np.array(steps) * 1e6,
        np.array(late) * 1e6,
    )


def _use_solves(controller, solves: str | None) -> bool:
    """Move a fresh controller's solves to ``solves``; ``True`` when its mode changed."""
    settings = getattr(controller, "settings", None)
    if solves is None or getattr(settings, "solves", solves) == solves:
        return False
    if getattr(controller, "events", True) or not hasattr(controller, "reset"):
        return False  # not a HybridController, or one that has taken samples: left as it is
    controller.reset(solves=solves)
    return True


def _collect_young() -> None:
    """The collection the automatic collector would make now, short of a full one."""
    count, threshold = gc.get_count(), gc.get_threshold()
    if threshold[0] and count[0] > threshold[0]:
        gc.collect(1 if count[1] >= threshold[1] else 0)
