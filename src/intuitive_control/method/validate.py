"""Validation of an identified model on data it was not fitted to.

Two tests, both needing only measurements:

* **fresh windows.** For any symmetric ``M``, along the plant's trajectories ::

      x'Mx |_t^{t+T} = int x'(A'M + MA)x + 2 int u'B'M x,

  so the model ``(A_hat, B_hat)`` predicts every window's ``delta(x x')`` from its integrals
  ``I_xx``, ``I_ux``. The windows are recorded after identification, under the last learned
  gain plus exploration, and ``M`` runs over a basis of the symmetric matrices. (The learned
  ``P_i`` alone would not do: the identified model satisfies their Riccati equations by
  construction, so an ``M = P_i`` test is blind to errors those equations do not see.) When
  ``A`` is known (a rigid body, ``A = 0``) only ``B`` is tested, with ``M`` the learned
  ``P_i``: the gyroscopic term vanishes exactly for ``M`` proportional to ``J``, which the
  ``P_i`` are. The fresh windows give their own least-squares estimate of the unknown
  matrices (from the linear identity ``x(t_j) - x(t_j-1) = A int x + B int u`` when the samples
  are noisy, which that noise does not bias); the misfit is the model's relative distance from
  it, so a tolerance of 1 % reads
  as "the model agrees with an independent estimate from fresh data to 1 %". Noisy windows
  may also pass on their error bars: a process disturbance limits how precise a model a run
  of bounded length can give, and fresh windows are no more precise, so a model whose
  distance from the fresh estimate, standardized by both estimates' standard errors, is
  within the 99.9 % quantile of its chi-square distribution (:data:`FALSE_REJECTION`) passes
  too; fresh windows are collected until their estimate is within a third of the tolerance
  or twice as uncertain as the model (:data:`FRESH_RATIO`).
* **consistency.** Each phase's learned ``P_i`` against the Riccati solution of the identified
  model for the phase's weights (with the Lipschitz shift ``alpha``), within the tolerance or
  within three of ``P_i``'s own relative standard errors, whichever is larger: a ``P_i``
  learned from noisy samples to 2 % cannot refute a model to 1 %, and the fresh windows keep
  the tolerance.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_continuous_are, solve_triangular

from .estimate import LinearEstimate, integral_least_squares
from .fresh import FreshFactor, structured_estimate
from .tails import chi2_quantile
from .windows import WindowData, reduced_coeffs

__all__ = [
    "DETERMINED",
    "FALSE_REJECTION",
    "FRESH_RATIO",
    "Validation",
    "FRESH_ROWS",
    "first_check",
    "fresh_regression",
    "full_estimate",
    "is_determined",
    "estimate_relative_se",
    "validate_model",
]

#: Standard errors of a learned ``P_i`` by which the identified model's Riccati solution may
#: differ from it when that exceeds the tolerance (:func:`validate_model`).
CONSISTENCY_SE = 3.0

#: Probability that a model equal to the plant fails the standardized test of the fresh
#: windows (:func:`validate_model`), when both standard errors are calibrated.
FALSE_REJECTION = 1e-3

#: With noisy samples fresh windows are collected until the relative standard errors of their
#: estimates of ``A`` and ``B`` are a third of the tolerance or this many times the model's
#: own (:class:`ValidateStage`): the test then sees errors of a few of the model's standard
#: errors, from about a quarter of the model's data.
FRESH_RATIO = 2.0

#: Rows of the clean fresh regression per unknown entry of ``(A, B)`` at which validation
#: checks first, where that is fewer windows than half the phases' first attempt
#: (:func:`first_check`): a window gives ``n(n+1)/2`` rows, so the phases' count (one row a
#: window) collects 585 windows, 272 000 rows for 1020 unknowns, before the first check of a
#: 30-state plant with 4 inputs; 32 rows per unknown is 71 windows there, and every plant with
#: ``n <= 8`` keeps the phases' count of its unknowns.
FRESH_ROWS = 32


def first_check(n: int, m: int, phase_windows: int, asked: int | None = None) -> int:
    """Fresh windows collected before validation's first check: half the phases' first
    attempt, at least 10, at most those that give :data:`FRESH_ROWS` rows of the fresh
    regression per unknown unless the settings asked for more windows.

    Parameters
    ----------
    n, m : int
        States and inputs.
    phase_windows : int
        Windows before a phase's first attempt (:attr:`~.phases.OptimizeStage.min_windows`).
    asked : int, optional
        The settings' ``min_windows`` (the seed's ``N``), whose half is kept.
    """
    rows = int(np.ceil(FRESH_ROWS * (n * n + n * m) / (n * (n + 1) // 2)))
    return max(10, min(phase_windows // 2, max(rows, (asked or 0) // 2)))


#: Rows per regressor that the fresh estimate of noisy windows needs before its standard
#: errors may end collection: with a few rows, stopping at the first small residual variance
#: picked estimates 2-6 % off behind a claimed 0.3 % (noisy Harrier, 13-17 rows for 6
#: regressors).
ROWS_PER_REGRESSOR = 10

#: Smallest ratio of the smallest to the largest singular value of the column-scaled fresh
#: regression at which it determines the fresh estimate (:func:`is_determined`): far above
#: the 1e-16..1e-14 that rounding leaves in a singular regression, so no kernel's rounding
#: decides it. Clean windows are collected until it holds.
DETERMINED = 1e-10


@dataclass(frozen=True)
class Validation:
    """Outcome of :func:`validate_model`.

    Attributes
    ----------
    passed : bool
        ``True`` when both misfits are within the tolerance.
    window_misfit : float
        The larger of ``||A_hat - A_w||_F / ||A_w||_F`` and ``||B_hat - B_w||_F / ||B_w||_F``
        where ``(A_w, B_w)`` is the fresh windows' own least-squares estimate (``B`` alone when
        ``A`` is known); ``inf`` when the windows do not determine it.
    phase_misfits : tuple of float
        ``||P_i - P_i(A_hat, B_hat)||_F / ||P_i||_F`` per phase (``inf`` without a solution).
    n_windows : int
        Fresh windows used.
    reason : str
        One sentence for the stage log.
    """

    passed: bool
    window_misfit: float
    phase_misfits: tuple
    n_windows: int
    reason: str


def validate_model(
    data: WindowData,
    A: np.ndarray,
    B: np.ndarray,
    P_list: Sequence[np.ndarray],
    Q_list: Sequence[np.ndarray],
    R_list: Sequence[np.ndarray],
    *,
    tol: float,
    shift: float = 0.0,
    known_A: bool = False,
    P_se: Sequence[np.ndarray | None] | None = None,
    model_se: tuple[np.ndarray, np.ndarray] | None = None,
) -> Validation:
    """Test the identified ``(A, B)`` on fresh windows and against the learned ``P_i``.

    Parameters
    ----------
    data : WindowData
        Windows recorded after identification (not used to fit anything).
    A, B : ndarray
        The identified model.
    P_list, Q_list, R_list : sequence of ndarray
        Learned cost matrices and the weights of their phases.
    tol : float
        Largest relative misfit of each test.
    shift : float
        The phases learned the LQR of ``(A + shift I, B)``.
    known_A : bool
        ``A`` was known (only ``B`` identified, e.g. a rigid body with ``A = 0``).
    P_se : sequence of ndarray, optional
        Standard errors of the entries of each ``P_i``; the consistency test of phase ``i``
        allows ``max(tol, 3 ||se_i||_F / ||P_i||_F)``.
    model_se : tuple of ndarray, optional
        Standard errors ``(se_A, se_B)`` of the model's entries. With noisy windows a block
        (``A`` or ``B``) also passes when ``sum (model - fresh)^2 / (se_model^2 + se_fresh^2)``
        is within the ``1 - FALSE_REJECTION`` quantile of the chi-square distribution with a
        degree of freedom per entry.
    """
    noisy = data.noisy
    within = False  # the fresh estimate and the model agree within their error bars
    data = data.learning()
    n, m = B.shape
    W = None
    if known_A:  # only B was estimated: weigh the windows by the learned P_i (see above)
        iu = np.triu_indices(n)
        W = np.array([np.where(iu[0] == iu[1], 1.0, 2.0) * P[iu] for P in P_list]).T

    if not known_A and noisy:
        # noisy samples bias the quadratic regression (errors in variables); the linear one
        # of the same windows, x(t_j) - x(t_j-1) = A int x + B int u, is not
        est = integral_least_squares(data)
        theta = np.concatenate([est.A.ravel(), est.B.ravel()])
        determined = bool(np.all(np.isfinite(theta)))
        if model_se is not None and determined:
            within = _within_error_bars(A, B, est, model_se)
    elif not known_A:
        full = full_estimate(data)
        determined = full is not None
        theta = (
            np.concatenate([f.ravel() for f in full])
            if determined
            else np.full(n * n + n * m, np.nan)
        )
        if determined:
            # the quadratic regression may not resolve the tolerance (a lightly excited
            # plant: condition 1e9, its estimate 60 % off behind residuals of 1e-7); the
            # linear identity of the same windows may (there 3e-7 off): where that one is
            # precise to a third of the tolerance and the two differ by more, it is kept
            est = integral_least_squares(data)
            linear = np.concatenate([est.A.ravel(), est.B.ravel()])
            if estimate_relative_se(est) <= tol / 3.0 and _differ(theta, linear, n, tol / 3.0):
                theta = linear
    else:
        H, predict = fresh_regression(data, n, m, known_A=known_A, W=W)
        target = (data.dxx @ W).ravel() - predict(A, np.zeros((n, m)))
        theta, determined = _determined_solution(H, target)
    pairs = [(B.ravel(), theta[-n * m :])]
    if not known_A:
        pairs.append((A.ravel(), theta[: n * n]))
    window_misfit = (
        max(float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)) for a, b in pairs)
        if determined
        else np.inf
    )
    misfits, allowed = [], []
    A_design = A + shift * np.eye(A.shape[0])
    P_se = [None] * len(P_list) if P_se is None else P_se
    for P, Q, R, se in zip(P_list, Q_list, R_list, P_se, strict=True):
        try:
            P_model = solve_continuous_are(A_design, B, Q, R)
            misfits.append(float(np.linalg.norm(P - P_model) / np.linalg.norm(P)))
        except (ValueError, np.linalg.LinAlgError):
            misfits.append(np.inf)
        rel_se = 0.0 if se is None else float(np.linalg.norm(se) / np.linalg.norm(P))
        allowed.append(max(tol, CONSISTENCY_SE * rel_se) if np.isfinite(rel_se) else tol)
    worst = max(misfits)
    consistent = all(m <= a for m, a in zip(misfits, allowed, strict=True))
    passed = bool((window_misfit <= tol or within) and consistent)
    verdict = "verified" if passed else "not verified"
    widest = max(allowed)
    reason = (
        f"model {verdict}: {window_misfit:.2g} from the estimate of {data.n_windows} fresh "
        + (
            "windows (within the error bars of both), "
            if within and window_misfit > tol
            else "windows, "
        )
        + f"largest phase misfit {worst:.2g} (tolerance {tol:.2g}"
        + (f"; {widest:.2g} where the learned P is less precise" if widest > tol else "")
        + ")"
    )
    return Validation(passed, window_misfit, tuple(misfits), data.n_windows, reason)


def _differ(theta: np.ndarray, other: np.ndarray, n: int, tol: float) -> bool:
    """Whether the ``A`` or the ``B`` part of two estimates ``theta`` differ by more than
    ``tol`` relative to ``other``'s (Frobenius)."""
    parts = [slice(0, n * n), slice(n * n, theta.size)]
    return any(np.linalg.norm(theta[k] - other[k]) > tol * np.linalg.norm(other[k]) for k in parts)


def estimate_relative_se(est: LinearEstimate) -> float:
    """The larger relative standard error (Frobenius norm) of an estimate's ``A`` and ``B``.

    Parameters
    ----------
    est : LinearEstimate
        An estimate with its standard errors.
    """
    return max(
        np.linalg.norm(est.se_A) / np.linalg.norm(est.A),
        np.linalg.norm(est.se_B) / np.linalg.norm(est.B),
    )


def _within_error_bars(A, B, est, model_se) -> bool:
    """Both blocks of the model within the chi-square bound of the fresh estimate."""
    for model, fresh, se_m, se_f in (
        (A, est.A, model_se[0], est.se_A),
        (B, est.B, model_se[1], est.se_B),
    ):
        var = np.asarray(se_m, dtype=float) ** 2 + np.asarray(se_f, dtype=float) ** 2
        if not np.all(np.isfinite(var)) or np.any(var <= 0):
            return False
        statistic = float(np.sum((model - fresh) ** 2 / var))
        if statistic > chi2_quantile(1.0 - FALSE_REJECTION, var.size):
            return False
    return True


def fresh_regression(
    data: WindowData, n: int, m: int, *, known_A: bool = False, W: np.ndarray | None = None
) -> tuple[np.ndarray, Callable]:
    """The regression of the fresh windows' ``delta(x x')`` on the unknown matrices.

    Returns ``H`` (a column per entry of ``A`` (unless ``known_A``) and of ``B``, a row per
    window and basis matrix ``M``) and ``predict(A, B)``, the rows that a model predicts.

    Parameters
    ----------
    data : WindowData
        The fresh windows, as learned from (:meth:`~.windows.WindowData.learning`).
    n, m : int
        States and inputs.
    known_A : bool
        ``A`` is known: columns for ``B`` only.
    W : ndarray, optional
        Weights of the reduced symmetric coefficients (the ``M``), by default every basis
        matrix.
    """

    def predict(A_, B_):
        rows = 2.0 * reduced_coeffs(A_ @ data.Ixx + B_ @ data.Iux)
        return (rows if W is None else rows @ W).ravel()

    basis = []
    if not known_A:
        for k in range(n * n):
            E = np.zeros(n * n)
            E[k] = 1.0
            basis.append(predict(E.reshape(n, n), np.zeros((n, m))))
    for k in range(n * m):
        E = np.zeros(n * m)
        E[k] = 1.0
        basis.append(predict(np.zeros((n, n)), E.reshape(n, m)))
    return np.array(basis).T, predict


def _determined_solution(H: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(least-squares solution, is_determined(H))`` from one least-squares solve of the
    column-scaled ``H`` (LAPACK's SVD-based ``gelsd``, which gives the singular values and
    never forms the left singular vectors); the solution is NaN where ``H`` is not
    determined (nothing reads it then)."""
    norms = np.linalg.norm(H, axis=0)
    if H.shape[0] < H.shape[1] or not (np.all(np.isfinite(H)) and np.all(norms > 0)):
        return np.full(H.shape[1], np.nan), False
    z, _, _, s = np.linalg.lstsq(H / norms, target, rcond=None)
    if not s[-1] > DETERMINED * s[0]:
        return np.full(H.shape[1], np.nan), False
    return z / norms, True


def full_estimate(
    data: WindowData, factor: FreshFactor | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """The fresh windows' least-squares ``(A, B)`` where the Gram matrix
    (:func:`~.fresh.structured_estimate`) or else the full regression (:func:`is_determined`)
    shows them determined, else ``None``.

    The full regression ``H`` (:func:`fresh_regression`) beside its target is reduced to its
    triangular factor (:class:`~.fresh.FreshFactor`), whose ``p x p`` triangle, column-scaled,
    has the singular values of the column-scaled ``H`` and solves the least-squares problem;
    the answer is kept with ``data``: validation asks twice of the same windows, whether to
    stop collecting and then for the estimate.

    Parameters
    ----------
    data : WindowData
        The fresh windows, as learned from (clean: their own rows).
    factor : FreshFactor, optional
        The factor of the first of these windows from an earlier check (updated in place
        with the others); by default one made for ``data`` alone.
    """
    if data._fresh is None:
        estimate = structured_estimate(data)
        if estimate is None:
            estimate = _full_solution(data, FreshFactor() if factor is None else factor)
        data._fresh = (estimate,)
    return data._fresh[0]


def _full_solution(data: WindowData, factor: FreshFactor) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`full_estimate` from the full regression: ``None`` where it has fewer rows than
    columns, a zero column, a value that is not finite (as :func:`is_determined` refuses) or
    a singular value ratio within :data:`DETERMINED`."""
    _, m, n = data.Iux.shape
    p = n * n + n * m
    if data.dxx.size < p:
        return None
    R = factor.update(data)
    norms = np.linalg.norm(R[:, :p], axis=0)
    if not (np.all(np.isfinite(R)) and np.all(norms > 0)):
        return None
    s = np.linalg.svd(R[:p, :p] / norms, compute_uv=False)
    if not s[-1] > DETERMINED * s[0]:
        return None
    theta = solve_triangular(R[:p, :p], R[:p, p])
    return theta[: n * n].reshape(n, n), theta[n * n :].reshape(n, m)


def is_determined(H: np.ndarray) -> bool:
    """Whether the column-scaled ``H`` has a smallest singular value above
    :data:`DETERMINED` times its largest (a rank decision that rounding cannot flip).

    Parameters
    ----------
    H : ndarray
        A regression matrix.
    """
    norms = np.linalg.norm(H, axis=0)
    if H.shape[0] < H.shape[1] or not (np.all(np.isfinite(H)) and np.all(norms > 0)):
        return False
    s = np.linalg.svd(H / norms, compute_uv=False)
    return bool(s[-1] > DETERMINED * s[0])
