"""The supervisor: screens every sample and bounds the state after the first hand-off.

* **Bad samples.** A sample that is NaN, infinite, or absurd (a norm beyond
  ``bad_sample_factor`` times the envelope: no state under a certified gain jumps that far in
  one sample) is not passed to the stages. The controller answers it with a safe input: the
  last certified gain applied to the last good sample, or zero before any gain is certified.
* **Envelope.** While stabilizing, the supervisor records the largest ``|x|``. From the first
  hand-off on, ``|x|`` beyond ``envelope`` times that peak means the gain in use is not safe;
  the controller switches at once to the last certified gain.
"""

from __future__ import annotations

import math

import numpy as np

from .settings import SupervisorSettings

__all__ = ["Supervisor"]


class Supervisor:
    """Sample screening and the state envelope.

    Parameters
    ----------
    settings : SupervisorSettings
        Envelope factor and bad-sample limits.
    m : int
        Number of inputs.

    Attributes
    ----------
    peak : float
        Largest ``|x|`` seen while stabilizing.
    envelope : float
        Largest ``|x|`` allowed after the first hand-off (infinite before any sample).
    explore_limit : float
        ``explore_fraction`` of it, beyond which the exploration is halved.
    limit : float
        ``bad_sample_factor`` times it: a sample ``|x|`` beyond it is absurd (infinite before
        any sample).
    """

    def __init__(self, settings: SupervisorSettings, m: int):
        self.settings = settings
        self.m = m
        self.peak = 0.0
        self.envelope = math.inf  # recomputed when the peak grows
        self.explore_limit = math.inf
        self.limit = math.inf  # |x| beyond which a sample is absurd
        self.bad_in_a_row = 0
        self.bad_total = 0
        self.x_good: np.ndarray | None = None
        self.K_safe: np.ndarray | None = None

    def screen(self, x: np.ndarray, xn: float) -> str:
        """Why the sample ``x`` is unusable, or ``""`` when it is fine.

        Parameters
        ----------
        x : ndarray
            Measured state.
        xn : float
            Its norm (computed once per sample by the caller).
        """
        if xn < self.limit:  # nearly every usable sample: one comparison (False for NaN)
            return ""
        if not math.isfinite(xn):
            return "the sample is not finite" if not np.all(np.isfinite(x)) else "|x| overflows"
        limit = self.limit
        if xn > limit:
            return f"|x| = {xn:.3g} jumped beyond {limit:.3g}, taken as a sensor fault"
        return ""

    def accept(self, x: np.ndarray) -> None:
        """Record a good sample.

        Parameters
        ----------
        x : ndarray
            Measured state that passed :meth:`screen`.
        """
        self.bad_in_a_row = 0
        self.x_good = x

    def reject(self) -> bool:
        """Count a bad sample; ``True`` once too many came in a row."""
        self.bad_in_a_row += 1
        self.bad_total += 1
        return self.bad_in_a_row >= self.settings.max_bad_samples

    def safe_input(self) -> np.ndarray:
        """The input held on a bad sample."""
        if self.K_safe is None or self.x_good is None:
            return np.zeros(self.m)
        return -self.K_safe @ self.x_good

    def watch_stabilizing(self, xn: float) -> None:
        """Widen the envelope with a sample ``|x|`` seen while stabilizing.

        Parameters
        ----------
        xn : float
            Norm of the sample.
        """
        if xn > self.peak:
            self.peak = xn
            self.envelope = self.settings.envelope * xn if xn > 0 else math.inf
            self.explore_limit = self.settings.explore_fraction * self.envelope
            self.limit = self.settings.bad_sample_factor * self.envelope

    def breached(self, xn: float) -> bool:
        """``True`` when ``|x| = xn`` lies beyond the envelope.

        Parameters
        ----------
        xn : float
            Norm of the sample.
        """
        return xn > self.envelope
