"""The rig's real-time loop: read the sensors, compute the feedforward, hold the voltages.

At every sample (1000 Hz on the rig) the loop reads the encoders and rate filters
(:mod:`.sensors`), evaluates the feedforward of Eq. 8.3 (:mod:`.feedforward`) on those
readings, adds the voltage noise, hands the plant these voltages to hold until the next sample
(:meth:`~.rig.FeedforwardPitchRig.hold`), and gives the controller ``[theta, theta_dot]``.
"""

from __future__ import annotations

import numpy as np

from .feedforward import feedforward_voltages
from .rig import FeedforwardPitchRig
from .sensors import RigSensors, VoltageNoise

__all__ = ["RealTimeLoop"]


class RealTimeLoop:
    """The ``measure(t, x) -> [theta, theta_dot]`` of one run on the rig.

    One object per run: it forgets the plant's held voltages when made, and its sensors and
    noise generator start afresh. With ``feedforward="true"`` the plant computes the
    feedforward itself and the loop holds only the noise.

    Parameters
    ----------
    plant : FeedforwardPitchRig
        The simulated rig; its settings switch the sensors, the noise and the feedforward, and
        it receives the held voltages.
    """

    def __init__(self, plant: FeedforwardPitchRig):
        self.plant = plant
        s = plant.settings
        self.sensors = RigSensors(s)
        self.noise = VoltageNoise(s.voltage_noise, s.noise_seed)
        self._measured_feedforward = s.feedforward == "measured"
        plant.release()

    def __call__(self, t: float, x) -> np.ndarray:
        """Run the sample at ``t``; return what the controller is given.

        Parameters
        ----------
        t : float
            Sample time (s), later than the previous one.
        x : array_like
            True state ``[theta, psi, theta_dot, psi_dot]`` of the plant.
        """
        r = self.sensors.read(t, x)
        n1, n2 = self.noise.draw()
        if self._measured_feedforward:
            f1, f2 = feedforward_voltages(self.plant.constants, r.theta, r.theta_dot, r.psi_dot)
            offset = (f1 + n1, f2 + n2)
        else:
            offset = (n1, n2)
        self.plant.hold(t, offset)
        return np.array([r.angle, r.theta_dot])
