"""The validation stage: fresh windows collected under a stabilizing gain, then the test.

:class:`ValidateStage` runs on the sampling path: it records fresh windows, decides in a
solve when they are enough (clean: the fresh regression determines ``A`` and ``B``; noisy:
their fresh estimates are precise enough), and hands them to
:func:`~.validate.validate_model`.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np

from .estimate import integral_least_squares
from .recorder import WindowRecorder, fresh_factor
from .validate import FRESH_RATIO, ROWS_PER_REGRESSOR, estimate_relative_se, full_estimate
from .windows import WindowData

__all__ = ["ValidateStage"]


class ValidateStage:
    """Collect fresh windows under a stabilizing gain plus exploration, then validate.

    Parameters
    ----------
    recorder : WindowRecorder
        Fresh recorder (its hold fixes the input blocks), started at the first sample.
    n_windows : int
        Windows to collect.
    K : ndarray, shape (m, n)
        The gain applied while collecting (that of the most informative phase,
        :func:`~intuitive_control.method.conclude.most_informative_phase`).
    tol : float
        Validation tolerance; with noisy samples collection goes on until the relative
        standard errors of the fresh estimates of ``A`` and of ``B`` are a third of it, with
        clean ones until the fresh regression determines them (:func:`~.validate.is_determined`).
    max_windows : int
        Most windows to collect.
    model_se : float
        The larger relative standard error (Frobenius norm) of the model's ``A`` and ``B``;
        noisy samples are collected until the fresh ones are within
        ``max(tol / 3, FRESH_RATIO * model_se)``.
    """

    def __init__(
        self,
        recorder: WindowRecorder,
        n_windows: int,
        K: np.ndarray,
        *,
        tol: float = 1e-2,
        max_windows: int = 5000,
        model_se: float = 0.0,
    ):
        self.recorder = recorder
        self.n_windows = n_windows
        self.K = K
        self.tol = tol
        self.max_windows = max_windows
        self.target = max(tol / 3.0, FRESH_RATIO * model_se)
        self._next_check = n_windows

    def input(self, t: float, x: np.ndarray, exploration: np.ndarray) -> np.ndarray | None:
        """``-K x + exploration`` at the start of an input block, ``None`` inside one.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        exploration : ndarray
            Exploration input at ``t``.
        """
        return -self.K.dot(x) + exploration if self.recorder.block_start else None

    def add(self, t: float, x: np.ndarray, u_held: np.ndarray) -> bool:
        """Record the sample; ``True`` when a window closed and :meth:`decide` is due.

        Parameters
        ----------
        t : float
            Sample time.
        x : ndarray
            Measured state.
        u_held : ndarray
            Input applied since the previous sample.
        """
        closed = self.recorder.add(t, x, u_held)
        return closed and self.recorder.n_windows >= self._next_check

    def decide(self) -> Callable[[], tuple[WindowData | None, int]]:
        """The windows closed so far once they are enough (else ``None``), as a solve.

        The returned function may run in another thread or, pickled, in another process while
        samples keep arriving: it is a method of a copy of the stage that reads a frozen view
        of the recorder. It answers ``(data, next_check)``; hand ``next_check`` to
        :meth:`decided` when the answer is used.
        """
        snapshot = copy.copy(self)
        snapshot.recorder = self.recorder.frozen()
        return snapshot._decide

    def decided(self, next_check: int) -> None:
        """Check again once ``next_check`` windows are closed (from :meth:`decide`'s answer).

        Parameters
        ----------
        next_check : int
            Window count.
        """
        self._next_check = next_check

    def _decide(self) -> tuple[WindowData | None, int]:
        recorder = self.recorder
        n, data = recorder.n_windows, recorder.data()
        if n < self.max_windows and not data.noisy:
            # clean samples: collect until the fresh regression determines A and B
            if full_estimate(data, fresh_factor(recorder)) is None:
                return None, int(np.ceil(1.25 * n))
        elif n < self.max_windows:
            # noisy samples: collect until the fresh estimates of A and of B are each
            # precise to a third of the tolerance or FRESH_RATIO times the model's own
            # standard error (their standard errors relative to them, in the Frobenius norm,
            # as validate_model compares them) from enough rows that the residual variance
            # behind those errors is itself reliable
            est = integral_least_squares(data)
            relative = estimate_relative_se(est)
            rows = ROWS_PER_REGRESSOR * (est.A.shape[1] + est.B.shape[1])
            if not (relative <= self.target and est.n_windows >= rows):
                return None, int(np.ceil(1.25 * n))
        return data, self._next_check
