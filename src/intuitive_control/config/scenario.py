"""Scenario files: what the controller is told, and optionally a plant to simulate (TOML).

Built-in scenarios ship in ``intuitive_control/config/scenarios/*.toml``; users write their
own in the same schema (documented in ``docs/scenarios.md``). Everything but ``[plant]``,
``[measurement]``, ``t_final`` and the run length is the :class:`ControllerSpec` -- what the
controller may know; a file without ``[plant]`` is a controller spec for a real plant::

    name = "my-plant"            # required
    case = "unknown-ab"          # "known-b", "unknown-ab", "lipschitz" or "rigid-body"

    [known]                      # what the case tells the controller
    B = [[...]]                  # known-b: the input matrix (n x m)
    alpha = 0.01                 # lipschitz: the perturbation's Lipschitz constant

    [states]   names, units      # n entries each (default x_1 .. x_n, no units)
    [inputs]   names, units      # m entries each (default u_1 .. u_m)
               limits = [[lo, hi], ...]   # every returned input is clipped to them

    [reference]
    Am = [[...]]                 # Hurwitz, n x n: sets n
    Bm = [[...]]                 # n x m, sets m (default for known-b: [known] B)
    sign_L = 1                   # sgn(L*) with B L* = Bm
    gamma = 10.0
    N = [[...]]                  # optional, Lyapunov right-hand side (identity)
    r = [...]                    # optional reference input (m), with steps
    r_steps = [[t, ...], ...]    # [t, r_1 .. r_m]: r from time t on

    [[weights]]                  # one table per optimize phase
    Q = [[...]]                  # or a scalar (times I) or a list (diagonal)
    R = [[...]]

    [stabilize]    sigma, T, settle_ratio, max_time, replacement_after
    [optimize]     window, oversampling, min_windows, max_condition, max_windows, se_tol,
                   se_limit, tol, max_iterations, hold
    [excitation]   amplitude, relative_amplitude, n_sines, max_frequency, seed
    [supervisor]   envelope, explore_fraction, max_bad_samples, bad_sample_factor,
                   validation_tol, certificate_margin
    [simulation]   sample_rate; with [plant] also t_max, settle_time, substeps

    # the simulated part (the controller never sees it)
    t_final = 8.0                # optional; default: until identified, plus settle_time
    [plant]                      # model = "linear" (A, B, x0; lipschitz: alpha, f of the
    model = "linear"             # simulated perturbation), "rigid-body" (J, x0), "helicopter";
    A = [[...]]                  # others register in PLANT_MODELS and define their own keys
    B = [[...]]
    x0 = [...]
    [measurement]  noise, scale, quantization, seed   (what the controller sees)

Every key, with its range and default, is in :data:`intuitive_control.config.schema.SCHEMA`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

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
from ..signals import SignalNames
from ..sim.measurement import MeasurementModel
from .fields import value
from .files import read_toml
from .limits import LIMITS
from .plants import plant_parser
from .schema import CASES, read_table
from .spec import ControllerSpec, ReferenceInput, check_known

__all__ = [
    "CASES",
    "Scenario",
    "Simulation",
    "load_scenario",
    "load_spec",
    "parse_scenario",
]

#: Most optimize phases a file may ask for.
_MAX_PHASES = 32

#: Keys of ``[simulation]`` that only a simulated plant uses.
_RUN_KEYS = ("t_max", "settle_time", "substeps")


@dataclass(frozen=True)
class Simulation:
    """The simulated part of a scenario: the plant, its truth, and the run.

    Attributes
    ----------
    plant : object
        The simulated plant (``dynamics(t, x, u)``, ``n_states``, ``n_inputs``,
        ``is_linear``).
    truth : LinearPlant
        The linear model that learned ``P``, ``A`` and ``B`` are compared against (the plant
        itself when it is linear); its shape is the controller's.
    x0 : ndarray
        Initial state of the simulated plant.
    measure : callable or None
        Factory returning a fresh ``measure(t, x) -> y`` for each run (what the controller
        sees), or ``None`` when it sees the state itself.
    t_final : float or None
        Fixed duration, or ``None`` to stop ``settle_time`` after the final stage.
    t_max, settle_time : float
        Longest run, and time simulated after the final stage.
    substeps : int
        Runge-Kutta steps per sample for nonlinear plants.
    """

    plant: object
    truth: LinearPlant
    x0: np.ndarray
    measure: Callable | None = None
    t_final: float | None = None
    t_max: float = 120.0
    settle_time: float = 2.0
    substeps: int = 2


@dataclass(frozen=True)
class Scenario:
    """A scenario file: what the controller is told and, optionally, a plant to simulate.

    Attributes
    ----------
    spec : ControllerSpec
        Everything the controller may know; :func:`~intuitive_control.experiments.build_controller`
        takes nothing else.
    simulation : Simulation or None
        The simulated plant and the run, or ``None`` for a controller spec of a real plant.

    Raises
    ------
    TypeError
        When ``spec`` is no :class:`ControllerSpec` or ``simulation`` no :class:`Simulation`.
    ConfigError
        When the simulated plant's truth and the spec disagree on the numbers of states and
        inputs, or the run would exhaust memory or time (more than ``LIMITS.max_samples``
        samples or ``LIMITS.max_series_bytes`` of time series, or a data window longer than
        ``t_max``), before anything is allocated.
    """

    spec: ControllerSpec
    simulation: Simulation | None = None

    def __post_init__(self):
        if not isinstance(self.spec, ControllerSpec):
            raise TypeError("Scenario.spec must be a ControllerSpec")
        if self.simulation is not None:
            if not isinstance(self.simulation, Simulation):
                raise TypeError("Scenario.simulation must be a Simulation or None")
            _check_run(self.spec, self.simulation)

    def require_simulation(self) -> Simulation:
        """The simulated plant and run.

        Raises
        ------
        ConfigError
            For a controller spec of a real plant (no ``[plant]``): one line that points to
            the real-time API.
        """
        if self.simulation is None:
            where = self.spec.source or self.spec.name
            raise ConfigError(
                f"{where}: there is nothing to simulate (no [plant]): this is a controller spec "
                f"for a real plant; run build_controller(load_spec({where!r})).step(t, x) in its "
                "real-time loop, or add a [plant] to simulate one"
            )
        return self.simulation

    def with_settings(self, settings: ControllerSettings) -> Scenario:
        """A copy whose controller has other settings, checked like a file.

        Parameters
        ----------
        settings : ControllerSettings
            The new settings.
        """
        return replace(self, spec=replace(self.spec, settings=settings))

    def with_run(self, **changes) -> Scenario:
        """A copy with other run fields (``t_final``, ``t_max``, ``settle_time``, ``substeps``).

        Parameters
        ----------
        **changes
            Fields of :class:`Simulation`.

        Raises
        ------
        ConfigError
            For a scenario without a simulated plant, or a run beyond the limits.
        """
        return replace(self, simulation=replace(self.require_simulation(), **changes))


def load_scenario(name_or_path: str) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path (with or without ``[plant]``).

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


def load_spec(name_or_path: str) -> ControllerSpec:
    """The controller spec of a scenario file, for a controller in a real-time loop.

    The whole file is checked (its ``[plant]`` too, when it has one); only the spec is
    returned.

    Parameters
    ----------
    name_or_path : str
        A built-in name or a path to a ``.toml`` file.

    Raises
    ------
    ConfigError
        For an unknown name, a missing or unreadable file, or invalid content.
    """
    return load_scenario(name_or_path).spec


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
    for key in ("name", "case"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    sim = read_table(data.get("simulation", {}), "simulation")
    spec = _parse_spec(data, top, sim, source)
    if "plant" in data:
        return Scenario(spec, _parse_simulation(data, top, sim, spec))
    needs_plant = [k for k in ("t_final", "measurement") if k in data]
    needs_plant += [f"simulation.{k}" for k in _RUN_KEYS if k in sim]
    if needs_plant:
        raise ConfigError(f"{needs_plant[0]} needs a [plant] to simulate")
    return Scenario(spec)


def _parse_spec(data: dict, top: dict, sim: dict, source: str) -> ControllerSpec:
    """Every table of the file that the controller may know."""
    case = top["case"]
    rigid = case == "rigid-body"
    for key in () if rigid else ("reference", "weights"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    known = read_table(data.get("known", {}), "known")

    # rigid body defaults (seed Eq. 6.36): Am = -I, Bm = I, sgn(L*) = +1 since L* = J > 0
    ref_t = data.get("reference", {"Am": -np.eye(3), "Bm": np.eye(3)} if rigid else {})
    ref = read_table(ref_t, "reference")
    if "Am" not in ref:
        raise ConfigError("[reference] needs 'Am'")
    Am = as_matrix(ref["Am"], "Am")
    n = Am.shape[0]
    Am = as_matrix(Am, "Am", (n, n))
    Bm = as_matrix(ref["Bm"], "Bm", (n, None)) if "Bm" in ref else None
    alpha = known.get("alpha", 0.0)
    known_B, m = check_known(case, n, Bm, known.get("B"), alpha)
    N = as_matrix(ref["N"], "N", (n, n)) if "N" in ref else None
    xm0 = as_vector(ref["xm0"], "xm0", n) if "xm0" in ref else None
    reference = ReferenceModel(Am, known_B if Bm is None else Bm, N, xm0, alpha=alpha)
    r_input = None
    if "r" in ref or "r_steps" in ref:
        r_input = ReferenceInput(ref.get("r", np.zeros(m)), ref.get("r_steps"))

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
    states = read_table(data.get("states", {}), "states")
    inputs = read_table(data.get("inputs", {}), "inputs")
    names = SignalNames.of(
        n,
        m,
        states=_strings(states, "states", "names", n),
        state_units=_strings(states, "states", "units", n),
        inputs=_strings(inputs, "inputs", "names", m),
        input_units=_strings(inputs, "inputs", "units", m),
    )
    settings_kw = {"sample_rate": sim["sample_rate"]} if "sample_rate" in sim else {}
    derived = _strings(states, "states", "derivative_of", n)
    if derived is not None:
        settings_kw["derivatives"] = _derivatives(derived, names.states)
    if "derivative_span" in states:
        settings_kw["derivative_span"] = states["derivative_span"]
    settings = ControllerSettings(
        stabilize=StabilizeSettings(**stab_kw),
        optimize=OptimizeSettings(**opt_kw),
        excitation=ExcitationSettings(**ex_kw),
        supervisor=SupervisorSettings(**sup_kw),
        **settings_kw,
    )
    return ControllerSpec(
        name=top["name"],
        case=case,
        reference=reference,
        weights=tuple(weights),
        settings=settings,
        sign_L=ref.get("sign_L", 1),
        known_B=known_B,
        input_limits=inputs.get("limits"),
        reference_input=r_input,
        names=names,
        description=top.get("description", ""),
        source=source,
        warnings=tuple(w for w in warnings if w),
    )


def _derivatives(derived: list[str], names: tuple[str, ...]) -> tuple:
    """``[states] derivative_of`` as pairs ``(i, j)``: state ``i`` is the derivative of ``j``."""
    pairs = []
    for i, of in enumerate(derived):
        if of == "":
            continue
        if of not in names:
            raise ConfigError(
                f"states.derivative_of: {of!r} is not a state name ({', '.join(names)})"
            )
        pairs.append((i, names.index(of)))
    return tuple(pairs)


def _strings(table: dict, name: str, key: str, size: int) -> list[str] | None:
    """``table[key]`` (a list of strings checked by the schema) with ``size`` entries."""
    if key not in table:
        return None
    if len(table[key]) != size:
        raise ConfigError(f"{name}.{key} needs {size} entries, got {len(table[key])}")
    return table[key]


def _parse_simulation(data: dict, top: dict, sim: dict, spec: ControllerSpec) -> Simulation:
    """``[plant]``, ``[measurement]``, ``t_final`` and the run length of ``[simulation]``."""
    rigid = spec.case == "rigid-body"
    plant_t = data["plant"]
    if not isinstance(plant_t, dict):
        raise ConfigError("[plant] must be a table")
    model = plant_t.get("model", "rigid-body" if rigid else "linear")
    if not isinstance(model, str):
        raise ConfigError("plant.model must be a string")
    if rigid and model != "rigid-body":
        raise ConfigError("case 'rigid-body' needs the rigid-body plant model (J, x0)")
    plant = plant_parser(model)(plant_t, spec.case)
    return Simulation(
        plant=plant.plant,
        truth=plant.truth,
        x0=plant.x0,
        measure=_measurement(data.get("measurement"), spec.n_states, plant.measure),
        t_final=top.get("t_final"),
        **{key: sim[key] for key in _RUN_KEYS if key in sim},
    )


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


def _check_run(spec: ControllerSpec, sim: Simulation) -> None:
    """Refuse a simulated plant of another size than the spec, or a run that would exhaust
    memory or time, before anything is allocated."""
    n, m = sim.truth.n_states, sim.truth.n_inputs
    if (n, m) != (spec.n_states, spec.n_inputs):
        raise ConfigError(
            f"the simulated plant has {n} states and {m} inputs, the controller spec "
            f"{spec.n_states} and {spec.n_inputs} (from reference.Am and "
            f"{'known.B' if spec.known_B is not None else 'reference.Bm'})"
        )
    rate = spec.settings.sample_rate
    duration = sim.t_final if sim.t_final is not None else sim.t_max
    samples = duration * rate
    if samples > LIMITS.max_samples:
        raise ConfigError(
            f"{'t_final' if sim.t_final is not None else 'simulation.t_max'} = "
            f"{duration:g} s at {rate:g} Hz is {samples:.3g} samples; at most "
            f"{LIMITS.max_samples:g} are supported"
        )
    width = 2 * n + m + 2 + m * n  # time, true state, measured state, input, stage, gain
    if samples * width * 8 > LIMITS.max_series_bytes:
        raise ConfigError(
            f"the time series of {samples:.3g} samples of {n} states would need "
            f"{samples * width * 8 / 1024**3:.3g} GiB; at most "
            f"{LIMITS.max_series_bytes / 1024**3:g} GiB"
        )
    window = spec.settings.optimize.window
    if window > sim.t_max:
        raise ConfigError(
            f"optimize.window = {window:g} s is longer than the longest run "
            f"(simulation.t_max = {sim.t_max:g} s)"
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
