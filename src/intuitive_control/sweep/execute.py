"""Running a sweep: its runs in parallel on any executor, each result stored as it arrives.

Runs execute through any ``concurrent.futures.Executor``: a process pool on all cores by
default, or a Dask cluster. The pool's workers are started with the ``spawn`` method, never
forked: a fork copies the parent's threads' locks (JAX, BLAS) and can deadlock the child.
Every finished run is committed to ``DIR/results.sqlite`` at once (see
:mod:`~intuitive_control.sweep.store`); running the sweep again skips the runs stored, so an
interrupted sweep resumes where it stopped and the runs it had finished keep their numbers.
"""

from __future__ import annotations

import contextlib
import copy
import multiprocessing
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import ConfigError
from ..method.worker import BLAS_THREAD_VARIABLES
from .plan import RunTask, plan_runs
from .progress import Progress
from .spec import SweepSpec
from .store import ResultStore, pack_series

__all__ = [
    "START_METHOD",
    "WORKER_THREADS",
    "SweepResult",
    "make_executor",
    "run_sweep",
    "run_task",
]

#: How the local pool starts its worker processes.
START_METHOD = "spawn"

#: Threads of the numerical libraries in each worker of the local pool: the pool already runs
#: a process per core, and a BLAS that starts a thread per core in every worker spins on cores
#: the other workers hold (two workers on two cores: the bootstrap of a helicopter run took
#: 13-15 s instead of 1 s). A variable the user has set is left as it is. Dask's nanny sets
#: the same variables in its workers (``distributed.nanny.pre-spawn-environ``).
WORKER_THREADS = {v: "1" for v in BLAS_THREAD_VARIABLES}


def run_task(payload: Mapping) -> dict:
    """Run one sweep run (the function executors call); returns its record and time series.

    A run that fails deterministically (bad configuration, diverged simulation) is recorded
    with ``status = "error"`` so that a resumed sweep does not repeat it.

    Parameters
    ----------
    payload : mapping
        :meth:`RunTask.payload` of the run.

    Returns
    -------
    dict
        ``run_id``, ``setting_index``, ``label``, ``N``, ``Ts``, ``repeat``, ``seeds``,
        ``status`` (``"ok"`` or ``"error"``), ``error``, ``result`` (the ``icf run --json``
        record), ``wall_seconds`` and ``series`` (the time series as
        :func:`~intuitive_control.sweep.store.pack_series` bytes, ``None`` for an error).
    """
    from ..config.scenario import parse_scenario
    from ..experiments.record import result_to_dict
    from ..experiments.run import run_scenario

    record = {
        k: payload[k] for k in ("run_id", "setting_index", "label", "N", "Ts", "repeat", "seeds")
    }
    start = time.perf_counter()
    try:
        scenario = parse_scenario(copy.deepcopy(payload["scenario"]), source=payload["source"])
        run = run_scenario(scenario, gains=False)  # the store keeps no gains
        record.update(status="ok", error=None, result=result_to_dict(run))
        series = pack_series(run.simulation)
    except (ConfigError, FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        record.update(status="error", error=f"{type(exc).__name__}: {exc}", result=None)
        series = None
    record["wall_seconds"] = time.perf_counter() - start
    record["series"] = series
    return record


def _quiet_worker() -> None:
    """Worker processes leave interrupts to the parent, which stops them (no tracebacks)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def make_executor(
    *, workers: int | None = None, scheduler: str | None = None
) -> Iterator[Executor]:
    """An executor for :func:`run_sweep`, closed on exit.

    Parameters
    ----------
    workers : int, optional
        Processes of the local pool (all cores by default), started with
        :data:`START_METHOD`. Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask scheduler (``"tcp://host:8786"``); the runs then execute on that
        cluster through ``dask.distributed.Client(address).get_executor()``.

    Raises
    ------
    ConfigError
        For ``workers < 1``, or a scheduler address without Dask installed.
    """
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError(
                "running on a Dask cluster needs dask.distributed: install it with "
                "pip install 'intuitive-control[dask]' (or pip install 'dask[distributed]')"
            ) from None
        try:
            client = Client(scheduler, timeout=30)
        except OSError as exc:
            raise ConfigError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
        try:
            yield client.get_executor()
        finally:
            client.close()
        return
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise ConfigError("workers must be >= 1")
    with _worker_environment(), _local_pool(workers) as pool:
        yield pool


@contextlib.contextmanager
def _worker_environment() -> Iterator[None]:
    """:data:`WORKER_THREADS` in the environment the pool's workers are spawned with (the
    pool spawns them as runs are submitted), as long as the pool is open."""
    added = [name for name in WORKER_THREADS if name not in os.environ]
    os.environ.update({name: WORKER_THREADS[name] for name in added})
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


@contextlib.contextmanager
def _local_pool(workers: int | None) -> Iterator[Executor]:
    pool = ProcessPoolExecutor(
        max_workers=workers or os.cpu_count() or 1,
        mp_context=multiprocessing.get_context(START_METHOD),
        initializer=_quiet_worker,
    )
    try:
        yield pool
    except BaseException:
        # Interrupted (Ctrl-C, a kill signal turned exception, a failing hook): the runs in
        # progress are abandoned rather than waited for; finished runs are already on disk.
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out_dir : Path
        Where ``results.sqlite`` lives.
    records : tuple of dict
        One record per planned run, in plan order (from disk or just computed), without the
        time series (:func:`~intuitive_control.sweep.store.read_series` reads them).
    skipped : int
        Runs found on disk and not run again.
    ran : int
        Runs executed now.
    lost : int
        Runs whose worker crashed (not recorded; a rerun retries them).
    wall_seconds : float
        Time spent.
    """

    spec: SweepSpec
    out_dir: Path
    records: tuple
    skipped: int
    ran: int
    lost: int
    wall_seconds: float


def run_sweep(
    spec: SweepSpec,
    out_dir,
    *,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    on_record: Callable[[dict, int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run the sweep's missing runs and commit each result to ``out_dir/results.sqlite``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out_dir : path-like
        Output directory (created). Runs already stored there are skipped.
    executor : concurrent.futures.Executor, optional
        Where the runs execute (left open). By default a process pool of ``workers``.
    workers : int, optional
        Size of the default process pool (all cores by default).
    progress : bool
        Show done/total and an ETA on stderr.
    on_record : callable, optional
        ``on_record(record, done, total)`` after each record is on disk. An exception raised
        here stops the sweep (pending runs are cancelled) and propagates.
    log : callable, optional
        Receives one-line messages (resume and crash notices); ``print`` to stderr by default.

    Returns
    -------
    SweepResult
    """
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    out = Path(out_dir)
    tasks = plan_runs(spec)
    start = time.perf_counter()
    with ResultStore(out) as store:
        stored = store.run_ids() & {t.run_id for t in tasks}
        # longest phases first (N windows of Ts seconds), so that no long run starts last
        # while the other workers idle; the records keep the plan's order
        pending = sorted((t for t in tasks if t.run_id not in stored), key=lambda t: -t.N * t.Ts)
        if stored:
            say(
                f"{spec.name}: {len(stored)} of {len(tasks)} runs already in {store.path}; "
                f"running the other {len(pending)}"
            )
        bar = Progress(len(tasks), len(stored), spec.name, enabled=progress)
        ran = lost = 0
        try:
            if pending:
                with contextlib.ExitStack() as stack:
                    ex = executor
                    if ex is None:
                        ex = stack.enter_context(make_executor(workers=workers))
                    futures: dict[Future, RunTask] = {
                        ex.submit(run_task, t.payload()): t for t in pending
                    }
                    try:
                        remaining = set(futures)
                        while remaining:
                            done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
                            for fut in done:
                                task = futures[fut]
                                try:
                                    record = fut.result()
                                except Exception as exc:  # a crashed worker, not the run
                                    lost += 1
                                    say(
                                        f"{spec.name}: run {task.label} #{task.repeat} was "
                                        f"lost ({type(exc).__name__}: {exc}); rerun to retry"
                                    )
                                    bar.update()
                                    continue
                                series = record.pop("series", None)
                                store.add(record, series)
                                ran += 1
                                bar.update()
                                if on_record is not None:
                                    on_record(record, len(stored) + ran, len(tasks))
                    finally:
                        for fut in futures:
                            fut.cancel()
        finally:
            bar.close()
        by_id = {r["run_id"]: r for r in store.records({t.run_id for t in tasks})}
    return SweepResult(
        spec,
        out,
        tuple(by_id[t.run_id] for t in tasks if t.run_id in by_id),
        len(stored),
        ran,
        lost,
        time.perf_counter() - start,
    )
