"""Results of a run written to disk: the JSON record and the ``.npz`` time series."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..experiments.record import result_to_dict
from ..experiments.run import RunResult

__all__ = ["write_json", "write_series"]


def write_json(result: RunResult, path) -> Path:
    """Write :func:`result_to_dict` to ``path``.

    Parameters
    ----------
    result : RunResult
        A finished run.
    path : str or Path
        Output file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result_to_dict(result), indent=2) + "\n", encoding="utf-8")
    return path


def write_series(result: RunResult, path) -> Path:
    """Write the sampled time series to a NumPy ``.npz``.

    Parameters
    ----------
    result : RunResult
        A finished run.
    path : str or Path
        Output ``.npz`` file.

    Notes
    -----
    One row per sample: ``t`` (N,) the times, ``x`` (N, n_plant) the true plant state, ``y``
    (N, n) what the controller measured, ``u`` (N, m) the applied input, ``stage`` (N,) the
    controller's stage, and ``K`` (N, m, n) the gain it applied after each sample (NaN where it
    applied none; see :class:`~intuitive_control.sim.simulate.SimulationResult`), left out for
    a controller without a gain.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sim = result.simulation
    gain = {} if sim.K is None else {"K": sim.K}
    np.savez_compressed(path, t=sim.t, x=sim.x, y=sim.y, u=sim.u, stage=sim.stage, **gain)
    return path
