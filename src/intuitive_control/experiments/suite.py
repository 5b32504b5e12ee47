"""Seeded suites of random linear plants that meet the method's assumptions.

Every plant of a suite is a scenario dict for :func:`~intuitive_control.config.parse_scenario`
drawn from one :class:`numpy.random.SeedSequence`, so any case can be rebuilt from the seed
recorded in its ``description``. ``plant_suite(N, S, kind)`` draws the classes of
:data:`PLANT_CLASSES`: the default class below, the stiff, scaled, slow and large classes of
:mod:`.classes`, and the fixed set of published models of :mod:`.published`. The default class:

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
running the controller: :func:`classify` sorts a run's result dict into an outcome class,
:func:`not_identified_reason` says in one line why a run is not identified and accurate, and
:func:`run_metrics` measures its transients.
"""

from __future__ import annotations

import math

import numpy as np

from .classes import CLASS_CASES
from .draw import (
    PBH_MARGIN,
    case_generator,
    case_name,
    draw_case,
    pbh_margin,
    seed_label,
)
from .published import published_cases

__all__ = [
    "AB_TOLERANCE",
    "CLASSES",
    "P_TOLERANCE",
    "PBH_MARGIN",
    "PLANT_CLASSES",
    "case_seed",
    "classify",
    "not_identified_reason",
    "pbh_margin",
    "plant_suite",
    "random_plant_case",
    "run_metrics",
    "suite_case",
]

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
#: The plant classes of :func:`plant_suite` (``published`` is the fixed set of
#: :mod:`.published`).
PLANT_CLASSES = ("default", "stiff", "scaled", "slow", "large", "published")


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


def random_plant_case(
    seed: int | np.random.SeedSequence,
    *,
    n: int | None = None,
    m: int | None = None,
    case: str | None = None,
    name: str | None = None,
) -> dict:
    """One random plant of the default class, as a scenario dict for ``parse_scenario``.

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
    The draws are made in a fixed order (:func:`.draw.draw_case`) and redrawn (with the same
    generator) until the plant meets the class: ``||A||_2`` in ``[0.1, 20]``, PBH margin at
    least :data:`PBH_MARGIN`.
    """
    ss, rng = case_generator(seed)
    d = draw_case(rng, n=n, m=m, case=case, label=seed_label(ss))
    description = f"random plant, seed {seed_label(ss)}: {', '.join(d.traits())}"
    return d.scenario(name or case_name("random", ss), description)


def suite_case(kind: str, seed: int, index: int) -> dict:
    """Case ``index`` of the suite of class ``kind`` drawn from ``seed``.

    Parameters
    ----------
    kind : str
        One of :data:`PLANT_CLASSES`.
    seed : int
        Seed of the suite (ignored by ``published``, a fixed set).
    index : int
        0-based case number.
    """
    if kind == "default":
        return random_plant_case(case_seed(seed, index))
    if kind == "published":
        return published_cases()[index]
    if kind not in CLASS_CASES:
        raise ValueError(f"plant class must be one of {', '.join(PLANT_CLASSES)}, got {kind!r}")
    return CLASS_CASES[kind](case_seed(seed, index))


def plant_suite(n_plants: int, seed: int, kind: str = "default") -> list[dict]:
    """``n_plants`` cases of class ``kind``, case ``i`` from ``case_seed(seed, i)``.

    Parameters
    ----------
    n_plants : int
        Number of cases (for ``published``: the first ``n_plants`` models).
    seed : int
        Seed of the suite.
    kind : str
        One of :data:`PLANT_CLASSES`; ``default`` is :func:`random_plant_case`.
    """
    return [suite_case(kind, seed, i) for i in range(int(n_plants))]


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


def not_identified_reason(result: dict | None) -> str:
    """Why a run is not ``identified, accurate``, in one line (``""`` when it is).

    Parameters
    ----------
    result : dict or None
        ``result_to_dict`` of the run, or ``None`` when the run raised.

    Returns
    -------
    str
        For a wrong identification the errors beyond their bounds; otherwise the outcome, the
        final stage and time, and the last stage change or event of the run's log with its
        time, stage and reason.
    """
    if result is None:
        return "no result"
    cls = classify(result)
    if cls == CLASSES[0]:
        return ""
    if cls == CLASSES[1]:
        ident = result.get("identified") or {}
        errors = [
            ("P", p.get("P_error_relative"), P_TOLERANCE, f" (phase {i + 1})")
            for i, p in enumerate(result.get("optimize") or [])
        ]
        errors.append(("A", ident.get("A_error_relative"), AB_TOLERANCE, ""))
        if not ident.get("B_known", False):
            errors.append(("B", ident.get("B_error_relative"), AB_TOLERANCE, ""))
        missed = [
            f"{k} error {'not computable' if v is None else format(v, '.1e')}{where} > {bound:g}"
            for k, v, bound, where in errors
            if v is None or not math.isfinite(v) or v > bound
        ]
        return "identified, but " + "; ".join(missed or ["no phase learned"])
    line = (
        f"{result.get('outcome')} in {result.get('final_stage')} at t = "
        f"{result.get('t_end', math.nan):.1f} s"
    )
    stages = result.get("stages") or []
    if stages:
        e = stages[-1]
        line += f"; last: {e['stage']} at {e['t']:.1f} s: {e['reason']}"
    return line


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
