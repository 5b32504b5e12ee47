"""The scenario schema: every key of every table, its type, range, default and meaning.

One declaration serves three purposes: :func:`read_table` validates a parsed TOML table against
it (unknown keys, types, ranges, each error one sentence naming the key), the limits below
refuse files that would exhaust memory or time before anything is allocated, and
:func:`schema_markdown` writes the reference tables of ``docs/scenarios.md`` (a test checks
that the document and the schema agree)::

    python -m intuitive_control.config.schema
"""

from __future__ import annotations

from dataclasses import dataclass

from ..checks import ConfigError
from .fields import check_keys, value
from .limits import LIMITS, check_array

__all__ = [
    "CASES",
    "SCHEMA",
    "Field",
    "read_table",
    "schema_markdown",
]


@dataclass(frozen=True)
class Field:
    """One key of a table.

    Parameters
    ----------
    kind : str
        ``"number"``, ``"integer"``, ``"bool"``, ``"string"``, ``"choice"`` (a string from
        ``choices``), ``"strings"`` (a list of strings), ``"matrix"``, ``"vector"``,
        ``"weight"`` (number, diagonal list or matrix), ``"function"`` (a built-in name or
        ``"module:function"``) or ``"table"``.
    doc : str
        Meaning, for the reference table.
    default : str
        Default as shown in the reference table (``"required"`` for required keys).
    low, high : float, optional
        Inclusive bounds of a number (``low`` exclusive with ``low_open``).
    low_open : bool
        Require ``value > low``.
    choices : tuple of str
        Allowed strings of a ``"choice"``.
    """

    kind: str
    doc: str
    default: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()

    @property
    def required(self) -> bool:
        """``True`` when the key has no default."""
        return self.default == "required"

    def range_text(self) -> str:
        """The allowed values in words (for the reference table)."""
        if self.kind == "choice":
            return " or ".join(f'`"{c}"`' for c in self.choices)
        if self.low is None and self.high is None:
            return {"integer": "whole number", "number": "number"}.get(self.kind, self.kind)
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"<= {self.high:g}")
        return ("whole number " if self.kind == "integer" else "") + ", ".join(parts)


#: What the controller is told: ``known-b`` (B, ``[known] B``), ``unknown-ab`` (nothing),
#: ``lipschitz`` (the Lipschitz constant alpha of the plant's perturbation, ``[known] alpha``),
#: ``rigid-body`` (A = 0).
CASES = ("known-b", "unknown-ab", "lipschitz", "rigid-body")
_L = LIMITS

#: Every table of a scenario file, by name, with its keys in the order of the reference.
SCHEMA: dict[str, dict[str, Field]] = {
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
        "simulation": Field("table", "sample rate; with `[plant]` also the run length", "defaults"),
        "measurement": Field(
            "table",
            "noise and quantization the simulation adds to what the controller sees (needs "
            "`[plant]`)",
            "exact state",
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
    "stabilize": {
        "T": Field("number", "seconds between exit tests", "1", low=0, low_open=True, high=1e6),
        "sigma": Field(
            "number", "the seed's test `∫|e|² dt >= sigma`", "none", low=0, low_open=True
        ),
        "settle_ratio": Field(
            "number",
            "the stage ends when `∫|e|² dt` grew by at most this fraction in the last interval",
            "0.05",
            low=0,
            low_open=True,
            high=0.999999,
        ),
        "max_time": Field(
            "number",
            "seconds after which a still-growing error means failure (>= T)",
            "60",
            low=0,
            low_open=True,
            high=1e7,
        ),
        "replacement_after": Field(
            "number",
            "seconds of refused MRAC gains after which the least-squares model's LQR gain is "
            "offered to the certificate too",
            "15",
            low=0,
            high=1e7,
        ),
    },
    "optimize": {
        "window": Field(
            "number",
            "length of one data window in seconds (at least `hold` samples, at most `t_max`)",
            "0.01",
            low=0,
            low_open=True,
        ),
        "oversampling": Field(
            "number", "collect at least this many windows per unknown", "2", low=1, high=1e6
        ),
        "min_windows": Field(
            "integer", "collect at least this many windows (the seed's N of Ch. 8)", "none", low=1
        ),
        "max_condition": Field(
            "number",
            "test the end of collection at every window once the column-scaled data matrix is "
            "this well conditioned (else when the windows grew by a quarter)",
            "1e4",
            low=1,
            low_open=True,
        ),
        "max_windows": Field("integer", "then use what there is", "5000", low=1),
        "se_tol": Field(
            "number",
            "collect until the relative standard error of the applied gain's `P` is this small",
            "1e-7",
            low=0,
            low_open=True,
        ),
        "se_limit": Field(
            "number",
            "noisy samples end collection once the relative standard error of `P` is this small",
            "3e-4",
            low=0,
            low_open=True,
        ),
        "tol": Field(
            "number",
            "stop iterating when `‖P_k − P_k−1‖_F <= tol ‖P_k‖_F`",
            "1e-8",
            low=0,
            low_open=True,
            high=0.999999,
        ),
        "max_iterations": Field("integer", "per phase", "50", low=1, high=10_000),
        "hold": Field(
            "integer", "samples the learning input is held (1, 2 or 4)", "2", low=1, high=4
        ),
    },
    "excitation": {
        "amplitude": Field(
            "number",
            "amplitude of each sine (the seed's 0.1); when omitted each input's exploration "
            "gets `relative_amplitude` times the RMS of the input it took while stabilizing",
            "automatic",
            low=0,
            high=1e12,
        ),
        "relative_amplitude": Field(
            "number",
            "exploration RMS relative to the stabilizing input's (automatic amplitude only)",
            "0.3",
            low=0,
            low_open=True,
            high=1e6,
        ),
        "n_sines": Field(
            "integer",
            f"sines per input channel (all channels together <= {_L.max_sines})",
            "200",
            low=1,
            high=_L.max_sines,
        ),
        "max_frequency": Field(
            "number",
            "frequencies drawn in `[-max_frequency, max_frequency]` Hz",
            "25",
            low=0,
            low_open=True,
            high=1e9,
        ),
        "seed": Field(
            "integer", "seed of the `SeedSequence` that draws the frequencies", "0", low=0
        ),
    },
    "supervisor": {
        "envelope": Field(
            "number",
            "after the first hand-off |x| must stay within this factor of its peak while "
            "stabilizing; beyond it the controller switches at once to the last certified gain",
            "2",
            low=1,
            low_open=True,
            high=1e6,
        ),
        "explore_fraction": Field(
            "number",
            "exploration is halved while |x| exceeds this fraction of the envelope",
            "0.85",
            low=0,
            low_open=True,
            high=0.999999,
        ),
        "max_bad_samples": Field(
            "integer",
            "unusable samples (NaN, infinite, absurd) in a row before the controller stops",
            "10",
            low=1,
            high=1e9,
        ),
        "bad_sample_factor": Field(
            "number",
            "a sample beyond this factor times the envelope is a sensor fault",
            "1000",
            low=1,
            low_open=True,
        ),
        "validation_tol": Field(
            "number",
            "largest relative misfit of the identified model on fresh windows and against "
            "each learned P for the model to count as verified",
            "0.01",
            low=0,
            low_open=True,
        ),
        "certificate_margin": Field(
            "number",
            "standard errors of P(K0) its smallest eigenvalue must exceed to certify K0",
            "2",
            low=0,
            low_open=True,
            high=1e6,
        ),
        "certificate_condition": Field(
            "number",
            "largest condition number of the data that certify K0",
            "1e8",
            low=1,
            low_open=True,
        ),
    },
    "simulation": {
        "sample_rate": Field(
            "number",
            "controller samples per second (Hz), also of a controller spec without `[plant]`",
            "1000",
            low=0,
            low_open=True,
            high=1e7,
        ),
        "t_max": Field(
            "number",
            f"longest run in seconds (`t_max * sample_rate <= {_L.max_samples:g}` samples; "
            "needs `[plant]`)",
            "120",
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

_SCALARS = {"number": "float", "integer": "int", "bool": "bool", "string": "str"}


def read_table(table, name: str, where: str | None = None, *, schema=None) -> dict:
    """Check ``table`` against the schema's table ``name``; return its scalar values converted.

    Unknown keys, values of the wrong type and numbers out of range raise a one-line
    :class:`ConfigError` naming the key. Matrices, vectors, weights and subtables are returned
    as given (after :func:`check_array` for the array kinds); the caller knows their shapes.

    Parameters
    ----------
    table : mapping
        A parsed TOML table.
    name : str
        A key of :data:`SCHEMA` (or of ``schema``).
    where : str, optional
        Name of the table in messages; ``name`` by default.
    schema : dict, optional
        Another schema of the same form (for plant models with their own tables).
    """
    fields = (schema or SCHEMA)[name]
    where = name if where is None else where
    check_keys(table, fields, where)
    out = {}
    for key, raw in table.items():
        f = fields[key]
        dotted = key if where == "top level" else f"{where}.{key}"
        if f.kind in _SCALARS:
            out[key] = value(
                raw, _SCALARS[f.kind], dotted, low=f.low, high=f.high, low_open=f.low_open
            )
        elif f.kind == "choice":
            if not isinstance(raw, str) or raw not in f.choices:
                raise ConfigError(f"{dotted} must be one of {', '.join(f.choices)}, got {raw!r}")
            out[key] = raw
        elif f.kind == "strings":
            if not isinstance(raw, list) or not all(isinstance(v, str) for v in raw):
                raise ConfigError(f"{dotted} must be a list of strings")
            out[key] = raw
        elif f.kind in ("matrix", "vector", "weight"):
            check_array(raw, dotted)
            out[key] = raw
        elif f.kind == "function":
            if not (isinstance(raw, str) or callable(raw)):
                raise ConfigError(f"{dotted} must be a name or 'module:function' string")
            out[key] = raw
        else:
            out[key] = raw
    return out


def schema_markdown() -> str:
    """The reference tables of ``docs/scenarios.md``, generated from :data:`SCHEMA`."""
    lines = []
    for name, fields in SCHEMA.items():
        title = "top level" if name == "top level" else f"[{name}]"
        if name == "weights":
            title = "[[weights]]"
        lines += [
            f"### `{title}`",
            "",
            "| key | type | default | meaning |",
            "| --- | --- | --- | --- |",
        ]
        for key, f in fields.items():
            lines.append(f"| `{key}` | {f.range_text()} | {f.default} | {f.doc} |")
        lines.append("")
    limits = LIMITS
    lines += [
        "### Limits",
        "",
        "| limit | value |",
        "| --- | --- |",
        f"| states n | {limits.max_states} |",
        f"| inputs m | {limits.max_inputs} |",
        f"| samples of one run | {limits.max_samples:g} |",
        f"| memory of one run's time series | {limits.max_series_bytes / 1024**3:g} GiB |",
        f"| excitation sines, all channels | {limits.max_sines} |",
        f"| file size | {limits.max_file_bytes // 1024} KiB |",
        f"| nesting depth | {limits.max_depth} |",
        "",
    ]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(schema_markdown())
