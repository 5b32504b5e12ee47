"""The exact reference: reachable sets of a linear plant from support functions (NumPy/SciPy)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..checks import ConfigError
from .directions import sobol
from .distance import SignedDistance
from .sets import Ball, Box
from .settings import ReachSettings, check_against_plant, check_plant
from .support import SupportFunction, default_panels

__all__ = ["ExactReach"]


class ExactReach:
    """Exact reachable sets of ``xdot = A x + B u`` from support functions.

    ``X(t) = e^{At} X0 (+) int_0^t e^{As} B U ds`` has the support function of
    :class:`~intuitive_control.reach.support.SupportFunction` (quadratic panels, error about
    ``(|A| T / panels)^3 / 400`` relative); the tube is the union of ``X(s)`` over the panel
    ends ``s``. Signed distances ``sd(x) = max_{|l| = 1} (l' x - h(l))`` (exact for a convex
    set, negative inside) come from :class:`~intuitive_control.reach.distance.SignedDistance`.

    Parameters
    ----------
    A, B : array_like
        Plant matrices, shapes (n, n) and (n, m).
    u_lo, u_hi : sequence of float
        Input box.
    initial_set : Ball or Box
        Initial set.
    horizon : float
        Final time ``T``.
    panels : int, optional
        Number of panels (slices of the tube); default ``max(32, 16 |A| T)``, at most 1024.
    seed : int, optional
        Seed of the direction sets (default 0).
    """

    @classmethod
    def from_settings(cls, A, B, settings: ReachSettings) -> ExactReach:
        """The exact reach set of ``(A, B)`` for the input box, initial set, horizon and seed
        of ``settings``.

        Parameters
        ----------
        A, B : array_like
            Plant matrices.
        settings : ReachSettings
            Where the input box, initial set, horizon and seed come from.
        """
        return cls(
            A,
            B,
            u_lo=settings.u_lo,
            u_hi=settings.u_hi,
            initial_set=settings.initial_set,
            horizon=settings.horizon,
            seed=settings.seed,
        )

    def __init__(
        self,
        A,
        B,
        *,
        u_lo: Sequence[float],
        u_hi: Sequence[float],
        initial_set: Ball | Box,
        horizon: float,
        panels: int | None = None,
        seed: int = 0,
    ):
        A, B = check_plant(A, B)
        n, m = B.shape
        settings = ReachSettings(
            horizon=horizon, u_lo=u_lo, u_hi=u_hi, initial_set=initial_set, seed=seed
        )
        self.initial_set = check_against_plant(settings, n, m)
        T = settings.horizon
        if panels is None:
            panels = default_panels(A, T)
        if int(panels) < 1:
            raise ConfigError("panels must be a positive integer")
        self.A, self.B = A, B
        self.n, self.m = n, m
        self.horizon = T
        self.u_lo = np.array(settings.u_lo)
        self.u_hi = np.array(settings.u_hi)
        self._sf = SupportFunction(A, B, self.u_lo, self.u_hi, self.initial_set, T, int(panels))
        self.panels = self._sf.panels
        self.slice_times = self._sf.slice_times
        self._seed = settings.seed
        self._distance = SignedDistance(self._sf, self._seed)

    def _slice_index(self, t: float | None) -> int | None:
        if t is None:
            return self.panels
        t = float(t)
        if not (0 <= t <= self.horizon * (1 + 1e-12)):
            raise ConfigError(f"time must be in [0, horizon={self.horizon}], got {t}")
        k = int(round(t / self.horizon * self.panels))
        if abs(self.slice_times[k] - t) <= 1e-12 * max(1.0, self.horizon):
            return k
        return None

    def _at_time(self, t: float) -> ExactReach:
        return ExactReach(
            self.A,
            self.B,
            u_lo=self.u_lo,
            u_hi=self.u_hi,
            initial_set=self.initial_set,
            horizon=t,
            panels=self.panels,
            seed=self._seed,
        )

    def support(self, directions, *, time: float | None = None, points: bool = False):
        """Support function of ``X(time)`` (default: the horizon).

        Parameters
        ----------
        directions : array_like, shape (D, n) or (n,)
            Directions (need not be unit vectors; the support function is homogeneous).
        time : float, optional
            Time in ``[0, horizon]``.
        points : bool, optional
            Also return the support points (maximizers of ``l' x`` over ``X(time)``).

        Returns
        -------
        h : ndarray, shape (D,)
            Support values.
        s : ndarray, shape (D, n)
            Support points (only with ``points=True``).
        """
        L = np.atleast_2d(np.asarray(directions, dtype=float))
        if L.shape[1] != self.n:
            raise ConfigError(f"directions must have {self.n} columns, got {L.shape[1]}")
        if time is not None and float(time) == 0.0:
            k = 0
        else:
            k = self._slice_index(time)
        if k is None:
            return self._at_time(float(time)).support(L, points=points)
        norm = np.linalg.norm(L, axis=1)
        safe = np.where(norm > 0, norm, 1.0)
        h, s = self._sf.evaluate(L / safe[:, None], k, hessian=False)
        h = h * norm
        s = np.where(norm[:, None] > 0, s, np.nan)
        return (h, s) if points else h

    def bounding_box(self, *, tube: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Bounding box from the support function in the ``+-e_i`` directions.

        Parameters
        ----------
        tube : bool, optional
            Box of the tube (union over the slice times, default) or of ``X(horizon)``.

        Returns
        -------
        lo, hi : ndarray, shape (n,)
        """
        lo, hi = self._sf.bbox_slices
        if tube:
            return lo.min(axis=1), hi.max(axis=1)
        return lo[:, -1].copy(), hi[:, -1].copy()

    def signed_distance(
        self,
        points,
        *,
        tube: bool = True,
        accurate_within: float = 0.0,
        chunk: int = 262144,
    ) -> np.ndarray:
        """Signed distance of points to the tube (default) or to ``X(horizon)``.

        Signs are always right (up to the quadrature error of the support function). Values
        are lower bounds of the signed distance; they are exact (to about 1e-9 of the set's
        size for smooth support functions, 1e-5 where it has kinks, e.g. ``A = 0``) where the
        sign needed refining and wherever ``|value| <= accurate_within``.
        For the tube the value is the minimum over the slices: the exact distance outside the
        tube, and a bound of the depth inside.

        Parameters
        ----------
        points : array_like, shape (N, n) or (n,)
        tube : bool, optional
        accurate_within : float, optional
            Refine every value within this distance of zero (default 0: signs only).
        chunk : int, optional
            Points processed at a time (memory).

        Returns
        -------
        ndarray, shape (N,)
        """
        Y = np.atleast_2d(np.asarray(points, dtype=float))
        if Y.shape[1] != self.n:
            raise ConfigError(f"points must have {self.n} columns, got {Y.shape[1]}")
        out = np.empty(len(Y))
        for a in range(0, len(Y), chunk):
            out[a : a + chunk] = self._distance(Y[a : a + chunk], tube, accurate_within)
        return out

    def contains(self, points, *, tube: bool = True) -> np.ndarray:
        """Boolean membership of points in the tube (default) or in ``X(horizon)``.

        Parameters
        ----------
        points : array_like, shape (N, n) or (n,)
        tube : bool, optional
        """
        return self.signed_distance(points, tube=tube) <= 0

    def grid_signed_distance(self, coordinates: Sequence[np.ndarray], *, tube: bool = True):
        """Signed distance on the tensor grid of ``coordinates`` (one 1-D array per axis).

        Parameters
        ----------
        coordinates : sequence of ndarray
            Grid coordinates, one vector per state.
        tube : bool, optional
            Distance to the tube (default) or to ``X(horizon)``.
        """
        coords = [np.asarray(c, dtype=float) for c in coordinates]
        if len(coords) != self.n:
            raise ConfigError(f"need {self.n} coordinate vectors, got {len(coords)}")
        return self._distance.on_grid(coords, tube)

    def volume(
        self,
        *,
        tube: bool = True,
        samples: int = 2**17,
        replicates: int = 4,
        seed: int | None = None,
    ) -> tuple[float, float]:
        """Volume by randomized quasi-Monte Carlo in the bounding box.

        Parameters
        ----------
        tube : bool, optional
            Volume of the tube (default) or of ``X(horizon)``.
        samples : int, optional
            Scrambled Sobol points per replicate (power of 2).
        replicates : int, optional
            Independent scramblings; the spread gives the standard error.
        seed : int, optional
            Seed (default: the object's seed).

        Returns
        -------
        volume, standard_error : float
        """
        lo, hi = self.bounding_box(tube=tube)
        pad = 1e-9 * self._sf.scale
        lo, hi = lo - pad, hi + pad
        box = float(np.prod(hi - lo))
        ss = np.random.SeedSequence(self._seed if seed is None else seed).spawn(replicates)
        fr = []
        for child in ss:
            u = sobol(self.n, child).random(int(samples))
            fr.append(np.mean(self.contains(lo + u * (hi - lo), tube=tube)))
        v = box * np.array(fr)
        return float(v.mean()), float(v.std(ddof=1) / math.sqrt(replicates))
