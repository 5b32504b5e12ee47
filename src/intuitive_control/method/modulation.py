"""Test functions of noisy windows: hats laid over runs of consecutive windows.

A row of :meth:`~.windows.WindowData.modulated` multiplies the windows' identity by a hat that
rises linearly over the first half of its windows and falls over the rest, and integrates by
parts: its left side then averages over every sample of the support instead of differencing two
end points. The hats here give, per row, the windows under it, the hat's value at the start of
each and its slope inside each.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MODULATION_SPAN", "Hats", "correlated_gram", "hat_neighbours", "hats"]

#: Windows per test function of noisy data (:meth:`~.windows.WindowData.learning`).
MODULATION_SPAN = 16


@dataclass(frozen=True)
class Hats:
    """Hat-shaped test functions over windows, half overlapping, one per equation.

    Attributes
    ----------
    index : ndarray of int, shape (rows, span)
        The windows under each hat.
    phi : ndarray, shape (rows, span)
        The hat's value at the start of each of its windows.
    slope : ndarray, shape (rows, span)
        The hat's slope ``phi'`` inside each of its windows (constant there).
    start, end : ndarray, shape (rows,)
        The support of each hat.
    """

    index: np.ndarray
    phi: np.ndarray
    slope: np.ndarray
    start: np.ndarray
    end: np.ndarray

    def apply(self, W: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``sum_s W[r, s] a[index[r, s]]`` for every hat ``r``.

        Parameters
        ----------
        W : ndarray, shape (rows, span)
            Weight of each window under each hat (:attr:`phi` or :attr:`slope`).
        a : ndarray, shape (l, ...)
            A quantity per window.
        """
        return np.einsum("rs,rs...->r...", W, a[self.index])


def hats(t0: np.ndarray, duration: np.ndarray, span: int) -> Hats:
    """Hats over ``span`` windows each, half overlapping, laid only over runs of windows that
    follow each other without a gap.

    Parameters
    ----------
    t0, duration : ndarray, shape (l,)
        Start time and length of each window.
    span : int
        Windows per hat (even, >= 2).
    """
    half = span // 2
    t_end = t0 + duration
    cuts = np.flatnonzero(np.abs(t0[1:] - t_end[:-1]) > 1e-6 * duration[1:]) + 1
    runs = zip(np.r_[0, cuts], np.r_[cuts, len(t0)], strict=True)  # gap-free runs
    first = np.concatenate(
        [np.zeros(0, int)] + [lo + np.arange(0, hi - lo - span + 1, half) for lo, hi in runs]
    ).astype(int)
    idx = first[:, None] + np.arange(span)  # rows x span window indices
    t_lo = t0[idx]  # start time of every window of every hat
    ta, tc, tb = t0[first], t0[first + half], t_end[first + span - 1]
    rising = np.arange(span) < half
    slope = np.where(rising, 1.0 / (tc - ta)[:, None], -1.0 / (tb - tc)[:, None])
    phi = np.where(rising, (t_lo - ta[:, None]), (t_lo - tb[:, None])) * slope
    return Hats(idx, phi, slope, ta, tb)


def hat_neighbours(t0: np.ndarray, duration: np.ndarray) -> np.ndarray:
    """Per pair of consecutive rows: the second hat's support starts at half the first's (they
    overlap by half, in one gap-free run).

    Parameters
    ----------
    t0, duration : ndarray, shape (rows,)
        Support of each hat.
    """
    return np.abs(t0[1:] - (t0[:-1] + 0.5 * duration[:-1])) <= 1e-6 * duration[:-1]


def correlated_gram(Z: np.ndarray, resid: np.ndarray, follows: np.ndarray) -> np.ndarray:
    """``Z' Omega Z`` for rows whose noise correlates by ``rho`` with the neighbouring hat's.

    ``Omega = tridiag(rho, 1, rho)`` over each run of half-overlapping hats, ``rho`` the
    residuals' lag-one correlation (the mean over the columns of ``resid``), kept within
    ``[-1/2, 1/4]``: the two kinds of noise a row carries lie at the ends, ``-1/2`` for white
    measurement noise on a linear left side (``W_r+1 - W_r``, the noise summed over
    neighbouring halves) and ``+1/4`` for white process noise (``int phi_r dw``: neighbouring
    hats overlap by half, and ``int phi_r phi_r+1 dt`` is a quarter of ``int phi_r^2 dt``). At
    ``rho = -1/2`` this is ``dZ'dZ / 2``, ``dZ`` the differences of neighbouring rows with
    ``z = 0`` before and after each run.

    Parameters
    ----------
    Z : ndarray, shape (rows, p)
        Regressors.
    resid : ndarray, shape (rows,) or (rows, k)
        Residuals of one or more regressions on ``Z``.
    follows : ndarray of bool, shape (rows - 1,)
        :func:`hat_neighbours`.
    """
    e = resid.reshape(len(resid), -1)
    lag0 = np.sum(e * e, axis=0)
    lag1 = np.sum(e[1:][follows] * e[:-1][follows], axis=0)
    used = lag0 > 0
    rho = float(np.clip(np.mean(lag1[used] / lag0[used]), -0.5, 0.25)) if used.any() else 0.0
    cross = Z[1:][follows].T @ Z[:-1][follows]
    return Z.T @ Z + rho * (cross + cross.T)
