"""The tables of the simulated part of a scenario: the run, the measurement, the process
disturbance and the plant (the controller never sees them)."""

from __future__ import annotations

from ..fields import Field
from ..limits import LIMITS as _L

__all__ = ["SIMULATION_TABLES"]

#: The simulation's tables, in the order of the reference.
SIMULATION_TABLES: dict[str, dict[str, Field]] = {
    "simulation": {
        "sample_rate": Field(
            "number",
            "the older spelling of `[loop] sample_rate`, read for files that predate `[loop]`; "
            "a file with both must give the same rate",
            "`[loop] sample_rate`",
            low=0,
            low_open=True,
            high=1e7,
        ),
        "t_max": Field(
            "number",
            f"longest run in seconds (`t_max * sample_rate <= {_L.max_samples:g}` samples; "
            "needs `[plant]`); when omitted, the run the controller asks for: 120 s times the "
            "time factor of its reference model, cut to what the limits on samples and memory "
            "allow (refused when that is less than `[stabilize] max_time`; "
            'docs/method.md, "Time scales")',
            "120 s x factor",
            low=0,
            low_open=True,
        ),
        "settle_time": Field(
            "number",
            "seconds simulated after the final stage (needs `[plant]`)",
            "2",
            low=0,
            low_open=True,
            high=1e7,
        ),
        "substeps": Field(
            "integer",
            "Runge-Kutta steps per sample for nonlinear plants (needs `[plant]`)",
            "2",
            low=1,
            high=1000,
        ),
    },
    "measurement": {
        "noise": Field(
            "vector",
            "standard deviation of white noise on each measured state (a number applies to "
            "all); relative to `scale` when that is given",
            "0",
        ),
        "scale": Field(
            "vector",
            "scale of each state (e.g. its RMS); with it `noise` is a fraction of the scale",
            "none",
        ),
        "quantization": Field("vector", "quantization step of each measured state (0: none)", "0"),
        "seed": Field("integer", "seed of the `SeedSequence` of the noise", "0", low=0),
    },
    "disturbance": {
        "intensity": Field(
            "vector",
            "standard deviation of each state's white-noise increment over one second, in the "
            "state's units per square root of a second (a number applies to all); relative to "
            "`scale` when that is given",
            "required",
        ),
        "scale": Field(
            "vector",
            "scale of each state (e.g. its RMS); with it `intensity` is a fraction of the scale "
            "per square root of a second",
            "none",
        ),
        "G": Field(
            "matrix",
            "n x q: how q independent Wiener processes enter the states (each row is then "
            "multiplied by that state's intensity)",
            "identity",
        ),
        "seed": Field("integer", "seed of the `SeedSequence` of the increments", "0", low=0),
    },
    "plant": {
        "model": Field(
            "string",
            "`linear`; `rigid-body` (default for that case); `helicopter`; others register "
            "in `config.plants.PLANT_MODELS` and define their own keys",
            '"linear"',
        ),
        "A": Field("matrix", f"state matrix, n x n (n <= {_L.max_states})", "required"),
        "B": Field("matrix", f"input matrix, n x m (m <= {_L.max_inputs})", "required"),
        "x0": Field("vector", "initial state (n)", "required"),
        "alpha": Field(
            "number",
            "Lipschitz constant of the simulated perturbation `f` (case `lipschitz`): it scales "
            "a built-in `f` and bounds a `module:function` one; the controller is told "
            "`[known] alpha` instead",
            "required for lipschitz",
            low=0,
            low_open=True,
        ),
        "f": Field(
            "function",
            '`"sin-x1"` (`alpha [sin x1, 0, ..., 0]`, seed Eq. 5.24), `"sin-all"` '
            '(`alpha sin x`) or `"module:function"` (case `lipschitz`)',
            "required for lipschitz",
        ),
    },
    "change": {
        "t": Field(
            "number",
            "time of the change in seconds; it acts from the first sample at or after it",
            "required",
            low=0,
        ),
        "A": Field("matrix", "the new state matrix (n x n)", "unchanged"),
        "B": Field("matrix", "the new input matrix (n x m)", "unchanged"),
        "input": Field(
            "string",
            "name of the input (`[inputs] names`, default `u_1` ..) whose column of B is "
            "scaled by `effectiveness`",
            "none",
        ),
        "effectiveness": Field(
            "number",
            "factor on that input's column of B (0.3: it keeps 30 % of its effect)",
            "none",
            low=0,
            high=1e6,
        ),
    },
    "plant (rigid-body)": {
        "model": Field("string", '`"rigid-body"`', '"rigid-body"'),
        "J": Field(
            "matrix",
            "inertia tensor, 3 x 3, symmetric positive definite, triangle inequality",
            "required",
        ),
        "x0": Field("vector", "initial angular velocity (3)", "required"),
    },
}
