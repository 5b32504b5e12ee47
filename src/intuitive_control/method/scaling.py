"""Scales of the states and inputs, and the change of units that makes learning scale-free.

A plant written in other units, ``x' = Dx x`` and ``u' = Du u`` with positive diagonal
``Dx``, ``Du``, is the same plant: its ``P`` becomes ``Dx^-1 P Dx^-1``, its ``A``
``Dx A Dx^-1``, and a regression, a rank test or a relative misfit formed in its units weighs
the states by their units. The learning steps that compare matrices as a whole (the Kronecker
least squares of identification, validation's misfit on fresh windows) therefore work in the
coordinates ``x~ = Sx^-1 x``, ``u~ = Su^-1 u``, where ``Sx`` holds the states' RMS over the
windows and ``Su`` the inputs' scales that the cost's ``R`` states (:meth:`Scales.measured`),
and report in the user's units. Both follow any change of units (``Sx' = Dx Sx``,
``Su' = Du Su``), so the scaled coordinates, and every decision taken in them, are the same in
every set of units up to rounding. Tests on a cost matrix alone (its sign, the settling of an
iteration, its relative standard error) are taken where it has a unit diagonal
(:func:`equilibrated`).

With ``Sx = diag(sx)`` and ``Su = diag(su)``::

    P~ = Sx P Sx     Q~ = Sx Q Sx     R~ = Su R Su
    A~ = Sx^-1 A Sx  B~ = Sx^-1 B Su  K~ = Su^-1 K Sx

and the Riccati equation, ``K = R^-1 B'P`` and the windows' identities hold in the scaled
coordinates as they do in the user's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .identify import Identification, identify
from .windows import WindowData

__all__ = ["Scales", "equilibrated", "identify_scaled"]


def _positive(s: np.ndarray) -> np.ndarray:
    """``s`` with every entry that is not finite and positive replaced by 1."""
    s = np.asarray(s, dtype=float)
    return np.where(np.isfinite(s) & (s > 0), s, 1.0)


def equilibrated(M: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``D^-1/2 M D^-1/2`` with ``D = |diag(P)|`` (an entry of ``D`` that is zero or not
    finite counts as 1): ``M`` in the coordinates where the cost matrix ``P`` has a unit
    diagonal, which a change of units does not move. Norms, signs and ratios of cost
    matrices (and of their errors) are taken there.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        A cost matrix, a difference of two, or their entries' standard errors.
    P : ndarray, shape (n, n)
        The cost matrix whose diagonal sets the coordinates.
    """
    r = 1.0 / np.sqrt(_positive(np.abs(np.diag(P))))
    return M * np.outer(r, r)


@dataclass(frozen=True)
class Scales:
    """Scales of the states and the inputs (the diagonals of ``Sx`` and ``Su``).

    Parameters
    ----------
    state : ndarray, shape (n,)
        Positive scale of each state.
    input : ndarray, shape (m,)
        Positive scale of each input.
    """

    state: np.ndarray
    input: np.ndarray

    @classmethod
    def measured(cls, data: WindowData, R: np.ndarray | None = None) -> Scales:
        """Each state's RMS over the windows; each input's ``1 / sqrt(R_kk)`` of the first
        weight pair's ``R`` (ones without it).

        Both follow a change of units (``x' = Dx x``, ``u' = Du u`` give ``Dx sx`` and, with
        ``R' = Du^-1 R Du^-1``, ``Du su``). The states' scales are measured (the controller's
        windows, never the truth). The inputs' are the user's: an input that the gain hardly
        uses shows an RMS far below its cost's scale (scaled case 40: ``1.4e-8`` where
        ``R_11 = 6e-6`` says about ``400``), and ``R`` scaled by such an RMS has a condition
        number of ``1e20`` that no Riccati solver takes. Where only ``Sx`` matters (rank
        tests of column-scaled regressions) ``R`` may be left out. A scale that is zero or
        not finite is 1.

        Parameters
        ----------
        data : WindowData
            Recorded windows (their own equations).
        R : ndarray, shape (m, m), optional
            The first weight pair's input weight.
        """
        Ixx = np.asarray(data.Ixx)
        length = max(float(data.n_windows) * float(data.window), np.finfo(float).tiny)
        sx = _positive(np.sqrt(np.abs(np.einsum("lii->i", Ixx)) / length))
        m = data.Iux.shape[1]
        su = np.ones(m) if R is None else _positive(1.0 / np.sqrt(np.abs(np.diag(R))))
        return cls(sx, su)

    @property
    def _quadratic(self) -> np.ndarray:
        """``sx_i sx_j`` for the reduced coordinates ``i <= j``."""
        iu = np.triu_indices(len(self.state))
        return self.state[iu[0]] * self.state[iu[1]]

    def data(self, data: WindowData) -> WindowData:
        """The windows in the scaled coordinates (rows and noise covariance alike).

        Parameters
        ----------
        data : WindowData
            Windows in the user's units.
        """
        sx, su = self.state, self.input
        xx, ux = np.outer(sx, sx), np.outer(su, sx)
        moments = None
        if data.moments is not None:
            Mxx, Mux, Mx, Mu = data.moments
            moments = (Mxx / xx, Mux / ux, Mx / sx, Mu / su)
        return replace(
            data,
            dxx=data.dxx / self._quadratic,
            Ixx=data.Ixx / xx,
            Iux=data.Iux / ux,
            dx=data.dx / sx,
            Ix=data.Ix / sx,
            Iu=data.Iu / su,
            noise=data.noise / xx,
            moments=moments,
        )

    def cost(self, P: np.ndarray) -> np.ndarray:
        """``Sx P Sx`` (a cost matrix, a state weight, or their entries' standard errors).

        Parameters
        ----------
        P : ndarray, shape (n, n)
            In the user's units.
        """
        return P * np.outer(self.state, self.state)

    def input_weight(self, R: np.ndarray) -> np.ndarray:
        """``Su R Su``.

        Parameters
        ----------
        R : ndarray, shape (m, m)
            Input weight in the user's units.
        """
        return R * np.outer(self.input, self.input)

    def gain(self, K: np.ndarray) -> np.ndarray:
        """``Su^-1 K Sx``.

        Parameters
        ----------
        K : ndarray, shape (m, n)
            Gain in the user's units.
        """
        return K * self.state[None, :] / self.input[:, None]

    def state_matrix(self, A: np.ndarray, *, back: bool = False) -> np.ndarray:
        """``Sx^-1 A Sx`` (``back``: ``Sx A Sx^-1``, from the scaled coordinates).

        Parameters
        ----------
        A : ndarray, shape (n, n)
            State matrix (or its entries' standard errors).
        back : bool
            Map a scaled matrix to the user's units.
        """
        ratio = self.state[None, :] / self.state[:, None]
        return A / ratio if back else A * ratio

    def input_matrix(self, B: np.ndarray, *, back: bool = False) -> np.ndarray:
        """``Sx^-1 B Su`` (``back``: ``Sx B Su^-1``, from the scaled coordinates).

        Parameters
        ----------
        B : ndarray, shape (n, m)
            Input matrix (or its entries' standard errors).
        back : bool
            Map a scaled matrix to the user's units.
        """
        ratio = self.input[None, :] / self.state[:, None]
        return B / ratio if back else B * ratio


def identify_scaled(
    learned: tuple,
    scales: Scales,
    *,
    B: np.ndarray | None = None,
    A: np.ndarray | None = None,
    shift: float = 0.0,
) -> Identification:
    """:func:`~.identify.identify` in the scaled coordinates, reported in the user's units.

    Its rank test and least squares weigh every state alike, whatever the units: ``rank(H)``
    of ``P`` in units spread over ``1e5`` counted singular values of ``1e-10`` of the largest
    as zero, a rank that a change of units gives and takes.

    Parameters
    ----------
    learned : tuple
        ``(P_list, K_list, Q_list, R_list)`` in the user's units.
    scales : Scales
        The coordinates to identify in.
    B, A : ndarray, optional
        The known input and state matrices, as for :func:`~.identify.identify`.
    shift : float
        The phases' worst-case shift, as for :func:`~.identify.identify`.
    """
    P_list, K_list, Q_list, R_list = learned
    ident = identify(
        [scales.cost(P) for P in P_list],
        [scales.gain(K) for K in K_list],
        [scales.cost(Q) for Q in Q_list],
        [scales.input_weight(R) for R in R_list],
        B=None if B is None else scales.input_matrix(B),
        A=None if A is None else scales.state_matrix(A),
        shift=shift,
    )
    unshifted = ident.A_unshifted
    return replace(
        ident,
        A=np.asarray(A, dtype=float) if A is not None else scales.state_matrix(ident.A, back=True),
        B=np.asarray(B, dtype=float) if B is not None else scales.input_matrix(ident.B, back=True),
        A_unshifted=None if unshifted is None else scales.state_matrix(unshifted, back=True),
    )
