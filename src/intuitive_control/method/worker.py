"""A worker process for the controller's heavy solves (``solves = "process"``).

A solve run in a thread of the sampling process shares its interpreter: whenever the solver
thread holds it, the sampling thread waits (in a 1 kHz loop that made the overruns four times
those of a fixed gain). :class:`SolveProcess` runs the solves in a process of their own,
started when it is made. A request is pickled and sent down a pipe: the solve is a function of
plain data (:mod:`~.conclude`), and the samples it reads travel as the names of their
shared-memory segments (:mod:`~.samples`), so the sampling thread writes a few kilobytes
whatever the number of samples (the Harrier's requests: 1.7 to 52 KB).
The answer comes back pickled and is read, without waiting, at a later sample.

A worker that dies, raises or outlives the request's timeout gives a :class:`SolveFailed`
answer instead of a hang; the worker is then replaced by a fresh one.
"""

from __future__ import annotations

import math
import mmap
import os
import pickle
import select
import signal
import socket
import subprocess
import sys
import time
import weakref
from collections.abc import Callable
from multiprocessing.connection import Connection

__all__ = ["BLAS_THREAD_VARIABLES", "WORKER_NICENESS", "SolveFailed", "SolveProcess"]

#: Niceness the worker adds to its own (POSIX): on a busy machine the scheduler runs the
#: sampling process first.
WORKER_NICENESS = 5

#: Environment variables that set BLAS threads; the worker gets 1 where they are not set.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class SolveFailed(RuntimeError):
    """A solve that gave no answer: its worker process died, raised or took too long."""


class SolveProcess:
    """One worker process that runs pickled solves one at a time, in order.

    Parameters
    ----------
    timeout : float
        Seconds a request may take (queued behind earlier ones included, the worker's start
        not) before it fails and the worker is replaced.
    """

    #: Seconds a worker may take to start (import its modules) before its requests fail.
    STARTUP = 60.0

    def __init__(self, timeout: float = 60.0):
        self.timeout = float(timeout)
        self._process = self._finalizer = None
        self._sent = 0  # requests sent, the key of the last
        self._failed: dict[int, str] = {}  # requests that could not be sent
        self._start()

    def _start(self) -> None:
        # a fresh interpreter running this module (not multiprocessing's spawn, which would
        # import the caller's main script again), on this process's import path, with one
        # BLAS thread unless told otherwise: the sampling thread keeps a core
        here, there = socket.socketpair()
        env = {**{v: "1" for v in BLAS_THREAD_VARIABLES}, **os.environ}
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)
        self._counter = _AnswerCounter()
        fds = (there.fileno(),) + self._counter.fds
        self._process = subprocess.Popen(
            [sys.executable, "-c", _ENTRY, *map(str, fds)],
            pass_fds=fds,
            env=env,
            stdin=subprocess.DEVNULL,
        )
        there.close()
        self._counter.opened()
        self._connection = Connection(here.detach())
        # one poll object kept: Connection.poll() builds a selector per call (12 us against 2)
        self._poll = select.poll()
        self._poll.register(self._connection.fileno(), select.POLLIN)
        self._started, self._ready = time.monotonic(), math.inf  # until it says it is ready
        if self._finalizer is not None:
            self._finalizer.detach()
        self._finalizer = weakref.finalize(self, _stop, self._process, self._connection)

    @property
    def pid(self) -> int | None:
        """Process id of the current worker (``None`` once closed)."""
        return None if self._process is None else self._process.pid

    def submit(self, solve: Callable) -> _Request:
        """Send ``solve`` to the worker; return the request, whose ``done()`` looks for the
        answer without waiting and whose ``result()`` gives it (or raises
        :class:`SolveFailed`).

        Parameters
        ----------
        solve : callable
            Takes nothing; picklable (a module function or a bound method of plain data).
        """
        if self._process is None:
            self._start()
        self._sent += 1
        deadline = time.monotonic() + self.timeout
        message = self._sent.to_bytes(8, "little") + pickle.dumps(solve, -1)
        try:
            self._connection.send_bytes(message)
        except OSError:  # the worker had ended
            self._restart()
            self._failed[self._sent] = "the solver process had ended"
        return _Request(self, self._sent, deadline)

    def _read(self, key: int, deadline: float):
        """The answer to request ``key`` if it has come, else ``None`` (never waits)."""
        if key in self._failed:
            return False, self._failed.pop(key)
        if not self._counter.changed():  # nothing sent back: no system call
            return None
        try:
            while self._poll.poll(0):
                got, ok, value = pickle.loads(self._connection.recv_bytes())
                if got == key:
                    return ok, value
                if got == 0:  # the worker has started
                    self._ready = time.monotonic()
                # else the answer to a request given up (cancelled): dropped
        except (EOFError, OSError):
            code = _wait(self._process, 0.1)
            self._restart()
            return False, f"the solver process died (exit code {code})"
        now = time.monotonic()
        if now > max(deadline, self._ready + self.timeout):
            self._restart()
            return False, f"no answer within {self.timeout:g} s (the solver process was stopped)"
        if now > self._started + self.STARTUP and self._ready == math.inf:
            self._restart()
            return False, f"the solver process did not start within {self.STARTUP:g} s"
        return None

    def _restart(self) -> None:
        """Replace the worker: answers still owed by the old one are lost."""
        _stop(self._process, self._connection, wait=0.0)
        self._start()

    def close(self) -> None:
        """Stop the worker (it finishes the solve it runs, for up to a second)."""
        if self._process is not None:
            self._finalizer.detach()
            _stop(self._process, self._connection)
            self._process = None

    def __enter__(self) -> SolveProcess:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Request:
    """A request sent to a :class:`SolveProcess`, with a non-blocking look at its answer."""

    def __init__(self, worker: SolveProcess, key: int, deadline: float):
        self._worker, self._key, self._deadline = worker, key, deadline
        self._answer = None

    def done(self) -> bool:
        """``True`` once the answer (or the failure) is in."""
        if self._answer is None:
            self._answer = self._worker._read(self._key, self._deadline)
        return self._answer is not None

    def result(self):
        """The solve's result; raises :class:`SolveFailed` when it gave none (waits, polling,
        until it has come or failed)."""
        while not self.done():
            time.sleep(1e-4)
        ok, value = self._answer
        if not ok:
            raise SolveFailed(value)
        return value


def _stop(process, connection, wait: float = 1.0) -> None:
    try:
        connection.send_bytes(b"")
    except OSError:
        pass
    if process is not None and _wait(process, wait) is None:
        process.kill()
        _wait(process, 1.0)
    connection.close()


def _wait(process, seconds: float) -> int | None:
    """The exit code of ``process`` after waiting up to ``seconds`` (``None``: still runs)."""
    try:
        return process.wait(seconds)
    except subprocess.TimeoutExpired:
        return None


class _AnswerCounter:
    """How many messages the worker has sent, in memory both processes map (Linux:
    ``memfd_create``), so that a sample looks for an answer with one read instead of a poll
    of the pipe (a system call, 1-2 us and more on a busy machine). Every
    :data:`LOOK_EVERY`-th look, and on systems without it every look, says "changed", so that
    the pipe is polled anyway: that is where a dead worker and a timeout are noticed."""

    #: Looks between two polls of the pipe without a new message.
    LOOK_EVERY = 64

    def __init__(self):
        self.fds: tuple[int, ...] = ()
        self._count = None
        if hasattr(os, "memfd_create"):
            fd = os.memfd_create("icf-answers")
            os.ftruncate(fd, 8)
            self.fds = (fd,)
            self._map = mmap.mmap(fd, 8)
            self._count = memoryview(self._map).cast("Q")
        self._seen, self._looks = -1, 0

    def opened(self) -> None:
        """The worker has its copy of the descriptor: close ours (the mapping stays)."""
        for fd in self.fds:
            os.close(fd)

    def changed(self) -> bool:
        """``True`` when the worker may have sent a message since the last ``True``."""
        self._looks += 1
        if self._count is None or self._looks >= self.LOOK_EVERY:
            self._looks = 0
            return True
        count = self._count[0]
        if count == self._seen:
            return False
        self._seen, self._looks = count, 0
        return True


def _serve(connection, counter_fd: int | None = None) -> None:
    """The worker's loop: answer each request ``(key, solve)`` with ``(key, ok, value)``,
    counting the messages sent in the memory of ``counter_fd`` (:class:`_AnswerCounter`)."""
    from . import conclude  # noqa: F401  (the solves' modules, imported before the first)

    # Ctrl-C reaches the whole process group; the process that owns the worker stops it (a
    # request to stop, or the end of the connection), so the worker neither dies of it while
    # a run goes on nor prints the interrupt's traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if hasattr(os, "nice"):
        os.nice(WORKER_NICENESS)  # the scheduler prefers the sampling process
    if hasattr(os, "sched_setscheduler"):  # Linux: a request's arrival wakes the worker
        # without preempting the sampling process that sent it (no wake-up preemption)
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except OSError:
            pass

    count = None
    if counter_fd is not None:
        count = memoryview(mmap.mmap(counter_fd, 8)).cast("Q")

    def send(payload: bytes) -> None:
        connection.send_bytes(payload)
        if count is not None:
            count[0] += 1  # after the message: a reader that sees the count finds it

    send(pickle.dumps((0, True, None)))  # ready

    while True:
        try:
            message = connection.recv_bytes()
        except EOFError:
            return
        if len(message) < 8:  # the request to stop
            return
        key = int.from_bytes(message[:8], "little")
        try:
            solve = pickle.loads(message[8:])
            payload = pickle.dumps((key, True, solve()), -1)
        except Exception as exc:  # the solve raised, or its request or answer does not pickle
            payload = pickle.dumps((key, False, f"the solve raised {type(exc).__name__}: {exc}"))
        send(payload)


#: What the worker's interpreter runs: serve the connection whose descriptor it is given.
_ENTRY = (
    "import sys; from multiprocessing.connection import Connection; "
    f"from {__name__} import _serve; "
    "_serve(Connection(int(sys.argv[1])), *(int(fd) for fd in sys.argv[2:]))"
)
