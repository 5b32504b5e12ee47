"""The transient a gain would start: the peak of ``|x|`` a model predicts from the state now."""

from __future__ import annotations

import math

import numpy as np

from .design import lqr_gain
from .reference import zoh_discretize
from .settings import WeightPair
from .ties import preferred

__all__ = ["GENTLE_STEPS", "gentle_gains", "gentler_gain", "predicted_peak"]

#: Slowest time constants the prediction covers.
HORIZON = 5.0
#: Largest number of steps of the prediction.
MAX_STEPS = 20000


def predicted_peak(A: np.ndarray, B: np.ndarray, K: np.ndarray, x: np.ndarray, period: float):
    """Largest ``|x_k|`` of the sampled loop ``x_k+1 = (Phi - Gam K) x_k`` from ``x_0 = x``,
    the input ``-K x_k`` held over ``period`` (infinite for a loop that does not decay).

    Parameters
    ----------
    A, B : ndarray
        The model.
    K : ndarray, shape (m, n)
        The gain.
    x : ndarray, shape (n,)
        The state it starts from.
    period : float
        Seconds each input is held.
    """
    Phi, Gam = zoh_discretize(A, B, period)
    M = Phi - Gam @ K
    radius = float(np.abs(np.linalg.eigvals(M)).max()) if np.all(np.isfinite(M)) else math.inf
    if not radius < 1.0:
        return math.inf
    steps = math.ceil(HORIZON / max(-math.log(radius), 1e-300))  # slowest time constants
    stride = max(1, math.ceil(steps / MAX_STEPS))
    M = np.linalg.matrix_power(M, stride)
    z = np.array(x, dtype=float).ravel()
    # the largest z'z, then its root: np.linalg.norm's figure (the root of z.dot(z)), bit for
    # bit, as the root is monotonic and correctly rounded
    top = float(z.dot(z))
    for _ in range(min(steps // stride + 1, MAX_STEPS)):
        z = M @ z
        top = max(top, float(z.dot(z)))
    return math.sqrt(top)


#: Weights of the Euclidean norm tried by :func:`gentle_gains`, from ``1e-4`` of the cost's
#: weight on the state now to its mean diagonal weight.
GENTLE_STEPS = 9


def gentle_gains(A, B, Q, R, x, shift: float = 0.0) -> list:
    """LQR gains of the model ``(A, B)`` for ``(c I, R)``: the Euclidean norm of ``|x|`` that
    the supervisor's envelope measures, with ``c`` log-spaced from ``1e-4 x'Qx / x'x`` (the
    cost's weight on the state now) to ``tr(Q) / n``, gentlest first; the ones the Riccati
    solver refuses are left out.

    Parameters
    ----------
    A, B : ndarray
        The model.
    Q, R : ndarray
        The weights of the cost.
    x : ndarray
        The state now.
    shift : float
        LQR of ``A + shift I`` (Lipschitz worst case).
    """
    n = A.shape[0]
    low = 1e-4 * float(x @ Q @ x) / float(x @ x)
    high = max(float(np.trace(Q)) / n, low)
    gains = []
    for c in np.geomspace(low, high, GENTLE_STEPS):
        try:
            K = lqr_gain(A, B, WeightPair(c * np.eye(n), R), shift)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if np.all(np.isfinite(K)):
            gains.append(K)
    return gains


def gentler_gain(A, B, K, Q, R, x, limit: float, period: float, shift: float = 0.0):
    """A gain to hand on at ``x`` instead of ``K``, where the model ``(A, B)`` predicts that
    ``K`` carries ``|x|`` beyond ``limit``: of ``K`` and :func:`gentle_gains`, the first
    whose predicted peak (:func:`predicted_peak`) is within :data:`~.ties.TIE_FACTOR` of the
    smallest; ``None`` when that is ``K``, and when the model predicts ``K``'s loop not to
    decay at all (an infinite peak), which contradicts the certificate that proved it.

    Parameters
    ----------
    A, B : ndarray
        The model.
    K : ndarray, shape (m, n)
        The gain that would be handed on.
    Q, R : ndarray
        The weights of the cost.
    x : ndarray
        The state now.
    limit : float
        The largest ``|x|`` allowed (the supervisor's envelope).
    period : float
        Seconds each input is held.
    shift : float
        The loop runs on ``A + shift I`` (Lipschitz worst case).

    Returns
    -------
    gain : ndarray or None
        The gentler gain, or ``None``.
    peak, gentle : float
        The predicted peaks of ``K`` and of the gentler gain (``peak`` twice without one).
    """
    A_run = A + shift * np.eye(A.shape[0])
    peak = predicted_peak(A_run, B, K, x, period)
    if peak <= limit or math.isinf(peak):
        # an infinite peak says the certified loop does not decay: the model contradicts the
        # certificate (on the rig's filtered rate it did), so it does not choose the gain
        return None, peak, peak
    gains = gentle_gains(A, B, Q, R, x, shift)
    peaks = [peak, *(predicted_peak(A_run, B, G, x, period) for G in gains)]
    best = preferred(peaks)
    return (None if best == 0 else gains[best - 1]), peak, peaks[best]
