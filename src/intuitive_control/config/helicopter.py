"""``[plant]`` tables with ``model = "helicopter"``: the Quanser 2-DOF rig of seed Ch. 8."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields, replace
from functools import partial

import numpy as np

from ..checks import ConfigError
from ..plants.helicopter.loop import RealTimeLoop
from ..plants.helicopter.model import HelicopterConstants, quanser_constants
from ..plants.helicopter.rig import FeedforwardPitchRig, RigSettings
from .fields import check_keys, value
from .limits import LIMITS
from .plants import PlantSpec

__all__ = ["parse_plant"]

_CONSTANT_KEYS = tuple(f.name for f in fields(HelicopterConstants))
_SUBTABLES = {
    "encoder": {
        "enabled": "quantization",
        "counts_pitch": "counts_pitch",
        "counts_yaw": "counts_yaw",
    },
    "rate_filter": {
        "enabled": "rate_filter",
        "frequency_hz": "filter_frequency",
        "damping": "filter_damping",
        "angle": "angle_source",
    },
    "voltage_limits": {
        "enabled": "voltage_limits",
        "pitch": "max_voltage_pitch",
        "yaw": "max_voltage_yaw",
    },
    "hard_stops": {
        "enabled": "hard_stops",
        "pitch_deg": "pitch_limit_deg",
        "frequency_hz": "stop_frequency",
        "damping": "stop_damping",
    },
    "noise": {"voltage_std": "voltage_noise", "seed": "noise_seed"},
}
_TOP_KEYS = {"model", "pitch0_deg", "yaw0_deg", "feedforward", "constants", "ideal", *_SUBTABLES}
_KINDS = {f.name: f.type for f in fields(RigSettings)}


def parse_plant(table: Mapping, case: str):
    """Parse a ``[plant]`` table with ``model = "helicopter"`` into a ``PlantSpec``.

    Keys (all optional besides ``model``)::

        model = "helicopter"
        ideal = false              # true: start from RigSettings.ideal() (every effect off)
        pitch0_deg = -40.0         # initial pitch (the rig rests on its lower stop)
        yaw0_deg = 0.0
        feedforward = "measured"   # or "true"
        [plant.encoder]         enabled, counts_pitch, counts_yaw
        [plant.rate_filter]     enabled, frequency_hz, damping, angle ("encoder" | "filter")
        [plant.voltage_limits]  enabled, pitch, yaw
        [plant.hard_stops]      enabled, pitch_deg, frequency_hz, damping
        [plant.noise]           voltage_std, seed
        [plant.constants]       m, l_cm, J_eq_p, J_eq_y, B_p, B_y, K_pp, K_py, K_yp, K_yy, g

    Unspecified values are those of :class:`RigSettings` (the rig as the seed describes it)
    and :func:`quanser_constants`. The controller works on ``[theta, theta_dot]`` with input
    ``v1``; the truth is the pitch model of Eq. 8.4.

    Parameters
    ----------
    table : mapping
        The ``[plant]`` table.
    case : str
        The scenario's case (``"unknown-ab"`` or ``"known-b"``; both work on the same model).

    Returns
    -------
    PlantSpec
        The rig, the pitch model of Eq. 8.4, the initial state, and as the measurement
        factory a fresh :class:`RealTimeLoop` on the rig per run.

    Raises
    ------
    ConfigError
        For unknown keys, values of the wrong type or out of range.
    """
    check_keys(table, _TOP_KEYS, "plant")
    if table.get("model", "helicopter") != "helicopter":
        raise ConfigError(f"parse_plant reads model = \"helicopter\", got '{table['model']}'")
    ideal = value(table.get("ideal", False), "bool", "plant.ideal")
    base = RigSettings.ideal() if ideal else RigSettings()
    changes = {}
    if "feedforward" in table:
        changes["feedforward"] = value(table["feedforward"], "str", "plant.feedforward")
    for sub, mapping in _SUBTABLES.items():
        if sub not in table:
            continue
        check_keys(table[sub], mapping, f"plant.{sub}")
        for key, attr in mapping.items():
            if key in table[sub]:
                changes[attr] = _rig_value(table[sub][key], _KINDS[attr], f"plant.{sub}.{key}")
    settings = replace(base, **changes)
    constants = quanser_constants()
    if "constants" in table:
        check_keys(table["constants"], _CONSTANT_KEYS, "plant.constants")
        constants = replace(
            constants,
            **{
                k: _rig_value(v, "float", f"plant.constants.{k}")
                for k, v in table["constants"].items()
            },
        )
    angles = {}
    for key in ("pitch0_deg", "yaw0_deg"):
        angles[key] = _rig_value(
            table.get(key, -40.0 if key == "pitch0_deg" else 0.0), "float", f"plant.{key}"
        )
    if settings.hard_stops and abs(angles["pitch0_deg"]) > settings.pitch_limit_deg:
        raise ConfigError(
            f"plant.pitch0_deg = {angles['pitch0_deg']:g} lies beyond the hard "
            f"stops at +-{settings.pitch_limit_deg:g} deg"
        )
    if not abs(angles["pitch0_deg"]) < 90:
        raise ConfigError("plant.pitch0_deg must lie in (-90, 90) degrees")
    plant = FeedforwardPitchRig(constants, settings)
    x0 = np.array([math.radians(angles["pitch0_deg"]), math.radians(angles["yaw0_deg"]), 0, 0])
    return PlantSpec(
        plant=plant, truth=constants.pitch_model(), x0=x0, measure=partial(RealTimeLoop, plant)
    )


def _rig_value(raw, kind: str, where: str):
    """A value of the rig's table checked as ``kind``; a float at most ``LIMITS.max_entry`` in
    magnitude (beyond it the rig's filters and stops overflow)."""
    bound = LIMITS.max_entry if kind == "float" else None
    return value(raw, kind, where, low=None if bound is None else -bound, high=bound)
