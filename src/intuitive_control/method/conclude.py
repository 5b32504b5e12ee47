"""What follows from an ended phase and from the fresh windows: pure functions of their data.

The controller asks its :class:`~.solver.Solver` for these, on or off the sampling path
(:func:`phase_solve`, :func:`validation_solve`); they read only what they are given (frozen
windows, the phases learned so far, what the controller was told) and return plain results
that the controller applies at a later sample.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from .bootstrap import bootstrap_errors
from .design import is_positive_definite, lqr_gain
from .estimate import LinearEstimate, integral_least_squares
from .identify import Identification, propagate_errors
from .optimize import OptimizeSettings
from .phase import PhaseLearner, PhaseStatus, learn
from .scaling import Scales, identify_scaled
from .settings import WeightPair
from .stages import PhaseRecord
from .ties import preferred
from .validate import Validation, validate_model
from .validate_stage import ValidateStage
from .windows import WindowData

__all__ = [
    "Conclusion",
    "Verdict",
    "conclude_phase",
    "informative_scores",
    "most_informative_phase",
    "phase_solve",
    "validate_identified",
    "validation_solve",
]


@dataclass(frozen=True)
class Conclusion:
    """What an ended phase gives.

    Attributes
    ----------
    phases : list of PhaseRecord
        Every phase so far, this one last (earlier ones learned again for noisy data).
    phase_data : list of WindowData
        Each phase's own windows.
    all_data : WindowData
        Every phase's windows together, after any ``earlier`` ones (the next phase's prior).
    baseline : LinearEstimate
        The integral least-squares model of ``all_data``.
    identification : Identification or None
        After the last phase: the model identified from the learned ``P_i`` with its error
        bars; ``None`` after an earlier phase.
    informative : int
        Index of the phase whose own windows determine the model best per window
        (:func:`most_informative_phase`): the fresh windows are recorded under its gain.
    """

    phases: list
    phase_data: list
    all_data: WindowData
    baseline: LinearEstimate
    identification: Identification | None
    informative: int = 0


def most_informative_phase(phase_data: list, B: np.ndarray | None = None) -> int:
    """The phase whose own windows give the integral least-squares model the smallest
    variance per window: ``n_i (||se_i|| / ||[A_i B_i]||)^2``, Frobenius norms.

    Which gain makes the most informative data depends on the plant: on the helicopter rig
    the certified MRAC gain moves the pitch by many encoder counts and the stiff learned gains
    do not, on the noisy Harrier the learned gains' data are the better ones. The phases have
    measured it, each under its own gain.

    Tie rule: on clean windows (none :attr:`~.windows.WindowData.noisy`) the standard errors
    are rounding residue, so the first phase (the certified hand-off gain) is kept; on noisy
    ones the first phase whose score is within
    :data:`~intuitive_control.method.ties.TIE_FACTOR` of the smallest
    (:func:`~intuitive_control.method.ties.preferred`).

    Parameters
    ----------
    phase_data : list of WindowData
        Each phase's own windows.
    B : ndarray, optional
        The known input matrix.
    """
    if not any(data.noisy for data in phase_data):
        return 0
    return preferred(informative_scores(phase_data, B))


def informative_scores(phase_data: list, B: np.ndarray | None = None) -> list[float]:
    """Each phase's ``n_i (||se_i|| / ||[A_i B_i]||)^2`` (:func:`most_informative_phase`):
    the variance per window of the integral least-squares model of its own windows, relative
    to the model (``inf`` for a zero model).

    Parameters
    ----------
    phase_data : list of WindowData
        Each phase's own windows.
    B : ndarray, optional
        The known input matrix.
    """
    scores = []
    for data in phase_data:
        est = integral_least_squares(data, B)
        size = np.sqrt(np.sum(est.A**2) + np.sum(est.B**2))
        se = np.sqrt(np.sum(est.se_A**2) + np.sum(est.se_B**2))
        scores.append(float(data.n_windows * (se / size) ** 2) if size > 0 else np.inf)
    return scores


def conclude_phase(
    record: PhaseRecord,
    data: WindowData,
    phases: list,
    phase_data: list,
    *,
    earlier: list | None = None,
    last: bool,
    settings: OptimizeSettings,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
) -> Conclusion:
    """The records, the baseline model and, after the last phase, the identification.

    Parameters
    ----------
    record : PhaseRecord
        The phase that ended.
    data : WindowData
        Its own windows.
    phases, phase_data : list
        The earlier phases and their windows.
    earlier : list of WindowData, optional
        Windows recorded before the phases (a noisy run's stabilize stage), learned from
        with theirs.
    last : bool
        ``True`` after the last weight pair: identify.
    settings : OptimizeSettings
        Iteration settings (to learn earlier phases again).
    B, A : ndarray, optional
        What the controller was told (known ``B``; ``A = 0`` for a rigid body).
    shift : float
        The phases learned the LQR of ``(A + shift I, B)``.
    """
    phases = phases + [record]
    phase_data = phase_data + [data]
    all_data = WindowData.concatenate(list(earlier or []) + phase_data)
    baseline = integral_least_squares(all_data, B)
    if not last:
        return Conclusion(phases, phase_data, all_data, baseline, None)
    phases = _relearn(phases, all_data, settings, B=B, A=A, shift=shift)  # once per identification
    learned = (
        [p.result.P for p in phases],
        [p.result.K for p in phases],
        [p.weights.Q for p in phases],
        [p.weights.R for p in phases],
    )
    model = dict(B=B, A=A, shift=shift)
    ident = identify_scaled(learned, Scales.measured(all_data, learned[3][0]), **model)
    informative = most_informative_phase(phase_data, B)
    if all_data.noisy:  # every phase learned from all_data: resample it for all together
        errs = bootstrap_errors(
            all_data,
            [p.weights for p in phases],
            [p.K_start for p in phases],
            settings,
            model_based=[p.result.model_based for p in phases],
            **model,
        )
        phases = [
            _with_errors(p, P_se, K_se)
            for p, P_se, K_se in zip(phases, errs.P_se, errs.K_se, strict=True)
        ]
        if ident.complete:
            ident = replace(ident, se_A=errs.se_A, se_B=errs.se_B, se_inverse_B=errs.se_inverse_B)
        if errs.baseline_se_A is not None and errs.baseline_se_B is not None:
            baseline = replace(baseline, se_A=errs.baseline_se_A, se_B=errs.baseline_se_B)
    else:
        covariances = [p.result.covariance for p in phases]
        if ident.complete and all(C is not None and np.all(np.isfinite(C)) for C in covariances):
            se_A, se_B, se_J = propagate_errors(*learned[:2], covariances, *learned[2:], **model)
            ident = replace(ident, se_A=se_A, se_B=se_B, se_inverse_B=se_J)
    return Conclusion(phases, phase_data, all_data, baseline, ident, informative)


def _with_errors(phase: PhaseRecord, P_se, K_se) -> PhaseRecord:
    """The phase with the bootstrap's standard errors (its own where the bootstrap has none)."""
    if P_se is None or K_se is None:
        return phase
    return replace(phase, result=replace(phase.result, P_se=P_se, K_se=K_se))


def _relearn(phases, data, settings, *, B, A, shift):
    """Learn the earlier phases of noisy data again from every phase's windows (off-policy
    data serve any weights); a phase keeps its result if the new one is not positive
    definite. Clean phases are already exact to rounding, and there more windows of other
    gains did not help (``harrier-known-b``: P1 1.6e-8 instead of 6.0e-9)."""
    if not data.noisy:
        return phases
    phases = list(phases)
    for i, p in enumerate(phases[:-1]):
        res = learn(data, p.weights, p.K_start, settings, B=B, A=A, shift=shift, model_based=None)
        if is_positive_definite(res.P):
            phases[i] = replace(p, result=res, learned_windows=data.n_windows)
    return phases


@dataclass(frozen=True)
class Verdict:
    """The validation of an identified model on fresh windows, and its final gain.

    Attributes
    ----------
    validation : Validation
        The checks of the model that is kept.
    model : Identification
        The model kept: the identified one, or the baseline when only it passed.
    source : str
        ``"riccati"`` or ``"integral least squares"``.
    K : ndarray or None
        The LQR gain of ``model`` for the first weights, when it passed and has one.
    error : str
        Why a model that passed gives no LQR (empty otherwise).
    """

    validation: Validation
    model: Identification
    source: str
    K: np.ndarray | None
    error: str


def validate_identified(
    data: WindowData,
    ident: Identification,
    baseline: LinearEstimate | None,
    phases: list,
    weights: WeightPair,
    *,
    tol: float,
    shift: float = 0.0,
    known_A: bool = False,
) -> Verdict:
    """Validate the identified model (or, failing that, the baseline) and design its LQR.

    Parameters
    ----------
    data : WindowData
        The fresh windows.
    ident : Identification
        The model identified from the learned ``P_i``.
    baseline : LinearEstimate or None
        The integral least-squares model of the phases' windows.
    phases : list of PhaseRecord
        The learned phases (their ``P_i`` must agree with the model).
    weights : WeightPair
        The first weight pair, for the final LQR.
    tol : float
        Validation tolerance.
    shift : float
        The phases learned the LQR of ``(A + shift I, B)``.
    known_A : bool
        ``A`` was told (a rigid body): only ``B`` is checked.
    """

    def check(A, B, se_A, se_B):
        return validate_model(
            data,
            A,
            B,
            [p.result.P for p in phases],
            [p.weights.Q for p in phases],
            [p.weights.R for p in phases],
            tol=tol,
            shift=shift,
            known_A=known_A,
            P_se=[p.result.P_se for p in phases],
            model_se=None if se_A is None or se_B is None else (se_A, se_B),
        )

    val, model, source = check(ident.A, ident.B, ident.se_A, ident.se_B), ident, "riccati"
    if not val.passed and baseline is not None and not known_A and not shift:
        # The model from the learned P_i amplifies their errors by cond(H); under measurement
        # noise the direct least-squares model of the same windows is the better estimate. It
        # is accepted only when it passes the same validation.
        val_base = check(baseline.A, baseline.B, baseline.se_A, baseline.se_B)
        if val_base.passed:
            model = replace(
                ident,
                A=baseline.A,
                B=baseline.B,
                se_A=baseline.se_A,
                se_B=baseline.se_B,
                se_inverse_B=None,
            )
            source = "integral least squares"
            val = replace(
                val_base,
                reason=f"{val_base.reason} (the integral least-squares model; the one from the "
                f"learned P_i was off by {val.window_misfit:.2g})",
            )
    K, error = None, ""
    if val.passed:
        try:
            K = lqr_gain(model.A, model.B, weights, shift)
        except (ValueError, np.linalg.LinAlgError) as exc:
            error = f"{val.reason}, but it gives no LQR ({exc})"
    return Verdict(val, model, source, K, error)


def phase_solve(
    learner: PhaseLearner,
    t_start: float,
    t_end: float,
    added: bool,
    phases: list,
    phase_data: list,
    earlier: list,
    *,
    last: bool,
    settings: OptimizeSettings,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
) -> Callable[[], tuple[PhaseStatus, Conclusion | None]]:
    """The phase's decision and, when it ends, everything that follows from it
    (:func:`conclude_phase`), as a solve that touches no state of the controller.

    Parameters
    ----------
    learner : PhaseLearner
        The phase asked for its decision.
    t_start, t_end : float
        When the phase began, and the sample of the request.
    added : bool
        The controller added the phase's weight pair itself.
    phases, phase_data : list
        The earlier phases and their windows (copied now).
    earlier : list of WindowData
        Windows recorded before the phases (copied now).
    last : bool
        ``True`` for the last weight pair: an ended phase is followed by the identification.
    settings : OptimizeSettings
        Iteration settings.
    B, A : ndarray, optional
        What the controller was told.
    shift : float
        The phases learn the LQR of ``(A + shift I, B)``.

    Returns
    -------
    callable
        ``solve() -> (status, conclusion)``; ``conclusion`` is ``None`` while the phase goes on.
        It touches no state of the controller and pickles (a worker process runs it).
    """
    return partial(
        _phase_conclusion,
        learner.decide(),
        (learner.index, learner.weights, learner.K_start, t_start, float(t_end), added),
        list(phases),
        list(phase_data),
        list(earlier),
        last=last,
        settings=settings,
        B=B,
        A=A,
        shift=shift,
    )


def _phase_conclusion(decide, phase, phases, phase_data, earlier, *, last, settings, B, A, shift):
    """:func:`phase_solve`'s solve: ``phase`` is ``(index, weights, K_start, t_start, t_end,
    added)`` of the phase asked."""
    status = decide()
    if status.result is None:
        return status, None
    index, weights, K_start, t_start, t_end, added = phase
    record = PhaseRecord(
        index,
        weights,
        K_start,
        status.result,
        t_start,
        t_end,
        status.n_windows,
        status.condition,
        added,
        sum(d.n_windows for d in earlier + phase_data) + status.data.n_windows,
    )
    conclusion = conclude_phase(
        record,
        status.data,
        phases,
        phase_data,
        earlier=earlier,
        last=last,
        settings=settings,
        B=B,
        A=A,
        shift=shift,
    )
    return status, conclusion


def validation_solve(
    validating: ValidateStage,
    ident: Identification,
    baseline: LinearEstimate | None,
    phases: list,
    weights: WeightPair,
    *,
    tol: float,
    shift: float = 0.0,
    known_A: bool = False,
) -> Callable[[], Verdict | None]:
    """The validation of the identified model on the fresh windows and the final LQR
    (:func:`validate_identified`), as a solve that touches no state of the controller.

    Parameters
    ----------
    validating : ValidateStage
        The stage whose fresh windows are asked for.
    ident : Identification
        The model identified from the learned ``P_i``.
    baseline : LinearEstimate or None
        The integral least-squares model of the phases' windows.
    phases : list of PhaseRecord
        The learned phases (copied now).
    weights : WeightPair
        The first weight pair, for the final LQR.
    tol : float
        Validation tolerance.
    shift : float
        The phases learned the LQR of ``(A + shift I, B)``.
    known_A : bool
        ``A`` was told (a rigid body): only ``B`` is checked.

    Returns
    -------
    callable
        ``solve() -> (verdict, next_check)``: the :class:`Verdict`, or ``None`` while the
        fresh windows are not enough, and the window count of the next check
        (:meth:`~.validate_stage.ValidateStage.decided`). It touches no state of the controller
        and pickles (a worker process runs it).
    """
    return partial(
        _validation,
        validating.decide(),
        ident,
        baseline,
        list(phases),
        weights,
        tol=tol,
        shift=shift,
        known_A=known_A,
    )


def _validation(decide, ident, baseline, phases, weights, *, tol, shift, known_A):
    """:func:`validation_solve`'s solve."""
    data, next_check = decide()
    if data is None:
        return None, next_check
    verdict = validate_identified(
        data, ident, baseline, phases, weights, tol=tol, shift=shift, known_A=known_A
    )
    return verdict, next_check
