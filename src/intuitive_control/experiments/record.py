"""The record of a run as plain data (JSON-ready), with every learned quantity beside the truth.

A simulation knows the true plant even though the controller does not, so the record compares
what was learned with the truth: ``P_i*`` solves the Riccati equation of the true plant for the
phase's weights (:mod:`intuitive_control.evaluation`). Sweeps store this record per run; the
reports format it.
"""

from __future__ import annotations

import numpy as np

from ..evaluation.truth import inertia_estimate, relative_error, scenario_true_P, scenario_truth
from .run import RunResult

__all__ = ["plain", "result_to_dict"]


def _m(a) -> list:
    return np.asarray(a, dtype=float).tolist()


def plain(obj):
    """``obj`` with NumPy scalars made Python ones and non-finite floats made ``None``.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, arrays and scalars.
    """
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        return float(obj) if np.isfinite(obj) else None
    return obj


def result_to_dict(result: RunResult) -> dict:
    """The run as JSON-ready data (matrices as nested lists).

    Parameters
    ----------
    result : RunResult
        A finished run.

    Notes
    -----
    Keys: ``scenario`` (name, case, source, description, names and units of the states and
    inputs), ``outcome`` (``identified``, ``unverified``, ``incomplete`` or
    ``failed``), ``final_stage``, ``t_end``, ``wall_seconds``, ``stages`` (every stage change
    and event with time, reason and ``changed``), ``certificate`` (the last certificate of the
    stabilizing gain), ``supervisor`` (peak ``|x|`` while stabilizing, the envelope, bad samples),
    ``stabilize`` (``t_end``, ``K``), ``optimize`` (one entry per phase: ``Q``, ``R``, ``P``,
    ``K``, their standard errors ``P_se`` and ``K_se``, the ``estimator``, ``iterations``,
    ``n_windows`` (its own) and ``learned_windows`` (all it was learned from),
    ``t_start``, ``t_end``, convergence and data figures, and the errors against the truth),
    ``baseline`` (the direct integral least-squares ``A``, ``B`` of the same windows, with
    standard errors and errors against the truth), ``identified`` (``A``, ``B`` and their
    standard errors ``A_se``, ``B_se`` (``J_se`` for a rigid body), the final ``K``,
    ``verified``, the rank test, the validation on fresh data, errors against the truth),
    ``models`` (every verified model: when it was verified and, when the watch found the
    plant changed, replaced and why, with its errors against the plant in force when it was
    verified) and ``changes`` (the scenario's plant changes, truth only). A plant that changed
    is compared as it was in force: a phase at its end, the identified model and the baseline
    at the end of the run.
    """
    spec, ctl, sim = result.scenario.spec, result.controller, result.simulation
    plant = scenario_truth(result.scenario, float(sim.t[-1]))
    names = spec.names
    out: dict = {
        "scenario": {
            "name": spec.name,
            "case": spec.case,
            "source": spec.source,
            "description": spec.description,
            "states": list(names.states),
            "state_units": list(names.state_units),
            "inputs": list(names.inputs),
            "input_units": list(names.input_units),
        },
        "outcome": ctl.outcome,
        "final_stage": ctl.stage.value,
        "t_end": float(sim.t[-1]),
        "sample_rate": spec.settings.sample_rate,
        "wall_seconds": result.wall_seconds,
        "stages": [
            {
                "t": e.t,
                "stage": e.stage.value,
                "phase": e.phase,
                "reason": e.reason,
                "changed": e.changed,
            }
            for e in ctl.events
        ],
    }
    if ctl.certificates:
        c = ctl.certificates[-1]
        out["certificate"] = {
            "certified": c.certified,
            "kind": c.kind,
            "attempts": len(ctl.certificates),
            "P": None if c.P is None else _m(c.P),
            "min_eigenvalue": c.min_eigenvalue,
            "standard_error": c.standard_error,
            "condition": c.condition,
            "reason": c.reason,
        }
    sup = ctl.supervisor
    out["supervisor"] = {
        "peak_stabilizing": sup.peak,
        "envelope": sup.envelope,
        "bad_samples": sup.bad_total,
    }
    if ctl.stabilizing_gain is not None:
        K0 = ctl.stabilizing_gain
        then = scenario_truth(result.scenario, ctl.t_stabilized)
        out["stabilize"] = {
            "t_end": ctl.t_stabilized,
            "K": _m(K0),
            "true_closed_loop_eigenvalues": [
                [float(z.real), float(z.imag)] for z in np.linalg.eigvals(then.A - then.B @ K0)
            ],
        }
    phases = []
    for p in ctl.phases:
        entry = {
            "phase": p.index,
            "Q": _m(p.weights.Q),
            "R": _m(p.weights.R),
            "P": _m(p.result.P),
            "K": _m(p.result.K),
            "K_start": _m(p.K_start),
            "iterations": p.result.iterations,
            "converged": p.result.converged,
            "t_start": p.t_start,
            "t_end": p.t_end,
            "n_windows": p.n_windows,
            "learned_windows": p.learned_windows,
            "condition": p.condition,
            "added_by_controller": p.added,
            "estimator": _estimator(p.result),
            "P_se": None if p.result.P_se is None else _m(p.result.P_se),
            "K_se": None if p.result.K_se is None else _m(p.result.K_se),
        }
        Ps = scenario_true_P(result.scenario, p.weights.Q, p.weights.R, p.t_end)
        if Ps is not None:
            entry["P_star"] = _m(Ps)
            entry["P_error"] = float(np.linalg.norm(p.result.P - Ps))
            entry["P_error_relative"] = entry["P_error"] / float(np.linalg.norm(Ps))
            entry["P_error_history"] = [float(np.linalg.norm(P - Ps)) for P in p.result.P_history]
        phases.append(entry)
    out["optimize"] = phases
    base = ctl.baseline
    if base is not None:
        A_err, A_rel = relative_error(base.A, plant.A)
        B_err, B_rel = relative_error(base.B, plant.B)
        out["baseline"] = {
            "method": "integral least squares of [A B] on the windows of every phase",
            "A": _m(base.A),
            "B": _m(base.B),
            "A_se": _m(base.se_A),
            "B_se": _m(base.se_B),
            "condition": base.condition,
            "n_windows": base.n_windows,
            "A_error": A_err,
            "B_error": B_err,
            "A_error_relative": A_rel,
            "B_error_relative": B_rel,
        }
    ident = ctl.identification
    if ident is not None:
        A_err, A_rel = relative_error(ident.A, plant.A)
        B_err, B_rel = relative_error(ident.B, plant.B)
        entry = {
            "A": _m(ident.A),
            "B": _m(ident.B),
            "A_se": None if ident.se_A is None else _m(ident.se_A),
            "B_se": None if ident.se_B is None else _m(ident.se_B),
            "K": None if ctl.K_final is None else _m(ctl.K_final),
            "verified": ctl.outcome == "identified",
            "source": ctl.model_source,
            "A_known": ctl.known_A is not None,
            "B_known": ctl.known_B is not None,
            "rank": ident.rank,
            "condition": ident.condition,
            "residual": ident.residual,
            "A_error": A_err,
            "B_error": B_err,
            "A_error_relative": A_rel,
            "B_error_relative": B_rel,
            "A_true": _m(plant.A),
            "B_true": _m(plant.B),
        }
        if ident.A_unshifted is not None:
            entry["alpha"] = ctl.alpha
            entry["A_unshifted"] = _m(ident.A_unshifted)
            entry["A_unshifted_error"], _ = relative_error(ident.A_unshifted, plant.A)
        if spec.case == "rigid-body":
            entry.update(inertia_estimate(ident.B, result.scenario.simulation.plant.J))
            entry["J_se"] = None if ident.se_inverse_B is None else _m(ident.se_inverse_B)
        if ctl.validation is not None:
            v = ctl.validation
            entry["validation"] = {
                "passed": v.passed,
                "window_misfit": v.window_misfit,
                "phase_misfits": list(v.phase_misfits),
                "n_windows": v.n_windows,
            }
        out["identified"] = entry
    out["models"] = [_model(result.scenario, m) for m in ctl.models]
    out["changes"] = [
        {"t": c.t, "kind": c.kind, "input": c.input, "effectiveness": c.effectiveness}
        for c in result.scenario.simulation.changes
    ]
    out["warnings"] = list(spec.warnings)
    return plain(out)


def _model(scenario, model) -> dict:
    """One verified model of the history, beside the plant in force when it was verified."""
    truth = scenario_truth(scenario, model.t)
    return {
        "t": model.t,
        "t_replaced": model.t_replaced,
        "reason": model.reason,
        "source": model.source,
        "A": _m(model.A),
        "B": _m(model.B),
        "K": _m(model.K),
        "A_error_relative": relative_error(model.A, truth.A)[1],
        "B_error_relative": relative_error(model.B, truth.B)[1],
    }


def _estimator(result) -> str:
    """How a phase was learned: its iteration's equations, or the least-squares model's LQR."""
    rows = "test functions" if result.modulated else "least squares"
    return f"certainty equivalence ({rows})" if result.model_based else rows
