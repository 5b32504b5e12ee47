"""Plants: the systems the controller acts on.

A plant knows its own dynamics ``xdot = f(t, x, u)``. The simulation uses it; the controller
for unknown dynamics never sees it (it only receives sampled states).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .validation import ConfigError, as_matrix, check_stabilizable

__all__ = [
    "LinearPlant",
    "RigidBodyPlant",
    "NONLINEARITIES",
    "resolve_nonlinearity",
    "check_inertia",
    "random_inertia",
    "HARRIER_A",
    "HARRIER_B",
    "harrier",
]

#: Harrier AV-8B lateral dynamics near hover (50 ft/s, 50 ft), seed Sec. 3.7.
#: States: lateral velocity v [ft/s], roll rate p [deg/s], yaw rate r [deg/s], roll phi [deg].
#: Inputs: aileron and rudder deflections.
HARRIER_A = np.array(
    [
        [-0.0283, 0.1823, -0.8588, 0.5493],
        [0.0414, -0.6662, 0.2962, 0.0],
        [-0.1926, -0.0447, -0.0891, 0.0],
        [0.0, 1.0, 0.2125, 0.0],
    ]
)
HARRIER_B = np.array(
    [
        [-0.0199, 0.0934],
        [14.3070, 0.9224],
        [1.0060, -1.4070],
        [0.0, 0.0],
    ]
)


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
        """State derivative at time ``t`` for state ``x`` and input ``u``."""
        xdot = self.A @ x + self.B @ u
        if self.f is not None:
            xdot = xdot + self.f(x)
        return xdot


def harrier() -> LinearPlant:
    """The Harrier AV-8B lateral model of the seed (open-loop unstable)."""
    return LinearPlant(HARRIER_A, HARRIER_B, name="Harrier AV-8B lateral")


def _sin_first_state(alpha: float):
    def f(x):
        out = np.zeros_like(x)
        out[0] = alpha * np.sin(x[0])
        return out

    return f


def _sin_all_states(alpha: float):
    def f(x):
        return alpha * np.sin(x)

    return f


#: Built-in Lipschitz nonlinearities by name; each factory takes the Lipschitz constant
#: ``alpha`` and returns ``f(x)`` with ``||f(x) - f(y)|| <= alpha ||x - y||``.
NONLINEARITIES: dict[str, Callable[[float], Callable]] = {
    "sin-x1": _sin_first_state,  # seed Eq. 5.24: alpha [sin(x1), 0, ..., 0]
    "sin-all": _sin_all_states,  # alpha [sin(x1), ..., sin(xn)]
}


def resolve_nonlinearity(spec, alpha: float, n: int, *, seed: int = 0) -> Callable:
    """Turn ``spec`` into a checked nonlinearity ``f(x) -> (n,)``.

    Parameters
    ----------
    spec : str or callable
        A built-in name (:data:`NONLINEARITIES`), a ``"module:function"`` reference, or a
        callable ``f(x)``.
    alpha : float
        Lipschitz constant the controller is told; ``f`` is checked against it on seeded random
        pairs of points.
    n : int
        State dimension.
    seed : int
        Seed of the ``numpy.random.SeedSequence`` that draws the check points.

    Raises
    ------
    ConfigError
        When ``f`` cannot be found, is not callable, returns the wrong shape or non-finite
        values, or is visibly not Lipschitz with constant ``alpha``.
    """
    if isinstance(spec, str):
        if spec in NONLINEARITIES:
            f = NONLINEARITIES[spec](alpha)
        elif ":" in spec:
            module, _, name = spec.partition(":")
            try:
                f = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError) as exc:
                raise ConfigError(f"cannot load the nonlinearity '{spec}' ({exc})") from None
        else:
            raise ConfigError(
                f"unknown nonlinearity '{spec}'; use one of {', '.join(sorted(NONLINEARITIES))} "
                "or 'module:function'"
            )
    else:
        f = spec
    if not callable(f):
        raise ConfigError("the nonlinearity f must be callable as f(x)")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    worst = 0.0
    for _ in range(64):
        x, y = rng.normal(scale=2.0, size=(2, n))
        fx, fy = (np.asarray(f(v), dtype=float) for v in (x, y))
        if fx.shape != (n,) or fy.shape != (n,):
            raise ConfigError(
                f"the nonlinearity must return a vector of {n} entries, got shape {fx.shape}"
            )
        if not (np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))):
            raise ConfigError("the nonlinearity returned NaN or infinite values")
        worst = max(worst, float(np.linalg.norm(fx - fy) / np.linalg.norm(x - y)))
    if worst > alpha * (1 + 1e-9):
        raise ConfigError(
            f"the nonlinearity is not Lipschitz with constant alpha = {alpha:g}: "
            f"||f(x) - f(y)|| / ||x - y|| reached {worst:.4g}"
        )
    return f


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
