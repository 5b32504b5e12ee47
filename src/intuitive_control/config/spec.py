"""What the controller is told: a controller spec, apart from any simulated plant.

A :class:`ControllerSpec` holds everything a controller may know -- its reference model,
``sgn(L*)``, weights and settings, what its case says is known (``B`` for ``known-b``,
``A = 0`` for ``rigid-body``, the Lipschitz constant ``alpha`` in the reference model for
``lipschitz``), input limits, a reference input, and the names and units of the signals --
and nothing about the plant it will control. A scenario file without a ``[plant]`` table is
one (see :mod:`intuitive_control.config.scenario`); the controller factory
:func:`intuitive_control.experiments.build_controller` takes nothing else.

Errors name the scenario-file key of the field at fault (``known.B``, ``inputs.limits``,
``reference.r``, ...), so a file and a spec built in Python read the same.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError, as_matrix, as_vector, check_input_limits
from ..method.reference import ReferenceModel
from ..method.settings import ControllerSettings, WeightPair
from ..signals import SignalNames
from .limits import LIMITS, check_magnitude
from .schema import CASES

__all__ = ["ControllerSpec", "ReferenceInput", "check_known"]


@dataclass(frozen=True)
class ReferenceInput:
    """A piecewise-constant reference input ``r(t)`` of the MRAC stage.

    Parameters
    ----------
    r : array_like, shape (m,)
        The input from ``t = 0`` on.
    steps : array_like, shape (k, 1 + m), optional
        Rows ``[t, r_1, ..., r_m]``: from time ``t`` on the input is ``r_1 .. r_m``; times
        ``> 0`` and strictly increasing.
    """

    r: np.ndarray
    steps: np.ndarray | None = None
    _times: np.ndarray = field(init=False, repr=False, compare=False)
    _values: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        r = as_vector(self.r, "reference.r")
        m = r.size
        if self.steps is None:
            steps = np.zeros((0, 1 + m))
        else:
            steps = as_matrix(self.steps, "reference.r_steps", (None, 1 + m))
        times = steps[:, 0]
        if np.any(times <= 0) or np.any(np.diff(times) <= 0):
            raise ConfigError(
                "reference.r_steps: the times (first column) must be > 0 and strictly increasing"
            )
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "steps", steps)
        object.__setattr__(self, "_times", np.concatenate(([0.0], times)))
        object.__setattr__(self, "_values", np.vstack([r, steps[:, 1:]]))

    @property
    def n_inputs(self) -> int:
        """Number of entries of ``r``."""
        return self.r.size

    def __call__(self, t: float) -> np.ndarray:
        """``r(t)``: the value of the last piece that started at or before ``t``.

        Parameters
        ----------
        t : float
            Time in seconds.
        """
        i = max(int(np.searchsorted(self._times, t, side="right")) - 1, 0)
        return self._values[i].copy()


@dataclass(frozen=True)
class ControllerSpec:
    """Everything the controller may know, and nothing about the plant it controls.

    Parameters
    ----------
    name : str
        Label of the controller and of its runs.
    case : str
        What the controller knows, one of :data:`~intuitive_control.config.schema.CASES`.
    reference : ReferenceModel
        MRAC reference model; its ``alpha`` is the Lipschitz constant told to a
        ``lipschitz`` controller (and 0 for every other case).
    weights : tuple of WeightPair
        One pair per optimize phase.
    settings : ControllerSettings, optional
        Controller tuning.
    sign_L : float, optional
        ``sgn(L*)`` with ``B L* = Bm`` (``unknown-ab``, ``lipschitz``, ``rigid-body``).
    known_B : array_like, shape (n, m), optional
        The input matrix, required for case ``known-b`` and refused for every other case.
    input_limits : array_like, shape (m, 2), optional
        ``[low, high]`` of each input, ``low <= 0 <= high``: every input the controller returns
        is clipped to them.
    reference_input : ReferenceInput, optional
        ``r(t)`` of the MRAC stage; regulation (``r = 0``) when omitted.
    names : SignalNames, optional
        Names and units of the ``n`` states and ``m`` inputs; numbered by default.
    description : str, optional
        One line for listings.
    source : str, optional
        Where the spec came from (built-in name or file path).
    warnings : tuple of str, optional
        Doubts about the settings that do not stop a run (e.g. weights that bias ``J_hat``).

    Raises
    ------
    ConfigError
        When the case and what is known disagree (``known-b`` without ``known_B``, ``B`` or
        ``alpha`` for a case that is not told them, ``rigid-body`` not 3 x 3), when a size
        disagrees with ``n`` (``reference.Am``) or ``m`` (``known.B`` or ``reference.Bm``), when
        an input limit does not hold ``u = 0``, or when the settings or an entry of a matrix
        exceed the limits of :data:`~intuitive_control.config.limits.LIMITS`.
    TypeError
        When ``reference``, ``weights``, ``settings`` or ``reference_input`` have the wrong type.
    """

    name: str
    case: str
    reference: ReferenceModel
    weights: tuple
    settings: ControllerSettings = field(default_factory=ControllerSettings)
    sign_L: float = 1.0
    known_B: np.ndarray | None = None
    input_limits: np.ndarray | None = None
    reference_input: ReferenceInput | None = None
    names: SignalNames | None = None
    description: str = ""
    source: str = ""
    warnings: tuple = ()

    def __post_init__(self):
        if not isinstance(self.reference, ReferenceModel):
            raise TypeError("reference must be a ReferenceModel")
        n = self.reference.n_states
        known_B, m = check_known(
            self.case, n, self.reference.Bm, self.known_B, self.reference.alpha
        )
        object.__setattr__(self, "known_B", known_B)
        if self.sign_L not in (1, -1):
            raise ConfigError("reference.sign_L must be 1 or -1")
        object.__setattr__(self, "sign_L", float(self.sign_L))
        object.__setattr__(self, "weights", tuple(self.weights))
        if not all(isinstance(w, WeightPair) for w in self.weights):
            raise TypeError("weights must be WeightPair objects")
        if self.input_limits is not None:
            limits = check_input_limits(self.input_limits, "inputs.limits", m)
            object.__setattr__(self, "input_limits", limits)
        r = self.reference_input
        if r is not None:
            if not isinstance(r, ReferenceInput):
                raise TypeError("reference_input must be a ReferenceInput")
            if r.n_inputs != m:
                raise ConfigError(f"reference.r needs {m} entries, got {r.n_inputs}")
        names = SignalNames.numbered(n, m) if self.names is None else self.names
        if (names.n_states, names.n_inputs) != (n, m):
            raise ConfigError(
                f"the names are for {names.n_states} states and {names.n_inputs} inputs; the "
                f"controller has {n} and {m}"
            )
        object.__setattr__(self, "names", names)
        _check_settings(self.settings, m)
        self._check_magnitudes()

    def _check_magnitudes(self) -> None:
        """Refuse entries beyond ``LIMITS.max_entry`` before the controller decomposes them."""
        ref, r = self.reference, self.reference_input
        for where, values in (
            ("reference.Am", ref.Am),
            ("reference.Bm", ref.Bm),
            ("reference.N", ref.N),
            ("reference.xm0", ref.xm0),
            ("known.B", self.known_B),
            ("inputs.limits", self.input_limits),
            ("reference.r", None if r is None else r.r),
            ("reference.r_steps", None if r is None else r.steps),
            *((f"Q{i}", w.Q) for i, w in enumerate(self.weights, 1)),
            *((f"R{i}", w.R) for i, w in enumerate(self.weights, 1)),
        ):
            if values is not None:
                check_magnitude(values, where)

    @property
    def n_states(self) -> int:
        """Number of states ``n`` (of ``reference.Am``)."""
        return self.reference.n_states

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m`` (of ``known_B``, else of ``reference.Bm``)."""
        return (self.reference.Bm if self.known_B is None else self.known_B).shape[1]

    @property
    def known_A(self) -> np.ndarray | None:
        """The state matrix the case says is known: ``A = 0`` for ``rigid-body``, else ``None``."""
        return np.zeros((3, 3)) if self.case == "rigid-body" else None


def check_known(case: str, n: int, Bm, known_B, alpha: float) -> tuple[np.ndarray | None, int]:
    """Check what a case is told; return the known ``B`` (or ``None``) and the inputs ``m``.

    Parameters
    ----------
    case : str
        One of :data:`~intuitive_control.config.schema.CASES`.
    n : int
        Number of states (of the reference model's ``Am``).
    Bm : ndarray or None
        The reference model's input matrix, ``n x m``.
    known_B : array_like or None
        ``[known] B``: required for ``known-b``, refused otherwise; it sets ``m`` there
        (``Bm`` elsewhere).
    alpha : float
        ``[known] alpha``: > 0 for ``lipschitz``, 0 otherwise.

    Raises
    ------
    ConfigError
        When the case and what is known disagree, a shape disagrees, or ``rigid-body`` is not
        3 x 3.
    """
    if case not in CASES:
        raise ConfigError(f"case must be one of {', '.join(CASES)}, got {case!r}")
    if case == "known-b":
        if known_B is None:
            raise ConfigError("case 'known-b' needs [known] B")
        known_B = as_matrix(known_B, "known.B", (n, None))
        m = known_B.shape[1]
        if Bm is not None and Bm.shape != known_B.shape:
            raise ConfigError(f"Bm is {Bm.shape[0]}x{Bm.shape[1]} but known.B is {n}x{m}")
    else:
        if known_B is not None:
            raise ConfigError(f"known.B belongs to case 'known-b', not '{case}'")
        if Bm is None:
            raise ConfigError(f"case '{case}' needs [reference] Bm")
        m = Bm.shape[1]
    if (alpha > 0) != (case == "lipschitz"):
        raise ConfigError(
            "case 'lipschitz' needs [known] alpha > 0"
            if case == "lipschitz"
            else f"known.alpha belongs to case 'lipschitz', not '{case}'"
        )
    if case == "rigid-body" and (n, m) != (3, 3):
        raise ConfigError(f"case 'rigid-body' has 3 angular rates and 3 torques, got {n}x{m}")
    return known_B, m


def _check_settings(settings: ControllerSettings, m: int) -> None:
    """Refuse settings that would exhaust memory or contradict themselves on ``m`` inputs."""
    if not isinstance(settings, ControllerSettings):
        raise TypeError("settings must be ControllerSettings")
    sines = settings.excitation.n_sines
    if sines * m > LIMITS.max_sines:
        raise ConfigError(
            f"excitation.n_sines = {sines} on {m} inputs is more than {LIMITS.max_sines} sines"
        )
    opt, rate = settings.optimize, settings.sample_rate
    if opt.window * rate < opt.hold:
        raise ConfigError(
            f"optimize.window = {opt.window:g} s is shorter than the input hold of {opt.hold} "
            f"samples at {rate:g} Hz"
        )
