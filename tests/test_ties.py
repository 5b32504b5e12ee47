"""Tie rules: choices between candidates whose figures may differ only by rounding."""

import numpy as np

from intuitive_control.method.ties import TIE_FACTOR, displaces, preferred
from intuitive_control.method.validate import DETERMINED, is_determined


def test_a_later_candidate_wins_only_by_the_tie_factor():
    assert TIE_FACTOR == 2.0
    assert preferred([1.0, 0.51]) == 0  # within the factor: the preference stands
    assert preferred([1.0, 0.49]) == 1
    assert preferred([1.0, 0.3, 0.2]) == 1  # the first within the factor of the smallest
    assert preferred([np.nan, 5.0, np.inf]) == 1
    assert preferred([np.inf, np.nan]) == 0
    assert displaces(0.4, 1.0) and not displaces(0.6, 1.0)
    assert not displaces(np.nan, 1.0) and not displaces(np.inf, np.inf)


def test_rounding_level_figures_never_decide():
    """Figures that differ by the few per cent another kernel's rounding moves them never
    change a choice, whichever of them is smaller."""
    rng = np.random.default_rng(np.random.SeedSequence(20261219))
    for _ in range(200):
        base = 10.0 ** rng.uniform(-26, 2)
        figures = base * (1 + 0.1 * rng.uniform(-1, 1, size=rng.integers(2, 5)))
        assert preferred(figures) == 0
        assert not displaces(figures[1], figures[0])


def test_determined_regressions_and_singular_ones():
    rng = np.random.default_rng(np.random.SeedSequence(7))
    H = rng.normal(size=(40, 6))
    assert is_determined(H)
    H_scaled = H * np.array([1e-6, 1.0, 1e6, 1.0, 1.0, 3e3])  # columns in any units
    assert is_determined(H_scaled)
    singular = H.copy()
    singular[:, 5] = singular[:, 0] - 2 * singular[:, 1]  # rank 5, rounding leaves ~1e-16
    assert not is_determined(singular)
    # a ratio well above the threshold passes, well below fails
    U, _, Vt = np.linalg.svd(H, full_matrices=False)
    for ratio, expected in ((100 * DETERMINED, True), (DETERMINED / 100, False)):
        s = np.array([1.0, 0.5, 0.3, 0.2, 0.1, ratio])
        M = (U * s) @ Vt
        norms = np.linalg.norm(M, axis=0)
        got = np.linalg.svd(M / norms, compute_uv=False)
        assert (got[-1] / got[0] > DETERMINED) == expected
        assert is_determined(M) == expected
    assert not is_determined(H[:5])  # fewer rows than columns
    bad = H.copy()
    bad[0, 0] = np.inf
    assert not is_determined(bad)


def test_clean_windows_keep_the_first_phase_for_validation():
    """On clean windows the scores are rounding residue (here 1.6e-24, 1.6e-24 and 1.0e-24,
    whose smallest is the third): the first phase is kept however they compare."""
    from intuitive_control.method.conclude import informative_scores, most_informative_phase

    from .test_optimize import collect

    data = [collect(1000.0, seed=seed).data() for seed in (1, 2, 3)]
    assert not any(d.noisy for d in data)
    scores = informative_scores(data)
    assert max(scores) < 1e-22 and int(np.argmin(scores)) != 0  # rounding residue
    assert most_informative_phase(data) == 0
