"""python-control state-space models: a continuous ``control.StateSpace`` as a plant, and the
identified model as one.

python-control is optional (``pip install 'intuitive-control[control]'``) and imported only
here, when a model is converted; the identified matrices are always on
``controller.identification`` as arrays.
"""

from __future__ import annotations

import numpy as np

from ..checks import ConfigError
from ..plants.linear import LinearPlant
from .extras import import_extra

__all__ = ["identified_statespace", "plant_from_statespace", "to_statespace"]


def plant_from_statespace(system) -> LinearPlant:
    """The plant ``xdot = A x + B u`` of a continuous ``control.StateSpace`` that outputs its
    state.

    Parameters
    ----------
    system : control.StateSpace
        Continuous-time (``dt = 0``, or ``None``: unspecified), with ``C = I`` and ``D = 0``
        (the controller is given the full state).

    Raises
    ------
    ConfigError
        For a discrete-time system, or one whose output is not its state.

    Notes
    -----
    The plant is not checked for stabilizability (that is the controller's concern); it is
    linear, so :func:`~.simulate.simulate` integrates it exactly.
    """
    if not system.isctime():
        raise ConfigError(
            f"the control.StateSpace is discrete-time (dt = {system.dt}); a continuous-time one "
            "(dt = 0) is needed"
        )
    n = system.nstates
    C, D = np.asarray(system.C, dtype=float), np.asarray(system.D, dtype=float)
    if C.shape != (n, n) or not np.array_equal(C, np.eye(n)):
        raise ConfigError(
            f"the control.StateSpace must output its full state (C = I, {n}x{n}); its C is "
            f"{C.shape[0]}x{C.shape[1]}{'' if C.shape != (n, n) else ' and not the identity'}"
        )
    if np.any(D != 0):
        raise ConfigError("the control.StateSpace must have D = 0 (its output is its state)")
    return LinearPlant(system.A, system.B, name=f"control.StateSpace {system.name}", check=False)


def to_statespace(A, B):
    """``control.StateSpace(A, B, I, 0)``: the model ``xdot = A x + B u`` with its state as
    output.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.

    Raises
    ------
    ConfigError
        On wrong shapes or entries, or when python-control is not installed.
    """
    control = import_extra("control", "python-control", "control", "a control.StateSpace")
    model = LinearPlant(A, B, check=False)  # checks the shapes and entries
    n, m = model.n_states, model.n_inputs
    return control.ss(model.A, model.B, np.eye(n), np.zeros((n, m)))


def identified_statespace(controller, *, verified: bool = True):
    """The controller's identified model as a ``control.StateSpace(A, B, I, 0)``.

    Parameters
    ----------
    controller : HybridController
        A controller that has identified its plant (``controller.identification``, whose
        ``A`` and ``B`` arrays are the same model without python-control).
    verified : bool
        Require the outcome ``identified`` (a model that passed validation on fresh data);
        ``False`` also returns an ``unverified`` model.

    Returns
    -------
    control.StateSpace
        The continuous model ``(A_hat, B_hat, I, 0)``: the full state is the output.

    Raises
    ------
    ConfigError
        When there is no identified model (or, with ``verified``, no verified one), or
        python-control is not installed.
    """
    ident = controller.identification
    if ident is None or (verified and controller.outcome != "identified"):
        raise ConfigError(
            f"the controller has no {'verified ' if verified else ''}identified model "
            f"(outcome: {controller.outcome})"
        )
    return to_statespace(ident.A, ident.B)
