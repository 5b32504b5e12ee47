"""Progress of a sweep on stderr: a tqdm bar when tqdm is installed, else a plain line."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """``done/total`` runs with an ETA: a tqdm bar (the ``progress`` extra) when tqdm is
    installed, else a line on stderr per finished run.

    Parameters
    ----------
    total : int
        Runs of the sweep.
    initial : int
        Runs already done (found on disk); the ETA counts only the runs done from now on.
    label : str
        Name shown before the counts.
    enabled : bool
        Show nothing when ``False``.
    """

    def __init__(self, total: int, initial: int, label: str, enabled: bool = True):
        self.total, self.done, self.label, self.enabled = total, initial, label, enabled
        self._start_done = initial
        self._t0 = time.monotonic()
        self._bar = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self._line()
            else:
                self._bar = tqdm(
                    total=total,
                    initial=initial,
                    desc=label,
                    unit="run",
                    file=sys.stderr,
                    dynamic_ncols=True,
                )

    def _line(self) -> None:
        elapsed = time.monotonic() - self._t0
        new = self.done - self._start_done
        remaining = self.total - self.done
        eta = "?" if new == 0 else _fmt_seconds(elapsed / new * remaining)
        print(
            f"{self.label}: {self.done}/{self.total} runs, {_fmt_seconds(elapsed)} elapsed, "
            f"ETA {eta}",
            file=sys.stderr,
            flush=True,
        )

    def update(self) -> None:
        """Count one more finished run."""
        self.done += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(1)
        else:
            self._line()

    def close(self) -> None:
        """End the display."""
        if self._bar is not None:
            self._bar.close()


def _fmt_seconds(s: float) -> str:
    s = int(round(s))
    return (
        f"{s // 3600}h{s % 3600 // 60:02d}m{s % 60:02d}s"
        if s >= 3600
        else f"{s // 60}m{s % 60:02d}s"
    )
