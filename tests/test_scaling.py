"""Scale-free learning (issue 21): a plant in other units is identified in the same steps."""

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

from intuitive_control.config import parse_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.experiments.suite import suite_case
from intuitive_control.method.conclude import validate_identified
from intuitive_control.method.design import extra_weights, is_positive_definite
from intuitive_control.method.excitation import SumOfSines
from intuitive_control.method.identify import identify
from intuitive_control.method.optimize import off_policy_iteration
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.method.scaling import Scales, identify_scaled
from intuitive_control.method.settings import WeightPair
from intuitive_control.method.stages import PhaseRecord
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.report import result_to_dict

K0 = np.array([[0.0049, 2.1728, 0.3314, 3.1665], [0.2112, 0.5760, -1.9938, 1.9219]])
W1 = WeightPair(np.eye(4), np.eye(2))
W2 = extra_weights(W1, 0)


def _units(seed):
    """Seeded diagonal units log-uniform in [1e-3, 1e3] (``x' = dx x``, ``u' = du u``)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    return 10.0 ** rng.uniform(-3, 3, 4), 10.0 ** rng.uniform(-3, 3, 2)


def _plant(dx, du):
    """The Harrier, its stabilizing gain and the weights of the same costs in other units."""
    A = HARRIER_A * dx[:, None] / dx[None, :]
    B = HARRIER_B * dx[:, None] / du[None, :]
    K = K0 * du[:, None] / dx[None, :]
    weights = [WeightPair(w.Q / np.outer(dx, dx), w.R / np.outer(du, du)) for w in (W1, W2)]
    return A, B, K, weights


def _record(A, B, K, dx, du, *, windows, seed):
    """Windows of the plant under ``u = -K x + Du d`` from the Harrier's ``x0`` in its units."""
    h = 1e-3
    Phi, Gam = zoh_discretize(A, B, h)
    d = SumOfSines(2, amplitude=0.1, seed=seed)
    x, t = dx * np.array([0.1, 0.2, -0.1, 0.5]), 0.0
    rec = WindowRecorder(4, 2, 0.01, 2)
    rec.start(t, x)
    u = np.zeros(2)
    while rec.n_windows < windows:
        if rec.block_start:
            u = -K @ x + du * d(t)
        x = Phi @ x + Gam @ u
        t += h
        rec.add(t, x, u)
    return rec.data()


def _identify(dx, du):
    """Learn both weight pairs from one batch, identify, validate on fresh windows; what was
    decided, and the errors in the plant's own units (validation's misfit itself is measured
    in the user's units, docs/method.md "Scale-free numerics")."""
    A, B, K, weights = _plant(dx, du)
    data = _record(A, B, K, dx, du, windows=80, seed=3)
    results = [off_policy_iteration(data, w.Q, w.R, K) for w in weights]
    learned = (
        [r.P for r in results],
        [r.K for r in results],
        [w.Q for w in weights],
        [w.R for w in weights],
    )
    ident = identify_scaled(learned, Scales.measured(data, weights[0].R))
    phases = [
        PhaseRecord(i + 1, w, K, r, 0.0, 0.8, 80, r.condition)
        for i, (w, r) in enumerate(zip(weights, results, strict=True))
    ]
    fresh = _record(A, B, K, dx, du, windows=30, seed=5)
    verdict = validate_identified(fresh, ident, None, phases, weights[0], tol=0.01)
    own_P = [r.P * np.outer(dx, dx) for r in results]
    P_star = [solve_continuous_are(HARRIER_A, HARRIER_B, w.Q, w.R) for w in (W1, W2)]
    decisions = (
        [r.iterations for r in results],
        [bool(r.converged) for r in results],
        [is_positive_definite(r.P) for r in results],
        ident.rank,
        verdict.validation.passed,
    )
    errors = np.array(
        [np.linalg.norm(P - Ps) / np.linalg.norm(Ps) for P, Ps in zip(own_P, P_star, strict=True)]
        + [
            np.linalg.norm(ident.A * dx[None, :] / dx[:, None] - HARRIER_A)
            / np.linalg.norm(HARRIER_A),
            np.linalg.norm(ident.B * du[None, :] / dx[:, None] - HARRIER_B)
            / np.linalg.norm(HARRIER_B),
        ]
    )
    return decisions, errors, learned


def test_plain_identification_in_spread_units_loses_rank():
    # what scaled 18, 19, 24, 46 met: P in units spread over 2.4e5 (seed 4) gives rank(H) of
    # 11 < 16 from exact Riccati solutions, and A 100 % off
    dx, du = _units(4)
    A, B, _, weights = _plant(dx, du)
    Ps = [solve_continuous_are(A, B, w.Q, w.R) for w in weights]
    Ks = [np.linalg.solve(w.R, B.T @ P) for w, P in zip(weights, Ps, strict=True)]
    learned = (Ps, Ks, [w.Q for w in weights], [w.R for w in weights])
    assert identify(*learned).rank < 16
    ident = identify_scaled(learned, Scales(dx, du))
    assert ident.rank == 16
    assert np.linalg.norm(ident.A - A) / np.linalg.norm(A) < 1e-9


@pytest.mark.parametrize("seed", [1, 2, 4])
def test_units_change_no_decision_and_no_error(seed):
    base_decisions, base_errors, _ = _identify(np.ones(4), np.ones(2))
    dx, du = _units(seed)
    decisions, errors, _ = _identify(dx, du)
    assert base_decisions[3] == 16 and base_decisions[4]  # identified and verified
    assert decisions == base_decisions
    # the same to two or three digits (largest difference 0.33 %, the P errors of 3e-9 and
    # 1e-8 near the rounding of the simulation in other units)
    np.testing.assert_allclose(errors, base_errors, rtol=1e-2)


@pytest.mark.parametrize("index", [24, 37, 40])
def test_scaled_plants_that_units_kept_from_identification(index):
    # scaled 24 (units spread 6.8e5): "rank(H) = 24 < n^2 = 36" and no weight pair left;
    # 37: the fresh quadratic regression (condition 1e9) 0.2..1.2 off a model right to 2e-7,
    # now the linear identity of the same windows; 40: the inputs' RMS scales gave the
    # Riccati solver an R of condition 1e20 (phase misfit inf). Each is now identified
    # (relative P 7.5e-9 / 2.8e-7 / 3.2e-6, A 1.4e-6 / 3.2e-6 / 2.7e-5)
    d = result_to_dict(run_scenario(parse_scenario(suite_case("scaled", 0, index))))
    assert d["outcome"] == "identified", d["stages"][-1]["reason"]
    assert max(p["P_error_relative"] for p in d["optimize"]) < 3e-5
    assert d["identified"]["A_error_relative"] < 3e-4
