"""Support functions of the reachable sets ``X(s_k)`` of a linear plant at the panel ends.

``X(t) = e^{At} X0 (+) int_0^t e^{As} B U ds``: the support function of ``e^{At} X0`` is
``l' M c + r |M' l|`` for a ball and ``l' M c + sum_i |(M' l)_i| w_i`` for a box
(``M = e^{At}``); that of the integral is ``int_0^t (l' e^{As} B u_c + sum_j |l' e^{As} b_j|
w_j) ds`` (``u_c`` and ``w`` the center and half-widths of ``U``). On each panel ``e^{As} B``
is interpolated by a quadratic and ``|l' e^{As} b_j|`` is then integrated exactly, kinks
included, so that support values, support points and Hessians are consistent.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from ..checks import ConfigError
from .sets import Ball, Box

__all__ = ["SupportFunction", "default_panels"]

_MEAN_POWERS = np.array([1.0, 0.5, 1 / 3])


def _quadratic_roots(a0: np.ndarray, a1: np.ndarray, a2: np.ndarray):
    """The sign-changing roots in (0, 1) of ``a0 + a1 t + a2 t^2``, sorted (NaN if absent)."""
    size = np.abs(a0) + np.abs(a1) + np.abs(a2)
    quad = np.abs(a2) > 1e-12 * size
    disc = a1 * a1 - 4 * a2 * a0
    qq = -0.5 * (a1 + np.copysign(np.sqrt(np.maximum(disc, 0.0)), a1))
    ok = quad & (disc > 0) & (qq != 0)
    lin = ~quad & (a1 != 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        r1 = np.where(ok, qq / np.where(ok, a2, 1.0), np.nan)
        r2 = np.where(ok, a0 / np.where(ok, qq, 1.0), np.nan)
        r1 = np.where(quad, r1, np.where(lin, -a0 / np.where(lin, a1, 1.0), np.nan))
    r2 = np.where(quad, r2, np.nan)
    r1 = np.where((r1 > 0) & (r1 < 1), r1, np.nan)
    r2 = np.where((r2 > 0) & (r2 < 1), r2, np.nan)
    both = ~(np.isnan(r1) | np.isnan(r2))
    return np.fmin(r1, r2), np.where(both, np.fmax(r1, r2), np.nan)


def _abs_quadratic(a: np.ndarray, smooth: np.ndarray | None = None):
    """``int_0^1 |q|`` for quadratics ``q = a0 + a1 t + a2 t^2`` (coefficients on the last axis).

    Returns the integrals, the moments ``w_d = int_0^1 sign(q) t^d`` (d = 0, 1, 2), and the
    sign-changing roots as ``(index, t)`` with ``index`` a tuple of arrays into the leading
    axes. With ``smooth`` (same shape as the integrals), panels without roots use
    ``sqrt(I^2 + smooth^2)`` for ``|I|`` (``I = int q``) and the matching moments.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    total = a0 + a1 / 2 + a2 / 3
    q1 = a0 + a1 + a2
    with np.errstate(divide="ignore", invalid="ignore"):
        tv = -a1 / (2 * a2)
        inner = (tv > 0) & (tv < 1)
        qv = a0 + np.where(inner, tv * (a1 + a2 * tv), 0.0)
    has = (a0 * q1 < 0) | (inner & (a0 * qv < 0))
    if smooth is None:
        integral = np.abs(total)
        ratio = np.sign(total)
    else:
        root = np.sqrt(total**2 + smooth**2)
        integral = root
        ratio = np.where(root > 0, total / np.where(root > 0, root, 1.0), 0.0)
    moments = ratio[..., None] * _MEAN_POWERS
    idx = np.nonzero(has)
    roots = []
    if idx[0].size:
        b0, b1_, b2_ = a0[idx], a1[idx], a2[idx]
        ra, rb = _quadratic_roots(b0, b1_, b2_)
        b1 = np.where(np.isnan(ra), 1.0, ra)
        b2 = np.where(np.isnan(rb), 1.0, rb)
        h0, h1, h2 = b0, b1_ / 2, b2_ / 3
        g1 = b1 * (h0 + b1 * (h1 + b1 * h2))  # antiderivative at the breakpoints
        g2 = b2 * (h0 + b2 * (h1 + b2 * h2))
        s1, s2, s3 = g1, g2 - g1, (h0 + h1 + h2) - g2
        integral[idx] = np.abs(s1) + np.abs(s2) + np.abs(s3)
        z1, z2, z3 = np.sign(s1), np.sign(s2), np.sign(s3)
        d1, d2 = z1 - z2, z2 - z3
        moments[idx] = np.stack(
            [
                d1 * b1 + d2 * b2 + z3,
                (d1 * b1**2 + d2 * b2**2 + z3) / 2,
                (d1 * b1**3 + d2 * b2**3 + z3) / 3,
            ],
            axis=-1,
        )
        for r in (ra, rb):
            keep = ~np.isnan(r)
            roots.append((tuple(i[keep] for i in idx), r[keep]))
    return integral, moments, roots, has


class SupportFunction:
    """Support functions of the slices ``X(s_k)``, ``s_k = k T / panels``, of a linear plant.

    Parameters
    ----------
    A, B : ndarray
        Checked plant matrices, shapes (n, n) and (n, m).
    u_lo, u_hi : ndarray
        Input box.
    initial_set : Ball or Box
        Initial set, resolved to dimension n.
    horizon : float
        Final time ``T``.
    panels : int
        Number of panels.

    Raises
    ------
    ConfigError
        If ``e^{AT}`` or the reachable set overflows the floating-point range (a horizon far
        too long for the plant).
    """

    def __init__(
        self,
        A: np.ndarray,
        B: np.ndarray,
        u_lo: np.ndarray,
        u_hi: np.ndarray,
        initial_set: Ball | Box,
        horizon: float,
        panels: int,
    ):
        n, m = B.shape
        self.A, self.B = A, B
        self.n, self.m = n, m
        self.uc = (u_lo + u_hi) / 2
        self.uw = (u_hi - u_lo) / 2
        if isinstance(initial_set, Ball):
            self.c0 = np.array(initial_set.center)
            self.r0 = initial_set.radius
            self.w0 = None
        else:
            lo, hi = np.array(initial_set.lo), np.array(initial_set.hi)
            self.c0, self.w0, self.r0 = (lo + hi) / 2, (hi - lo) / 2, None
        P = self.panels = int(panels)
        d = self.dt = horizon / P
        self.slice_times = np.arange(P + 1) * d
        with np.errstate(over="ignore", invalid="ignore"):
            E = expm(A[None] * (np.arange(2 * P + 1) * (d / 2))[:, None, None])
        if not np.all(np.isfinite(E)):
            raise ConfigError(
                f"horizon {horizon:g} s is too long for this plant: e^(A t) overflows"
            )
        self.phi = E[::2]  # e^{A s_k}, (P + 1, n, n)
        F = np.einsum("tij,jm->tmi", E, B)  # e^{A t} b_j, (2P + 1, m, n)
        f0, fh, f1 = F[0:-1:2], F[1::2], F[2::2]
        # quadratic in the panel coordinate t in [0, 1]: c0 + c1 t + c2 t^2, shape (P, m, 3, n)
        self.C = np.stack([f0, -3 * f0 + 4 * fh - f1, 2 * f0 - 4 * fh + 2 * f1], axis=2)
        self.Cflat = self.C.reshape(P * m * 3, n)
        self.Iphi = self.C[:, :, 0] + self.C[:, :, 1] / 2 + self.C[:, :, 2] / 3  # (P, m, n)
        self.Inorm = np.linalg.norm(self.Iphi, axis=-1)  # (P, m)
        cum = np.cumsum(d * np.einsum("pmn,m->pn", self.Iphi, self.uc), axis=0)
        self.Uc = np.vstack([np.zeros(n), cum])  # int_0^{s_k} e^{As} B u_c ds, (P + 1, n)
        axes = np.vstack([np.eye(n), -np.eye(n)])
        with np.errstate(over="ignore", invalid="ignore"):
            h_axes = self.all_slices(axes)  # (2n, P + 1)
        if not np.all(np.isfinite(h_axes)):
            raise ConfigError(
                f"horizon {horizon:g} s is too long for this plant: the reachable set "
                "overflows the floating-point range"
            )
        #: Bounding boxes of the slices from ``h(+-e_i)``: lo, hi, each (n, P + 1).
        self.bbox_slices = (-h_axes[n:], h_axes[:n])
        #: Size of the sets, for relative tolerances.
        self.scale = 1.0 + float(np.max(np.abs(h_axes)))

    def initial(self, V: np.ndarray) -> np.ndarray:
        """Support of X0 in directions ``V = l' M`` (last axis n).

        Parameters
        ----------
        V : ndarray
            Directions mapped by ``M = e^{A s}``.
        """
        if self.w0 is None:
            return V @ self.c0 + self.r0 * np.linalg.norm(V, axis=-1)
        return V @ self.c0 + np.abs(V) @ self.w0

    def all_slices(self, L: np.ndarray, chunk: int = 8192) -> np.ndarray:
        """Support values of every slice ``X(s_k)``, shape (D, P + 1).

        Parameters
        ----------
        L : ndarray, shape (D, n)
            Directions.
        chunk : int, optional
            Directions processed at a time (memory).
        """
        L = np.asarray(L, dtype=float)
        P, m = self.panels, self.m
        out = np.empty((len(L), P + 1))
        for a in range(0, len(L), chunk):
            Lc = L[a : a + chunk]
            coef = (Lc @ self.Cflat.T).reshape(len(Lc), P, m, 3)
            integral = _abs_quadratic(coef)[0]
            hu = np.cumsum(self.dt * (integral @ self.uw), axis=1)
            V = np.einsum("dn,knj->dkj", Lc, self.phi)
            out[a : a + chunk] = self.initial(V) + Lc @ self.Uc.T
            out[a : a + chunk, 1:] += hu
        return out

    def evaluate(self, L: np.ndarray, k: int, *, hessian: bool = True, eps: float = 0.0):
        """Support value, support point and Hessian of ``h_{X(s_k)}`` at unit rows of ``L``.

        With ``eps > 0`` the terms ``|z|`` that are kinks of the support function (a panel
        whose ``l' e^{As} b_j`` keeps its sign, an axis of a box ``X0``) are smoothed to
        ``sqrt(z^2 + (eps |g|)^2)`` for the generator ``g`` they multiply, which raises ``h`` by
        at most ``eps`` times the set's size.

        Parameters
        ----------
        L : ndarray, shape (N, n)
            Unit directions.
        k : int
            Slice index (0 to ``panels``).
        hessian : bool, optional
            Also return the Hessians, shape (N, n, n).
        eps : float, optional
            Smoothing of the kinks (0: none).
        """
        n, m = self.n, self.m
        N = len(L)
        M = self.phi[k]
        V = L @ M
        H = np.zeros((N, n, n)) if hessian else None
        if self.w0 is None:
            nv = np.linalg.norm(V, axis=1)
            u = V / nv[:, None]
            Mu = u @ M.T
            h = V @ self.c0 + self.r0 * nv
            s = self.c0 @ M.T + self.r0 * Mu
            if hessian:
                H += (self.r0 / nv)[:, None, None] * (
                    (M @ M.T)[None] - Mu[:, :, None] * Mu[:, None, :]
                )
        elif eps > 0:
            e = eps * np.linalg.norm(M, axis=0)
            sq = np.sqrt(V**2 + e**2)
            h = V @ self.c0 + sq @ self.w0
            s = (self.c0 + self.w0 * (V / sq)) @ M.T
            if hessian:
                H += np.einsum("ji,ni,ki->njk", M, self.w0 * e**2 / sq**3, M)
        else:
            h = V @ self.c0 + np.abs(V) @ self.w0
            s = (self.c0 + self.w0 * np.sign(V)) @ M.T
        h = h + L @ self.Uc[k]
        s = s + self.Uc[k]
        if k == 0:
            return (h, s, H) if hessian else (h, s)
        C = self.C[:k]
        coef = (L @ self.Cflat[: k * m * 3].T).reshape(N, k, m, 3)
        smooth = eps * self.Inorm[:k] if eps > 0 else None
        integral, moments, roots, has = _abs_quadratic(coef, smooth)
        wd = self.dt * self.uw
        h = h + (integral @ wd).sum(axis=1)
        s = s + (moments * wd[:, None]).reshape(N, k * m * 3) @ self.Cflat[: k * m * 3]
        if not hessian:
            return h, s
        if eps > 0:
            tot = coef @ _MEAN_POWERS
            curv = np.where(has, 0.0, smooth**2 / np.sqrt(tot**2 + smooth**2) ** 3) * wd
            Iphi = self.Iphi[:k].reshape(k * m, n)
            H += np.einsum("nq,qi,qj->nij", curv.reshape(N, k * m), Iphi, Iphi)
        # at a root t* of q = l' phi (sign change) d sign(q)/dl is a delta: the Hessian gets
        # 2 w_j dt phi(t*) phi(t*)' / |q'(t*)| (panel coordinates)
        for (pi, pp, jj), t in roots:
            if pi.size == 0:
                continue
            c = C[pp, jj]  # (K, 3, n)
            ph = c[:, 0] + c[:, 1] * t[:, None] + c[:, 2] * (t * t)[:, None]
            a = coef[pi, pp, jj]
            slope = np.abs(a[:, 1] + 2 * a[:, 2] * t)
            wgt = 2 * wd[jj] / np.maximum(slope, 1e-300)
            np.add.at(H, pi, wgt[:, None, None] * (ph[:, :, None] * ph[:, None, :]))
        return h, s, H


def default_panels(A: np.ndarray, horizon: float) -> int:
    """Default number of panels, ``max(32, 16 |A| T)`` capped at 1024.

    Parameters
    ----------
    A : ndarray
        State matrix.
    horizon : float
        Final time ``T``.
    """
    x = 16 * float(np.linalg.norm(A, 2)) * horizon
    return 1024 if not x <= 1024 else max(32, math.ceil(x))
