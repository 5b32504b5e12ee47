"""Settings of the hybrid controller: weight pairs and every tuning value, immutable.

``ControllerSettings`` groups the settings of each stage (:class:`StabilizeSettings`,
:class:`OptimizeSettings`, :class:`ExcitationSettings`) with those of the state machine.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError, as_matrix, check_positive_definite, check_positive_semidefinite
from .optimize import OptimizeSettings
from .solver import SOLVE_MODES
from .stabilize import StabilizeSettings
from .watch import WatchSettings

__all__ = [
    "TIME_SCALED",
    "ControllerSettings",
    "ExcitationSettings",
    "OptimizeSettings",
    "StabilizeSettings",
    "SupervisorSettings",
    "WatchSettings",
    "WeightPair",
    "weight_pairs",
]


#: The settings that follow the closed loop's measured time scale unless given
#: (:mod:`~intuitive_control.method.timescale`), each with the power of the factor that
#: multiplies it: windows and the time to certify a gain grow with the time scale, the
#: exploration's frequencies shrink.
TIME_SCALED = {
    "optimize.window": 1,
    "stabilize.check_interval": 1,
    "stabilize.max_time": 1,
    "stabilize.replacement_after": 1,
    "excitation.max_frequency": -1,
}


@dataclass(frozen=True)
class WeightPair:
    """LQR weights of one optimize phase.

    Parameters
    ----------
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite.
    """

    Q: np.ndarray
    R: np.ndarray

    def __post_init__(self):
        Q = check_positive_semidefinite(as_matrix(self.Q, "Q"), "Q")
        R = check_positive_definite(as_matrix(self.R, "R"), "R")
        object.__setattr__(self, "Q", Q)
        object.__setattr__(self, "R", R)


def weight_pairs(weights, n: int, m: int) -> list[WeightPair]:
    """The weights of the optimize phases as :class:`WeightPair`, checked against the plant's
    dimensions.

    Parameters
    ----------
    weights : sequence of WeightPair or (Q, R)
        One pair per optimize phase, in order (at least one).
    n, m : int
        State and input dimensions.
    """
    pairs = [w if isinstance(w, WeightPair) else WeightPair(*w) for w in weights]
    if not pairs:
        raise ConfigError("at least one weight pair (Q, R) is needed")
    for i, w in enumerate(pairs, 1):
        if w.Q.shape != (n, n) or w.R.shape != (m, m):
            raise ConfigError(
                f"weights {i}: Q must be {n}x{n} and R {m}x{m}, got "
                f"{w.Q.shape[0]}x{w.Q.shape[1]} and {w.R.shape[0]}x{w.R.shape[1]}"
            )
    return pairs


@dataclass(frozen=True)
class ExcitationSettings:
    """Exploration signal of the optimize stage (see :class:`SumOfSines`).

    Parameters
    ----------
    amplitude : float or None
        Amplitude of each sine (the seed's 0.1). ``None`` scales it to the plant's units: each
        input channel's exploration gets an RMS of ``relative_amplitude`` times the RMS of the
        input that channel received while stabilizing.
    relative_amplitude : float
        Exploration RMS relative to the stabilizing input's RMS (``amplitude=None`` only).
    n_sines : int
        Sines per input channel (seed: 200).
    max_frequency : float
        Frequencies are drawn in ``[-max_frequency, max_frequency]`` hertz (seed: 25).
    seed : int
        Seed of the ``numpy.random.SeedSequence`` that draws the frequencies.
    """

    amplitude: float | None = None
    relative_amplitude: float = 0.3
    n_sines: int = 200
    max_frequency: float = 25.0
    seed: int = 0

    def __post_init__(self):
        if self.amplitude is not None and not (np.isfinite(self.amplitude) and self.amplitude >= 0):
            raise ConfigError("excitation amplitude must be a finite number >= 0")
        if not self.relative_amplitude > 0:
            raise ConfigError("excitation relative_amplitude must be > 0")


@dataclass(frozen=True)
class SupervisorSettings:
    """What keeps the loop safe whatever the learning does.

    Parameters
    ----------
    envelope : float
        After the first hand-off the state must stay within this factor of the largest
        ``|x|`` seen while stabilizing; a sample beyond it switches at once to the last
        certified gain (and the phase or stage that produced the offending gain is abandoned).
    explore_fraction : float
        Exploration is halved whenever ``|x|`` exceeds this fraction of the envelope, so that
        learning itself never drives the state to it.
    max_bad_samples : int
        Consecutive unusable samples (NaN, infinite, or a jump beyond ``bad_sample_factor``
        times the envelope) after which the controller stops safely (stage ``failed``).
    bad_sample_factor : float
        A sample whose norm exceeds this factor times the envelope is taken as a sensor fault,
        not as a state (a real state cannot jump that far in one sample under a certified gain).
    validation_tol : float
        Largest relative misfit of the identified model on fresh data, and between each
        phase's learned ``P`` and the ``P`` the identified model implies, for the model to count
        as verified.
    certificate_margin : float
        Standard errors of the estimated ``P`` that its smallest eigenvalue must exceed for a
        gain to be certified stabilizing.
    certificate_condition : float
        Largest condition number of the column-scaled regression that certifies a gain (the
        data of an adapting MRAC are less well spread than those of an exploring phase; the
        margin in standard errors already accounts for the spread that remains).
    """

    envelope: float = 2.0
    explore_fraction: float = 0.85
    max_bad_samples: int = 10
    bad_sample_factor: float = 1e3
    validation_tol: float = 1e-2
    certificate_margin: float = 2.0
    certificate_condition: float = 1e8

    def __post_init__(self):
        if not self.envelope > 1:
            raise ConfigError("supervisor envelope must be > 1")
        if not 0 < self.explore_fraction < 1:
            raise ConfigError("supervisor explore_fraction must lie in (0, 1)")
        if self.max_bad_samples < 1:
            raise ConfigError("supervisor max_bad_samples must be >= 1")
        if not self.bad_sample_factor > 1:
            raise ConfigError("supervisor bad_sample_factor must be > 1")
        if not self.validation_tol > 0:
            raise ConfigError("supervisor validation_tol must be > 0")
        if not self.certificate_margin > 0:
            raise ConfigError("supervisor certificate_margin must be > 0")
        if not self.certificate_condition > 1:
            raise ConfigError("supervisor certificate_condition must be > 1")


@dataclass(frozen=True)
class ControllerSettings:
    """Everything that tunes the hybrid controller.

    Parameters
    ----------
    sample_rate : float
        Samples per second at which :meth:`HybridController.step` is called (for the
        simulation; the controller itself uses the times it is given).
    stabilize : StabilizeSettings
        MRAC gains and exit test.
    optimize : OptimizeSettings
        Data collection and iteration.
    excitation : ExcitationSettings
        Exploration signal.
    supervisor : SupervisorSettings
        Envelope, bad samples, validation and certificate margins.
    watch : WatchSettings
        The watch after identification: exploration, false-alarm rate, test blocks.
    max_extra_phases : int
        Weight pairs the controller may add itself when identification lacks rank.
    max_restarts : int
        Returns to stabilization allowed before the controller gives up (FAILED).
    solves : str
        Where the heavy solves run (:mod:`~intuitive_control.method.solver`): ``"inline"``
        on the sampling path (simulations), ``"deferred"`` in a worker thread with the switch
        exactly ``solve_delay`` seconds of samples later (repeatable), ``"background"`` in a
        worker thread with the switch at the first sample after it finished, ``"process"`` in
        a worker process with the switch at the first sample after its answer is back (real
        time: the solves never hold the sampling thread's interpreter).
    solve_delay : float
        Seconds between a request and its answer in ``"deferred"`` mode (at least one sample).
    input_delay : int
        Samples from the sample an input is computed at to the sample it acts from: 0 (it
        acts at once, as in a simulation) or 1 (a rig's loop writes it at the next sample
        time, so the time the controller takes never lands inside a sample interval). The
        windows pair every interval with the input that really acted over it.
    derivatives : tuple of (int, int)
        Pairs ``(i, j)``, 0-based: state ``i`` is the time derivative of state ``j``, e.g. a
        rate that the rig synthesizes from a measured angle through a filter. The feedback
        uses the measured state as it is; learning replaces ``x_i`` by a lag-free derivative
        of the samples of ``x_j`` (:class:`~intuitive_control.method.recorder.WindowRecorder`).
    derivative_span : float
        Half-width in seconds of the fit behind each derived rate. Windows close this much
        later; a longer span averages more noise and smooths more of the fast motion.
    time_scaled : tuple of str
        The settings, of :data:`TIME_SCALED`, that follow the time scale of the closed loop
        measured while stabilizing (:mod:`~intuitive_control.method.timescale`): on a loop
        slower than :data:`~.timescale.REFERENCE_RATE` they are scaled from their values
        here; the others keep them. A scenario file leaves out those it sets; ``()`` keeps
        every value as given.
    """

    sample_rate: float = 1000.0
    stabilize: StabilizeSettings = field(default_factory=StabilizeSettings)
    optimize: OptimizeSettings = field(default_factory=OptimizeSettings)
    excitation: ExcitationSettings = field(default_factory=ExcitationSettings)
    supervisor: SupervisorSettings = field(default_factory=SupervisorSettings)
    watch: WatchSettings = field(default_factory=WatchSettings)
    max_extra_phases: int = 2
    max_restarts: int = 3
    solves: str = "inline"
    solve_delay: float = 0.1
    input_delay: int = 0
    derivatives: tuple = ()
    derivative_span: float = 0.03
    time_scaled: tuple = tuple(TIME_SCALED)

    def __post_init__(self):
        if not self.sample_rate > 0:
            raise ConfigError("sample_rate must be > 0")
        if self.max_extra_phases < 0 or self.max_restarts < 0:
            raise ConfigError("max_extra_phases and max_restarts must be >= 0")
        if self.solves not in SOLVE_MODES:
            raise ConfigError(f"solves must be one of {', '.join(SOLVE_MODES)}")
        if not self.solve_delay > 0:
            raise ConfigError("solve_delay must be > 0")
        if self.input_delay not in (0, 1):
            raise ConfigError("input_delay must be 0 or 1 samples")
        pairs = tuple((int(i), int(j)) for i, j in self.derivatives)
        object.__setattr__(self, "derivatives", pairs)
        derived = [i for i, _ in pairs]
        if any(i == j or i < 0 or j < 0 or j in derived for i, j in pairs) or len(
            set(derived)
        ) < len(derived):
            raise ConfigError(
                "derivatives must be pairs (i, j) of different states, each state derived "
                "at most once and from a state that is measured, not derived"
            )
        if not self.derivative_span > 0:
            raise ConfigError("derivative_span must be > 0 seconds")
        object.__setattr__(self, "time_scaled", tuple(self.time_scaled))
        unknown = [name for name in self.time_scaled if name not in TIME_SCALED]
        if unknown:
            raise ConfigError(
                f"time_scaled names settings that do not follow the time scale: "
                f"{', '.join(unknown)} (they are {', '.join(TIME_SCALED)})"
            )
