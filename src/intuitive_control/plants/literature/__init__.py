"""Linearized plant models from the control literature: aircraft, helicopters, flexible
structures, engines, a distillation column and others.

Every model is the continuous-time pair ``(A, B)`` of ``dx/dt = A x + B u`` (the control input
``u`` only; disturbance inputs and outputs are left out), transcribed from the COMPleib
collection, which gives each model's original source:

    F. Leibfritz, "COMPleib: COnstrained Matrix-optimization Problem library -- a collection
    of test examples for nonlinear semidefinite programs, control system design and related
    problems", Technical report, Universitaet Trier, 2003; F. Leibfritz and W. Lipinski,
    "Description of the benchmark examples in COMPleib 1.0", Technical report, Universitaet
    Trier, 2003; data file ``COMPleib.m``, version 1.1 of 09.03.2005.

Each :class:`PublishedModel` carries its COMPleib name (``key``) and the original source that
COMPleib cites for it. The numbers are those of ``COMPleib.m`` digit for digit; the models that
COMPleib builds from parameters (EB1, CSE1, FS, and WEC1 entry by entry) are built here from
the same parameters.

Left out: models that COMPleib ships only as binary data files (among them the jet engines
JE1-JE3 and the helicopter HE6), discrete-time models (AC5, REA4, DIS5), models with a mode
no input reaches (the gust filters of AC7, AC8 and AC9) or nearly reaches (the automotive gas
turbine AGS: two subsystems share a mode near -0.216 and the same combination of the inputs,
PBH margin 1.9e-7), and the underwater-vehicle servo UWV, whose input gain of 99000 puts the
LQR closed loop of ``R = I`` near 3e5 rad/s, beyond any sample rate a run can have.
"""

from __future__ import annotations

from . import aircraft, processes, structures
from .model import PublishedModel

__all__ = ["PUBLISHED_MODELS", "PublishedModel", "published_model"]

#: The published models: aircraft and helicopters, flexible structures, processes and engines.
PUBLISHED_MODELS: tuple[PublishedModel, ...] = (
    *aircraft.MODELS,
    *structures.MODELS,
    *processes.MODELS,
)


def published_model(key: str) -> PublishedModel:
    """The model of :data:`PUBLISHED_MODELS` with COMPleib name ``key`` (any case).

    Parameters
    ----------
    key : str
        COMPleib name, e.g. ``"HE4"``.

    Raises
    ------
    KeyError
        When there is none.
    """
    for model in PUBLISHED_MODELS:
        if model.key.lower() == key.lower():
            return model
    raise KeyError(f"no published model {key!r}; known: {[m.key for m in PUBLISHED_MODELS]}")
