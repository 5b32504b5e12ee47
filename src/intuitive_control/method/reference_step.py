"""The reference model over one sample interval, whatever its length.

MRAC's reference model ``xm' = A xm + Bm r`` (:class:`~.reference.ReferenceModel`, ``A`` its
``A_run``) is advanced at every sample over the interval since the last one. A real-time
loop's intervals jitter by microseconds and, after an overrun, span several periods; a matrix
exponential per interval would cost a hundred microseconds, and before, every missed sample
made two (there and back), which made the next sample late too. :class:`ReferenceStep` keeps
the discretization of the first interval (the nominal one) and crosses the others by series
and powers of it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .reference import ReferenceModel, zoh_discretize

__all__ = ["JITTER_REACH", "MAX_MISSED", "ReferenceStep"]

#: ``|A d|`` up to which the reference model crosses a sample interval ``d`` longer or shorter
#: than its nominal one by a polynomial of degree 8 in ``A d`` (its error below 5.4e-18).
JITTER_REACH = 0.05
_ORDERS = np.arange(1, 9)
_FACTORIALS = np.cumprod(_ORDERS).astype(float)

#: Missed samples in a row whose interval the reference model crosses by powers of its
#: nominal discretization (:meth:`ReferenceStep.advance`).
MAX_MISSED = 100


class ReferenceStep:
    """The reference model advanced over sample intervals that jitter or skip samples.

    Parameters
    ----------
    reference : ReferenceModel
        The reference model.
    with_input : bool
        A reference input ``r`` drives it (without one ``r = 0`` adds nothing).

    Attributes
    ----------
    on_discretized : callable or None
        ``on_discretized(Phi, h)``, called with each new nominal discretization.
    h : float or None
        The nominal interval: the first one, or the last that was discretized anew.
    A_powers : ndarray, shape (8 n, n)
        ``A, A^2, ..., A^8`` stacked.
    A_norm : float
        ``|A|`` (2-norm).
    """

    def __init__(self, reference: ReferenceModel, *, with_input: bool):
        self.reference, self._with_input = reference, with_input
        self.on_discretized: Callable | None = None
        self._A = reference.A_run
        self.A_norm = float(np.linalg.norm(self._A, 2))
        powers = [self._A]
        for _ in range(_ORDERS.size - 1):
            powers.append(powers[-1] @ self._A)
        self.A_powers = np.vstack(powers)
        self.h = None

    def advance(self, xm: np.ndarray, dt: float, r: np.ndarray) -> np.ndarray:
        """``xm`` advanced over ``dt`` with the input ``r`` held.

        With ``Phi, Gam`` of the nominal interval ``h``,
        ``xm(h + d) = Phi e^{A d} xm + Gam r + Phi integral_0^d e^{A s} ds Bm r``; both
        corrections are Taylor series applied to vectors: ``e^{A d} xm`` the polynomial of
        degree 8, with ``A, ..., A^8`` stacked in one product (for ``|A d| <= 0.05`` its first
        term left out is below 5.4e-18), the input's integral summed until a term falls below
        1e-17 of the sum. An interval within 0.05 / |A| of ``k h`` (``k`` = 2 to
        :data:`MAX_MISSED` + 1: missed samples) takes ``Phi^k`` and ``Gam_k``, made once per
        ``k`` by products; any other interval more than 0.05 / |A| from ``h`` is discretized
        anew (and is the nominal one from then on).

        Parameters
        ----------
        xm : ndarray, shape (n,)
            The reference state at the interval's start.
        dt : float
            The interval in seconds.
        r : ndarray, shape (m,)
            The reference input held over it.
        """
        ref = self.reference
        if self.h is None:
            self._discretize(dt)
        h = self.h
        delta, Phi, Gam = dt - h, self._Phi, self._Gam
        if abs(delta) > 1e-9 * h and self.A_norm * abs(delta) > JITTER_REACH:
            k = round(dt / h)
            if 2 <= k <= MAX_MISSED + 1 and self.A_norm * abs(dt - k * h) <= JITTER_REACH:
                delta, (Phi, Gam) = dt - k * h, _whole_intervals(self._powers, k)
            else:
                self._discretize(dt)
                delta, Phi, Gam = 0.0, self._Phi, self._Gam
        jitter = abs(delta) > 1e-9 * h  # else the intervals differ by rounding
        if jitter:  # |A d| <= JITTER_REACH: the polynomial is exact
            powers = self.A_powers.dot(xm).reshape(_ORDERS.size, -1)  # A^j xm, j = 1..8
            xm = xm + (np.power(delta, _ORDERS) / _FACTORIALS).dot(powers)
        xm = Phi.dot(xm)
        if ref.Bm is not None and self._with_input:  # r = 0 adds nothing
            xm = xm + Gam.dot(r)
            if jitter:
                xm = xm + Phi @ self._exp_integral(delta, ref.Bm @ r)
        return xm

    def _discretize(self, dt: float) -> None:
        ref = self.reference
        Bm = np.zeros((ref.n_states, 1)) if ref.Bm is None else ref.Bm
        self._Phi, self._Gam = zoh_discretize(self._A, Bm, dt)
        self.h = dt
        self._powers = {1: (self._Phi, self._Gam)}
        if self.on_discretized is not None:
            self.on_discretized(self._Phi, dt)

    def _exp_integral(self, d: float, v: np.ndarray) -> np.ndarray:
        """``integral_0^d e^{A s} ds v`` by its Taylor series."""
        term = d * v
        total = term.copy()
        k = 2
        while True:
            term = (d / k) * (self._A @ term)
            total += term
            k += 1
            if not np.abs(term).max() > 1e-17 * np.abs(total).max():
                return total


def _whole_intervals(powers: dict, k: int) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi^k, Gam_k)``, the reference model over ``k`` nominal intervals, from the cache
    ``powers`` (``powers[1]``: one interval): ``Gam_k = Gam + Phi Gam_(k-1)``."""
    if k not in powers:
        Phi, Gam = _whole_intervals(powers, k - 1)
        Phi_1, Gam_1 = powers[1]
        powers[k] = (Phi_1 @ Phi, Gam_1 + Phi_1 @ Gam)
    return powers[k]
