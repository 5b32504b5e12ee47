"""Monte Carlo sweeps: a grid of settings times repeated seeded runs of one scenario.

A sweep spec (TOML; built-in specs ship in ``intuitive_control/sweeps/*.toml``)::

    name = "helicopter-sampling"          # required
    description = "..."                   # optional
    scenario = "helicopter-pitch"         # required: built-in scenario name, or a TOML path
                                          # (relative paths are relative to the spec file)
    runs = 10                             # repeats per setting (required, >= 1)
    seed = 2015                           # spec seed (required, >= 0)
    randomize = ["excitation.seed"]       # scenario keys given a fresh seed in every run

    [overrides]                           # optional: scenario keys changed for every run
    stabilize = { T = 2.0 }               # (deep-merged into the base scenario)

    [[settings]]                          # one table per grid point
    label = "Baseline"                    # required, unique
    N = 2000                              # windows of the optimize stage (min = max = N)
    Ts = 0.01                             # window length in seconds
    overrides = { ... }                   # optional, like [overrides], for this setting only

Run ``r`` of setting ``s`` sets ``optimize.window = Ts``, ``optimize.min_windows =
optimize.max_windows = N`` and, for the ``i``-th key of ``randomize``, the seed
``SeedSequence(seed, spawn_key=(r, i)).generate_state(1)[0]``: each run is repeatable on its own,
and run ``r`` of every setting draws the same seeds (common random numbers, so that differences
between settings come from the settings).

Every finished run is appended as one JSON line to ``results.jsonl`` in the output directory and
flushed to disk. A run is identified by the hash of its complete scenario (``run_id``); running
the sweep again skips the runs already on disk, so an interrupted sweep resumes where it stopped
and the runs it had finished keep their numbers. Runs execute in parallel through any
``concurrent.futures.Executor``: a process pool on all cores by default, or a Dask cluster.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..checks import ConfigError
from ..config.files import builtin_toml, read_toml

__all__ = [
    "SweepSetting",
    "SweepSpec",
    "RunTask",
    "SweepResult",
    "builtin_sweeps",
    "load_spec",
    "parse_spec",
    "plan_runs",
    "run_seeds",
    "run_task",
    "read_records",
    "make_executor",
    "run_sweep",
    "summarize",
    "summary_markdown",
    "write_summary_json",
    "write_sweep_plots",
    "RESULTS_FILE",
]

RESULTS_FILE = "results.jsonl"
_TOP = {"name", "description", "scenario", "runs", "seed", "randomize", "overrides", "settings"}
_SETTING = {"label", "N", "Ts", "overrides"}


# ----------------------------------------------------------------------------- spec
def _flatten(table: Mapping, where: str, prefix: str = "") -> tuple[tuple[str, object], ...]:
    """``{"a": {"b": 1}}`` as ``(("a.b", 1),)`` with lists made tuples (hashable, immutable)."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where} must be a table")
    out = []
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.extend(_flatten(value, where, path + "."))
        else:
            out.append((path, _freeze(value)))
    return tuple(out)


def _freeze(value):
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


def _thaw(value):
    if isinstance(value, tuple):
        return [_thaw(v) for v in value]
    return value


def _set_path(data: dict, path: str, value) -> None:
    keys = path.split(".")
    node = data
    for i, key in enumerate(keys[:-1]):
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            raise ConfigError(f"cannot set '{path}': '{'.'.join(keys[: i + 1])}' is not a table")
        node = child
    node[keys[-1]] = _thaw(value)


@dataclass(frozen=True)
class SweepSetting:
    """One grid point: ``N`` windows of ``Ts`` seconds, plus optional scenario overrides.

    Parameters
    ----------
    label : str
        Name in tables and figures.
    N : int
        Windows collected per optimize phase (``min_windows = max_windows = N``).
    Ts : float
        Window length in seconds.
    overrides : tuple of (str, object)
        Dotted scenario keys and their values, applied after the spec's overrides.
    """

    label: str
    N: int
    Ts: float
    overrides: tuple[tuple[str, object], ...] = ()

    def __post_init__(self):
        if not isinstance(self.label, str) or not self.label.strip():
            raise ConfigError("every setting needs a non-empty label")
        if isinstance(self.N, bool) or not isinstance(self.N, int) or self.N < 1:
            raise ConfigError(
                f"setting '{self.label}': N must be a whole number >= 1, got {self.N!r}"
            )
        if (
            isinstance(self.Ts, bool)
            or not isinstance(self.Ts, int | float)
            or not math.isfinite(self.Ts)
            or not self.Ts > 0
        ):
            raise ConfigError(f"setting '{self.label}': Ts must be a number > 0 s, got {self.Ts!r}")
        object.__setattr__(self, "Ts", float(self.Ts))


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec (see the module docstring).

    Attributes
    ----------
    name, description : str
        Identification.
    scenario : str
        The base scenario as written in the spec.
    base_source : str
        Where the base scenario was read from (built-in name or resolved path).
    base_json : str
        The base scenario's TOML data as canonical JSON (the spec is self-contained).
    runs : int
        Repeats per setting.
    seed : int
        Entropy of the per-run ``SeedSequence``.
    randomize : tuple of str
        Dotted scenario keys that get a fresh seed in every run.
    overrides : tuple of (str, object)
        Dotted scenario keys set for every run.
    settings : tuple of SweepSetting
        The grid.
    source : str
        Where the spec came from.
    """

    name: str
    scenario: str
    base_source: str
    base_json: str
    runs: int
    seed: int
    settings: tuple[SweepSetting, ...]
    randomize: tuple[str, ...] = ()
    overrides: tuple[tuple[str, object], ...] = ()
    description: str = ""
    source: str = ""

    def __post_init__(self):
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ConfigError(f"runs must be a whole number >= 1, got {self.runs!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be a whole number >= 0, got {self.seed!r}")
        if not self.settings:
            raise ConfigError("give at least one [[settings]] table")
        labels = [s.label for s in self.settings]
        if len(set(labels)) != len(labels):
            raise ConfigError("setting labels must be unique")

    @property
    def base(self) -> dict:
        """A fresh copy of the base scenario's data."""
        return json.loads(self.base_json)

    def with_runs(self, runs: int) -> SweepSpec:
        """The same sweep with ``runs`` repeats per setting (earlier runs keep their seeds)."""
        from dataclasses import replace

        return replace(self, runs=runs)


def builtin_sweeps() -> list[str]:
    """Names of the sweep specs shipped with the package."""
    return builtin_toml("sweeps")


def _read_scenario_data(name_or_path: str, base_dir: Path | None) -> tuple[dict, str]:
    data, source, _ = read_toml(name_or_path, "scenarios", "base scenario", base_dir=base_dir)
    return data, source


def _whole(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or float(value) != int(value):
        raise ConfigError(f"{what} must be a whole number, got {value!r}")
    return int(value)


def parse_spec(
    data: Mapping, *, source: str = "<dict>", base_dir: Path | None = None, runs: int | None = None
) -> SweepSpec:
    """Build a :class:`SweepSpec` from parsed TOML data and check every run it implies.

    Parameters
    ----------
    data : mapping
        The spec (see the module docstring).
    source : str
        Name used in error messages.
    base_dir : Path, optional
        Directory relative base-scenario paths are resolved against.
    runs : int, optional
        Overrides the spec's ``runs``.

    Raises
    ------
    ConfigError
        For unknown or missing keys, bad values, a missing base scenario, or a setting whose
        scenario does not parse.
    """
    try:
        return _parse_spec(data, source, base_dir, runs)
    except ConfigError as exc:
        raise ConfigError(f"sweep {source}: {exc}") from None


def _parse_spec(data, source, base_dir, runs) -> SweepSpec:
    if not isinstance(data, Mapping):
        raise ConfigError("the spec must be a table")
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(
            f"unknown key(s) at the top level: {', '.join(unknown)} (allowed: "
            f"{', '.join(sorted(_TOP))})"
        )
    for key in ("name", "scenario", "runs", "seed", "settings"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    base, base_source = _read_scenario_data(data["scenario"], base_dir)
    randomize = data.get("randomize", [])
    if not isinstance(randomize, list) or not all(isinstance(p, str) and p for p in randomize):
        raise ConfigError("randomize must be a list of dotted scenario keys")
    if len(set(randomize)) != len(randomize):
        raise ConfigError("randomize lists a key twice")
    settings_t = data["settings"]
    if not isinstance(settings_t, list) or not settings_t:
        raise ConfigError("give at least one [[settings]] table")
    settings = []
    for i, st in enumerate(settings_t, 1):
        if not isinstance(st, Mapping):
            raise ConfigError(f"settings {i} must be a table")
        bad = sorted(set(st) - _SETTING)
        if bad:
            raise ConfigError(
                f"unknown key(s) in settings {i}: {', '.join(bad)} (allowed: "
                f"{', '.join(sorted(_SETTING))})"
            )
        for key in ("label", "N", "Ts"):
            if key not in st:
                raise ConfigError(f"settings {i} needs '{key}'")
        N = st["N"]
        if isinstance(N, float) and N == int(N):
            N = int(N)
        settings.append(
            SweepSetting(
                label=str(st["label"]),
                N=N,
                Ts=st["Ts"],
                overrides=_flatten(st.get("overrides", {}), f"settings {i} overrides"),
            )
        )
    spec = SweepSpec(
        name=str(data["name"]),
        description=str(data.get("description", "")),
        scenario=str(data["scenario"]),
        base_source=base_source,
        base_json=json.dumps(base, sort_keys=True),
        runs=_whole(runs if runs is not None else data["runs"], "runs"),
        seed=_whole(data["seed"], "seed"),
        settings=tuple(settings),
        randomize=tuple(randomize),
        overrides=_flatten(data.get("overrides", {}), "overrides"),
        source=source,
    )
    _check_settings(spec)
    return spec


def _check_settings(spec: SweepSpec) -> None:
    """Parse the scenario of run 0 of every setting (bad keys or values fail here, not later)."""
    from ..config.scenario import parse_scenario

    for index, setting in enumerate(spec.settings):
        data = _scenario_data(spec, index, 0)
        where = f"setting '{setting.label}'"
        try:
            scenario = parse_scenario(data, source=f"{spec.base_source} ({where})")
        except ConfigError as exc:
            raise ConfigError(str(exc)) from None
        rate = scenario.settings.sample_rate
        hold = scenario.settings.optimize.hold
        samples = setting.Ts * rate
        if abs(samples - round(samples)) > 1e-6 * max(1.0, samples) or round(samples) < 1:
            raise ConfigError(
                f"{where}: Ts = {setting.Ts:g} s is {samples:g} samples at "
                f"{rate:g} Hz; it must be a whole number of samples"
            )
        if round(samples) % hold:
            raise ConfigError(
                f"{where}: Ts = {setting.Ts:g} s is {round(samples)} samples, not "
                f"a whole number of input blocks (optimize.hold = {hold})"
            )


def load_spec(name_or_path: str, *, runs: int | None = None) -> SweepSpec:
    """Load a built-in sweep spec by name, or a TOML file by path.

    Parameters
    ----------
    name_or_path : str
        Built-in spec name (see :func:`builtin_sweeps`) or a path to a ``.toml`` file.
    runs : int, optional
        Overrides the spec's repeats per setting.

    Returns
    -------
    SweepSpec

    Raises
    ------
    ConfigError
        For an unknown name, a missing or unreadable file, or invalid content.
    """
    data, source, base_dir = read_toml(name_or_path, "sweeps", "sweep spec")
    return parse_spec(data, source=source, base_dir=base_dir, runs=runs)


# ----------------------------------------------------------------------------- runs
def run_seeds(spec: SweepSpec, repeat: int) -> dict[str, int]:
    """Seeds of run ``repeat`` for every key of ``spec.randomize`` (same for every setting).

    Parameters
    ----------
    spec : SweepSpec
        The sweep (its ``seed`` and ``randomize``).
    repeat : int
        Run index within a setting.

    Returns
    -------
    dict of str to int
        ``SeedSequence(spec.seed, spawn_key=(repeat, i)).generate_state(1)[0]`` for the
        ``i``-th key.
    """
    return {
        path: int(np.random.SeedSequence(spec.seed, spawn_key=(repeat, i)).generate_state(1)[0])
        for i, path in enumerate(spec.randomize)
    }


def _scenario_data(spec: SweepSpec, index: int, repeat: int) -> dict:
    setting = spec.settings[index]
    data = spec.base
    for path, value in spec.overrides + setting.overrides:
        _set_path(data, path, value)
    _set_path(data, "optimize.window", setting.Ts)
    _set_path(data, "optimize.min_windows", setting.N)
    _set_path(data, "optimize.max_windows", setting.N)
    for path, seed in run_seeds(spec, repeat).items():
        _set_path(data, path, seed)
    return data


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: which setting and repeat, its seeds and its complete scenario.

    Parameters
    ----------
    setting_index : int
        Position of the setting in the spec.
    label : str
        The setting's label.
    N : int
        Windows per optimize phase.
    Ts : float
        Window length in seconds.
    repeat : int
        Run index within the setting (what the seeds derive from).
    seeds : tuple of (str, int)
        The randomized scenario keys and their seeds.
    scenario_json : str
        The run's complete scenario data as canonical JSON.
    source : str
        Name of the run in messages and results.
    run_id : str
        Hash of ``scenario_json``: a changed base scenario, override or seed makes a new run
        rather than reusing a stale result.
    """

    setting_index: int
    label: str
    N: int
    Ts: float
    repeat: int
    seeds: tuple[tuple[str, int], ...]
    scenario_json: str
    source: str
    run_id: str

    def payload(self) -> dict:
        """Plain data for :func:`run_task` (picklable, no library objects)."""
        return {
            "setting_index": self.setting_index,
            "label": self.label,
            "N": self.N,
            "Ts": self.Ts,
            "repeat": self.repeat,
            "seeds": dict(self.seeds),
            "scenario": json.loads(self.scenario_json),
            "source": self.source,
            "run_id": self.run_id,
        }


def plan_runs(spec: SweepSpec) -> list[RunTask]:
    """Every run of the sweep, setting by setting, repeat by repeat.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.

    Returns
    -------
    list of RunTask
    """
    tasks = []
    for index, setting in enumerate(spec.settings):
        for repeat in range(spec.runs):
            data = _scenario_data(spec, index, repeat)
            text = json.dumps(data, sort_keys=True)
            tasks.append(
                RunTask(
                    setting_index=index,
                    label=setting.label,
                    N=setting.N,
                    Ts=setting.Ts,
                    repeat=repeat,
                    seeds=tuple(run_seeds(spec, repeat).items()),
                    scenario_json=text,
                    source=f"{spec.base_source} [{setting.label} #{repeat}]",
                    run_id=hashlib.sha256(text.encode()).hexdigest()[:20],
                )
            )
    return tasks


def run_task(payload: Mapping) -> dict:
    """Run one sweep run (the function executors call); returns its JSON-ready record.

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
        record) and ``wall_seconds``.
    """
    from ..config.scenario import parse_scenario
    from ..experiments.run import run_scenario
    from ..report.results import result_to_dict

    record = {
        k: payload[k] for k in ("run_id", "setting_index", "label", "N", "Ts", "repeat", "seeds")
    }
    start = time.perf_counter()
    try:
        scenario = parse_scenario(copy.deepcopy(payload["scenario"]), source=payload["source"])
        result = result_to_dict(run_scenario(scenario))
        record.update(status="ok", error=None, result=result)
    except (ConfigError, FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        record.update(status="error", error=f"{type(exc).__name__}: {exc}", result=None)
    record["wall_seconds"] = time.perf_counter() - start
    return record


def read_records(out_dir) -> list[dict]:
    """The records in ``out_dir/results.jsonl`` (a last line cut short by a kill is skipped).

    Parameters
    ----------
    out_dir : path-like
        The sweep's output directory.

    Returns
    -------
    list of dict
    """
    path = Path(out_dir) / RESULTS_FILE
    if not path.is_file():
        return []
    records = []
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records


def _repair_tail(path: Path) -> None:
    """Cut a partial last line (the process was killed while writing it)."""
    if not path.is_file() or path.stat().st_size == 0:
        return
    with path.open("rb+") as fh:
        data = fh.read()
        if data.endswith(b"\n"):
            return
        cut = data.rfind(b"\n") + 1
        fh.seek(cut)
        fh.truncate()


# ----------------------------------------------------------------------------- executors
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
        Processes of the local pool (all cores by default). Ignored with ``scheduler``.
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
    pool = ProcessPoolExecutor(
        max_workers=workers or os.cpu_count() or 1, initializer=_quiet_worker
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


# ----------------------------------------------------------------------------- progress
class _Progress:
    """``done/total`` with an ETA: a tqdm bar when tqdm is installed, else a stderr line."""

    def __init__(self, total: int, initial: int, label: str, enabled: bool = True):
        self.total, self.done, self.label, self.enabled = total, initial, label, enabled
        self._start_done = initial
        self._t0 = time.monotonic()
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._line()
            else:
                self._bar = tqdm(
                    total=total,
                    initial=initial,
                    desc=label,
                    unit="run",
                    file=sys.stderr,
                    dynamic_ncols=True,
                )

    def _line(self) -> None:
        elapsed = time.monotonic() - self._t0
        new = self.done - self._start_done
        remaining = self.total - self.done
        eta = "?" if new == 0 else _fmt_seconds(elapsed / new * remaining)
        print(
            f"{self.label}: {self.done}/{self.total} runs, {_fmt_seconds(elapsed)} elapsed, "
            f"ETA {eta}",
            file=sys.stderr,
            flush=True,
        )

    def update(self) -> None:
        self.done += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(1)
        else:
            self._line()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _fmt_seconds(s: float) -> str:
    s = int(round(s))
    return (
        f"{s // 3600}h{s % 3600 // 60:02d}m{s % 60:02d}s"
        if s >= 3600
        else f"{s // 60}m{s % 60:02d}s"
    )


# ----------------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    spec : SweepSpec
        The sweep.
    out_dir : Path
        Where ``results.jsonl`` lives.
    records : tuple of dict
        One record per planned run, in plan order (from disk or just computed).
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
    """Run the sweep's missing runs and stream each result to ``out_dir/results.jsonl``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    out_dir : path-like
        Output directory (created). Runs already recorded there are skipped.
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
    out.mkdir(parents=True, exist_ok=True)
    path = out / RESULTS_FILE
    _repair_tail(path)
    tasks = plan_runs(spec)
    planned = {t.run_id for t in tasks}
    on_disk = {r["run_id"]: r for r in read_records(out) if r.get("run_id") in planned}
    pending = [t for t in tasks if t.run_id not in on_disk]
    if on_disk:
        say(
            f"{spec.name}: {len(on_disk)} of {len(tasks)} runs already in {path}; "
            f"running the other {len(pending)}"
        )
    start = time.perf_counter()
    bar = _Progress(len(tasks), len(on_disk), spec.name, enabled=progress)
    ran = lost = 0
    new: dict[str, dict] = {}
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
                    with path.open("a", encoding="utf-8") as fh:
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
                                fh.write(json.dumps(record, allow_nan=False) + "\n")
                                fh.flush()
                                os.fsync(fh.fileno())
                                new[task.run_id] = record
                                ran += 1
                                bar.update()
                                if on_record is not None:
                                    on_record(record, len(on_disk) + ran, len(tasks))
                finally:
                    for fut in futures:
                        fut.cancel()
    finally:
        bar.close()
    records = tuple(on_disk.get(t.run_id) or new.get(t.run_id) for t in tasks)
    return SweepResult(
        spec,
        out,
        tuple(r for r in records if r is not None),
        len(on_disk),
        ran,
        lost,
        time.perf_counter() - start,
    )


# ----------------------------------------------------------------------------- summary
def _phase(record: dict, index: int) -> dict | None:
    result = record.get("result") or {}
    for p in result.get("optimize", []):
        if p["phase"] == index:
            return p
    return None


def _stats(arrays: list) -> tuple[list | None, list | None]:
    if not arrays:
        return None, None
    A = np.array(arrays, dtype=float)
    mean = A.mean(axis=0)
    std = A.std(axis=0, ddof=1) if len(arrays) > 1 else np.full(mean.shape, np.nan)
    return mean.tolist(), std.tolist()


def _truth(spec: SweepSpec) -> dict:
    from scipy.linalg import solve_continuous_are

    from ..config.scenario import parse_scenario

    scenario = parse_scenario(_scenario_data(spec, 0, 0), source=spec.base_source)
    A, B = scenario.truth.A, scenario.truth.B
    out = {"A": A.tolist(), "B": B.tolist(), "phases": []}
    for w in scenario.weights:
        P = solve_continuous_are(A, B, w.Q, w.R)
        out["phases"].append(
            {
                "Q": w.Q.tolist(),
                "R": w.R.tolist(),
                "P": P.tolist(),
                "K": np.linalg.solve(w.R, B.T @ P).tolist(),
            }
        )
    return out


def _stabilizes(truth: dict, K) -> bool:
    A, B = np.array(truth["A"]), np.array(truth["B"])
    return bool(np.linalg.eigvals(A - B @ np.array(K, dtype=float)).real.max() < 0)


def summarize(spec: SweepSpec, records: Iterable[dict]) -> dict:
    """The Table 8.1 analog: statistics of the learned quantities per setting.

    For every setting: ``N``, ``Ts``, ``runs`` (planned), ``completed`` (runs whose first phase
    finished), ``stabilizing`` (of those, learned gains that stabilize the true plant),
    ``errors``, ``K_mean``, ``K_std``, ``P_mean``, ``P_std`` (phase 1, over the stabilizing
    gains; sample standard deviation, ``ddof=1``), ``K_mean_all`` ... ``P_std_all`` (over every
    completed run), ``K_bias_relative`` and ``K_std_relative`` (mean error and spread relative
    to the truth, elementwise where the truth is nonzero; also for ``P``), the same for phase 2
    (``K2_*``, ``P2_*``), and ``identified`` with ``A_mean``, ``A_std``, ``B_mean``, ``B_std``
    (every identified run).

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    records : iterable of dict
        Run records (:func:`run_task`, :func:`read_records`).

    Returns
    -------
    dict
        ``sweep`` (the spec), ``truth`` (true ``A``, ``B`` and per phase ``Q``, ``R``, ``P``,
        ``K``) and ``settings`` (one entry per setting, as above), JSON-ready.
    """
    records = list(records)
    truth = _truth(spec)
    settings = []
    for index, setting in enumerate(spec.settings):
        rs = [r for r in records if r["setting_index"] == index]
        ok = [r for r in rs if r["status"] == "ok"]
        entry = {
            "label": setting.label,
            "N": setting.N,
            "Ts": setting.Ts,
            "runs": spec.runs,
            "recorded": len(rs),
            "errors": sum(r["status"] != "ok" for r in rs),
        }
        for phase, suffix in ((1, ""), (2, "2")):
            ps = [p for p in (_phase(r, phase) for r in ok) if p is not None]
            # Noisy data can send the iteration to the anti-stabilizing solution of the
            # Riccati equation (a gain that destabilizes the rig, K11 < 0 here): such runs are
            # counted and kept apart; the statistics are over the stabilizing gains, and over
            # all completed runs under the ``_all`` keys.
            good = [p for p in ps if _stabilizes(truth, p["K"])]
            entry[f"completed{suffix}"] = len(ps)
            entry[f"stabilizing{suffix}"] = len(good)
            for key in ("K", "P"):
                mean, std = _stats([p[key] for p in good])
                entry[f"{key}{suffix}_mean"], entry[f"{key}{suffix}_std"] = mean, std
                mean_all, std_all = _stats([p[key] for p in ps])
                entry[f"{key}{suffix}_mean_all"], entry[f"{key}{suffix}_std_all"] = (
                    mean_all,
                    std_all,
                )
                if mean is not None and phase <= len(truth["phases"]):
                    true = np.array(truth["phases"][phase - 1][key])
                    with np.errstate(divide="ignore", invalid="ignore"):
                        rel = np.where(true != 0, (np.array(mean) - true) / np.abs(true), np.nan)
                        spread = np.where(true != 0, np.array(std) / np.abs(true), np.nan)
                    entry[f"{key}{suffix}_bias_relative"] = rel.tolist()
                    entry[f"{key}{suffix}_std_relative"] = spread.tolist()
        idents = [r["result"]["identified"] for r in ok if "identified" in r["result"]]
        entry["identified"] = len(idents)
        for key in ("A", "B"):
            mean, std = _stats([i[key] for i in idents])
            entry[f"{key}_mean"], entry[f"{key}_std"] = mean, std
        entry["restarts"] = sum(
            max(0, sum(s["stage"] == "stabilize" for s in r["result"]["stages"]) - 1) for r in ok
        )
        settings.append(entry)
    from ..report.results import plain

    return plain(
        {
            "sweep": {
                "name": spec.name,
                "description": spec.description,
                "scenario": spec.base_source,
                "runs": spec.runs,
                "seed": spec.seed,
                "randomize": list(spec.randomize),
                "source": spec.source,
            },
            "truth": truth,
            "settings": settings,
        }
    )


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return "-" if not np.isfinite(arr) else f"{float(arr):.{digits}g}"
    if arr.ndim == 2 and arr.shape[0] == 1:
        arr = arr[0]
    if arr.ndim == 1:
        return "[" + ", ".join(_fmt(v, digits) for v in arr) + "]"
    return "[" + "; ".join(", ".join(_fmt(v, digits) for v in row) for row in arr) + "]"


def summary_markdown(summary: dict) -> str:
    """The summary as Markdown: Table 8.1 (phase 1), phase 2, and the identification.

    Parameters
    ----------
    summary : dict
        Output of :func:`summarize`.
    """
    t = summary["truth"]
    lines = [
        f"## {summary['sweep']['name']}: phase 1 (Table 8.1 analog)",
        "",
        f"True K_lqr1 = {_fmt(t['phases'][0]['K'])}, P_lqr1 = {_fmt(t['phases'][0]['P'])}. "
        "runs: phase finished / planned; E, sigma: mean and sample standard deviation over "
        "the learned gains that stabilize the true plant.",
        "",
        "| setting | N | Ts [s] | runs | stabilizing | E(K) | sigma(K) | E(P) | sigma(P) |",
        "| --- | ---: | ---: | ---: | ---: | --- | --- | --- | --- |",
    ]
    for s in summary["settings"]:
        lines.append(
            f"| {s['label']} | {s['N']} | {s['Ts']:g} | {s['completed']}/{s['runs']} "
            f"| {s['stabilizing']} | {_fmt(s['K_mean'])} | {_fmt(s['K_std'])} "
            f"| {_fmt(s['P_mean'])} | {_fmt(s['P_std'])} |"
        )
    if len(t["phases"]) > 1:
        lines += [
            "",
            f"Phase 2: true K_lqr2 = {_fmt(t['phases'][1]['K'])}, "
            f"P_lqr2 = {_fmt(t['phases'][1]['P'])}",
            "",
            "| setting | runs | stabilizing | E(K2) | sigma(K2) | E(P2) | sigma(P2) |",
            "| --- | ---: | ---: | --- | --- | --- | --- |",
        ]
        for s in summary["settings"]:
            lines.append(
                f"| {s['label']} | {s['completed2']}/{s['runs']} | {s['stabilizing2']} | "
                f"{_fmt(s['K2_mean'])} | {_fmt(s['K2_std'])} | {_fmt(s['P2_mean'])} | "
                f"{_fmt(s['P2_std'])} |"
            )
    lines += [
        "",
        f"Identification: true A = {_fmt(t['A'])}, B = {_fmt(t['B'])}",
        "",
        "| setting | identified | E(A) | sigma(A) | E(B) | sigma(B) | restarts |",
        "| --- | ---: | --- | --- | --- | --- | ---: |",
    ]
    for s in summary["settings"]:
        lines.append(
            f"| {s['label']} | {s['identified']}/{s['runs']} | {_fmt(s['A_mean'])} | "
            f"{_fmt(s['A_std'])} | {_fmt(s['B_mean'])} | {_fmt(s['B_std'])} | "
            f"{s['restarts']} |"
        )
    return "\n".join(lines) + "\n"


def write_summary_json(summary: dict, path) -> Path:
    """Write :func:`summarize`'s output as JSON.

    Parameters
    ----------
    summary : dict
        Output of :func:`summarize`.
    path : path-like
        File to write (parent directories are created).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- figures
def _rerun_with_log(task: RunTask):
    """Run ``task`` in this process; the simulation keeps what the controller measured."""
    from ..config.scenario import parse_scenario
    from ..experiments.run import run_scenario

    scenario = parse_scenario(json.loads(task.scenario_json), source=task.source)
    result = run_scenario(scenario)
    return scenario, result.controller, result.simulation, result.simulation.y


def write_sweep_plots(
    spec: SweepSpec, summary: dict, records: Iterable[dict], out_dir
) -> list[Path]:
    """Figures of the sweep as PNG files.

    ``K_scatter.png`` (Fig. 8.4): the phase-1 gains of every run that stabilize the true plant,
    with an ellipse per setting centred on their mean, with semi-axes three standard deviations
    of each entry, and the true LQR gain (the legend counts the gains left out).
    ``states.png`` and ``inputs.png`` (Figs. 8.2-8.3): the histories of the first run (in plan
    order) that reached the identified stage, or of the first run, rerun here: what the
    controller measured, and the true state where the plant says which of its states are
    measured.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    summary : dict
        Output of :func:`summarize`.
    records : iterable of dict
        The run records.
    out_dir : path-like
        Directory for the PNG files (created).

    Returns
    -------
    list of Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    records = [r for r in records if r["status"] == "ok"]
    K_true = np.array(summary["truth"]["phases"][0]["K"], dtype=float).ravel()
    fig, ax = plt.subplots(figsize=(7, 5.5))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, s in enumerate(summary["settings"]):
        gains = [
            p["K"]
            for p in (_phase(r, 1) for r in records if r["setting_index"] == index)
            if p is not None
        ]
        Ks = np.array([np.ravel(K) for K in gains if _stabilizes(summary["truth"], K)])
        if Ks.size == 0 or Ks.shape[1] < 2:
            continue
        c = colors[index % len(colors)]
        hidden = len(gains) - len(Ks)
        note = f", {hidden} not stabilizing, not shown" if hidden else ""
        ax.plot(
            Ks[:, 0],
            Ks[:, 1],
            "o",
            color=c,
            ms=4,
            alpha=0.7,
            label=f"{s['label']} (N = {s['N']}, Ts = {s['Ts']:g} s{note})",
        )
        mean = Ks.mean(axis=0)
        if len(Ks) > 1:
            sd = Ks.std(axis=0, ddof=1)
            ax.add_patch(
                Ellipse((mean[0], mean[1]), 6 * sd[0], 6 * sd[1], fill=False, color=c, lw=1.5)
            )
        ax.plot(*mean[:2], "+", color=c, ms=12, mew=2)
    ax.plot(K_true[0], K_true[1], "k*", ms=14, label="K_lqr (true plant)")
    ax.ticklabel_format(useOffset=False)
    ax.set_xlabel(r"$\hat K_{11}$")
    ax.set_ylabel(r"$\hat K_{12}$")
    ax.set_title(f"{spec.name}: phase-1 gains, ellipses = 3 sigma per entry")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "K_scatter.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)

    tasks = plan_runs(spec)
    ok_ids = {r["run_id"] for r in records if r["result"]["final_stage"] == "identified"}
    task = next((t for t in tasks if t.run_id in ok_ids), tasks[0])
    scenario, controller, sim, seen = _rerun_with_log(task)
    switches = [e.t for e in controller.events[1:]]
    idx = getattr(scenario.plant, "measured_states", None)
    names = getattr(scenario.plant, "measured_names", None) or [
        f"x{j + 1}" for j in range(seen.shape[1])
    ]
    fig, axes = plt.subplots(seen.shape[1], 1, figsize=(8, 2.6 * seen.shape[1]), sharex=True)
    axes = np.atleast_1d(axes)
    for j, ax in enumerate(axes):
        ax.plot(sim.t, seen[:, j], lw=0.8, label="measured (controller input)")
        if idx is not None:
            ax.plot(sim.t, sim.x[:, idx[j]], lw=0.8, alpha=0.8, label="true")
        for ts in switches:
            ax.axvline(ts, color="0.6", ls="--", lw=0.8)
        ax.set_ylabel(names[j])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[0].set_title(
        f"{scenario.name}, {task.label} run {task.repeat}: state history (dashed: stages)"
    )
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    path = out / "states.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)

    fig, ax = plt.subplots(figsize=(8, 3.5))
    inputs = getattr(scenario.plant, "input_names", None) or [
        f"u{j + 1}" for j in range(sim.u.shape[1])
    ]
    for j in range(sim.u.shape[1]):
        ax.plot(sim.t, sim.u[:, j], lw=0.8, label=inputs[j])
    for ts in switches:
        ax.axvline(ts, color="0.6", ls="--", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("controller output")
    ax.set_title(f"{scenario.name}, {task.label} run {task.repeat}: control history")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "inputs.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    written.append(path)
    return written
