"""Readable results: named signals in the figures and the summary, stage labels, PNG and SVG,
and the time series with the measured signal and the gain history."""

from xml.etree import ElementTree

import numpy as np

from intuitive_control.method.stages import Stage, StageEvent
from intuitive_control.plotting import stage_changes, write_histories
from intuitive_control.report import summary, write_plots, write_series
from intuitive_control.signals import SignalNames

HARRIER_NAMES = SignalNames(
    ("v", "p", "r", "phi"), ("aileron", "rudder"), ("ft/s", "deg/s", "deg/s", "deg"), ("deg",) * 2
)
HARRIER_STAGES = ["stabilize", "phase 1", "phase 2", "validate", "identified"]


def both(*stems: str) -> list[str]:
    """The PNG and SVG file names of each figure."""
    return [f"{stem}.{kind}" for stem in stems for kind in ("png", "svg")]


def svg_text(path) -> set[str]:
    """The text elements of an SVG file (the style keeps text as text)."""
    root = ElementTree.parse(path).getroot()
    return {el.text for el in root.iter("{http://www.w3.org/2000/svg}text")}


def test_figures_name_the_signals_with_units_and_label_the_stages(harrier_unknown_ab, tmp_path):
    result, _ = harrier_unknown_ab
    paths = write_plots(result, tmp_path, HARRIER_NAMES)
    assert [p.name for p in paths] == both("states", "inputs", "P_error_phase1", "P_error_phase2")
    for p in paths[::2]:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    states, inputs = svg_text(tmp_path / "states.svg"), svg_text(tmp_path / "inputs.svg")
    assert {"v [ft/s]", "p [deg/s]", "r [deg/s]", "phi [deg]", "time [s]"} <= states
    assert {"aileron [deg]", "rudder [deg]", "time [s]"} <= inputs
    assert not {"aileron [deg]", "x_1"} & states
    for text in (states, inputs):
        assert set(HARRIER_STAGES) <= text
        assert not {"measured", "true"} & text  # the controller saw the state itself


def test_the_true_state_is_drawn_beside_a_measurement_that_differs(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    x = np.column_stack([np.sin(t), np.cos(t), t])
    y = x[:, [0, 2]] + 0.01
    names = SignalNames(("angle", "speed"), ("force",), ("rad", "m/s"), ("N",))
    changes = [(0.0, "stabilize"), (0.5, "phase 1")]
    args = {"names": names, "changes": changes, "title": "test", "measured_states": [0, 2]}
    write_histories(tmp_path, t, x, y, t[:, None], **args)
    text = svg_text(tmp_path / "states.svg")
    assert {"measured", "true", "angle [rad]", "speed [m/s]", "stabilize", "phase 1"} <= text
    write_histories(tmp_path, t, x, x[:, [0, 2]], t[:, None], **args)
    assert "true" not in svg_text(tmp_path / "states.svg")
    write_histories(tmp_path, t, x, y, t[:, None], **(args | {"changes": []}))  # no stages yet
    assert "stabilize" not in svg_text(tmp_path / "inputs.svg")


def test_stage_changes_from_events_and_from_their_records(harrier_unknown_ab):
    result, d = harrier_unknown_ab
    changes = stage_changes(result.controller.events)
    assert [label for _, label in changes] == HARRIER_STAGES
    assert [t for t, _ in changes] == [e["t"] for e in d["stages"]]
    assert stage_changes(d["stages"]) == changes
    # notes (a refused exit test, a bad sample) are no stage changes
    events = [
        StageEvent(0.0, Stage.STABILIZE, None, "start"),
        StageEvent(1.0, Stage.STABILIZE, None, "refused", changed=False),
        StageEvent(2.0, Stage.OPTIMIZE, 1, "certified"),
        StageEvent(2.5, Stage.OPTIMIZE, 1, "bad sample", changed=False),
        StageEvent(3.0, Stage.STABILIZE, None, "back to the certified gain"),
    ]
    expected = [(0.0, "stabilize"), (2.0, "phase 1"), (3.0, "stabilize")]
    assert stage_changes(events) == expected
    records = [
        {"t": e.t, "stage": e.stage.value, "phase": e.phase, "changed": e.changed} for e in events
    ]
    assert stage_changes(records) == expected


def test_series_holds_the_measured_signal_the_input_the_stage_and_the_gain(
    harrier_unknown_ab, tmp_path
):
    result, _ = harrier_unknown_ab
    ctl, sim = result.controller, result.simulation
    with np.load(write_series(result, tmp_path / "s.npz")) as f:
        s = dict(f)
    N = len(s["t"])
    assert s["x"].shape == s["y"].shape == (N, 4) and s["u"].shape == (N, 2)
    assert s["stage"].shape == (N,) and s["K"].shape == (N, 2, 4)
    np.testing.assert_array_equal(s["y"], sim.y)
    np.testing.assert_array_equal(s["u"], sim.u)
    K, stage, t = s["K"], s["stage"], s["t"]
    final = stage == "identified"
    assert final.sum() > 1000
    np.testing.assert_array_equal(K[final], np.broadcast_to(ctl.K_final, K[final].shape))
    # the applied input is the recorded gain's plus exploration, updated where an input block
    # starts: there the watch's exploration is its setting's fraction of the optimize stage's
    explored = s["u"] + np.einsum("kij,kj->ki", K, s["y"])
    starts = np.r_[True, np.any(np.diff(s["u"], axis=0) != 0, axis=1)]
    rms = {
        name: np.sqrt(np.mean(explored[(stage == name) & starts] ** 2, axis=0))
        for name in ("optimize", "identified")
    }
    ratio = rms["identified"] / rms["optimize"]
    watch = ctl.settings.watch.excitation
    assert np.all((0.5 * watch < ratio) & (ratio < 2 * watch)), ratio
    k0 = int(np.searchsorted(t, ctl.t_stabilized))
    np.testing.assert_array_equal(K[k0], ctl.stabilizing_gain)
    assert np.ptp(K[stage == "stabilize"], axis=0).max() > 0.1  # MRAC adapts every sample
    for p in ctl.phases:
        np.testing.assert_array_equal(K[int(np.searchsorted(t, p.t_start))], p.K_start)


def test_summary_prints_the_names(harrier_unknown_ab):
    result, _ = harrier_unknown_ab
    text = summary(result, HARRIER_NAMES)
    assert (
        "states: v [ft/s], p [deg/s], r [deg/s], phi [deg]; inputs: aileron [deg], rudder [deg]"
        in text.splitlines()
    )
    rows = text.splitlines()
    head = rows.index("stabilizing gain K0 (t = 2.000 s):")
    assert rows[head + 1].split() == ["v", "p", "r", "phi"]
    assert rows[head + 2].split()[0] == "aileron" and rows[head + 3].split()[0] == "rudder"
    assert summary(result) == summary(result, result.scenario.spec.names)
    numbered = summary(result, SignalNames.numbered(4, 2))
    assert "states: x_1, x_2, x_3, x_4; inputs: u_1, u_2" in numbered.splitlines()


def test_long_histories_are_drawn_through_their_envelope(tmp_path):
    from intuitive_control.plotting import _envelope

    rng = np.random.default_rng(3)
    values = np.sin(np.linspace(0.0, 20.0, 50_001)) + 0.1 * rng.standard_normal(50_001)
    values[12_345], values[40_000] = 5.0, -5.0  # one-sample spikes must survive
    keep = _envelope(values, 400)
    assert len(keep) <= 400 and np.all(np.diff(keep) > 0)
    assert {0, 50_000, 12_345, 40_000} <= set(keep.tolist())
    assert np.array_equal(_envelope(values[:300], 400), np.arange(300))
    t = np.linspace(0.0, 1.0, len(values))
    names = SignalNames(("angle",), ("force",), ("rad",), ("N",))
    args = {"names": names, "changes": [(0.0, "stabilize")], "title": "test"}
    write_histories(tmp_path / "all", t, values[:, None], values[:, None], t[:, None], **args)
    write_histories(
        tmp_path / "thin", t, values[:, None], values[:, None], t[:, None], max_points=400, **args
    )
    full, thin = ((tmp_path / d / "states.svg").stat().st_size for d in ("all", "thin"))
    assert thin < full / 5
