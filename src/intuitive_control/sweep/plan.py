"""The runs of a sweep: their seeds, their complete scenarios and the hashes that name them.

Run ``r`` of setting ``s`` sets ``optimize.window = Ts``, ``optimize.min_windows =
optimize.max_windows = N`` and, for the ``i``-th key of ``randomize``, the seed
``SeedSequence(seed, spawn_key=(r, i)).generate_state(1)[0]``: each run is repeatable on its own,
and run ``r`` of every setting draws the same seeds (common random numbers, so that differences
between settings come from the settings). A run is named by the hash of its complete scenario
(``run_id``), so a changed base scenario, override or seed makes a new run.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..checks import ConfigError

if TYPE_CHECKING:
    from .spec import SweepSpec

__all__ = ["RunTask", "plan_runs", "run_seeds", "scenario_data"]


def _thaw(item):
    if isinstance(item, tuple):
        return [_thaw(v) for v in item]
    return item


def _set_path(data: dict, path: str, item) -> None:
    keys = path.split(".")
    node = data
    for i, key in enumerate(keys[:-1]):
        child = node.setdefault(key, {})
        if not isinstance(child, dict):
            raise ConfigError(f"cannot set '{path}': '{'.'.join(keys[: i + 1])}' is not a table")
        node = child
    node[keys[-1]] = _thaw(item)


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


def scenario_data(spec: SweepSpec, index: int, repeat: int) -> dict:
    """The complete scenario data of run ``repeat`` of setting ``index``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep.
    index : int
        Position of the setting in ``spec.settings``.
    repeat : int
        Run index within the setting.

    Returns
    -------
    dict
        The base scenario with the spec's and the setting's overrides, ``N``, ``Ts`` and the
        run's seeds set.
    """
    setting = spec.settings[index]
    data = spec.base
    for path, item in spec.overrides + setting.overrides:
        _set_path(data, path, item)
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
        """Plain data for :func:`~intuitive_control.sweep.execute.run_task` (picklable, no
        library objects)."""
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
            text = json.dumps(scenario_data(spec, index, repeat), sort_keys=True)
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
