"""Reports of a run: plain-data results (JSON), a readable summary, time series and figures.

A simulation knows the true plant even though the controller does not, so every report also
compares what was learned with the truth: ``P_i*`` solves the Riccati equation of the true
plant for the phase's weights.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from scipy.linalg import solve_continuous_are

from .experiments import RunResult

__all__ = ["plain", "result_to_dict", "summary", "write_json", "write_series", "write_plots"]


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


def _true_P(result: RunResult, Q, R):
    """``P*`` of the true model for ``(Q, R)``; with a Lipschitz ``alpha`` the worst-case
    Riccati equation of ``(A + alpha I, B)`` (seed Eq. 5.23)."""
    plant = result.scenario.truth
    A = plant.A + result.scenario.reference.alpha * np.eye(plant.n_states)
    try:
        return solve_continuous_are(A, plant.B, Q, R)
    except (ValueError, np.linalg.LinAlgError):
        return None


def _errors(estimate, truth) -> tuple[float, float | None]:
    """``||estimate - truth||_F`` and its ratio to ``||truth||_F`` (None for a zero truth)."""
    err = float(np.linalg.norm(np.asarray(estimate) - truth))
    scale = float(np.linalg.norm(truth))
    return err, (err / scale if scale > 0 else None)


def _g(value, spec: str = ".3e") -> str:
    return "n/a" if value is None else format(value, spec)


def result_to_dict(result: RunResult) -> dict:
    """The run as JSON-ready data (matrices as nested lists).

    Parameters
    ----------
    result : RunResult
        A finished run.

    Notes
    -----
    Keys: ``scenario``, ``final_stage``, ``t_end``, ``wall_seconds``, ``stages`` (every stage
    change with time and reason), ``stabilize`` (``t_end``, ``K``), ``optimize`` (one entry per
    phase: ``Q``, ``R``, ``P``, ``K``, ``iterations``, ``t_start``, ``t_end``, convergence and
    data figures, and the errors against the truth), ``identified`` (``A``, ``B``, ``K``, the
    rank test, errors against the truth).
    """
    sc, ctl, sim = result.scenario, result.controller, result.simulation
    plant = sc.truth
    out: dict = {
        "scenario": {
            "name": sc.name,
            "case": sc.case,
            "source": sc.source,
            "description": sc.description,
        },
        "final_stage": ctl.stage.value,
        "t_end": float(sim.t[-1]),
        "sample_rate": sc.settings.sample_rate,
        "wall_seconds": result.wall_seconds,
        "stages": [
            {"t": e.t, "stage": e.stage.value, "phase": e.phase, "reason": e.reason}
            for e in ctl.events
        ],
    }
    if ctl.stabilizing_gain is not None:
        K0 = ctl.stabilizing_gain
        out["stabilize"] = {
            "t_end": ctl.t_stabilized,
            "K": _m(K0),
            "true_closed_loop_eigenvalues": [
                [float(z.real), float(z.imag)] for z in np.linalg.eigvals(plant.A - plant.B @ K0)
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
            "condition": p.condition,
            "added_by_controller": p.added,
        }
        Ps = _true_P(result, p.weights.Q, p.weights.R)
        if Ps is not None:
            entry["P_star"] = _m(Ps)
            entry["P_error"] = float(np.linalg.norm(p.result.P - Ps))
            entry["P_error_relative"] = entry["P_error"] / float(np.linalg.norm(Ps))
            entry["P_error_history"] = [float(np.linalg.norm(P - Ps)) for P in p.result.P_history]
        phases.append(entry)
    out["optimize"] = phases
    ident = ctl.identification
    if ident is not None:
        A_err, A_rel = _errors(ident.A, plant.A)
        B_err, B_rel = _errors(ident.B, plant.B)
        entry = {
            "A": _m(ident.A),
            "B": _m(ident.B),
            "K": _m(ctl.K_identified),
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
            entry["A_unshifted_error"], _ = _errors(ident.A_unshifted, plant.A)
        if sc.case == "rigid-body":
            entry.update(_inertia_estimate(ident.B, sc.plant.J))
        out["identified"] = entry
    out["warnings"] = list(sc.warnings)
    return plain(out)


def _inertia_estimate(B_hat: np.ndarray, J: np.ndarray) -> dict:
    """``J_hat = B_hat^-1`` (seed Eq. 6.35) with its symmetry and definiteness checked."""
    J_raw = np.linalg.inv(B_hat)
    J_hat = 0.5 * (J_raw + J_raw.T)
    err, rel = _errors(J_hat, J)
    return {
        "J": _m(J_hat),
        "J_asymmetry": float(np.linalg.norm(J_raw - J_raw.T) / np.linalg.norm(J_raw)),
        "J_positive_definite": bool(np.linalg.eigvalsh(J_hat).min() > 0),
        "J_error": err,
        "J_error_relative": rel,
        "J_true": _m(J),
    }


def write_json(result: RunResult, path) -> Path:
    """Write :func:`result_to_dict` to ``path``.

    Parameters
    ----------
    result : RunResult
        A finished run.
    path : str or Path
        Output file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result_to_dict(result), indent=2) + "\n", encoding="utf-8")
    return path


def write_series(result: RunResult, path) -> Path:
    """Write the sampled time series (``t``, ``x``, ``u``, ``stage``) to a NumPy ``.npz``.

    Parameters
    ----------
    result : RunResult
        A finished run.
    path : str or Path
        Output ``.npz`` file.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sim = result.simulation
    np.savez_compressed(path, t=sim.t, x=sim.x, u=sim.u, stage=sim.stage)
    return path


def _fmt_matrix(M, indent: str = "    ") -> str:
    M = np.atleast_2d(np.asarray(M, dtype=float))
    rows = [" ".join(f"{v:11.5g}" for v in row) for row in M]
    return "\n".join(indent + r for r in rows)


def summary(result: RunResult) -> str:
    """A readable multi-line report of the run.

    Parameters
    ----------
    result : RunResult
        A finished run.
    """
    d = result_to_dict(result)
    lines = [
        f"scenario {d['scenario']['name']} ({d['scenario']['case']}), "
        f"{d['sample_rate']:g} Hz, simulated {d['t_end']:.3f} s in "
        f"{d['wall_seconds']:.2f} s",
        "",
        "stages:",
    ]
    for e in d["stages"]:
        ph = f" {e['phase']}" if e["phase"] else ""
        lines.append(f"  t = {e['t']:8.3f} s  {e['stage']}{ph}: {e['reason']}")
    if "stabilize" in d:
        eig = ", ".join(
            f"{re:.3g}{im:+.3g}j" if im else f"{re:.3g}"
            for re, im in d["stabilize"]["true_closed_loop_eigenvalues"]
        )
        lines += [
            "",
            f"stabilizing gain K0 (t = {d['stabilize']['t_end']:.3f} s):",
            _fmt_matrix(d["stabilize"]["K"]),
            f"  true eig(A - B K0): {eig}",
        ]
    for p in d["optimize"]:
        extra = " (added by the controller)" if p["added_by_controller"] else ""
        lines += [
            "",
            f"phase {p['phase']}{extra}: t = {p['t_start']:.3f} .. {p['t_end']:.3f} s,"
            f" {p['iterations']} iterations, {p['n_windows']} windows, "
            f"data condition {_g(p['condition'], '.3g')}",
        ]
        lines += ["  P:", _fmt_matrix(p["P"]), "  K:", _fmt_matrix(p["K"])]
        if "P_error" in p:
            lines.append(
                f"  ||P - P*||_F = {p['P_error']:.3e} (relative {p['P_error_relative']:.3e})"
            )
    if "identified" in d:
        ident = d["identified"]
        if ident["A_known"]:
            lines += ["", "identified (A known):", "  A:", _fmt_matrix(ident["A"])]
        else:
            lines += [
                "",
                f"identified (rank(H) = {ident['rank']}, cond(H) = "
                f"{_g(ident['condition'], '.3g')}, residual {_g(ident['residual'], '.2e')}):",
                "  A_hat:",
                _fmt_matrix(ident["A"]),
            ]
        lines.append("  B (known):" if ident["B_known"] else "  B_hat:")
        lines.append(_fmt_matrix(ident["B"]))
        if not ident["A_known"]:
            lines.append(
                f"  ||A_hat - A||_F = {ident['A_error']:.3e} "
                f"(relative {_g(ident['A_error_relative'])})"
            )
        if "A_unshifted" in ident:
            lines.append(
                f"  without the worst-case shift (A_hat + {ident['alpha']:g} I): "
                f"||. - A||_F = {ident['A_unshifted_error']:.3e}"
            )
        if not ident["B_known"]:
            lines.append(
                f"  ||B_hat - B||_F = {ident['B_error']:.3e} "
                f"(relative {_g(ident['B_error_relative'])})"
            )
        if "J" in ident:
            lines += [
                "  J_hat = B_hat^-1 (symmetric part):",
                _fmt_matrix(ident["J"]),
                f"  ||J_hat - J||_F = {ident['J_error']:.3e}, asymmetry "
                f"{ident['J_asymmetry']:.1e}, positive definite: {ident['J_positive_definite']}",
            ]
    for w in d["warnings"]:
        lines += ["", f"warning: {w}"]
    lines += ["", f"final stage: {d['final_stage']}"]
    return "\n".join(lines)


def write_plots(result: RunResult, out_dir) -> list[Path]:
    """Write the seed's figures of a run as PNG files (Figs. 3.3-3.6 / 4.3-4.6).

    Parameters
    ----------
    result : RunResult
        A finished run.
    out_dir : str or Path
        Folder for the PNG files (created if needed).

    Notes
    -----
    ``states.png`` and ``inputs.png`` (histories with stage boundaries), and one
    ``P_error_phase<i>.png`` per phase (``||P_k - P*||_F`` against the iteration ``k``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sim, ctl = result.simulation, result.controller
    written = []
    switches = [e.t for e in ctl.events[1:]]
    for key, data, label in (("states", sim.x, "x"), ("inputs", sim.u, "u")):
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for j in range(data.shape[1]):
            ax.plot(sim.t, data[:, j], lw=1, label=f"${label}_{j + 1}$")
        for ts in switches:
            ax.axvline(ts, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("state" if key == "states" else "input")
        ax.set_title(f"{result.scenario.name}: {key} (dashed: stage changes)")
        ax.legend(loc="upper right", fontsize=8, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out / f"{key}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    for p in ctl.phases:
        Ps = _true_P(result, p.weights.Q, p.weights.R)
        if Ps is None:
            continue
        errs = [np.linalg.norm(P - Ps) for P in p.result.P_history]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.semilogy(range(1, len(errs) + 1), errs, "o-")
        ax.set_xlabel("iteration k")
        ax.set_ylabel(rf"$\|P_{{{p.index},k}} - P_{p.index}^*\|_F$")
        ax.set_title(f"phase {p.index}: error against the true plant's ARE")
        ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        path = out / f"P_error_phase{p.index}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written
