"""The tables of the controller spec that become its settings: the stages (stabilize, optimize,
excitation, supervisor) and the sampling loop it runs in."""

from __future__ import annotations

from ...method.solver import SOLVE_MODES
from ..fields import Field
from ..limits import LIMITS as _L

__all__ = ["TUNING_TABLES"]

#: The settings tables, in the order of the reference.
TUNING_TABLES: dict[str, dict[str, Field]] = {
    "stabilize": {
        "T": Field(
            "number",
            "seconds between exit tests; omitted, it follows the time scale",
            "1 x factor",
            low=0,
            low_open=True,
            high=1e6,
        ),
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
            "seconds after which a still-growing error means failure (>= T); omitted, it "
            "follows the time scale",
            "60 x factor",
            low=0,
            low_open=True,
            high=1e7,
        ),
        "replacement_after": Field(
            "number",
            "seconds of refused MRAC gains after which the least-squares model's LQR gain is "
            "offered to the certificate too; omitted, it follows the time scale",
            "15 x factor",
            low=0,
            high=1e7,
        ),
    },
    "optimize": {
        "window": Field(
            "number",
            "length of one data window in seconds (at least `hold` samples, at most `t_max`); "
            "omitted, it follows the time scale",
            "0.01 x factor",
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
            "frequencies drawn in `[-max_frequency, max_frequency]` Hz; omitted, it follows "
            "the time scale",
            "25 / factor",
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
    "watch": {
        "enabled": Field(
            "bool",
            "after identification, keep testing the model on fresh windows and learn again "
            "when the plant changed (linear cases `known-b` and `unknown-ab`)",
            "true",
        ),
        "excitation": Field(
            "number",
            "exploration while watching, relative to the optimize stage's (0: none, and "
            "then no block is tested; the cost it adds is in docs/method.md, "
            '"Watching the identified plant")',
            "0.001",
            low=0,
            high=1e3,
        ),
        "max_frequency": Field(
            "number",
            "largest frequency of the watch's exploration in Hz (the test's sines over a "
            "block weigh the slow part of the input most)",
            "1.5",
            low=0,
            low_open=True,
            high=1e6,
        ),
        "false_alarm_rate": Field(
            "number",
            "false alarms per hour of watching the threshold allows at most",
            "0.01",
            low=0,
            low_open=True,
            high=3599,
        ),
        "block": Field(
            "number", "seconds of windows per tested block", "1.5", low=0, low_open=True, high=1e6
        ),
        "reference": Field(
            "number", "drift k of the CUSUM in normal scores", "1", low=0, low_open=True, high=1e3
        ),
        "floor": Field(
            "number",
            "relative model error the test counts as its null mean on clean samples",
            "0.003",
            low=0,
            low_open=True,
            high=1,
        ),
        "calibration": Field(
            "number",
            "seconds (whole blocks) after verification that only form the test's reference: "
            "the misfit the model shows then is its own, and later blocks are tested against it",
            "3",
            low=0,
            high=1e6,
        ),
    },
    "loop": {
        "sample_rate": Field(
            "number",
            "controller samples per second (Hz): the rig's loop rate, and the rate a scenario "
            "is simulated at",
            "1000",
            low=0,
            low_open=True,
            high=1e7,
        ),
        "input_delay": Field(
            "integer",
            "samples from the sample an input is computed at to the one it acts from: 0 (at "
            "once, as in a simulation) or 1 (a rig's loop writes each input at the next sample "
            "time, so the time the controller takes never lands inside a sample interval)",
            "0",
            low=0,
            high=1,
        ),
        "solves": Field(
            "choice",
            "where the heavy solves (a phase's iteration, the identification and its error "
            "bars, the validation, the final LQR) run: `inline` on the sampling path "
            "(simulations); `deferred` in a worker thread, the answer applied exactly "
            "`solve_delay` after the request (repeatable); `background` in a worker thread, "
            "the answer applied at the first sample after it is ready; `process` in a worker "
            "process, the samples shared with it, the answer applied at the first sample after "
            "it is back (a rig: the solves never hold the sampling thread)",
            '"inline"',
            choices=SOLVE_MODES,
        ),
        "solve_delay": Field(
            "number",
            'seconds from a request to its answer with `solves = "deferred"` (only there), '
            "at least one sample, rounded to whole samples",
            "0.1",
            low=0,
            low_open=True,
            high=1e6,
        ),
    },
}
