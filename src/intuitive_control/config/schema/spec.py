"""The tables of the controller spec that say what the controller is told: the top level, the
case and what it knows, the signals, the reference model and the weights."""

from __future__ import annotations

from ..fields import Field
from ..limits import LIMITS as _L

__all__ = ["CASES", "SPEC_TABLES"]

#: What the controller is told: ``known-b`` (B, ``[known] B``), ``unknown-ab`` (nothing),
#: ``lipschitz`` (the Lipschitz constant alpha of the plant's perturbation, ``[known] alpha``),
#: ``rigid-body`` (A = 0).
CASES = ("known-b", "unknown-ab", "lipschitz", "rigid-body")

#: The top level and the tables of what the controller is told, in the order of the reference.
SPEC_TABLES: dict[str, dict[str, Field]] = {
    "top level": {
        "name": Field("string", "label of the run", "required"),
        "case": Field(
            "choice",
            "what the controller knows: A unknown and B known (seed Ch. 3); A and B unknown "
            "(Ch. 4); A, B and a perturbation unknown, its Lipschitz constant known (Ch. 5); "
            "A = 0 and B = J^-1 unknown (Ch. 6)",
            "required",
            choices=CASES,
        ),
        "description": Field("string", "one line for `icf list`", '""'),
        "known": Field("table", "what the controller is told about the plant", "nothing"),
        "states": Field("table", "names and units of the states", "x_1 .. x_n"),
        "inputs": Field("table", "names, units and limits of the inputs", "u_1 .. u_m"),
        "reference": Field("table", "the MRAC reference model", "required (rigid-body: -I, I)"),
        "weights": Field("table", "one `[[weights]]` table per optimize phase", "required"),
        "stabilize": Field("table", "exit test of the stabilize stage", "defaults"),
        "optimize": Field("table", "data collection and iteration", "defaults"),
        "excitation": Field("table", "exploration signal (seed Eq. 4.42)", "defaults"),
        "supervisor": Field("table", "envelope, bad samples, validation, certificate", "defaults"),
        "watch": Field(
            "table", "the watch after identification: a changed plant is learned again", "defaults"
        ),
        "loop": Field(
            "table",
            "the sampling loop the controller runs in, on a rig or simulated: sample rate, "
            "input delay, where the heavy solves run",
            "defaults",
        ),
        "simulation": Field("table", "the run length (needs `[plant]`)", "defaults"),
        "measurement": Field(
            "table",
            "noise and quantization the simulation adds to what the controller sees (needs "
            "`[plant]`)",
            "exact state",
        ),
        "disturbance": Field(
            "table",
            "white process noise the simulation adds to the plant's dynamics (needs `[plant]`)",
            "none",
        ),
        "change": Field(
            "table",
            "one `[[change]]` table per change of the simulated linear plant (truth only; "
            "the controller is never told; needs `[plant]`)",
            "none",
        ),
        "t_final": Field(
            "number",
            "simulate exactly this many seconds; by default the run stops `settle_time` after "
            "the final stage (`identified` or `failed`), or at `t_max` (needs `[plant]`)",
            "none",
            low=0,
            low_open=True,
        ),
        "plant": Field(
            "table",
            "the simulated plant (the controller never sees it); without it the file is a "
            "controller spec for a real plant, which `icf check` validates and the Python API "
            "runs in a real-time loop",
            "none",
        ),
    },
    "known": {
        "B": Field(
            "matrix",
            f"the input matrix, n x m (m <= {_L.max_inputs}), told to the controller; it sets m",
            "required for known-b",
        ),
        "alpha": Field(
            "number",
            "Lipschitz constant of the plant's perturbation, told to the controller",
            "required for lipschitz",
            low=0,
            low_open=True,
        ),
    },
    "states": {
        "names": Field("strings", "one name per state (n)", "x_1 .. x_n"),
        "units": Field("strings", 'one unit per state (n), `""` for none', '""'),
        "derivative_of": Field(
            "strings",
            'per state (n), the name of the state it is the time derivative of, `""` for '
            "none: for a rate the rig synthesizes from a measured angle through a filter. The "
            "feedback uses the rate as measured; learning replaces it by the slope of a cubic "
            "fitted to the angle's samples, which has no lag",
            "none",
        ),
        "derivative_span": Field(
            "number",
            "half-width in seconds of that fit; windows close this much later",
            "0.03",
            low=0,
            low_open=True,
            high=10,
        ),
    },
    "inputs": {
        "names": Field("strings", "one name per input (m)", "u_1 .. u_m"),
        "units": Field("strings", 'one unit per input (m), `""` for none', '""'),
        "limits": Field(
            "matrix",
            "`[[low, high], ...]`, one row per input, `low <= 0 <= high`, `low < high`: every "
            "input the controller returns (MRAC, exploration, every gain, the supervisor's) "
            "is clipped to them, and learning uses the clipped input",
            "none",
        ),
    },
    "reference": {
        "Am": Field("matrix", "Hurwitz n x n", "required"),
        "Bm": Field(
            "matrix",
            "n x m; the unknown-B adaptive law adapts along `Bm`; it sets m",
            "`[known] B` (known-b)",
        ),
        "sign_L": Field("integer", "`sgn(L*)` with `B L* = Bm` (unknown-ab): 1 or -1", "1"),
        "gamma": Field(
            "number",
            "adaptation gain; when omitted it is chosen at every (re)start so that the initial "
            "adaptation rate is 3x the reference model's fastest mode and at most half the "
            "sample rate",
            "automatic",
            low=0,
            low_open=True,
            high=1e12,
        ),
        "N": Field(
            "matrix",
            "right-hand side of `Am'P + P Am = -N` (lipschitz: `... + P² = -N - alpha² I`)",
            "I (lipschitz: automatic)",
        ),
        "xm0": Field("vector", "initial reference state", "origin"),
        "r": Field("vector", "reference input of the MRAC stage (m entries)", "0 (regulation)"),
        "r_steps": Field(
            "matrix",
            "a piecewise-constant reference input: rows `[t, r_1, ..., r_m]`, from time `t` "
            "on the input is `r_1 .. r_m` (times > 0, increasing)",
            "none",
        ),
    },
    "weights": {
        "Q": Field(
            "weight", "n x n PSD; a number means that times I, a list a diagonal", "required"
        ),
        "R": Field(
            "weight", "m x m PD; a number means that times I, a list a diagonal", "required"
        ),
    },
}
