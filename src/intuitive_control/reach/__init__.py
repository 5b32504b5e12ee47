"""Forward reachable sets and reach tubes of linear plants.

Two independent computations of the set of states that ``xdot = A x + B u`` can reach from an
initial set ``X0`` (a ball or a box, :mod:`.sets`) with the input in a box ``U`` during
``[0, T]``:

* **Hamilton-Jacobi level sets** (:func:`hj_reach_tube`, :mod:`.hj`), solved on a grid
  (:mod:`.grid`) with ``hj_reachability`` (JAX on CPU, :mod:`.dynamics`). The value function
  starts as a level-set function of ``X0`` and follows ``dV/dt = -max(H, 0)`` with
  ``H = max_u grad(V)'(A x + B u)``, so ``{V <= 0}`` grows into the tube
  ``union over s <= T of X(s)``; the optimal input is bang-bang.
* **The exact reference** (:class:`ExactReach`, :mod:`.exact`), NumPy/SciPy only: the support
  function of ``X(t) = e^{At} X0 (+) int_0^t e^{As} B U ds`` (:mod:`.support`: piecewise-
  quadratic interpolation of ``e^{As} B``, integrated exactly), and membership and signed
  distance of arbitrary points to ``X(t)`` and to the tube (:mod:`.directions`,
  :mod:`.distance`).

:func:`compare_models` (:mod:`.compare`) computes the tubes of a true and an identified model
on one grid, their volumes (:mod:`.volume`) and percentage difference, and the HJ error
against the exact reference; :func:`plot_reach` (:mod:`.plots`) draws the figures and
:func:`save_result` / :func:`load_result` (:mod:`.io`) store them. Settings live in
:class:`ReachSettings` (:mod:`.settings`). JAX, ``hj_reachability`` and scikit-image are
optional (``pip install 'intuitive-control[reach]'``) and imported only when needed.

Sign and time conventions (checked on ``A = 0, B = I``, where the tube is the Minkowski sum of
the initial ball and ``T U``): ``hj_reachability`` integrates ``V <- V - dt * post(H)`` forward
in time, so the growing tube needs ``post(H) = max(H, 0)`` with the control maximizing ``H``.
The helperOC form ``min(H, 0)`` belongs to the negated Hamiltonian of backward solves; used
literally with a forward solve it leaves the initial set unchanged.
"""

from .compare import compare_hj_exact, compare_models
from .dynamics import INSTALL_HINT
from .exact import ExactReach
from .grid import GridSpec, axis_speeds, estimate_hj_bytes, fit_grid
from .hj import HJTube, hj_reach_tube
from .io import load_result, save_result
from .plots import plot_reach
from .sets import Ball, Box, initial_set_from_dict
from .settings import ACCURACIES, DISSIPATIONS, LAYOUTS, ReachSettings
from .volume import generalized_volume, volume_difference_percent

__all__ = [
    "ACCURACIES",
    "DISSIPATIONS",
    "INSTALL_HINT",
    "LAYOUTS",
    "Ball",
    "Box",
    "ExactReach",
    "GridSpec",
    "HJTube",
    "ReachSettings",
    "compare_hj_exact",
    "compare_models",
    "estimate_hj_bytes",
    "axis_speeds",
    "fit_grid",
    "generalized_volume",
    "hj_reach_tube",
    "initial_set_from_dict",
    "load_result",
    "plot_reach",
    "save_result",
    "volume_difference_percent",
]
