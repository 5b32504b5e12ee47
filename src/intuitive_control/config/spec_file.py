"""The controller spec of a scenario file: every table the controller may know, read into a
:class:`~intuitive_control.config.spec.ControllerSpec` (see
:mod:`intuitive_control.config.scenario` for the file and its simulated part)."""

from __future__ import annotations

import numpy as np

from ..checks import ConfigError, as_matrix, as_vector
from ..method.reference import ReferenceModel
from ..method.settings import (
    TIME_SCALED,
    ControllerSettings,
    ExcitationSettings,
    OptimizeSettings,
    StabilizeSettings,
    SupervisorSettings,
    WatchSettings,
    WeightPair,
)
from ..signals import SignalNames
from .schema import read_table
from .spec import ControllerSpec, ReferenceInput, check_known

__all__ = ["parse_spec_tables"]

#: Most optimize phases a file may ask for.
_MAX_PHASES = 32


def _weight(value, name: str, size: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be a number, a list or a matrix") from None
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.ndim == 1:
        if arr.size != size:
            raise ConfigError(f"{name} as a diagonal needs {size} entries, got {arr.size}")
        return np.diag(arr)
    return as_matrix(arr, name, (size, size))


def parse_spec_tables(data: dict, top: dict, sim: dict, source: str) -> ControllerSpec:
    """Every table of the file that the controller may know, as a controller spec.

    Parameters
    ----------
    data : dict
        The parsed file.
    top : dict
        Its top-level keys, read by the schema.
    sim : dict
        Its ``[simulation]`` table, read by the schema (for the older spelling of
        ``[loop] sample_rate``).
    source : str
        Where the file came from.

    Raises
    ------
    ConfigError
        For a missing, mistyped or inconsistent key, in one line naming it.
    """
    case = top["case"]
    rigid = case == "rigid-body"
    for key in () if rigid else ("reference", "weights"):
        if key not in data:
            raise ConfigError(f"missing required key '{key}'")
    known = read_table(data.get("known", {}), "known")

    # rigid body defaults (seed Eq. 6.36): Am = -I, Bm = I, sgn(L*) = +1 since L* = J > 0
    ref_t = data.get("reference", {"Am": -np.eye(3), "Bm": np.eye(3)} if rigid else {})
    ref = read_table(ref_t, "reference")
    if "Am" not in ref:
        raise ConfigError("[reference] needs 'Am'")
    Am = as_matrix(ref["Am"], "Am")
    n = Am.shape[0]
    Am = as_matrix(Am, "Am", (n, n))
    Bm = as_matrix(ref["Bm"], "Bm", (n, None)) if "Bm" in ref else None
    alpha = known.get("alpha", 0.0)
    known_B, m = check_known(case, n, Bm, known.get("B"), alpha)
    N = as_matrix(ref["N"], "N", (n, n)) if "N" in ref else None
    xm0 = as_vector(ref["xm0"], "xm0", n) if "xm0" in ref else None
    reference = ReferenceModel(Am, known_B if Bm is None else Bm, N, xm0, alpha=alpha)
    r_input = None
    if "r" in ref or "r_steps" in ref:
        r_input = ReferenceInput(ref.get("r", np.zeros(m)), ref.get("r_steps"))

    # rigid body default: Q = 10 I, R = I gives P = sqrt(10) J, unbiased by the gyroscopic term
    weights_t = data.get("weights", [{"Q": 10.0, "R": 1.0}] if rigid else None)
    if not isinstance(weights_t, list) or not weights_t:
        raise ConfigError("give at least one [[weights]] table with Q and R")
    if len(weights_t) > _MAX_PHASES:
        raise ConfigError(f"at most {_MAX_PHASES} [[weights]] tables are supported")
    weights = []
    for i, w in enumerate(weights_t, 1):
        w = read_table(w, "weights", f"weights {i}")
        if "Q" not in w or "R" not in w:
            raise ConfigError(f"[[weights]] {i} needs both Q and R")
        weights.append(WeightPair(_weight(w["Q"], f"Q{i}", n), _weight(w["R"], f"R{i}", m)))
    warnings = [_gyroscopic_bias_warning(i, w) for i, w in enumerate(weights, 1) if rigid]

    st = read_table(data.get("stabilize", {}), "stabilize")
    stab_kw = {"gamma": ref["gamma"]} if "gamma" in ref else {}
    for key, attr in (
        ("sigma", "sigma"),
        ("T", "check_interval"),
        ("settle_ratio", "settle_ratio"),
        ("max_time", "max_time"),
        ("replacement_after", "replacement_after"),
    ):
        if key in st:
            stab_kw[attr] = st[key]
    opt_kw = read_table(data.get("optimize", {}), "optimize")
    ex_kw = read_table(data.get("excitation", {}), "excitation")
    sup_kw = read_table(data.get("supervisor", {}), "supervisor")
    watch_kw = read_table(data.get("watch", {}), "watch")
    states = read_table(data.get("states", {}), "states")
    inputs = read_table(data.get("inputs", {}), "inputs")
    names = SignalNames.of(
        n,
        m,
        states=_strings(states, "states", "names", n),
        state_units=_strings(states, "states", "units", n),
        inputs=_strings(inputs, "inputs", "names", m),
        input_units=_strings(inputs, "inputs", "units", m),
    )
    settings_kw = _loop(read_table(data.get("loop", {}), "loop"), sim)
    given = {f"stabilize.{k}" for k in stab_kw} | {f"optimize.{k}" for k in opt_kw}
    given |= {f"excitation.{k}" for k in ex_kw}  # values given keep them
    settings_kw["time_scaled"] = tuple(name for name in TIME_SCALED if name not in given)
    derived = _strings(states, "states", "derivative_of", n)
    if derived is not None:
        settings_kw["derivatives"] = _derivatives(derived, names.states)
    if "derivative_span" in states:
        settings_kw["derivative_span"] = states["derivative_span"]
    settings = ControllerSettings(
        stabilize=StabilizeSettings(**stab_kw),
        optimize=OptimizeSettings(**opt_kw),
        excitation=ExcitationSettings(**ex_kw),
        supervisor=SupervisorSettings(**sup_kw),
        watch=WatchSettings(**watch_kw),
        **settings_kw,
    )
    return ControllerSpec(
        name=top["name"],
        case=case,
        reference=reference,
        weights=tuple(weights),
        settings=settings,
        sign_L=ref.get("sign_L", 1),
        known_B=known_B,
        input_limits=inputs.get("limits"),
        reference_input=r_input,
        names=names,
        description=top.get("description", ""),
        source=source,
        warnings=tuple(w for w in warnings if w),
    )


def _loop(loop: dict, sim: dict) -> dict:
    """``[loop]`` as keywords of :class:`ControllerSettings` (its keys are theirs), with the
    older ``[simulation] sample_rate`` read as ``[loop] sample_rate``."""
    if "sample_rate" in sim:
        if loop.get("sample_rate", sim["sample_rate"]) != sim["sample_rate"]:
            raise ConfigError(
                f"loop.sample_rate = {loop['sample_rate']:g} and simulation.sample_rate = "
                f"{sim['sample_rate']:g} disagree; give the rate once, in [loop]"
            )
        loop = {"sample_rate": sim["sample_rate"], **loop}
    if "solve_delay" in loop:
        solves = loop.get("solves", ControllerSettings.solves)
        if solves != "deferred":
            raise ConfigError(f'loop.solve_delay belongs to solves = "deferred", not {solves!r}')
        rate = loop.get("sample_rate", ControllerSettings.sample_rate)
        if loop["solve_delay"] * rate < 1:
            raise ConfigError(
                f"loop.solve_delay = {loop['solve_delay']:g} s is shorter than one sample "
                f"({1 / rate:g} s at {rate:g} Hz)"
            )
    return loop


def _derivatives(derived: list[str], names: tuple[str, ...]) -> tuple:
    """``[states] derivative_of`` as pairs ``(i, j)``: state ``i`` is the derivative of ``j``."""
    pairs = []
    for i, of in enumerate(derived):
        if of == "":
            continue
        if of not in names:
            raise ConfigError(
                f"states.derivative_of: {of!r} is not a state name ({', '.join(names)})"
            )
        pairs.append((i, names.index(of)))
    return tuple(pairs)


def _strings(table: dict, name: str, key: str, size: int) -> list[str] | None:
    """``table[key]`` (a list of strings checked by the schema) with ``size`` entries."""
    if key not in table:
        return None
    if len(table[key]) != size:
        raise ConfigError(f"{name}.{key} needs {size} entries, got {len(table[key])}")
    return table[key]


def _gyroscopic_bias_warning(i: int, w: WeightPair) -> str:
    """Why a rigid-body weight pair biases ``J_hat``, or ``""`` when it does not.

    Learning assumes linear dynamics; the gyroscopic term adds ``-2 w'P J^-1 (w x J w)`` to
    ``d/dt w'Pw``, which vanishes for every ``w`` only when ``P`` is a multiple of ``J``. With
    ``A = 0, B = J^-1`` the Riccati equation ``P J^-1 R^-1 J^-1 P = Q`` has the solution
    ``P = c J`` exactly when ``Q = c^2 R^-1``, i.e. when ``Q R`` is a multiple of the identity
    -- a test that needs no knowledge of ``J``.
    """
    QR = w.Q @ w.R
    c2 = np.trace(QR) / QR.shape[0]
    if c2 > 0 and np.linalg.norm(QR - c2 * np.eye(QR.shape[0])) <= 1e-9 * abs(c2) * 3:
        return ""
    return (
        f"weights {i}: Q R is not a multiple of the identity, so the learned P is not a "
        "multiple of J and the gyroscopic term biases J_hat (choose Q = c^2 R^-1, e.g. Q = 10 I, "
        "R = I)"
    )
