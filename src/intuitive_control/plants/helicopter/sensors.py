"""What the rig's electronics add between the rigid body and its real-time loop.

* :class:`Encoders`: both angles rounded to encoder counts;
* :class:`RateFilter`: the pitch and yaw rates synthesized from the measured angles by the
  second-order filter of seed Eq. 8.1, ``theta_dot_f = omega_f^2 s / (s^2 + 2 zeta_f omega_f s
  + omega_f^2) theta``, integrated by forward Euler over each sample interval;
* :class:`RigSensors`: both, as the settings of a :class:`~.rig.RigSettings` switch them;
* :class:`VoltageNoise`: white noise on the motor voltages (thrust ripple and the other
  extraneous disturbances of a real rig), drawn once per sample from a
  ``numpy.random.SeedSequence``.

Each object carries the state of one run (filter states, noise generator). Nothing here
computes control; the loop that turns readings into voltages is :class:`~.loop.RealTimeLoop`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ...checks import ConfigError
from .rig import RigSettings

__all__ = ["Encoders", "RateFilter", "RigSensors", "SensorReading", "VoltageNoise"]


class Encoders:
    """Quantization of the pitch and yaw angles to the nearest encoder count.

    Parameters
    ----------
    counts_pitch, counts_yaw : int
        Encoder counts per revolution of the pitch and yaw axes.
    """

    def __init__(self, counts_pitch: int, counts_yaw: int):
        self.resolution = (2 * math.pi / counts_pitch, 2 * math.pi / counts_yaw)

    def read(self, theta: float, psi: float) -> tuple[float, float]:
        """The angles ``(theta, psi)`` (rad) as the encoders count them (rad).

        Parameters
        ----------
        theta, psi : float
            True pitch and yaw (rad).
        """
        q_p, q_y = self.resolution
        try:  # round() of a float is an int, converted exactly in the product (the same float)
            return q_p * round(theta / q_p), q_y * round(psi / q_y)
        except (ValueError, OverflowError):  # a NaN or infinite angle
            return q_p * _nearest(theta / q_p), q_y * _nearest(psi / q_y)


def _nearest(counts: float) -> float:
    """``counts`` rounded half to even (``np.round``'s rule), on floats; a NaN or infinite
    state passes on to the controller's supervisor instead of raising."""
    return float(round(counts)) if math.isfinite(counts) else counts


class RateFilter:
    """The rate filters of Eq. 8.1 on pitch and yaw, one forward-Euler step per sample.

    The first sample sets the filters' angles to the measured ones at rest. Each later sample
    advances them over the interval since the previous one with the previous angles as input,
    so the filter has no direct feedthrough, like a discrete-time integrator on the rig.

    Parameters
    ----------
    frequency : float
        ``omega_f / (2 pi)`` (Hz).
    damping : float
        ``zeta_f``.
    """

    def __init__(self, frequency: float, damping: float):
        self.frequency = frequency
        self.damping = damping
        self._w = 2 * math.pi * frequency
        self._gains = (self._w * self._w, 2 * damping * self._w)  # omega_f^2, 2 zeta_f omega_f
        self._t = None
        self._states = None  # [theta_f, theta_f', psi_f, psi_f']
        self._inputs = None
        self._h_checked = 0.0

    def check_sample_rate(self, sample_rate: float) -> None:
        """Raise unless forward Euler of the filter is stable at ``sample_rate``.

        Parameters
        ----------
        sample_rate : float
            Samples per second (Hz).

        Raises
        ------
        ConfigError
            When ``|1 + h lambda| >= 1`` for a pole ``lambda`` of the filter and ``h =
            1/sample_rate``.
        """
        w = 2 * math.pi * self.frequency
        z = self.damping
        h = 1.0 / sample_rate
        roots = np.roots([1.0, 2 * z * w, w * w])
        if np.abs(1 + h * roots).max() >= 1:
            raise ConfigError(
                f"the rate filter ({self.frequency:g} Hz, damping {z:g}) integrated by "
                f"forward Euler is unstable at {sample_rate:g} Hz; lower the filter frequency "
                "or raise the sample rate"
            )

    def step(self, t: float, theta: float, psi: float) -> tuple[float, float, float]:
        """Advance to the sample at ``t`` and read the filter.

        Parameters
        ----------
        t : float
            Sample time (s), later than the previous one.
        theta, psi : float
            Measured pitch and yaw at ``t`` (rad).

        Returns
        -------
        tuple of float
            The filter's pitch (rad), pitch rate and yaw rate (rad/s).
        """
        if self._states is None:
            self._states = [theta, 0.0, psi, 0.0]
        else:
            h = t - self._t
            if not h > 0:
                raise ValueError(f"sample times must increase (got {t} after {self._t})")
            if h > self._h_checked * (1 + 1e-6):
                self.check_sample_rate(1.0 / h)  # a longer interval is the less stable one
                self._h_checked = h
            w2, c = self._gains
            th_in, ps_in = self._inputs
            pos, rate, pos_y, rate_y = self._states
            self._states = [
                pos + h * rate,
                rate + h * (w2 * (th_in - pos) - c * rate),
                pos_y + h * rate_y,
                rate_y + h * (w2 * (ps_in - pos_y) - c * rate_y),
            ]
        self._inputs = (theta, psi)
        self._t = t
        f = self._states
        return f[0], f[1], f[3]


class SensorReading(NamedTuple):
    """What the rig's sensors give at one sample.

    Attributes
    ----------
    theta : float
        Pitch from the encoder (rad).
    theta_dot, psi_dot : float
        Pitch and yaw rates from the rate filter, or the true rates without it (rad/s).
    angle : float
        The pitch given to the controller: the encoder's or the filter's (rad).
    """

    theta: float
    theta_dot: float
    psi_dot: float
    angle: float


class RigSensors:
    """The encoders and rate filters of one run, switched as ``settings`` says.

    Parameters
    ----------
    settings : RigSettings
        ``quantization``, ``counts_pitch``, ``counts_yaw``, ``rate_filter``,
        ``filter_frequency``, ``filter_damping`` and ``angle_source`` are used.
    """

    def __init__(self, settings: RigSettings):
        s = settings
        self.encoders = Encoders(s.counts_pitch, s.counts_yaw) if s.quantization else None
        self.rate_filter = (
            RateFilter(s.filter_frequency, s.filter_damping) if s.rate_filter else None
        )
        self._filter_angle = s.angle_source == "filter"

    def read(self, t: float, x) -> SensorReading:
        """Read the sensors at the sample ``t``.

        Parameters
        ----------
        t : float
            Sample time (s).
        x : array_like
            True state ``[theta, psi, theta_dot, psi_dot]`` of the rigid body.
        """
        th, ps, thd, psd = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
        return SensorReading(*self.sample(t, th, ps, thd, psd))

    def sample(
        self, t: float, theta: float, psi: float, theta_dot: float, psi_dot: float
    ) -> tuple[float, float, float, float]:
        """:meth:`read` of the true state's floats, as a plain tuple (the real-time loop's).

        Parameters
        ----------
        t : float
            Sample time (s).
        theta, psi : float
            True pitch and yaw (rad).
        theta_dot, psi_dot : float
            True pitch and yaw rates (rad/s).

        Returns
        -------
        tuple of float
            The fields of a :class:`SensorReading`, in its order.
        """
        th, ps = theta, psi
        if self.encoders is not None:
            th, ps = self.encoders.read(th, ps)
        if self.rate_filter is None:
            return th, theta_dot, psi_dot, th
        th_f, thd_f, psd_f = self.rate_filter.step(t, th, ps)
        return th, thd_f, psd_f, th_f if self._filter_angle else th


class VoltageNoise:
    """White noise on the pitch and yaw motor voltages, one draw per sample.

    Parameters
    ----------
    std : float
        Standard deviation (V); 0 draws nothing.
    seed : int
        Seed of the ``numpy.random.SeedSequence`` of the draws.
    """

    _BLOCK = 4096

    def __init__(self, std: float, seed: int):
        self.std = std
        self._rng = np.random.default_rng(np.random.SeedSequence(seed))
        self._block: list = []
        self._k = 0

    def draw(self) -> tuple[float, float]:
        """The noise ``(n_p, n_y)`` (V) of the next sample."""
        if self.std == 0:
            return (0.0, 0.0)
        if self._k >= len(self._block):
            self._block = self._rng.normal(0.0, self.std, (self._BLOCK, 2)).tolist()
            self._k = 0
        n_p, n_y = self._block[self._k]
        self._k += 1
        return n_p, n_y
