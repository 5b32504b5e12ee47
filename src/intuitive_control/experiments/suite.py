"""A seeded suite of random linear plants that meet the method's assumptions.

Every plant of the suite is a scenario dict for :func:`~intuitive_control.config.parse_scenario`
drawn from one :class:`numpy.random.SeedSequence`, so any case can be rebuilt from the seed
recorded in its ``description``. The class of plants:

* ``n = 2 .. 8`` states and ``m = 1 .. min(3, n)`` inputs;
* open-loop eigenvalues with real parts in ``[-3, 1.5]``; about half of the plants have at
  least one unstable mode, about a quarter are stiff (``max |lambda| / min |lambda| > 100``)
  and about a third have a lightly damped pair (damping ratio ``|zeta| < 0.1``);
* the modes are mixed by a random similarity transform of condition number at most ``e`` (a
  mildly non-normal ``A``), with ``0.1 <= ||A||_2 <= 20``;
* ``(A, B)`` is controllable with margin: at every eigenvalue ``lambda`` of ``A`` the smallest
  singular value of the PBH matrix ``[lambda I - A, B]`` is at least :data:`PBH_MARGIN` times
  ``||[A, B]||_2``;
* the reference model is the plant under an LQR gain, ``Am = A - B K``, ``Bm = B``,
  ``sign_L = 1``, so exact matching holds with ``L* = I``;
* about 15 % of the cases are ``known-b``, the rest ``unknown-ab``;
* two weight pairs, ``Q1 = I, R1 = I`` and a positive diagonal ``Q2`` (not a multiple of the
  identity) with ``R2 = 0.5 I``;
* a random initial state of norm between 0.5 and 2.

Every other setting (adaptation gain, excitation, windows, run length) is left at its default.

The module also holds what a benchmark over the suite needs and a test can check without
running the controller: :func:`classify` sorts a run's result dict into an outcome class and
:func:`run_metrics` measures its transients.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks import pbh_singular_values
from ..method.design import lqr_gain
from ..method.settings import WeightPair

__all__ = [
    "AB_TOLERANCE",
    "CLASSES",
    "P_TOLERANCE",
    "PBH_MARGIN",
    "case_seed",
    "classify",
    "pbh_margin",
    "plant_suite",
    "random_plant_case",
    "run_metrics",
]

#: Smallest accepted ``min_lambda sigma_min([lambda I - A, B]) / ||[A, B]||_2``.
PBH_MARGIN = 1e-2
#: Largest relative ``P`` error of an accurate phase.
P_TOLERANCE = 1e-4
#: Largest relative ``A`` (and, when unknown, ``B``) error of an accurate identification.
AB_TOLERANCE = 1e-2
#: Outcome classes of :func:`classify`, in the order a table lists them.
CLASSES = (
    "identified, accurate",
    "identified but wrong",
    "unverified",
    "unfinished",
    "failed",
)

_KNOWN_B_SHARE = 0.15
_UNSTABLE_SHARE = 0.5
_STIFF_SHARE = 0.25
_LIGHT_SHARE = 0.35
_RE_MIN, _RE_MAX = -3.0, 1.5
_NORM_MIN, _NORM_MAX = 0.1, 20.0
_MAX_TRIES = 200


def case_seed(seed: int, index: int) -> np.random.SeedSequence:
    """The seed of case ``index`` of the suite drawn from ``seed``.

    Parameters
    ----------
    seed : int
        Seed of the suite (:func:`plant_suite`).
    index : int
        0-based case number.

    Notes
    -----
    ``case_seed(s, i)`` is the ``i``-th child of ``SeedSequence(s).spawn(...)``.
    """
    return np.random.SeedSequence(int(seed), spawn_key=(int(index),))


def _seed_label(ss: np.random.SeedSequence) -> str:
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


def _orthogonal(rng: np.random.Generator, n: int) -> np.ndarray:
    """A Haar-distributed orthogonal matrix (QR of a Gaussian with the signs fixed)."""
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


def _modes(rng, n, unstable, stiff, light):
    """Real block-diagonal form of the open-loop modes: a list of 1x1 and 2x2 blocks, and the
    eigenvalues."""
    slots = n
    blocks: list[np.ndarray] = []
    eigs: list[complex] = []

    # which modes are unstable: at least one when the plant is, none otherwise
    def side(first: bool) -> float:
        if not unstable:
            return -1.0
        return 1.0 if first or rng.random() < 0.25 else -1.0

    def real_mode(sign: float, lo: float, hi: float) -> None:
        mag = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        lam = sign * min(mag, _RE_MAX if sign > 0 else -_RE_MIN)
        blocks.append(np.array([[lam]]))
        eigs.append(complex(lam))

    def pair(sign: float, zeta_lo: float, zeta_hi: float, w_lo: float, w_hi: float) -> None:
        w = math.exp(rng.uniform(math.log(w_lo), math.log(w_hi)))
        zeta = rng.uniform(zeta_lo, zeta_hi)
        limit = _RE_MAX if sign > 0 else -_RE_MIN
        zeta = min(zeta, limit / w)
        re, im = sign * zeta * w, w * math.sqrt(1.0 - zeta**2)
        blocks.append(np.array([[re, im], [-im, re]]))
        eigs.extend([complex(re, im), complex(re, -im)])

    first = True
    if stiff:
        # a slow mode (|lambda| <= 0.02) and a fast one (|lambda| >= 2.5): spread >= 125
        real_mode(side(first), 0.003, 0.02)
        first = False
        slots -= 1
        if light and slots >= 2:
            pair(side(False), 0.005, 0.1, 2.5, 8.0)
            slots -= 2
            light = False
        else:
            lam = -rng.uniform(2.5, 3.0)
            blocks.append(np.array([[lam]]))
            eigs.append(complex(lam))
            slots -= 1
    if light and slots >= 2:
        pair(side(first), 0.005, 0.1, 0.3, 8.0)
        first = False
        slots -= 2
    while slots > 0:
        if slots >= 2 and rng.random() < 0.4:
            pair(side(first), 0.1, 0.9, 0.2, 6.0)
            slots -= 2
        else:
            real_mode(side(first), 0.1, 3.0)
            slots -= 1
        first = False
    return blocks, np.array(eigs)


def _block_diag(blocks) -> np.ndarray:
    n = sum(b.shape[0] for b in blocks)
    D = np.zeros((n, n))
    i = 0
    for b in blocks:
        k = b.shape[0]
        D[i : i + k, i : i + k] = b
        i += k
    return D


def random_plant_case(
    seed: int | np.random.SeedSequence,
    *,
    n: int | None = None,
    m: int | None = None,
    case: str | None = None,
    name: str | None = None,
) -> dict:
    """One random plant of the suite's class, as a scenario dict for ``parse_scenario``.

    Parameters
    ----------
    seed : int or SeedSequence
        Everything about the case is drawn from ``SeedSequence(seed)`` (or the given
        sequence); the seed is recorded in the ``description``.
    n : int, optional
        Number of states (2 to 8); drawn uniformly when omitted.
    m : int, optional
        Number of inputs (1 to ``min(3, n)``); drawn uniformly when omitted.
    case : {"known-b", "unknown-ab"}, optional
        What the controller is told; drawn (15 % ``known-b``) when omitted.
    name : str, optional
        Name of the scenario; by default ``random-<entropy>`` with the spawn key appended.

    Returns
    -------
    dict
        Keys ``name``, ``case``, ``description``, ``plant`` (``A``, ``B``, ``x0``),
        ``reference`` (``Am``, ``Bm``, ``sign_L``), ``weights`` (two pairs) and, for
        ``known-b``, ``known`` (``B``), matrices as nested lists. The description lists the
        seed and the plant's traits (``unstable``, ``stiff``, ``lightly-damped``).

    Notes
    -----
    The draws are made in a fixed order and redrawn (with the same generator) until the
    plant meets the class: ``||A||_2`` in ``[0.1, 20]``, PBH margin at least
    :data:`PBH_MARGIN`. The reference gain is the LQR gain of ``Q = q I``, ``R = I`` with
    ``q`` log-uniform in ``[2, 20]``, so it differs from the first weight pair's optimum.
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(int(seed))
    rng = np.random.default_rng(ss)
    n_draw = int(rng.integers(2, 9))
    n = n_draw if n is None else int(n)
    if not 2 <= n <= 8:
        raise ValueError(f"n must be 2 to 8, got {n}")
    m_draw = int(rng.integers(1, min(3, n) + 1))
    m = m_draw if m is None else int(m)
    if not 1 <= m <= min(3, n):
        raise ValueError(f"m must be 1 to min(3, n) = {min(3, n)}, got {m}")
    known_b = rng.random() < _KNOWN_B_SHARE
    if case is None:
        case = "known-b" if known_b else "unknown-ab"
    if case not in ("known-b", "unknown-ab"):
        raise ValueError(f"case must be 'known-b' or 'unknown-ab', got {case!r}")
    unstable = bool(rng.random() < _UNSTABLE_SHARE)
    stiff = bool(rng.random() < _STIFF_SHARE)
    light = bool(rng.random() < _LIGHT_SHARE)
    if n == 2 and stiff:
        light = False  # two states cannot hold a slow mode, a fast mode and a pair

    for _ in range(_MAX_TRIES):
        blocks, eigs = _modes(rng, n, unstable, stiff, light)
        D = _block_diag(blocks)
        s = np.exp(rng.uniform(-0.5, 0.5, n))
        T = _orthogonal(rng, n) @ np.diag(s) @ _orthogonal(rng, n)
        A = T @ D @ np.linalg.inv(T)
        if not _NORM_MIN <= np.linalg.norm(A, 2) <= _NORM_MAX:
            continue
        B = rng.standard_normal((n, m))
        B *= math.exp(rng.uniform(math.log(0.3), math.log(3.0))) / np.linalg.norm(B, 2)
        if pbh_margin(A, B) >= PBH_MARGIN:
            break
    else:  # pragma: no cover - the class is wide enough that this is not reached
        raise RuntimeError(f"no plant of the class found for {_seed_label(ss)}")

    q_ref = math.exp(rng.uniform(math.log(2.0), math.log(20.0)))
    K_ref = lqr_gain(A, B, WeightPair(q_ref * np.eye(n), np.eye(m)))
    Am = A - B @ K_ref

    q2 = np.exp(rng.uniform(math.log(0.3), math.log(5.0), n))
    q2[rng.permutation(n)[:2]] = [0.3, 5.0][: min(n, 2)]  # never close to a multiple of I
    direction = rng.standard_normal(n)
    x0 = direction / np.linalg.norm(direction) * rng.uniform(0.5, 2.0)

    spread = float(np.abs(eigs).max() / np.abs(eigs).min())
    min_zeta = min(
        (-z.real / abs(z) for z in eigs if abs(z.imag) > 0),
        key=abs,
        default=None,
    )
    traits = [
        f"n={n}",
        f"m={m}",
        "unstable" if eigs.real.max() > 0 else "stable",
        *(["stiff"] if spread > 100 else []),
        *(["lightly-damped"] if min_zeta is not None and abs(min_zeta) < 0.1 else []),
    ]
    if name is None:
        name = f"random-{ss.entropy}" + "".join(f"-{k}" for k in ss.spawn_key)
    known = {"known": {"B": B.tolist()}} if case == "known-b" else {}
    return {
        "name": name,
        "case": case,
        "description": f"random plant, seed {_seed_label(ss)}: {', '.join(traits)}",
        **known,
        "plant": {"A": A.tolist(), "B": B.tolist(), "x0": x0.tolist()},
        "reference": {"Am": Am.tolist(), "Bm": B.tolist(), "sign_L": 1},
        "weights": [{"Q": 1.0, "R": 1.0}, {"Q": q2.tolist(), "R": 0.5}],
    }


def plant_suite(n_plants: int, seed: int) -> list[dict]:
    """``n_plants`` cases of :func:`random_plant_case`, case ``i`` from ``case_seed(seed, i)``.

    Parameters
    ----------
    n_plants : int
        Number of cases.
    seed : int
        Seed of the suite.
    """
    return [random_plant_case(case_seed(seed, i)) for i in range(int(n_plants))]


def classify(result: dict | None) -> str:
    """The outcome class of a run, one of :data:`CLASSES`.

    Parameters
    ----------
    result : dict or None
        ``result_to_dict`` of the run, or ``None`` when the run raised.

    Returns
    -------
    str
        ``"identified, accurate"``: final stage ``identified``, relative ``P`` error at most
        :data:`P_TOLERANCE` in every phase and relative ``A`` error (and ``B`` error when
        ``B`` was unknown) at most :data:`AB_TOLERANCE`; ``"identified but wrong"``: final
        stage ``identified`` and one of these bounds missed (or an error not computable);
        ``"unverified"``: the controller refused its own model; ``"unfinished"``: final stage
        ``stabilize``, ``optimize`` or ``validate``; ``"failed"``: final stage ``failed``, or
        no result.
    """
    if result is None:
        return "failed"
    stage = result.get("final_stage")
    if stage in ("stabilize", "optimize", "validate"):
        return "unfinished"
    if stage == "unverified":
        return "unverified"
    if stage != "identified":
        return "failed"

    def within(value, bound) -> bool:
        return value is not None and math.isfinite(value) and value <= bound

    phases = result.get("optimize") or []
    ident = result.get("identified") or {}
    ok = bool(phases) and all(within(p.get("P_error_relative"), P_TOLERANCE) for p in phases)
    ok = ok and within(ident.get("A_error_relative"), AB_TOLERANCE)
    if not ident.get("B_known", False):
        ok = ok and within(ident.get("B_error_relative"), AB_TOLERANCE)
    return CLASSES[0] if ok else CLASSES[1]


def run_metrics(result) -> dict:
    """Transient figures of a finished run.

    Parameters
    ----------
    result : RunResult
        A finished run (its ``simulation`` and ``controller.events`` are read).

    Returns
    -------
    dict
        ``peak_ratio``: ``max ||x|| / ||x0||`` over the whole run; ``t_handoff``: time of the
        first stage change away from ``stabilize`` (``None`` if none); ``handoff_ratio``: the
        peak of ``||x||`` from the hand-off on divided by its peak before it (``None``
        without a hand-off); ``t_identified``: simulated time at which the stage
        ``identified`` was entered (``None`` if never).
    """
    sim = result.simulation
    t = np.asarray(sim.t, dtype=float)
    norms = np.linalg.norm(np.asarray(sim.x, dtype=float), axis=1)
    x0 = float(norms[0]) if norms.size else 0.0
    peak = float(np.max(norms)) if norms.size else math.nan
    t_handoff = t_identified = None
    for e in result.controller.events:
        stage = getattr(e.stage, "value", e.stage)
        if t_handoff is None and stage != "stabilize":
            t_handoff = float(e.t)
        if t_identified is None and stage == "identified":
            t_identified = float(e.t)
    handoff_ratio = None
    if t_handoff is not None:
        before, after = norms[t < t_handoff], norms[t >= t_handoff]
        if before.size and after.size and before.max() > 0:
            handoff_ratio = float(after.max() / before.max())
    return {
        "peak_ratio": peak / x0 if x0 > 0 else math.nan,
        "t_handoff": t_handoff,
        "handoff_ratio": handoff_ratio,
        "t_identified": t_identified,
    }
