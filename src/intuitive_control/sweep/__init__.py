"""Sweeps: repeated seeded experiments over a grid of settings, in parallel and resumable."""

from .core import *  # noqa: F403
from .core import __all__  # noqa: F401
