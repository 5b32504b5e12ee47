"""The time scale: settings and run length that follow the reference model's slowest mode."""

import copy

import numpy as np
import pytest

from intuitive_control.checks import ConfigError
from intuitive_control.config import load_scenario, parse_scenario
from intuitive_control.config.limits import LIMITS
from intuitive_control.experiments import build_controller
from intuitive_control.experiments.suite import suite_case
from intuitive_control.method.settings import TIME_SCALED, ControllerSettings
from intuitive_control.method.timescale import REFERENCE_RATE, RUN_LENGTH, TimeScale


def _slowed(case: dict, tau: float) -> dict:
    """``case`` in a time unit ``tau`` times longer (its plant, reference and known B)."""
    out = copy.deepcopy(case)
    for table, key in (("plant", "A"), ("plant", "B"), ("reference", "Am"), ("reference", "Bm")):
        if key in out.get(table, {}):
            out[table][key] = (np.asarray(out[table][key]) / tau).tolist()
    if "B" in out.get("known", {}):
        out["known"]["B"] = (np.asarray(out["known"]["B"]) / tau).tolist()
    return out


@pytest.mark.parametrize("name", ["harrier-unknown-ab", "harrier-known-b", "spacecraft"])
def test_builtins_keep_every_default(name):
    scenario = load_scenario(name)
    scale = TimeScale.of(scenario.spec.settings, scenario.spec.reference.Am)
    assert scale.factor == 1.0 and scale.settings is scenario.spec.settings
    assert scale.note == ""


def test_default_suite_keeps_every_default():
    """The default class's slowest reference modes (200 plants) all lie above the rate the
    defaults are made for, so none of their settings changes."""
    slowest = []
    for i in range(200):
        Am = np.asarray(suite_case("default", 0, i)["reference"]["Am"])
        slowest.append(np.abs(np.linalg.eigvals(Am)).min())
    assert min(slowest) > 2 * REFERENCE_RATE
    assert parse_scenario(suite_case("default", 0, 0)).longest_run == RUN_LENGTH


def test_the_same_plant_in_a_longer_time_unit_gets_scaled_settings():
    case = suite_case("default", 0, 3)
    rate = np.abs(np.linalg.eigvals(np.asarray(case["reference"]["Am"]))).min()
    tau = 1000.0
    slow = parse_scenario(_slowed(case, tau))
    factor = tau * REFERENCE_RATE / rate  # the slowest mode is rate / tau
    ctrl = build_controller(slow.spec)
    assert ctrl.time_scale.factor == pytest.approx(factor, rel=1e-9)
    given, s = ControllerSettings(), ctrl.settings
    assert s.optimize.window == pytest.approx(given.optimize.window * factor, rel=1e-12)
    assert s.stabilize.max_time == pytest.approx(given.stabilize.max_time * factor, rel=1e-12)
    assert s.excitation.max_frequency == pytest.approx(
        given.excitation.max_frequency / factor, rel=1e-12
    )
    # the stabilize stage's exit tests and its wait for a replacement gain follow it too
    assert s.stabilize.check_interval == pytest.approx(
        given.stabilize.check_interval * factor, rel=1e-12
    )
    assert s.stabilize.replacement_after == pytest.approx(
        given.stabilize.replacement_after * factor, rel=1e-12
    )
    # what does not follow the time scale stays
    assert s.stabilize.settle_ratio == given.stabilize.settle_ratio
    assert s.optimize.max_windows == given.optimize.max_windows
    assert slow.longest_run == pytest.approx(RUN_LENGTH * factor, rel=1e-12)
    assert "times slower than the defaults are made for" in ctrl.time_scale.note


def test_values_the_file_gives_win_over_the_time_scale():
    case = _slowed(suite_case("default", 0, 3), 1000.0)
    case["optimize"] = {"window": 0.05}
    case["stabilize"] = {"T": 2.0}
    case["simulation"] = {"t_max": 300.0}
    scenario = parse_scenario(case)
    s = build_controller(scenario.spec).settings
    assert s.optimize.window == 0.05
    assert s.stabilize.check_interval == 2.0
    assert s.stabilize.max_time > 60.0  # not given: scaled
    assert scenario.longest_run == 300.0
    assert scenario.spec.settings.time_scaled == tuple(
        name for name in TIME_SCALED if name not in ("optimize.window", "stabilize.check_interval")
    )


def test_a_plant_slower_than_the_run_allows_is_refused_in_one_line():
    case = _slowed(suite_case("default", 0, 3), 1e5)
    with pytest.raises(ConfigError, match=r"slower than the run allows: needs t_final >= "):
        parse_scenario(case)
    case["simulation"] = {"t_max": 1000.0}  # a run the user chose is run as asked
    assert parse_scenario(case).longest_run == 1000.0


def test_unknown_time_scaled_names_are_refused():
    with pytest.raises(ConfigError, match="do not follow the time scale"):
        ControllerSettings(time_scaled=("optimize.max_windows",))


def test_a_run_beyond_the_memory_limits_is_shortened_to_what_they_allow():
    """Without ``t_max`` the run asked for is cut to the longest the time series' limits
    allow, as long as that still covers the time the stabilize stage may take to certify a
    gain (half the run asked for); below it the plant is refused in one line."""
    case = suite_case("default", 0, 3)
    n, m = np.asarray(case["plant"]["B"]).shape
    rate = np.abs(np.linalg.eigvals(np.asarray(case["reference"]["Am"]))).min()
    per_sample = 8 * (2 * n + m + 2 + m * n)
    allowed = min(LIMITS.max_samples, LIMITS.max_series_bytes / per_sample) / 1000.0  # s at 1 kHz
    for share, runs in ((1.5, True), (2.5, False)):
        factor = share * allowed / RUN_LENGTH  # the run asked for is share x the allowed one
        slow = _slowed(case, factor * rate / REFERENCE_RATE)
        if not runs:
            with pytest.raises(ConfigError, match=r"needs t_final >= .* less than the "):
                parse_scenario(slow)
            continue
        scenario = parse_scenario(slow)
        assert RUN_LENGTH * factor == pytest.approx(share * allowed, rel=1e-9)
        assert allowed * (1 - 1e-6) < scenario.longest_run <= allowed
