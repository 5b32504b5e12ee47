"""Linear plants ``xdot = A x + B u + f(x)``: what the simulation integrates.

A plant knows its own dynamics ``xdot = f(t, x, u)``. The simulation uses it; the controller
for unknown dynamics never sees it (it only receives sampled states).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError, as_matrix, check_stabilizable

__all__ = ["LinearPlant"]


@dataclass(frozen=True)
class LinearPlant:
    """``xdot = A x + B u + f(x)`` with full state measurement.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    f : callable, optional
        Additive nonlinearity ``f(x) -> ndarray of shape (n,)``; ``None`` for a linear plant.
    name : str, optional
        Label used in reports.
    check : bool, optional
        Check that ``(A, B)`` is stabilizable (default ``True``).

    Raises
    ------
    ConfigError
        On wrong shapes, non-finite entries or an unstabilizable pair.
    """

    A: np.ndarray
    B: np.ndarray
    f: Callable[[np.ndarray], np.ndarray] | None = None
    name: str = "linear plant"
    check: bool = field(default=True, repr=False)

    def __post_init__(self):
        A = as_matrix(self.A, "A")
        if A.shape[0] != A.shape[1]:
            raise ConfigError(f"A must be square, got {A.shape[0]}x{A.shape[1]}")
        B = as_matrix(self.B, "B")
        if B.shape[0] != A.shape[0]:
            raise ConfigError(
                f"B has {B.shape[0]} rows but A is {A.shape[0]}x{A.shape[0]}; "
                "they must have the same number of rows"
            )
        if self.check:
            check_stabilizable(A, B)
        if self.f is not None and not callable(self.f):
            raise ConfigError("the nonlinearity f must be callable as f(x)")
        A.setflags(write=False)
        B.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)

    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return self.B.shape[1]

    @property
    def is_linear(self) -> bool:
        """``True`` when the plant has no nonlinearity (exact discretization applies)."""
        return self.f is None

    def dynamics(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State derivative at time ``t`` for state ``x`` and input ``u``.

        Parameters
        ----------
        t : float
            Time in seconds; the plant is time invariant, ``t`` is part of the interface
            ``dynamics(t, x, u)`` that :func:`~intuitive_control.sim.simulate` integrates.
        x : ndarray, shape (n,)
            State.
        u : ndarray, shape (m,)
            Input.

        Returns
        -------
        ndarray, shape (n,)
            ``A x + B u``, plus ``f(x)`` when the plant has a nonlinearity.
        """
        xdot = self.A @ x + self.B @ u
        if self.f is not None:
            xdot = xdot + self.f(x)
        return xdot
