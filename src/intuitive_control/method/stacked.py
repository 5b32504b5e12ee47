"""MRAC's sampled step as one product on a stacked vector.

Without a reference input, a sample of the adaptive controller
(:class:`~intuitive_control.method.stabilize.MRAC`) advances the reference model
``xm_k = Phi xm_(k-1)``, forms the error ``e_k = x_k - xm_k`` and the adaptation direction
``G e_k`` (``G`` = ``B'P`` or ``sgn(L*) Bm'P``): all three are linear in ``[xm_(k-1); x_k]``,
so one matrix-vector product ::

    [e_k; G e_k; xm_k] = M [xm_(k-1); x_k],   M = [[-Phi, I], [-G Phi, G], [Phi, 0]]

replaces three NumPy calls and the copies between them (each call on a 4-vector costs about as
much as the arithmetic of the whole product). Over an interval ``h + d`` that jitters by
``|A d| <= JITTER_REACH`` the reference model's ``Phi e^{A d}`` is the polynomial of degree 8
in ``A d`` (:meth:`~intuitive_control.method.stabilize.MRAC._propagate_reference`), and so is
``M``: ``M(d) = sum_j d^j / j! M_j`` with ``M_j`` made from ``Phi A^j``, one product of the
coefficients with the stacked ``M_j``.

The vectors live in two rows of one array, laid out ``[e, G e, xm, x]``: a sample writes
``x_k`` after the previous sample's ``xm``, so that ``[xm_(k-1); x_k]`` is a contiguous slice
of one row, and the product's output goes to the other row; the rows then hold both ends of
the trapezoid of the adaptive law (``G e`` of one row with ``x`` of the other), whose sum
``G e_(k-1) x_(k-1)' + G e_k x_k'`` is one product of two views.
"""

from __future__ import annotations

import numpy as np

__all__ = ["StackedStep"]


class StackedStep:
    """The reference model, error and adaptation direction of one MRAC sample in one product.

    Parameters
    ----------
    GP : ndarray, shape (m, n)
        ``G``: the adaptation direction's rows (``B'P`` or ``sgn(L*) Bm'P``).
    A_powers : ndarray, shape (8 n, n)
        ``A, A^2, ..., A^8`` of the reference model stacked, for jittered intervals.
    reach : float
        The largest ``|A| |d|`` the polynomial crosses (beyond it :meth:`matrix` says
        ``None``).
    A_norm : float
        ``|A|`` (2-norm).
    """

    def __init__(self, GP, A_powers, reach: float, A_norm: float):
        m, n = GP.shape
        self.n, self.m, self.h = n, m, None
        self._GP, self._A_powers = GP, A_powers
        self._reach_Ad = reach / A_norm if A_norm > 0 else np.inf  # the largest |d|
        self._orders = A_powers.shape[0] // n
        self._Z = Z = np.zeros((2, 3 * n + m))
        self._e = (Z[0, :n], Z[1, :n])
        self._out = (Z[0, : 2 * n + m], Z[1, : 2 * n + m])
        self._in = (Z[0, n + m :], Z[1, n + m :])  # [xm, x] of a row
        self._x = (Z[0, 2 * n + m :], Z[1, 2 * n + m :])
        self._G_T = Z[:, n : n + m].T  # both rows' G e, as columns
        self._X_swapped = Z[::-1, 2 * n + m :]  # both rows' x, the other row's first
        self._row = 0  # the row the next sample's product writes

    def nominal(self, Phi: np.ndarray, h: float) -> None:
        """Make ``M`` for the nominal interval ``h`` over which the reference model is ``Phi``
        (and the ``M_j`` of intervals jittered about it).

        Parameters
        ----------
        Phi : ndarray, shape (n, n)
            ``e^{A h}``.
        h : float
            The nominal interval in seconds.
        """
        n, m, GP = self.n, self.m, self._GP
        P = self._A_powers
        terms = [Phi] + [Phi @ P[j * n : (j + 1) * n] for j in range(self._orders)]
        stack = np.zeros((self._orders + 1, 2 * n + m, 2 * n))
        for j, F in enumerate(terms):
            stack[j, :n, :n], stack[j, n : n + m, :n], stack[j, n + m :, :n] = -F, -GP @ F, F
        stack[0, :n, n:], stack[0, n : n + m, n:] = np.eye(n), GP
        self.h, self.M = h, stack[0].copy()
        self._stack = stack.reshape(self._orders + 1, -1)
        self._jittered = np.zeros_like(self.M)
        self._flat = self._jittered.reshape(-1)  # a view: the product writes the matrix

    def begin(self, xm: np.ndarray, x: np.ndarray, Ge: np.ndarray) -> None:
        """Start from the reference state ``xm``, the sample ``x`` and its ``G e``.

        Parameters
        ----------
        xm : ndarray, shape (n,)
            The reference model's state at the sample.
        x : ndarray, shape (n,)
            The sample.
        Ge : ndarray, shape (m,)
            ``G (x - xm)``.
        """
        n, m = self.n, self.m
        Z = self._Z
        Z[:] = 0.0
        Z[1, n : n + m], Z[1, n + m : 2 * n + m], Z[0, 2 * n + m :] = Ge, xm, x
        self._row = 0

    def matrix(self, dt: float) -> np.ndarray | None:
        """``M`` over the interval ``dt``, or ``None`` beyond the polynomial's reach.

        Parameters
        ----------
        dt : float
            Seconds since the last sample.
        """
        d = dt - self.h
        if abs(d) <= 1e-9 * self.h:  # the nominal interval, to rounding
            return self.M
        if not abs(d) <= self._reach_Ad:
            return None
        c, term = [1.0], 1.0
        for j in range(1, self._orders + 1):
            term *= d / j
            c.append(term)
        np.dot(c, self._stack, out=self._flat)
        return self._jittered

    def advance(self, M: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Take the sample ``x`` with the matrix ``M`` (:meth:`matrix`); return ``e`` (a view,
        valid until the sample after next).

        Parameters
        ----------
        M : ndarray
            The interval's matrix.
        x : ndarray, shape (n,)
            The sample.
        """
        a = self._row
        b = 1 - a
        self._x[b][:] = x
        M.dot(self._in[b], out=self._out[a])
        self._row = b
        return self._e[a]

    def put(self, xm: np.ndarray, e: np.ndarray, Ge: np.ndarray, x: np.ndarray) -> None:
        """Take a sample whose ``xm``, ``e`` and ``G e`` were made otherwise (an interval
        beyond the polynomial's reach).

        Parameters
        ----------
        xm, e : ndarray, shape (n,)
            The reference state and the error at the sample.
        Ge : ndarray, shape (m,)
            ``G e``.
        x : ndarray, shape (n,)
            The sample.
        """
        n, m = self.n, self.m
        a = self._row
        Z = self._Z
        Z[a, :n], Z[a, n : n + m], Z[a, n + m : 2 * n + m] = e, Ge, xm
        self._x[1 - a][:] = x
        self._row = 1 - a

    @property
    def xm(self) -> np.ndarray:
        """The reference model's state at the last sample (a copy)."""
        n, m = self.n, self.m
        return self._Z[1 - self._row, n + m : 2 * n + m].copy()

    def trapezoid(self, out: np.ndarray) -> np.ndarray:
        """``G e_(k-1) x_(k-1)' + G e_k x_k'`` of the last two samples, into ``out`` (m, n).

        Parameters
        ----------
        out : ndarray, shape (m, n)
            Where the sum goes.
        """
        return self._G_T.dot(self._X_swapped, out=out)
