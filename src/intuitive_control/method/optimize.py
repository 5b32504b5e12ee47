"""Stage 2, Optimize: learn LQR solutions from measured data, without the model.

Both variants rest on one identity. For any gain ``K`` with cost matrix ``P`` solving
``(A - BK)'P + P(A - BK) = -(Q + K'RK)`` and *any* input ``u``, along the plant's trajectories ::

    d/dt (x'P x) = -x'(Q + K'RK)x + 2 (u + K x)' B'P x.

* **Off-policy iteration** (A and B unknown; Jiang & Jiang 2012, seed Eqs. 4.22-4.30). With
  ``K_next = R^-1 B'P`` the last term is ``2 (u + Kx)' R K_next x``, linear in the unknowns
  ``(P, K_next)``. One batch of data ``(delta_xx, I_xx, I_xu)`` collected under an exploring
  input serves every iteration.
* **Integral policy iteration** (B known; Vrabie et al. 2009, seed Eqs. 3.19-3.20). The only
  unknown is ``P``; ``K_next = R^-1 B'P`` uses the known B. The correction term
  ``2 (u + Kx)'B'P x`` vanishes for the on-policy input ``u = -Kx`` of the seed, and keeps the
  equation exact when the input is held between samples or exploration is added -- for *any*
  ``K``, so one batch of exploring data evaluates every policy of the iteration
  (:func:`known_b_iteration`), where the seed collects fresh on-policy data for each.

Integrals are computed by the controller from its own samples (see
:class:`intuitive_control.method.recorder.WindowRecorder`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import ConfigError
from .compressed import CompressedRows
from .regression import scaled_lstsq
from .scaling import equilibrated
from .windows import WindowData, reduced_coeffs, sym_from_reduced

__all__ = [
    "STALLED",
    "OptimizeSettings",
    "IterationResult",
    "known_b_iteration",
    "off_policy_evaluation",
    "off_policy_iteration",
    "policy_evaluation",
    "se_matrix",
]


@dataclass(frozen=True)
class OptimizeSettings:
    """Settings of the optimize stage.

    Parameters
    ----------
    window : float
        Length of one data window in seconds (the seed's ``T`` of Eq. 4.24).
    oversampling : float
        Data collection runs at least until there are ``oversampling`` times as many windows as
        unknowns of the unknown-B regression, ``n(n+1)/2 + mn`` (also when B is known: its
        one batch evaluates every policy of the iteration).
    min_windows : int or None
        Collect at least this many windows (the seed's ``N`` of Ch. 8); overrides
        ``oversampling`` when larger.
    max_condition : float
        While the column-scaled regression matrix has full rank and at most this condition
        number, the end of collection is tested at every window; otherwise only when the
        windows have grown by a quarter since the last test.
    max_windows : int
        Give up collecting after this many windows and use what there is (reported).
    se_limit : float
        With noisy samples (:attr:`~.windows.WindowData.noisy`) collection ends once the
        relative standard error of the applied gain's ``P`` is at most ``se_limit``, or at
        ``max_windows``.
    se_tol : float
        Collection ends once the residual standard error of the applied gain's ``P`` (the
        first policy evaluation) is at most ``se_tol ||P||_F`` in the Frobenius norm, or at
        ``max_windows``.
    tol : float
        An iteration ends when ``||P_k - P_k-1||_F <= tol * ||P_k||_F``.
    max_iterations : int
        Upper bound on iterations per phase.
    hold : int
        Samples over which the learning input is held (1, 2 or 4); see
        :class:`~intuitive_control.method.recorder.WindowRecorder`.
    """

    window: float = 0.01
    oversampling: float = 2.0
    min_windows: int | None = None
    max_condition: float = 1e4
    max_windows: int = 5000
    se_tol: float = 1e-7
    se_limit: float = 3e-4
    tol: float = 1e-8
    max_iterations: int = 50
    hold: int = 2

    def __post_init__(self):
        if not self.window > 0:
            raise ConfigError("the data window must be > 0 s")
        if not self.oversampling >= 1:
            raise ConfigError("oversampling must be >= 1")
        if self.min_windows is not None and self.min_windows < 1:
            raise ConfigError("min_windows must be >= 1")
        if not self.max_condition > 1:
            raise ConfigError("max_condition must be > 1")
        if self.max_windows < 1:
            raise ConfigError("max_windows must be >= 1")
        if not self.se_tol > 0:
            raise ConfigError("se_tol must be > 0")
        if not self.se_limit > 0:
            raise ConfigError("se_limit must be > 0")
        if not 0 < self.tol < 1:
            raise ConfigError("the convergence tolerance must lie in (0, 1)")
        if self.max_iterations < 1:
            raise ConfigError("max_iterations must be >= 1")
        if self.hold not in (1, 2, 4):
            raise ConfigError("the learning input hold must be 1, 2 or 4 samples")


@dataclass
class IterationResult:
    """Outcome of one phase's iteration.

    Attributes
    ----------
    P, K : ndarray
        Final cost matrix and the gain derived from it (``R^-1 B'P``).
    P_history, K_history : list of ndarray
        ``P_k`` and ``K_k`` for every iteration (``K_history[0]`` is the starting gain).
    converged : bool
        Whether ``||P_k - P_k-1||_F <= tol ||P_k||_F`` was reached.
    condition : float
        Condition number of the column-scaled regression at the first iteration.
    P_se, K_se : ndarray or None
        Standard errors of the entries of the final ``P`` and ``K`` from the last regression
        (the batch sandwich of :func:`~.regression.scaled_lstsq`; ``K = R^-1 B'P``
        propagates those of ``P`` when B is known).
    covariance : ndarray or None
        Covariance of the last regression's unknowns: ``[Pbar, K_next]`` (``K_next`` row by
        row) for off-policy iteration, ``Pbar`` with the known B
        (:func:`~.regression.scaled_lstsq`).
    modulated : bool
        Whether the iteration learned from test-function equations
        (:meth:`~.windows.WindowData.learning`: the samples were noisy).
    model_based : bool
        Whether ``P`` and ``K`` are the LQR of the integral least-squares model of the windows
        (:func:`~.certainty.model_iteration`) rather than the iteration's.
    """

    P: np.ndarray
    K: np.ndarray
    P_history: list = field(default_factory=list)
    K_history: list = field(default_factory=list)
    converged: bool = False
    condition: float = np.nan
    P_se: np.ndarray | None = None
    K_se: np.ndarray | None = None
    covariance: np.ndarray | None = None
    modulated: bool = False
    model_based: bool = False

    @property
    def iterations(self) -> int:
        """Number of policy evaluations."""
        return len(self.P_history)


def _se(cov: np.ndarray) -> np.ndarray:
    """Standard errors from a covariance matrix (rounding can leave tiny negative variances)."""
    return np.sqrt(np.maximum(np.diag(cov), 0.0))


def se_matrix(se_pbar: np.ndarray, n: int) -> np.ndarray:
    """Standard errors of the entries of ``P`` from those of ``Pbar`` (symmetric matrix).

    Parameters
    ----------
    se_pbar : ndarray, shape (n(n+1)/2,)
        Standard errors of ``Pbar = [p11, 2 p12, ..., pnn]``.
    n : int
        Size of ``P``.
    """
    iu = np.triu_indices(n)
    S = np.zeros((n, n))
    S[iu] = np.where(iu[0] == iu[1], 1.0, 0.5) * se_pbar
    return S + np.triu(S, 1).T


def _frobenius_se(se_pbar: np.ndarray, n: int) -> float:
    """Standard error of ``||P||_F`` terms from standard errors of ``Pbar`` entries."""
    iu = np.triu_indices(n)
    w = np.where(iu[0] == iu[1], 1.0, 0.5)  # Pbar off-diagonals are 2 p_ij, counted twice
    return float(np.sqrt(np.sum(w * se_pbar**2)))


def off_policy_iteration(
    data: WindowData,
    Q: np.ndarray,
    R: np.ndarray,
    K0: np.ndarray,
    *,
    tol: float = 1e-8,
    max_iterations: int = 50,
    shift: float = 0.0,
) -> IterationResult:
    """Off-policy iteration for unknown A and B (Jiang & Jiang 2012; seed Eq. 4.27-4.30).

    Parameters
    ----------
    data : WindowData
        Windows collected under an exploring input.
    Q, R : ndarray
        LQR weights of the phase.
    K0 : ndarray, shape (m, n)
        Stabilizing gain that starts the iteration.
    tol : float
        Relative tolerance on ``||P_k - P_k-1||_F``.
    max_iterations : int
        Upper bound on iterations.
    shift : float
        Learn the LQR of ``(A + shift I, B)`` (see below).

    Notes
    -----
    For each ``k`` it solves, in the least-squares sense over all windows, ::

        (dxx + 2 shift <., I_xx>) Pbar_k - 2 [R (I_ux + K_k I_xx)] : K_k+1
            = -<Q + K_k'R K_k, I_xx>

    for ``Pbar_k`` and ``K_k+1`` and stops on ``||P_k - P_k-1||_F <= tol ||P_k||_F``.

    ``shift`` learns the LQR of ``(A + shift I, B)`` from data of ``(A, B)``: the Lyapunov
    equation of the shifted closed loop adds ``2 shift x'Px`` to ``d/dt x'Px`` along the true
    trajectories (the worst-case design of seed Eq. 5.23).

    Noisy samples are learned from their test-function equations
    (:meth:`~.windows.WindowData.learning`).
    """
    rows = data.learning()
    dxx = rows.dxx + 2.0 * shift * reduced_coeffs(rows.Ixx) if shift else rows.dxx

    def step(K):
        return _off_policy_step(rows, dxx, Q, R, K)

    if CompressedRows.worthwhile(rows):  # many windows: steps on their triangular factor
        pseudo = CompressedRows(rows)
        dxx_p = pseudo.dxx + 2.0 * shift * reduced_coeffs(pseudo.Ixx) if shift else pseudo.dxx

        def compressed(K):
            return _off_policy_step(pseudo, dxx_p, Q, R, K, rows=pseudo.rows)

        result = _iterate(compressed, K0, tol, max_iterations, step)
    else:
        result = _iterate(step, K0, tol, max_iterations)
    result.modulated = rows is not data
    return result


#: Steps without a new smallest change of ``P`` (in the newest ``P``'s scale: far off, Newton
#: halves ``P`` and its change alike) that end an iteration, unconverged: the data's precision
#: stops the change above ``tol``, and the further steps only move ``P`` within it (the
#: backstop of the predicted stop in :func:`_iterate`).
STALLED = 5


def _iterate(step, K0, tol: float, max_iterations: int, last=None) -> IterationResult:
    """Policy iteration ``K_k -> (P_k, K_k+1, condition, (se_P, se_K, covariance))`` until
    ``P_k`` settles or stalls (:data:`STALLED`); ``last`` redoes the last step with errors.

    Newton's changes shrink as ``c_k+1 ~ c_k^3 / c_k-1^2``; when that prediction is below
    ``tol`` and the next change is not, that change is the data's precision and the
    iteration ends there, at the same step on every kernel (docs/method.md, "Decisions and
    rounding")."""
    K = np.array(K0, dtype=float)
    n = K.shape[1]
    result = IterationResult(P=np.full((n, n), np.nan), K=K.copy(), K_history=[K.copy()])
    P_prev, smallest, since = None, np.full((n, n), np.inf), 0
    previous, predicted = np.inf, np.inf
    for k in range(max_iterations):
        K_in = K
        P, K, cond, errors = step(K)
        if k == 0:
            result.condition = cond
        result.P_history.append(P)
        result.K_history.append(K.copy())
        result.P, result.K = P, K
        if errors is not None:
            result.P_se, result.K_se, result.covariance = errors
        if P_prev is not None:  # the change with P at a unit diagonal: the same in any units
            change = float(np.linalg.norm(equilibrated(P - P_prev, P)))
            bound = tol * float(np.linalg.norm(equilibrated(P, P)))
            if change <= bound:
                result.converged = True
                break
            if predicted <= bound:
                break  # Newton predicted a change below tol: this one is the data's precision
            if change < previous < np.inf:  # only a shrinking change predicts the next
                predicted = change**3 / previous**2
            previous = change
            new = change < np.linalg.norm(equilibrated(smallest, P))
            smallest, since = (P - P_prev, 0) if new else (smallest, since + 1)
            if since >= STALLED:  # at the data's precision: more steps only move P by rounding
                break
        P_prev = P
    if last is not None and result.P_history:
        P, K, _, (result.P_se, result.K_se, result.covariance) = last(K_in)
        result.P_history[-1], result.K_history[-1] = P, K.copy()
        result.P, result.K = P, K
    return result


def known_b_iteration(
    data: WindowData,
    Q: np.ndarray,
    R: np.ndarray,
    K0: np.ndarray,
    B: np.ndarray,
    *,
    tol: float = 1e-8,
    max_iterations: int = 50,
    shift: float = 0.0,
) -> IterationResult:
    """Policy iteration with the known ``B`` on one batch of windows (seed Eqs. 3.19-3.20).

    Parameters
    ----------
    data : WindowData
        Windows collected under any input (a stabilizing gain plus exploration).
    Q, R : ndarray
        LQR weights of the phase.
    K0 : ndarray, shape (m, n)
        Stabilizing gain that starts the iteration.
    B : ndarray, shape (n, m)
        The known input matrix.
    tol : float
        Relative tolerance on ``||P_k - P_k-1||_F``.
    max_iterations : int
        Upper bound on iterations.
    shift : float
        Learn the LQR of ``(A + shift I, B)``.

    Notes
    -----
    Each step is :func:`policy_evaluation` of ``K_k`` on the same data, then
    ``K_k+1 = R^-1 B'P_k``; it stops on ``||P_k - P_k-1||_F <= tol ||P_k||_F``.
    """

    G = np.linalg.solve(R, B.T)  # K = G P
    rows = data.learning()

    def step(K):
        sol, cond, cov = _known_b_regression(rows, Q, R, K, B, shift)
        P, se = sym_from_reduced(sol, B.shape[0]), se_matrix(_se(cov), B.shape[0])
        # independent entries: var(K_ij) = sum_k G_ik^2 var(P_kj)
        return P, G @ P, cond, (se, np.sqrt((G**2) @ se**2), cov)

    if CompressedRows.worthwhile(rows):  # many windows: steps on their triangular factor
        pseudo = CompressedRows(rows)

        def compressed(K):
            sol, cond, _ = _known_b_regression(pseudo, Q, R, K, B, shift, rows=pseudo.rows)
            P = sym_from_reduced(sol, B.shape[0])
            return P, G @ P, cond, None

        result = _iterate(compressed, K0, tol, max_iterations, step)
    else:
        result = _iterate(step, K0, tol, max_iterations)
    result.modulated = rows is not data
    return result


def _off_policy_step(data: WindowData, dxx: np.ndarray, Q, R, K, rows: int | None = None):
    """One off-policy evaluation of ``K``: ``(P, K_next, condition, (se_P, se_K, covariance))``
    (errors ``None`` for compressed rows, ``rows`` of :func:`~.regression.scaled_lstsq`)."""
    n = data.Ixx.shape[-1]
    m = data.Iux.shape[1]
    Qk = Q + K.T @ R @ K
    C = np.einsum("ab,lbj->laj", R, data.Iux + np.einsum("bi,lij->lbj", K, data.Ixx))
    Theta = np.hstack([dxx, -2.0 * C.reshape(data.n_windows, m * n)])
    Xi = -np.einsum("ij,lij->l", Qk, data.Ixx)
    sol, cond, cov = scaled_lstsq(Theta, Xi, windows=not data.span, rows=rows)
    nr, se = n * (n + 1) // 2, None if cov is None else _se(cov)
    errors = None if se is None else (se_matrix(se[:nr], n), se[nr:].reshape(m, n), cov)
    return sym_from_reduced(sol[:nr], n), sol[nr:].reshape(m, n), cond, errors


def off_policy_evaluation(
    data: WindowData,
    Q: np.ndarray,
    R: np.ndarray,
    K: np.ndarray,
    *,
    shift: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Cost matrix ``P`` of the gain ``K`` from data of any input when B is unknown.

    The first step of :func:`off_policy_iteration`, with the standard error of ``P``.

    Parameters
    ----------
    data : WindowData
        Windows collected under any input (the gain ``K`` need not have been applied).
    Q, R : ndarray
        LQR weights.
    K : ndarray, shape (m, n)
        Gain to evaluate.
    shift : float
        Evaluate on ``(A + shift I, B)``.

    Returns
    -------
    tuple
        ``(P, K_next, condition, se)``: the cost matrix, ``R^-1 B'P``, the condition number of
        the column-scaled regression, and the standard errors of the entries of ``P`` (a
        symmetric matrix, see :func:`se_matrix`).
    """
    data = data.learning()
    dxx = data.dxx + 2.0 * shift * reduced_coeffs(data.Ixx) if shift else data.dxx
    P, K_next, cond, (se, _, _) = _off_policy_step(data, dxx, Q, R, np.asarray(K, dtype=float))
    return P, K_next, cond, se


def policy_evaluation(
    data: WindowData,
    Q: np.ndarray,
    R: np.ndarray,
    K: np.ndarray,
    B: np.ndarray,
    *,
    shift: float = 0.0,
    entrywise: bool = False,
) -> tuple[np.ndarray, float, float]:
    """Cost matrix ``P`` of the gain ``K`` from data when B is known (seed Eq. 3.19).

    Parameters
    ----------
    data : WindowData
        Windows collected under the gain ``K`` (plus exploration, if any).
    Q, R : ndarray
        LQR weights.
    K : ndarray, shape (m, n)
        Gain to evaluate.
    B : ndarray, shape (n, m)
        The known input matrix.
    shift : float
        Evaluate on ``(A + shift I, B)``.
    entrywise : bool
        Return the standard errors of the entries of ``P`` (a matrix) instead of the one
        figure in the Frobenius norm.

    Notes
    -----
    Solves ``(dxx - 2 c(B)) Pbar = -<Q + K'RK, I_xx>`` where ``c(B)`` carries the correction
    ``2 (u + K x)'B'P x`` (zero for on-policy data). Returns ``(P, condition, se)`` where
    ``se`` estimates the standard error of ``P`` in the Frobenius norm from the residual.
    ``shift`` evaluates ``K`` on ``(A + shift I, B)`` as in :func:`off_policy_iteration`.
    """
    sol, cond, cov = _known_b_regression(data.learning(), Q, R, K, B, shift)
    n, se = B.shape[0], _se(cov)
    if entrywise:
        return sym_from_reduced(sol, n), cond, se_matrix(se, n)
    return sym_from_reduced(sol, n), cond, _frobenius_se(se, n)


def _known_b_regression(data: WindowData, Q, R, K, B, shift: float, rows: int | None = None):
    """``(Pbar, condition, covariance of Pbar)`` of :func:`policy_evaluation`; ``rows``: see
    :func:`~.regression.scaled_lstsq`."""
    Qk = Q + K.T @ R @ K
    # M = int x (B (u + K x))' = (I_xu + I_xx K') B'
    M = (np.swapaxes(data.Iux, 1, 2) + data.Ixx @ K.T) @ B.T
    Theta = data.dxx + 2.0 * shift * reduced_coeffs(data.Ixx) - 2.0 * reduced_coeffs(M)
    Xi = -np.einsum("ij,lij->l", Qk, data.Ixx)
    return scaled_lstsq(Theta, Xi, windows=not data.span, rows=rows)
