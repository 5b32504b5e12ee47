"""The Quanser 2-DOF helicopter of seed Ch. 8: nonlinear model, rig effects and pitch experiment.

The rigid body (seed Eq. 8.2), with ``x = [theta, psi, theta_dot, psi_dot]`` (pitch and yaw in
rad, nose up and counter-clockwise positive) and ``u = [V_p, V_y]`` (pitch and yaw motor
voltages)::

    (J_p + m l^2) theta''       = K_pp V_p + K_py V_y - B_p theta'
                                  - m l^2 psi'^2 sin(theta) cos(theta) - m g l cos(theta)
    (J_y + m l^2 cos^2 theta) psi'' = K_yp V_p + K_yy V_y - B_y psi'
                                  + m l^2 theta' psi' sin(theta) cos(theta)

The feedforward of Eq. 8.3 cancels gravity and the coupling terms, ``u = u_ff + [v1, 0]``, and
leaves the reduced pitch model of Eq. 8.4 for the state ``[theta, theta_dot]`` and the input
``v1``::

    A = [[0, 1], [0, -B_p / (J_p + m l^2)]],   B = [[0], [K_pp / (J_p + m l^2)]]

What the rig adds, each switchable (see :class:`RigSettings` and ``docs/helicopter.md``):

* encoder quantization of both angles;
* pitch and yaw rates synthesized from the measured angles by the second-order filter of
  Eq. 8.1, integrated by forward Euler at the controller's sample rate (1000 Hz on the rig);
* the feedforward computed from what the rig measures and held over each sample;
* motor voltage limits;
* hard stops of the pitch axis at +-40 deg;
* white noise on the motor voltages (thrust ripple and the other extraneous disturbances of a
  real rig), drawn from a ``numpy.random.SeedSequence``.

The simulated plant, :class:`FeedforwardPitchRig`, takes the controller's ``v1`` and applies
``u_ff + [v1, 0]`` itself. The measurement, :class:`RigMeasurement`, is a fresh stateful object
per run (encoder, filter, noise); it hands the feedforward it computed from its measurements to
the plant for the coming sample interval, as the real-time loop does.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, fields

import numpy as np

from ...checks import ConfigError
from ..linear import LinearPlant

__all__ = [
    "GRAVITY",
    "HelicopterConstants",
    "quanser_constants",
    "published_constants",
    "RigSettings",
    "Helicopter2DOF",
    "FeedforwardPitchRig",
    "RigMeasurement",
]

#: Gravitational acceleration used by Quanser's model files (m/s^2).
GRAVITY = 9.81


@dataclass(frozen=True)
class HelicopterConstants:
    """Physical constants of Eq. 8.2 (SI units).

    Parameters
    ----------
    m : float
        Mass of the moving body about the pitch axis (kg).
    l_cm : float
        Distance of its centre of mass from the pitch axis (m).
    J_eq_p, J_eq_y : float
        Equivalent moments of inertia about the pitch and yaw axes (kg m^2), without the
        ``m l^2`` terms, which Eq. 8.2 adds.
    B_p, B_y : float
        Viscous damping about the pitch and yaw axes (N m s/rad).
    K_pp, K_py, K_yp, K_yy : float
        Thrust-torque constants (N m/V): ``K_ab`` is the torque about axis ``a`` per volt on
        motor ``b`` (``p`` pitch, ``y`` yaw).
    g : float
        Gravitational acceleration (m/s^2).
    """

    m: float
    l_cm: float
    J_eq_p: float
    J_eq_y: float
    B_p: float
    B_y: float
    K_pp: float
    K_py: float
    K_yp: float
    K_yy: float
    g: float = GRAVITY

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"helicopter constant {f.name} must be a number")
            if not math.isfinite(value):
                raise ConfigError(f"helicopter constant {f.name} must be finite")
            object.__setattr__(self, f.name, float(value))
        for name in ("m", "l_cm", "J_eq_p", "J_eq_y", "K_pp", "K_yy", "g"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"helicopter constant {name} must be > 0")
        for name in ("B_p", "B_y"):
            if getattr(self, name) < 0:
                raise ConfigError(f"helicopter constant {name} must be >= 0")
        if abs(self.K_pp * self.K_yy - self.K_py * self.K_yp) <= 1e-12:
            raise ConfigError("the thrust-torque matrix [[K_pp, K_py], [K_yp, K_yy]] is singular")

    @property
    def ml2(self) -> float:
        """``m l_cm^2`` (kg m^2)."""
        return self.m * self.l_cm**2

    @property
    def J_pitch(self) -> float:
        """Pitch inertia of Eq. 8.2, ``J_eq_p + m l_cm^2``."""
        return self.J_eq_p + self.ml2

    def J_yaw(self, theta: float) -> float:
        """Yaw inertia of Eq. 8.2 at pitch ``theta``, ``J_eq_y + m l_cm^2 cos^2(theta)``."""
        return self.J_eq_y + self.ml2 * math.cos(theta) ** 2

    @property
    def torque_matrix(self) -> np.ndarray:
        """``[[K_pp, K_py], [K_yp, K_yy]]``: torques per motor voltage."""
        return np.array([[self.K_pp, self.K_py], [self.K_yp, self.K_yy]])

    def pitch_model(self) -> LinearPlant:
        """The reduced pitch model of Eq. 8.4 as a :class:`LinearPlant`."""
        a = self.B_p / self.J_pitch
        b = self.K_pp / self.J_pitch
        return LinearPlant([[0.0, 1.0], [0.0, -a]], [[0.0], [b]], name="2-DOF helicopter pitch")

    def feedforward(self, theta: float, theta_dot: float, psi_dot: float) -> tuple[float, float]:
        """Feedforward voltages ``u_ff`` of Eq. 8.3 at the given (measured) angles and rates."""
        s, c = math.sin(theta), math.cos(theta)
        ml2sc = self.m * self.l_cm * self.l_cm * s * c
        tau_p = ml2sc * psi_dot * psi_dot + self.m * self.g * self.l_cm * c
        tau_y = -ml2sc * theta_dot * psi_dot
        K_pp, K_py, K_yp, K_yy = self.K_pp, self.K_py, self.K_yp, self.K_yy
        det = K_pp * K_yy - K_py * K_yp
        return ((K_yy * tau_p - K_py * tau_y) / det, (-K_yp * tau_p + K_pp * tau_y) / det)


def quanser_constants() -> HelicopterConstants:
    """Constants of the Quanser 2-DOF helicopter from the component data of its setup file.

    Quanser's model file for the rig (``setup_heli_2d_configuration.m``, 2006) derives the
    constants from measured parts; evaluated without rounding they give ``J_eq_p = 0.038431``,
    ``l_cm = 0.185670``, ``K_pp = 0.204133``, ``K_yy = 0.071988``, ``K_py = 0.0068125``,
    ``K_yp = 0.021928``, ``J_eq_y = 0.043152`` and reproduce the seed's Eq. 8.4,
    ``B_p/(J_eq_p + m l^2) = 9.2751`` and ``K_pp/(J_eq_p + m l^2) = 2.3667``. The rounded table
    of the manual (:func:`published_constants`) gives 9.2602 and 2.3613 instead.
    """
    inch = 0.0254
    # motor current-torque constants (N m/A) over armature resistances (ohm): cross torques
    K_yp = 0.0182 / 0.83
    K_py = 0.0109 / 1.60
    m_heli = 1.3872  # moving mass about the pitch axis (kg)
    m_heli_yoke = 1.421  # with the yoke, moving about the yaw axis (kg)
    r_p = 7.75 * inch  # pitch axis to the front (pitch) motor (m)
    r_y = (6 + 5 / 8) * inch  # pitch axis to the back (yaw) motor (m)
    K_pp = 5 * 0.2074 * r_p  # thrust constant (N/V) times lever arm
    K_yy = 3 * 0.1426 * r_y
    m_motor_p, m_motor_y = 0.292, 0.128
    m_shield = 0.143 + 0.024  # guard and propeller (kg)
    m_props = m_motor_p + m_motor_y + 2 * m_shield
    l_cm = ((m_motor_p + m_shield) * r_p + (m_motor_y + m_shield) * r_y) / m_props
    L_body = 19 * inch
    m_shaft, L_shaft = 0.151, 11 * inch
    J_m_p, J_m_y = 1.91e-6, 1.374e-4  # motor rotors
    J_body_p = (m_heli - m_props) * L_body**2 / 12
    J_body_y = (m_heli_yoke - m_props) * L_body**2 / 12
    J_shaft = m_shaft * L_shaft**2 / 3
    J_front = (m_motor_p + m_shield) * r_p**2
    J_back = (m_motor_y + m_shield) * r_y**2
    return HelicopterConstants(
        m=m_heli,
        l_cm=l_cm,
        J_eq_p=J_m_p + J_body_p + J_front + J_back,
        J_eq_y=J_m_y + J_body_y + J_front + J_back + J_shaft,
        B_p=0.8,
        B_y=0.318,
        K_pp=K_pp,
        K_py=K_py,
        K_yp=K_yp,
        K_yy=K_yy,
    )


def published_constants() -> HelicopterConstants:
    """The rounded table of Quanser's manual (gives ``B_p/J = 9.260``, not the seed's 9.2751)."""
    return HelicopterConstants(
        m=1.3872,
        l_cm=0.186,
        J_eq_p=0.0384,
        J_eq_y=0.0432,
        B_p=0.8,
        B_y=0.318,
        K_pp=0.204,
        K_py=0.0068,
        K_yp=0.0219,
        K_yy=0.072,
    )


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

    def check_sample_rate(self, sample_rate: float) -> None:
        """Raise unless forward Euler of the rate filter is stable at ``sample_rate`` (Hz)."""
        if not self.rate_filter:
            return
        w = 2 * math.pi * self.filter_frequency
        z = self.filter_damping
        h = 1.0 / sample_rate
        roots = np.roots([1.0, 2 * z * w, w * w])
        if np.abs(1 + h * roots).max() >= 1:
            raise ConfigError(
                f"the rate filter ({self.filter_frequency:g} Hz, damping {z:g}) integrated by "
                f"forward Euler is unstable at {sample_rate:g} Hz; lower the filter frequency "
                "or raise the sample rate"
            )


class Helicopter2DOF:
    """The rigid body of Eq. 8.2 with the motor voltages as inputs (no feedforward).

    Parameters
    ----------
    constants : HelicopterConstants, optional
        Physical constants; :func:`quanser_constants` by default.
    voltage_limits : tuple of float or None
        ``(pitch, yaw)`` saturation of the voltages (V); ``None`` for none.
    pitch_limit : float or None
        Hard stops at ``+-pitch_limit`` (rad); ``None`` for none.
    stop_frequency, stop_damping : float
        Contact natural frequency (Hz) and damping ratio of the stops.
    """

    n_states = 4
    n_inputs = 2
    is_linear = False

    def __init__(
        self,
        constants: HelicopterConstants | None = None,
        *,
        voltage_limits: tuple[float, float] | None = None,
        pitch_limit: float | None = None,
        stop_frequency: float = 50.0,
        stop_damping: float = 1.0,
    ):
        self.constants = constants or quanser_constants()
        self.voltage_limits = None if voltage_limits is None else tuple(map(float, voltage_limits))
        self.pitch_limit = None if pitch_limit is None else float(pitch_limit)
        c = self.constants
        w = 2 * math.pi * stop_frequency
        self._stop_k = c.J_pitch * w * w
        self._stop_c = 2 * stop_damping * c.J_pitch * w
        self._k = (
            c.K_pp,
            c.K_py,
            c.K_yp,
            c.K_yy,
            c.B_p,
            c.B_y,
            c.ml2,
            c.m * c.g * c.l_cm,
            c.J_pitch,
            c.J_eq_y,
        )

    def _derivative(self, x, Vp: float, Vy: float) -> np.ndarray:
        K_pp, K_py, K_yp, K_yy, B_p, B_y, ml2, mgl, J_p, J_y = self._k
        th, _, thd, psd = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
        if self.voltage_limits is not None:
            lp, ly = self.voltage_limits
            Vp = -lp if Vp < -lp else (lp if Vp > lp else Vp)
            Vy = -ly if Vy < -ly else (ly if Vy > ly else Vy)
        s, co = math.sin(th), math.cos(th)
        tau_p = K_pp * Vp + K_py * Vy - B_p * thd - ml2 * psd * psd * s * co - mgl * co
        lim = self.pitch_limit
        if lim is not None:
            if th > lim:
                tau_p += min(0.0, -self._stop_k * (th - lim) - self._stop_c * thd)
            elif th < -lim:
                tau_p += max(0.0, -self._stop_k * (th + lim) - self._stop_c * thd)
        tau_y = K_yp * Vp + K_yy * Vy - B_y * psd + ml2 * thd * psd * s * co
        return np.array([thd, psd, tau_p / J_p, tau_y / (J_y + ml2 * co * co)])

    def dynamics(self, t: float, x, u) -> np.ndarray:
        """State derivative for the motor voltages ``u = [V_p, V_y]``."""
        return self._derivative(x, float(u[0]), float(u[1]))


class _HeldVoltages(threading.local):
    """The voltages the rig's real-time loop holds over the current sample (per thread)."""

    t: float | None = None
    offset: tuple[float, float] = (0.0, 0.0)


class FeedforwardPitchRig(Helicopter2DOF):
    """The rig as the pitch controller drives it: input ``v1``, voltages ``u_ff + [v1, 0]``.

    With ``feedforward="true"`` the feedforward of Eq. 8.3 is evaluated continuously from the
    true state (the pitch dynamics are then exactly Eq. 8.4 when no limit or stop is active).
    With ``feedforward="measured"`` it is what a :class:`RigMeasurement` computed from its
    measurements at the last sample (plus voltage noise), held until the next sample; that
    measurement must be the ``measure`` of the run.

    Parameters
    ----------
    constants : HelicopterConstants
        Physical constants.
    settings : RigSettings
        Limits, stops and the kind of feedforward (measurement effects are used by
        :class:`RigMeasurement`).
    """

    n_inputs = 1
    #: Plant states the controller's state ``[theta, theta_dot]`` measures, and their names.
    measured_states = (0, 2)
    measured_names = ("pitch [rad]", "pitch rate [rad/s]")
    input_names = ("v1 (pitch voltage beyond the feedforward) [V]",)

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

    def __getstate__(self):
        return {"constants": self.constants, "settings": self.settings}

    def __setstate__(self, state):
        self.__init__(state["constants"], state["settings"])

    def hold(self, t: float, offset: tuple[float, float]) -> None:
        """Hold the voltages ``offset`` (added to ``[v1, 0]``) from the sample at ``t`` on."""
        self._held.t = float(t)
        self._held.offset = (float(offset[0]), float(offset[1]))

    def release(self) -> None:
        """Forget the held voltages (a new run starts)."""
        self._held.t = None
        self._held.offset = (0.0, 0.0)

    def voltages(self, t: float, x, v1: float) -> tuple[float, float]:
        """Motor voltages ``(V_p, V_y)`` before saturation at time ``t`` for the input ``v1``."""
        o1, o2 = self._offset(t)
        if self._true_ff:
            f1, f2 = self.constants.feedforward(float(x[0]), float(x[2]), float(x[3]))
            o1, o2 = o1 + f1, o2 + f2
        return v1 + o1, o2

    def _offset(self, t: float) -> tuple[float, float]:
        held = self._held
        if held.t is None:
            if self.settings.feedforward == "measured":
                raise RuntimeError(
                    "the feedforward is computed from measurements: simulate this plant with "
                    "measure=RigMeasurement(plant) (the scenario's measure factory)"
                )
            return (0.0, 0.0)
        if t < held.t - 1e-9:
            raise RuntimeError(
                f"held voltages are from t = {held.t:.6g} s but the plant is at t = {t:.6g} s: "
                "each run needs a fresh RigMeasurement"
            )
        return held.offset

    def dynamics(self, t: float, x, u) -> np.ndarray:
        """State derivative for the controller's input ``u = [v1]``."""
        Vp, Vy = self.voltages(t, x, float(u[0]))
        return self._derivative(x, Vp, Vy)


class RigMeasurement:
    """What the rig's controller sees: ``measure(t, x) -> [theta, theta_dot]``.

    One object per run. At every sample it quantizes the angles (encoders), advances the rate
    filters of Eq. 8.1 by one forward-Euler step over the interval since the previous sample and
    reads the synthesized rates, computes the feedforward of Eq. 8.3 from these measurements
    (``feedforward="measured"``), draws the voltage noise, and hands the plant the voltages to
    hold until the next sample.

    Parameters
    ----------
    plant : FeedforwardPitchRig
        The simulated rig (receives the held voltages).
    record : bool
        Keep a log of the measurements and held voltages (:attr:`log`).
    """

    _NOISE_BLOCK = 4096

    def __init__(self, plant: FeedforwardPitchRig, *, record: bool = False):
        self.plant = plant
        self.settings = s = plant.settings
        self._q = (2 * math.pi / s.counts_pitch, 2 * math.pi / s.counts_yaw)
        self._w = 2 * math.pi * s.filter_frequency
        self._z = s.filter_damping
        self._rng = np.random.default_rng(np.random.SeedSequence(s.noise_seed))
        self._noise = np.empty((0, 2))
        self._k_noise = 0
        self._t = None
        self._filters = None  # [theta_f, theta_f', psi_f, psi_f']
        self._inputs = None
        self._h_checked = 0.0
        self.record = record
        self.log: dict[str, list] = {"t": [], "y": [], "psi_dot": [], "offset": []}
        plant.release()

    def _quantize(self, angle: float, q: float) -> float:
        return q * round(angle / q) if self.settings.quantization else angle

    def _draw_noise(self) -> tuple[float, float]:
        if self.settings.voltage_noise == 0:
            return (0.0, 0.0)
        if self._k_noise >= len(self._noise):
            self._noise = self._rng.normal(0.0, self.settings.voltage_noise, (self._NOISE_BLOCK, 2))
            self._k_noise = 0
        n = self._noise[self._k_noise]
        self._k_noise += 1
        return float(n[0]), float(n[1])

    def __call__(self, t: float, x) -> np.ndarray:
        s = self.settings
        th, ps, thd, psd = np.asarray(x, dtype=float).tolist()
        th_m = self._quantize(th, self._q[0])
        ps_m = self._quantize(ps, self._q[1])
        if s.rate_filter:
            if self._filters is None:
                self._filters = [th_m, 0.0, ps_m, 0.0]
            else:
                h = t - self._t
                if not h > 0:
                    raise ValueError(f"sample times must increase (got {t} after {self._t})")
                if h > self._h_checked * (1 + 1e-6):
                    s.check_sample_rate(1.0 / h)  # a longer interval is the less stable one
                    self._h_checked = h
                w2, c = self._w * self._w, 2 * self._z * self._w
                f = self._filters
                for i, angle in ((0, self._inputs[0]), (2, self._inputs[1])):
                    pos, rate = f[i], f[i + 1]
                    f[i] = pos + h * rate
                    f[i + 1] = rate + h * (w2 * (angle - pos) - c * rate)
            self._inputs = (th_m, ps_m)
            thd_m, psd_m = self._filters[1], self._filters[3]
            angle = th_m if s.angle_source == "encoder" else self._filters[0]
        else:
            thd_m, psd_m, angle = thd, psd, th_m
        self._t = t
        n1, n2 = self._draw_noise()
        if s.feedforward == "measured":
            f1, f2 = self.plant.constants.feedforward(th_m, thd_m, psd_m)
            offset = (f1 + n1, f2 + n2)
        else:
            offset = (n1, n2)
        self.plant.hold(t, offset)
        y = np.array([angle, thd_m])
        if self.record:
            self.log["t"].append(t)
            self.log["y"].append(y.copy())
            self.log["psi_dot"].append(psd_m)
            self.log["offset"].append(offset)
        return y
