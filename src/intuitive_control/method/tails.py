"""Quantiles and log tail probabilities of the chi-square and F distributions.

The validation's consistency test needs a chi-square quantile and the watch's block scores
an F tail. They are computed here from :mod:`scipy.special` (the regularized incomplete gamma
and beta functions), as :data:`scipy.stats.chi2` and :data:`scipy.stats.f` compute them, to
the bit, so that importing the controller does not import :mod:`scipy.stats` (about half a
second of every ``icf`` command's start).
"""

from __future__ import annotations

import math

from scipy import special

__all__ = ["chi2_logsf", "chi2_quantile", "f_logsf"]


def chi2_quantile(q: float, k: int) -> float:
    """The ``q`` quantile of the chi-square distribution with ``k`` degrees of freedom.

    Parameters
    ----------
    q : float
        Probability in (0, 1).
    k : int
        Degrees of freedom, ``> 0``.
    """
    return float(2.0 * special.gammaincinv(k / 2.0, q))


def chi2_logsf(x: float, k: int) -> float:
    """``log P(X > x)`` for ``X`` chi-square with ``k`` degrees of freedom.

    Above the median from the upper tail, below it as ``log1p`` of the lower tail, so that
    neither tail loses its digits; ``-inf`` where the upper tail underflows.

    Parameters
    ----------
    x : float
        Where the tail starts, ``>= 0``.
    k : int
        Degrees of freedom, ``> 0``.
    """
    if x > chi2_quantile(0.5, k):
        sf = float(special.chdtrc(k, x))
        return math.log(sf) if sf > 0.0 else -math.inf
    return math.log1p(-float(special.chdtr(k, x)))


def f_logsf(x: float, dfn: float, dfd: float) -> float:
    """``log P(X > x)`` for ``X`` F-distributed with ``dfn`` and ``dfd`` degrees of freedom.

    Above the median from the upper tail, below it as ``log1p`` of the lower tail (as
    :func:`chi2_logsf`); ``-inf`` where the upper tail underflows.

    Parameters
    ----------
    x : float
        Where the tail starts, ``>= 0``.
    dfn : float
        Degrees of freedom of the numerator, ``> 0``.
    dfd : float
        Degrees of freedom of the denominator, ``> 0``.
    """
    if x > float(special.fdtri(dfn, dfd, 0.5)):
        sf = float(special.fdtrc(dfn, dfd, x))
        return math.log(sf) if sf > 0.0 else -math.inf
    return math.log1p(-float(special.fdtr(dfn, dfd, x)))
