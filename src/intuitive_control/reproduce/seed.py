"""The seed dissertation's reported results as data, each with the line of the seed's text it
comes from.

The seed is the 2015 dissertation *Aspects of Intuitive Control Framework: Stabilize,
Optimize, and Identify*; line numbers refer to its plain-text copy (figures lost, equations and
tables kept). Only what the seed prints is here: stage times, the stabilizing gain
``K_hat(Ts)``, the Riccati solutions ``P_i*`` it computes, the learned ``P_i`` with the
Frobenius errors it states, ``K_N``, the identified ``A_hat``, ``B_hat``, ``J_hat`` and the
reach volume difference (Chs. 3-7); the helicopter's Table 8.1 with Eqs. 8.6-8.10 is in
:mod:`~.seed_helicopter`. Matrices are tuples of rows; gains of one input are rows (``K`` is
``m x n``), input matrices of one input are columns.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "CHAPTER_3",
    "CHAPTER_4",
    "CHAPTER_5",
    "CHAPTER_6",
    "CHAPTER_7",
    "Reported",
    "SeedLearning",
    "SeedReach",
]


@dataclass(frozen=True)
class Reported:
    """One number, vector or matrix the seed reports.

    Parameters
    ----------
    value : float or tuple of tuple of float
        What the seed prints (a matrix as a tuple of rows).
    line : int
        Line of the seed's text that prints it.
    error : float, optional
        The Frobenius error against the truth that the seed states for it, if it states one.
    error_line : int, optional
        Line of that statement.
    """

    value: float | tuple
    line: int
    error: float | None = None
    error_line: int | None = None


@dataclass(frozen=True)
class SeedLearning:
    """What the seed reports of one stabilize-optimize-identify simulation (Chs. 3-6).

    Parameters
    ----------
    section : str
        The seed's section of the results.
    stabilize_end : Reported
        When the stabilize stage ended (``Ts``), in seconds.
    phase_ends : tuple of Reported
        When each optimize phase ended, in seconds.
    K0 : Reported
        The stabilizing gain ``K_hat(Ts)``.
    poles : Reported, optional
        The closed-loop eigenvalues the seed gives for ``K_hat(Ts)``, as ``(real, imag)``
        pairs.
    P_star : tuple of Reported
        The Riccati solutions ``P_i*`` the seed computed for each phase's weights.
    P : tuple of Reported
        The learned ``P_i,N_i``, with the errors the seed states.
    K : tuple of Reported
        The learned gains ``K_i,N_i`` (printed for the rigid body only).
    A : Reported, optional
        The identified ``A_hat``.
    B : Reported, optional
        The identified ``B_hat``.
    J : Reported, optional
        The identified inertia ``J_hat`` (rigid body).
    """

    section: str
    stabilize_end: Reported
    phase_ends: tuple[Reported, ...]
    K0: Reported
    poles: Reported | None
    P_star: tuple[Reported, ...]
    P: tuple[Reported, ...]
    K: tuple[Reported, ...] = ()
    A: Reported | None = None
    B: Reported | None = None
    J: Reported | None = None


@dataclass(frozen=True)
class SeedReach:
    """What the seed reports of its reach sets (Ch. 7).

    Parameters
    ----------
    section : str
        The seed's section of the results.
    volume_difference_percent : Reported
        Generalized volume of the identified model's set against the known model's, in %.
    settings_line : int
        Line that states the initial set, horizon and input bounds.
    """

    section: str
    volume_difference_percent: Reported
    settings_line: int


#: ``P_1*`` of the Harrier for ``Q = I, R = I``, as printed in Chs. 3 and 4.
_HARRIER_P1_STAR = (
    (1.4416, 0.0726, -0.5330, 0.3965),
    (0.0726, 0.0770, -0.0604, 0.0894),
    (-0.5330, -0.0604, 0.8477, -0.1021),
    (0.3965, 0.0894, -0.1021, 1.2013),
)
#: ``P_2*`` of the Harrier for ``Q = 4 I, R = 0.5 I``, as printed in Chs. 3 and 4.
_HARRIER_P2_STAR = (
    (4.6058, 0.0843, -0.5592, 1.2426),
    (0.0843, 0.1040, -0.0614, 0.1173),
    (-0.5592, -0.0614, 1.0102, -0.0401),
    (1.2426, 0.1173, -0.0401, 4.5084),
)

#: Ch. 3, Sec. 3.7: the Harrier AV-8B, A unknown, B known; on-policy iteration.
CHAPTER_3 = SeedLearning(
    section="3.7",
    stabilize_end=Reported(1.0, 465),
    phase_ends=(Reported(4.0, 485), Reported(8.0, 494)),
    K0=Reported(
        (
            (0.0018, -0.9143, -0.1214, -1.5473),
            (-0.4591, -1.0369, 1.4956, -0.0078),
        ),
        478,
    ),
    poles=Reported(((-13.01, 0.0), (-0.21, 0.0), (-1.93, 0.74), (-1.93, -0.74)), 476),
    P_star=(Reported(_HARRIER_P1_STAR, 496), Reported(_HARRIER_P2_STAR, 510)),
    P=(
        Reported(
            (
                (1.4422, 0.0726, -0.5334, 0.3967),
                (0.0726, 0.0770, -0.0604, 0.0895),
                (-0.5334, -0.0604, 0.8478, -0.1024),
                (0.3967, 0.0895, -0.1024, 1.2013),
            ),
            498,
            error=1e-3,
            error_line=500,
        ),
        Reported(
            (
                (4.6059, 0.0843, -0.5592, 1.2426),
                (0.0843, 0.1040, -0.0614, 0.1173),
                (-0.5592, -0.0614, 1.0102, -0.0401),
                (1.2426, 0.1173, -0.0401, 4.5084),
            ),
            511,
            error=7e-5,
            error_line=507,
        ),
    ),
    A=Reported(
        (
            (-0.0247, 0.1823, -0.8583, 0.5640),
            (0.0757, -0.6620, 0.2608, -0.0016),
            (-0.1897, -0.0416, -0.0910, 0.0114),
            (-0.0142, 1.0001, 0.2123, -0.0038),
        ),
        516,
    ),
)

#: Ch. 4, Sec. 4.6: the Harrier AV-8B, A and B unknown; off-policy iteration.
CHAPTER_4 = SeedLearning(
    section="4.6",
    stabilize_end=Reported(2.0, 770),
    phase_ends=(Reported(2.4, 799), Reported(2.8, 808)),
    K0=Reported(
        (
            (0.0049, 2.1728, 0.3314, 3.1665),
            (0.2112, 0.5760, -1.9938, 1.9219),
        ),
        781,
    ),
    poles=Reported(((-30.87, 0.0), (-0.07, 0.0), (-3.2, 0.0), (-1.39, 0.0)), 779),
    P_star=(Reported(_HARRIER_P1_STAR, 810), Reported(_HARRIER_P2_STAR, 818)),
    P=(
        Reported(
            (
                (1.4416, 0.0726, -0.5330, 0.3963),
                (0.0726, 0.0770, -0.0604, 0.0894),
                (-0.5330, -0.0604, 0.8477, -0.1021),
                (0.3963, 0.0894, -0.1021, 1.2011),
            ),
            812,
            error=2e-4,
            error_line=814,
        ),
        Reported(
            (
                (4.6059, 0.0843, -0.5593, 1.2426),
                (0.0843, 0.1040, -0.0614, 0.1173),
                (-0.5593, -0.0614, 1.0101, -0.0401),
                (1.2426, 0.1173, -0.0401, 4.5078),
            ),
            820,
            error=6e-4,
            error_line=816,
        ),
    ),
    A=Reported(
        (
            (-0.0303, 0.1825, -0.8591, 0.5410),
            (0.0329, -0.6656, 0.2932, 0.0044),
            (-0.1932, -0.0444, -0.0894, -0.0048),
            (0.0080, 0.9997, 0.2128, 0.0018),
        ),
        824,
    ),
    B=Reported(
        (
            (-0.0199, 0.0934),
            (14.3071, 0.9224),
            (1.0060, -1.4070),
            (-0.0001, -0.0000),
        ),
        828,
    ),
)

#: Ch. 5, Sec. 5.8: the Harrier plus ``0.01 [sin(x1), 0, 0, 0]``, alpha = 0.01 known.
CHAPTER_5 = SeedLearning(
    section="5.8",
    stabilize_end=Reported(3.0, 1047),
    phase_ends=(Reported(3.3, 1071), Reported(3.6, 1080)),
    K0=Reported(
        (
            (0.4836, 1.0454, -0.0026, 1.1785),
            (0.9686, 0.1641, -1.3069, 0.2687),
        ),
        1060,
    ),
    poles=Reported(((-14.4159, 0.0), (-1.2622, 0.0), (-1.0654, 0.3757), (-1.0654, -0.3757)), 1058),
    P_star=(
        Reported(
            (
                (1.4747, 0.0739, -0.5424, 0.4052),
                (0.0739, 0.0775, -0.0611, 0.0908),
                (-0.5424, -0.0611, 0.8576, -0.1033),
                (0.4052, 0.0908, -0.1033, 1.2254),
            ),
            1082,
        ),
        Reported(
            (
                (4.6627, 0.0853, -0.5654, 1.2579),
                (0.0853, 0.1041, -0.0616, 0.1185),
                (-0.5654, -0.0616, 1.0131, -0.0404),
                (1.2579, 0.1185, -0.0404, 4.5532),
            ),
            1090,
        ),
    ),
    P=(
        Reported(
            (
                (1.4750, 0.0740, -0.5420, 0.4070),
                (0.0740, 0.0775, -0.0609, 0.0903),
                (-0.5420, -0.0609, 0.8530, -0.1048),
                (0.4070, 0.0903, -0.1048, 1.2167),
            ),
            1084,
            error=0.0096,
            error_line=1086,
        ),
        Reported(
            (
                (4.6609, 0.0853, -0.5655, 1.2575),
                (0.0853, 0.1040, -0.0615, 0.1175),
                (-0.5655, -0.0615, 1.0109, -0.0414),
                (1.2575, 0.1175, -0.0414, 4.5112),
            ),
            1092,
            error=0.0420,
            error_line=1088,
        ),
    ),
    A=Reported(
        (
            (-0.0007, 0.1824, -0.8567, 0.6558),
            (0.1566, -0.6764, 0.2818, 0.0138),
            (-0.1817, -0.0434, -0.0990, 0.0650),
            (-0.1049, 0.9991, 0.2115, -0.0399),
        ),
        1096,
    ),
    B=Reported(
        (
            (-0.0199, 0.0934),
            (14.3070, 0.9225),
            (1.0061, -1.4070),
            (-0.0000, -0.0000),
        ),
        1100,
    ),
)

#: Ch. 6, Sec. 6.3.4: a rigid body with unknown inertia ``J``.
CHAPTER_6 = SeedLearning(
    section="6.3.4",
    stabilize_end=Reported(1.11, 1361),
    phase_ends=(Reported(1.33, 1380),),
    K0=Reported(
        (
            (3.4113, 2.2248, -2.8093),
            (2.2248, 1.6419, -1.9572),
            (-2.8093, -1.9572, 2.3974),
        ),
        1372,
    ),
    poles=None,
    P_star=(),
    P=(
        Reported(
            (
                (15.8114, 3.1623, 3.1623),
                (3.1623, 12.6491, 3.1623),
                (3.1623, 3.1623, 15.8114),
            ),
            1384,
        ),
    ),
    K=(
        Reported(
            (
                (3.1623, 0.0000, 0.0000),
                (0.0000, 3.1623, -0.0000),
                (0.0000, -0.0000, 3.1623),
            ),
            1386,
        ),
    ),
    J=Reported(
        (
            (5.0000, 1.0000, 1.0000),
            (1.0000, 4.0000, 1.0001),
            (1.0000, 1.0001, 5.0000),
        ),
        1395,
    ),
)

#: Ch. 7, Sec. 7.2: forward reach sets of the Harrier, known and identified model.
CHAPTER_7 = SeedReach(
    section="7.2",
    volume_difference_percent=Reported(0.2, 1461),
    settings_line=1445,
)
