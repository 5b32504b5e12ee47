"""Where the heavy solves run: on the sampling path, or off it in a worker thread or process.

A phase's policy iteration, the identification with its error bars, the validation and the
final LQR take milliseconds to a tenth of a second; a sample period at 1 kHz is one
millisecond. The controller asks its :class:`Solver` for each of them and, until the answer is
*due*, holds its current law (the stage's input, exploration included) and keeps recording.

Modes (``ControllerSettings.solves``):

``"inline"``
    Solve at once, on the sampling path; the answer is due at the same sample. Simulations
    repeat exactly, and the samples are those of a controller that never waits.
``"deferred"``
    Solve in a worker thread; the answer is due exactly ``delay`` samples after the request
    (waiting for the worker if it is late). Repeatable like ``inline``, and the sampling path
    stays free as long as the worker keeps up.
``"background"``
    Solve in a worker thread; the answer is due at the first sample after the worker finished.
    For a real-time loop: nothing ever waits, but when the switch happens depends on the
    machine.
``"process"``
    Solve in a worker process (:mod:`~.worker`); the answer is due at the first sample after
    it came back. Like ``"background"``, but the solves never hold the sampling thread's
    interpreter; the samples reach the worker through shared memory. A worker that dies,
    raises or takes longer than ``timeout`` gives :class:`~.worker.SolveFailed`, which
    :meth:`Solver.poll` hands to ``on_failure`` (an event of the controller), never a hang.
    Close the solver (or the controller) to stop the worker.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor

from ..checks import ConfigError
from .worker import SolveFailed, SolveProcess

__all__ = ["SOLVE_MODES", "SOLVE_TIMEOUT", "Job", "Solver"]

#: The modes of :class:`Solver`.
SOLVE_MODES = ("inline", "deferred", "background", "process")

#: Seconds a solve in a worker process may take before it fails (``"process"`` mode).
SOLVE_TIMEOUT = 60.0


class Job:
    """A requested solve and what to do with its answer.

    Parameters
    ----------
    future : Future
        The solve (already done in ``inline`` mode; a worker process's request in
        ``"process"`` mode, with the same ``done`` and ``result``).
    apply : callable
        ``apply(t, x, answer) -> u``, called at the sample the answer is due.
    due_after : int or None
        Samples after the request at which the answer is due (``None``: when it is ready).
    """

    def __init__(self, future: Future, apply: Callable, due_after: int | None):
        self.future = future
        self.apply = apply
        self._left = due_after

    def due(self) -> bool:
        """Count one sample; ``True`` when the answer is to be used at this sample."""
        if self._left is None:
            return self.future.done()
        self._left -= 1
        return self._left <= 0

    def answer(self):
        """The solve's result (waits for the worker if needed; re-raises its exception)."""
        return self.future.result()


class Solver:
    """Runs the controller's heavy solves in one of :data:`SOLVE_MODES`.

    The controller waits for one solve at a time: :meth:`request` it, :meth:`poll` it at every
    later sample until its answer is applied, :meth:`cancel` it when the stage it is for is
    left.

    Parameters
    ----------
    mode : str
        One of :data:`SOLVE_MODES`.
    delay : int
        Samples between a request and its answer in ``deferred`` mode (>= 1).
    timeout : float
        Seconds a solve in the worker process may take (``"process"`` mode).

    Attributes
    ----------
    on_failure : callable or None
        ``on_failure(t, x, why, hold) -> u``, called instead of the answer's ``apply`` when a
        worker process gave none (:class:`~.worker.SolveFailed`); without it the failure is
        raised.
    """

    def __init__(self, mode: str = "inline", delay: int = 1, timeout: float = SOLVE_TIMEOUT):
        if mode not in SOLVE_MODES:
            raise ConfigError(f"solves must be one of {', '.join(SOLVE_MODES)}, got {mode!r}")
        if int(delay) < 1:
            raise ConfigError("the solve delay must be at least one sample")
        self.mode, self.delay = mode, int(delay)
        self._pool = self._process = None
        self.on_failure: Callable | None = None
        if mode == "process":
            self._process = SolveProcess(timeout)
        elif mode != "inline":
            # one worker, started now so that no request pays for starting a thread
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="icf-solver")
            self._pool.submit(lambda: None).result()
            weakref.finalize(self, self._pool.shutdown, wait=False)
        self._job: Job | None = None  # the solve whose answer the controller waits for

    def submit(self, solve: Callable, apply: Callable) -> Job:
        """Request ``solve()``; ``apply(t, x, answer)`` is to be called when it is due.

        Parameters
        ----------
        solve : callable
            Takes nothing; must read only data frozen at the request.
        apply : callable
            ``apply(t, x, answer) -> u`` at the sample the answer is used.
        """
        if self._process is not None:
            return Job(self._process.submit(solve), apply, None)
        if self._pool is None:
            future: Future = Future()
            try:
                future.set_result(solve())
            except Exception as exc:  # re-raised by Job.answer, as from the worker
                future.set_exception(exc)
            return Job(future, apply, 0)
        due = self.delay + 1 if self.mode == "deferred" else None  # the request sample counts
        return Job(self._pool.submit(solve), apply, due)

    @property
    def waiting(self) -> bool:
        """``True`` while a requested solve's answer is still to be applied."""
        return self._job is not None

    def request(self, solve: Callable, apply: Callable, t: float, x, hold: Callable):
        """Ask for ``solve()``; hold the current law until ``apply`` is due (:meth:`poll`).

        Parameters
        ----------
        solve : callable
            Takes nothing; must read only data frozen at the request.
        apply : callable
            ``apply(t, x, answer) -> u`` at the sample the answer is used.
        t : float
            Sample time.
        x : ndarray
            Measured state.
        hold : callable
            ``hold(t, x) -> u``, the current law, until the answer is due.
        """
        self._job = self.submit(solve, apply)
        return self.poll(t, x, hold)

    def poll(self, t: float, x, hold: Callable):
        """``apply(t, x, answer)`` when the pending solve is due, else ``hold(t, x)``.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        hold : callable
            ``hold(t, x) -> u``, the current law, while the answer is not due.
        """
        job = self._job
        if not job.due():
            return hold(t, x)
        self._job = None
        try:
            answer = job.answer()
        except SolveFailed as exc:
            if self.on_failure is None:
                raise
            return self.on_failure(t, x, str(exc), hold)
        return job.apply(t, x, answer)

    def cancel(self) -> None:
        """Forget the pending solve: its answer is for a stage being left."""
        self._job = None

    def close(self) -> None:
        """Stop the worker (after the solve it is running; a worker process gets a second)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False)
        if self._process is not None:
            self._process.close()

    def __enter__(self) -> Solver:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
