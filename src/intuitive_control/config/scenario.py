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

    [stabilize]    sigma, T, settle_ratio, max_time, replacement_after
    [optimize]     window, oversampling, min_windows, max_condition, max_windows, se_tol,
                   se_limit, tol, max_iterations, hold
    [excitation]   amplitude, relative_amplitude, n_sines, max_frequency, seed
    [supervisor]   envelope, explore_fraction, max_bad_samples, bad_sample_factor,
                   validation_tol, certificate_margin
    [simulation]   sample_rate, t_max, settle_time, substeps
    [measurement]  noise, scale, quantization, seed   (what the controller sees)

Every key, with its range and default, is in :data:`intuitive_control.config.schema.SCHEMA`.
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
    SupervisorSettings,
    WeightPair,
)
from ..plants.linear import LinearPlant
from ..sim.measurement import MeasurementModel
from .fields import value
from .files import read_toml
from .limits import LIMITS
from .plants import plant_parser
from .schema import CASES, read_table

__all__ = ["CASES", "Scenario", "check_budget", "load_scenario", "parse_scenario"]

#: Most optimize phases a file may ask for.
_MAX_PHASES = 32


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
        """A copy with fields replaced (``settings=...``, ``t_final=...``, ...), checked
        against the limits of :func:`check_budget`."""
        scenario = replace(self, **changes)
        check_budget(scenario)
        return scenario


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
    top = read_table(data, "top level")
    for key in ("name", "case", "plant"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    case = top["case"]
    rigid = case == "rigid-body"
    for key in () if rigid else ("reference", "weights"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    plant_t = data["plant"]
    if not isinstance(plant_t, dict):
        raise ConfigError("[plant] must be a table")
    model = plant_t.get("model", "rigid-body" if rigid else "linear")
    if not isinstance(model, str):
        raise ConfigError("plant.model must be a string")
    if rigid and model != "rigid-body":
        raise ConfigError("case 'rigid-body' needs the rigid-body plant model (J, x0)")
    spec = plant_parser(model)(plant_t, case)
    truth = spec.truth
    n, m = truth.n_states, truth.n_inputs

    # rigid body defaults (seed Eq. 6.36): Am = -I, Bm = I, sgn(L*) = +1 since L* = J > 0
    ref_t = data.get("reference", {"Am": -np.eye(n), "Bm": np.eye(n)} if rigid else {})
    ref = read_table(ref_t, "reference")
    if "Am" not in ref:
        raise ConfigError("[reference] needs 'Am'")
    Am = as_matrix(ref["Am"], "Am", (n, n))
    if "Bm" in ref:
        Bm = as_matrix(ref["Bm"], "Bm", (n, m))
    elif case == "known-b":
        Bm = truth.B
    else:
        raise ConfigError(f"case '{case}' needs [reference] Bm")
    sign_L = float(ref.get("sign_L", 1))
    if sign_L not in (1.0, -1.0):
        raise ConfigError("reference.sign_L must be 1 or -1")
    N = as_matrix(ref["N"], "N", (n, n)) if "N" in ref else None
    xm0 = as_vector(ref["xm0"], "xm0", n) if "xm0" in ref else None
    reference = ReferenceModel(Am, Bm, N, xm0, alpha=spec.alpha)

    # rigid body default: Q = 10 I, R = I gives P = sqrt(10) J, unbiased by the gyroscopic term
    weights_t = data.get("weights", [{"Q": 10.0, "R": 1.0}] if rigid else None)
    if not isinstance(weights_t, list) or not weights_t:
        raise ConfigError("give at least one [[weights]] table with Q and R")
    if len(weights_t) > _MAX_PHASES:
        raise ConfigError(f"at most {_MAX_PHASES} [[weights]] tables are supported")
    weights = []
    for i, w in enumerate(weights_t, 1):
        w = read_table(w, "weights", f"weights {i}")
        if "Q" not in w or "R" not in w:
            raise ConfigError(f"[[weights]] {i} needs both Q and R")
        weights.append(WeightPair(_weight(w["Q"], f"Q{i}", n), _weight(w["R"], f"R{i}", m)))
    warnings = [_gyroscopic_bias_warning(i, w) for i, w in enumerate(weights, 1) if rigid]

    st = read_table(data.get("stabilize", {}), "stabilize")
    stab_kw = {"gamma": ref["gamma"]} if "gamma" in ref else {}
    for key, attr in (
        ("sigma", "sigma"),
        ("T", "check_interval"),
        ("settle_ratio", "settle_ratio"),
        ("max_time", "max_time"),
        ("replacement_after", "replacement_after"),
    ):
        if key in st:
            stab_kw[attr] = st[key]
    opt_kw = read_table(data.get("optimize", {}), "optimize")
    ex_kw = read_table(data.get("excitation", {}), "excitation")
    sup_kw = read_table(data.get("supervisor", {}), "supervisor")
    sim = read_table(data.get("simulation", {}), "simulation")
    settings_kw = {"sample_rate": sim["sample_rate"]} if "sample_rate" in sim else {}
    settings = ControllerSettings(
        stabilize=StabilizeSettings(**stab_kw),
        optimize=OptimizeSettings(**opt_kw),
        excitation=ExcitationSettings(**ex_kw),
        supervisor=SupervisorSettings(**sup_kw),
        **settings_kw,
    )
    extra = {key: sim[key] for key in ("t_max", "settle_time", "substeps") if key in sim}
    scenario = Scenario(
        name=top["name"],
        case=case,
        plant=spec.plant,
        truth=truth,
        x0=spec.x0,
        measure=_measurement(data.get("measurement"), n, spec.measure),
        reference=reference,
        weights=tuple(weights),
        settings=settings,
        sign_L=sign_L,
        description=top.get("description", ""),
        t_final=top.get("t_final"),
        source=source,
        warnings=tuple(w for w in warnings if w),
        **extra,
    )
    check_budget(scenario)
    return scenario


def _per_state(raw, name: str, n: int) -> np.ndarray:
    """A number (every state) or a vector of ``n`` numbers, each finite and >= 0."""
    v = (
        np.full(n, float(value(raw, "float", name)))
        if np.isscalar(raw)
        else as_vector(raw, name, n)
    )
    if np.any(v < 0):
        raise ConfigError(f"{name} must be >= 0")
    return v


def _measurement(table, n: int, base):
    """The ``[measurement]`` table as a :class:`MeasurementModel` (``base`` when absent)."""
    if table is None:
        return base
    t = read_table(table, "measurement")
    noise = _per_state(t.get("noise", 0.0), "measurement.noise", n)
    if "scale" in t:
        scale = _per_state(t["scale"], "measurement.scale", n)
        if not np.all(scale > 0):
            raise ConfigError("measurement.scale must be > 0")
        noise = noise * scale
    q = _per_state(t.get("quantization", 0.0), "measurement.quantization", n)
    return MeasurementModel(noise, q, t.get("seed", 0), base)


def check_budget(scenario: Scenario) -> None:
    """Refuse a scenario whose run would exhaust memory or time, before anything is allocated.

    Parameters
    ----------
    scenario : Scenario
        A parsed scenario (also after :meth:`Scenario.with_settings`).

    Raises
    ------
    ConfigError
        When the run would simulate more than ``LIMITS.max_samples`` samples, record more than
        ``LIMITS.max_series_bytes`` of time series, use more than ``LIMITS.max_sines``
        excitation sines, or when a data window is shorter than the input hold or longer than
        ``t_max``.
    """
    rate = scenario.settings.sample_rate
    duration = scenario.t_final if scenario.t_final is not None else scenario.t_max
    samples = duration * rate
    if samples > LIMITS.max_samples:
        raise ConfigError(
            f"{'t_final' if scenario.t_final is not None else 'simulation.t_max'} = "
            f"{duration:g} s at {rate:g} Hz is {samples:.3g} samples; at most "
            f"{LIMITS.max_samples:g} are supported"
        )
    n, m = scenario.truth.n_states, scenario.truth.n_inputs
    width = 2 * n + m + 2  # time, true state, measured state, input, stage
    if samples * width * 8 > LIMITS.max_series_bytes:
        raise ConfigError(
            f"the time series of {samples:.3g} samples of {n} states would need "
            f"{samples * width * 8 / 1024**3:.3g} GiB; at most "
            f"{LIMITS.max_series_bytes / 1024**3:g} GiB"
        )
    if scenario.settings.excitation.n_sines * m > LIMITS.max_sines:
        raise ConfigError(
            f"excitation.n_sines = {scenario.settings.excitation.n_sines} on {m} inputs is more "
            f"than {LIMITS.max_sines} sines"
        )
    opt = scenario.settings.optimize
    if opt.window * rate < opt.hold:
        raise ConfigError(
            f"optimize.window = {opt.window:g} s is shorter than the input hold of {opt.hold} "
            f"samples at {rate:g} Hz"
        )
    if opt.window > scenario.t_max:
        raise ConfigError(
            f"optimize.window = {opt.window:g} s is longer than the longest run "
            f"(simulation.t_max = {scenario.t_max:g} s)"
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
