"""Input checks shared by every module.

Every public constructor funnels its matrices through these helpers so that bad input fails
early with one readable sentence (a :class:`ConfigError`) instead of a NumPy traceback or a
silently wrong answer deep inside a simulation.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ConfigError",
    "as_matrix",
    "as_vector",
    "check_hurwitz",
    "check_input_limits",
    "check_positive_definite",
    "check_positive_semidefinite",
    "check_stabilizable",
    "equilibrate",
    "pbh_singular_values",
    "symmetric_part_error",
    "unmoved_modes",
]


class ConfigError(ValueError):
    """A setting, matrix or file that the library cannot work with.

    The message is a single sentence meant for the user; the command-line interface prints it
    without a traceback.
    """


def as_matrix(value, name: str, shape: tuple[int | None, int | None] | None = None) -> np.ndarray:
    """Return ``value`` as a finite 2-D float array, or raise :class:`ConfigError`.

    Parameters
    ----------
    value : array_like
        Nested lists, an array, or a scalar (taken as a 1 x 1 matrix).
    name : str
        Name used in the error message.
    shape : tuple of (int or None), optional
        Required shape; ``None`` in a position accepts any size there.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a matrix of numbers ({exc})") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        raise ConfigError(f"{name} must be a 2-D matrix, got an array with {arr.ndim} dimensions")
    if arr.size == 0:
        raise ConfigError(f"{name} must not be empty")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} contains NaN or infinite entries")
    if shape is not None:
        for axis, (want, got) in enumerate(zip(shape, arr.shape, strict=True)):
            if want is not None and want != got:
                raise ConfigError(
                    f"{name} has shape {arr.shape[0]}x{arr.shape[1]}, expected "
                    f"{_fmt_shape(shape, arr.shape)} (axis {axis} must be {want})"
                )
    return arr


def as_vector(value, name: str, size: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite 1-D float array of the given size.

    Parameters
    ----------
    value : array_like
        A scalar, list or array.
    name : str
        Name used in the error message.
    size : int, optional
        Required number of entries.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a vector of numbers ({exc})") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim == 2 and 1 in arr.shape:
        arr = arr.reshape(-1)
    if arr.ndim != 1:
        raise ConfigError(f"{name} must be a vector, got an array of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} contains NaN or infinite entries")
    if size is not None and arr.size != size:
        raise ConfigError(f"{name} has {arr.size} entries, expected {size}")
    return arr


def _fmt_shape(shape, got) -> str:
    return "x".join(str(w if w is not None else g) for w, g in zip(shape, got, strict=True))


def symmetric_part_error(M: np.ndarray) -> float:
    """Relative size of the skew-symmetric part of ``M``.

    Parameters
    ----------
    M : ndarray
        Square matrix.
    """
    scale = max(np.linalg.norm(M), np.finfo(float).tiny)
    return float(np.linalg.norm(M - M.T) / scale)


def check_positive_semidefinite(M: np.ndarray, name: str, *, tol: float = 1e-10) -> np.ndarray:
    """Raise unless ``M`` is symmetric positive semidefinite; return its symmetric part.

    Parameters
    ----------
    M : ndarray
        Matrix to check.
    name : str
        Name used in the error message.
    tol : float
        Relative tolerance on negative eigenvalues.
    """
    if M.shape[0] != M.shape[1]:
        raise ConfigError(f"{name} must be square, got {M.shape[0]}x{M.shape[1]}")
    if symmetric_part_error(M) > 1e-9:
        raise ConfigError(f"{name} must be symmetric")
    S = 0.5 * (M + M.T)
    lam = np.linalg.eigvalsh(S)
    if lam.min() < -tol * max(1.0, abs(lam).max()):
        raise ConfigError(
            f"{name} must be positive semidefinite (smallest eigenvalue {lam.min():.3g})"
        )
    return S


def check_positive_definite(M: np.ndarray, name: str) -> np.ndarray:
    """Raise unless ``M`` is symmetric positive definite; return its symmetric part.

    Parameters
    ----------
    M : ndarray
        Matrix to check.
    name : str
        Name used in the error message.
    """
    if M.shape[0] != M.shape[1]:
        raise ConfigError(f"{name} must be square, got {M.shape[0]}x{M.shape[1]}")
    if symmetric_part_error(M) > 1e-9:
        raise ConfigError(f"{name} must be symmetric")
    S = 0.5 * (M + M.T)
    lam = np.linalg.eigvalsh(S)
    if lam.min() <= 1e-12 * max(1.0, abs(lam).max()):
        raise ConfigError(f"{name} must be positive definite (smallest eigenvalue {lam.min():.3g})")
    return S


def check_hurwitz(M: np.ndarray, name: str) -> None:
    """Raise unless every eigenvalue of ``M`` has a negative real part.

    Parameters
    ----------
    M : ndarray
        Square matrix.
    name : str
        Name used in the error message.
    """
    lam = np.linalg.eigvals(M)
    worst = lam.real.max()
    if worst >= 0:
        raise ConfigError(
            f"{name} must be Hurwitz (all eigenvalues in the open left half-plane); "
            f"its largest real part is {worst:.4g}"
        )


def pbh_singular_values(A: np.ndarray, B: np.ndarray, eigenvalues=None) -> np.ndarray:
    """Smallest singular value of ``[lambda I - A, B]`` at each eigenvalue (the PBH test).

    Parameters
    ----------
    A, B : ndarray
        State and input matrices.
    eigenvalues : array_like, optional
        The eigenvalues of ``A`` to test (all of them by default).

    Notes
    -----
    Zero means a mode that no input moves.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    lams = np.linalg.eigvals(A) if eigenvalues is None else np.asarray(eigenvalues)
    out = [
        np.linalg.svd(np.hstack([lam * np.eye(n) - A, B.astype(complex)]), compute_uv=False)[-1]
        for lam in lams
    ]
    return np.array(out, dtype=float)


def equilibrate(M: np.ndarray, *, sweeps: int = 60) -> np.ndarray:
    """``M`` with its rows and columns scaled to unit largest magnitude (Ruiz's iteration).

    Parameters
    ----------
    M : ndarray
        Real or complex matrix; zero rows and columns stay zero.
    sweeps : int
        Number of sweeps; each halves (in logarithm) what is left of any row or column
        scaling, so 60 sweeps reduce a factor of 1e300 to rounding.

    Notes
    -----
    The result of ``D1 @ M @ D2`` for positive diagonal ``D1``, ``D2`` is that of ``M``: a
    rank decision on the equilibrated matrix does not depend on the units of its rows and
    columns. Scale factors are powers of two, so scaling adds no rounding.
    """
    E = np.array(M, dtype=complex if np.iscomplexobj(M) else float)
    for _ in range(int(sweeps)):
        mag = np.abs(E)
        rows, cols = mag.max(axis=1), mag.max(axis=0)
        if np.all((rows == 0) | (rows == 1)) and np.all((cols == 0) | (cols == 1)):
            break
        E /= _power_of_two(np.sqrt(rows))[:, None]
        E /= _power_of_two(np.sqrt(np.abs(E).max(axis=0)))[None, :]
    return E


def _power_of_two(x: np.ndarray) -> np.ndarray:
    """The power of two nearest ``x`` (in logarithm); 1 where ``x`` is zero."""
    out = np.ones_like(x)
    pos = x > 0
    out[pos] = np.exp2(np.round(np.log2(x[pos])))
    return out


STABILIZABLE_TOL = 1e-9
"""Relative PBH singular value (of the equilibrated pencil) below which a mode is not moved."""


def unmoved_modes(A: np.ndarray, B: np.ndarray, *, tol: float = STABILIZABLE_TOL) -> np.ndarray:
    """The eigenvalues of ``A`` in the closed right half-plane that no input moves.

    Parameters
    ----------
    A, B : ndarray
        State and input matrices.
    tol : float
        Relative tolerance of the rank decisions.

    Notes
    -----
    Scale-free: a change of units of the states (``A -> D^-1 A D``, ``B -> D^-1 B``), of the
    inputs (``B -> B E``) or of time (``A, B -> A / tau, B / tau``) leaves the answer as it
    is. A mode counts as unstable when its real part is at least ``-tol`` times the spectral
    radius; it is moved when ``[lambda I - A, B]``, equilibrated (:func:`equilibrate`), has
    its smallest singular value above ``tol`` times its largest (the PBH test on the pencil
    in units where every row and column has the same largest entry).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n = A.shape[0]
    lams = np.linalg.eigvals(A)
    radius = float(np.abs(lams).max())
    out = []
    for lam in lams[lams.real >= -tol * radius]:
        sv = np.linalg.svd(
            equilibrate(np.hstack([lam * np.eye(n) - A, B.astype(complex)])), compute_uv=False
        )
        if sv[-1] <= tol * sv[0]:
            out.append(lam)
    return np.array(out, dtype=complex)


def check_stabilizable(A: np.ndarray, B: np.ndarray, name: str = "(A, B)") -> None:
    """Raise unless every unstable mode of ``A`` is controllable through ``B`` (PBH test).

    Parameters
    ----------
    A, B : ndarray
        State and input matrices.
    name : str
        Name of the pair used in the error message.

    Notes
    -----
    The decision does not depend on the units of states, inputs or time
    (:func:`unmoved_modes`).
    """
    with np.errstate(over="ignore"):
        scale = max(np.linalg.norm(A), np.linalg.norm(B), 1.0)
    if not np.isfinite(scale):
        raise ConfigError(f"the entries of {name} are too large to work with (norm overflows)")
    unmoved = unmoved_modes(A, B)
    if unmoved.size:
        raise ConfigError(
            f"the pair {name} is not stabilizable: the mode at {unmoved[0]:.4g} cannot be "
            "moved by any input"
        )


def check_input_limits(value, name: str, m: int) -> np.ndarray:
    """``value`` as an ``(m, 2)`` array of ``[low, high]`` rows that hold ``u = 0``.

    Parameters
    ----------
    value : array_like
        One ``[low, high]`` row per input.
    name : str
        Name used in the error message.
    m : int
        Number of inputs.
    """
    lim = as_matrix(value, name, (m, 2))
    if np.any(lim[:, 0] >= lim[:, 1]):
        raise ConfigError(f"{name}: each row is [low, high] with low < high")
    if np.any((lim[:, 0] > 0) | (lim[:, 1] < 0)):
        raise ConfigError(f"{name} must hold u = 0 (low <= 0 <= high in every row)")
    return lim
