"""Plants: what a controller acts on (linear, Lipschitz, rigid body, Harrier, diesel, rig)."""

from .diesel import DIESEL_A, DIESEL_B, DIESEL_Q, DIESEL_X0, diesel_engine
from .harrier import HARRIER_A, HARRIER_B, harrier
from .linear import LinearPlant
from .nonlinearities import NONLINEARITIES, resolve_nonlinearity
from .rigid_body import RigidBodyPlant, check_inertia, random_inertia

__all__ = [
    "DIESEL_A",
    "DIESEL_B",
    "DIESEL_Q",
    "DIESEL_X0",
    "HARRIER_A",
    "HARRIER_B",
    "NONLINEARITIES",
    "LinearPlant",
    "RigidBodyPlant",
    "check_inertia",
    "diesel_engine",
    "harrier",
    "random_inertia",
    "resolve_nonlinearity",
]
