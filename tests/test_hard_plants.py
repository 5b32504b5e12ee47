"""Plants from the hard classes (issue 21): badly scaled plants that MRAC used to lose."""

from dataclasses import replace

import numpy as np
import pytest

from intuitive_control.config import parse_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.experiments.suite import suite_case
from intuitive_control.method.reference import ReferenceModel
from intuitive_control.method.stabilize import MAX_STEP_PHASE, MRAC, StabilizeSettings


def _run(kind, index):
    return run_scenario(parse_scenario(suite_case(kind, 0, index)))


def test_normalized_step_advances_the_loop_at_most_half_a_radian():
    ref = ReferenceModel(np.array([[-1.0, 1.0], [0.0, -2.0]]), None)
    mrac = MRAC(ref, np.array([[0.0], [1.0]]), StabilizeSettings(gamma=10.0))
    lam = float(np.linalg.eigvalsh(np.array([[0.0, 1.0]]) @ ref.P @ np.array([[0.0], [1.0]]))[0])
    for x_sq in (1e-6, 1.0, 1e6, 1e12):
        phase_sq = 1e-6 * 10.0 * lam * x_sq  # da = 1 ms
        m_sq = mrac.normalizer(1e-3, x_sq)
        assert phase_sq / m_sq <= MAX_STEP_PHASE**2 * (1 + 1e-12)
        if phase_sq <= MAX_STEP_PHASE**2:
            assert m_sq == 1.0  # small signals: the derived law, unchanged


@pytest.mark.parametrize("index", [17, 35])
def test_growth_is_answered_by_a_smaller_gain_not_failure(index):
    # scaled cases 17 (unstable) and 35 (stable): MRAC's error grew 1000x (415 at 16 s,
    # 1.4e4 at 4.4 s) and the runs failed; a restart with a 10x smaller gain identifies them
    result = _run("scaled", index)
    ctl = result.controller
    reasons = [e.reason for e in ctl.events]
    assert any("restarting MRAC" in r for r in reasons)
    assert ctl.stage.value == "identified", reasons[-1]


def test_growth_with_no_gain_cut_left_fails():
    scenario = parse_scenario(suite_case("scaled", 0, 35))
    settings = scenario.spec.settings
    no_cuts = replace(settings, stabilize=replace(settings.stabilize, gain_cuts=0))
    ctl = run_scenario(replace(scenario, spec=replace(scenario.spec, settings=no_cuts))).controller
    assert ctl.stage.value == "failed"
    assert "grew" in ctl.events[-1].reason


def test_stiff_phase_ends_when_the_kept_estimate_is_determined():
    # FS (flexible satellite, input gain 1.3e-5): the clean iteration's relative SE stays above
    # se_tol, while the model's LQR, which the phase keeps, is determined at once; the phases
    # ran on for thousands of windows and the model was identified at 27.7 s
    from intuitive_control.experiments.suite import run_metrics
    from intuitive_control.report import result_to_dict

    result = _run("published", 14)
    d = result_to_dict(result)
    assert d["outcome"] == "identified"
    assert run_metrics(result)["t_identified"] < 19.0
    max_windows = result.controller.settings.optimize.max_windows
    assert all(p["n_windows"] < max_windows / 20 for p in d["optimize"])
    assert max(p["P_error_relative"] for p in d["optimize"]) < 1e-8


def _wrong_sign(condition: float):
    """A wrong sgn(L*): every restart of MRAC grows; checks 30 s apart."""
    from intuitive_control import ControllerSettings, HybridController, simulate
    from intuitive_control.method.settings import SupervisorSettings
    from intuitive_control.plants import LinearPlant

    A, B = np.array([[0.5, 1.0], [0.0, 0.3]]), np.array([[0.0], [1.0]])
    stab = StabilizeSettings(max_time=60.0, check_interval=30.0)
    sup = SupervisorSettings(certificate_condition=condition)
    ctl = HybridController(
        reference=ReferenceModel(np.array([[0.0, 1.0], [-4.0, -4.0]]), B),
        weights=[(np.eye(2), np.eye(1))],
        sign_L=-1,
        settings=ControllerSettings(stabilize=stab, supervisor=sup),
    )
    return simulate(LinearPlant(A, B), ctl, [1.0, 0.0], t_final=3.0), ctl


def test_growth_is_answered_by_a_certificate_at_once():
    # the growth excited the plant: its windows are offered to the certificates at the next
    # sample, not one check interval (here 30 s) later, while MRAC with the cut gain, of the
    # wrong sign, would grow on
    result, ctl = _wrong_sign(1e8)
    cut = next(e.t for e in ctl.events if "restarting MRAC" in e.reason)
    handed = next(e.t for e in ctl.events if e.stage.value == "optimize")
    assert 0 < handed - cut <= 1.5 / ctl.settings.sample_rate
    peak = np.linalg.norm(result.x, axis=1).max()
    assert peak < 1.5 * np.linalg.norm(result.x[result.t <= handed], axis=1).max()  # 1.10


def test_growth_over_all_restarts_is_capped():
    # where no gain can be certified (no data are conditioned within 1.01), the growth
    # passes failure_factor^2 times the first error: failed there
    result, ctl = _wrong_sign(1.01)
    reasons = [e.reason for e in ctl.events]
    assert sum("restarting MRAC" in r for r in reasons) == 1
    assert ctl.stage.value == "failed" and "over all restarts" in reasons[-1]
    failed_at = ctl.events[-1].t
    peak = np.linalg.norm(result.x[result.t <= failed_at], axis=1).max()
    assert 1e6 < peak < 2e6  # failure_factor^2 = 1e6 times |x0| = 1, one sample beyond


def test_updated_triangular_factor_gives_the_data_matrix_rank_and_condition():
    # a 13-state plant's first second under MRAC: rank-deficient windows, beyond the Gram
    # matrix's resolution, so the condition comes from singular values; asked as windows
    # arrive, the updated factor agrees with a decomposition of the whole data matrix
    from intuitive_control.method.recorder import recorder_for
    from intuitive_control.method.regression import regression_condition

    scenario = parse_scenario(suite_case("large", 0, 4)).with_run(t_final=1.0)
    result = run_scenario(scenario)
    sim, settings = result.simulation, result.controller.settings
    recorder = recorder_for(settings, sim.x.shape[1], sim.u.shape[1], 1)
    recorder.start(sim.t[0], sim.x[0])
    figures = []
    for k in range(1, len(sim.t)):
        recorder.add(sim.t[k], sim.x[k], sim.u[k - 1])
        if k % 300 == 0:
            for with_input in (True, False):
                rank, cond = recorder.condition(with_input=with_input, limit=1e8)
                ref = regression_condition(recorder.data(), with_input=with_input)
                assert rank == ref[0]
                assert cond == pytest.approx(ref[1], rel=1e-6) or cond == ref[1] == np.inf
                figures.append((rank, cond))
    assert len(figures) == 6 and any(rank < 130 for rank, _ in figures)
