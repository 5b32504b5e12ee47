"""Shared fixtures: seed plants and small helpers for building scenarios in tests."""

from __future__ import annotations

import os

# The method's matrices are tiny: BLAS threads only contend for the cores, and on a busy
# 2-core machine a 6x6 expm took 16 ms instead of well under 1 ms (a built-in run gives the
# same numbers with one thread). Set before numpy is imported; the environment's setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from intuitive_control.config import load_scenario, parse_scenario  # noqa: E402
from intuitive_control.experiments import run_scenario  # noqa: E402
from intuitive_control.report import result_to_dict  # noqa: E402

_CH4 = load_scenario("harrier-unknown-ab").spec
#: Reference model of the seed's Harrier runs (Sec. 3.7 and Eq. 4.40), from the built-in file.
HARRIER_AM = _CH4.reference.Am
HARRIER_BM = _CH4.reference.Bm


def scenario_dict(name, A, B, x0, Am, *, Bm=None, case="unknown-ab", weights=None, **extra):
    """A scenario as parsed TOML data (matrices as nested lists); a ``known-b`` one is told
    the plant's ``B`` in ``[known]``."""
    n = np.shape(A)[0]
    if weights is None:
        weights = [{"Q": 1.0, "R": 1.0}, {"Q": np.linspace(1.0, 5.0, n).tolist(), "R": 0.5}]
    d = {
        "name": name,
        "case": case,
        "plant": {"A": np.asarray(A).tolist(), "B": np.asarray(B).tolist(), "x0": list(x0)},
        "reference": {
            "Am": np.asarray(Am).tolist(),
            "Bm": np.asarray(B if Bm is None else Bm).tolist(),
            "sign_L": 1,
        },
        "weights": weights,
    }
    if case == "known-b":
        d["known"] = {"B": np.asarray(B).tolist()}
    d.update(extra)
    return d


@pytest.fixture(scope="session")
def harrier_unknown_ab():
    """The built-in Ch. 4 run, shared by the tests that read its result."""
    result = run_scenario(load_scenario("harrier-unknown-ab"))
    return result, result_to_dict(result)


@pytest.fixture(scope="session")
def harrier_known_b():
    """The built-in Ch. 3 run."""
    result = run_scenario(load_scenario("harrier-known-b"))
    return result, result_to_dict(result)


@pytest.fixture(scope="session")
def harrier_lipschitz():
    """The built-in Ch. 5 run (Lipschitz perturbation, alpha known)."""
    result = run_scenario(load_scenario("harrier-lipschitz"))
    return result, result_to_dict(result)


@pytest.fixture(scope="session")
def spacecraft():
    """The built-in Ch. 6 run, simulated 8 s past identification instead of 2 s.

    Regulation under ``K = sqrt(10) I`` is slow (rates ``sqrt(10) / eig(J)``, 0.5 to 1 per
    second), so the longer tail shows it. The identification ends at 3.3 s, before the tail
    starts: every learned and identified number is that of ``icf run spacecraft``.
    """
    result = run_scenario(load_scenario("spacecraft").with_run(settle_time=8.0))
    return result, result_to_dict(result)


@pytest.fixture(scope="session")
def helicopter_ideal():
    """The built-in Ch. 8 run with every rig effect off (about 50 s simulated)."""
    result = run_scenario(load_scenario("helicopter-ideal"))
    return result, result_to_dict(result)


def run_dict(d):
    """Parse and run a scenario dict; return the result dict."""
    return result_to_dict(run_scenario(parse_scenario(d)))


def _toml_value(v):
    if isinstance(v, str):
        return '"' + v.replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v)) if isinstance(v, float) else str(v)


def to_toml(d: dict) -> str:
    """A small TOML writer for scenario dicts (scalars, arrays, tables, arrays of tables)."""
    lines = [
        f"{k} = {_toml_value(v)}"
        for k, v in d.items()
        if not isinstance(v, dict | list)
        or (isinstance(v, list) and not (v and isinstance(v[0], dict)))
    ]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"\n[{k}]")
            lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append(f"\n[[{k}]]")
                lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"
