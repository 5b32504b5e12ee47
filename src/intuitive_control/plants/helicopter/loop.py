"""The rig's real-time loop: read the sensors, compute the feedforward, hold the voltages.

At every sample (1000 Hz on the rig) the loop reads the encoders and rate filters
(:mod:`.sensors`), evaluates the feedforward of Eq. 8.3 (:mod:`.feedforward`) on those
readings, adds the voltage noise, hands the plant these voltages to hold until the next sample
(:meth:`~.rig.FeedforwardPitchRig.hold`), and gives the controller ``[theta, theta_dot]``.
"""

from __future__ import annotations

import numpy as np

from .feedforward import feedforward_of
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
        self._feedforward = feedforward_of(plant.constants) if s.feedforward == "measured" else None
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
        th, ps, thd, psd = x.tolist() if isinstance(x, np.ndarray) else map(float, x)
        theta, theta_dot, psi_dot, angle = self.sensors.sample(t, th, ps, thd, psd)
        n1, n2 = self.noise.draw()
        if self._feedforward is not None:
            f1, f2 = self._feedforward(theta, theta_dot, psi_dot)
            self.plant.hold(t, (f1 + n1, f2 + n2))
        else:
            self.plant.hold(t, (n1, n2))
        return np.array((angle, theta_dot))
