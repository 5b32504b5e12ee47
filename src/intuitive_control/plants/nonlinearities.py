"""Lipschitz nonlinearities ``f(x)`` of the seed's Ch. 5 plants, by name or reference."""

from __future__ import annotations

import importlib
from collections.abc import Callable

import numpy as np

from ..checks import ConfigError

__all__ = ["NONLINEARITIES", "resolve_nonlinearity"]


def _sin_first_state(alpha: float):
    def f(x):
        out = np.zeros_like(x)
        out[0] = alpha * np.sin(x[0])
        return out

    return f


def _sin_all_states(alpha: float):
    def f(x):
        return alpha * np.sin(x)

    return f


#: Built-in Lipschitz nonlinearities by name; each factory takes the Lipschitz constant
#: ``alpha`` and returns ``f(x)`` with ``||f(x) - f(y)|| <= alpha ||x - y||``.
NONLINEARITIES: dict[str, Callable[[float], Callable]] = {
    "sin-x1": _sin_first_state,  # seed Eq. 5.24: alpha [sin(x1), 0, ..., 0]
    "sin-all": _sin_all_states,  # alpha [sin(x1), ..., sin(xn)]
}


def resolve_nonlinearity(spec, alpha: float, n: int, *, seed: int = 0) -> Callable:
    """Turn ``spec`` into a checked nonlinearity ``f(x) -> (n,)``.

    Parameters
    ----------
    spec : str or callable
        A built-in name (:data:`NONLINEARITIES`), a ``"module:function"`` reference, or a
        callable ``f(x)``.
    alpha : float
        Lipschitz constant the controller is told; ``f`` is checked against it on seeded random
        pairs of points.
    n : int
        State dimension.
    seed : int
        Seed of the ``numpy.random.SeedSequence`` that draws the check points.

    Raises
    ------
    ConfigError
        When ``f`` cannot be found, is not callable, returns the wrong shape or non-finite
        values, or is visibly not Lipschitz with constant ``alpha``.
    """
    if isinstance(spec, str):
        if spec in NONLINEARITIES:
            f = NONLINEARITIES[spec](alpha)
        elif ":" in spec:
            module, _, name = spec.partition(":")
            try:
                f = getattr(importlib.import_module(module), name)
            except (ImportError, AttributeError) as exc:
                raise ConfigError(f"cannot load the nonlinearity '{spec}' ({exc})") from None
        else:
            raise ConfigError(
                f"unknown nonlinearity '{spec}'; use one of {', '.join(sorted(NONLINEARITIES))} "
                "or 'module:function'"
            )
    else:
        f = spec
    if not callable(f):
        raise ConfigError("the nonlinearity f must be callable as f(x)")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    worst = 0.0
    for _ in range(64):
        x, y = rng.normal(scale=2.0, size=(2, n))
        fx, fy = (np.asarray(f(v), dtype=float) for v in (x, y))
        if fx.shape != (n,) or fy.shape != (n,):
            raise ConfigError(
                f"the nonlinearity must return a vector of {n} entries, got shape {fx.shape}"
            )
        if not (np.all(np.isfinite(fx)) and np.all(np.isfinite(fy))):
            raise ConfigError("the nonlinearity returned NaN or infinite values")
        worst = max(worst, float(np.linalg.norm(fx - fy) / np.linalg.norm(x - y)))
    if worst > alpha * (1 + 1e-9):
        raise ConfigError(
            f"the nonlinearity is not Lipschitz with constant alpha = {alpha:g}: "
            f"||f(x) - f(y)|| / ||x - y|| reached {worst:.4g}"
        )
    return f
