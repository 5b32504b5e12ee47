"""Real time: solves off the sampling path, the frozen recorder view, the fixed-rate loop,
reset, listeners and input limits."""

from __future__ import annotations

import gc
import sys
import time
import weakref
from dataclasses import replace

import numpy as np
import pytest

from intuitive_control.checks import ConfigError
from intuitive_control.config import load_scenario
from intuitive_control.evaluation.truth import scenario_true_P
from intuitive_control.experiments import build_controller
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.method.reference import zoh_discretize
from intuitive_control.method.solver import Solver
from intuitive_control.method.stabilize import MRAC, StabilizeSettings
from intuitive_control.realtime import run_realtime
from intuitive_control.sim import simulate

HARRIER = load_scenario("harrier-unknown-ab")


def _with_solves(mode, **more):
    spec = HARRIER.spec
    return replace(spec, settings=replace(spec.settings, solves=mode, **more))


def _run(spec):
    ctl = build_controller(spec)
    sim = simulate(HARRIER.simulation.plant, ctl, HARRIER.simulation.x0)
    return ctl, sim


def test_deferred_solves_repeat_exactly_and_switch_after_the_delay():
    inline, _ = _run(HARRIER.spec)
    first, sim1 = _run(_with_solves("deferred", solve_delay=0.05))
    second, sim2 = _run(_with_solves("deferred", solve_delay=0.05))
    assert first.outcome == second.outcome == "identified"
    np.testing.assert_array_equal(sim1.u, sim2.u)  # the same run twice: the same arithmetic
    # every decision comes 50 samples after its request: the hand-off of the inline run at
    # 2.0 s (a certificate check) is at 2.05 s
    assert inline.events[1].t == pytest.approx(2.0, abs=1e-9)
    assert first.events[1].t == pytest.approx(2.05, abs=1e-9)
    A = HARRIER.simulation.truth.A
    assert np.linalg.norm(first.identification.A - A) / np.linalg.norm(A) < 1e-5


def test_background_solves_reach_identification():
    """When the answers arrive depends on the machine, so the windows differ from run to run
    (relative A errors of 1e-6 to 1.1e-5 were seen). A real-time loop waits between samples
    and the solver thread runs meanwhile; the sampling path itself never gives the
    interpreter up (its small products hold it), so a simulation that runs flat out would
    starve the solver: this one yields at every sample, as the loop's wait does."""

    def measure(t, x):
        time.sleep(0)
        return x

    ctl = build_controller(_with_solves("background"))
    simulate(HARRIER.simulation.plant, ctl, HARRIER.simulation.x0, measure=measure)
    assert ctl.outcome == "identified"
    A = HARRIER.simulation.truth.A
    assert np.linalg.norm(ctl.identification.A - A) / np.linalg.norm(A) < 5e-5


def test_solver_rejects_unknown_modes_and_reraises_errors():
    with pytest.raises(ConfigError, match="solves must be one of"):
        Solver("sometimes")

    def fail():
        raise ValueError("boom")

    for mode in ("inline", "deferred"):
        job = Solver(mode, 2).submit(fail, lambda t, x, a: a)
        while not job.due():
            pass
        with pytest.raises(ValueError, match="boom"):
            job.answer()


def test_a_frozen_view_ignores_later_samples_and_restarts():
    rng = np.random.default_rng(np.random.SeedSequence(3))
    rec = WindowRecorder(2, 1, 0.01, 2)
    rec.start(0.0, rng.normal(size=2))
    t = 0.0
    for _ in range(200):
        t += 1e-3
        rec.add(t, rng.normal(size=2), rng.normal(size=1))
    view = rec.frozen()
    before = view.data()
    for _ in range(100):
        t += 1e-3
        rec.add(t, rng.normal(size=2), rng.normal(size=1))
    rec.start(t, np.zeros(2))
    after = view.data()
    assert view.n_windows == before.n_windows == 20
    np.testing.assert_array_equal(after.Ixx, before.Ixx)
    np.testing.assert_array_equal(after.Iux, before.Iux)
    assert rec.n_windows == 0


class _FakeClock:
    """A clock that advances only when told to (and by sleeping)."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def sleep(self, seconds):
        self.now += seconds


def test_the_loop_counts_overruns_and_skips_late_sample_times():
    clock = _FakeClock()

    class Slow:
        calls = 0

        def step(self, t, x):
            Slow.calls += 1
            clock.now += 2.5e-3 if Slow.calls == 3 else 1e-4  # the third step takes 2.5 ms
            return np.zeros(1)

    stats = run_realtime(
        Slow(),
        lambda: np.zeros(2),
        lambda u: None,
        1000.0,
        duration=0.01,
        spin=0.0,
        clock=clock,
        sleep=clock.sleep,
    )
    # sample 3 (read at 2 ms) ends at 4.5 ms: the sample times 3 and 4 ms are skipped
    assert stats.overruns == 1
    assert stats.skipped == 2
    assert stats.samples == 8
    assert stats.step_us.max() == pytest.approx(2500.0)


def test_the_loop_runs_a_controller_at_its_rate():
    ctl = build_controller(HARRIER.spec)
    x = {"x": HARRIER.simulation.x0.copy()}
    stats = run_realtime(ctl, lambda: x["x"], lambda u: None, 1000.0, duration=0.1)
    assert stats.samples + stats.skipped == 100
    assert ctl.stage.value == "stabilize"


def test_reset_repeats_a_run_and_listeners_see_every_event():
    ctl = build_controller(HARRIER.spec)
    seen = []
    ctl.subscribe(seen.append)
    sim1 = simulate(HARRIER.simulation.plant, ctl, HARRIER.simulation.x0)
    events = list(ctl.events)
    ctl.reset()
    assert ctl.stage.value == "stabilize" and not ctl.events and not ctl.phases
    sim2 = simulate(HARRIER.simulation.plant, ctl, HARRIER.simulation.x0)
    np.testing.assert_array_equal(sim1.u, sim2.u)  # the same run twice: the same arithmetic
    assert seen == events + list(ctl.events)
    assert [e.changed for e in events] == [True] * len(events)


def test_every_input_respects_the_limits():
    lim = np.array([[-0.05, 0.05], [-0.2, 0.2]])
    spec = replace(HARRIER.spec, input_limits=lim)
    ctl, sim = _run(spec)
    assert np.all(sim.u >= lim[:, 0]) and np.all(sim.u <= lim[:, 1])
    assert np.any(sim.u == lim[:, 0]) or np.any(sim.u == lim[:, 1])  # the limits were active
    with pytest.raises(ConfigError, match="low < high"):
        build_controller(replace(HARRIER.spec, input_limits=[[1.0, -1.0], [0.0, 1.0]]))


def test_jittered_and_late_sample_intervals_propagate_the_reference_model_exactly(monkeypatch):
    from intuitive_control.method import reference_step

    ref = HARRIER.spec.reference
    r = np.array([1.0, -0.5])
    steps = reference_step.ReferenceStep(ref, with_input=True)
    xm = np.array([0.3, -1.0, 2.0, 0.5])
    steps.advance(xm, 1e-3, r)  # the nominal interval
    made = []
    monkeypatch.setattr(
        reference_step, "zoh_discretize", lambda *a: made.append(a) or zoh_discretize(*a)
    )
    # jitters, then missed samples with jitter, up to half a period off
    for dt in (1e-3 + 1e-6, 1e-3 - 3e-6, 1e-3 + 4e-5, 2e-3, 3e-3 + 2e-5, 7e-3 - 3e-5, 1.5e-3):
        Phi, Gam = zoh_discretize(ref.A_run, ref.Bm, dt)
        exact = Phi @ xm + Gam @ r
        assert np.abs(steps.advance(xm, dt, r) - exact).max() <= 1e-14 * np.abs(exact).max()
    assert made == [] and steps.h == 1e-3  # no new discretization
    steps.advance(xm, 0.2, r)  # a stall of 200 samples is discretized anew
    assert len(made) == 1


def test_the_stacked_step_tracks_the_sample_by_sample_laws_over_jittered_intervals():
    # without a reference input a sample is one product (method/stacked.py); over nominal,
    # jittered and missed intervals its reference state, error and gain follow the laws
    # computed vector by vector: the exact discretization and the trapezoid of gain_rates
    ref = replace(HARRIER.spec.reference, xm0=np.array([1.0, 0.5, -0.3, 0.2]))
    mrac = MRAC(ref, ref.Bm, StabilizeSettings(gamma=5.0))
    rng = np.random.default_rng(np.random.SeedSequence(7))
    t, x = 0.0, np.array([0.3, -1.0, 2.0, 0.5])
    mrac.reset(t, x)
    xm, K = ref.xm0.copy(), mrac.K.copy()
    e_prev, x_prev = x - xm, x.copy()
    intervals = [1e-3] * 5 + [1e-3 + 2e-6, 1e-3 - 3e-6, 2e-3 + 1e-6, 1e-3, 0.2, 1e-3, 1e-3]
    for dt in intervals:
        x = x + 0.01 * rng.standard_normal(4)
        t += dt
        mrac.advance(t, x, float(np.linalg.norm(x)))
        Phi, _ = zoh_discretize(ref.A_run, ref.Bm, dt)
        xm = Phi @ xm
        e = x - xm
        rates = [mrac.gain_rates(ei, xi, None)[0] for ei, xi in ((e_prev, x_prev), (e, x))]
        da = min(dt, 2e-3)
        K = K + 0.5 * da * (rates[0] + rates[1]) / mrac.normalizer(da, max(x @ x, x_prev @ x_prev))
        assert np.abs(mrac.xm - xm).max() <= 2e-15 * np.abs(xm).max()  # 2.2e-16 measured
        assert np.abs(mrac.K - K).max() <= 2e-15 * np.abs(K).max()  # 2.8e-16
        e_prev, x_prev = e, x.copy()


def test_an_input_delay_of_one_sample_learns_as_accurately():
    # the input computed at a sample acts from the next one (a rig's loop writing it at the
    # next sample time); the windows pair each interval with the input that acted over it
    spec = replace(HARRIER.spec, settings=replace(HARRIER.spec.settings, input_delay=1))
    ctl, sim = _run(spec)
    assert ctl.outcome == "identified"
    truth = HARRIER.simulation.truth
    for p in ctl.phases:  # 2.0e-8 and 1.7e-8 (1.7e-8 and 1.0e-8 without the delay)
        P_star = scenario_true_P(HARRIER, p.weights.Q, p.weights.R)
        assert np.linalg.norm(p.result.P - P_star) < 4e-8
    assert np.linalg.norm(ctl.identification.A - truth.A) < 4e-6  # 2.0e-6
    # every input block is held by one input: the applied input changes only at block starts
    changes = np.flatnonzero(np.any(np.diff(sim.u, axis=0) != 0, axis=1)) + 1
    for p in ctl.phases:  # the recorder opens at the sample after the phase starts
        first, last = (int(round(t * 1000.0)) for t in (p.t_start, p.t_end))
        inside = changes[(changes > first + 1) & (changes < last)]
        assert len(inside) > 100 and np.all((inside - first - 1) % 2 == 0)


def test_with_an_input_delay_the_loop_writes_at_the_next_sample_time():
    clock = _FakeClock()
    log = []

    class Counter:
        settings = replace(HARRIER.spec.settings, input_delay=1)

        def step(self, t, x):
            clock.now += 1e-4
            return np.array([t])

    run_realtime(
        Counter(),
        lambda: log.append(("read", clock.now)) or np.zeros(2),
        lambda u: log.append(("write", clock.now, float(u[0]))),
        1000.0,
        duration=0.003,
        spin=0.0,
        clock=clock,
        sleep=clock.sleep,
    )
    # the input computed at 0 ms is written at 1 ms, just before the read of that sample
    assert [e[0] for e in log] == ["read", "write", "read", "write", "read"]
    assert log[1][1] == pytest.approx(1e-3) and log[1][2] == pytest.approx(0.0)
    assert log[3][1] == pytest.approx(2e-3) and log[3][2] == pytest.approx(1e-3)


def test_missed_samples_do_not_make_the_adaptation_diverge():
    # a loop that stalls for 100 ms at its second and fourth samples, against the Harrier
    # advanced exactly over the real intervals: the gains adapt over at most two nominal
    # periods per interval (over the whole gap: FAILED at 0.2 s, the tracking error at 2.9e5)
    truth = HARRIER.simulation.truth
    ctl = build_controller(HARRIER.spec)
    x, u, t = HARRIER.simulation.x0.copy(), np.zeros(2), 0.0
    for k in range(2000):
        gap = 0.1 if k in (1, 3) else 1e-3
        Phi, Gam = zoh_discretize(truth.A, truth.B, gap)
        u = ctl.step(t, x)
        x = Phi @ x + Gam @ u
        t += gap
    assert ctl.stage.value != "failed"
    assert np.linalg.norm(x) < 2 * np.linalg.norm(HARRIER.simulation.x0)


def _fake_loop(step, **options):
    """Run ``step(t, x)`` for 20 samples at 1 kHz on a fake clock; each takes 0.1 ms."""
    clock = _FakeClock()

    class Controller:
        def step(self, t, x):
            clock.now += 1e-4
            step(t, x)
            return np.zeros(1)

    return run_realtime(
        Controller(),
        lambda: np.zeros(2),
        lambda u: None,
        1000.0,
        duration=0.02,
        spin=0.0,
        clock=clock,
        sleep=clock.sleep,
        **options,
    )


def test_the_loop_sets_the_interpreter_for_itself_and_restores_it():
    seen = []

    def step(t, x):
        seen.append((gc.isenabled(), gc.get_freeze_count() > 0, sys.getswitchinterval()))
        if t > 0.01:
            raise RuntimeError("the controller failed")

    interval = sys.getswitchinterval()
    with pytest.raises(RuntimeError):
        _fake_loop(step, switch_interval=1e-4)
    # automatic collection off and the older objects frozen during the loop, all undone after
    # it, even when it ends in an exception
    assert {(on, frozen) for on, frozen, _ in seen} == {(False, True)}
    assert [s for _, _, s in seen] == pytest.approx([1e-4] * len(seen))
    assert gc.isenabled() and gc.get_freeze_count() == 0
    assert sys.getswitchinterval() == interval
    seen.clear()
    _fake_loop(step=lambda t, x: seen.append(gc.isenabled()), collect_in_slack=False)
    assert set(seen) == {True}


def test_the_loop_runs_blas_on_one_thread_and_restores_it():
    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads():
        return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}

    seen = []
    with threadpool_limits(2, user_api="blas"):  # as on a machine with two cores
        _fake_loop(step=lambda t, x: seen.append(blas_threads()))
        assert blas_threads() == {2}  # restored
        assert seen and all(s == {1} for s in seen)
        seen.clear()
        _fake_loop(step=lambda t, x: seen.append(blas_threads()), blas_threads=None)
        assert all(s == {2} for s in seen)


def test_the_loop_collects_cyclic_garbage_in_the_slack_and_never_fully():
    class Node:
        pass

    refs, generations = [], []

    def step(t, x):
        for _ in range(300):  # cyclic garbage, freed only by the collector
            node = Node()
            node.self = node
            refs.append(weakref.ref(node))

    def watch(phase, info):
        if phase == "start":
            generations.append(info["generation"])

    gc.callbacks.append(watch)
    try:
        _fake_loop(step)
    finally:
        gc.callbacks.remove(watch)
    assert generations and max(generations) < 2
    assert sum(r() is None for r in refs) > len(refs) // 2


def test_the_loop_leaves_a_collector_switched_off_alone():
    generations = []
    gc.disable()
    gc.callbacks.append(lambda phase, info: generations.append(info["generation"]))
    try:
        _fake_loop(lambda t, x: [[] for _ in range(2000)])
        assert not gc.isenabled() and gc.get_freeze_count() == 0
    finally:
        gc.callbacks.pop()
        gc.enable()
    assert generations == []


def test_a_shared_store_made_in_a_samples_slack_is_the_next_recorders(monkeypatch):
    from intuitive_control import realtime
    from intuitive_control.method import store

    first = WindowRecorder(3, 1, 0.01, 2, shared=True)  # a shared recorder of (3, 1) exists
    store.refill_shared_stores()
    (spare,) = store._SPARES[(3, 1)]
    store.refill_shared_stores()  # one ahead is enough
    assert store._SPARES[(3, 1)] == [spare]
    second = WindowRecorder(3, 1, 0.01, 2, shared=True)
    assert second._s is spare and first._s is not spare and not store._SPARES[(3, 1)]
    assert not WindowRecorder(3, 1, 0.01, 2)._s.t.shared  # private recorders make their own
    # the paced loop makes it in the slack after every sample (each takes 0.1 of 1 ms here)
    made = []
    monkeypatch.setattr(realtime, "refill_shared_stores", lambda: made.append(1))
    assert _fake_loop(lambda t, x: None).samples == len(made) == 20
