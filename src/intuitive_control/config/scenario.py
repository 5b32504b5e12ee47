"""Scenario files: what the controller is told, and optionally a plant to simulate (TOML).

Built-in scenarios ship in ``intuitive_control/config/scenarios/*.toml``; users write their
own in the same schema (documented in ``docs/scenarios.md``). Everything but ``[plant]``,
``[measurement]``, ``[disturbance]``, ``[simulation]`` and ``t_final`` is the
:class:`ControllerSpec` -- what the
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
                   validation_tol, certificate_margin, certificate_condition
    [loop]         sample_rate, input_delay, solves, solve_delay   (a rig's loop, or the
                   simulated one)

    # the simulated part (the controller never sees it)
    t_final = 8.0                # optional; default: until identified, plus settle_time
    [simulation]   t_max, settle_time, substeps   (sample_rate: the older spelling of
                   [loop] sample_rate)
    [plant]                      # model = "linear" (A, B, x0; lipschitz: alpha, f of the
    model = "linear"             # simulated perturbation), "rigid-body" (J, x0), "helicopter";
    A = [[...]]                  # others register in PLANT_MODELS and define their own keys
    B = [[...]]
    x0 = [...]
    [measurement]  noise, scale, quantization, seed   (what the controller sees)
    [disturbance]  intensity, scale, G, seed   (white noise pushing the plant)
    [[change]]                   # a change of the linear plant at time t (truth only):
    t = 6.0                      # one of A = [[...]], B = [[...]], or
    input = "aileron"            # an input's column of B scaled by effectiveness
    effectiveness = 0.3

Every key, with its range and default, is in :data:`intuitive_control.config.schema.SCHEMA`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ..checks import ConfigError, as_vector
from ..method.settings import ControllerSettings
from ..method.timescale import TimeScale
from ..plants.linear import LinearPlant
from ..sim.changes import PlantChange, plant_in_force
from ..sim.disturbance import DisturbanceModel
from ..sim.measurement import MeasurementModel
from .fields import value
from .files import read_toml
from .limits import LIMITS
from .plants import plant_parser
from .schema import CASES, read_table
from .spec import ControllerSpec
from .spec_file import parse_spec_tables

__all__ = [
    "CASES",
    "Scenario",
    "Simulation",
    "load_scenario",
    "load_spec",
    "parse_scenario",
]

#: Keys of ``[simulation]`` that only a simulated plant uses.
_RUN_KEYS = ("t_max", "settle_time", "substeps")

#: Most ``[[change]]`` tables of one file.
_MAX_CHANGES = 1000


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
    t_max : float or None
        Longest run; ``None`` runs as long as the controller asks for: its time scale's run
        (:attr:`Scenario.longest_run`).
    settle_time : float
        Time simulated after the final stage.
    substeps : int
        Runge-Kutta steps per sample for nonlinear plants.
    disturbance : DisturbanceModel or None
        White process noise pushing the plant (``[disturbance]``), or ``None``.
    changes : tuple of PlantChange
        Changes of the linear plant at given times (``[[change]]``), never told to the
        controller.
    """

    plant: object
    truth: LinearPlant
    x0: np.ndarray
    measure: Callable | None = None
    t_final: float | None = None
    t_max: float | None = None
    settle_time: float = 2.0
    substeps: int = 2
    disturbance: DisturbanceModel | None = None
    changes: tuple = ()

    def truth_at(self, t: float) -> LinearPlant:
        """The linear model in force at time ``t``: :attr:`truth` after the changes up to it.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        if not any(change.t <= t for change in self.changes):
            return self.truth
        A, B = plant_in_force(self.truth.A, self.truth.B, self.changes, t)
        return LinearPlant(A, B, name=self.truth.name, check=False)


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

    @property
    def longest_run(self) -> float:
        """The longest simulated run in seconds: ``simulation.t_max`` when given, else the
        run the controller asks for (:attr:`~..method.timescale.TimeScale.run_length` of its
        reference model's time scale; 120 s on loops of the defaults' time scale)."""
        sim = self.require_simulation()
        if sim.t_max is not None:
            return sim.t_max
        return _default_run(self.spec, sim)[0]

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
    spec = parse_spec_tables(data, top, sim, source)
    if "plant" in data:
        return Scenario(spec, _parse_simulation(data, top, sim, spec))
    needs_plant = [k for k in ("t_final", "measurement", "disturbance", "change") if k in data]
    needs_plant += [f"simulation.{k}" for k in _RUN_KEYS if k in sim]
    if needs_plant:
        raise ConfigError(f"{needs_plant[0]} needs a [plant] to simulate")
    return Scenario(spec)


def _parse_simulation(data: dict, top: dict, sim: dict, spec: ControllerSpec) -> Simulation:
    """``[plant]``, ``[measurement]``, ``[disturbance]``, ``t_final`` and the run length of
    ``[simulation]``."""
    rigid = spec.case == "rigid-body"
    plant_t = data["plant"]
    if not isinstance(plant_t, dict):
        raise ConfigError("[plant] must be a table")
    model = plant_t.get("model", "rigid-body" if rigid else "linear")
    if not isinstance(model, str):
        raise ConfigError("plant.model must be a string")
    if rigid and model != "rigid-body":
        raise ConfigError(
            f"plant.model = {model!r}: case 'rigid-body' needs the rigid-body plant model (J, x0)"
        )
    plant = plant_parser(model)(plant_t, spec.case)
    return Simulation(
        plant=plant.plant,
        truth=plant.truth,
        x0=plant.x0,
        measure=_measurement(data.get("measurement"), spec.n_states, plant.measure),
        t_final=top.get("t_final"),
        disturbance=_disturbance(data.get("disturbance"), spec.n_states),
        changes=_changes(data.get("change", []), plant, spec),
        **{key: sim[key] for key in _RUN_KEYS if key in sim},
    )


def _changes(tables, plant, spec: ControllerSpec) -> tuple:
    """The ``[[change]]`` tables as :class:`PlantChange`, checked against the linear plant."""
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise ConfigError("[[change]] must be an array of tables")
    if len(tables) > _MAX_CHANGES:
        raise ConfigError(f"at most {_MAX_CHANGES} [[change]] tables are supported")
    if tables and not plant.plant.is_linear:
        raise ConfigError('[[change]] needs a linear plant (model = "linear" without f)')
    changes = []
    for i, table in enumerate(tables, 1):
        c = read_table(table, "change", f"change {i}")
        if "t" not in c:
            raise ConfigError(f"change {i} needs its time t")
        name = c.get("input")
        if name is not None and name not in spec.names.inputs:
            raise ConfigError(
                f"change {i}: input {name!r} is not an input name ({', '.join(spec.names.inputs)})"
            )
        try:
            change = PlantChange(
                c["t"],
                A=c.get("A"),
                B=c.get("B"),
                input=None if name is None else spec.names.inputs.index(name),
                effectiveness=c.get("effectiveness"),
            )
        except ConfigError as exc:
            raise ConfigError(f"change {i}: {exc}") from None
        changes.append(change)
    plant_in_force(plant.truth.A, plant.truth.B, changes, np.inf)  # shapes and inputs fit
    return tuple(changes)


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


def _scaled(t: dict, key: str, table: str, n: int) -> np.ndarray:
    """``t[key]`` per state, times ``t["scale"]`` when the table gives one."""
    v = _per_state(t.get(key, 0.0), f"{table}.{key}", n)
    if "scale" in t:
        scale = _per_state(t["scale"], f"{table}.scale", n)
        if not np.all(scale > 0):
            raise ConfigError(f"{table}.scale must be > 0")
        v = v * scale
    return v


def _measurement(table, n: int, base):
    """The ``[measurement]`` table as a :class:`MeasurementModel` (``base`` when absent)."""
    if table is None:
        return base
    t = read_table(table, "measurement")
    q = _per_state(t.get("quantization", 0.0), "measurement.quantization", n)
    return MeasurementModel(_scaled(t, "noise", "measurement", n), q, t.get("seed", 0), base)


def _disturbance(table, n: int) -> DisturbanceModel | None:
    """The ``[disturbance]`` table as a :class:`DisturbanceModel` (``None`` when absent)."""
    if table is None:
        return None
    t = read_table(table, "disturbance")
    if "intensity" not in t:
        raise ConfigError("disturbance.intensity is required")
    G = None if "G" not in t else np.asarray(t["G"], dtype=float)
    if G is not None and (G.ndim != 2 or G.shape[0] != n):
        raise ConfigError(f"disturbance.G must be a matrix with {n} rows (one per state)")
    return DisturbanceModel(_scaled(t, "intensity", "disturbance", n), G, t.get("seed", 0))


def _series_width(n: int, m: int) -> int:
    """Numbers recorded per sample: time, true state, measured state, input, stage, gain."""
    return 2 * n + m + 2 + m * n


def _default_run(spec: ControllerSpec, sim: Simulation) -> tuple[float, float, TimeScale]:
    """The run without ``t_max``: the one the controller asks for (its time scale's
    ``run_length``), shortened to the longest the time series' limits allow; with the run
    asked for and the time scale. :func:`_check_run` refuses a run shortened below the time
    the stabilize stage may take to certify a gain."""
    scale = TimeScale.of(spec.settings, spec.reference.Am)
    samples = min(
        LIMITS.max_samples,
        LIMITS.max_series_bytes / (8 * _series_width(sim.truth.n_states, sim.truth.n_inputs)),
    )
    asked = scale.run_length
    return min(asked, (math.floor(samples) - 1) / spec.settings.sample_rate), asked, scale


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
    width = _series_width(n, m)
    if sim.t_max is None and sim.t_final is None:
        longest, asked, scale = _default_run(spec, sim)
        if longest < scale.settings.stabilize.max_time:
            samples = asked * rate
            raise ConfigError(
                f"the plant is slower than the run allows: needs t_final >= {asked:.4g} s "
                f"(its reference model's slowest mode is {scale.rate:.3g} rad/s): "
                f"{samples:.3g} samples at {rate:g} Hz, beyond the limits of "
                f"{LIMITS.max_samples:g} samples and {LIMITS.max_series_bytes / 1024**3:g} GiB, "
                f"which allow {longest:.4g} s, less than the "
                f"{scale.settings.stabilize.max_time:.4g} s the stabilize stage may take to "
                "certify a gain"
            )
    else:
        longest = sim.t_max if sim.t_max is not None else _default_run(spec, sim)[0]
    duration = sim.t_final if sim.t_final is not None else longest
    samples = duration * rate
    if samples > LIMITS.max_samples:
        raise ConfigError(
            f"{'t_final' if sim.t_final is not None else 'simulation.t_max'} = "
            f"{duration:g} s at {rate:g} Hz is {samples:.3g} samples; at most "
            f"{LIMITS.max_samples:g} are supported"
        )
    if samples * width * 8 > LIMITS.max_series_bytes:
        raise ConfigError(
            f"the time series of {samples:.3g} samples of {n} states would need "
            f"{samples * width * 8 / 1024**3:.3g} GiB; at most "
            f"{LIMITS.max_series_bytes / 1024**3:g} GiB"
        )
    window = spec.settings.optimize.window
    if window > longest:
        raise ConfigError(
            f"optimize.window = {window:g} s is longer than the longest run "
            f"(simulation.t_max = {longest:g} s)"
        )
