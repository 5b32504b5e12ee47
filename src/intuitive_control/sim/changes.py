"""Changes of a simulated plant at given times: wear, failures, a new operating point.

A change is part of the simulated truth only: the controller is never told of it and has to
notice it in its samples (:mod:`~intuitive_control.method.watch`). Each change replaces the
plant's ``A``, its ``B``, or scales one input's column of ``B`` (an actuator that lost part of
its effectiveness), from the first sample at or after its time on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError, as_matrix
from ..method.reference import zoh_discretize

__all__ = ["ChangeSchedule", "PlantChange", "plant_in_force"]


@dataclass(frozen=True)
class PlantChange:
    """One change of the plant at time ``t``: a new ``A``, a new ``B``, or one input scaled.

    Parameters
    ----------
    t : float
        Time of the change in seconds (>= 0); it acts from the first sample at or after it.
    A : array_like, shape (n, n), optional
        The new state matrix.
    B : array_like, shape (n, m), optional
        The new input matrix.
    input : int, optional
        0-based index of the input whose column of ``B`` is scaled by ``effectiveness``.
    effectiveness : float, optional
        Factor on that column (0.3: the input keeps 30 % of its effect); >= 0.

    Raises
    ------
    ConfigError
        Unless exactly one of ``A``, ``B`` or the pair ``input``, ``effectiveness`` is given.
    """

    t: float
    A: np.ndarray | None = None
    B: np.ndarray | None = None
    input: int | None = None
    effectiveness: float | None = None

    def __post_init__(self):
        if not (np.isfinite(self.t) and self.t >= 0):
            raise ConfigError("a plant change's time t must be a finite number >= 0")
        scaled = self.input is not None or self.effectiveness is not None
        if sum((self.A is not None, self.B is not None, scaled)) != 1:
            raise ConfigError(
                "a plant change gives exactly one of A, B, or input with effectiveness"
            )
        if scaled:
            if self.input is None or self.effectiveness is None:
                raise ConfigError("a change of an input's effectiveness needs both keys")
            if not (np.isfinite(self.effectiveness) and self.effectiveness >= 0):
                raise ConfigError("a change's effectiveness must be a finite number >= 0")
            if int(self.input) != self.input or self.input < 0:
                raise ConfigError("a change's input must be an input index >= 0")
        if self.A is not None:
            object.__setattr__(self, "A", as_matrix(self.A, "change A"))
        if self.B is not None:
            object.__setattr__(self, "B", as_matrix(self.B, "change B"))

    @property
    def kind(self) -> str:
        """``"A"``, ``"B"`` or ``"effectiveness"``."""
        if self.A is not None:
            return "A"
        return "B" if self.B is not None else "effectiveness"

    def apply(self, A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The plant ``(A, B)`` after this change.

        Parameters
        ----------
        A, B : ndarray
            The plant in force before it.

        Raises
        ------
        ConfigError
            When the change's shapes or input do not fit the plant.
        """
        if self.A is not None:
            if self.A.shape != A.shape:
                raise ConfigError(f"change at t = {self.t:g} s: A must be {A.shape}")
            return self.A.copy(), B.copy()
        if self.B is not None:
            if self.B.shape != B.shape:
                raise ConfigError(f"change at t = {self.t:g} s: B must be {B.shape}")
            return A.copy(), self.B.copy()
        if self.input >= B.shape[1]:
            raise ConfigError(
                f"change at t = {self.t:g} s: input {self.input} beyond the {B.shape[1]} inputs"
            )
        B = B.copy()
        B[:, int(self.input)] *= self.effectiveness
        return A.copy(), B


def plant_in_force(A, B, changes: Sequence[PlantChange], t: float) -> tuple[np.ndarray, np.ndarray]:
    """The plant ``(A, B)`` after every change at or before ``t``, in the order of their times.

    Parameters
    ----------
    A, B : array_like
        The plant before any change.
    changes : sequence of PlantChange
        The changes.
    t : float
        Time in seconds.
    """
    A, B = np.array(A, dtype=float), np.array(B, dtype=float)
    for change in sorted(changes, key=lambda c: c.t):
        if change.t <= t:
            A, B = change.apply(A, B)
    return A, B


class ChangeSchedule:
    """The exact discretization of a linear plant, replaced at each change's sample.

    Parameters
    ----------
    A, B : ndarray
        The plant before any change.
    changes : sequence of PlantChange
        The changes (checked against the plant's shapes here).
    h : float
        Sample interval in seconds.
    """

    def __init__(self, A, B, changes: Sequence[PlantChange], h: float):
        self._due: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        A, B = np.array(A, dtype=float), np.array(B, dtype=float)
        for change in sorted(changes, key=lambda c: c.t):
            A, B = change.apply(A, B)
            # the first sample at or after t (times are sums of h: allow their rounding)
            k = int(np.ceil(change.t / h - 1e-9))
            self._due[k] = (A, *zoh_discretize(A, B, h))

    def at(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The state matrix and the discretized ``(A, Phi, Gamma)`` in force from sample ``k``
        on, when a change falls there (``None`` otherwise).

        Parameters
        ----------
        k : int
            Sample index.
        """
        return self._due.get(k)
