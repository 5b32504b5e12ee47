"""intuitive-control: stabilize, optimize and identify plants whose model is unknown.

A hybrid controller moves through model reference adaptive control (stabilize), model-free
learning of LQR solutions (optimize), Kronecker least-squares identification of the plant's
matrices (identify), and the LQR of the identified model (identified).
"""

#: The version of the package (also ``icf --version``).
__version__ = "0.1.0"

from .checks import ConfigError  # noqa: E402
from .config import ControllerSpec, Scenario, load_scenario, load_spec  # noqa: E402
from .experiments import build_controller, run_scenario  # noqa: E402
from .method import (  # noqa: E402
    ControllerSettings,
    ExcitationSettings,
    HybridController,
    ReferenceModel,
    Stage,
    WeightPair,
)
from .plants import LinearPlant, harrier  # noqa: E402
from .sim import simulate  # noqa: E402

#: Reach-tube names served from :mod:`intuitive_control.reach` on first use (importing it costs
#: seconds, which ``icf run`` need not pay).
_REACH = ("Ball", "Box", "ExactReach", "ReachSettings", "compare_models", "hj_reach_tube")


def __getattr__(name):
    if name in _REACH:
        from . import reach

        return getattr(reach, name)
    raise AttributeError(f"module 'intuitive_control' has no attribute {name!r}")


__all__ = [
    "__version__",
    *_REACH,
    "ConfigError",
    "ControllerSettings",
    "ControllerSpec",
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
    "load_spec",
    "run_scenario",
    "simulate",
]
