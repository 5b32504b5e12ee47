"""Aircraft and helicopters (COMPleib AC and HE examples)."""

from __future__ import annotations

from .model import HUNG_MACFARLANE_1982, SKOGESTAD_POSTLETHWAITE_1996, PublishedModel, matrix

__all__ = ["MODELS"]


#: The models of this module, in COMPleib's order.
MODELS = (
    PublishedModel(
        "AC1",
        "aircraft: vertical-plane dynamics (altitude, speed, pitch)",
        "aircraft",
        HUNG_MACFARLANE_1982,
        matrix(
            [
                [0, 0, 1.132, 0, -1],
                [0, -0.0538, -0.1712, 0, 0.0705],
                [0, 0, 0, 1, 0],
                [0, 0.0485, 0, -0.8556, -1.013],
                [0, -0.2909, 0, 1.0532, -0.6859],
            ]
        ),
        matrix([[0, 0, 0], [-0.12, 1, 0], [0, 0, 0], [4.419, 0, -1.665], [1.575, 0, -0.0732]]),
    ),
    PublishedModel(
        "AC3",
        "L-1011 aircraft in cruise flight",
        "aircraft",
        'C. Edwards and S. K. Spurgeon, "On the development of discontinuous observers", '
        "International Journal of Control 59(5), pp. 1211-1229, 1994",
        matrix(
            [
                [0, 0, 1, 0, 0],
                [0, -0.154, -0.0042, 1.54, 0],
                [0, 0.249, -1, -5.2, 0],
                [0.0386, -0.996, -0.0003, -0.117, 0],
                [0, 0.5, 0, 0, -0.5],
            ]
        ),
        matrix([[0, 0], [-0.744, -0.032], [0.337, -1.12], [0.02, 0], [0, 0]]),
    ),
    PublishedModel(
        "AC4",
        "missile autopilot",
        "aircraft",
        'B. Fares, P. Apkarian and D. Noll, "An augmented Lagrangian method for a class of '
        'LMI-constrained problems in robust control theory", International Journal of Control '
        "74(4), pp. 348-360, 2001",
        matrix(
            [[-0.876, 1, -0.1209, 0], [8.9117, 0, -130.75, 0], [0, 0, -150, 0], [-1, 0, 0, -0.05]]
        ),
        matrix([[0], [0], [150], [0]]),
    ),
    PublishedModel(
        "AC12",
        "ASTOVL aircraft",
        "aircraft",
        'S. Toffner-Clausen, "System Identification and Robust Control: A Case Study '
        'Approach", Advances in Industrial Control, Springer, 1996, p. 274',
        matrix(
            [
                [-0.0017, 0.0413, -5.3257, -9.7565],
                [-0.0721, -0.3393, 49.5146, -1.0097],
                [-0.0008, 0.0138, -0.2032, 0.0009],
                [0, 0, 1, 0],
            ]
        ),
        matrix(
            [
                [0.2086, -0.0005, -0.0271],
                [-0.0005, 0.2046, 0.0139],
                [-0.0047, 0.0023, 0.1226],
                [0, 0, 0],
            ]
        ),
    ),
    PublishedModel(
        "AC15",
        "supersonic transport aircraft at Mach 2.7",
        "aircraft",
        '"Computation of optimal output feedback gains for linear multivariable systems", IEEE '
        "Transactions on Automatic Control 19, pp. 257-258, 1974 (as cited by COMPleib)",
        matrix(
            [
                [-0.037, 0.0123, 0.00055, -1],
                [0, 0, 1, 0],
                [-6.37, 0, -0.23, 0.0618],
                [1.25, 0, 0.016, -0.0457],
            ]
        ),
        matrix([[0.00084, 0.000236], [0, 0], [0.08, 0.804], [-0.0862, -0.0665]]),
    ),
    PublishedModel(
        "AC17",
        "L-1011 aircraft, lateral axis",
        "aircraft",
        'A. R. Galimidi and B. R. Barmish, "The constrained Lyapunov problem and its '
        'application to robust output feedback stabilization", IEEE Transactions on Automatic '
        "Control 31(5), pp. 410-419, 1986",
        matrix(
            [
                [-2.98, 0.93, 0, -0.034],
                [-0.99, -0.21, 0.035, -0.0011],
                [0, 0, 0, 1],
                [0.39, -5.555, 0, -1.89],
            ]
        ),
        matrix([[-0.032], [0], [0], [-1.6]]),
    ),
    PublishedModel(
        "HE1",
        "VTOL helicopter, longitudinal motion",
        "helicopter",
        'S. N. Singh and A. A. R. Coelho, "Nonlinear control of mismatched uncertain linear '
        'systems and application to control of aircraft", Journal of Dynamic Systems, '
        "Measurement and Control 106, pp. 203-210, 1984",
        matrix(
            [
                [-0.0366, 0.0271, 0.0188, -0.4555],
                [0.0482, -1.01, 0.0024, -4.0208],
                [0.1002, 0.3681, -0.7070, 1.42],
                [0, 0, 1, 0],
            ]
        ),
        matrix([[0.4422, 0.1761], [3.5446, -7.5922], [-5.52, 4.49], [0, 0]]),
    ),
    PublishedModel(
        "HE2",
        "AH-64 helicopter at 130 knots",
        "helicopter",
        'P. M. Fitzsimons, "Reducing the computation required to solve a standard minimax '
        'problem", Automatica 31, pp. 1885-1887, 1995',
        matrix(
            [
                [-0.0649, 0.0787, 0.1705, -0.5616],
                [0.0386, -0.939, 4.2277, 0.0198],
                [0.1121, -0.4254, -0.7968, 0],
                [0, 0, 1, 0],
            ]
        ),
        matrix([[-0.9454, 0.5313], [-8.6476, -10.769], [19.0824, -2.8959], [0, 0]]),
    ),
    PublishedModel(
        "HE3",
        "Bell 201A-1 helicopter",
        "helicopter",
        'D.-W. Gu, P. Hr. Petkov and M. M. Konstantinov, "H_inf and H_2 optimization toolbox '
        'in SLICOT", SLICOT Working Note 1999-12, 1999',
        matrix(
            [
                [-0.0046, 0.038, 0.3259, -0.0045, -0.402, -0.073, -9.81, 0],
                [-0.1978, -0.5667, 0.357, -0.0378, -0.2149, 0.5683, 0, 0],
                [0.0039, -0.0029, -0.2947, 0.007, 0.2266, 0.0148, 0, 0],
                [0.0133, -0.0014, -0.4076, -0.0654, -0.4093, 0.2674, 0, 9.81],
                [0.0127, -0.01, -0.8152, -0.0397, -0.821, 0.1442, 0, 0],
                [-0.0285, -0.0232, 0.1064, 0.0709, -0.2786, -0.7396, 0, 0],
                [0, 0, 1, 0, 0, 0, 0, 0],
                [0, 0, 0, 0, 1, 0, 0, 0],
            ]
        ),
        matrix(
            [
                [0.0676, 0.1221, -0.0001, -0.0016],
                [-1.1151, 0.1055, 0.0039, 0.0035],
                [0.0062, -0.0682, 0.001, -0.0035],
                [-0.017, 0.0049, 0.1067, 0.1692],
                [-0.0129, 0.0106, 0.2227, 0.143],
                [0.139, 0.0059, 0.0326, -0.407],
                [0, 0, 0, 0],
                [0, 0, 0, 0],
            ]
        ),
    ),
    PublishedModel(
        "HE4",
        "helicopter (the unscaled model of Section 12.2, p. 472)",
        "helicopter",
        SKOGESTAD_POSTLETHWAITE_1996 + ", Section 12.2",
        matrix(
            [
                [0, 0, 0, 0.99857378005981, 0.05338427424431, 0, 0, 0],
                [0, 0, 1.00000000000000, -0.00318221934140, 0.05952465534210, 0, 0, 0],
                [
                    0,
                    0,
                    -11.57049560546880,
                    -2.54463768005371,
                    -0.06360262632370,
                    0.10678052902222,
                    -0.09491866827011,
                    0.00710757449269,
                ],
                [
                    0,
                    0,
                    0.43935656547546,
                    -1.99818229675293,
                    0,
                    0.01665188372135,
                    0.01846204698086,
                    -0.00118747074157,
                ],
                [
                    0,
                    0,
                    -2.04089546203613,
                    -0.45899915695190,
                    -0.73502779006958,
                    0.01925575733185,
                    -0.00459562242031,
                    0.00212036073208,
                ],
                [
                    -32.10360717773440,
                    0,
                    -0.50335502624512,
                    2.29785919189453,
                    0,
                    -0.02121581137180,
                    -0.02116791903973,
                    0.01581159234047,
                ],
                [
                    0.10216116905212,
                    32.05783081054690,
                    -2.34721755981445,
                    -0.50361156463623,
                    0.83494758605957,
                    0.02122657001019,
                    -0.03787973523140,
                    0.00035400385968,
                ],
                [
                    -1.91097259521484,
                    1.71382904052734,
                    -0.00400543212891,
                    -0.05741119384766,
                    0,
                    0.01398963481188,
                    -0.00090675335377,
                    -0.29051351547241,
                ],
            ]
        ),
        matrix(
            [
                [0, 0, 0, 0],
                [0, 0, 0, 0],
                [0.12433505058289, 0.08278584480286, -2.75247764587402, -0.01788876950741],
                [-0.03635892271996, 0.47509527206421, 0.01429074257612, 0],
                [0.30449151992798, 0.01495801657438, -0.49651837348938, -0.20674192905426],
                [0.28773546218872, -0.54450607299805, -0.01637935638428, 0],
                [-0.01907348632812, 0.01636743545532, -0.54453611373901, 0.23484230041504],
                [-4.82063293457031, -0.00038146972656, 0, 0],
            ]
        ),
    ),
)
