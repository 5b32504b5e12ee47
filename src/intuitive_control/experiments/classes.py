"""The hard plant classes of the robustness suite: stiff, scaled, slow and large plants.

Each class is drawn like the default class (:func:`.suite.random_plant_case`, the steps of
:func:`.draw.draw_case`): controllability margin, reference model ``Am = A - B K`` of an LQR
gain with ``Bm = B`` and ``sign_L = 1``, about 15 % ``known-b``, two weight pairs, everything
else at its default, case ``i`` of seed ``S`` from ``case_seed(S, i)``. What differs:

* ``stiff``: the ratio of the largest to the smallest mode magnitude is log-uniform in
  ``[1e3, 1e4]``, around a centre log-uniform in ``[0.3, 3]`` rad/s (so the slowest mode is
  0.003 to 0.095 rad/s, the fastest 9.5 to 300 rad/s and stable; the other modes lie between,
  unstable ones with real parts <= 1.5), n = 2..8, m = 1..3;
* ``scaled``: default case ``i`` in other units, ``x' = Dx x``, ``u' = Du u`` with the
  diagonal entries of ``Dx`` and ``Du`` log-uniform in ``[1e-3, 1e3]`` (drawn after the
  default case from the same generator): ``A' = Dx A Dx^-1``, ``B' = Dx B Du^-1``, the
  reference model alike, ``x0' = Dx x0``, and the weights of the same cost,
  ``Q' = Dx^-1 Q Dx^-1``, ``R' = Du^-1 R Du^-1``;
* ``slow``: a default-class plant without the stiff trait (mode magnitudes within a ratio of
  80) in a time unit ``tau`` times longer, ``A' = A / tau``, ``B' = B / tau``, ``Am' = Am / tau``,
  with ``tau`` log-uniform over the range that puts every mode magnitude in
  ``[1e-4, 1e-2]`` rad/s (time constants 1e2 to 1e4 s); the weights stay, so the reference
  gain and the LQR gains are those of the plant in the original time;
* ``large``: the default construction with n = 10..30 states and m = 1..4 inputs.

**Margin.** The stiff and large classes ask ``sigma_min([lambda I - A, B]) >= 1e-2 ||B||_2``
at every eigenvalue (:func:`.draw.input_margin`) instead of the default ``1e-2 ||[A, B]||_2``:
that one is dominated by the fastest modes, 1e3 to 1e4 times the slowest in a stiff plant, and
30 modes within [0.1, 8] rad/s lie too close together for a single input to meet it.

**Sample rate.** The default 1 kHz is kept unless the case's fastest mode (open loop, the
reference model, the LQR closed loop of each weight pair) exceeds 50 rad/s: then
``[simulation] sample_rate`` is :data:`SAMPLES_PER_RADIAN` (20) times that frequency, rounded
up to a whole kHz, so that ``omega T <= 0.05`` (1 kHz learns the diesel engine's 85 rad/s mode
to 1e-10, ``omega T = 0.085``). Of the first 50 cases of seed 0 of each class only stiff ones
reach it (and four of the published models).
"""

from __future__ import annotations

import math

import numpy as np

from ..method.design import lqr_gain
from ..method.settings import WeightPair
from .draw import (
    Draw,
    Modes,
    case_generator,
    case_name,
    draw_case,
    input_margin,
    seed_label,
)

__all__ = [
    "CLASS_CASES",
    "DEFAULT_SAMPLE_RATE",
    "SAMPLES_PER_RADIAN",
    "fastest_mode",
    "large_case",
    "sample_rate_for",
    "scaled_case",
    "slow_case",
    "stiff_case",
    "stiff_modes",
]

#: The scenario's default sample rate in Hz.
DEFAULT_SAMPLE_RATE = 1000.0
#: Samples per second per rad/s of the fastest mode (``omega T <= 1 / 20``).
SAMPLES_PER_RADIAN = 20.0

_STIFF_SPREAD = (1e3, 1e4)
_STIFF_CENTRE = (0.3, 3.0)
_UNIT_RANGE = (1e-3, 1e3)
_SLOW_BAND = (1e-4, 1e-2)


def _weight(value, k: int) -> np.ndarray:
    """A scenario weight (a number: that times I; a list: a diagonal) as a k x k matrix."""
    v = np.asarray(value, dtype=float)
    return v * np.eye(k) if v.ndim == 0 else np.diag(v)


def fastest_mode(A, B, Am, weights) -> float:
    """Largest ``|lambda|`` of ``A``, ``Am`` and each weight pair's LQR closed loop.

    Parameters
    ----------
    A, B : array_like
        The plant.
    Am : array_like
        The reference model.
    weights : list of dict
        The scenario's ``[[weights]]`` (``Q``, ``R`` as numbers or diagonals).
    """
    A, B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
    n, m = B.shape
    loops = [A, np.asarray(Am, dtype=float)]
    for w in weights:
        K = lqr_gain(A, B, WeightPair(_weight(w["Q"], n), _weight(w["R"], m)))
        loops.append(A - B @ K)
    return max(float(np.abs(np.linalg.eigvals(M)).max()) for M in loops)


def sample_rate_for(A, B, Am, weights) -> float | None:
    """The sample rate a case needs, or ``None`` where the default 1 kHz suffices.

    Parameters
    ----------
    A, B : array_like
        The plant.
    Am : array_like
        The reference model.
    weights : list of dict
        The scenario's ``[[weights]]``, as for :func:`fastest_mode`.

    Returns
    -------
    float or None
        :data:`SAMPLES_PER_RADIAN` times the fastest mode in rad/s, rounded up to a whole kHz,
        when that exceeds :data:`DEFAULT_SAMPLE_RATE`.
    """
    rate = 1000.0 * math.ceil(SAMPLES_PER_RADIAN * fastest_mode(A, B, Am, weights) / 1000.0)
    return rate if rate > DEFAULT_SAMPLE_RATE else None


def stiff_modes(rng, n, unstable, stiff, light):
    """The stiff class's open-loop modes.

    Parameters
    ----------
    rng : numpy.random.Generator
        The case's generator.
    n : int
        Number of states.
    unstable : bool
        Whether the plant gets unstable modes.
    stiff : bool
        Ignored: every plant of the class is stiff.
    light : bool
        Whether the plant gets a lightly damped pair (``|zeta| < 0.1``).

    Notes
    -----
    The slowest mode is real (the first unstable one when the plant is unstable), the fastest
    stable: real, or a lightly damped pair when the plant has one and room for it. The others
    have magnitudes log-uniform between them; a lightly damped pair among them otherwise.
    """
    modes = Modes(rng, unstable)
    spread = math.exp(rng.uniform(*np.log(_STIFF_SPREAD)))
    centre = math.exp(rng.uniform(*np.log(_STIFF_CENTRE)))
    slow, fast = centre / math.sqrt(spread), centre * math.sqrt(spread)
    modes.fixed(modes.side(True) * slow)
    slots = n - 1
    if light and slots >= 2:
        modes.pair(-1.0, 0.005, 0.1, fast, fast, stable_limit=math.inf)
        slots -= 2
        light = False
    else:
        modes.fixed(-fast)
        slots -= 1
    while slots > 0:
        if slots >= 2 and (light or rng.random() < 0.4):
            zeta = (0.005, 0.1) if light else (0.1, 0.9)
            modes.pair(modes.side(False), *zeta, slow, fast, stable_limit=math.inf)
            slots -= 2
            light = False
        else:
            modes.real(modes.side(False), slow, fast, stable_limit=math.inf)
            slots -= 1
    return modes


def _scenario(d: Draw, prefix: str, ss, extra: list[str]) -> dict:
    rate = sample_rate_for(d.A, d.B, d.Am, d.weights)
    traits = [*d.traits(), *extra, *([f"fs={rate:g}"] if rate is not None else [])]
    description = f"{prefix} plant, seed {seed_label(ss)}: {', '.join(traits)}"
    return d.scenario(case_name(prefix, ss), description, rate)


def stiff_case(seed) -> dict:
    """One plant of the stiff class, as a scenario dict.

    Parameters
    ----------
    seed : int or SeedSequence
        Everything is drawn from its generator; the seed is in the description, with the
        mode spread (``spread=``) and the sample rate when it is raised (``fs=``).
    """
    ss, rng = case_generator(seed)
    d = draw_case(
        rng,
        modes=stiff_modes,
        norm_range=(0.0, math.inf),
        margin=input_margin,
        label=seed_label(ss),
    )
    mags = np.abs(d.eigs)
    return _scenario(d, "stiff", ss, [f"spread={mags.max() / mags.min():.2g}"])


def scaled_case(seed) -> dict:
    """Default case of ``seed`` in other units (``units=``: largest over smallest factor).

    Parameters
    ----------
    seed : int or SeedSequence
        The default case of this seed is drawn first, then the unit factors.
    """
    ss, rng = case_generator(seed)
    d = draw_case(rng, label=seed_label(ss))
    n, m = d.B.shape
    lo, hi = np.log(_UNIT_RANGE)
    tx, tu = np.exp(rng.uniform(lo, hi, n)), np.exp(rng.uniform(lo, hi, m))
    factors = np.concatenate([tx, tu])
    scaled = d.transformed(np.diag(tx), np.diag(tu))
    return _scenario(scaled, "scaled", ss, [f"units={factors.max() / factors.min():.2g}"])


def slow_case(seed) -> dict:
    """A non-stiff default-class plant slowed down by ``tau`` (``tau=`` in the description).

    Parameters
    ----------
    seed : int or SeedSequence
        The plant is drawn first (with the stiff trait off), then ``tau``.
    """
    ss, rng = case_generator(seed)
    d = draw_case(rng, stiff=False, label=seed_label(ss))
    mags = np.abs(d.eigs)
    lo, hi = mags.max() / _SLOW_BAND[1], mags.min() / _SLOW_BAND[0]
    tau = math.exp(rng.uniform(math.log(lo), math.log(hi)))
    n, m = d.B.shape
    slow = d.transformed(np.eye(n), np.eye(m), time_scale=tau)
    return _scenario(slow, "slow", ss, [f"tau={tau:.2g}"])


def large_case(seed) -> dict:
    """One plant of the default construction with n = 10..30, m = 1..4.

    Parameters
    ----------
    seed : int or SeedSequence
        Everything is drawn from its generator.
    """
    ss, rng = case_generator(seed)
    d = draw_case(rng, n_range=(10, 30), m_max=4, margin=input_margin, label=seed_label(ss))
    return _scenario(d, "large", ss, [])


#: The class generators by name; each takes a seed (int or ``SeedSequence``).
CLASS_CASES = {
    "stiff": stiff_case,
    "scaled": scaled_case,
    "slow": slow_case,
    "large": large_case,
}
