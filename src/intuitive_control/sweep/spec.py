"""Sweep specs: what a sweep runs, read from TOML and checked before anything runs.

A sweep spec (TOML; built-in specs ship in ``intuitive_control/config/sweeps/*.toml``)::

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

Every error is one :class:`~intuitive_control.checks.ConfigError` sentence naming the key.
Besides the scenario's own limits (checked on run 0 of every setting), a sweep may have at
most :data:`MAX_SETTINGS` settings, :data:`MAX_RUNS` runs in all and :data:`MAX_SAMPLES`
simulated samples in all (every run counted at its longest, ``t_final`` or
``simulation.t_max`` times the sample rate); larger sweeps are refused before anything is
planned or allocated.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..checks import ConfigError
from ..config.fields import check_keys, value
from ..config.files import builtin_toml, read_toml
from .plan import scenario_data

__all__ = [
    "MAX_RANDOMIZE",
    "MAX_RUNS",
    "MAX_SAMPLES",
    "MAX_SETTINGS",
    "SweepSetting",
    "SweepSpec",
    "builtin_sweeps",
    "load_spec",
    "parse_spec",
]

#: Most ``[[settings]]`` tables of a spec.
MAX_SETTINGS = 1000
#: Most runs of a sweep (``runs`` times the settings).
MAX_RUNS = 100_000
#: Most simulated samples of a sweep, every run counted at its longest; 1e9 samples take
#: days of processor time and tens of GB of stored time series.
MAX_SAMPLES = 1_000_000_000
#: Most keys in ``randomize``.
MAX_RANDOMIZE = 64

_TOP = {"name", "description", "scenario", "runs", "seed", "randomize", "overrides", "settings"}
_SETTING = {"label", "N", "Ts", "overrides"}


def _flatten(table, where: str, prefix: str = "") -> tuple[tuple[str, object], ...]:
    """``{"a": {"b": 1}}`` as ``(("a.b", 1),)`` with lists made tuples (hashable, immutable)."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"[{where}] must be a table")
    out = []
    for key, item in table.items():
        path = f"{prefix}{key}"
        if isinstance(item, Mapping):
            out.extend(_flatten(item, where, path + "."))
        else:
            out.append((path, _freeze(item)))
    return tuple(out)


def _freeze(item):
    if isinstance(item, list | tuple):
        return tuple(_freeze(v) for v in item)
    return item


@dataclass(frozen=True)
class SweepSetting:
    """One grid point: ``N`` windows of ``Ts`` seconds, plus optional scenario overrides.

    Built by :func:`parse_spec`, which checks the values.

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


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec (see the module docstring); built by :func:`parse_spec`.

    Parameters
    ----------
    name : str
        Name of the sweep.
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
    settings : tuple of SweepSetting
        The grid.
    randomize : tuple of str
        Dotted scenario keys that get a fresh seed in every run.
    overrides : tuple of (str, object)
        Dotted scenario keys set for every run.
    description : str
        What the sweep studies.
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

    @property
    def base(self) -> dict:
        """A fresh copy of the base scenario's data."""
        return json.loads(self.base_json)


def builtin_sweeps() -> list[str]:
    """Names of the sweep specs shipped with the package."""
    return builtin_toml("sweeps")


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
        For unknown or missing keys, bad values, a missing base scenario, a setting whose
        scenario does not parse, or a sweep beyond the limits of the module docstring.
    """
    try:
        return _parse_spec(data, base_dir, runs, source)
    except ConfigError as exc:
        raise ConfigError(f"sweep {source}: {exc}") from None


def _parse_spec(data, base_dir, runs, source) -> SweepSpec:
    check_keys(data, _TOP, "top level")
    for key in ("name", "scenario", "runs", "seed", "settings"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    runs = value(data["runs"] if runs is None else runs, "int", "runs", low=1, high=MAX_RUNS)
    table = data["settings"]
    if not isinstance(table, list) or not table:
        raise ConfigError("give at least one [[settings]] table")
    if len(table) > MAX_SETTINGS:
        raise ConfigError(f"settings has {len(table)} tables; at most {MAX_SETTINGS} are supported")
    if runs * len(table) > MAX_RUNS:
        raise ConfigError(
            f"runs = {runs} for each of {len(table)} settings is {runs * len(table)} runs; "
            f"at most {MAX_RUNS} are supported"
        )
    randomize = data.get("randomize", [])
    if not isinstance(randomize, list) or not all(isinstance(p, str) and p for p in randomize):
        raise ConfigError("randomize must be a list of dotted scenario keys")
    if len(randomize) > MAX_RANDOMIZE:
        raise ConfigError(f"randomize lists {len(randomize)} keys; at most {MAX_RANDOMIZE}")
    if len(set(randomize)) != len(randomize):
        raise ConfigError("randomize lists a key twice")
    settings = tuple(_setting(st, i) for i, st in enumerate(table, 1))
    labels = [s.label for s in settings]
    if len(set(labels)) != len(labels):
        raise ConfigError("setting labels must be unique")
    base, base_source, _ = read_toml(
        value(data["scenario"], "str", "scenario"), "scenarios", "base scenario", base_dir=base_dir
    )
    spec = SweepSpec(
        name=value(data["name"], "str", "name"),
        description=value(data.get("description", ""), "str", "description"),
        scenario=data["scenario"],
        base_source=base_source,
        base_json=json.dumps(base, sort_keys=True),
        runs=runs,
        seed=value(data["seed"], "int", "seed", low=0),
        settings=settings,
        randomize=tuple(randomize),
        overrides=_flatten(data.get("overrides", {}), "overrides"),
        source=source,
    )
    _check_runs(spec)
    return spec


def _setting(table, i: int) -> SweepSetting:
    where = f"settings {i}"
    check_keys(table, _SETTING, where)
    for key in ("label", "N", "Ts"):
        if key not in table:
            raise ConfigError(f"{where} needs '{key}'")
    label = value(table["label"], "str", f"{where}.label")
    if not label.strip():
        raise ConfigError(f"{where}.label must not be empty")
    return SweepSetting(
        label=label,
        N=value(table["N"], "int", f"{where}.N", low=1, high=MAX_SAMPLES),
        Ts=value(table["Ts"], "float", f"{where}.Ts", low=0, low_open=True),
        overrides=_flatten(table.get("overrides", {}), f"{where}.overrides"),
    )


def _check_runs(spec: SweepSpec) -> None:
    """Parse run 0 of every setting (bad keys or values fail here, not later) and refuse a
    sweep of more than :data:`MAX_SAMPLES` samples."""
    from ..config.scenario import parse_scenario

    total = 0.0
    for index, setting in enumerate(spec.settings):
        where = f"setting '{setting.label}'"
        try:
            scenario = parse_scenario(
                scenario_data(spec, index, 0), source=f"{spec.base_source} ({where})"
            )
        except ConfigError as exc:
            raise ConfigError(str(exc)) from None
        rate = scenario.spec.settings.sample_rate
        hold = scenario.spec.settings.optimize.hold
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
        run = scenario.require_simulation()
        duration = run.t_final if run.t_final is not None else scenario.longest_run
        total += spec.runs * duration * rate
    if total > MAX_SAMPLES:
        raise ConfigError(
            f"{spec.runs} runs of {len(spec.settings)} settings would simulate up to "
            f"{total:.3g} samples; at most {MAX_SAMPLES:.0e} are supported (lower runs, the "
            "settings or simulation.t_max)"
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
