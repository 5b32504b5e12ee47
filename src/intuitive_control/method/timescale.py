"""The time scale of the closed loop, and the settings and the run length that follow it.

The defaults of the windows and of the exploration (10 ms windows, sines up to 25 Hz, a
minute to certify a gain, a run of two minutes) suit loops whose slowest motion is of the
order of 0.1 to 1 rad/s. A plant in a time unit ``tau`` times longer has the same equations in
``t / tau``; to behave like the same plant in its own unit it needs windows ``tau`` times
longer, frequencies ``tau`` times lower and ``tau`` times as long to certify a gain and to
run. The controller is not told ``tau``. The closed loop it makes follows its reference model,
so the reference model's slowest mode (:func:`reference_rate`) is the loop's time scale: every
setting named in :attr:`~.settings.ControllerSettings.time_scaled` follows the factor
:func:`time_factor` (:func:`follow_time_scale`), and so does the run a simulation asks for
(:func:`run_length`). The factor is 1, and every default today's, for reference models whose
slowest mode is at least :data:`REFERENCE_RATE`.

The rate the stabilize stage's own windows show is not that time scale: while MRAC adapts on
a slow plant its gain and input are large and the loop moves 6 to 300 times faster than the
reference model (docs/method.md, "Time scales"), so that a slow plant and a lightly damped
fast one cannot be told apart from it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .settings import TIME_SCALED, ControllerSettings

__all__ = [
    "REFERENCE_RATE",
    "RUN_LENGTH",
    "TimeScale",
    "follow_time_scale",
    "reference_rate",
    "run_length",
    "time_factor",
]

#: Slowest mode, in rad/s, of the reference models the defaults are made for; a slower one
#: scales the settings of :attr:`~.settings.ControllerSettings.time_scaled` by the ratio.
REFERENCE_RATE = 0.01

#: The run, in seconds, that a loop at :data:`REFERENCE_RATE` or faster is given by default.
RUN_LENGTH = 120.0


def reference_rate(Am: np.ndarray) -> float:
    """The magnitude of the reference model's slowest mode, in rad/s.

    Parameters
    ----------
    Am : ndarray, shape (n, n)
        The reference model's state matrix.
    """
    return float(np.min(np.abs(np.linalg.eigvals(np.asarray(Am, dtype=float)))))


def time_factor(rate: float) -> float:
    """How many times slower than :data:`REFERENCE_RATE` a loop of ``rate`` rad/s is (at
    least 1; 1 when the rate is not a positive number).

    Parameters
    ----------
    rate : float
        A rate of :func:`reference_rate`.
    """
    if not (np.isfinite(rate) and rate > 0):
        return 1.0
    return max(1.0, REFERENCE_RATE / rate)


def run_length(factor: float) -> float:
    """Seconds of run a loop ``factor`` times slower than the defaults' needs:
    :data:`RUN_LENGTH` times ``factor``.

    Parameters
    ----------
    factor : float
        A factor of :func:`time_factor`.
    """
    return RUN_LENGTH * factor


def follow_time_scale(settings: ControllerSettings, factor: float) -> ControllerSettings:
    """``settings`` with every field of its ``time_scaled`` list scaled by ``factor``.

    Windows and the time to certify a gain are multiplied by ``factor``, the exploration's
    largest frequency divided by it (:data:`~.settings.TIME_SCALED`); fields the user gave
    are not in ``time_scaled`` and keep their value.

    Parameters
    ----------
    settings : ControllerSettings
        The settings as given.
    factor : float
        A factor of :func:`time_factor`.
    """
    if factor == 1.0 or not settings.time_scaled:
        return settings
    tables: dict[str, dict] = {}
    for name in settings.time_scaled:
        table, key = name.split(".")
        value = getattr(getattr(settings, table), key)
        tables.setdefault(table, {})[key] = value * factor ** TIME_SCALED[name]
    return replace(settings, **{t: replace(getattr(settings, t), **kw) for t, kw in tables.items()})


@dataclass(frozen=True)
class TimeScale:
    """The time scale of a controller's loop and the settings it makes of the given ones.

    Parameters
    ----------
    rate : float
        The reference model's slowest mode in rad/s (:func:`reference_rate`).
    factor : float
        How many times slower than the defaults' loops that is (:func:`time_factor`).
    settings : ControllerSettings
        The settings the controller runs with (:func:`follow_time_scale`).
    """

    rate: float
    factor: float
    settings: ControllerSettings

    @classmethod
    def of(cls, settings: ControllerSettings, Am: np.ndarray) -> TimeScale:
        """The time scale of the reference model ``Am`` and ``settings`` scaled to it.

        Parameters
        ----------
        settings : ControllerSettings
            The settings as given.
        Am : ndarray, shape (n, n)
            The reference model's state matrix.
        """
        rate = reference_rate(Am)
        factor = time_factor(rate)
        return cls(rate, factor, follow_time_scale(settings, factor))

    @property
    def run_length(self) -> float:
        """Seconds of run the loop needs (:func:`run_length`)."""
        return run_length(self.factor)

    @property
    def note(self) -> str:
        """What the time scale changed, for the controller's first event (empty when
        nothing)."""
        if self.factor == 1.0:
            return ""
        s = self.settings
        return (
            f"; the reference model's slowest mode, {self.rate:.3g} rad/s, is "
            f"{self.factor:.3g} times slower than the defaults are made for: windows of "
            f"{s.optimize.window:.3g} s, exploration up to {s.excitation.max_frequency:.3g} Hz, "
            f"exit tests every {s.stabilize.check_interval:.3g} s, "
            f"{s.stabilize.max_time:.4g} s to certify a gain, a run of {self.run_length:.4g} s"
        )
