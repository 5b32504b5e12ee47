"""Flexible structures (COMPleib EB1, DLR1, NN16, CSE1 and FS)."""

from __future__ import annotations

import numpy as np

from .model import PublishedModel, matrix

__all__ = ["MODELS"]


def _beam(xi: float) -> tuple[np.ndarray, np.ndarray]:
    """COMPleib EB1/EB2: five modal coordinates ``s = 1..5`` of an Euler-Bernoulli beam,
    ``w = s^2``, blocks ``[[0, 1], [-w^2, -2 xi w]]``, one point force."""
    A = np.zeros((10, 10))
    for s in range(1, 6):
        w = float(s**2)
        i = 2 * (s - 1)
        A[i : i + 2, i : i + 2] = [[0.0, 1.0], [-(w**2), -2.0 * xi * w]]
    B = np.array([[0, 0.9877, 0, -0.309, 0, -0.891, 0, 0.5878, 0, 0.7071]], dtype=float).T
    return A, B


def _springs(length: int) -> tuple[np.ndarray, np.ndarray]:
    """COMPleib CSE1: ``length`` masses ``mu = 4`` in a chain of unit springs, damping
    ``delta = 4``, forces on the first and (negated) the last mass."""
    M, L = 4.0 * np.eye(length), 4.0 * np.eye(length)
    K = 2.0 * np.eye(length) - np.eye(length, k=1) - np.eye(length, k=-1)
    K[0, 0] = K[-1, -1] = 1.0
    D = np.zeros((length, 2))
    D[0, 0], D[-1, 1] = 1.0, -1.0
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((length, length)), np.eye(length)], [-Minv @ K, -Minv @ L]])
    B = np.vstack([np.zeros((length, 2)), Minv @ D])
    return A, B


def _satellite() -> tuple[np.ndarray, np.ndarray]:
    """COMPleib FS: rigid hub and one flexible mode, plus the integral of the hub angle."""
    M = np.array([[77511.0, 248.1], [248.1, 1.0]])
    D = np.diag([0.0, 0.002288])
    K = np.diag([0.0, 0.098696])
    Minv = np.linalg.inv(M)
    A = np.zeros((5, 5))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -Minv @ K
    A[2:4, 2:4] = -Minv @ D
    A[4, 0] = 1.0
    B = np.zeros((5, 1))
    B[2:4, 0] = Minv @ [1.0, 0.0]
    return A, B


_EB_A, _EB_B = _beam(0.01)
_CSE_A, _CSE_B = _springs(10)
_FS_A, _FS_B = _satellite()


#: The models of this module, in COMPleib's order.
MODELS = (
    PublishedModel(
        "EB1",
        "Euler-Bernoulli beam, five modes, damping ratio 0.01",
        "flexible structure",
        'J. C. Geromel and P. B. Gapski, "Synthesis of positive real H2 controllers", IEEE '
        "Transactions on Automatic Control 42(7), pp. 988-992, 1997",
        _EB_A,
        _EB_B,
    ),
    PublishedModel(
        "DLR1",
        "plate experiment for active vibration damping of large flexible space structures "
        "(reduced model)",
        "flexible structure",
        'J. Bals, "Aktive Schwingungsdaempfung flexibler Strukturen", Dissertation, '
        "Universitaet Karlsruhe, Fakultaet fuer Elektrotechnik, 1989",
        matrix(
            [
                [0, 0, 0, 0, 0, 1, 0, 0, 0, 0],
                [0, 0, 0, 0, 0, 0, 1, 0, 0, 0],
                [0, 0, 0, 0, 0, 0, 0, 1, 0, 0],
                [0, 0, 0, 0, 0, 0, 0, 0, 1, 0],
                [0, 0, 0, 0, 0, 0, 0, 0, 0, 1],
                [-8.4268, 0, 9.6557, 0, -5.083, -0.0253, 0, 0.0155, 0, -0.0112],
                [0, -20.2022, 0, 20.0736, 0, 0, -0.0244, 0, 0.0151, 0],
                [-23.9425, 0, -10.7354, 0, -147.0685, -0.0049, 0, -0.0359, 0, -0.0849],
                [0, 126.1547, 0, -132.8028, 0, 0, 0.0947, 0, -0.1089, 0],
                [-39.905, 0, 6.607, 0, -188.4411, -0.0247, 0, 0.0016, 0, -0.1368],
            ]
        ),
        matrix(
            [
                [0, 0],
                [0, 0],
                [0, 0],
                [0, 0],
                [0, 0],
                [-0.001, -0.001],
                [-0.0133, 0.0133],
                [0.048, 0.048],
                [-0.0516, 0.0516],
                [0.0213, 0.0213],
            ]
        ),
    ),
    PublishedModel(
        "NN16",
        "large space structure",
        "flexible structure",
        'A. J. Calise and D. D. Moerder, "Optimal output feedback design of systems with '
        'ill-conditioned dynamics", Automatica 21(3), pp. 271-276, 1985',
        matrix(
            [
                [0, 1, 0, 0, 0, 0, 0, 0],
                [-0.42, 0, 0, 0, 0, 0, 0, 0],
                [0, 0, 0, 1, 0, 0, 0, 0],
                [0, 0, -0.1849, 0, 0, 0, 0, 0],
                [0, 0, 0, 0, 0, 1, 0, 0],
                [0, 0, 0, 0, -4.41, 0, 0, 0],
                [0, 0, 0, 0, 0, 0, 0, 1],
                [0, 0, 0, 0, 0, 0, -4.84, 0],
            ]
        ),
        matrix(
            [
                [0, 0, 0, 0],
                [-0.92, -1.4, 0.92, -1.4],
                [0, 0, 0, 0],
                [0.65, 1.6, 0.65, -1.6],
                [0, 0, 0, 0],
                [1.4, -1, 1.4, 1],
                [0, 0, 0, 0],
                [2, -0.8, -2, -0.8],
            ]
        ),
    ),
    PublishedModel(
        "CSE1",
        "coupled spring experiment, ten masses",
        "flexible structure",
        'J. Abels and P. Benner, "CAREX - a collection of benchmark examples for '
        'continuous-time algebraic Riccati equations (version 2.0)", SLICOT Working Note '
        "1999-14, 1999, Example 4.3",
        _CSE_A,
        _CSE_B,
    ),
    PublishedModel(
        "FS",
        "flexible satellite",
        "flexible structure",
        'M. Buschek and A. J. Calise, "mu-controllers: mixed and fixed", Proceedings of the '
        "AIAA Guidance, Navigation and Control Conference, Baltimore, 1995",
        _FS_A,
        _FS_B,
    ),
)
