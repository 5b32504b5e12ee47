"""Nonlinear plants: Lipschitz perturbations (seed Ch. 5) and rigid bodies (Ch. 6)."""

import numpy as np
import pytest

from intuitive_control import ConfigError, ReferenceModel
from intuitive_control.cli import main
from intuitive_control.config import parse_scenario
from intuitive_control.experiments import run_scenario
from intuitive_control.method.reference import lipschitz_riccati
from intuitive_control.plants import (
    RigidBodyPlant,
    check_inertia,
    random_inertia,
    resolve_nonlinearity,
)
from intuitive_control.report import result_to_dict

from .conftest import HARRIER_AM, to_toml

ALPHA = 0.01


def test_lipschitz_reference_model_solves_its_riccati_equation():
    ref = ReferenceModel(HARRIER_AM, alpha=ALPHA)
    P, N = ref.P, ref.N
    resid = HARRIER_AM.T @ P + P @ HARRIER_AM + P @ P + N + ALPHA**2 * np.eye(4)
    assert np.abs(resid).max() < 1e-10
    assert np.linalg.eigvalsh(P).min() > 0
    # N = I has no solution with this Am: the library says so instead of failing later
    with pytest.raises(ConfigError, match="no positive definite solution"):
        ReferenceModel(HARRIER_AM, N=np.eye(4), alpha=ALPHA)
    assert lipschitz_riccati(HARRIER_AM, np.eye(4)) is None


def test_harrier_lipschitz_targets(harrier_lipschitz):
    r, d = harrier_lipschitz
    ident = d["identified"]
    assert d["final_stage"] == "identified"
    assert ident["A_error"] <= 0.04  # seed 0.21
    assert ident["B_error"] <= 1e-3
    # stable throughout: from rest, the state never goes far
    assert np.linalg.norm(r.simulation.x, axis=1).max() < 5.0
    # the shifted estimate (seed Sec. 5.6) is the closer one on this plant
    assert ident["A_error"] < ident["A_unshifted_error"]


def test_lipschitz_error_is_what_alpha_forces(harrier_lipschitz):
    """Near the origin alpha sin(x1) e1 is alpha x1 e1: data cannot tell it from A, so A_hat
    absorbs alpha e1 e1'; what remains comes from the cubic term of sin(x1), amplified by
    cond(H) ~ 1.3e3 of the identification."""
    _, d = harrier_lipschitz
    forced = np.zeros((4, 4))
    forced[0, 0] = ALPHA
    A, A_hat = np.array(d["identified"]["A_true"]), np.array(d["identified"]["A"])
    assert np.linalg.norm(A_hat - A - forced) < 0.01  # 5.1e-3 (docs/method.md)
    assert np.linalg.norm(A_hat - A) == pytest.approx(ALPHA, rel=0.15)  # 1.12e-2


def test_spacecraft_targets(spacecraft):
    r, d = spacecraft
    ident = d["identified"]
    assert d["final_stage"] == "identified"
    assert ident["J_error"] <= 1e-5  # seed about 1.4e-4
    assert ident["J_positive_definite"] and ident["J_asymmetry"] < 1e-8
    assert np.linalg.norm(r.simulation.x[-1]) < 2e-2 * np.linalg.norm(r.simulation.x[0])
    assert d["warnings"] == []


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_inertia_tensors_are_recovered(seed):
    J = random_inertia(seed)
    rng = np.random.default_rng(np.random.SeedSequence(100 + seed))
    w0 = rng.uniform(-1.0, 1.0, 3)
    sc = parse_scenario(
        {"name": f"rb{seed}", "case": "rigid-body", "plant": {"J": J.tolist(), "x0": w0.tolist()}}
    )
    d = result_to_dict(run_scenario(sc))
    assert d["final_stage"] == "identified", d["stages"]
    # seed 3 is handed on at 6 s, where the certificate's condition number is taken from the
    # singular values, not the Gram matrix's rounding (it was refused until 7 s: 7.4e-13)
    assert d["identified"]["J_error_relative"] < 3e-11  # 4.6e-13, 9.0e-13, 1.0e-11 for seeds 1-3


def test_weights_that_bias_J_are_flagged_and_do_bias_it():
    base = {
        "name": "rb",
        "case": "rigid-body",
        "plant": {"J": [[5, 1, 1], [1, 4, 1], [1, 1, 5]], "x0": [1, 1, -1]},
    }
    sc = parse_scenario(dict(base, weights=[{"Q": [1.0, 2.0, 3.0], "R": 1.0}]))
    assert sc.spec.warnings and "biases J_hat" in sc.spec.warnings[0]
    d = result_to_dict(run_scenario(sc))
    biased = d["identified"]["J_error"]
    assert 4.7e-4 <= biased <= 4.7e-2  # 4.7e-3 (docs/method.md)
    # the learned P is no Riccati solution of the identified model: validation says so
    assert d["outcome"] == "unverified" and not d["identified"]["validation"]["passed"]
    assert d["identified"]["validation"]["phase_misfits"][0] > 0.05  # 0.11
    sc = parse_scenario(
        dict(base, weights=[{"Q": 4.0, "R": [[0.25, 0, 0], [0, 0.25, 0], [0, 0, 0.25]]}])
    )
    assert not sc.spec.warnings  # Q R = I: P is a multiple of J
    d = result_to_dict(run_scenario(sc))
    unbiased = d["identified"]["J_error"]
    assert d["outcome"] == "identified"
    assert unbiased <= 1.5e-10  # 1.5e-11 (docs/method.md)
    assert biased > 1e3 * unbiased


def test_rigid_body_dynamics_conserve_momentum_norm():
    plant = RigidBodyPlant([[5, 1, 1], [1, 4, 1], [1, 1, 5]])
    w = np.array([1.0, 1.0, -1.0])
    wdot = plant.dynamics(0.0, w, np.zeros(3))
    h = plant.J @ w
    assert abs(h @ (plant.J @ wdot)) < 1e-12  # |J w| constant without torque
    assert abs(w @ plant.J @ wdot) < 1e-12  # kinetic energy constant


@pytest.mark.parametrize(
    "J,needle",
    [
        ([[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], "symmetric"),
        ([[1, 0, 0], [0, -1, 0], [0, 0, 1]], "positive definite"),
        ([[1, 0, 0], [0, 1, 0], [0, 0, 3]], "triangle inequality"),
        ([[1, 0], [0, 1]], "3x3"),
    ],
)
def test_invalid_inertia(J, needle):
    with pytest.raises(ConfigError, match=needle):
        check_inertia(J)


def _not_callable():
    pass


NOT_CALLABLE = 3.0


def test_bad_nonlinearities():
    with pytest.raises(ConfigError, match="callable"):
        resolve_nonlinearity(f"{__name__}:NOT_CALLABLE", ALPHA, 4)
    with pytest.raises(ConfigError, match="4 entries"):
        resolve_nonlinearity(lambda x: x[:2], ALPHA, 4)
    with pytest.raises(ConfigError, match="not Lipschitz"):
        resolve_nonlinearity(lambda x: 0.1 * np.sin(x), ALPHA, 4)
    with pytest.raises(ConfigError, match="cannot load"):
        resolve_nonlinearity("no_such_module:f", ALPHA, 4)
    with pytest.raises(ConfigError, match="unknown nonlinearity"):
        resolve_nonlinearity("cos-x9", ALPHA, 4)


@pytest.mark.parametrize(
    "change,needle",
    [
        (lambda d: d["plant"].update(alpha=0.0), "alpha"),
        (lambda d: d["plant"].update(alpha=-1.0), "alpha"),
        (lambda d: d["plant"].update(f=f"{__name__}:NOT_CALLABLE"), "callable"),
        (lambda d: d["known"].update(alpha=0.5), "no positive definite solution"),
        (lambda d: d["known"].update(alpha=0.0), "known.alpha must be > 0"),
        (lambda d: d.pop("known"), "needs [known] alpha"),
        (lambda d: d["plant"].pop("f"), "needs [plant] 'f'"),
        (lambda d: d["plant"].pop("alpha"), "needs [plant] 'alpha'"),
    ],
)
def test_bad_lipschitz_scenarios_fail_cleanly(tmp_path, capsys, change, needle):
    d = __import__("tomllib").loads(
        (
            __import__("importlib.resources").resources.files("intuitive_control.config")
            / "scenarios"
            / "harrier-lipschitz.toml"
        ).read_text()
    )
    change(d)
    path = tmp_path / "bad.toml"
    path.write_text(to_toml(d))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_bad_rigid_body_scenario_fails_cleanly(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(
        to_toml(
            {
                "name": "rb",
                "case": "rigid-body",
                "plant": {"J": [[1, 0, 0], [0, 1, 0], [0, 0, 3]], "x0": [1, 0, 0]},
            }
        )
    )
    assert main(["run", str(path)]) == 2
    assert "triangle inequality" in capsys.readouterr().err
