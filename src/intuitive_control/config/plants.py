"""``[plant]`` tables: the simulated plant of a scenario and its linear truth.

Nothing here reaches the controller: its
:class:`~intuitive_control.config.spec.ControllerSpec` is read from the other tables.

Parsers register by ``model`` name in :data:`PLANT_MODELS`; each takes the table and the case
and returns a :class:`PlantSpec`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError, as_vector
from ..plants.linear import LinearPlant
from ..plants.nonlinearities import resolve_nonlinearity
from ..plants.rigid_body import RigidBodyPlant
from .schema import read_table

__all__ = ["PLANT_MODELS", "PlantSpec", "plant_parser"]


@dataclass(frozen=True)
class PlantSpec:
    """What a ``[plant]`` table describes: the simulated plant and its linear truth.

    Attributes
    ----------
    plant : object
        The simulated plant.
    truth : LinearPlant
        Linear model the learned quantities are compared against; its shape is what the
        controller works with.
    x0 : ndarray
        Initial state of the simulated plant.
    measure : callable or None
        Factory of a fresh measurement function ``measure(t, x) -> y`` per run.
    """

    plant: object
    truth: LinearPlant
    x0: np.ndarray
    measure: Callable | None = None


def _parse_linear_plant(table: dict, case: str) -> PlantSpec:
    """``A``, ``B``, ``x0``; for case ``lipschitz`` also the nonlinearity ``f`` and its Lipschitz
    constant ``alpha`` (the simulated perturbation's own; the controller is told
    ``[known] alpha``)."""
    table = read_table(table, "plant")
    for key in ("A", "B", "x0"):
        if key not in table:
            raise ConfigError(f"[plant] needs '{key}'")
    truth = LinearPlant(table["A"], table["B"])
    x0 = as_vector(table["x0"], "x0", truth.n_states)
    if case != "lipschitz":
        if "alpha" in table or "f" in table:
            raise ConfigError("[plant] alpha and f belong to case 'lipschitz'")
        return PlantSpec(truth, truth, x0)
    for key in ("alpha", "f"):
        if key not in table:
            raise ConfigError(f"case 'lipschitz' needs [plant] '{key}'")
    alpha = table["alpha"]
    f = resolve_nonlinearity(table["f"], alpha, truth.n_states, name="plant.f")
    return PlantSpec(LinearPlant(truth.A, truth.B, f=f), truth, x0)


def _parse_rigid_body(table: dict, case: str) -> PlantSpec:
    """``J`` (inertia tensor) and ``x0`` (initial angular velocity)."""
    table = read_table(table, "plant (rigid-body)", "plant")
    for key in ("J", "x0"):
        if key not in table:
            raise ConfigError(f"[plant] needs '{key}'")
    plant = RigidBodyPlant(table["J"])
    return PlantSpec(plant, plant.linear_part, as_vector(table["x0"], "x0", 3))


#: Parsers of ``[plant]`` tables by ``model`` name: a function ``(table, case) -> PlantSpec``,
#: or ``"module:function"`` imported on first use.
PLANT_MODELS: dict[str, Callable | str] = {
    "linear": _parse_linear_plant,
    "rigid-body": _parse_rigid_body,
    "helicopter": "intuitive_control.config.helicopter:parse_plant",
}


def plant_parser(model: str) -> Callable:
    """The ``[plant]`` parser registered for ``model``.

    Parameters
    ----------
    model : str
        A key of :data:`PLANT_MODELS`.
    """
    entry = PLANT_MODELS.get(model)
    if entry is None:
        raise ConfigError(
            f"plant.model: unknown plant model {model!r} (known: {', '.join(sorted(PLANT_MODELS))})"
        )
    if isinstance(entry, str):
        module, func = entry.split(":")
        entry = getattr(importlib.import_module(module), func)
    return entry
