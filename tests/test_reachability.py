"""Reach tubes: HJ level sets (hj_reachability) against the exact support-function reference."""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from itertools import combinations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from intuitive_control.checks import ConfigError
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
    plot_reach,
    volume_difference_percent,
)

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


# -- hand-solvable case: HJ conventions and accuracy ---------------------------------------------


@pytest.mark.parametrize("n, grid, tol", [(2, 81, 0.5), (3, 41, 2.0)])
def test_hj_hand_case_matches_minkowski_volume(n, grid, tol):
    A, B, lo, hi, c0, r, T = hand_case(n)
    st = ReachSettings(u_lo=lo, u_hi=hi, initial_set=Ball(c0, r), horizon=T, grid=grid)
    tube = hj_reach_tube(A, B, settings=st)
    exact = ball_plus_box_volume(T * (hi - lo), r)
    err = 100 * (tube.volume() / exact - 1)
    assert abs(err) < tol, f"HJ volume error {err:+.2f} % in {n}-D"
    # the fitted grid keeps the tube margin_cells away from the edge
    inside = tube.values <= 0
    for axis in range(n):
        prof = inside.any(axis=tuple(i for i in range(n) if i != axis))
        assert not prof[:2].any() and not prof[-2:].any()


def test_literal_min_postprocessor_freezes_the_initial_set(monkeypatch):
    """hj_reachability integrates V <- V - dt post(H): min(H, 0) cannot grow a set."""
    import jax.numpy as jnp

    A, B, lo, hi, c0, r, T = hand_case(2)
    st = ReachSettings(u_lo=lo, u_hi=hi, initial_set=Ball(c0, r), horizon=T, grid=61)
    grown = hj_reach_tube(A, B, settings=st).volume()
    monkeypatch.setattr("intuitive_control.reach.core._grow_only", lambda H: jnp.minimum(H, 0.0))
    frozen = hj_reach_tube(A, B, settings=st).volume()
    assert abs(frozen / (math.pi * r * r) - 1) < 0.01
    assert grown > 2 * frozen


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
        m = expm(HARRIER_A.T * T) @ ell
        x0 = m / np.linalg.norm(m)

        def rhs(t, x, ell=ell):
            u = np.where(ell @ expm(HARRIER_A * (T - t)) @ HARRIER_B > 0, hi, lo)
            return HARRIER_A @ x + HARRIER_B @ u

        sol = solve_ivp(rhs, (0, T), x0, rtol=1e-10, atol=1e-12, max_step=2e-3)
        assert np.linalg.norm(sol.y[:, -1] - s[0]) < 1e-6
        assert abs(ell @ sol.y[:, -1] - h[0]) < 1e-6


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
    A_id, B_id = identified_harrier()
    st = ReachSettings.quick()
    return compare_models(HARRIER_A, HARRIER_B, A_id, B_id, settings=st)


def test_harrier_hj_matches_exact_within_tolerance(harrier_comparison):
    r = harrier_comparison
    # quick grid (budget 17^4): the HJ volume is within 5 % of the exact one and no more than
    # 15 % of the exact volume lies in cells whose center is misclassified
    assert abs(r["hj_error_percent"]) < 5.0
    assert r["hj_vs_exact"]["misclassified_percent"] < 15.0
    assert r["exact_volume_true_stderr"] < 5e-3 * r["exact_volume_true"]
    assert 105 < r["exact_volume_true"] < 122  # about 113.4 (seed settings)


def test_identified_close_to_true_gives_small_difference(harrier_comparison):
    r = harrier_comparison
    assert abs(r["volume_difference_percent"]) < 0.5
    assert abs(r["exact_volume_difference_percent"]) < 0.5
    assert r["volume_true"] != r["volume_identified"]


def test_comparison_is_json_and_plots(harrier_comparison, tmp_path):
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
    assert len(files) == 2
    for f in files:
        with open(f, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"


def test_hj_error_shrinks_with_the_grid():
    A, B, lo, hi, c0, r, T = hand_case(2)
    exact = ball_plus_box_volume(T * (hi - lo), r)
    errs = []
    for g in (21, 41, 81):
        st = ReachSettings(u_lo=lo, u_hi=hi, initial_set=Ball(c0, r), horizon=T, grid=g)
        errs.append(abs(hj_reach_tube(A, B, settings=st).volume() / exact - 1))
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
        ({"initial_set": {"type": "ball", "radius": 0.0}}, "radius"),
        ({"horizon": 0.0}, "horizon"),
        ({"horizon": -1.0}, "horizon"),
        ({"accuracy": "ultra"}, "accuracy"),
        ({"layout": "random"}, "layout"),
        ({"cfl": 1.5}, "cfl"),
        ({"grid": 3}, "at least 7"),
    ],
)
def test_invalid_settings_raise_value_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ReachSettings(**kwargs)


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
