"""Signed distance of points to a reachable set and to the reach tube, from support functions.

For a convex set ``sd(x) = max_{|l| = 1} (l' x - h(l))`` (negative inside). It is found in
three stages: a coarse set of directions for every point, a hill climb on a fine direction set
for points near the boundary, and a safeguarded Newton iteration on the sphere (exact Hessian
of the support function, smoothed with continuation where the support function has kinks) for
the points whose sign is still in doubt. The bands between stages are calibrated on exact
boundary points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .directions import DirectionSets, sobol, sphere_directions
from .support import SupportFunction

__all__ = ["SignedDistance"]


def _rowdot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, b)


@dataclass
class _SliceData:
    h_coarse: np.ndarray
    h_fine: np.ndarray
    beta_coarse: float = math.nan
    beta_fine: float = math.nan


class SignedDistance:
    """Signed distances to the slices ``X(s_k)`` and to their union, the tube.

    The direction sets are built on first use.

    Parameters
    ----------
    sf : SupportFunction
        The support functions of the slices.
    seed : int
        Seed of the direction sets and of the calibration points.
    """

    def __init__(self, sf: SupportFunction, seed: int):
        self.sf = sf
        self._seed = int(seed)
        self._dirs: DirectionSets | None = None
        self._slices: dict[int, _SliceData] = {}

    @property
    def directions(self) -> DirectionSets:
        """The direction sets (built on first use)."""
        if self._dirs is None:
            self._dirs = DirectionSets(self.sf, self._seed)
        return self._dirs

    def _slice(self, k: int) -> _SliceData:
        dirs = self.directions
        sd = self._slices.get(k)
        if sd is None:
            sd = _SliceData(dirs.h_coarse[:, k].copy(), dirs.h_fine[:, k].copy())
            if k == self.sf.panels:
                self._calibrate(k, sd)
            else:  # earlier slices are smaller copies of the same shape: reuse the bands
                ref = self._slice(self.sf.panels)
                sd.beta_coarse, sd.beta_fine = ref.beta_coarse, ref.beta_fine
            self._slices[k] = sd
        return sd

    def _calibrate(self, k: int, sd: _SliceData, count: int = 2048):
        """Set the stage bands from the stage errors at exact boundary points.

        Boundary points come from two sources: support points of quasi-random normals (they
        cover the strictly convex parts) and nearest boundary points of quasi-random points of
        the bounding box, computed with the full pipeline (they also land on flat faces, whose
        normals have measure zero).
        """
        sf, dirs = self.sf, self.directions
        n = sf.n
        s1, s2 = np.random.SeedSequence(dirs.calibration_seed.entropy, spawn_key=(k,)).spawn(2)
        LT = sphere_directions(n, count, s1)
        _, S1 = sf.evaluate(LT, k, hessian=False)
        lo, hi = sf.bbox_slices[0][:, k], sf.bbox_slices[1][:, k]
        Y = lo + sobol(n, s2).random(count) * (hi - lo)
        _, iA = self._stage_coarse(Y, sd.h_coarse)
        _, jB = self._stage_fine(Y, iA, sd.h_fine)
        f, ell = self._newton(Y, dirs.fine[jB], k)
        S = np.vstack([S1, Y - f[:, None] * ell])
        fA, iA = self._stage_coarse(S, sd.h_coarse)
        fB, _ = self._stage_fine(S, iA, sd.h_fine)
        tol = 1e-9 * sf.scale
        sd.beta_coarse = 2.0 * float(np.max(-fA)) + tol
        sd.beta_fine = 2.0 * float(np.max(-fB)) + tol

    def _stage_coarse(self, Y: np.ndarray, h: np.ndarray, chunk: int = 8192):
        LA = self.directions.coarse_aug.copy()
        LA[:, -1] = -h
        f = np.empty(len(Y))
        idx = np.empty(len(Y), dtype=np.int64)
        ones = np.ones((min(chunk, len(Y)), 1))
        for a in range(0, len(Y), chunk):
            Yc = Y[a : a + chunk]
            F = np.hstack([Yc, ones[: len(Yc)]]) @ LA.T
            i = np.argmax(F, axis=1)
            idx[a : a + chunk] = i
            f[a : a + chunk] = F[np.arange(len(Yc)), i]
        return f, idx

    def _stage_fine(self, Y: np.ndarray, iA: np.ndarray, h: np.ndarray, chunk: int = 32768):
        dirs = self.directions
        LB = dirs.fine
        f = np.empty(len(Y))
        j = np.empty(len(Y), dtype=np.int64)
        for a in range(0, len(Y), chunk):
            Yc = Y[a : a + chunk]
            cand = dirs.coarse_to_fine[iA[a : a + chunk]]
            F = np.einsum("nd,nkd->nk", Yc, LB[cand]) - h[cand]
            b = np.argmax(F, axis=1)
            r = np.arange(len(Yc))
            jc, fc = cand[r, b], F[r, b]
            act = r
            for _ in range(500):
                cand = dirs.fine_neighbours[jc[act]]
                F = np.einsum("nd,nkd->nk", Yc[act], LB[cand]) - h[cand]
                b = np.argmax(F, axis=1)
                rr = np.arange(len(act))
                fn = F[rr, b]
                up = fn > fc[act]
                if not up.any():
                    break
                sel = act[up]
                jc[sel] = cand[rr[up], b[up]]
                fc[sel] = fn[up]
                act = sel
            f[a : a + chunk] = fc
            j[a : a + chunk] = jc
        return f, j

    def _newton(
        self, Y: np.ndarray, L0: np.ndarray, k: int, *, iterations: int = 16, within: float = 0.0
    ):
        """Maximize ``l' y - h(l)`` over unit ``l`` from ``L0`` (trust-region Newton on the sphere).

        The Riemannian Hessian of ``F = l' y - h(l)`` is ``-(P H P + F P)`` (``H`` the Hessian
        of ``h``, ``P`` the tangent projector); where it is not negative definite (deep inside)
        the shift ``F`` is limited to half the smallest tangent eigenvalue of ``P H P``. Where
        the support function has kinks the iteration runs on smoothed versions with a
        decreasing ``eps`` (continuation). Points deeper inside than ``within`` stop once the
        model promises less than 1e-3 of their depth. Returns the unsmoothed value at the
        final direction (a valid lower bound of the signed distance) and the direction.
        """
        sf = self.sf
        n = sf.n
        tol = 1e-12 * sf.scale
        mu = 1e-9 * sf.scale
        ell = L0.copy()
        eye = np.eye(n)
        for eps in self.directions.eps_phases:
            h, s, H = sf.evaluate(ell, k, eps=eps)
            F = _rowdot(ell, Y) - h
            radius = np.full(len(Y), 0.3)
            act = np.arange(len(Y))
            for _ in range(iterations):
                if act.size == 0:
                    break
                la, ya = ell[act], Y[act]
                g = ya - s[act]
                gt = g - _rowdot(g, la)[:, None] * la
                Pm = eye[None] - la[:, :, None] * la[:, None, :]
                PHP = Pm @ H[act] @ Pm
                big = np.trace(PHP, axis1=1, axis2=2) + 1.0
                lam = np.linalg.eigvalsh(PHP + big[:, None, None] * la[:, :, None] * la[:, None, :])
                shift = np.maximum(F[act], -0.5 * np.maximum(lam[:, 0], 0.0)) + mu
                K = PHP + shift[:, None, None] * Pm + la[:, :, None] * la[:, None, :]
                xi = np.linalg.solve(K, gt[:, :, None])[:, :, 0]
                pred = 0.5 * _rowdot(gt, xi)
                # done when the quadratic model promises less than tol, or (inside) a
                # small fraction of the distance to zero
                keep = (pred > tol) & ~((F[act] < -within) & (pred < 1e-3 * -F[act]))
                act, la, ya, xi, gt, pred = (v[keep] for v in (act, la, ya, xi, gt, pred))
                if act.size == 0:
                    break
                nrm = np.linalg.norm(xi, axis=1)
                fac = np.minimum(1.0, radius[act] / np.maximum(nrm, 1e-300))
                trial = la + fac[:, None] * xi
                trial /= np.linalg.norm(trial, axis=1, keepdims=True)
                ht, st, Ht = sf.evaluate(trial, k, eps=eps)
                Ft = _rowdot(trial, ya) - ht
                gain = Ft - F[act]
                acc = gain >= -tol
                ia = act[acc]
                ell[ia], s[ia], H[ia], F[ia] = trial[acc], st[acc], Ht[acc], Ft[acc]
                good = acc & (gain >= 0.5 * fac * (2 - fac) * pred)
                radius[act[good]] = np.minimum(2 * radius[act[good]], 0.5)
                radius[act[~acc]] = 0.25 * fac[~acc] * nrm[~acc]
                done = (acc & (gain <= tol) & (fac * nrm < 1e-12)) | (radius[act] < 1e-12)
                act = act[~done]
        h, _ = sf.evaluate(ell, k, hessian=False)
        return _rowdot(ell, Y) - h, ell

    def slice_distance(self, Y: np.ndarray, k: int, within: float = 0.0) -> np.ndarray:
        """Signed distance (a lower bound, with the right sign) of points to ``X(s_k)``.

        Parameters
        ----------
        Y : ndarray, shape (N, n)
            Points.
        k : int
            Slice index.
        within : float, optional
            Refine every value within this distance of zero (default 0: signs only).
        """
        sd = self._slice(k)
        f, iA = self._stage_coarse(Y, sd.h_coarse)
        tol = 1e-9 * self.sf.scale
        within = max(float(within), 0.0)
        todo = np.nonzero((f <= max(tol, within)) & (f >= -sd.beta_coarse - within))[0]
        if todo.size:
            fB, jB = self._stage_fine(Y[todo], iA[todo], sd.h_fine)
            f[todo] = np.maximum(f[todo], fB)
            band = (fB <= max(tol, within)) & (fB >= -sd.beta_fine - within)
            if band.any():
                sel = todo[band]
                fN, _ = self._newton(Y[sel], self.directions.fine[jB[band]], k, within=within)
                f[sel] = np.maximum(f[sel], fN)
        return f

    def __call__(self, Y: np.ndarray, tube: bool, within: float = 0.0) -> np.ndarray:
        """Signed distance of points to the tube or to the last slice ``X(T)``.

        For the tube the value is the minimum over the slices: the exact distance outside the
        tube, and a bound of the depth inside.

        Parameters
        ----------
        Y : ndarray, shape (N, n)
            Points.
        tube : bool
            Distance to the tube (else to ``X(T)``).
        within : float, optional
            Refine every value within this distance of zero (default 0: signs only).
        """
        P = self.sf.panels
        f = self.slice_distance(Y, P, within)
        if not tube:
            return f
        excess = self.directions.excess
        tol = 1e-9 * self.sf.scale
        # X(s_k) lies within excess_k (sampled, with 10 % margin) of X(T) in every direction
        reach = 1.1 * excess + tol
        order = [k for k in np.argsort(-excess) if k != P and excess[k] > 0]
        for k in order:
            cand = np.nonzero((f > 0) & (f <= reach[k]))[0]
            if cand.size == 0:
                continue
            fk = self.slice_distance(Y[cand], int(k), within)
            f[cand] = np.minimum(f[cand], fk)
        return f

    def on_grid(self, coords: list[np.ndarray], tube: bool) -> np.ndarray:
        """Signed distance on the tensor grid of ``coords``, in blocks of about 262144 points.

        Parameters
        ----------
        coords : list of ndarray
            One coordinate vector per state.
        tube : bool
            Distance to the tube (else to ``X(T)``).
        """
        shape = tuple(len(c) for c in coords)
        out = np.empty(shape)
        mesh = np.stack(np.meshgrid(*coords[1:], indexing="ij"), axis=-1).reshape(
            -1, len(shape) - 1
        )
        block = max(1, 262144 // max(1, len(mesh)))
        for a in range(0, shape[0], block):
            x0 = coords[0][a : a + block]
            pts = np.hstack([np.repeat(x0, len(mesh))[:, None], np.tile(mesh, (len(x0), 1))])
            out[a : a + block] = self(pts, tube).reshape((len(x0),) + shape[1:])
        return out
