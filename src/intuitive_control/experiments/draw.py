"""How a random plant of the suites is drawn: modes, mixing, input matrix, reference model,
weights and initial state, from one generator in a fixed order.

:mod:`.suite` (the default class) and :mod:`.classes` (the stiff, scaled, slow and large
classes) share these steps; each class chooses the sizes and the modes and may transform the
finished case.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..checks import pbh_singular_values
from ..method.design import lqr_gain
from ..method.settings import WeightPair

__all__ = [
    "KNOWN_B_SHARE",
    "PBH_MARGIN",
    "Draw",
    "Modes",
    "case_generator",
    "case_name",
    "default_modes",
    "draw_case",
    "input_margin",
    "pbh_margin",
    "seed_label",
]

#: Smallest accepted ``min_lambda sigma_min([lambda I - A, B]) / ||[A, B]||_2``.
PBH_MARGIN = 1e-2
#: Share of the cases whose controller is told ``B``.
KNOWN_B_SHARE = 0.15

_UNSTABLE_SHARE = 0.5
_STIFF_SHARE = 0.25
_LIGHT_SHARE = 0.35
_RE_MIN, _RE_MAX = -3.0, 1.5
_MAX_TRIES = 200


def case_generator(seed) -> tuple[np.random.SeedSequence, np.random.Generator]:
    """The seed sequence of ``seed`` and its generator.

    Parameters
    ----------
    seed : int or SeedSequence
        The case's seed.
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    return ss, np.random.default_rng(ss)


def case_name(prefix: str, ss: np.random.SeedSequence) -> str:
    """``<prefix>-<entropy>`` with the spawn key appended, the default name of a case.

    Parameters
    ----------
    prefix : str
        The class's name (``random`` for the default class).
    ss : SeedSequence
        The case's seed.
    """
    return f"{prefix}-{ss.entropy}" + "".join(f"-{k}" for k in ss.spawn_key)


def seed_label(ss: np.random.SeedSequence) -> str:
    """``SeedSequence(entropy[, spawn_key=...])``, the way a description names a case's seed.

    Parameters
    ----------
    ss : SeedSequence
        The case's seed.
    """
    if ss.spawn_key:
        return f"SeedSequence({ss.entropy}, spawn_key={tuple(ss.spawn_key)})"
    return f"SeedSequence({ss.entropy})"


def pbh_margin(A, B) -> float:
    """Controllability margin: ``min_lambda sigma_min([lambda I - A, B]) / ||[A, B]||_2``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.

    Notes
    -----
    The minimum runs over the eigenvalues of ``A`` (the Popov-Belevitch-Hautus test); zero
    means an uncontrollable mode. The ratio does not change when ``A`` and ``B`` are scaled
    together.
    """
    scale = float(np.linalg.norm(np.hstack([A, B]), 2))
    return float(pbh_singular_values(A, B).min()) / scale


def input_margin(A, B) -> float:
    """Controllability margin relative to the inputs: ``min_lambda sigma_min([lambda I - A,
    B]) / ||B||_2``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.

    Notes
    -----
    At least ``c`` means that the inputs reach every mode with at least ``c`` times their
    gain. Unlike :func:`pbh_margin` it is not dominated by the fastest modes, which in a stiff
    plant are 1e3 times larger than the slow ones.
    """
    return float(pbh_singular_values(A, B).min()) / float(np.linalg.norm(B, 2))


def _orthogonal(rng: np.random.Generator, n: int) -> np.ndarray:
    """A Haar-distributed orthogonal matrix (QR of a Gaussian with the signs fixed)."""
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


class Modes:
    """Collects the open-loop modes of one draw as 1x1 and 2x2 real blocks.

    Parameters
    ----------
    rng : numpy.random.Generator
        The case's generator.
    unstable : bool
        Whether the plant gets unstable modes: the first one drawn always, later ones with
        probability 1/4.
    """

    def __init__(self, rng: np.random.Generator, unstable: bool):
        self.rng = rng
        self.unstable = unstable
        self.blocks: list[np.ndarray] = []
        self.eigs: list[complex] = []

    def side(self, first: bool) -> float:
        """The sign of a mode's real part."""
        if not self.unstable:
            return -1.0
        return 1.0 if first or self.rng.random() < 0.25 else -1.0

    def real(self, sign: float, lo: float, hi: float, stable_limit: float = -_RE_MIN) -> None:
        """A real mode of magnitude log-uniform in ``[lo, hi]``, at most 1.5 when unstable
        and ``stable_limit`` (3) when stable."""
        mag = math.exp(self.rng.uniform(math.log(lo), math.log(hi)))
        self.fixed(sign * min(mag, _RE_MAX if sign > 0 else stable_limit))

    def fixed(self, lam: float) -> None:
        """The real mode ``lam``."""
        self.blocks.append(np.array([[lam]]))
        self.eigs.append(complex(lam))

    def pair(self, sign, zeta_lo, zeta_hi, w_lo, w_hi, stable_limit=-_RE_MIN) -> None:
        """A complex pair: natural frequency log-uniform in ``[w_lo, w_hi]``, damping ratio
        uniform in ``[zeta_lo, zeta_hi]``, capped so that ``|Re|`` is at most 1.5 when
        unstable and ``stable_limit`` (3) when stable."""
        w = math.exp(self.rng.uniform(math.log(w_lo), math.log(w_hi)))
        zeta = self.rng.uniform(zeta_lo, zeta_hi)
        zeta = min(zeta, (_RE_MAX if sign > 0 else stable_limit) / w)
        re, im = sign * zeta * w, w * math.sqrt(1.0 - zeta**2)
        self.blocks.append(np.array([[re, im], [-im, re]]))
        self.eigs.extend([complex(re, im), complex(re, -im)])

    def matrix(self) -> np.ndarray:
        """The block-diagonal matrix of the modes."""
        n = sum(b.shape[0] for b in self.blocks)
        D = np.zeros((n, n))
        i = 0
        for b in self.blocks:
            k = b.shape[0]
            D[i : i + k, i : i + k] = b
            i += k
        return D


def default_modes(rng, n, unstable, stiff, light) -> Modes:
    """The default class's open-loop modes.

    Parameters
    ----------
    rng : numpy.random.Generator
        The case's generator.
    n : int
        Number of states.
    unstable : bool
        Whether the plant gets unstable modes.
    stiff : bool
        Whether it gets a slow and a fast mode.
    light : bool
        Whether it gets a lightly damped pair.

    Notes
    -----
    Real parts in ``[-3, 1.5]``; a stiff plant has a slow mode (``|lambda| <= 0.02``) and a
    fast one (``|lambda| >= 2.5``); a lightly damped one a pair with ``|zeta| < 0.1``; the
    rest are real modes of magnitude 0.1 to 3 and pairs of frequency 0.2 to 6.
    """
    modes = Modes(rng, unstable)
    slots = n
    first = True
    if stiff:
        # a slow mode (|lambda| <= 0.02) and a fast one (|lambda| >= 2.5): spread >= 125
        modes.real(modes.side(first), 0.003, 0.02)
        first = False
        slots -= 1
        if light and slots >= 2:
            modes.pair(modes.side(False), 0.005, 0.1, 2.5, 8.0)
            slots -= 2
            light = False
        else:
            modes.fixed(-rng.uniform(2.5, 3.0))
            slots -= 1
    if light and slots >= 2:
        modes.pair(modes.side(first), 0.005, 0.1, 0.3, 8.0)
        first = False
        slots -= 2
    while slots > 0:
        if slots >= 2 and rng.random() < 0.4:
            modes.pair(modes.side(first), 0.1, 0.9, 0.2, 6.0)
            slots -= 2
        else:
            modes.real(modes.side(first), 0.1, 3.0)
            slots -= 1
        first = False
    return modes


@dataclass(frozen=True)
class Draw:
    """One drawn case before it is written as a scenario dict.

    Attributes
    ----------
    A, B : ndarray
        The plant.
    Am : ndarray
        The reference model ``A - B K`` (``Bm = B``).
    weights : list of dict
        Two ``{"Q": ..., "R": ...}`` pairs in the scenario's form (a number is that times I,
        a list a diagonal).
    x0 : ndarray
        Initial state.
    case : str
        ``known-b`` or ``unknown-ab``.
    eigs : ndarray
        Open-loop eigenvalues as drawn (a change of units keeps them, a time scale divides
        them by its factor; neither changes the traits).
    L : ndarray, optional
        ``L*`` of the reference input matrix ``Bm = B L*`` (``None``: ``Bm = B``).
    """

    A: np.ndarray
    B: np.ndarray
    Am: np.ndarray
    weights: list
    x0: np.ndarray
    case: str
    eigs: np.ndarray
    L: np.ndarray | None = None

    def traits(self) -> list[str]:
        """``n=..``, ``m=..``, ``stable``/``unstable``, and ``integrating`` (a zero mode),
        ``stiff`` (spread of the non-zero mode magnitudes > 100) and ``lightly-damped`` (a
        pair with ``|zeta| < 0.1``) when they apply; a real part within 1e-9 of the largest
        magnitude counts as zero."""
        eigs = self.eigs
        mags = np.abs(eigs)
        tol = 1e-9 * float(mags.max())
        spread = float(mags.max() / mags[mags > tol].min())
        min_zeta = min(
            (-z.real / abs(z) for z in eigs if abs(z.imag) > 0),
            key=abs,
            default=None,
        )
        n, m = self.B.shape
        return [
            f"n={n}",
            f"m={m}",
            "unstable" if eigs.real.max() > tol else "stable",
            *(["integrating"] if mags.min() <= tol else []),
            *(["stiff"] if spread > 100 else []),
            *(["lightly-damped"] if min_zeta is not None and abs(min_zeta) < 0.1 else []),
        ]

    def transformed(self, Tx: np.ndarray, Tu: np.ndarray, time_scale: float = 1.0) -> Draw:
        """The same case with states ``x' = Tx x``, inputs ``u' = Tu u`` (both diagonal) and
        time ``t' = time_scale t``.

        The plant, the reference model and the initial state are the same ones in the new
        units, and the weights are those of the same cost, ``Q' = Tx^-1 Q Tx^-1`` and
        ``R' = Tu^-1 R Tu^-1``, so ``P' = Tx^-1 P Tx^-1`` and ``K' = Tu K Tx^-1``. A time
        scale keeps the weights: the LQR gain of ``(A / tau, B / tau)`` for ``(Q, R)`` is that
        of ``(A, B)``, its ``P`` is ``tau P``, and every closed-loop mode is ``tau`` times
        slower.
        """
        tx, tu = np.diag(Tx), np.diag(Tu)
        A = (Tx @ self.A / tx) / time_scale
        B = (Tx @ self.B / tu) / time_scale
        Am = (Tx @ self.Am / tx) / time_scale
        if np.all(tx == 1.0) and np.all(tu == 1.0):
            weights = self.weights
        else:
            weights = [
                {
                    "Q": (np.broadcast_to(w["Q"], tx.shape) / tx**2).tolist(),
                    "R": (np.broadcast_to(w["R"], tu.shape) / tu**2).tolist(),
                }
                for w in self.weights
            ]
        L = None if self.L is None else Tu @ self.L / tu  # Bm' = Tx Bm Tu^-1 = B' L'
        return replace(self, A=A, B=B, Am=Am, weights=weights, x0=Tx @ self.x0, L=L)

    def scenario(self, name: str, description: str, sample_rate: float | None = None) -> dict:
        """The case as a scenario dict for ``parse_scenario``.

        Parameters
        ----------
        name : str
            Name of the scenario.
        description : str
            Its one-line description.
        sample_rate : float, optional
            ``[simulation] sample_rate``; omitted (the default, 1 kHz) when ``None``.
        """
        known = {"known": {"B": self.B.tolist()}} if self.case == "known-b" else {}
        Bm = self.B if self.L is None else self.B @ self.L
        simulation = {} if sample_rate is None else {"simulation": {"sample_rate": sample_rate}}
        return {
            "name": name,
            "case": self.case,
            "description": description,
            **known,
            "plant": {"A": self.A.tolist(), "B": self.B.tolist(), "x0": self.x0.tolist()},
            "reference": {"Am": self.Am.tolist(), "Bm": Bm.tolist(), "sign_L": 1},
            "weights": self.weights,
            **simulation,
        }


def draw_case(
    rng: np.random.Generator,
    *,
    n_range: tuple[int, int] = (2, 8),
    m_max: int = 3,
    n: int | None = None,
    m: int | None = None,
    case: str | None = None,
    modes=default_modes,
    norm_range: tuple[float, float] = (0.1, 20.0),
    margin=pbh_margin,
    stiff: bool | None = None,
    label: str = "",
) -> Draw:
    """Draw one case: sizes, case, traits, plant, reference model, weights, initial state.

    Parameters
    ----------
    rng : numpy.random.Generator
        The case's generator; the draws are made in a fixed order.
    n_range : (int, int)
        Smallest and largest number of states (2 and 8), drawn uniformly when ``n`` is
        omitted.
    m_max : int
        Largest number of inputs (3; at most ``n``), drawn uniformly when ``m`` is omitted.
    n, m : int or None
        Sizes that replace the drawn ones.
    case : {"known-b", "unknown-ab"} or None
        Replaces the drawn case (15 % ``known-b``).
    modes : callable
        ``modes(rng, n, unstable, stiff, light) -> Modes``: the class's open-loop modes
        (:func:`default_modes`).
    norm_range : (float, float)
        Accepted range of ``||A||_2``.
    margin : callable
        ``margin(A, B)``, at least :data:`PBH_MARGIN` for an accepted plant
        (:func:`pbh_margin`, or :func:`input_margin`).
    stiff : bool, optional
        Replaces the drawn stiff trait (the draw is made anyway, so the rest of the stream
        stays where it was).
    label : str
        Names the seed in the error raised when no plant is found.

    Notes
    -----
    The plant is redrawn (with the same generator) until ``||A||_2`` is in ``norm_range`` and
    ``margin(A, B)`` is at least :data:`PBH_MARGIN`. The reference gain is the LQR gain of
    ``Q = q I``, ``R = I`` with ``q`` log-uniform in ``[2, 20]``, so it differs from the first
    weight pair's optimum. The weights are ``Q1 = I, R1 = I`` and a positive diagonal ``Q2``
    (0.3 to 5, never close to a multiple of I) with ``R2 = 0.5 I``; the initial state has a
    random direction and a norm between 0.5 and 2.
    """
    lo, hi = n_range
    n_draw = int(rng.integers(lo, hi + 1))
    n = n_draw if n is None else int(n)
    if not lo <= n <= hi:
        raise ValueError(f"n must be {lo} to {hi}, got {n}")
    m_draw = int(rng.integers(1, min(m_max, n) + 1))
    m = m_draw if m is None else int(m)
    if not 1 <= m <= min(m_max, n):
        raise ValueError(f"m must be 1 to min({m_max}, n) = {min(m_max, n)}, got {m}")
    known_b = rng.random() < KNOWN_B_SHARE
    if case is None:
        case = "known-b" if known_b else "unknown-ab"
    if case not in ("known-b", "unknown-ab"):
        raise ValueError(f"case must be 'known-b' or 'unknown-ab', got {case!r}")
    unstable = bool(rng.random() < _UNSTABLE_SHARE)
    stiff_draw = bool(rng.random() < _STIFF_SHARE)
    stiff = stiff_draw if stiff is None else stiff
    light = bool(rng.random() < _LIGHT_SHARE)
    if n == 2 and stiff:
        light = False  # two states cannot hold a slow mode, a fast mode and a pair

    for _ in range(_MAX_TRIES):
        drawn = modes(rng, n, unstable, stiff, light)
        D = drawn.matrix()
        s = np.exp(rng.uniform(-0.5, 0.5, n))
        T = _orthogonal(rng, n) @ np.diag(s) @ _orthogonal(rng, n)
        A = T @ D @ np.linalg.inv(T)
        if not norm_range[0] <= np.linalg.norm(A, 2) <= norm_range[1]:
            continue
        B = rng.standard_normal((n, m))
        B *= math.exp(rng.uniform(math.log(0.3), math.log(3.0))) / np.linalg.norm(B, 2)
        if margin(A, B) >= PBH_MARGIN:
            break
    else:  # pragma: no cover - the classes are wide enough that this is not reached
        raise RuntimeError(f"no plant of the class found for {label}")

    q_ref = math.exp(rng.uniform(math.log(2.0), math.log(20.0)))
    K_ref = lqr_gain(A, B, WeightPair(q_ref * np.eye(n), np.eye(m)))
    Am = A - B @ K_ref

    q2 = np.exp(rng.uniform(math.log(0.3), math.log(5.0), n))
    q2[rng.permutation(n)[:2]] = [0.3, 5.0][: min(n, 2)]  # never close to a multiple of I
    direction = rng.standard_normal(n)
    x0 = direction / np.linalg.norm(direction) * rng.uniform(0.5, 2.0)
    weights = [{"Q": 1.0, "R": 1.0}, {"Q": q2.tolist(), "R": 0.5}]
    return Draw(A, B, Am, weights, x0, case, np.array(drawn.eigs))
