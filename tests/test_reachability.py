"""Reach tubes: HJ level sets (hj_reachability) against the exact support-function reference.

The HJ tests skip without JAX and hj_reachability (the ``reach`` extra); the exact reference,
the volumes and the settings checks need only NumPy and SciPy.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib.util
import json
import math
import re
import sys
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from intuitive_control.checks import ConfigError
from intuitive_control.cli.main import build_parser, main
from intuitive_control.plants import HARRIER_A, HARRIER_B
from intuitive_control.reach import (
    Ball,
    Box,
    ExactReach,
    GridSpec,
    ReachSettings,
    compare_models,
    estimate_hj_bytes,
    fit_grid,
    generalized_volume,
    hj_reach_tube,
    initial_set_from_dict,
    plot_reach,
    volume_difference_percent,
)

from .test_figures import both, svg_text

HAVE_HJ = all(importlib.util.find_spec(m) is not None for m in ("jax", "hj_reachability"))
HJ_REASON = "HJ reach tubes need JAX and hj_reachability: pip install 'intuitive-control[reach]'"
needs_hj = pytest.mark.skipif(not HAVE_HJ, reason=HJ_REASON)
ROOT = Path(__file__).resolve().parents[1]

UNIT_BALL_VOLUME = [1.0, 2.0, math.pi, 4 * math.pi / 3, math.pi**2 / 2]


def ball_plus_box_volume(edges, r):
    """Steiner formula: vol(box + r B) = sum_k kappa_k r^k e_{n-k}(edges)."""
    n = len(edges)
    total = 0.0
    for k in range(n + 1):
        e = sum(math.prod(c) for c in combinations(edges, n - k))
        total += UNIT_BALL_VOLUME[k] * r**k * e
    return total


def box_distance(X, c, w):
    q = np.abs(X - c) - w
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def hand_case(n):
    """A = 0, B = I: the tube is the initial ball swept by the box, X0 + T U."""
    lo = -np.linspace(0.5, 1.5, n)
    hi = np.linspace(1.0, 0.3, n)
    c0 = np.linspace(-0.2, 0.3, n)
    return np.zeros((n, n)), np.eye(n), lo, hi, c0, 0.7, 0.4


@functools.cache
def hand_tube(n, grid):
    """The HJ tube of the hand case (shared by the tests that use the same grid)."""
    A, B, lo, hi, c0, r, T = hand_case(n)
    st = ReachSettings(u_lo=lo, u_hi=hi, initial_set=Ball(c0, r), horizon=T, grid=grid)
    return hj_reach_tube(A, B, settings=st)


# -- hand-solvable case: HJ conventions and accuracy ---------------------------------------------


@needs_hj
@pytest.mark.parametrize("n, grid, tol", [(2, 81, 0.5), (3, 41, 2.0)])
def test_hj_hand_case_matches_minkowski_volume(n, grid, tol):
    A, B, lo, hi, c0, r, T = hand_case(n)
    tube = hand_tube(n, grid)
    exact = ball_plus_box_volume(T * (hi - lo), r)
    err = 100 * (tube.volume() / exact - 1)
    assert abs(err) < tol, f"HJ volume error {err:+.2f} % in {n}-D"
    # the fitted grid keeps the tube margin_cells away from the edge
    inside = tube.values <= 0
    for axis in range(n):
        prof = inside.any(axis=tuple(i for i in range(n) if i != axis))
        assert not prof[:2].any() and not prof[-2:].any()


@needs_hj
def test_literal_min_postprocessor_freezes_the_initial_set(monkeypatch):
    """hj_reachability integrates V <- V - dt post(H): min(H, 0) cannot grow a set."""
    import jax.numpy as jnp

    A, B, lo, hi, c0, r, T = hand_case(2)
    grown = hand_tube(2, 81)
    monkeypatch.setattr("intuitive_control.reach.hj.grow_only", lambda H: jnp.minimum(H, 0.0))
    frozen = hj_reach_tube(A, B, settings=grown.settings).volume()
    # docs/reachability.md: the grown area is the Minkowski area 3.82, the frozen one pi r^2
    assert abs(grown.volume() - 3.82) < 0.01
    assert abs(frozen / (math.pi * r * r) - 1) < 0.01
    assert grown.volume() > 2 * frozen


@needs_hj
def test_hj_box_initial_set_with_rotating_dynamics_matches_exact():
    """A box X0 under a damped oscillator (A != 0): HJ volume against the exact reference."""
    A = np.array([[0.0, 1.0], [-1.0, -0.3]])
    B = np.array([[0.0], [1.0]])
    st = ReachSettings(
        horizon=0.5, u_lo=(-1.0,), u_hi=(1.0,), initial_set=Box((-0.3, -0.2), (0.5, 0.4)), grid=61
    )
    exact, se = ExactReach.from_settings(A, B, st).volume(samples=2**14, replicates=4)
    assert se < 2e-4 * exact
    err = volume_difference_percent(hj_reach_tube(A, B, settings=st).volume(), exact)
    # the box's corners are cone points of the signed-distance start: HJ falls short by 2.3 %
    assert -3.0 < err < -1.5, f"HJ volume error {err:+.2f} %"


# -- exact reference --------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 4])
def test_exact_signed_distance_matches_analytic_when_A_is_zero(n):
    A, B, lo, hi, c0, r, T = hand_case(n)
    ex = ExactReach(A, B, u_lo=lo, u_hi=hi, initial_set=Ball(c0, r), horizon=T)
    c, w = c0 + T * (lo + hi) / 2, T * (hi - lo) / 2
    blo, bhi = ex.bounding_box()
    np.testing.assert_allclose(blo, c - w - r, atol=1e-12)
    np.testing.assert_allclose(bhi, c + w + r, atol=1e-12)
    rng = np.random.default_rng(n)
    X = blo + rng.random((20000 if n < 4 else 8000, n)) * (bhi - blo)
    sd = ex.signed_distance(X, accurate_within=0.05)
    truth = box_distance(X, c, w) - r
    near = np.abs(truth) < 0.04
    assert np.all((sd <= 0) == (truth <= 0))
    assert np.all(sd <= truth + 1e-9)  # a lower bound everywhere ...
    assert np.abs(sd - truth)[near].max() < 2e-5  # ... and exact near the boundary


def test_exact_volume_matches_steiner_formula():
    A, B, lo, hi, c0, r, T = hand_case(4)
    ex = ExactReach(A, B, u_lo=lo, u_hi=hi, initial_set=Ball(c0, r), horizon=T)
    vol, se = ex.volume(samples=2**14, replicates=4)
    exact = ball_plus_box_volume(T * (hi - lo), r)
    assert abs(vol - exact) < 4 * se + 2e-3 * exact
    assert se < 2e-3 * exact


def test_exact_box_initial_set_is_a_box_when_A_is_zero():
    n = 3
    A, B, lo, hi, c0, _, T = hand_case(n)
    x_lo, x_hi = c0 - [0.3, 0.5, 0.2], c0 + [0.4, 0.1, 0.6]
    ex = ExactReach(A, B, u_lo=lo, u_hi=hi, initial_set=Box(x_lo, x_hi), horizon=T)
    c = (x_lo + x_hi) / 2 + T * (lo + hi) / 2
    w = (x_hi - x_lo) / 2 + T * (hi - lo) / 2
    rng = np.random.default_rng(0)
    X = c + (rng.random((5000, n)) * 2 - 1) * 1.3 * w
    sd = ex.signed_distance(X, accurate_within=0.05)
    truth = box_distance(X, c, w)
    assert np.all((sd <= 0) == (truth <= 0))
    assert np.abs(sd - truth)[np.abs(truth) < 0.04].max() < 2e-5


def test_exact_support_points_are_reached_by_bang_bang_inputs():
    """Integrate the Harrier with the bang-bang input that maximizes l'x(T)."""
    T, lo, hi = 0.3, np.array([-0.5, -5.0]), np.array([0.5, 5.0])
    ex = ExactReach(HARRIER_A, HARRIER_B, u_lo=lo, u_hi=hi, initial_set=Ball(), horizon=T)
    rng = np.random.default_rng(4)
    for _ in range(3):
        ell = rng.standard_normal(4)
        ell /= np.linalg.norm(ell)
        h, s = ex.support(ell, points=True)
        m = expm(HARRIER_A.T * T) @ ell  # the costate e^{A'(T - t)} l at t = 0
        x0 = m / np.linalg.norm(m)

        def rhs(t, z):
            x, lam = z[:4], z[4:]
            u = np.where(lam @ HARRIER_B > 0, hi, lo)
            return np.concatenate([HARRIER_A @ x + HARRIER_B @ u, -HARRIER_A.T @ lam])

        sol = solve_ivp(rhs, (0, T), np.concatenate([x0, m]), rtol=1e-10, atol=1e-12, max_step=2e-3)
        np.testing.assert_allclose(sol.y[4:, -1], ell, atol=1e-9)
        assert np.linalg.norm(sol.y[:4, -1] - s[0]) < 1e-6
        assert abs(ell @ sol.y[:4, -1] - h[0]) < 1e-6


def test_exact_support_at_intermediate_times_and_homogeneity():
    ex = ExactReach(
        HARRIER_A, HARRIER_B, u_lo=[-0.5, -5], u_hi=[0.5, 5], initial_set=Ball(), horizon=0.3
    )
    L = np.random.default_rng(1).standard_normal((5, 4))
    h_mid = ex.support(L, time=0.1234)
    ref = ExactReach(
        HARRIER_A, HARRIER_B, u_lo=[-0.5, -5], u_hi=[0.5, 5], initial_set=Ball(), horizon=0.1234
    )
    np.testing.assert_allclose(h_mid, ref.support(L), rtol=1e-12)
    np.testing.assert_allclose(ex.support(3 * L), 3 * ex.support(L), rtol=1e-12)
    np.testing.assert_allclose(ex.support(L, time=0.0), np.linalg.norm(L, axis=1), rtol=1e-12)


# -- HJ vs exact on the Harrier (shared runs) -----------------------------------------------------


def identified_harrier(scale=1e-3, seed=0):
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    return (
        HARRIER_A + scale * rng.standard_normal(HARRIER_A.shape),
        HARRIER_B + scale * rng.standard_normal(HARRIER_B.shape),
    )


@pytest.fixture(scope="module")
def harrier_comparison():
    if (
        importlib.util.find_spec("jax") is None
        or importlib.util.find_spec("hj_reachability") is None
    ):
        pytest.skip("HJ reach tubes need JAX and hj_reachability")
    A_id, B_id = identified_harrier()
    st = ReachSettings.quick()
    return compare_models(HARRIER_A, HARRIER_B, A_id, B_id, settings=st)


def test_harrier_hj_matches_exact_within_tolerance(harrier_comparison):
    r = harrier_comparison
    # quick grid (budget 17^4): the HJ volume is 0.20 % short of the exact one (the default
    # 25^4 grid of docs/reachability.md: 0.74 %) and 5.6 % of the exact volume lies in cells
    # whose center is misclassified
    assert abs(r["hj_error_percent"]) < 0.5
    assert r["hj_vs_exact"]["misclassified_percent"] < 7.0
    assert r["exact_volume_true_stderr"] < 5e-3 * r["exact_volume_true"]
    # the exact tube: 113.37 +- 0.06 with 4 x 2^16 points (docs/reachability.md)
    assert abs(r["exact_volume_true"] - 113.37) < 3 * r["exact_volume_true_stderr"]


def test_identified_close_to_true_gives_small_difference(harrier_comparison):
    r = harrier_comparison
    # A and B perturbed by 1e-3 N(0, 1): -0.070 % (HJ) and -0.061 % (exact) on the quick grid,
    # -0.079 % and -0.078 % on the default one (docs/reachability.md)
    assert -0.09 < r["volume_difference_percent"] < -0.05
    assert -0.08 < r["exact_volume_difference_percent"] < -0.045
    assert r["volume_true"] != r["volume_identified"]


def test_identified_harrier_tube_matches_the_true_one(harrier_comparison, harrier_unknown_ab):
    """README: the tube of the model identified by ``icf run harrier-unknown-ab`` differs from
    the true one by about 5e-6 % in volume (HJ, on the same grid)."""
    ident = harrier_unknown_ab[0].controller.identification
    r = harrier_comparison
    grid = GridSpec(r["grid"]["lo"], r["grid"]["hi"], r["grid"]["shape"])
    st = ReachSettings.from_dict(r["settings"])
    tube = hj_reach_tube(ident.A, ident.B, settings=st, grid=grid)
    diff = volume_difference_percent(tube.volume(), r["volume_true"])
    # -7e-7 % on the quick grid (float32 rounding of two nearly equal solves)
    assert 0 < abs(diff) < 5e-6, f"identified vs true volume {diff:.3g} %"


def test_comparison_is_json_and_plots(harrier_comparison, tmp_path):
    pytest.importorskip("skimage", reason="the 3-D figure needs scikit-image")
    text = json.dumps(harrier_comparison)
    back = json.loads(text)
    for key in (
        "volume_true",
        "volume_identified",
        "volume_difference_percent",
        "exact_volume_true",
        "hj_error_percent",
        "grid",
        "wall_seconds",
    ):
        assert key in back
    files = plot_reach(back, tmp_path)
    assert [Path(f).name for f in files] == both("reach_projection", "reach_slice")
    for f in files[::2]:
        with open(f, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert {"HJ, true model", "exact, true model"} <= svg_text(tmp_path / "reach_slice.svg")


@needs_hj
def test_hj_error_shrinks_with_the_grid():
    A, B, lo, hi, c0, r, T = hand_case(2)
    exact = ball_plus_box_volume(T * (hi - lo), r)
    errs = [abs(hand_tube(2, g).volume() / exact - 1) for g in (21, 41, 81)]
    assert errs[2] < errs[0] / 4


# -- volumes ----------------------------------------------------------------------------------


def test_generalized_volume_subcell_is_exact_for_half_spaces():
    coords = [np.linspace(0, 1, 11), np.linspace(0, 2, 21), np.linspace(0, 1, 11)]
    X, Y, Z = np.meshgrid(*coords, indexing="ij")
    a, b, c, d = 0.3, 0.2, -0.1, 0.37  # the plane a x + b y + c z = d crosses the box
    V = a * X + b * Y + c * Z - d
    h = np.array([c_[1] - c_[0] for c_ in coords])
    vol = generalized_volume(V, h)
    # each point owns the box of half a spacing around it: the cells tile this box
    lo = np.array([c_[0] for c_ in coords]) - h / 2
    hi = np.array([c_[-1] for c_ in coords]) + h / 2
    # exact volume of {V <= 0} in that box: z >= (a x + b y - d) / -c, integrated on (x, y)
    xs = [np.linspace(lo[i], hi[i], 2001) for i in (0, 1)]
    xm = [(v[1:] + v[:-1]) / 2 for v in xs]
    gx, gy = np.meshgrid(*xm, indexing="ij")
    zmin = np.clip((a * gx + b * gy - d) / -c, lo[2], hi[2])
    truth = np.sum(hi[2] - zmin) * np.prod([v[1] - v[0] for v in xs])
    assert abs(vol - truth) < 1e-6 * truth  # exact for a linear V
    assert abs(generalized_volume(V, h, subcell=False) - truth) > abs(vol - truth)
    assert generalized_volume(V, h, subcell=False) == np.count_nonzero(V <= 0) * np.prod(h)


def test_volume_difference_percent():
    assert volume_difference_percent(100.2, 100.0) == pytest.approx(0.2)
    with pytest.raises(ConfigError):
        volume_difference_percent(1.0, 0.0)


# -- settings and validation ---------------------------------------------------------------------


def test_settings_are_frozen_with_named_factories():
    st = ReachSettings()
    assert st.horizon == 0.3 and st.u_lo == (-0.5, -5.0) and st.u_hi == (0.5, 5.0)
    assert isinstance(st.initial_set, Ball) and st.initial_set.radius == 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.horizon = 1.0
    assert ReachSettings.with_accuracy("medium").accuracy == "medium"
    base = ReachSettings.baseline()
    assert base.float64 and base.accuracy == "medium" and not base.fit_domain
    assert ReachSettings.from_dict(json.loads(json.dumps(st.to_dict()))) == st


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"u_lo": (0.5, -5.0), "u_hi": (-0.5, 5.0)}, "u_lo <= u_hi"),
        ({"u_lo": (-1.0,), "u_hi": (1.0, 2.0)}, "box"),
        ({"u_lo": (math.nan, 0.0)}, "u_lo must be finite"),
        ({"initial_set": {"type": "ball", "radius": 0.0}}, "initial ball radius must be > 0"),
        ({"initial_set": {"type": "ball", "radius": 1.0, "centre": [0]}}, "centre"),
        ({"initial_set": {"type": "box", "lo": [0, 0]}}, "'lo' and 'hi'"),
        ({"initial_set": {"type": "cone"}}, "'ball' or 'box'"),
        ({"horizon": 0.0}, "horizon must be > 0"),
        ({"horizon": -1.0}, "horizon must be > 0"),
        ({"horizon": math.inf}, "horizon must be finite"),
        ({"horizon": "1"}, "horizon must be a number"),
        ({"accuracy": "ultra"}, "accuracy must be one of"),
        ({"layout": "random"}, "layout must be one of"),
        ({"dissipation": "none"}, "dissipation must be one of"),
        ({"cfl": 1.5}, "cfl must be <= 1"),
        ({"cfl": 0.0}, "cfl must be > 0"),
        ({"grid": 3}, "grid must be >= 7"),
        ({"grid": 1e9}, r"grid must be <= 1e\+06"),
        ({"grid": 10**7}, r"grid must be <= 1e\+06"),
        ({"grid": (25, 7.5, 25, 25)}, r"grid\[1\] must be a whole number"),
        ({"grid": ()}, "grid must give at least one axis"),
        ({"margin_cells": 1e300}, "margin_cells must be <= 1000"),
        ({"domain": ((0, 0), (1,))}, "domain hi must have 2 entries"),
        ({"float64": "yes"}, "float64 must be true or false"),
        ({"max_memory_bytes": 0}, "max_memory_bytes must be >= 1"),
        ({"max_steps": 0}, "max_steps must be >= 1"),
        ({"progress_segments": 10**6}, "progress_segments must be <= 1000"),
        ({"exact_samples": 100}, "exact_samples must be a power of 2"),
        ({"exact_samples": 2**40}, "exact_samples must be <="),
        ({"exact_replicates": 1}, "exact_replicates must be >= 2"),
        ({"seed": -1}, "seed must be >= 0"),
    ],
)
def test_invalid_settings_raise_one_line_errors_naming_the_key(kwargs, match):
    with pytest.raises(ConfigError, match=match) as info:
        ReachSettings(**kwargs)
    assert "\n" not in str(info.value)


def test_settings_from_dict_checks_its_keys():
    with pytest.raises(ConfigError, match=r"unknown key\(s\) in \[reach settings\]: gird"):
        ReachSettings.from_dict({"gird": 25})
    with pytest.raises(ConfigError, match=r"\[reach settings\] must be a table"):
        ReachSettings.from_dict([("grid", 25)])
    st = ReachSettings(grid=(9, 11), domain=((0, 0), (1, 2)), initial_set=Box((0, 0), (1, 1)))
    assert ReachSettings.from_dict(json.loads(json.dumps(st.to_dict()))) == st
    assert initial_set_from_dict({"type": "box", "lo": [0], "hi": [1]}) == Box((0,), (1,))


def test_invalid_sets_and_plants():
    with pytest.raises(ValueError, match="radius"):
        Ball((0, 0), -1.0)
    with pytest.raises(ValueError, match="lo < hi"):
        Box((0, 0), (1, 0))
    with pytest.raises(ValueError, match="square"):
        hj_reach_tube(np.ones((2, 3)), np.ones((2, 1)))
    with pytest.raises(ValueError, match="rows"):
        hj_reach_tube(np.eye(2), np.ones((3, 1)))
    with pytest.raises(ValueError, match="box in R\\^1"):
        hj_reach_tube(np.eye(2), np.ones((2, 1)))  # default control box has 2 entries
    st = ReachSettings(initial_set=Ball((0.0, 0.0, 0.0), 1.0))
    with pytest.raises(ValueError, match="center has 3 entries"):
        hj_reach_tube(HARRIER_A, HARRIER_B, settings=st)


def test_grid_too_large_is_refused_with_the_estimate():
    st = ReachSettings(grid=51, max_memory_bytes=10**8)
    need = estimate_hj_bytes((51,) * 4)
    with pytest.raises(ValueError, match=r"would need about \d+\.\d+ GiB"):
        hj_reach_tube(HARRIER_A, HARRIER_B, settings=st)
    assert need > 10**8
    # 2^64 points would wrap to 0 in int64 arithmetic: the estimate is exact instead
    assert estimate_hj_bytes((2**16,) * 4) == 2**64 * (4 * (12 + 36) + 8)
    with pytest.raises(ConfigError, match=r"18,446,744,073,709,551,616 points"):
        hj_reach_tube(HARRIER_A, HARRIER_B, settings=ReachSettings(grid=(2**16,) * 4))


def test_long_horizons_are_refused_before_solving():
    # e^{A T} overflows: refused while building the exact reference
    with pytest.raises(ConfigError, match=r"horizon 1e\+300 s is too long for this plant"):
        hj_reach_tube(HARRIER_A, HARRIER_B, settings=ReachSettings(horizon=1e300))
    # finite but thousands of CFL steps: refused before any allocation or JAX import
    with pytest.raises(ConfigError, match=r"needs up to 7\.46e\+03 CFL steps .* max_steps = 1000"):
        hj_reach_tube(HARRIER_A, HARRIER_B, settings=ReachSettings(horizon=100.0))


def test_cli_flags_are_checked_before_the_scenario_runs(capsys):
    for args, needle in (
        (["--grid", "1000000000"], "grid must be <= 1e+06"),
        (["--horizon", "nan"], "horizon must be finite"),
        (["--box-lo", "0", "0", "0", "0"], "give both --box-lo and --box-hi"),
        (["--box-lo", "0", "--box-hi", "1", "--radius", "2"], "not both"),
        (["--accuracy", "ultra"], "accuracy must be one of"),
    ):
        assert main(["reach", "no-such-scenario", "-q", *args]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err


def test_cli_refuses_a_long_horizon_in_one_line(tmp_path, capsys, harrier_unknown_ab):
    run_json = tmp_path / "run.json"
    run_json.write_text(json.dumps(harrier_unknown_ab[1]))
    for horizon, needle in (("1e300", "too long for this plant"), ("100", "max_steps = 1000")):
        assert main(["reach", str(run_json), "-q", "--horizon", horizon]) == 2
        err = capsys.readouterr().err
        assert needle in err and len(err.strip().splitlines()) == 1, err


def test_explicit_domain_must_contain_the_tube():
    st = ReachSettings(domain=((-1, -1, -1, -1), (1, 1, 1, 1)))
    with pytest.raises(ValueError, match="not inside the domain"):
        fit_grid((-1.5, -3, -3, -1.4), (1.5, 3, 3, 1.4), st)
    grid = fit_grid((-0.5,) * 4, (0.5,) * 4, st)
    assert isinstance(grid, GridSpec) and grid.lo == (-1.0,) * 4


def test_missing_jax_gives_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "hj_reachability", None)
    with pytest.raises(ImportError, match=r"pip install 'intuitive-control\[reach\]'"):
        hj_reach_tube(
            *hand_case(2)[:2],
            settings=ReachSettings(u_lo=(-1, -1), u_hi=(1, 1), grid=11, horizon=0.1),
        )


def test_docs_cli_table_lists_exactly_the_options_of_icf_reach():
    doc = (ROOT / "docs" / "reachability.md").read_text()
    section = doc[doc.index("## The CLI") : doc.index("### The result")]
    documented = set()
    for line in section.splitlines():
        if line.startswith("| `-"):
            first_cell = line.split("|")[1]
            documented |= {tok.split()[0] for tok in re.findall(r"`([^`]+)`", first_cell)}
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    options = {o for a in sub.choices["reach"]._actions for o in a.option_strings}
    assert documented == options
