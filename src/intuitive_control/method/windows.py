"""Data windows: integrals of ``x x'`` and ``u x'`` over windows, the rows of the regression.

Every window of length ``T`` gives one row of the learning regression (seed Eqs. 4.24-4.26):
``delta_xx`` (the change of ``x'Px`` in reduced coordinates), ``I_xx`` and ``I_xu``. A
:class:`~.recorder.WindowRecorder` integrates them from samples
(:mod:`~intuitive_control.method.quadrature`); noisy windows are learned from through test
functions (:meth:`WindowData.modulated`, :mod:`~intuitive_control.method.modulation`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .modulation import MODULATION_SPAN, hats
from .noise import NOISE_FLOOR, noise_to_signal

__all__ = ["WindowData", "reduced_coeffs", "sym_from_reduced"]


def _triu(n: int):
    return np.triu_indices(n)


def sym_from_reduced(pbar: np.ndarray, n: int) -> np.ndarray:
    """Symmetric ``P`` from ``Pbar = [p11, 2 p12, ..., p22, 2 p23, ..., pnn]`` (Eq. 4.22).

    Parameters
    ----------
    pbar : ndarray, shape (n(n+1)/2,)
        Reduced representation.
    n : int
        Size of ``P``.
    """
    iu = _triu(n)
    P = np.zeros((n, n))
    P[iu] = pbar
    off = ~np.eye(n, dtype=bool)
    P[off] *= 0.5
    return np.triu(P) + np.triu(P, 1).T


def reduced_coeffs(M: np.ndarray) -> np.ndarray:
    """Coefficients ``c`` with ``sum(P * M) = c . Pbar`` for symmetric ``P`` (batch of M).

    Parameters
    ----------
    M : ndarray, shape (..., n, n)
        Matrices (or a batch of them).
    """
    n = M.shape[-1]
    iu = _triu(n)
    S = 0.5 * (M + np.swapaxes(M, -1, -2))
    return S[..., iu[0], iu[1]]


@dataclass
class WindowData:
    """Data of ``l`` windows (seed Eqs. 4.24-4.26).

    Parameters
    ----------
    dxx : ndarray, shape (l, n(n+1)/2)
        ``xbar(t_j) - xbar(t_j-1)`` per window.
    Ixx : ndarray, shape (l, n, n)
        ``integral x x' dt`` per window.
    Iux : ndarray, shape (l, m, n)
        ``integral u x' dt`` per window.
    dx : ndarray, shape (l, n)
        ``x(t_j) - x(t_j-1)`` per window.
    Ix : ndarray, shape (l, n)
        ``integral x dt`` per window.
    Iu : ndarray, shape (l, m)
        ``integral u dt`` per window.
    noise : ndarray, shape (n, n)
        Measurement-noise covariance estimated from the samples
        (:meth:`~.recorder.WindowRecorder.noise_covariance`).
    window : float
        Nominal window length in seconds.
    moments : tuple of ndarray, optional
        First moments ``integral (t - t_j-1) f dt`` of ``x x'``, ``u x'``, ``x`` and ``u`` per
        window (shapes as ``Ixx``, ``Iux``, ``Ix``, ``Iu``), for :meth:`modulated`.
    t0, duration : ndarray, shape (l,), optional
        Start time and length of each window (of each test function's support when
        modulated).
    span : int
        ``0`` for the windows' own equations; else the number of windows per test function
        of :meth:`modulated` equations (one row each).
    """

    dxx: np.ndarray
    Ixx: np.ndarray
    Iux: np.ndarray
    dx: np.ndarray
    Ix: np.ndarray
    Iu: np.ndarray
    noise: np.ndarray
    window: float = 1.0
    moments: tuple | None = None
    t0: np.ndarray | None = None
    duration: np.ndarray | None = None
    span: int = 0
    _rows: WindowData | None = field(default=None, init=False, repr=False, compare=False)
    # validation's estimate from these windows (validate.full_estimate), made once
    _fresh: tuple | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def n_windows(self) -> int:
        """Number of windows ``l``."""
        return self.dxx.shape[0]

    @classmethod
    def concatenate(cls, parts) -> WindowData:
        """The windows of several batches as one (the noise estimate of the first).

        Parameters
        ----------
        parts : sequence of WindowData
            Batches of the same plant.
        """
        parts = list(parts)
        fields = ("dxx", "Ixx", "Iux", "dx", "Ix", "Iu")
        joined = {f: np.concatenate([getattr(p, f) for p in parts]) for f in fields}
        if all(p.moments is not None for p in parts):
            joined["moments"] = tuple(
                np.concatenate([p.moments[i] for p in parts]) for i in range(4)
            )
            joined["t0"] = np.concatenate([p.t0 for p in parts])
            joined["duration"] = np.concatenate([p.duration for p in parts])
        return cls(**joined, noise=parts[0].noise, window=parts[0].window)

    @property
    def noisy(self) -> bool:
        """The estimated measurement noise is at least :data:`~.noise.NOISE_FLOOR`."""
        return self.relative_noise >= NOISE_FLOOR

    def learning(self) -> WindowData:
        """The equations to learn from: these windows when clean, else :meth:`modulated`.

        Clean samples keep the windows' own rows, which are exact; noisy ones use test
        functions over :data:`~.modulation.MODULATION_SPAN` windows. Data already modulated (no
        moments) are returned as they are. The equations are made once per object (every
        learner of a decision asks for them).
        """
        if self.span or self.moments is None or not self.noisy:
            return self
        if self._rows is None:
            self._rows = self.modulated(MODULATION_SPAN)
        return self._rows

    def modulated(self, span: int) -> WindowData:
        """The equations of hat-shaped test functions over ``span`` windows, half overlapping.

        Multiplying ``d/dt f(x) = g(x, u)`` by a continuous test function ``phi`` that vanishes
        at both ends of its support and integrating by parts gives
        ``-integral phi' f(x) dt = integral phi g(x, u) dt``: the change of ``x'Px`` (or of
        ``x``) over a window, which rests on two end-point samples, becomes an average over
        every sample of the support. With ``phi`` linear in time inside each window (a hat
        rising over the first ``span/2`` windows and falling over the rest), ``phi'`` is
        constant per window, so each new row is a combination of the windows' integrals and
        their first moments; the equations stay exact and linear in the same unknowns, and
        white noise adds no bias to the left side (``integral phi' dt = 0``). Hats are laid
        only over runs of windows that follow each other without a gap. The result has no
        moments (it cannot be modulated again); its ``t0`` and ``duration`` are each hat's
        support.

        Parameters
        ----------
        span : int
            Windows per test function (even, >= 2).
        """
        if self.span or self.moments is None or span < 2 or span % 2:
            raise ValueError("modulated() needs the windows' moments and an even span >= 2")
        hat = hats(self.t0, self.duration, span)
        phi, slope, apply = hat.phi, hat.slope, hat.apply
        Mxx, Mux, Mx, Mu = self.moments
        return WindowData(
            -apply(slope, reduced_coeffs(self.Ixx)),
            apply(phi, self.Ixx) + apply(slope, Mxx),
            apply(phi, self.Iux) + apply(slope, Mux),
            -apply(slope, self.Ix),
            apply(phi, self.Ix) + apply(slope, Mx),
            apply(phi, self.Iu) + apply(slope, Mu),
            self.noise,
            0.5 * span * self.window,
            t0=hat.start,
            duration=hat.end - hat.start,
            span=span,
        )

    @property
    def relative_noise(self) -> float:
        """``sqrt(tr S / mean |y|^2)``: the estimated noise relative to the measured state."""
        trace_sum = float(np.einsum("lii->", self.Ixx))
        return noise_to_signal(self.noise, trace_sum, self.n_windows, self.window)
