"""Optional dependencies (the package's extras), imported only where they are used."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..checks import ConfigError

__all__ = ["import_extra"]


def import_extra(module: str, package: str, extra: str, purpose: str) -> ModuleType:
    """Import ``module``, or raise a one-line :class:`ConfigError` with the install command.

    Parameters
    ----------
    module : str
        Dotted name of the module to import (``"control"``, ``"gymnasium.spaces"``).
    package : str
        The distribution that provides it, for the message (``"python-control"``).
    extra : str
        The extra of ``intuitive-control`` that installs it (``"control"``, ``"gym"``).
    purpose : str
        What needs it, for the message (``"a control.StateSpace of the identified model"``).
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise ConfigError(
            f"{purpose} needs {package}, which is not installed: "
            f"pip install 'intuitive-control[{extra}]'"
        ) from None
