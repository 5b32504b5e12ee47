"""MRAC's sampled step as one product on a stacked vector.

Without a reference input, a sample of the adaptive controller
(:class:`~intuitive_control.method.stabilize.MRAC`) advances the reference model
``xm_k = Phi xm_(k-1)``, forms the error ``e_k = x_k - xm_k`` and the two ends of the
adaptive law's trapezoid, ``s G e_(k-1)`` and ``s G e_k`` (``G`` = ``B'P`` or
``sgn(L*) Bm'P``, ``s`` the step's scale): all of them are linear in
``w_k = [xm_(k-1); x_(k-1); x_k]``, so one matrix-vector product ::

    [s G e_(k-1); s G e_k; e_k; xm_k; x_k] = M w_k,

    M = [[-s G,         s G, 0  ],
         [-s G Phi,     0,   s G],
         [-Phi,         0,   I  ],
         [ Phi,         0,   0  ],
         [ 0,           0,   I  ]]

replaces the NumPy calls of the reference model, the error, both ends and the scaling (each
call on a 4-vector costs about as much as the arithmetic of the whole product), and the sum
of the trapezoid ``s (G e_(k-1) x_(k-1)' + G e_k x_k')`` is one product of two contiguous
slices, ``[s G e_(k-1); s G e_k]'`` times ``[x_(k-1); x_k]``. The product's last rows copy
``xm_k`` and ``x_k`` in front of the slot the next sample writes: two buffers alternate, each
the output of one sample and, with the next ``x`` written after it, the input of the next.
``s`` changes only where the normalizer acts or the interval changes: its rows are rescaled
then.

Over an interval ``h + d`` that jitters by ``|A d| <= JITTER_REACH`` the reference model's
``Phi e^{A d}`` is the polynomial of degree 8 in ``A d``
(:meth:`~intuitive_control.method.reference_step.ReferenceStep.advance`), and so is ``M``:
``M(d) = sum_j d^j / j! M_j`` with ``M_j`` made from ``Phi A^j``, one product of the
coefficients with the stacked ``M_j``, up to the first term below :data:`TAIL` (a few
microseconds of jitter need three or four).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TAIL", "StackedStep"]

#: The jittered interval's polynomial stops at the first term ``|A d|^j / j!`` below this
#: (the full degree 8 at ``|A d| = JITTER_REACH`` leaves out 5.4e-18).
TAIL = 5.4e-18


class StackedStep:
    """The reference model, error and adaptive step of one MRAC sample in one product.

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
        self._reach_d = reach / A_norm if A_norm > 0 else np.inf  # the largest |d|
        self._A_norm = A_norm
        self._orders = A_powers.shape[0] // n
        width = 2 * m + 4 * n  # [s G e_prev, s G e, e, xm, x, the next x]
        self._buffers = (np.zeros(width), np.zeros(width))
        self._out = tuple(b[: 2 * m + 3 * n] for b in self._buffers)
        self._in = tuple(b[2 * m + n :] for b in self._buffers)  # [xm, x_prev, x]
        self._next_x = tuple(b[2 * m + 3 * n :] for b in self._buffers)
        self._ends = tuple(b[: 2 * m].reshape(2, m).T for b in self._buffers)  # m x 2
        self._xs = tuple(b[2 * m + 2 * n :].reshape(2, n) for b in self._buffers)
        self._e = tuple(b[2 * m : 2 * m + n] for b in self._buffers)
        self._xm = tuple(b[2 * m + n : 2 * m + 2 * n] for b in self._buffers)
        self._last = 0  # the buffer the last sample wrote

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
        n, m, G = self.n, self.m, self._GP
        P = self._A_powers
        terms = [Phi] + [Phi @ P[j * n : (j + 1) * n] for j in range(self._orders)]
        stack = np.zeros((self._orders + 1, 2 * m + 3 * n, 3 * n))
        for j, F in enumerate(terms):
            stack[j, m : 2 * m, :n] = -G @ F
            stack[j, 2 * m : 2 * m + n, :n], stack[j, 2 * m + n : 2 * m + 2 * n, :n] = -F, F
        eye = np.eye(n)
        stack[0, :m, :n], stack[0, :m, n : 2 * n], stack[0, m : 2 * m, 2 * n :] = -G, G, G
        stack[0, 2 * m : 2 * m + n, 2 * n :] = stack[0, 2 * m + 2 * n :, 2 * n :] = eye
        self.h, self._M = h, stack[0].copy()
        self._s = 1.0  # the scale of the nominal matrix's rows
        self._scaled = self._M[: 2 * m].reshape(-1)  # a view: rescaled where s changes
        self._nominal_scaled = self._scaled.copy()
        # row 2 j: the rows that s scales of M_j, row 2 j + 1 the others, each in its place in
        # M's flat layout: a jittered M is one product of [s c_0, c_0, s c_1, c_1, ...]
        width = stack[0].size
        self._terms = np.zeros((2 * len(terms), width))
        self._terms[0::2, : 2 * m * 3 * n] = stack[:, : 2 * m].reshape(len(terms), -1)
        self._terms[1::2, 2 * m * 3 * n :] = stack[:, 2 * m :].reshape(len(terms), -1)
        self._M_jittered = np.zeros_like(self._M)
        self._flat = self._M_jittered.reshape(-1)  # a view: the product writes the matrix

    def begin(self, xm: np.ndarray, x: np.ndarray) -> None:
        """Start from the reference state ``xm`` at the sample ``x``.

        Parameters
        ----------
        xm : ndarray, shape (n,)
            The reference model's state at the sample.
        x : ndarray, shape (n,)
            The sample.
        """
        n = self.n
        self._last = 0
        self._in[0][:n], self._in[0][n : 2 * n] = xm, x

    def matrix(self, dt: float, s: float) -> np.ndarray | None:
        """``M`` over the interval ``dt`` with the scale ``s``, or ``None`` beyond the
        polynomial's reach.

        Parameters
        ----------
        dt : float
            Seconds since the last sample.
        s : float
            The adaptive step's scale.
        """
        d = dt - self.h
        if abs(d) <= 1e-9 * self.h:  # the nominal interval, to rounding
            if s != self._s:
                np.multiply(self._nominal_scaled, s, out=self._scaled)
                self._s = s
            return self._M
        if not abs(d) <= self._reach_d:
            return None
        coefficients, term, bound, ad = [s, 1.0], 1.0, 1.0, self._A_norm * abs(d)
        for j in range(1, self._orders + 1):  # up to the first term below TAIL of the sum
            bound *= ad / j  # |A d|^j / j!
            if bound < TAIL:
                break
            term *= d / j
            coefficients += (s * term, term)
        np.array(coefficients).dot(self._terms[: len(coefficients)], out=self._flat)
        return self._M_jittered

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
        a = self._last
        b = 1 - a
        self._next_x[a][:] = x
        M.dot(self._in[a], out=self._out[b])
        self._last = b
        return self._e[b]

    def put(self, xm: np.ndarray, e: np.ndarray, s: float, x: np.ndarray) -> None:
        """Take a sample whose ``xm`` and ``e`` were made otherwise (an interval beyond the
        polynomial's reach), with the scale ``s``.

        Parameters
        ----------
        xm, e : ndarray, shape (n,)
            The reference state and the error at the sample.
        s : float
            The adaptive step's scale.
        x : ndarray, shape (n,)
            The sample.
        """
        n, m = self.n, self.m
        a = self._last
        b = 1 - a
        xm_prev, x_prev = self._in[a][:n], self._in[a][n : 2 * n]
        out = self._out[b]
        out[:m], out[m : 2 * m] = s * self._GP.dot(x_prev - xm_prev), s * self._GP.dot(e)
        out[2 * m : 2 * m + n], out[2 * m + n : 2 * m + 2 * n], out[2 * m + 2 * n :] = e, xm, x
        self._next_x[a][:] = x
        self._last = b

    @property
    def xm(self) -> np.ndarray:
        """The reference model's state at the last sample (a copy)."""
        return self._xm[self._last].copy()

    def trapezoid(self, out: np.ndarray) -> np.ndarray:
        """``s (G e_(k-1) x_(k-1)' + G e_k x_k')`` of the last sample, into ``out`` (m, n).

        Parameters
        ----------
        out : ndarray, shape (m, n)
            Where the sum goes.
        """
        a = self._last
        return self._ends[a].dot(self._xs[1 - a], out=out)
