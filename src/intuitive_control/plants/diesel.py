"""The turbocharged diesel engine of Jiang & Jiang (2012, Automatica 48(10), Section 5)."""

from __future__ import annotations

import numpy as np

from .linear import LinearPlant

__all__ = ["DIESEL_A", "DIESEL_B", "DIESEL_Q", "DIESEL_X0", "diesel_engine"]

#: Linearized turbocharged diesel engine with exhaust gas recirculation, n = 6, m = 2. Its
#: open-loop modes range from -85 (about 12 ms) to -0.023 (about 43 s).
DIESEL_A = np.array(
    [
        [-0.4125, -0.0248, 0.0741, 0.0089, 0.0, 0.0],
        [101.5873, -7.2651, 2.7608, 2.8068, 0.0, 0.0],
        [0.0704, 0.0085, -0.0741, -0.0089, 0.0, 0.0200],
        [0.0878, 0.2672, 0.0, -0.3674, 0.0044, 0.3962],
        [-1.8414, 0.0990, 0.0, 0.0, -0.0343, -0.0330],
        [0.0, 0.0, 0.0, -359.0, 187.5364, -87.0316],
    ]
)
DIESEL_B = np.array(
    [
        [-0.0042, 0.0064],
        [-1.0360, 1.5849],
        [0.0042, 0.0],
        [0.1261, 0.0],
        [0.0, -0.0168],
        [0.0, 0.0],
    ]
)
#: The state weight of their example (``R = I``).
DIESEL_Q = np.diag([1.0, 1.0, 0.1, 0.1, 0.1, 0.1])
#: An initial state for simulations.
DIESEL_X0 = np.array([10.0, 2.0, 10.0, 2.0, -1.0, -2.0])


def diesel_engine() -> LinearPlant:
    """The turbocharged diesel engine of Jiang & Jiang (2012) (open-loop stable)."""
    return LinearPlant(DIESEL_A, DIESEL_B, name="turbocharged diesel engine")
