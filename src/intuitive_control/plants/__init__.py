"""Plants: the systems a controller acts on (linear, Lipschitz, rigid body, Harrier, rig)."""

from .harrier import HARRIER_A, HARRIER_B, harrier
from .linear import LinearPlant
from .nonlinearities import NONLINEARITIES, resolve_nonlinearity
from .rigid_body import RigidBodyPlant, check_inertia, random_inertia

__all__ = [
    "HARRIER_A",
    "HARRIER_B",
    "NONLINEARITIES",
    "LinearPlant",
    "RigidBodyPlant",
    "check_inertia",
    "harrier",
    "random_inertia",
    "resolve_nonlinearity",
]
