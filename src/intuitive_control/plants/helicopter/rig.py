"""The rig as the pitch experiment drives it: limits, stops and the voltages held per sample.

:class:`RigSettings` switches every effect the rig adds to the rigid body of Eq. 8.2
(:mod:`.model`); see ``docs/helicopter.md``:

* encoder quantization of both angles and the rate filter of Eq. 8.1 (:mod:`.sensors`);
* the feedforward of Eq. 8.3 (:mod:`.feedforward`), computed from what the rig measures and
  held over each sample, or from the true state continuously;
* motor voltage limits;
* hard stops of the pitch axis at +-40 deg;
* white noise on the motor voltages.

The simulated plant, :class:`FeedforwardPitchRig`, takes the controller's ``v1`` and applies
``u_ff + [v1, 0]`` itself. With the measured feedforward, the rig's real-time loop
(:class:`~.loop.RealTimeLoop`, the run's ``measure``) hands it the voltages to hold until the
next sample.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from ...checks import ConfigError
from .feedforward import feedforward_of
from .model import Helicopter2DOF, HelicopterConstants

__all__ = ["RigSettings", "FeedforwardPitchRig"]


_FEEDFORWARD = ("measured", "true")
_ANGLE_SOURCES = ("encoder", "filter")


@dataclass(frozen=True)
class RigSettings:
    """What the rig does between the rigid body and the controller; every effect switchable.

    Parameters
    ----------
    quantization : bool
        Quantize the angles to encoder counts.
    counts_pitch, counts_yaw : int
        Encoder counts per revolution: 4096 and 8192 (1024- and 2048-line encoders in
        quadrature, Quanser's ``K_EC_P = 2 pi/4096``, ``K_EC_Y = 2 pi/8192``).
    rate_filter : bool
        Synthesize the rates with the filter of Eq. 8.1 (else the true rates are measured).
    filter_frequency : float
        ``omega_f / (2 pi)`` in Hz; 20 Hz as in Quanser's controller files.
    filter_damping : float
        ``zeta_f``; 0.85 as in Quanser's controller files.
    angle_source : {"encoder", "filter"}
        Which angle the controller is given: the encoder's, or the filter's first state.
    feedforward : {"measured", "true"}
        Compute ``u_ff`` of Eq. 8.3 from the measured angles and synthesized rates, held over
        each sample as on the rig, or from the true state continuously (exact linearization).
    voltage_limits : bool
        Saturate the motor voltages.
    max_voltage_pitch, max_voltage_yaw : float
        Saturation limits (V): 24 V and 15 V, the amplifiers of the pitch (UPM-24-05) and yaw
        (UPM-15-03) motors in Quanser's setup.
    hard_stops : bool
        Stop the pitch axis at ``+-pitch_limit``.
    pitch_limit_deg : float
        Pitch range (deg), 40 as in the seed.
    stop_frequency, stop_damping : float
        The stops are stiff one-sided spring-dampers acting on the pitch inertia: natural
        frequency (Hz) and damping ratio of the contact (nearly inelastic by default).
    voltage_noise : float
        Standard deviation (V) of white noise added to each motor voltage, drawn once per
        sample and held (0 switches it off).
    noise_seed : int
        Seed of the ``numpy.random.SeedSequence`` of that noise.
    """

    quantization: bool = True
    counts_pitch: int = 4096
    counts_yaw: int = 8192
    rate_filter: bool = True
    filter_frequency: float = 20.0
    filter_damping: float = 0.85
    angle_source: str = "encoder"
    feedforward: str = "measured"
    voltage_limits: bool = True
    max_voltage_pitch: float = 24.0
    max_voltage_yaw: float = 15.0
    hard_stops: bool = True
    pitch_limit_deg: float = 40.0
    stop_frequency: float = 50.0
    stop_damping: float = 1.0
    voltage_noise: float = 0.0
    noise_seed: int = 0

    def __post_init__(self):
        for name in ("counts_pitch", "counts_yaw"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1 count per revolution")
        if not self.filter_frequency > 0:
            raise ConfigError("the rate filter frequency must be > 0 Hz")
        if not self.filter_damping > 0:
            raise ConfigError("the rate filter damping must be > 0")
        if self.angle_source not in _ANGLE_SOURCES:
            raise ConfigError(f"angle_source must be one of {', '.join(_ANGLE_SOURCES)}")
        if self.feedforward not in _FEEDFORWARD:
            raise ConfigError(f"feedforward must be one of {', '.join(_FEEDFORWARD)}")
        if not (self.max_voltage_pitch > 0 and self.max_voltage_yaw > 0):
            raise ConfigError("voltage limits must be > 0 V")
        if not 0 < self.pitch_limit_deg < 90:
            raise ConfigError("the pitch limit must lie in (0, 90) degrees")
        if not (self.stop_frequency > 0 and self.stop_damping >= 0):
            raise ConfigError("the stop frequency must be > 0 Hz and its damping >= 0")
        if not (math.isfinite(self.voltage_noise) and self.voltage_noise >= 0):
            raise ConfigError("voltage_noise must be a finite number >= 0")
        if self.noise_seed < 0:
            raise ConfigError("noise_seed must be >= 0")

    @classmethod
    def ideal(cls) -> RigSettings:
        """Every effect off: exact angles and rates, exact linearization, no limits or noise."""
        return cls(
            quantization=False,
            rate_filter=False,
            feedforward="true",
            voltage_limits=False,
            hard_stops=False,
            voltage_noise=0.0,
        )


class _HeldVoltages(threading.local):
    """The voltages the rig's real-time loop holds over the current sample (per thread)."""

    t: float | None = None
    offset: tuple[float, float] = (0.0, 0.0)


class FeedforwardPitchRig(Helicopter2DOF):
    """The rig as the pitch controller drives it: input ``v1``, voltages ``u_ff + [v1, 0]``.

    With ``feedforward="true"`` the feedforward of Eq. 8.3 is evaluated continuously from the
    true state (the pitch dynamics are then exactly Eq. 8.4 when no limit or stop is active).
    With ``feedforward="measured"`` it is what a :class:`~.loop.RealTimeLoop` computed from its
    sensors' readings at the last sample (plus voltage noise), held until the next sample; that
    loop must be the ``measure`` of the run.

    Parameters
    ----------
    constants : HelicopterConstants
        Physical constants.
    settings : RigSettings
        Limits, stops and the kind of feedforward (measurement effects are used by
        :class:`~.loop.RealTimeLoop`).
    """

    n_inputs = 1
    #: Plant states the controller's state ``[theta, theta_dot]`` measures.
    measured_states = (0, 2)

    def __init__(
        self, constants: HelicopterConstants | None = None, settings: RigSettings | None = None
    ):
        self.settings = settings or RigSettings()
        s = self.settings
        super().__init__(
            constants,
            voltage_limits=((s.max_voltage_pitch, s.max_voltage_yaw) if s.voltage_limits else None),
            pitch_limit=math.radians(s.pitch_limit_deg) if s.hard_stops else None,
            stop_frequency=s.stop_frequency,
            stop_damping=s.stop_damping,
        )
        self._held = _HeldVoltages()
        self._true_ff = self.settings.feedforward == "true"
        self._feedforward = feedforward_of(self.constants)

    def __getstate__(self):
        return {"constants": self.constants, "settings": self.settings}

    def __setstate__(self, state):
        self.__init__(state["constants"], state["settings"])

    def hold(self, t: float, offset: tuple[float, float]) -> None:
        """Hold the voltages ``offset`` (added to ``[v1, 0]``) from the sample at ``t`` on.

        Parameters
        ----------
        t : float
            Sample time (s).
        offset : tuple of float
            Pitch and yaw voltages (V): the measured feedforward and the noise.
        """
        self._held.t = float(t)
        self._held.offset = (float(offset[0]), float(offset[1]))

    def release(self) -> None:
        """Forget the held voltages (a new run starts)."""
        self._held.t = None
        self._held.offset = (0.0, 0.0)

    def voltages(self, t: float, x, v1: float) -> tuple[float, float]:
        """Motor voltages ``(V_p, V_y)`` before saturation at time ``t`` for the input ``v1``.

        Parameters
        ----------
        t : float
            Time (s), not before the sample of the held voltages.
        x : array_like
            State ``[theta, psi, theta_dot, psi_dot]``.
        v1 : float
            The controller's input (V).
        """
        o1, o2 = self._offset(t)
        if self._true_ff:
            f1, f2 = self._feedforward(float(x[0]), float(x[2]), float(x[3]))
            o1, o2 = o1 + f1, o2 + f2
        return v1 + o1, o2

    def _offset(self, t: float) -> tuple[float, float]:
        held = self._held
        if held.t is None:
            if self.settings.feedforward == "measured":
                raise RuntimeError(
                    "the feedforward is computed from measurements: simulate this plant with "
                    "measure=RealTimeLoop(plant) (the scenario's measure factory)"
                )
            return (0.0, 0.0)
        if t < held.t - 1e-9:
            raise RuntimeError(
                f"held voltages are from t = {held.t:.6g} s but the plant is at t = {t:.6g} s: "
                "each run needs a fresh RealTimeLoop"
            )
        return held.offset

    def dynamics(self, t: float, x, u) -> np.ndarray:
        """State derivative for the controller's input ``u = [v1]``.

        Parameters
        ----------
        t : float
            Time (s).
        x : array_like
            State ``[theta, psi, theta_dot, psi_dot]``.
        u : array_like
            ``[v1]`` (V).
        """
        Vp, Vy = self.voltages(t, x, float(u[0]))
        return self._derivative(x, Vp, Vy)

    def advance(self, t: float, x, u, h: float, substeps: int) -> np.ndarray:
        """The state ``h`` seconds after the sample at ``t`` under the input ``u = [v1]``.

        The same Runge-Kutta steps as :func:`~intuitive_control.sim.simulate.simulate` takes
        with :meth:`dynamics`, on floats, with the held voltages read once.

        Parameters
        ----------
        t : float
            Sample time (s) of ``x``.
        x : array_like
            State ``[theta, psi, theta_dot, psi_dot]``.
        u : array_like
            ``[v1]`` (V), held over the interval.
        h : float
            Length of the interval (s).
        substeps : int
            Fourth-order Runge-Kutta steps over the interval.
        """
        v1 = float(u[0])
        o1, o2 = self._offset(t)
        if not self._true_ff:
            return self._flow(x, self._under(v1 + o1, o2), h, substeps)
        feedforward, accelerations = self._feedforward, self._accelerations

        def exact(th, thd, psd):
            f1, f2 = feedforward(th, thd, psd)
            return accelerations(th, thd, psd, v1 + (o1 + f1), o2 + f2)

        return self._flow(x, exact, h, substeps)
