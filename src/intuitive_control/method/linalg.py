"""Linear algebra the regressions share."""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["lyapunov_operator", "thin_svd"]


def thin_svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``U, s, Vt`` of the thin singular value decomposition of ``A``.

    LAPACK's divide-and-conquer driver (what :func:`numpy.linalg.svd` calls) can fail to
    converge on finite, merely ill-conditioned matrices: one regression of the diesel engine
    of ``benchmarks/bench_noise.py`` (1219 x 33, condition about 2e7) stopped a run that
    way. The slower QR-iteration driver then answers.

    Parameters
    ----------
    A : ndarray, shape (k, p)
        The matrix.
    """
    try:
        return np.linalg.svd(A, full_matrices=False)
    except np.linalg.LinAlgError:
        return scipy.linalg.svd(A, full_matrices=False, lapack_driver="gesvd")


def lyapunov_operator(Ac: np.ndarray) -> np.ndarray:
    """The matrix of ``X -> Ac'X + X Ac`` on ``vec X``: the Kronecker sum
    ``I kron Ac' + Ac' kron I``, the same for row- and column-major ``vec``.

    Parameters
    ----------
    Ac : ndarray, shape (n, n)
        The closed-loop matrix.
    """
    eye = np.eye(Ac.shape[0])
    return np.kron(eye, Ac.T) + np.kron(Ac.T, eye)
