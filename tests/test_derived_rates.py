"""Rates the rig synthesizes through a filter, replaced for learning by lag-free derivatives."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from intuitive_control.checks import ConfigError
from intuitive_control.config import parse_scenario
from intuitive_control.method.rates import local_derivative
from intuitive_control.method.recorder import WindowRecorder
from intuitive_control.method.settings import ControllerSettings

from .test_helicopter import scenario_data


def test_local_derivative_is_exact_for_cubics_and_stays_inside_each_run():
    t = np.arange(0.0, 0.5, 1e-3)
    run = (t >= 0.25).astype(int)
    # a different cubic on each side of the cut: a fit crossing it would mix them
    y = np.where(run == 0, 1 + 2 * t - t**2 + 0.5 * t**3, -3 * t**3 + t)
    dy = np.where(run == 0, 2 - 2 * t + 1.5 * t**2, -9 * t**2 + 1)
    np.testing.assert_allclose(local_derivative(t, y, run, 0.03), dy, atol=1e-9)
    # jittered sample times: the fit uses the times it is given
    rng = np.random.default_rng(np.random.SeedSequence(3))
    tj = t + rng.uniform(-2e-5, 2e-5, t.size)
    yj = np.sin(5 * tj)
    err = local_derivative(tj, yj, np.zeros(t.size, int), 0.03) - 5 * np.cos(5 * tj)
    assert np.abs(err).max() < 2e-4


def test_even_grid_weights_are_the_one_by_one_fit():
    """Samples with a full window on an even grid take the fixed weights of that window; they
    agree with fitting each sample on its own to rounding (3e-13 of the largest rate here),
    and run ends and jittered samples are fitted one by one, exactly as before."""
    from intuitive_control.method import rates

    rng = np.random.default_rng(np.random.SeedSequence(11))
    t = np.arange(20000) * 1e-3
    run = (t > 7.3).astype(int)
    y = np.cumsum(rng.normal(size=t.size)) * 1e-3 + np.sin(3 * t)
    lo = np.searchsorted(t, t - 0.03 * (1 + 1e-9), side="left")
    hi = np.searchsorted(t, t + 0.03 * (1 + 1e-9), side="right")
    every = np.arange(t.size)
    one_by_one = rates._fitted(t, y, run, 0.03, lo, hi, every)
    fast = local_derivative(t, y, run, 0.03)
    assert np.abs(fast - one_by_one).max() < 3e-12 * np.abs(one_by_one).max()
    ends = (hi - lo < 61) | (run[lo] != run[hi - 1])  # within 30 ms of an end of a run
    assert ends.sum() == 4 * 30
    np.testing.assert_array_equal(fast[ends], one_by_one[ends])
    tj = t + rng.uniform(-2e-5, 2e-5, t.size)
    lo = np.searchsorted(tj, tj - 0.03 * (1 + 1e-9), side="left")
    hi = np.searchsorted(tj, tj + 0.03 * (1 + 1e-9), side="right")
    np.testing.assert_array_equal(
        local_derivative(tj, y, run, 0.03), rates._fitted(tj, y, run, 0.03, lo, hi, every)
    )


def test_the_fit_has_no_lag_where_a_rate_filter_has():
    """On a 2 Hz sine the derivative of the fit is within 0.1 % (the rig's 20 Hz filter lags by
    several percent of the amplitude); quantization noise is averaged down."""
    h, w = 1e-3, 2 * np.pi * 2.0
    t = np.arange(0.0, 2.0, h)
    q = 2 * np.pi / 4096
    theta = 0.2 * np.sin(w * t)
    measured = q * np.round(theta / q)
    rate = 0.2 * w * np.cos(w * t)
    # the rig's filter, theta_dot_f = wf^2 s / (s^2 + 2 zeta wf s + wf^2) theta, forward Euler
    wf, z = 2 * np.pi * 20.0, 0.85
    a, b, filt = measured[0], 0.0, np.empty(t.size)
    for k, y in enumerate(measured):
        filt[k] = b
        a, b = a + h * b, b + h * (wf * wf * (y - a) - 2 * z * wf * b)
    inner = slice(100, -100)
    amp = 0.2 * w
    filter_error = np.abs(filt - rate)[inner].max() / amp
    fit = local_derivative(t, measured, np.zeros(t.size, int), 0.03)
    fit_error = np.sqrt(np.mean((fit - rate)[inner] ** 2)) / amp
    assert filter_error > 0.05
    assert fit_error < 5e-3
    exact = local_derivative(t, theta, np.zeros(t.size, int), 0.03)
    assert np.abs(exact - rate)[inner].max() / amp < 1e-3


def _feed(recorder, t, X, U, freeze_at=()):
    views = {}
    recorder.start(t[0], X[0])
    for k in range(1, len(t)):
        recorder.add(t[k], X[k], U[k])
        if k in freeze_at:
            views[k] = recorder.frozen()
    return views


def test_windows_close_a_span_late_and_do_not_depend_on_when_they_are_read():
    h = 1e-3
    t = np.arange(0.0, 1.0, h)
    theta = 0.3 * np.sin(3 * t) + 0.1 * np.sin(11 * t)
    X = np.column_stack([theta, np.zeros_like(t)])  # the measured rate is useless (zero)
    U = np.column_stack([np.cos(7 * t)])
    rec = WindowRecorder(2, 1, 0.01, 2, derivatives=((1, 0),), span=0.03)
    plain = WindowRecorder(2, 1, 0.01, 2)
    closed, closed_plain = [], []
    rec.start(t[0], X[0])
    plain.start(t[0], X[0])
    for k in range(1, len(t)):
        if rec.add(t[k], X[k], U[k]):
            closed.append(t[k])
        if plain.add(t[k], X[k], U[k]):
            closed_plain.append(t[k])
    # every window closes 30 ms after it ends
    np.testing.assert_allclose(closed, closed_plain[: len(closed)] + np.full(len(closed), 0.03))
    assert rec.n_windows == plain.n_windows - 3
    # the derived rate is the angle's derivative: the windows' change of x2 matches the truth
    d = rec.data()
    rate = 0.9 * np.cos(3 * t) + 1.1 * np.cos(11 * t)
    ends = np.searchsorted(t, d.t0 + d.duration - 1e-9)
    starts = np.searchsorted(t, d.t0 - 1e-9)
    change = rate[ends] - rate[starts]
    np.testing.assert_allclose(d.dx[3:, 1], change[3:], atol=2e-5)
    # within 30 ms of the start the fit is one-sided, and less precise
    np.testing.assert_allclose(d.dx[:3, 1], change[:3], atol=2e-4)
    # a view frozen early and read late, and the recorder read window by window, agree with
    # the recorder read once at the end
    fresh = WindowRecorder(2, 1, 0.01, 2, derivatives=((1, 0),), span=0.03)
    views = _feed(fresh, t, X, U, freeze_at=(400, 700))
    for view in views.values():
        part = view.data()
        np.testing.assert_array_equal(part.Ixx, d.Ixx[: part.n_windows])
    stepwise = WindowRecorder(2, 1, 0.01, 2, derivatives=((1, 0),), span=0.03)
    stepwise.start(t[0], X[0])
    for k in range(1, len(t)):
        if stepwise.add(t[k], X[k], U[k]):
            stepwise.data()
    np.testing.assert_allclose(stepwise.data().Iux, d.Iux, rtol=1e-13, atol=1e-16)


def test_a_gap_drops_the_windows_still_waiting_for_their_fit():
    h = 1e-3
    t = np.arange(0.0, 0.3, h)
    X = np.column_stack([np.sin(t), np.zeros_like(t)])
    U = np.zeros((t.size, 1))
    rec = WindowRecorder(2, 1, 0.01, 2, derivatives=((1, 0),), span=0.03)
    rec.start(t[0], X[0])
    for k in range(1, 150):
        rec.add(t[k], X[k], U[k])
    waiting = len(rec._s.pending)
    before = rec.n_windows
    assert waiting >= 2
    rec.reopen(t[150], X[150])
    for k in range(151, t.size):
        rec.add(t[k], X[k], U[k])
    d = rec.data()
    # no window spans the gap, and none of those still waiting at it was kept
    assert before == 11 and np.all(np.diff(d.t0)[before:] > 0)
    assert not np.any((d.t0 > t[149] - 0.04) & (d.t0 < t[150]))


def test_derivatives_are_checked():
    with pytest.raises(ConfigError, match="derivatives"):
        ControllerSettings(derivatives=((1, 1),))
    with pytest.raises(ConfigError, match="derivatives"):
        ControllerSettings(derivatives=((1, 0), (2, 1)))  # x2 is derived, not measured
    with pytest.raises(ConfigError, match="derivative_span"):
        ControllerSettings(derivatives=((1, 0),), derivative_span=0.0)


def test_derivative_of_in_a_scenario_file():
    data = scenario_data("helicopter-pitch")
    sc = parse_scenario(copy.deepcopy(data), source="helicopter-pitch")
    assert sc.spec.settings.derivatives == ((1, 0),)
    assert sc.spec.settings.derivative_span == 0.03
    data["states"]["derivative_span"] = 0.02
    assert parse_scenario(copy.deepcopy(data)).spec.settings.derivative_span == 0.02
    data["states"]["derivative_of"] = ["", "roll"]
    with pytest.raises(ConfigError, match="'roll' is not a state name"):
        parse_scenario(copy.deepcopy(data))
    data["states"]["derivative_of"] = [""]
    with pytest.raises(ConfigError, match="derivative_of needs 2 entries"):
        parse_scenario(data)
