"""The rigid body of the Quanser 2-DOF helicopter (seed Eq. 8.2) and its physical constants.

With ``x = [theta, psi, theta_dot, psi_dot]`` (pitch and yaw in rad, nose up and
counter-clockwise positive) and ``u = [V_p, V_y]`` (pitch and yaw motor voltages)::

    (J_p + m l^2) theta''       = K_pp V_p + K_py V_y - B_p theta'
                                  - m l^2 psi'^2 sin(theta) cos(theta) - m g l cos(theta)
    (J_y + m l^2 cos^2 theta) psi'' = K_yp V_p + K_yy V_y - B_y psi'
                                  + m l^2 theta' psi' sin(theta) cos(theta)

Once the feedforward of Eq. 8.3 (:mod:`.feedforward`) cancels gravity and the coupling terms,
the pitch axis follows the reduced model of Eq. 8.4 for the state ``[theta, theta_dot]`` and the
input ``v1``, :meth:`HelicopterConstants.pitch_model`::

    A = [[0, 1], [0, -B_p / (J_p + m l^2)]],   B = [[0], [K_pp / (J_p + m l^2)]]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ...checks import ConfigError
from ..linear import LinearPlant

__all__ = [
    "GRAVITY",
    "HelicopterConstants",
    "quanser_constants",
    "published_constants",
    "Helicopter2DOF",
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

    def pitch_model(self) -> LinearPlant:
        """The reduced pitch model of Eq. 8.4 as a :class:`LinearPlant`."""
        a = self.B_p / self.J_pitch
        b = self.K_pp / self.J_pitch
        return LinearPlant([[0.0, 1.0], [0.0, -a]], [[0.0], [b]], name="2-DOF helicopter pitch")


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


def _held_voltages(k: tuple, limits, lim, stop_k: float, stop_c: float):
    """``under(Vp, Vy)``: the function ``(theta, theta', psi') -> (theta'', psi'')`` of Eq. 8.2
    on floats under the voltages ``Vp``, ``Vy`` held (saturated at ``limits``), with the
    voltages' torques computed once, not at every evaluation; ``k`` are the constants of
    :class:`Helicopter2DOF`, ``lim`` its stops (``None`` for none) and ``stop_k``, ``stop_c``
    their stiffness and damping."""
    K_pp, K_py, K_yp, K_yy, B_p, B_y, ml2, mgl, J_p, J_y = k
    sin, cos = math.sin, math.cos

    def under(Vp: float, Vy: float):
        if limits is not None:
            lp, ly = limits
            Vp = -lp if Vp < -lp else (lp if Vp > lp else Vp)
            Vy = -ly if Vy < -ly else (ly if Vy > ly else Vy)
        drive_p = K_pp * Vp + K_py * Vy
        drive_y = K_yp * Vp + K_yy * Vy

        def accelerations(th: float, thd: float, psd: float) -> tuple[float, float]:
            s, co = sin(th), cos(th)
            tau_p = drive_p - B_p * thd - ml2 * psd * psd * s * co - mgl * co
            if lim is not None:
                if th > lim:
                    tau_p += min(0.0, -stop_k * (th - lim) - stop_c * thd)
                elif th < -lim:
                    tau_p += max(0.0, -stop_k * (th + lim) - stop_c * thd)
            tau_y = drive_y - B_y * psd + ml2 * thd * psd * s * co
            return tau_p / J_p, tau_y / (J_y + ml2 * co * co)

        return accelerations

    return under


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
        self._under = _held_voltages(
            self._k, self.voltage_limits, self.pitch_limit, self._stop_k, self._stop_c
        )

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k != "_under"}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._under = _held_voltages(
            self._k, self.voltage_limits, self.pitch_limit, self._stop_k, self._stop_c
        )

    def _accelerations(
        self, th: float, thd: float, psd: float, Vp: float, Vy: float
    ) -> tuple[float, float]:
        """``(theta'', psi'')`` of Eq. 8.2 (floats) for voltages saturated at the limits."""
        return self._under(Vp, Vy)(th, thd, psd)

    def _derivative(self, x, Vp: float, Vy: float) -> np.ndarray:
        th, _, thd, psd = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
        thdd, psdd = self._accelerations(th, thd, psd, Vp, Vy)
        return np.array([thd, psd, thdd, psdd])

    def _flow(self, x, acc, h: float, substeps: int) -> np.ndarray:
        """The state after ``h`` seconds by ``substeps`` Runge-Kutta steps of Eq. 8.2.

        The arithmetic of :func:`~intuitive_control.sim.simulate.simulate`'s fourth-order
        Runge-Kutta step, operation for operation, on floats instead of arrays (a step of four
        states costs a few microseconds, not tens); ``acc(theta, theta_dot, psi_dot)`` gives
        ``(theta'', psi'')``.
        """
        th, ps, thd, psd = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
        hs = h / substeps
        half, sixth = hs / 2, hs / 6
        for _ in range(substeps):
            a1, b1 = acc(th, thd, psd)
            th2, thd2, psd2 = th + half * thd, thd + half * a1, psd + half * b1
            a2, b2 = acc(th2, thd2, psd2)
            th3, thd3, psd3 = th + half * thd2, thd + half * a2, psd + half * b2
            a3, b3 = acc(th3, thd3, psd3)
            th4, thd4, psd4 = th + hs * thd3, thd + hs * a3, psd + hs * b3
            a4, b4 = acc(th4, thd4, psd4)
            th, ps, thd, psd = (
                th + sixth * (thd + 2 * thd2 + 2 * thd3 + thd4),
                ps + sixth * (psd + 2 * psd2 + 2 * psd3 + psd4),
                thd + sixth * (a1 + 2 * a2 + 2 * a3 + a4),
                psd + sixth * (b1 + 2 * b2 + 2 * b3 + b4),
            )
        return np.array([th, ps, thd, psd])

    def dynamics(self, t: float, x, u) -> np.ndarray:
        """State derivative for the motor voltages ``u = [V_p, V_y]``.

        Parameters
        ----------
        t : float
            Time (s); the body is time-invariant.
        x : array_like
            State ``[theta, psi, theta_dot, psi_dot]``.
        u : array_like
            Motor voltages ``[V_p, V_y]`` (V), saturated at the voltage limits.
        """
        return self._derivative(x, float(u[0]), float(u[1]))

    def advance(self, t: float, x, u, h: float, substeps: int) -> np.ndarray:
        """The state ``h`` seconds after ``t`` under the voltages ``u`` held constant.

        Parameters
        ----------
        t : float
            Time (s) of ``x``; the body is time-invariant.
        x : array_like
            State ``[theta, psi, theta_dot, psi_dot]``.
        u : array_like
            Motor voltages ``[V_p, V_y]`` (V), held over the interval.
        h : float
            Length of the interval (s).
        substeps : int
            Fourth-order Runge-Kutta steps over the interval.
        """
        return self._flow(x, self._under(float(u[0]), float(u[1])), h, substeps)
