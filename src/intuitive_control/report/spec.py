"""What a controller is told, as readable text (``icf check``)."""

from __future__ import annotations

import numpy as np

from ..config.scenario import Scenario

__all__ = ["spec_summary"]

#: What each case tells the controller beyond the spec's own tables.
_KNOWN = {
    "known-b": "B (A unknown)",
    "unknown-ab": "nothing about the plant (A and B unknown)",
    "lipschitz": "alpha = {alpha:g} (A, B and the perturbation unknown)",
    "rigid-body": "A = 0 (B = J^-1 unknown)",
}


def _matrix(M) -> str:
    """``c I``, ``diag(...)`` or the rows of ``M``, in a line."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    d = np.diag(M)
    if M.shape[0] == M.shape[1] and np.array_equal(M, np.diag(d)):
        if np.all(d == d[0]):
            return f"{d[0]:g} I"
        return "diag(" + ", ".join(f"{v:g}" for v in d) + ")"
    return "[" + "; ".join(" ".join(f"{v:.5g}" for v in row) for row in M) + "]"


def _vector(v) -> str:
    return "[" + ", ".join(f"{x:.5g}" for x in np.ravel(v)) + "]"


def _loop(s) -> str:
    """The ``[loop]`` settings in a line: rate, where the solves run, the input delay."""
    solves = {
        "inline": "on the sampling path",
        "deferred": f"in a worker thread, each answer applied {s.solve_delay:g} s = "
        f"{max(1, round(s.solve_delay * s.sample_rate))} samples after the request",
        "background": "in a worker thread, each answer applied at the first sample after it "
        "is ready",
        "process": "in a worker process, each answer applied at the first sample after it is back",
    }[s.solves]
    delay = (
        "each input acts at once"
        if s.input_delay == 0
        else "each input is written at the next sample time"
    )
    return (
        f"  loop: {s.sample_rate:g} Hz; solves {s.solves} ({solves}); input delay "
        f"{s.input_delay} ({delay})"
    )


def spec_summary(scenario: Scenario) -> str:
    """The controller spec of a scenario as text: sizes, the loop, case, what is known, signals,
    limits, reference model and input, weights, and whether a plant is simulated.

    Parameters
    ----------
    scenario : Scenario
        A parsed scenario file (with or without a simulated plant).
    """
    spec = scenario.spec
    names, ref, s = spec.names, spec.reference, spec.settings
    head = f"spec {spec.name} ({spec.case})" + (f": {spec.description}" if spec.description else "")
    lines = [
        head,
        f"  source: {spec.source}",
        f"  n = {spec.n_states} states, m = {spec.n_inputs} inputs",
        _loop(s),
        "  states: " + ", ".join(names.state_label(i) for i in range(spec.n_states)),
        "  inputs: " + ", ".join(names.input_label(j) for j in range(spec.n_inputs)),
        "  known: " + _KNOWN[spec.case].format(alpha=ref.alpha),
    ]
    if spec.known_B is not None:
        lines.append(f"    B = {_matrix(spec.known_B)}")
    for i, j in s.derivatives:
        lines.append(
            f"  derived rate: {names.states[i]} = d/dt {names.states[j]} for learning (a cubic "
            f"fit over +-{s.derivative_span:g} s); the feedback uses it as measured"
        )
    if spec.input_limits is None:
        lines.append("  input limits: none")
    else:
        lines.append(
            "  input limits: "
            + ", ".join(
                f"{names.input_label(j)} in [{lo:g}, {hi:g}]"
                for j, (lo, hi) in enumerate(spec.input_limits)
            )
        )
    gamma = "automatic" if s.stabilize.gamma is None else f"{s.stabilize.gamma:g}"
    lines += [
        f"  reference model: Am = {_matrix(ref.Am)}",
        f"    Bm = {_matrix(ref.Bm)}, sign_L = {spec.sign_L:+g}, gamma {gamma}",
    ]
    r = spec.reference_input
    if r is None:
        lines.append("  reference input: none (regulation, r = 0)")
    else:
        steps = "".join(f", from t = {row[0]:g} s {_vector(row[1:])}" for row in r.steps)
        lines.append(f"  reference input: r = {_vector(r.r)}{steps}")
    lines.append("  weights, one pair per optimize phase:")
    lines += [
        f"    {i}: Q = {_matrix(w.Q)}, R = {_matrix(w.R)}" for i, w in enumerate(spec.weights, 1)
    ]
    lines += [f"  warning: {w}" for w in spec.warnings]
    sim = scenario.simulation
    if sim is None:
        lines.append(
            "  no simulated plant: run build_controller(load_spec(FILE)) in the real-time loop"
        )
    else:
        lines.append(
            f"  simulated plant: {type(sim.plant).__name__} with {sim.truth.n_states} x "
            f"{sim.truth.n_inputs} truth (never told to the controller), x0 = {_vector(sim.x0)}"
        )
    return "\n".join(lines)
