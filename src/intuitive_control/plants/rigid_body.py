"""Rigid bodies with an inertia tensor ``J`` (seed Ch. 6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError, as_matrix
from .linear import LinearPlant

__all__ = ["RigidBodyPlant", "check_inertia", "random_inertia"]


def check_inertia(J) -> np.ndarray:
    """Return ``J`` as a valid inertia tensor, or raise :class:`ConfigError`.

    Parameters
    ----------
    J : array_like, shape (3, 3)
        Candidate inertia tensor.

    Notes
    -----
    ``J`` must be a finite 3 x 3 symmetric positive definite matrix whose principal moments
    satisfy the triangle inequality (each at most the sum of the other two).
    """
    J = as_matrix(J, "J", (3, 3))
    if np.abs(J - J.T).max() > 1e-12 * max(1.0, np.abs(J).max()):
        raise ConfigError("the inertia tensor J must be symmetric")
    J = 0.5 * (J + J.T)
    lam = np.linalg.eigvalsh(J)
    if lam[0] <= 0:
        raise ConfigError(f"the inertia tensor J must be positive definite (moments {lam})")
    if lam[2] > lam[0] + lam[1] + 1e-12 * lam[2]:
        raise ConfigError(
            "the principal moments of J violate the triangle inequality "
            f"({lam[2]:.4g} > {lam[0]:.4g} + {lam[1]:.4g}): no rigid body has this inertia"
        )
    return J


@dataclass(frozen=True)
class RigidBodyPlant:
    """Rigid-body attitude rates: ``J omega' = -omega x (J omega) + tau`` (seed Ch. 6).

    In the framework's form ``xdot = A x + B u + f(x)`` with ``A = 0``, ``B = J^-1`` and the
    gyroscopic term ``f(omega) = -J^-1 (omega x J omega)``.

    Parameters
    ----------
    J : array_like, shape (3, 3)
        Inertia tensor (checked by :func:`check_inertia`).
    name : str, optional
        Label used in reports.
    """

    J: np.ndarray
    name: str = "rigid body"

    def __post_init__(self):
        J = check_inertia(self.J)
        J.setflags(write=False)
        object.__setattr__(self, "J", J)
        Jinv = np.linalg.inv(J)
        Jinv.setflags(write=False)
        object.__setattr__(self, "_Jinv", Jinv)

    n_states = 3
    n_inputs = 3
    is_linear = False

    @property
    def linear_part(self) -> LinearPlant:
        """``A = 0``, ``B = J^-1``: the model the learned quantities are compared against."""
        return LinearPlant(np.zeros((3, 3)), self._Jinv, name=self.name)

    def dynamics(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Angular acceleration for angular velocity ``x`` and torque ``u``."""
        return self._Jinv @ (u - np.cross(x, self.J @ x))


def random_inertia(seed: int) -> np.ndarray:
    """A seeded random valid inertia tensor (moments in [1, 10], random orientation).

    Parameters
    ----------
    seed : int
        Seed of the ``numpy.random.SeedSequence``.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    while True:
        lam = rng.uniform(1.0, 10.0, 3)
        if lam.max() <= lam.sum() - lam.max():
            break
    Qm, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return Qm @ np.diag(lam) @ Qm.T
