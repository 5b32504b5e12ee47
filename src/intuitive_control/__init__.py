"""intuitive-control: stabilize, optimize and identify plants whose model is unknown.

A hybrid controller moves through model reference adaptive control (stabilize), model-free
learning of LQR solutions (optimize), Kronecker least-squares identification of the plant's
matrices (identify), and the LQR of the identified model (identified).
"""

__version__ = "0.1.0"

from .controller import (  # noqa: E402
    ControllerSettings,
    ExcitationSettings,
    HybridController,
    Stage,
    WeightPair,
)
from .experiments import Scenario, build_controller, load_scenario, run_scenario  # noqa: E402
from .plants import LinearPlant, harrier  # noqa: E402
from .reference import ReferenceModel  # noqa: E402
from .simulation import simulate  # noqa: E402
from .validation import ConfigError  # noqa: E402

__all__ = [
    "__version__",
    "ConfigError",
    "ControllerSettings",
    "ExcitationSettings",
    "HybridController",
    "LinearPlant",
    "ReferenceModel",
    "Scenario",
    "Stage",
    "WeightPair",
    "build_controller",
    "harrier",
    "load_scenario",
    "run_scenario",
    "simulate",
]
