"""What the seed dissertation reports of its Quanser 2-DOF helicopter (Ch. 8): Eqs. 8.6-8.10
and Table 8.1, each with the line of the seed's text it comes from (see :mod:`~.seed`)."""

from __future__ import annotations

from dataclasses import dataclass

from .seed import Reported

__all__ = ["CHAPTER_8", "SeedHelicopter", "TableRow"]


@dataclass(frozen=True)
class TableRow:
    """One setting of the seed's Table 8.1 (phase 1, 10 experiments on the rig).

    Parameters
    ----------
    label : str
        The setting's name in the table (and in the sweep spec).
    N : int
        Windows of the optimize stage.
    Ts : float
        Window length in seconds.
    K_mean, K_std, P_mean, P_std : tuple of tuple of float
        ``E(K_hat)``, ``sigma(K_hat)``, ``E(P_hat)``, ``sigma(P_hat)``.
    line : int
        Line of the row.
    """

    label: str
    N: int
    Ts: float
    K_mean: tuple
    K_std: tuple
    P_mean: tuple
    P_std: tuple
    line: int


@dataclass(frozen=True)
class SeedHelicopter:
    """What the seed reports of its Quanser 2-DOF helicopter experiments (Ch. 8).

    Parameters
    ----------
    section : str
        The seed's section of the results.
    stabilize_end : Reported
        How long MRAC stabilized the rig, in seconds.
    data_seconds : Reported
        How long the baseline's first optimize phase collected data, in seconds.
    K_lqr, P_lqr : tuple of Reported
        The LQR solutions of the model Eq. 8.4 for the two weight pairs (Eqs. 8.6, 8.7).
    table : tuple of TableRow
        Table 8.1.
    K2, P2 : Reported
        Mean learned gain and cost of the second weight pair at the baseline (Eq. 8.8).
    A_true, B_true : Reported
        The model of Eq. 8.4 as printed beside the identified one (Eqs. 8.9, 8.10).
    A, B : Reported
        The identified model (Eqs. 8.9, 8.10).
    """

    section: str
    stabilize_end: Reported
    data_seconds: Reported
    K_lqr: tuple[Reported, Reported]
    P_lqr: tuple[Reported, Reported]
    table: tuple[TableRow, ...]
    K2: Reported
    P2: Reported
    A_true: Reported
    B_true: Reported
    A: Reported
    B: Reported


#: Ch. 8, Sec. 8.4: the Quanser 2-DOF helicopter, pitch axis.
CHAPTER_8 = SeedHelicopter(
    section="8.4",
    stabilize_end=Reported(10.0, 1540),
    data_seconds=Reported(20.0, 1547),
    K_lqr=(Reported(((70.7107, 28.8699),), 1553), Reported(((50.0000, 19.6948),), 1586)),
    P_lqr=(
        Reported(((231.8527, 2.9877), (2.9877, 1.2198)), 1553),
        Reported(((118.0690, 2.1126), (2.1126, 0.8322)), 1586),
    ),
    table=(
        TableRow(
            "Baseline",
            2000,
            0.01,
            ((77.9597, 44.0952),),
            ((4.0755, 2.4644),),
            ((196.7443, 1.7176), (1.7176, 1.5155)),
            ((25.8762, 1.4530), (1.4530, 1.7047)),
            1567,
        ),
        TableRow(
            "Lower sampling frequency",
            1000,
            0.02,
            ((76.1145, 45.5832),),
            ((7.5025, 3.9894),),
            ((223.3859, 0.2327), (0.2327, 2.8286)),
            ((35.3177, 1.2823), (1.2823, 0.6805)),
            1568,
        ),
        TableRow(
            "Higher sampling frequency",
            4000,
            0.005,
            ((73.3145, 47.2528),),
            ((10.0982, 4.6066),),
            ((125.3759, 4.4263), (4.4263, 0.9212)),
            ((23.2791, 1.6293), (1.6293, 0.8093)),
            1569,
        ),
        TableRow(
            "Lower sampling period",
            1000,
            0.01,
            ((66.5645, 43.6001),),
            ((8.7595, 2.8566),),
            ((140.6242, 2.8006), (2.8006, 1.5795)),
            ((36.2553, 2.0020), (2.0020, 1.0795)),
            1570,
        ),
        TableRow(
            "Higher sampling period",
            3000,
            0.01,
            ((76.4449, 45.6191),),
            ((6.4604, 4.0597),),
            ((193.6810, 2.3759), (2.3759, 2.4218)),
            ((22.4563, 1.5735), (1.5735, 0.5874)),
            1571,
        ),
    ),
    K2=Reported(((57.9194, 37.1559),), 1590),
    P2=Reported(((95.5341, 2.9201), (2.9201, 1.4066)), 1590),
    A_true=Reported(((0.0, 1.0000), (0.0, -9.2751)), 1594),
    B_true=Reported(((0.0,), (2.3667,)), 1596),
    A=Reported(((-1.0965, -0.2214), (99.7724, 50.4806)), 1594),
    B=Reported(((-0.0036,), (2.7897,)), 1596),
)
