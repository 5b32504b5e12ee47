"""Simulation of a plant under a sampled controller.

The controller is called at the sample times ``t_k = k / sample_rate`` with the measured
state and its input is held until the next sample (zero-order hold), as on real hardware.
Between samples the plant is integrated accurately: exactly (matrix exponential) for a linear
plant, by fixed-step fourth-order Runge-Kutta with ``substeps`` steps for any other. A process
disturbance (:mod:`.disturbance`) adds its increments: exact ones for a linear plant,
Euler-Maruyama ones per substep for any other.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from math import isfinite

import numpy as np

from ..checks import ConfigError, as_vector
from ..method.controller import FINAL_STAGES
from ..method.reference import zoh_discretize
from .adapters import as_plant
from .changes import ChangeSchedule, PlantChange
from .disturbance import DisturbanceStream

__all__ = ["SimulationResult", "simulate"]


@dataclass
class SimulationResult:
    """Sampled time series of a run.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Sample times.
    x : ndarray, shape (N, n)
        True plant state at the samples.
    u : ndarray, shape (N, m)
        Input applied from each sample to the next.
    stage : ndarray of str, shape (N,)
        Controller stage when the input was computed.
    y : ndarray, shape (N, p)
        What the controller was given at the samples (``x`` itself without a measurement).
    K : ndarray, shape (N, m, p), or None
        The controller's ``gain`` after each sample (NaN where it applies none), or ``None``
        for a controller without a ``gain`` attribute.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    stage: np.ndarray
    y: np.ndarray
    K: np.ndarray | None = None


def _rk4_step(f, t, x, u, h):
    k1 = f(t, x, u)
    k2 = f(t + h / 2, x + h / 2 * k1, u)
    k3 = f(t + h / 2, x + h / 2 * k2, u)
    k4 = f(t + h, x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def sample_count(t_final: float | None, t_max: float, sample_rate: float) -> int:
    """Index of the last sample of a run, after checking its times.

    Parameters
    ----------
    t_final : float or None
        Fixed duration, or ``None`` for a run that ends after its final stage.
    t_max : float
        Longest run when ``t_final`` is ``None``.
    sample_rate : float
        Samples per second.
    """
    if not sample_rate > 0:
        raise ConfigError("sample_rate must be > 0")
    if t_final is not None and not t_final > 0:
        raise ConfigError("t_final must be > 0")
    return int(round((t_final if t_final is not None else t_max) * sample_rate))


def stage_name(controller) -> str:
    """The controller's stage as recorded (``""`` for a controller without one).

    Parameters
    ----------
    controller : object
        A controller, with a ``stage`` attribute or without.
    """
    stage = getattr(controller, "stage", "")
    return getattr(stage, "value", stage)


class _StageLog:
    """The controller's stage at each sample, kept as the samples where it changed."""

    def __init__(self, controller):
        self._controller = controller
        self._stage = object()  # no stage: the first sample records one
        self._name = ""
        self._starts: list[int] = []
        self._names: list[str] = []

    def record(self, k: int) -> str:
        """The stage's name at sample ``k`` (the samples come in order)."""
        stage = getattr(self._controller, "stage", "")
        if stage is not self._stage:
            self._stage, self._name = stage, getattr(stage, "value", stage)
            if not self._names or self._name != self._names[-1]:
                self._starts.append(k)
                self._names.append(self._name)
        return self._name

    def names(self, k: int) -> np.ndarray:
        """The names of samples ``0 .. k - 1``."""
        bounds = np.append(self._starts, k)
        return np.repeat(np.array(self._names, dtype=str), np.diff(bounds))


class RunEnd:
    """Where a run without ``t_final`` ends: ``settle_time`` after the first final stage.

    Parameters
    ----------
    t_final : float or None
        Fixed duration; with one, the stages end nothing.
    settle_time : float
        Seconds run after the final stage (``identified``, ``unverified`` or ``failed``).
    sample_rate : float
        Samples per second.
    """

    _FINAL = tuple(stage.value for stage in FINAL_STAGES)

    def __init__(self, t_final: float | None, settle_time: float, sample_rate: float):
        self._settle = None if t_final is not None else int(round(settle_time * sample_rate))
        self._k_end = None

    def reached(self, k: int, stage: str) -> bool:
        """``True`` at the sample that ends the run.

        Parameters
        ----------
        k : int
            Sample index.
        stage : str
            The controller's stage at that sample.
        """
        if self._settle is None:
            return False
        if self._k_end is None and stage in self._FINAL:
            self._k_end = k + self._settle
        return self._k_end is not None and k >= self._k_end


def simulate(
    plant,
    controller,
    x0,
    *,
    t_final: float | None = None,
    t_max: float = 120.0,
    settle_time: float = 2.0,
    sample_rate: float | None = None,
    substeps: int = 2,
    measure: Callable[[float, np.ndarray], np.ndarray] | None = None,
    stop: Callable[[object], bool] | None = None,
    disturbance: Callable[[], DisturbanceStream] | None = None,
    changes: Sequence[PlantChange] = (),
    gains: bool = True,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` from ``x0``.

    Parameters
    ----------
    plant : object
        Has ``dynamics(t, x, u)``, ``n_states``, ``n_inputs`` and ``is_linear`` (with ``A``,
        ``B`` when linear), or is a continuous ``control.StateSpace`` with ``C = I`` and
        ``D = 0`` (see :func:`~.adapters.as_plant`; a function ``f(t, x, u)`` is passed as
        ``as_plant(f, n_states=n, n_inputs=m)``).
    controller : object
        Has ``step(t, y) -> u``; ``stage`` and ``gain`` attributes are recorded when
        present.
    x0 : array_like, shape (n,)
        Initial state.
    t_final : float, optional
        Simulated duration. When omitted the run ends ``settle_time`` seconds after the
        controller reaches a final stage (``identified``, ``unverified`` or ``failed``), or at
        ``t_max``.
    t_max : float
        Longest run when ``t_final`` is omitted.
    settle_time : float
        Seconds simulated after the final stage is reached.
    sample_rate : float, optional
        Samples per second; by default ``controller.settings.sample_rate``.
    substeps : int
        Runge-Kutta steps per sample interval for a nonlinear plant. A plant with
        ``advance(t, x, u, h, substeps) -> x`` integrates the interval itself (the helicopter
        rig: the same steps on floats).
    measure : callable, optional
        ``measure(t, x) -> y`` turns the true state into what the controller sees.
    stop : callable, optional
        ``stop(controller) -> bool`` ends the run early when it returns ``True``.
    disturbance : DisturbanceModel, optional
        White process noise that pushes the plant (:class:`~.disturbance.DisturbanceModel`,
        or any factory of a :class:`~.disturbance.DisturbanceStream`); the controller never
        sees it.
    changes : sequence of PlantChange
        Changes of a linear plant at given times (:mod:`~.changes`), each from the first
        sample at or after its time on; the controller is not told of them.
    gains : bool
        Record the controller's ``gain`` after every sample (``K`` of the result); ``False``
        leaves ``K`` out (``None``), for runs whose gains nobody reads (a sweep's).

    Returns
    -------
    SimulationResult
        The sampled time series: times, true states, inputs, stages, what the controller saw
        and its gains.

    Notes
    -----
    A controller whose ``settings.input_delay`` is 1 has each input act from the sample after
    the one it was computed at, as a real-time loop that writes it at the next sample time
    does; ``u`` then records the input that acted from each sample on.
    """
    plant = as_plant(plant)
    delay = getattr(getattr(controller, "settings", None), "input_delay", 0)
    n, m = plant.n_states, plant.n_inputs
    x = as_vector(x0, "x0", n).copy()
    if sample_rate is None:
        sample_rate = controller.settings.sample_rate
    n_max = sample_count(t_final, t_max, sample_rate)
    h = 1.0 / sample_rate
    if plant.is_linear:
        Phi, Gam = zoh_discretize(plant.A, plant.B, h)
    advance = getattr(plant, "advance", None)  # a plant's own integration of one interval
    if changes and not plant.is_linear:
        raise ConfigError("plant changes need a linear plant (A, B)")
    schedule = ChangeSchedule(plant.A, plant.B, changes, h) if changes else None
    A_now = plant.A if plant.is_linear else None  # the disturbance's covariance follows it
    X = np.empty((n_max + 1, n))
    U = np.empty((n_max + 1, m))
    Y = G = None
    stages = _StageLog(controller)
    end = RunEnd(t_final, settle_time, sample_rate)
    push = None if disturbance is None else disturbance()
    linear, own = plant.is_linear, advance is not None and push is None
    gain = gains and hasattr(controller, "gain")
    k = 0
    waiting = np.zeros(m)  # with a delay, the input computed at the last sample
    for k in range(n_max + 1):
        t = k * h
        y = x if measure is None else measure(t, x)
        u = np.asarray(controller.step(t, y), dtype=float)
        if delay:
            u, waiting = waiting, u
        # the floats' sum is finite when x is (Python floats overflow silently, NumPy would
        # warn), and cheaper than two array calls; a finite x whose sum overflows is told
        # apart by the exact test
        if not isfinite(sum(x.tolist())) and not np.isfinite(x).all():
            raise FloatingPointError(f"the simulation diverged at t = {t:.3f} s")
        if Y is None:
            Y = np.empty((n_max + 1, np.size(y)))
            if gain:
                G = np.empty((n_max + 1, m, np.size(y)))
        X[k], U[k], Y[k] = x, u, y
        if gain:
            G[k] = controller.gain
        if end.reached(k, stages.record(k)):
            break
        if stop is not None and stop(controller):
            break
        if k == n_max:
            break
        if schedule is not None and (due := schedule.at(k)) is not None:
            A_now, Phi, Gam = due
        if push is not None:
            kicks = push.increments(A_now, h, substeps)
        if linear:
            x = Phi @ x + Gam @ u
            if push is not None:
                x += kicks[0]
        elif own:
            x = advance(t, x, u, h, substeps)
        else:
            hs = h / substeps
            for j in range(substeps):
                x = _rk4_step(plant.dynamics, t + j * hs, x, u, hs)
                if push is not None:
                    x += kicks[j]
    k += 1
    # k * h for every k, as each sample's time was computed
    T = np.arange(k) * h
    return SimulationResult(T, X[:k], U[:k], stages.names(k), Y[:k], None if G is None else G[:k])
