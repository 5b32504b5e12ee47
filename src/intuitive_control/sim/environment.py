"""A Gymnasium environment under the controller, stepped at the controller's sample rate.

The environment must have a continuous ``Box`` action space of shape ``(m,)`` and observe the
full state: a ``Box`` observation space of shape ``(n,)``. Each ``env.step(u)`` holds the
input ``u`` for one sample period, so an environment that exposes its time step (``dt``) must
step exactly that period. Gymnasium is optional
(``pip install 'intuitive-control[gym]'``) and imported only here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError, as_matrix
from .extras import import_extra
from .simulate import RunEnd, SimulationResult, sample_count, stage_name

__all__ = ["EnvironmentResult", "check_environment", "run_environment"]

_GYMNASIUM_STEP = "(observation, reward, terminated, truncated, info)"


@dataclass(kw_only=True)
class EnvironmentResult(SimulationResult):
    """A :class:`~.simulate.SimulationResult` of an environment run (``x`` and ``y`` are both
    the observations), with what the environment returned.

    Attributes
    ----------
    t, x, u, stage, y, K : ndarray
        As in :class:`~.simulate.SimulationResult`; ``x`` and ``y`` are the observations.
    reward : ndarray, shape (N,)
        Reward of the step that applied each sample's input; NaN for the last sample, whose
        input was not applied.
    ended : str
        Why the run ended: ``"terminated"`` or ``"truncated"`` (the environment's flags),
        ``"settled"`` (``settle_time`` after a final stage), ``"t_final"`` or ``"t_max"``.
    """

    reward: np.ndarray
    ended: str


def _time_step(env) -> float | None:
    for holder in (getattr(env, "unwrapped", env), env):
        dt = getattr(holder, "dt", None)
        if dt is not None:
            return float(dt)
    return None


def _check_box(space, attribute: str, size: int, what: str) -> None:
    spaces = import_extra("gymnasium.spaces", "Gymnasium", "gym", "a Gymnasium environment")
    if space is None:
        raise ConfigError(f"the environment has no {attribute}")
    if not isinstance(space, spaces.Box) or not np.issubdtype(space.dtype, np.floating):
        raise ConfigError(
            f"the environment's {attribute} is a {type(space).__name__} of {space.dtype}; a "
            f"continuous gymnasium.spaces.Box of shape ({size},) is needed"
        )
    if space.shape != (size,):
        raise ConfigError(
            f"the environment's {attribute} has shape {space.shape}; {size} {what} need shape "
            f"({size},)"
        )


def _check_spaces(env, n_states: int, n_inputs: int, sample_rate: float | None, limits) -> None:
    action = getattr(env, "action_space", None)
    _check_box(action, "action_space", n_inputs, "inputs")
    _check_box(getattr(env, "observation_space", None), "observation_space", n_states, "states")
    free = np.full(n_inputs, np.inf)
    lim = np.column_stack([-free, free]) if limits is None else as_matrix(limits, "input_limits")
    if np.any(lim[:, 0] < action.low) or np.any(lim[:, 1] > action.high):
        raise ConfigError(
            f"the action space bounds the inputs to low {action.low.tolist()}, high "
            f"{action.high.tolist()}: the controller's input_limits must lie within them "
            f"(they are {'none' if limits is None else lim.tolist()})"
        )
    dt = _time_step(env)
    if sample_rate is not None and dt is not None and abs(dt * sample_rate - 1.0) > 1e-9:
        raise ConfigError(
            f"the environment steps dt = {dt:g} s but the controller samples every "
            f"{1.0 / sample_rate:g} s: set the controller's sample_rate to {1.0 / dt:g} Hz"
        )


def _observation(obs, n_states: int) -> np.ndarray:
    y = np.asarray(obs, dtype=float)
    if y.shape != (n_states,):
        raise ConfigError(
            f"the environment observed shape {y.shape}; the controller needs the full state, "
            f"shape ({n_states},)"
        )
    return y


def _reset(env, seed: int, n_states: int) -> np.ndarray:
    out = env.reset(seed=seed)
    if not (isinstance(out, tuple) and len(out) == 2):
        raise ConfigError("env.reset(seed=...) must return (observation, info) (Gymnasium API)")
    return _observation(out[0], n_states)


def _step(env, u: np.ndarray, n_states: int) -> tuple[np.ndarray, float, str]:
    """``(observation, reward, ended)``: ``ended`` is ``""`` or the flag that was set."""
    out = env.step(np.asarray(u, dtype=env.action_space.dtype))
    if not (isinstance(out, tuple) and len(out) == 5):
        size = len(out) if isinstance(out, tuple) else "not a tuple of"
        raise ConfigError(f"env.step returned {size} values; Gymnasium returns {_GYMNASIUM_STEP}")
    obs, reward, terminated, truncated, _ = out
    ended = "terminated" if terminated else "truncated" if truncated else ""
    return _observation(obs, n_states), float(reward), ended


def check_environment(
    env,
    n_states: int,
    n_inputs: int,
    *,
    sample_rate: float | None = None,
    input_limits=None,
    seed: int = 0,
) -> None:
    """Raise a one-line :class:`ConfigError` unless a controller can run ``env``.

    Checks the action space (a floating-point ``Box`` of shape ``(n_inputs,)`` whose finite
    bounds contain ``input_limits``), the observation space (one of shape ``(n_states,)``),
    the time step against ``sample_rate``,
    and that ``env.reset(seed=seed)`` and one ``env.step`` with the rest input (zero, clipped to
    the action bounds) return what Gymnasium specifies, with observations of the full state.

    Parameters
    ----------
    env : gymnasium.Env
        The environment; it is reset and stepped once, so reset it again before use
        (:func:`run_environment` does).
    n_states : int
        The controller's number of states ``n``.
    n_inputs : int
        The controller's number of inputs ``m``.
    sample_rate : float, optional
        The controller's samples per second, compared with the environment's ``dt`` (of
        ``env.unwrapped`` or ``env``) when it has one.
    input_limits : array_like, shape (n_inputs, 2), optional
        The controller's ``[low, high]`` per input (its ``input_limits``); they must lie
        within finite bounds of the action space, so that the input the controller records
        is the one applied (``None``: unlimited, for an unbounded action space).
    seed : int
        Seed of the reset.
    """
    limits = (
        None if input_limits is None else as_matrix(input_limits, "input_limits", (n_inputs, 2))
    )
    _check_spaces(env, n_states, n_inputs, sample_rate, limits)
    _reset(env, seed, n_states)
    space = env.action_space
    _step(env, np.clip(np.zeros(n_inputs), space.low, space.high), n_states)


def run_environment(
    env,
    controller,
    *,
    seed: int,
    t_final: float | None = None,
    t_max: float = 120.0,
    settle_time: float = 2.0,
) -> EnvironmentResult:
    """Run ``controller`` on a Gymnasium environment from ``env.reset(seed=seed)``.

    At each sample ``t_k = k / sample_rate`` the controller takes the observation and its input
    is applied by one ``env.step``; the run ends when the environment terminates or truncates,
    or as :func:`~.simulate.simulate` ends one.

    Parameters
    ----------
    env : gymnasium.Env
        Continuous ``Box`` action space of shape ``(m,)``, full-state ``Box`` observation space
        of shape ``(n,)``, one step per sample period (checked against its ``dt`` when it has
        one).
    controller : HybridController
        Has ``n``, ``m``, ``settings.sample_rate``, ``input_limits`` (within finite bounds of
        the action space), ``step(t, y) -> u``, ``stage`` and ``gain``.
    seed : int
        Seed of ``env.reset``.
    t_final : float, optional
        Duration. When omitted the run ends ``settle_time`` seconds after the controller
        reaches a final stage, or at ``t_max``.
    t_max : float
        Longest run when ``t_final`` is omitted.
    settle_time : float
        Seconds run after the final stage is reached.

    Raises
    ------
    ConfigError
        One line naming what the environment lacks (see :func:`check_environment`).
    """
    n, m, sample_rate = controller.n, controller.m, controller.settings.sample_rate
    _check_spaces(env, n, m, sample_rate, controller.input_limits)
    n_max = sample_count(t_final, t_max, sample_rate)
    h = 1.0 / sample_rate
    end = RunEnd(t_final, settle_time, sample_rate)
    y = _reset(env, seed, n)
    Y, U, S, K, reward = [], [], [], [], []
    ended = ""
    for k in range(n_max + 1):
        u = np.asarray(controller.step(k * h, y), dtype=float)
        Y.append(y)
        U.append(u)
        S.append(stage_name(controller))
        K.append(controller.gain)
        if not ended and end.reached(k, S[-1]):
            ended = "settled"
        if ended or k == n_max:
            break
        y, r, ended = _step(env, u, n)
        reward.append(r)
    Y = np.array(Y)
    return EnvironmentResult(
        t=np.arange(len(Y)) * h,
        x=Y,
        u=np.array(U),
        stage=np.array(S, dtype=str),
        y=Y,
        K=np.array(K),
        reward=np.append(reward, np.nan),
        ended=ended or ("t_final" if t_final is not None else "t_max"),
    )
