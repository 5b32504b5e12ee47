"""Solves in a worker process (``solves = "process"``): the answers of the inline solves, a
dead, raising or stuck worker as an event of a run that goes on, shared samples, shutdown."""

from __future__ import annotations

import os
import pickle
import signal
import time
from dataclasses import replace
from functools import partial

import numpy as np
import pytest

from intuitive_control.config import load_scenario
from intuitive_control.experiments import build_controller
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.method.solver import Solver
from intuitive_control.method.worker import SolveFailed, SolveProcess
from intuitive_control.realtime import run_realtime
from intuitive_control.sim import simulate

HARRIER = load_scenario("harrier-unknown-ab")


def _process(**more):
    spec = HARRIER.spec
    return replace(spec, settings=replace(spec.settings, solves="process", **more))


def _wait_for_answers(monkeypatch):
    """Each request waits for its answer: due at the sample it was asked at, as inline."""
    submit = SolveProcess.submit

    def submit_and_wait(self, solve):
        request = submit(self, solve)
        while not request.done():
            time.sleep(1e-4)
        return request

    monkeypatch.setattr(SolveProcess, "submit", submit_and_wait)


def _paced(t, x):
    time.sleep(1e-4)  # the worker answers while the run goes on, as in a real-time loop
    return x


def test_the_worker_answers_as_the_inline_solves_do(monkeypatch):
    plant, x0 = HARRIER.simulation.plant, HARRIER.simulation.x0
    inline = build_controller(HARRIER.spec)
    simulate(plant, inline, x0)
    _wait_for_answers(monkeypatch)
    with build_controller(_process()) as ctl:
        ctl._sequence.optimize._decide_every = 1  # inline's cadence: a decision every window
        simulate(plant, ctl, x0)
    assert ctl.outcome == inline.outcome == "identified"
    assert [(e.t, e.stage, e.phase, e.reason) for e in ctl.events] == [
        (e.t, e.stage, e.phase, e.reason) for e in inline.events
    ]
    for got, want in [
        (ctl.identification.A, inline.identification.A),
        (ctl.identification.B, inline.identification.B),
        (ctl.K_final, inline.K_final),
    ] + [(p.result.P, q.result.P) for p, q in zip(ctl.phases, inline.phases, strict=True)]:
        np.testing.assert_array_equal(got, want)


def test_a_killed_worker_is_an_event_and_the_run_goes_on(monkeypatch):
    submit, killed = SolveProcess.submit, []

    def submit_and_kill(self, solve):
        request = submit(self, solve)
        if not killed:  # the first request's worker dies before it answers
            killed.append(self.pid)
            os.kill(self.pid, signal.SIGKILL)
        return request

    monkeypatch.setattr(SolveProcess, "submit", submit_and_kill)
    with build_controller(_process()) as ctl:
        simulate(HARRIER.simulation.plant, ctl, HARRIER.simulation.x0, measure=_paced)
        assert ctl._solver._process.pid not in killed  # a fresh worker took over
    failed = [e for e in ctl.events if "gave no answer" in e.reason]
    assert len(failed) == 1 and "died" in failed[0].reason and failed[0].stage == "stabilize"
    assert ctl.outcome == "identified"
    A = HARRIER.simulation.truth.A
    assert np.linalg.norm(ctl.identification.A - A) / np.linalg.norm(A) < 5e-5


def _held(t, x):
    return "held"


def _until_answered(solver):
    """Poll the pending solve as the samples would; the input it gives."""
    while solver.waiting:
        u = solver.poll(0.0, np.zeros(1), _held)
        time.sleep(1e-3)
    return u


def test_a_raising_or_stuck_solve_fails_without_a_hang():
    failures = []
    with Solver("process", timeout=1.0) as solver:
        solver.on_failure = lambda t, x, why, hold: failures.append(why) or "safe"
        solver.request(partial(int, "x"), lambda t, x, a: a, 0.0, np.zeros(1), _held)
        assert _until_answered(solver) == "safe"
        assert "ValueError" in failures[-1]
        start = time.monotonic()
        solver.request(partial(time.sleep, 30), lambda t, x, a: a, 0.0, np.zeros(1), _held)
        assert _until_answered(solver) == "safe"
        assert time.monotonic() - start < 10 and "no answer within 1 s" in failures[-1]
        # the stuck worker was replaced: the next solve is answered
        solver.request(partial(int, "7"), lambda t, x, a: a, 0.0, np.zeros(1), _held)
        assert _until_answered(solver) == 7
    with pytest.raises(SolveFailed, match="raised ValueError"):  # no on_failure: raised
        with Solver("process") as solver:
            solver.request(partial(int, "x"), lambda t, x, a: a, 0.0, np.zeros(1), _held)
            _until_answered(solver)


@pytest.mark.skipif(not hasattr(os, "memfd_create"), reason="the answer counter needs memfd")
def test_a_sample_waiting_for_an_answer_polls_the_pipe_only_when_one_was_sent():
    with SolveProcess() as worker:
        request = worker.submit(partial(time.sleep, 0.3))
        polls, poll = [], worker._poll.poll
        worker._poll = type("Counted", (), {"poll": lambda self, t: polls.append(t) or poll(t)})()
        looks = 0
        while not request.done():
            looks += 1
            time.sleep(1e-4)
        # every 64th look, and where a message came: the worker's start and the answer
        assert looks > 200 and len(polls) <= looks // 64 + 5  # (a message: polled until none)


def test_closing_stops_the_worker():
    ctl = build_controller(_process())
    pid = ctl._solver._process.pid
    os.kill(pid, 0)  # it runs
    ctl.close()
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_a_frozen_view_pickles_as_shared_segments_whatever_it_holds():
    rng = np.random.default_rng(np.random.SeedSequence(5))
    rec = WindowRecorder(3, 2, 0.01, 2, shared=True)
    rec.start(0.0, rng.normal(size=3))
    sizes, t = [], 0.0
    for _ in range(3):
        for _ in range(2000):
            t += 1e-3
            rec.add(t, rng.normal(size=3), rng.normal(size=2))
        view = rec.frozen()
        sizes.append(len(pickle.dumps(view)))
        copy = pickle.loads(pickle.dumps(view))
        np.testing.assert_array_equal(copy.data().Ixx, view.data().Ixx)
    assert max(sizes) < 3000 and max(sizes) - min(sizes) < 100  # names and counts, no samples


def test_the_real_time_loop_moves_a_fresh_controller_to_a_worker_process_and_stops_it():
    ctl = build_controller(HARRIER.spec)
    assert ctl.settings.solves == "inline"
    seen = []

    def read_state():
        seen.append((ctl.settings.solves, ctl._solver._process.pid))
        return np.array(HARRIER.simulation.x0, dtype=float)

    run_realtime(ctl, read_state, lambda u: None, 1000.0, duration=0.05)
    ((mode, pid),) = set(seen)
    assert mode == "process"
    with pytest.raises(ProcessLookupError):  # stopped when the loop ended
        os.kill(pid, 0)


def test_a_shared_recorder_writes_a_minute_of_samples_into_its_first_segments():
    # a growth in shared memory writes every page of a new segment on one sample
    rng = np.random.default_rng(np.random.SeedSequence(6))
    rec = WindowRecorder(4, 2, 0.01, 2, shared=True)
    rec.start(0.0, rng.normal(size=4))
    store = rec._s
    for k in range(1, 60001):
        rec.add(k * 1e-3, rng.normal(size=4), rng.normal(size=2))
    arrays = (store.t, store.x, store.u, store.windows)
    assert [len(a._segments) for a in arrays] == [1, 1, 1, 1]
    assert store.t.size == 60001 and rec.n_windows == 6000


@pytest.mark.skipif(not hasattr(os, "sched_getscheduler"), reason="Linux scheduling policy")
def test_the_worker_is_scheduled_as_a_batch_process_below_the_sampling_process():
    with SolveProcess() as worker:
        assert worker.submit(partial(abs, -3)).result() == 3  # it has set itself up
        assert os.sched_getscheduler(worker.pid) == os.SCHED_BATCH
        assert os.getpriority(os.PRIO_PROCESS, worker.pid) > os.getpriority(os.PRIO_PROCESS, 0)


def test_an_interrupt_of_the_process_group_leaves_the_worker_serving():
    with SolveProcess() as worker:
        assert worker.submit(partial(abs, -3)).result() == 3  # it has set itself up
        os.kill(worker.pid, signal.SIGINT)  # as Ctrl-C in a terminal or a notebook's stop
        time.sleep(0.2)
        assert worker.submit(partial(abs, -4)).result() == 4
        pid = worker.pid
    assert worker.pid is None
    with pytest.raises(ProcessLookupError):  # closing still stops it
        for _ in range(100):
            os.kill(pid, 0)
            time.sleep(0.05)
