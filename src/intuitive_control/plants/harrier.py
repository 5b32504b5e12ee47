"""The Harrier AV-8B lateral model near hover of the seed (Sec. 3.7)."""

from __future__ import annotations

import numpy as np

from .linear import LinearPlant

__all__ = ["HARRIER_A", "HARRIER_B", "harrier"]

#: Harrier AV-8B lateral dynamics near hover (50 ft/s, 50 ft), seed Sec. 3.7.
#: States: lateral velocity v [ft/s], roll rate p [deg/s], yaw rate r [deg/s], roll phi [deg].
#: Inputs: aileron and rudder deflections.
HARRIER_A = np.array(
    [
        [-0.0283, 0.1823, -0.8588, 0.5493],
        [0.0414, -0.6662, 0.2962, 0.0],
        [-0.1926, -0.0447, -0.0891, 0.0],
        [0.0, 1.0, 0.2125, 0.0],
    ]
)
HARRIER_B = np.array(
    [
        [-0.0199, 0.0934],
        [14.3070, 0.9224],
        [1.0060, -1.4070],
        [0.0, 0.0],
    ]
)


def harrier() -> LinearPlant:
    """The Harrier AV-8B lateral model of the seed (open-loop unstable)."""
    return LinearPlant(HARRIER_A, HARRIER_B, name="Harrier AV-8B lateral")
