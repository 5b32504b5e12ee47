"""Error bars of noisy runs by a block bootstrap over the test-function equations.

The standard errors of one regression (:func:`~.regression.scaled_lstsq`) describe that regression:
they leave out that a phase's gain comes out of an iteration on the same data, and that every
phase of a noisy run learns from the same windows, so that the errors of the ``P_i`` are
correlated and the identified ``A, B`` inherit that correlation. Over 100 seeded noisy
Harrier batches (noise 1e-3 of the state RMS, both weight pairs learned from each batch by
off-policy iteration; ``python benchmarks/bench_coverage.py`` before this module) the 95 %
intervals from the regressions held the truth in 93 % of the entries of ``P_1`` but 86 % of
``P_2``, and those propagated to the identified ``B`` in 74 %.

:func:`bootstrap_errors` resamples the equations instead, with replacement, in blocks of
:data:`BLOCK` neighbouring rows (test functions overlap their neighbours by half), learns
every phase again from each resample from the same starting gain, identifies ``A, B`` from
the resampled phases together, and fits the integral least-squares baseline to the same
resample; the standard errors are the standard deviations over the resamples. Each resample
learns a phase the way the phase was learned (the iteration or the model's LQR,
:func:`~.phase.learn`; the model's Riccati equation by Newton's method from the first
resample's gain, :mod:`~.riccati`: resamples differ by the error bars). On the same batches,
and on 100 more at noise 1e-2, its 95 % intervals held the truth in 92.1-98.7 % of the
entries of every quantity with the stopping rule (:data:`BOOTSTRAP_PRECISION`), and in
91.9-98.8 % with all 100 resamples (table in docs/method.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from .estimate import integral_least_squares
from .identify import identify
from .optimize import OptimizeSettings
from .phase import learn
from .settings import WeightPair
from .windows import WindowData

__all__ = [
    "BLOCK",
    "BOOTSTRAP_BATCH",
    "BOOTSTRAP_FIRST",
    "BOOTSTRAP_PRECISION",
    "BOOTSTRAP_REPLICATES",
    "BootstrapErrors",
    "bootstrap_errors",
    "spread_precision",
]

#: Rows per resampled block: a test function overlaps its neighbours by half, and the noise of
#: neighbouring rows is a differenced white noise (correlation -1/2) that a block boundary
#: breaks, which widens the intervals of directions the smooth regressors determine. Over the
#: batches of ``benchmarks/bench_coverage.py`` blocks of 4 held P_1, K_1 and the baseline's A in
#: 99.1-99.2 % of the entries (above the 90-99 % band), blocks of 16 held B in 90.1 %; blocks
#: of 8 keep every quantity within 91.9-98.8 %.
BLOCK = 8

#: Most resamples of :func:`bootstrap_errors`: normal draws give standard errors known to
#: about 7 % (``1 / sqrt(2 * 100)``).
BOOTSTRAP_REPLICATES = 100

#: The stopping rule: after :data:`BOOTSTRAP_FIRST` resamples and every
#: :data:`BOOTSTRAP_BATCH` after them, the resampling stops once every standard error is known
#: to :data:`BOOTSTRAP_PRECISION` (relative standard error of a standard deviation from ``k``
#: draws of kurtosis ``kappa``: ``sqrt((kappa - (k - 3)/(k - 1)) / (4 k))``; normal draws
#: reach 12.5 % at 32). Heavy-tailed draws go on up to :data:`BOOTSTRAP_REPLICATES`.
BOOTSTRAP_FIRST = 40
BOOTSTRAP_BATCH = 20
BOOTSTRAP_PRECISION = 0.125


@dataclass(frozen=True)
class BootstrapErrors:
    """Standard errors from :func:`bootstrap_errors` (``None`` where too few resamples gave
    an answer).

    Attributes
    ----------
    P_se, K_se : tuple of ndarray
        Per phase, of the entries of ``P_i`` (n x n) and ``K_i`` (m x n).
    se_A, se_B : ndarray or None
        Of the model identified from the phases.
    se_inverse_B : ndarray or None
        Of ``sym(B^-1)`` when ``B`` is square (``J`` of a rigid body).
    baseline_se_A, baseline_se_B : ndarray or None
        Of the integral least-squares baseline.
    replicates : int
        Resamples drawn (the stopping rule's count, at most the ``replicates`` asked for).
    """

    P_se: tuple
    K_se: tuple
    se_A: np.ndarray | None
    se_B: np.ndarray | None
    se_inverse_B: np.ndarray | None
    baseline_se_A: np.ndarray | None
    baseline_se_B: np.ndarray | None
    replicates: int


def _rows(data: WindowData, idx: np.ndarray) -> WindowData:
    fields = ("dxx", "Ixx", "Iux", "dx", "Ix", "Iu", "t0", "duration")
    return replace(data, **{f: getattr(data, f)[idx] for f in fields})


def _finite(samples: list) -> np.ndarray | None:
    """The finite samples stacked, if at least half of the resamples (and two) gave one."""
    good = [s for s in samples if s is not None and np.all(np.isfinite(s))]
    if len(good) < 2 or 2 * len(good) < len(samples):
        return None
    return np.array(good)


def _spread(samples: list) -> np.ndarray | None:
    """Standard deviation over the finite samples (see :func:`_finite`)."""
    good = _finite(samples)
    return None if good is None else np.std(good, axis=0, ddof=1)


def spread_precision(draws: np.ndarray) -> float:
    """Largest relative standard error of the standard deviations of ``draws`` along axis 0,
    from their kurtosis (entries that do not vary are left out; ``inf`` for fewer than 4
    draws).

    Parameters
    ----------
    draws : ndarray, shape (k, ...)
        ``k`` draws of a quantity.
    """
    k = len(draws)
    if k < 4:
        return np.inf
    dev = draws.reshape(k, -1) - draws.reshape(k, -1).mean(axis=0)
    m2 = np.mean(dev * dev, axis=0)
    varies = m2 > 0
    if not varies.any():
        return 0.0
    kurtosis = np.mean(dev[:, varies] ** 4, axis=0) / m2[varies] ** 2
    return float(np.sqrt(np.maximum(kurtosis - (k - 3) / (k - 1), 0.0) / (4 * k)).max())


def _converged(draws: dict) -> bool:
    """Whether every standard error of the draws so far is known to
    :data:`BOOTSTRAP_PRECISION` (a quantity without enough finite draws is not)."""
    series = [draws[k] for k in ("A", "B", "J", "bA", "bB")] + draws["P"] + draws["K"]
    for samples in series:
        if all(s is None for s in samples):
            continue  # never computed for this run (no identification, no square B)
        good = _finite(samples)
        if good is None or not spread_precision(good) <= BOOTSTRAP_PRECISION:
            return False
    return True


def bootstrap_errors(
    data: WindowData,
    weights: Sequence[WeightPair],
    K_starts: Sequence[np.ndarray],
    settings: OptimizeSettings,
    *,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
    model_based: Sequence[bool] | None = None,
    replicates: int = BOOTSTRAP_REPLICATES,
    seed: int = 0,
) -> BootstrapErrors:
    """Block-bootstrap standard errors of every phase learned from ``data``, of the model
    identified from them and of the baseline.

    Parameters
    ----------
    data : WindowData
        The windows every phase learned from; noisy data are resampled as the test-function
        equations they are learned from (:meth:`WindowData.learning`).
    weights : sequence of WeightPair
        The phases' weights.
    K_starts : sequence of ndarray
        The gain each phase's iteration started from.
    settings : OptimizeSettings
        Iteration settings.
    B, A : ndarray, optional
        What the controller was told (known ``B``; ``A = 0`` for a rigid body).
    shift : float
        The phases learned the LQR of ``(A + shift I, B)``.
    model_based : sequence of bool, optional
        Per phase, whether it was learned as the LQR of the least-squares model
        (:func:`~.phase.learn`); each resample learns it the same way. By default the
        iteration.
    replicates : int
        Most resamples: the resampling stops earlier once every standard error is known to
        :data:`BOOTSTRAP_PRECISION` (checked after :data:`BOOTSTRAP_FIRST` resamples and
        every :data:`BOOTSTRAP_BATCH` after them). The resamples are the same, in the same
        order, whenever it stops.
    seed : int
        Seed of the resampling (``numpy.random.SeedSequence``).
    """
    eq = data.learning()
    rows = eq.n_windows
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    L = min(BLOCK, rows)
    blocks = -(-rows // L)
    draws: dict[str, list] = {k: [] for k in ("A", "B", "J", "bA", "bB")}
    draws["P"] = [[] for _ in weights]
    draws["K"] = [[] for _ in weights]
    how = [False] * len(weights) if model_based is None else list(model_based)
    near: list = [None] * len(weights)  # a resample's LQR gain per phase, to start Newton from
    drawn = 0
    while drawn < replicates:
        if drawn >= BOOTSTRAP_FIRST and (drawn - BOOTSTRAP_FIRST) % BOOTSTRAP_BATCH == 0:
            if _converged(draws):
                break
        drawn += 1
        starts = rng.integers(0, max(rows - L + 1, 1), blocks)
        sub = _rows(eq, np.minimum(starts[:, None] + np.arange(L), rows - 1).ravel()[:rows])
        base = integral_least_squares(sub, B)  # also the model of every model-based phase
        learned = []
        for i, (w, K0, mb) in enumerate(zip(weights, K_starts, how, strict=True)):
            try:
                res = learn(
                    sub,
                    w,
                    K0,
                    settings,
                    B=B,
                    A=A,
                    shift=shift,
                    model_based=mb,
                    estimate=base,
                    errors=False,
                    near=near[i],
                )
            except (ValueError, np.linalg.LinAlgError):
                res = None
            if near[i] is None and res is not None and np.all(np.isfinite(res.K)):
                near[i] = res.K
            learned.append(res)
            draws["P"][i].append(None if res is None else res.P)
            draws["K"][i].append(None if res is None else res.K)
        ident = None
        if all(r is not None and np.all(np.isfinite(r.P)) for r in learned):
            try:
                ident = identify(
                    [r.P for r in learned],
                    [r.K for r in learned],
                    [w.Q for w in weights],
                    [w.R for w in weights],
                    B=B,
                    A=A,
                    shift=shift,
                )
            except (ValueError, np.linalg.LinAlgError):
                ident = None
        complete = ident is not None and ident.complete
        draws["A"].append(ident.A if complete else None)
        draws["B"].append(ident.B if complete else None)
        square = complete and ident.B.shape[0] == ident.B.shape[1]
        draws["J"].append(_sym_inverse(ident.B) if square else None)
        draws["bA"].append(base.A)
        draws["bB"].append(base.B)
    return BootstrapErrors(
        tuple(_spread(p) for p in draws["P"]),
        tuple(_spread(k) for k in draws["K"]),
        _spread(draws["A"]),
        _spread(draws["B"]),
        _spread(draws["J"]),
        _spread(draws["bA"]),
        _spread(draws["bB"]),
        drawn,
    )


def _sym_inverse(B: np.ndarray) -> np.ndarray | None:
    try:
        inv = np.linalg.inv(B)
    except np.linalg.LinAlgError:
        return None
    return 0.5 * (inv + inv.T)
