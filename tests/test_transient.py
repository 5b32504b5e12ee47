"""The transient a gain would start (method/transient.py) and the gentler gain handed on where
the certified one's is predicted to leave the envelope (issue 21, the hand-off rule)."""

import math

import numpy as np
import pytest
from scipy.linalg import expm

from intuitive_control.config import parse_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.experiments.suite import run_metrics, suite_case
from intuitive_control.method.design import lqr_gain
from intuitive_control.method.settings import WeightPair
from intuitive_control.method.transient import gentler_gain, predicted_peak


def _sampled_peak(A, B, K, x, period, steps):
    """The sampled loop stepped one hold at a time, with its own exponential."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = A * period, B * period
    E = expm(M)
    Phi, Gam = E[:n, :n], E[:n, n:]
    z, peak = np.array(x, dtype=float), float(np.linalg.norm(x))
    for _ in range(steps):
        z = (Phi - Gam @ K) @ z
        peak = max(peak, float(np.linalg.norm(z)))
    return peak


def test_predicted_peak_is_the_sampled_loops_peak():
    # a non-normal stable loop: |x| grows about 12x before it decays
    A = np.array([[-1.0, 50.0], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    K = np.array([[0.0, 0.5]])
    x = np.array([0.0, 1.0])
    peak = predicted_peak(A, B, K, x, 2e-3)
    assert peak > 10.0
    assert peak == pytest.approx(_sampled_peak(A, B, K, x, 2e-3, 20000), rel=1e-9)
    # an input held too long makes the sampled loop unstable: no peak
    assert predicted_peak(A, B, np.array([[0.0, 5000.0]]), x, 2e-3) == math.inf
    assert predicted_peak(np.eye(2), B, np.zeros((1, 2)), x, 2e-3) == math.inf


def test_gentler_gain_only_where_the_transient_leaves_the_limit():
    A = np.array([[0.5, 40.0], [0.0, -1.0]])
    B = np.eye(2)
    Q, R = np.diag([1e-4, 1.0]), np.diag([1e2, 1.0])  # cheap x1, dear u1: x1 swings
    x = np.array([0.0, 1.0])
    K = lqr_gain(A, B, WeightPair(Q, R))
    peak = predicted_peak(A, B, K, x, 2e-3)
    assert peak > 10.0  # the cost's own gain carries |x| 15x its start
    gain, before, after = gentler_gain(A, B, K, Q, R, x, 2.0, 2e-3)
    assert gain is not None and before == peak
    assert after == pytest.approx(predicted_peak(A, B, gain, x, 2e-3), rel=1e-12)
    assert 2.0 * after < peak  # smaller by the tie factor (5.7 against 15.4)
    assert gentler_gain(A, B, K, Q, R, x, 1.01 * peak, 2e-3)[0] is None  # within the limit
    # a model that predicts the certified loop not to decay contradicts the certificate:
    # it chooses no gain (on the rig's filtered rate, such a model led a run out of the envelope)
    unstable = np.zeros((2, 2))
    assert gentler_gain(A, B, unstable, Q, R, x, 2.0, 2e-3) == (None, math.inf, math.inf)


@pytest.mark.parametrize("index, gentle", [(4, True), (25, False), (37, False)])
def test_scaled_plants_hold_the_hand_off_rule(index, gentle):
    # scaled 4 (the model's LQR gain carried |x| 14x above its hand-off value, 4.4x the
    # stabilize peak, and the run ended incomplete): the gentler gain keeps it within twice
    # the peak (0.235); 25 and 37 (handed on 1 s after a gain cut, their unstable modes grown
    # meanwhile: 2.39x and 3.22x, 25 still 1.91x with the gentler gain) are handed on at the
    # sample after the cut, within it (1.37, 1.00); all three are identified
    result = run_scenario(parse_scenario(suite_case("scaled", 0, index)))
    reasons = [e.reason for e in result.controller.events]
    gentler = "handed on instead the model's LQR gain for the norm"
    assert any(gentler in r for r in reasons) == gentle
    assert run_metrics(result)["handoff_ratio"] <= 2.0
    assert result.controller.stage.value == "identified", reasons[-1]
