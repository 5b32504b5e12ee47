"""Scenarios: plants, controller settings and run length, described as data (TOML).

Built-in scenarios ship in ``intuitive_control/scenarios/*.toml``; users write their own in the
same schema (documented in ``docs/scenarios.md``)::

    name = "my-plant"            # required
    case = "unknown-ab"          # "known-b", "unknown-ab", "lipschitz" or "rigid-body"
    t_final = 8.0                # optional; default: until identified, plus settle_time

    [plant]                      # the simulated truth (the controller never sees A for
    model = "linear"             # known-b, nor A and B for unknown-ab); other models
    A = [[...]]                  # register in PLANT_MODELS and define their own keys
    B = [[...]]
    x0 = [...]

    [reference]
    Am = [[...]]                 # Hurwitz
    Bm = [[...]]                 # unknown-ab (default: Bm = B for known-b)
    sign_L = 1                   # unknown-ab: sgn(L*) with B L* = Bm
    gamma = 10.0
    N = [[...]]                  # optional, Lyapunov right-hand side (identity)

    [[weights]]                  # one table per optimize phase
    Q = [[...]]                  # or a scalar (times I) or a list (diagonal)
    R = [[...]]

    [stabilize]    sigma, T, settle_ratio, max_time
    [optimize]     window, oversampling, max_condition, max_windows, tol, max_iterations,
                   divergence_factor, hold
    [excitation]   amplitude, n_sines, max_frequency, seed
    [simulation]   sample_rate, t_max, settle_time, substeps
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..checks import ConfigError, as_matrix, as_vector
from ..method.reference import ReferenceModel
from ..method.settings import (
    ControllerSettings,
    ExcitationSettings,
    OptimizeSettings,
    StabilizeSettings,
    WeightPair,
)
from ..plants.linear import LinearPlant
from .fields import check_keys, number
from .files import read_toml
from .plants import plant_parser

__all__ = ["CASES", "Scenario", "load_scenario", "parse_scenario"]

#: What the controller is told: ``known-b`` (B), ``unknown-ab`` (nothing), ``lipschitz``
#: (the Lipschitz constant alpha of the plant's perturbation), ``rigid-body`` (A = 0).
CASES = ("known-b", "unknown-ab", "lipschitz", "rigid-body")

_TOP = {
    "name",
    "case",
    "description",
    "t_final",
    "plant",
    "reference",
    "weights",
    "stabilize",
    "optimize",
    "excitation",
    "simulation",
}
_TABLES = {
    "reference": {"Am", "Bm", "sign_L", "gamma", "N", "xm0"},
    "stabilize": {"sigma", "T", "settle_ratio", "max_time"},
    "optimize": {
        "min_windows",
        "window",
        "oversampling",
        "max_condition",
        "max_windows",
        "tol",
        "max_iterations",
        "divergence_factor",
        "hold",
    },
    "excitation": {"amplitude", "n_sines", "max_frequency", "seed"},
    "simulation": {"sample_rate", "t_max", "settle_time", "substeps"},
}


@dataclass(frozen=True)
class Scenario:
    """A complete experiment: the true plant, what the controller is told, and the run.

    Attributes
    ----------
    name, case, description : str
        Identification of the scenario; ``case`` is one of :data:`CASES`.
    plant : object
        The simulated plant (``dynamics(t, x, u)``, ``n_states``, ``n_inputs``,
        ``is_linear``).
    truth : LinearPlant
        The linear model that learned ``P``, ``A`` and ``B`` are compared against (the plant
        itself when it is linear).
    x0 : ndarray
        Initial state of the simulated plant.
    measure : callable or None
        Factory returning a fresh ``measure(t, x) -> y`` for each run (what the controller
        sees), or ``None`` when it sees the state itself.
    reference : ReferenceModel
        MRAC reference model.
    sign_L : float
        ``sgn(L*)`` (unknown-ab).
    weights : tuple of WeightPair
        One pair per optimize phase.
    settings : ControllerSettings
        Controller tuning.
    t_final : float or None
        Fixed duration, or ``None`` to stop ``settle_time`` after the final stage.
    t_max, settle_time : float
        Longest run, and time simulated after the final stage.
    substeps : int
        Runge-Kutta steps per sample for nonlinear plants.
    source : str
        Where the scenario came from (built-in name or file path).
    warnings : tuple of str
        Doubts about the settings that do not stop the run (e.g. weights that bias ``J_hat``).
    """

    name: str
    case: str
    plant: object
    truth: LinearPlant
    x0: np.ndarray
    reference: ReferenceModel
    weights: tuple
    settings: ControllerSettings = field(default_factory=ControllerSettings)
    sign_L: float = 1.0
    description: str = ""
    t_final: float | None = None
    t_max: float = 120.0
    settle_time: float = 2.0
    substeps: int = 2
    source: str = ""
    measure: Callable | None = None
    warnings: tuple = ()

    def with_settings(self, **changes) -> Scenario:
        """A copy with fields replaced (``settings=...``, ``t_final=...``, ...)."""
        return replace(self, **changes)


def load_scenario(name_or_path: str) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path.

    Parameters
    ----------
    name_or_path : str
        A built-in name (see :func:`builtin_names`) or a path to a ``.toml`` file.

    Raises
    ------
    ConfigError
        For an unknown name, a missing or unreadable file, or invalid content.
    """
    data, source, _ = read_toml(name_or_path, "scenarios", "scenario")
    return parse_scenario(data, source=source)


def _weight(value, name: str, size: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, a list or a matrix") from None
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.ndim == 1:
        if arr.size != size:
            raise ConfigError(f"{name} as a diagonal needs {size} entries, got {arr.size}")
        return np.diag(arr)
    return as_matrix(arr, name, (size, size))


def parse_scenario(data: dict, *, source: str = "<dict>") -> Scenario:
    """Build a :class:`Scenario` from parsed TOML data (see the module docstring).

    Parameters
    ----------
    data : dict
        Parsed TOML.
    source : str
        Where the data came from, prefixed to error messages.
    """
    try:
        return _parse(data, source)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def _parse(data: dict, source: str) -> Scenario:
    check_keys(data, _TOP, "top level")
    for key in ("name", "case", "plant"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    case = data["case"]
    if case not in CASES:
        raise ConfigError(f"case must be one of {', '.join(CASES)}, got '{case}'")
    rigid = case == "rigid-body"
    for key in () if rigid else ("reference", "weights"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    plant_t = data["plant"]
    if not isinstance(plant_t, dict):
        raise ConfigError("[plant] must be a table")
    model = str(plant_t.get("model", "rigid-body" if rigid else "linear"))
    if rigid and model != "rigid-body":
        raise ConfigError("case 'rigid-body' needs the rigid-body plant model (J, x0)")
    spec = plant_parser(model)(plant_t, case)
    truth = spec.truth
    n, m = truth.n_states, truth.n_inputs

    # rigid body defaults (seed Eq. 6.36): Am = -I, Bm = I, sgn(L*) = +1 since L* = J > 0
    ref_t = data.get("reference", {"Am": -np.eye(n), "Bm": np.eye(n)} if rigid else {})
    check_keys(ref_t, _TABLES["reference"], "reference")
    if "Am" not in ref_t:
        raise ConfigError("[reference] needs 'Am'")
    Am = as_matrix(ref_t["Am"], "Am", (n, n))
    if "Bm" in ref_t:
        Bm = as_matrix(ref_t["Bm"], "Bm", (n, m))
    elif case == "known-b":
        Bm = truth.B
    else:
        raise ConfigError(f"case '{case}' needs [reference] Bm")
    sign_L = float(ref_t.get("sign_L", 1))
    if sign_L not in (1.0, -1.0):
        raise ConfigError("sign_L must be 1 or -1")
    N = as_matrix(ref_t["N"], "N", (n, n)) if "N" in ref_t else None
    xm0 = as_vector(ref_t["xm0"], "xm0", n) if "xm0" in ref_t else None
    reference = ReferenceModel(Am, Bm, N, xm0, alpha=spec.alpha)

    # rigid body default: Q = 10 I, R = I gives P = sqrt(10) J, unbiased by the gyroscopic term
    weights_t = data.get("weights", [{"Q": 10.0, "R": 1.0}] if rigid else None)
    if not isinstance(weights_t, list) or not weights_t:
        raise ConfigError("give at least one [[weights]] table with Q and R")
    weights = []
    for i, w in enumerate(weights_t, 1):
        check_keys(w, {"Q", "R"}, f"weights {i}")
        if "Q" not in w or "R" not in w:
            raise ConfigError(f"[[weights]] {i} needs both Q and R")
        weights.append(WeightPair(_weight(w["Q"], f"Q{i}", n), _weight(w["R"], f"R{i}", m)))
    warnings = [_gyroscopic_bias_warning(i, w) for i, w in enumerate(weights, 1) if rigid]

    stab_kw = {}
    st = data.get("stabilize", {})
    check_keys(st, _TABLES["stabilize"], "stabilize")
    if "gamma" in ref_t:
        stab_kw["gamma"] = number(ref_t, "gamma", "reference")
    for key, attr in (
        ("sigma", "sigma"),
        ("T", "check_interval"),
        ("settle_ratio", "settle_ratio"),
        ("max_time", "max_time"),
    ):
        if key in st:
            stab_kw[attr] = number(st, key, "stabilize")
    opt = data.get("optimize", {})
    check_keys(opt, _TABLES["optimize"], "optimize")
    ints = {"max_windows", "max_iterations", "hold", "min_windows"}
    opt_kw = {k: number(opt, k, "optimize", int if k in ints else float) for k in opt}
    ex = data.get("excitation", {})
    check_keys(ex, _TABLES["excitation"], "excitation")
    ex_kw = {k: number(ex, k, "excitation", int if k in {"n_sines", "seed"} else float) for k in ex}
    sim = data.get("simulation", {})
    check_keys(sim, _TABLES["simulation"], "simulation")
    settings_kw = {}
    if "sample_rate" in sim:
        settings_kw["sample_rate"] = number(sim, "sample_rate", "simulation")
    settings = ControllerSettings(
        stabilize=StabilizeSettings(**stab_kw),
        optimize=OptimizeSettings(**opt_kw),
        excitation=ExcitationSettings(**ex_kw),
        **settings_kw,
    )
    t_final = None
    if "t_final" in data:
        t_final = number(data, "t_final", "top level")
        if not t_final > 0:
            raise ConfigError("t_final must be > 0")
    extra = {}
    for key in ("t_max", "settle_time"):
        if key in sim:
            extra[key] = number(sim, key, "simulation")
            if not extra[key] > 0:
                raise ConfigError(f"simulation.{key} must be > 0")
    if "substeps" in sim:
        extra["substeps"] = number(sim, "substeps", "simulation", int)
        if extra["substeps"] < 1:
            raise ConfigError("simulation.substeps must be >= 1")
    return Scenario(
        name=str(data["name"]),
        case=case,
        plant=spec.plant,
        truth=truth,
        x0=spec.x0,
        measure=spec.measure,
        reference=reference,
        weights=tuple(weights),
        settings=settings,
        sign_L=sign_L,
        description=str(data.get("description", "")),
        t_final=t_final,
        source=source,
        warnings=tuple(w for w in warnings if w),
        **extra,
    )


def _gyroscopic_bias_warning(i: int, w: WeightPair) -> str:
    """Why a rigid-body weight pair biases ``J_hat``, or ``""`` when it does not.

    Learning assumes linear dynamics; the gyroscopic term adds ``-2 w'P J^-1 (w x J w)`` to
    ``d/dt w'Pw``, which vanishes for every ``w`` only when ``P`` is a multiple of ``J``. With
    ``A = 0, B = J^-1`` the Riccati equation ``P J^-1 R^-1 J^-1 P = Q`` has the solution
    ``P = c J`` exactly when ``Q = c^2 R^-1``, i.e. when ``Q R`` is a multiple of the identity
    -- a test that needs no knowledge of ``J``.
    """
    QR = w.Q @ w.R
    c2 = np.trace(QR) / QR.shape[0]
    if c2 > 0 and np.linalg.norm(QR - c2 * np.eye(QR.shape[0])) <= 1e-9 * abs(c2) * 3:
        return ""
    return (
        f"weights {i}: Q R is not a multiple of the identity, so the learned P is not a "
        "multiple of J and the gyroscopic term biases J_hat (choose Q = c^2 R^-1, e.g. Q = 10 I, "
        "R = I)"
    )
