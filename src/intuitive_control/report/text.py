"""A run as readable text: stages, gains, learned solutions, identified model and errors."""

from __future__ import annotations

import numpy as np

from ..experiments.record import result_to_dict
from ..experiments.run import RunResult
from ..signals import SignalNames

__all__ = ["summary"]

#: Longest row name of a printed matrix.
_NAME_WIDTH = 16


def _g(value, spec: str = ".3e") -> str:
    return "n/a" if value is None else format(value, spec)


def _fmt_matrix(M, rows, cols, indent: str = "    ") -> str:
    M = np.atleast_2d(np.asarray(M, dtype=float))
    rows = [r[:_NAME_WIDTH] for r in rows]
    width = max(map(len, rows))
    head = " " * width + "".join(f" {c[:11]:>11}" for c in cols)
    body = [
        f"{r:<{width}}" + "".join(f" {v:11.5g}" for v in row)
        for r, row in zip(rows, M, strict=True)
    ]
    return "\n".join(indent + line for line in [head, *body])


def _signals(names: SignalNames) -> str:
    states = ", ".join(names.state_label(i) for i in range(names.n_states))
    inputs = ", ".join(names.input_label(j) for j in range(names.n_inputs))
    return f"states: {states}; inputs: {inputs}"


def summary(result: RunResult, names: SignalNames | None = None) -> str:
    """A readable multi-line report of the run.

    Parameters
    ----------
    result : RunResult
        A finished run.
    names : SignalNames, optional
        Names and units of the states and inputs (by default the spec's): listed at the top,
        and the rows and columns of every matrix.
    """
    d = result_to_dict(result)
    if names is None:
        names = result.scenario.spec.names
    xs, us = names.states, names.inputs
    lines = [
        f"scenario {d['scenario']['name']} ({d['scenario']['case']}), "
        f"{d['sample_rate']:g} Hz, simulated {d['t_end']:.3f} s in "
        f"{d['wall_seconds']:.2f} s",
        _signals(names),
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
            _fmt_matrix(d["stabilize"]["K"], us, xs),
            f"  true eig(A - B K0): {eig}",
        ]
    sup = d["supervisor"]
    lines.append(
        f"  supervisor: peak |x| {_g(sup['peak_stabilizing'], '.3g')} while stabilizing, "
        f"envelope {_g(sup['envelope'], '.3g')}, {sup['bad_samples']} unusable samples"
    )
    for p in d["optimize"]:
        extra = " (added by the controller)" if p["added_by_controller"] else ""
        lines += [
            "",
            f"phase {p['phase']}{extra}: t = {p['t_start']:.3f} .. {p['t_end']:.3f} s,"
            f" {p['iterations']} iterations, {p['n_windows']} windows, "
            f"data condition {_g(p['condition'], '.3g')}",
        ]
        lines += ["  P:", _fmt_matrix(p["P"], xs, xs), "  K:", _fmt_matrix(p["K"], us, xs)]
        if p["P_se"] is not None:
            lines.append(
                f"  {p['estimator']}; largest standard error of P {_g(np.max(p['P_se']), '.2e')}"
                f", of K {_g(np.max(p['K_se']), '.2e')}"
            )
        if "P_error" in p:
            lines.append(
                f"  ||P - P*||_F = {p['P_error']:.3e} (relative {p['P_error_relative']:.3e})"
            )
    if "identified" in d:
        ident = d["identified"]
        if ident["A_known"]:
            lines += ["", "identified (A known):", "  A:", _fmt_matrix(ident["A"], xs, xs)]
        else:
            lines += [
                "",
                f"identified (rank(H) = {ident['rank']}, cond(H) = "
                f"{_g(ident['condition'], '.3g')}, residual {_g(ident['residual'], '.2e')}):",
                "  A_hat:",
                _fmt_matrix(ident["A"], xs, xs),
            ]
        lines.append("  B (known):" if ident["B_known"] else "  B_hat:")
        lines.append(_fmt_matrix(ident["B"], xs, us))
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
        if ident.get("A_se") is not None:
            se = [("A", ident["A_se"])] if not ident["A_known"] else []
            se += [] if ident["B_known"] else [("B", ident["B_se"])]
            if se:
                lines.append(
                    "  standard errors in the Frobenius norm: "
                    + ", ".join(f"{k} {_g(float(np.linalg.norm(v)), '.2e')}" for k, v in se)
                )
        if "validation" in ident:
            v = ident["validation"]
            lines.append(
                f"  validation on {v['n_windows']} fresh windows: misfit "
                f"{_g(v['window_misfit'], '.2e')}, phase misfits "
                + ", ".join(_g(m, ".2e") for m in v["phase_misfits"])
                + (" (verified)" if v["passed"] else " (NOT verified)")
            )
        if "baseline" in d:
            b = d["baseline"]
            lines.append(
                f"  baseline, integral least squares of [A B] on the same {b['n_windows']} "
                f"windows: ||A - A_true||_F = {b['A_error']:.3e}"
                + ("" if ident["B_known"] else f", ||B - B_true||_F = {b['B_error']:.3e}")
                + f" (largest standard error {_g(np.max(b['A_se']), '.2e')})"
            )
        if "J" in ident:
            lines += [
                "  J_hat = B_hat^-1 (symmetric part):",
                _fmt_matrix(ident["J"], us, xs),
                f"  ||J_hat - J||_F = {ident['J_error']:.3e}, asymmetry "
                f"{ident['J_asymmetry']:.1e}, positive definite: {ident['J_positive_definite']}",
            ]
            if ident.get("J_se") is not None:
                lines.append(
                    f"  standard error of J_hat in the Frobenius norm "
                    f"{_g(float(np.linalg.norm(ident['J_se'])), '.2e')}"
                )
    if d["changes"] or len(d["models"]) > 1:
        lines += ["", "models (each against the plant in force when it was verified):"]
        for m in d["models"]:
            until = "" if m["t_replaced"] is None else f" until {m['t_replaced']:.3f} s"
            lines.append(
                f"  verified at {m['t']:.3f} s{until}: relative A error "
                f"{_g(m['A_error_relative'], '.2e')}, B error {_g(m['B_error_relative'], '.2e')}"
            )
            if m["reason"]:
                lines.append(f"    {m['reason']}")
        lines += [f"  plant change at {c['t']:.3f} s ({c['kind']})" for c in d["changes"]]
    for w in d["warnings"]:
        lines += ["", f"warning: {w}"]
    lines += ["", f"outcome: {d['outcome']} (final stage: {d['final_stage']})"]
    return "\n".join(lines)
