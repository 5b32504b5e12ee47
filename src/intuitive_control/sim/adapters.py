"""Plants from other objects: what :func:`~.simulate.simulate` integrates.

A plant has ``dynamics(t, x, u)``, ``n_states``, ``n_inputs`` and ``is_linear`` (with ``A``
and ``B`` when linear). :func:`as_plant` returns the library's own plants unchanged and adapts
a continuous python-control ``StateSpace`` (a linear plant, integrated exactly) and any
function ``f(t, x, u)`` given with its sizes (integrated by Runge-Kutta).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from numbers import Integral
from typing import ClassVar

import numpy as np

from ..checks import ConfigError
from .statespace import plant_from_statespace

__all__ = ["FunctionPlant", "as_plant"]

#: What :func:`~.simulate.simulate` uses of a plant (``A`` and ``B`` too when it is linear).
PLANT_ATTRIBUTES = ("dynamics", "n_states", "n_inputs", "is_linear")


def _size(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, Integral) or value < 1:
        raise ConfigError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class FunctionPlant:
    """The nonlinear plant ``xdot = f(t, x, u)`` of a function and its sizes.

    Parameters
    ----------
    f : callable
        ``f(t, x, u) -> xdot`` with ``x`` of shape ``(n_states,)``, ``u`` of shape
        ``(n_inputs,)`` and ``xdot`` of shape ``(n_states,)``.
    n_states : int
        Number of states ``n``.
    n_inputs : int
        Number of inputs ``m``.
    """

    f: Callable[[float, np.ndarray, np.ndarray], np.ndarray]
    n_states: int
    n_inputs: int
    #: Integrated by Runge-Kutta (no ``A``, ``B``).
    is_linear: ClassVar[bool] = False

    def __post_init__(self):
        object.__setattr__(self, "n_states", _size(self.n_states, "n_states"))
        object.__setattr__(self, "n_inputs", _size(self.n_inputs, "n_inputs"))

    def dynamics(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State derivative ``f(t, x, u)``, checked for its shape.

        Parameters
        ----------
        t : float
            Time (s).
        x : ndarray, shape (n,)
            State.
        u : ndarray, shape (m,)
            Input.
        """
        xdot = np.asarray(self.f(t, x, u), dtype=float)
        if xdot.shape != (self.n_states,):
            raise ConfigError(
                f"f(t, x, u) returned shape {xdot.shape}, expected ({self.n_states},)"
            )
        return xdot


def _is_statespace(obj) -> bool:
    # Only an installed and imported python-control can have made a StateSpace.
    control = sys.modules.get("control")
    return control is not None and isinstance(obj, control.StateSpace)


def as_plant(obj, *, n_states: int | None = None, n_inputs: int | None = None):
    """A plant for :func:`~.simulate.simulate` from ``obj``.

    Parameters
    ----------
    obj : object
        A plant of this library (anything with ``dynamics(t, x, u)``, ``n_states``,
        ``n_inputs`` and ``is_linear``, returned unchanged); a continuous ``control.StateSpace``
        with ``C = I`` and ``D = 0`` (a linear plant, simulated exactly); or a function
        ``f(t, x, u) -> xdot`` (a :class:`FunctionPlant`, simulated by Runge-Kutta).
    n_states : int, optional
        Number of states: required for a function, checked against any other plant.
    n_inputs : int, optional
        Number of inputs: required for a function, checked against any other plant.

    Raises
    ------
    ConfigError
        One line naming what ``obj`` lacks.
    """
    if all(hasattr(obj, name) for name in PLANT_ATTRIBUTES):
        if obj.is_linear and not (hasattr(obj, "A") and hasattr(obj, "B")):
            raise ConfigError("the plant is linear (is_linear) but has no A and B")
        plant = obj
    elif _is_statespace(obj):
        plant = plant_from_statespace(obj)
    elif type(obj).__module__.split(".")[0] == "control":
        raise ConfigError(
            f"a control.{type(obj).__name__} is not a plant: give a continuous "
            "control.StateSpace with C = I and D = 0, or f(t, x, u) with n_states and n_inputs"
        )
    elif callable(obj):
        missing = [k for k, v in (("n_states", n_states), ("n_inputs", n_inputs)) if v is None]
        if missing:
            raise ConfigError(
                f"a plant given as a function f(t, x, u) needs {' and '.join(missing)}: "
                "as_plant(f, n_states=..., n_inputs=...)"
            )
        return FunctionPlant(obj, n_states, n_inputs)
    elif hasattr(obj, "dynamics"):
        missing = [name for name in PLANT_ATTRIBUTES if not hasattr(obj, name)]
        raise ConfigError(f"the plant has dynamics(t, x, u) but no {', '.join(missing)}")
    else:
        raise ConfigError(
            "plant has no dynamics(t, x, u), is not a control.StateSpace, and is not a "
            "callable f(t, x, u) with n_states and n_inputs"
        )
    for name, given in (("n_states", n_states), ("n_inputs", n_inputs)):
        if given is not None and given != getattr(plant, name):
            raise ConfigError(f"{name} = {given}, but the plant has {getattr(plant, name)}")
    return plant
