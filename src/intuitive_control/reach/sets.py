"""Initial sets of a reach tube: a Euclidean ball or an axis-aligned box."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..checks import ConfigError
from ..config.fields import check_keys, value

__all__ = ["Ball", "Box", "checked_value", "float_tuple", "initial_set_from_dict"]


def float_tuple(values, name: str, size: int | None = None) -> tuple[float, ...]:
    """``values`` as a tuple of finite floats, or a one-line :class:`ConfigError`.

    Parameters
    ----------
    values : array_like
        A number or a sequence of numbers.
    name : str
        Name used in the error message.
    size : int, optional
        Required number of entries.
    """
    try:
        arr = np.asarray(values, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a sequence of numbers, got {values!r}") from exc
    if size is not None and arr.size != size:
        raise ConfigError(f"{name} must have {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be finite, got {arr.tolist()}")
    return tuple(float(v) for v in arr)


def checked_value(raw, kind: str, key: str, **bounds):
    """:func:`intuitive_control.config.fields.value` that also takes NumPy scalars.

    Parameters
    ----------
    raw : object
        The value.
    kind : str
        ``"bool"``, ``"str"``, ``"int"`` or ``"float"``.
    key : str
        Name of the value in messages.
    **bounds
        ``low``, ``high`` and ``low_open`` of ``value``.
    """
    return value(raw.item() if isinstance(raw, np.generic) else raw, kind, key, **bounds)


@dataclass(frozen=True)
class Ball:
    """Euclidean ball ``{x : |x - center| <= radius}``.

    Parameters
    ----------
    center : sequence of float, optional
        Center; ``None`` (default) means the origin of whatever dimension the plant has.
    radius : float, optional
        Radius, > 0 (default 1).

    Raises
    ------
    ConfigError
        If the radius is not a positive finite number or the center is not finite.
    """

    center: tuple[float, ...] | None = None
    radius: float = 1.0

    def __post_init__(self):
        radius = checked_value(self.radius, "float", "initial ball radius", low=0, low_open=True)
        object.__setattr__(self, "radius", radius)
        if self.center is not None:
            object.__setattr__(self, "center", float_tuple(self.center, "initial ball center"))

    def resolved(self, n: int) -> Ball:
        """The same ball with an explicit center of dimension ``n``.

        Parameters
        ----------
        n : int
            Number of states of the plant.
        """
        if self.center is None:
            return Ball((0.0,) * n, self.radius)
        if len(self.center) != n:
            raise ConfigError(
                f"initial ball center has {len(self.center)} entries but the plant has {n} states"
            )
        return self

    def to_dict(self) -> dict:
        """Plain-data form (``{"type": "ball", "center": ..., "radius": ...}``)."""
        return {"type": "ball", "center": self.center, "radius": self.radius}


@dataclass(frozen=True)
class Box:
    """Axis-aligned box ``{x : lo <= x <= hi}`` with ``lo < hi`` in every coordinate.

    Parameters
    ----------
    lo, hi : sequence of float
        Lower and upper corners.

    Raises
    ------
    ConfigError
        If ``lo`` and ``hi`` differ in length, are not finite, or ``lo >= hi`` somewhere.
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def __post_init__(self):
        lo = float_tuple(self.lo, "initial box lo")
        hi = float_tuple(self.hi, "initial box hi")
        if len(lo) != len(hi):
            raise ConfigError(f"initial box lo has {len(lo)} entries but hi has {len(hi)}")
        bad = [i for i in range(len(lo)) if not lo[i] < hi[i]]
        if bad:
            i = bad[0]
            raise ConfigError(
                f"initial box needs lo < hi in every coordinate; coordinate {i} has "
                f"lo={lo[i]} >= hi={hi[i]}"
            )
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    def resolved(self, n: int) -> Box:
        """Check the dimension against ``n`` and return ``self``.

        Parameters
        ----------
        n : int
            Number of states of the plant.
        """
        if len(self.lo) != n:
            raise ConfigError(f"initial box has {len(self.lo)} coordinates but the plant has {n}")
        return self

    @property
    def center(self) -> tuple[float, ...]:
        """Midpoint of the box."""
        return tuple((a + b) / 2 for a, b in zip(self.lo, self.hi, strict=True))

    def to_dict(self) -> dict:
        """Plain-data form (``{"type": "box", "lo": ..., "hi": ...}``)."""
        return {"type": "box", "lo": self.lo, "hi": self.hi}


def initial_set_from_dict(data: Mapping) -> Ball | Box:
    """Build a :class:`Ball` or :class:`Box` from the plain data of ``to_dict``.

    Parameters
    ----------
    data : mapping
        ``{"type": "ball", "center": ..., "radius": ...}`` or ``{"type": "box", "lo", "hi"}``.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"initial_set must be a mapping with a 'type', got {data!r}")
    kind = str(data.get("type", "ball")).lower()
    if kind == "ball":
        check_keys(data, ("type", "center", "radius"), "initial_set")
        return Ball(data.get("center"), data.get("radius", 1.0))
    if kind == "box":
        check_keys(data, ("type", "lo", "hi"), "initial_set")
        if "lo" not in data or "hi" not in data:
            raise ConfigError("initial_set of type 'box' needs both 'lo' and 'hi'")
        return Box(data["lo"], data["hi"])
    raise ConfigError(f"initial_set type must be 'ball' or 'box', got {kind!r}")
