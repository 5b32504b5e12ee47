"""Where this package's results differ from the seed's on purpose, chapter by chapter.

Each :class:`Difference` is one line of the report with the section of the repository's docs
that explains it (a file under ``docs/`` and one of its headings); :func:`doc_link` makes the
link, relative to where the report is written.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from .document import Link, slug

__all__ = ["DIFFERENCES", "Difference", "doc_link", "repository_root"]

_METHOD = "docs/method.md"
_REACH = "docs/reachability.md"
_HELI = "docs/helicopter.md"
_STAGE1 = "Stage 1: stabilize (MRAC)"
_STAGE2 = "Stage 2: optimize"
_STAGE3 = "Stage 3: identify"


@dataclass(frozen=True)
class Difference:
    """One deliberate difference from the seed.

    Parameters
    ----------
    text : str
        What differs and why, in one sentence.
    doc : str
        The document that explains it, relative to the repository (``docs/method.md``).
    section : str
        The heading of that document's section.
    """

    text: str
    doc: str
    section: str


_SIGNS = Difference(
    "The adaptive laws' signs are derived from the Lyapunov function; the seed prints the "
    "opposite signs (Eqs. 3.3, 4.4, 4.5), which diverge when integrated as printed.",
    _METHOD,
    _STAGE1,
)
_CERTIFIED = Difference(
    "The stabilizing gain is handed on only when the data of the MRAC stage certify it "
    "(its estimated cost P is positive definite by a margin of standard errors); the seed "
    "hands on the gain at the first exit test that passes.",
    _METHOD,
    _STAGE1,
)
_HOLD = Difference(
    "The sampled controller (1 kHz) holds the learning input over 2 samples and integrates "
    "each window by Simpson's rule; the seed integrates in continuous time. This is what makes "
    "the learned P accurate to about 1e-8.",
    _METHOD,
    _STAGE2,
)
_PHASE_END = Difference(
    "A phase ends when its windows determine P to a standard error of 1e-7 of its norm (and "
    "are well conditioned), not at the rank test alone; later phases also learn from the "
    "earlier phases' windows, so the phases are shorter than the seed's.",
    _METHOD,
    _STAGE2,
)
_VALIDATE = Difference(
    "The identified model is checked on fresh windows (stage validate) before its LQR runs, "
    "and another weight pair is asked for when it fails; the seed has no validation stage.",
    _METHOD,
    _STAGE3,
)

#: The differences of each chapter, in the order the report lists them.
DIFFERENCES: dict[int, tuple[Difference, ...]] = {
    3: (
        _SIGNS,
        Difference(
            "The seed's Ch. 3 gain K̂(Ts) stabilizes A + B K, not A − B K (the opposite "
            "convention from Ch. 4), so its entries are not comparable with ours.",
            _METHOD,
            _STAGE1,
        ),
        Difference(
            "With B known, one batch of exploring windows (amplitude 0.1, as in Ch. 4) "
            "evaluates every policy, with the correction term 2 (u + Kx)'B'Px kept; the seed "
            "collects fresh on-policy data without exploration for every policy, which never "
            "becomes well conditioned on one decaying trajectory.",
            _METHOD,
            _STAGE2,
        ),
        _CERTIFIED,
        _HOLD,
        _VALIDATE,
    ),
    4: (_SIGNS, _CERTIFIED, _HOLD, _PHASE_END, _VALIDATE),
    5: (
        _SIGNS,
        Difference(
            "The truth is the Riccati solution of (A + alpha I, B) for each weight pair; the "
            "seed's printed P_1* (l. 1082) is not (its first entry 1.4747 against 1.4623), while "
            "its P_2* is, and the seed states its P errors against its own P_i*.",
            _METHOD,
            "Lipschitz perturbations (seed Ch. 5)",
        ),
        Difference(
            "Near the origin alpha sin(x1) e1 is alpha x1 e1, which no data tell apart from a "
            "change of A: the learned P_i are those of A + alpha e1 e1', and about alpha of the "
            "error of A_hat is forced.",
            _METHOD,
            "Lipschitz perturbations (seed Ch. 5)",
        ),
        Difference(
            "The run starts at rest (Eq. 5.24): the zero gain is refused, and MRAC explores "
            "until a gain is certified; the reference model's N = I has no solution for this Am "
            "and alpha, so the largest N = nu I that has one is found and half of it used.",
            _METHOD,
            "Lipschitz perturbations (seed Ch. 5)",
        ),
        _HOLD,
        _VALIDATE,
    ),
    6: (
        Difference(
            "The weights are Q = 10 I, R = I: the seed's text says Q = R = I, but its "
            "P_N = sqrt(10) J and K_N = sqrt(10) I solve Q = 10 I.",
            _METHOD,
            "Rigid bodies with unknown inertia (seed Ch. 6)",
        ),
        Difference(
            "The gyroscopic term drops out of the learning equations only for P proportional "
            "to J (Q R a multiple of I), not for every quadratic function as the seed says.",
            _METHOD,
            "Rigid bodies with unknown inertia (seed Ch. 6)",
        ),
        Difference(
            "The seed's 1e-4 (l. 1382) is its tolerance between successive iterates, not an "
            "error against the truth; the table compares its printed matrices with the truth.",
            _METHOD,
            "Rigid bodies with unknown inertia (seed Ch. 6)",
        ),
        _SIGNS,
        _CERTIFIED,
    ),
    7: (
        Difference(
            "The tube grows by dV/dt = -max(H, 0) with the maximizing input (hj_reachability, "
            "forward in time); the seed's min(max_u p'f, 0) (Eq. 7.2) is the helperOC form of "
            "a backward solve and, used literally forward, leaves the initial set unchanged.",
            _REACH,
            "Hamilton–Jacobi formulation and its conventions",
        ),
        Difference(
            "The seed's input bound '5 <= delta_r <= 5' (l. 1445) is read as |delta_r| <= 5 deg.",
            _REACH,
            "Accuracy and speed of the HJ tube",
        ),
        Difference(
            "The solver is tuned (WENO3 and RK3, local Lax-Friedrichs dissipation, a grid fitted "
            "to the tube and spread by speed, sub-cell volumes) and checked against an exact "
            "tube from support functions; its volume is within about 1 % of the exact one.",
            _REACH,
            "Accuracy and speed of the HJ tube",
        ),
        Difference(
            "The identified model is ours from Ch. 4; the seed's printed Ch. 4 model is "
            "evaluated too, with exact tube volumes.",
            _REACH,
            "The exact reference",
        ),
    ),
    8: (
        Difference(
            "The rig is simulated: the nonlinear model of Eq. 8.2 with Quanser's constants, "
            "encoders, the rate filter of Eq. 8.1, voltage limits, stops and 0.1 V voltage "
            "noise, but no motor dynamics, friction or vibration of the real rig.",
            _HELI,
            "What the rig does to measurements",
        ),
        Difference(
            "The constants follow from Quanser's model file, which gives the seed's "
            "A22 = -9.2751 and B2 = 2.3667; the rounded values of Quanser's manual do not.",
            _HELI,
            "Constants and where they come from",
        ),
        Difference(
            "The seed gives no reference model: Am = [[0, 1], [-25, -10]], Bm = [0; 2], "
            "gamma = 100; the excitation is band-limited to 10 Hz, half the rate filter's "
            "bandwidth.",
            _HELI,
            "The experiment",
        ),
        Difference(
            "E and sigma are over the runs whose phase-1 gain stabilizes the true plant (the "
            "table below counts them); the seed averages its 10 experiments.",
            _HELI,
            "The rig: `icf sweep helicopter-sampling` against the seed's Table 8.1",
        ),
        Difference(
            "Learning replaces the filtered pitch rate by the lag-free derivative of the "
            "encoder angle (a cubic fitted over +-30 ms); the feedback uses the filtered rate "
            "as the seed's does. The seed learns from the filtered rate, whose lag biases its "
            "K12 and P12.",
            _METHOD,
            "Measurement noise",
        ),
        Difference(
            "With the rig's quantized, noisy samples each phase keeps the more precise of two "
            "estimates of P and K from the same windows: off-policy iteration, or the LQR of "
            "their integral least-squares model; in every phase of the 50 runs here, the "
            "model's, so the identified A and B are that model. The seed learns by off-policy "
            "iteration alone.",
            _METHOD,
            "Measurement noise",
        ),
        _CERTIFIED,
        _VALIDATE,
    ),
}


def repository_root() -> Path | None:
    """The repository this package runs from (the one holding ``docs/method.md``), if any."""
    root = Path(__file__).resolve().parents[3]
    return root if (root / _METHOD).is_file() else None


def doc_link(difference: Difference, out_dir) -> Link:
    """A link to the section that explains ``difference``, relative to ``out_dir``.

    The link text names the document and its section; it points there only when the report
    is written inside the repository that holds the docs (a report elsewhere would have to
    name this machine's folders), and is plain text otherwise.

    Parameters
    ----------
    difference : Difference
        What to link.
    out_dir : str or Path
        Where the report is written.
    """
    text = f"{difference.doc}, “{difference.section}”"
    root = repository_root()
    out = Path(out_dir).resolve()
    if root is None or not out.is_relative_to(root):
        return Link(text)
    href = Path(os.path.relpath(root / difference.doc, out)).as_posix()
    return Link(text, f"{href}#{slug(difference.section)}")
