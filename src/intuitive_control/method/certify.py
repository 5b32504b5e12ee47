"""Certificates from data: a gain is handed on only when measurements prove it stabilizing.

For any gain ``K`` and any input ``u`` applied to ``xdot = A x + B u``, the cost matrix ``P`` of
``K`` (``(A - BK)'P + P(A - BK) = -(Q + K'RK)``) satisfies along the measured trajectories ::

    x'Px |_t^{t+T} = -int x'(Q + K'RK)x + 2 int (u + Kx)'R K' x,      K' = R^-1 B'P

(the off-policy identity of Jiang & Jiang 2012; with B known the last term is
``2 int (u + Kx)'B'P x``). The data of the stabilize stage, recorded while MRAC adapts its gain
(``u = -K_hat(t) x + L_hat r``), therefore determine ``P`` of the frozen candidate ``K`` before
``K`` is ever applied alone. If ``Q + K'RK > 0`` and the estimated ``P`` is positive definite,
``V = x'Px`` is a Lyapunov function of ``A - BK``: the gain stabilizes.

An estimate is not the truth, so the certificate asks for a margin: the regression must have
full rank and a condition number below ``max_condition`` (so that ``P`` is determined by the
data, not by rounding), and ``P`` must stay positive definite under any error within
``margin`` standard errors. The test is made in the scaled coordinates ``D^-1/2 P D^-1/2``
with ``D = diag(P)``, which have the inertia of ``P`` (Sylvester) and do not depend on the
units of the states: the smallest eigenvalue of the scaled ``P`` must exceed ``margin`` times
the Frobenius norm of the scaled standard errors (Weyl: an error ``E`` moves eigenvalues by at
most ``||E||_2 <= ||E||_F``).

The quadratic regression has ``n(n+1)/2 + mn`` columns; with many states and one input the
stabilize stage's data can leave it rank deficient or conditioned beyond ``max_condition`` for
a long time although they determine the plant well. :func:`certify_from_model` is the second
proof, from the linear regression ``dx = A int x + B int u`` of the same windows
(:mod:`~intuitive_control.method.estimate`, ``n + m`` columns). With the estimate
``(A_hat, B_hat)``, ``A_c = A_hat - B_hat K`` and ``P`` solving ``A_c'P + P A_c = -I``, the
true closed loop is ``A_c + D`` with ``D = (A - A_hat) - (B - B_hat) K``, and ::

    (A_c + D)'P + P(A_c + D) = -I + D'P + P D  <  0    whenever  2 ||P||_2 ||D||_2 < 1.

Row ``i`` of ``D`` is the error of row ``i`` of ``[A B]`` times ``[I; -K]``, whose covariance is
``sigma_i^2 H`` (``H`` = :attr:`~.estimate.LinearEstimate.unit_covariance`); so ``||D||_F`` has
the standard error ``s_D = sqrt(sum_i sigma_i^2 tr([I; -K]'H [I; -K]))``, and the gain is
certified when ``2 ||P||_2 margin s_D < 1`` (``||D||_2 <= ||D||_F``).

That bound treats every error alike. On a plant with modes far apart it asks far more than
stability needs: on the diesel engine of Jiang & Jiang (2012), with slow modes near -0.025
and a fast one near -85, at noise 1e-3 of the state RMS the norm bound covered 0.008 of its
standard errors where 2 are asked, while the slowest closed-loop mode of the model's LQR gain
was 18 of its own standard errors from the imaginary axis. The third proof
(:func:`worst_abscissa`) therefore searches the ellipsoid of models within
``margin sqrt(n p)`` standard errors of the estimate (Mahalanobis distance; ``n p`` is the
number of estimated entries, so the radius is ``margin`` times the root mean square distance
of the truth from the estimate, as the norm bound's ``margin s_D``) for the model whose
closed loop under ``K`` is least stable, and certifies ``K`` when even that one is stable.
The search follows the first-order worst direction of each closed-loop eigenvalue and is
checked on the exact eigenvalues, so it finds a lower bound of the ellipsoid's worst case: a
statistical certificate of the same kind as the others, not a worst case over all models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eig, solve_continuous_lyapunov

from .estimate import LinearEstimate, integral_least_squares
from .optimize import off_policy_evaluation, policy_evaluation
from .recorder import WindowRecorder

__all__ = ["Certificate", "certify_from_model", "certify_gain", "worst_abscissa"]


@dataclass(frozen=True)
class Certificate:
    """Whether data prove a gain stabilizing, and why.

    Attributes
    ----------
    certified : bool
        ``True`` when the data prove ``A - B K`` Hurwitz.
    P : ndarray or None
        The estimated cost matrix of the gain (``None`` without enough data).
    min_eigenvalue : float
        Smallest eigenvalue of the scaled ``D^-1/2 P D^-1/2`` (``D = diag(P)``).
    standard_error : float
        Frobenius norm of the scaled standard errors of ``P``.
    rank, condition : int, float
        Rank and condition number of the column-scaled regression.
    reason : str
        One sentence for the stage log.
    kind : str
        ``"off-policy"`` (:func:`certify_gain`) or ``"model"`` (:func:`certify_from_model`,
        where ``P`` is the model's Lyapunov matrix, ``min_eigenvalue`` the robustness
        ``1 / (2 ||P||_2 s_D)`` and ``standard_error`` ``s_D``).
    worst_abscissa : float
        For ``"model"`` when the norm bound did not suffice: the largest real part of a
        closed-loop eigenvalue found within the ellipsoid of models (:func:`worst_abscissa`);
        ``nan`` otherwise.
    """

    certified: bool
    P: np.ndarray | None
    min_eigenvalue: float
    standard_error: float
    rank: int
    condition: float
    reason: str
    kind: str = "off-policy"
    worst_abscissa: float = np.nan


def certify_gain(
    recorder: WindowRecorder,
    K: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    *,
    n_unknowns: int,
    max_condition: float,
    B: np.ndarray | None = None,
    shift: float = 0.0,
    margin: float = 3.0,
) -> Certificate:
    """Certify (or refuse) the gain ``K`` from the windows of ``recorder``.

    Parameters
    ----------
    recorder : WindowRecorder
        Windows recorded under any input.
    K : ndarray, shape (m, n)
        The candidate gain.
    Q, R : ndarray
        Weights of the cost whose ``P`` is estimated (``Q > 0`` keeps the proof valid).
    n_unknowns : int
        Unknowns of the regression (``n(n+1)/2``, plus ``mn`` when ``B`` is unknown).
    max_condition : float
        Largest condition number of the column-scaled regression.
    B : ndarray, optional
        The known input matrix; ``None`` when B is unknown.
    shift : float
        Certify ``A + shift I - B K`` (Lipschitz worst case).
    margin : float
        Standard errors of ``P`` that its smallest eigenvalue must exceed.
    """
    rank, cond = recorder.condition(with_input=B is None, limit=max_condition)
    if recorder.n_windows < n_unknowns or rank < n_unknowns:
        return Certificate(
            False,
            None,
            np.nan,
            np.inf,
            rank,
            cond,
            f"not enough informative data to certify the gain (rank {rank} of {n_unknowns})",
        )
    data = recorder.data()
    if B is None:
        P, _, cond, se_P = off_policy_evaluation(data, Q, R, K, shift=shift)
    else:
        P, cond, se_P = policy_evaluation(data, Q, R, K, B, shift=shift, entrywise=True)
    d = np.diag(P)
    if not (np.all(np.isfinite(P)) and np.all(d > 0)):
        lam_min, se = -np.inf, np.inf
    else:
        s = 1.0 / np.sqrt(d)
        lam_min = float(np.linalg.eigvalsh(s[:, None] * P * s[None, :])[0])
        se = float(np.linalg.norm(s[:, None] * se_P * s[None, :]))
    if not cond <= max_condition:
        return Certificate(
            False,
            P,
            lam_min,
            se,
            rank,
            cond,
            f"the data are too poorly conditioned to certify the gain (condition {cond:.3g} "
            f"> {max_condition:.3g})",
        )
    if not lam_min > margin * se:
        return Certificate(
            False,
            P,
            lam_min,
            se,
            rank,
            cond,
            f"the data do not prove the gain stabilizing: smallest eigenvalue of its scaled P is "
            f"{lam_min:.3g}, standard error {se:.2g}",
        )
    return Certificate(
        True,
        P,
        lam_min,
        se,
        rank,
        cond,
        f"gain certified from {recorder.n_windows} windows: P > 0 (smallest scaled eigenvalue "
        f"{lam_min:.3g}, {lam_min / se if se > 0 else np.inf:.3g} standard errors; condition "
        f"{cond:.3g})",
    )


def certify_from_model(
    recorder: WindowRecorder,
    K: np.ndarray,
    *,
    max_condition: float,
    B: np.ndarray | None = None,
    shift: float = 0.0,
    margin: float = 3.0,
    estimate: LinearEstimate | None = None,
) -> Certificate:
    """Certify (or refuse) ``K`` from the linear least-squares model of the windows and its
    error bar (the second proof of the module docstring).

    Parameters
    ----------
    recorder : WindowRecorder
        Windows recorded under any input.
    K : ndarray, shape (m, n)
        The candidate gain.
    max_condition : float
        Largest condition number of the column-scaled regressor ``[int x, int u]``.
    B : ndarray, optional
        The known input matrix; ``None`` when B is unknown.
    shift : float
        Certify ``A + shift I - B K`` (Lipschitz worst case).
    margin : float
        Standard errors of the closed-loop error ``D`` that the robustness bound must cover.
    estimate : LinearEstimate, optional
        :func:`~intuitive_control.method.estimate.integral_least_squares` of the recorder's
        windows, when the caller has it already.
    """
    n = K.shape[1]
    p = n if B is not None else n + K.shape[0]
    if recorder.n_windows <= p:
        return _model_refusal(f"not enough windows for the model ({recorder.n_windows})")
    est = integral_least_squares(recorder.data(), B) if estimate is None else estimate
    if not (np.all(np.isfinite(est.A)) and np.all(np.isfinite(est.B))):
        return _model_refusal("the windows do not determine the model (rank deficient)")
    if not est.condition <= max_condition:
        return _model_refusal(
            f"the model's data are too poorly conditioned (condition {est.condition:.3g})",
            condition=est.condition,
        )
    Ac = est.A + shift * np.eye(n) - est.B @ K
    if not np.linalg.eigvals(Ac).real.max() < 0:
        return _model_refusal(
            "the gain does not stabilize the least-squares model", condition=est.condition
        )
    P = solve_continuous_lyapunov(Ac.T, -np.eye(n))
    C = np.eye(n) if B is not None else np.vstack([np.eye(n), -K])
    s_D = float(np.sqrt(est.residual_variance.sum() * np.trace(C.T @ est.unit_covariance @ C)))
    robustness = 1.0 / (2.0 * np.linalg.norm(P, 2) * s_D) if s_D > 0 else np.inf
    source = f"the least-squares model of {est.n_windows} windows"
    if robustness > margin:
        reason = (
            f"gain certified from {source}: robust to {robustness:.3g} standard errors of its "
            f"closed loop (condition {est.condition:.3g})"
        )
        return Certificate(True, P, robustness, s_D, p, est.condition, reason, "model")
    radius = margin * np.sqrt(C.shape[0] * n)
    worst = worst_abscissa(Ac, C, est.unit_covariance, est.residual_variance, radius)
    certified = bool(worst < 0.0)
    verdict = "gain certified" if certified else "the model's error bar does not prove the gain"
    reason = (
        f"{verdict} from {source}: robust to {robustness:.3g} standard errors of its closed "
        f"loop by the norm bound; the slowest closed-loop mode within {radius:.3g} standard "
        f"errors of the model (Mahalanobis) has real part {worst:.3g} "
        f"(condition {est.condition:.3g})"
    )
    return Certificate(certified, P, robustness, s_D, p, est.condition, reason, "model", worst)


def worst_abscissa(
    Ac: np.ndarray,
    C: np.ndarray,
    unit_covariance: np.ndarray,
    residual_variance: np.ndarray,
    radius: float,
    *,
    iterations: int = 8,
) -> float:
    """Largest real part of a closed-loop eigenvalue found over the models within ``radius``
    standard errors of the least-squares estimate (the third proof of the module docstring).

    Parameters
    ----------
    Ac : ndarray, shape (n, n)
        The estimated closed loop ``A_hat + shift I - B_hat K``.
    C : ndarray, shape (p, n)
        ``[I; -K]`` (``I`` when ``B`` is known): row ``i`` of the closed loop is row ``i`` of
        the estimated ``[A B]`` times ``C``.
    unit_covariance : ndarray, shape (p, p)
        ``H`` of the regression (:attr:`~.estimate.LinearEstimate.unit_covariance`).
    residual_variance : ndarray, shape (n,)
        ``sigma_i^2`` of each row's regression.
    radius : float
        Mahalanobis radius of the ellipsoid of models searched.
    iterations : int
        Linearizations per start.

    Notes
    -----
    Row ``i`` of ``[A B]`` has the covariance ``sigma_i^2 H``, rows
    independent. For an eigenvalue ``lambda`` of the closed loop with right and left vectors
    ``v``, ``w`` (``w^H v = 1``) the gradient of ``Re lambda`` with respect to row ``i`` is
    ``g_i = Re(conj(w_i) C v)``, and the model on the ellipsoid's boundary that raises the
    linearized ``Re lambda`` most is ``theta_i + radius sigma_i^2 H g_i / s`` with
    ``s^2 = sum_i sigma_i^2 g_i'H g_i``. Starting from each eigenvalue of the estimate, the
    search moves to that model, takes the gradient of the slowest mode there, and repeats; it
    returns the largest spectral abscissa among the estimate and every model visited (each
    one inside the ellipsoid, so the figure is a lower bound of the ellipsoid's worst case).
    """
    worst = float(np.linalg.eigvals(Ac).real.max())
    if not np.all(np.isfinite(residual_variance)) or not np.isfinite(worst):
        return np.inf
    s2 = np.asarray(residual_variance, dtype=float)

    def spectrum(M):
        lam, vl, vr = eig(M, left=True, right=True)
        scale = np.einsum("ik,ik->k", vl.conj(), vr)  # w^H v
        return lam, vl / scale.conj(), vr

    def ascent(vl, vr, k):
        g = np.real(vl[:, k].conj()[:, None] * (C @ vr[:, k])[None, :])  # n x p: g_i
        step = s2[:, None] * (g @ unit_covariance)  # sigma_i^2 H g_i, as rows
        s = float(np.sqrt(np.einsum("ip,ip->", step, g)))
        return (radius / s) * (step @ C) if s > 0 else np.zeros_like(Ac)

    lam0, vl0, vr0 = spectrum(Ac)
    for k0 in np.flatnonzero(lam0.imag >= 0):
        delta = ascent(vl0, vr0, k0)
        for _ in range(iterations):
            lam, vl, vr = spectrum(Ac + delta)
            k = int(np.argmax(lam.real))
            worst = max(worst, float(lam[k].real))
            delta = ascent(vl, vr, k)
    return worst


def _model_refusal(why: str, *, condition: float = np.inf) -> Certificate:
    return Certificate(False, None, np.nan, np.inf, 0, condition, why, "model")
