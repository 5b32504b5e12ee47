"""Names and units of a plant's states and inputs, for summaries, figures and series.

A controller works with numbered states; people read ``theta [rad]``. :class:`SignalNames`
carries the names a scenario gives (or numbered defaults) to every place that prints or plots
a signal.
"""

from __future__ import annotations

from dataclasses import dataclass

from .checks import ConfigError

__all__ = ["SignalNames"]


def _strings(values, what: str, size: int) -> tuple[str, ...]:
    values = tuple(values)
    if len(values) != size:
        raise ConfigError(f"{what} needs {size} entries, got {len(values)}")
    if not all(isinstance(v, str) for v in values):
        raise ConfigError(f"{what} must be strings")
    return values


@dataclass(frozen=True)
class SignalNames:
    """Names and units of ``n`` states and ``m`` inputs.

    Parameters
    ----------
    states, inputs : tuple of str
        One name per state and per input.
    state_units, input_units : tuple of str
        One unit per state and per input (``""`` for none).
    """

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    state_units: tuple[str, ...]
    input_units: tuple[str, ...]

    def __post_init__(self):
        n, m = len(self.states), len(self.inputs)
        for attr, what, size in (
            ("states", "state names", n),
            ("inputs", "input names", m),
            ("state_units", "state units", n),
            ("input_units", "input units", m),
        ):
            object.__setattr__(self, attr, _strings(getattr(self, attr), what, size))

    @classmethod
    def numbered(cls, n: int, m: int) -> SignalNames:
        """``x_1 .. x_n`` and ``u_1 .. u_m``, without units."""
        return cls(
            tuple(f"x_{i + 1}" for i in range(n)),
            tuple(f"u_{j + 1}" for j in range(m)),
            ("",) * n,
            ("",) * m,
        )

    @classmethod
    def of(cls, n: int, m: int, *, states=None, inputs=None, state_units=None, input_units=None):
        """Names given in part, numbered defaults for the rest.

        Parameters
        ----------
        n, m : int
            Numbers of states and inputs.
        states, inputs, state_units, input_units : sequence of str, optional
            What is given; each must have ``n`` (states) or ``m`` (inputs) entries.
        """
        d = cls.numbered(n, m)
        return cls(
            d.states if states is None else tuple(states),
            d.inputs if inputs is None else tuple(inputs),
            d.state_units if state_units is None else tuple(state_units),
            d.input_units if input_units is None else tuple(input_units),
        )

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return len(self.inputs)

    def state_label(self, i: int) -> str:
        """``name [unit]`` of state ``i`` (0-based), or the name alone without a unit."""
        return _label(self.states[i], self.state_units[i])

    def input_label(self, j: int) -> str:
        """``name [unit]`` of input ``j`` (0-based), or the name alone without a unit."""
        return _label(self.inputs[j], self.input_units[j])


def _label(name: str, unit: str) -> str:
    return f"{name} [{unit}]" if unit else name
