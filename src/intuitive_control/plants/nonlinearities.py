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


def resolve_nonlinearity(spec, alpha: float, n: int, *, seed: int = 0, name: str = "f") -> Callable:
    """Turn ``spec`` into a checked nonlinearity ``f(x) -> (n,)``.

    ``f`` is called on seeded random states of ``n`` entries: the first call must return a
    finite vector of ``n`` entries, and every pair of calls must keep the Lipschitz bound.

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
    name : str
        The key that gave ``spec``, named in messages (``plant.f`` in a scenario file).

    Raises
    ------
    ConfigError
        When ``f`` cannot be found or imported, is not callable, raises on a state, returns
        the wrong shape or non-finite values, or is visibly not Lipschitz with constant
        ``alpha``; one line naming ``name``.
    """
    label = f"{name} = {spec!r}" if isinstance(spec, str) else name
    f = _named(spec, alpha, label) if isinstance(spec, str) else spec
    if not callable(f):
        raise ConfigError(f"{label} is not callable as f(x)")
    rng = np.random.default_rng(np.random.SeedSequence(seed))
    worst = 0.0
    for _ in range(64):
        x, y = rng.normal(scale=2.0, size=(2, n))
        fx, fy = (_evaluate(f, v, label) for v in (x, y))
        worst = max(worst, float(np.linalg.norm(fx - fy) / np.linalg.norm(x - y)))
    if worst > alpha * (1 + 1e-9):
        raise ConfigError(
            f"{label}: the nonlinearity is not Lipschitz with constant alpha = {alpha:g}: "
            f"||f(x) - f(y)|| / ||x - y|| reached {worst:.4g}"
        )
    return f


def _one_line(exc: BaseException) -> str:
    """``exc`` as ``Type: message`` on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _named(spec: str, alpha: float, label: str):
    """The object a built-in name or a ``"module:attribute"`` reference stands for."""
    if spec in NONLINEARITIES:
        return NONLINEARITIES[spec](alpha)
    module, colon, attr = spec.partition(":")
    if not colon:
        raise ConfigError(
            f"{label}: unknown nonlinearity; use one of {', '.join(sorted(NONLINEARITIES))} or "
            "'module:function'"
        )
    if not module or not attr:
        raise ConfigError(f"{label}: a reference is 'module:function', both parts non-empty")
    try:
        # importing runs the module's own code: whatever it raises is this key's error
        loaded = importlib.import_module(module)
    except (Exception, SystemExit) as exc:
        raise ConfigError(
            f"{label}: cannot load the module {module!r} ({_one_line(exc)})"
        ) from None
    if not hasattr(loaded, attr):
        raise ConfigError(f"{label}: cannot load the nonlinearity: {module} has no {attr!r}")
    return getattr(loaded, attr)


def _evaluate(f: Callable, x: np.ndarray, label: str) -> np.ndarray:
    """``f(x)`` as a finite vector of ``x.size`` floats, or a :class:`ConfigError`."""
    n = x.size
    try:
        # a user's function may raise anything on a state vector: it is this key's error
        out = np.asarray(f(x.copy()), dtype=float)
    except (Exception, SystemExit) as exc:
        raise ConfigError(
            f"{label} fails on a state of {n} entries ({_one_line(exc)}); it must map a vector "
            f"of {n} states to {n} entries"
        ) from None
    if out.shape != (n,):
        raise ConfigError(
            f"{label}: the nonlinearity must return a vector of {n} entries, got shape {out.shape}"
        )
    if not np.all(np.isfinite(out)):
        raise ConfigError(f"{label}: the nonlinearity returned NaN or infinite values")
    return out
