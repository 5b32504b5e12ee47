"""Reach tubes: Hamilton-Jacobi level sets and an exact support-function reference."""

from .core import *  # noqa: F403
from .core import __all__  # noqa: F401
