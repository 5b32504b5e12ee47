"""Progress reports of reach-tube computations: silent, a callable, or a bar on stderr."""

from __future__ import annotations

import sys
from collections.abc import Callable

from ..checks import ConfigError

__all__ = ["ProgressCallback", "make_progress"]

#: ``progress(stage, fraction)``: the stage's name and the fraction done, in [0, 1].
ProgressCallback = Callable[[str, float], None]


def make_progress(progress) -> ProgressCallback | None:
    """The callback for a ``progress`` argument.

    Parameters
    ----------
    progress : None, bool or callable
        ``None``/``False``: silent (returns ``None``); a callable ``(stage, fraction)`` is
        returned as it is; ``True``: a tqdm bar on stderr, or a line of text without tqdm.
    """
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    if progress is True:
        try:
            import tqdm  # noqa: F401
        except ImportError:
            state = {"last": -1}

            def _text(stage: str, fraction: float):
                pct = int(100 * fraction)
                if pct != state["last"]:
                    state["last"] = pct
                    print(f"\r{stage}: {pct:3d} %", end="", file=sys.stderr, flush=True)
                    if fraction >= 1:
                        print(file=sys.stderr)

            return _text
        import tqdm

        bar = tqdm.tqdm(total=100, unit="%", file=sys.stderr)

        def _tqdm(stage: str, fraction: float):
            bar.set_description(stage)
            bar.update(max(0, int(round(100 * fraction)) - bar.n))
            if fraction >= 1:
                bar.close()

        return _tqdm
    raise ConfigError("progress must be None, True or a callable (stage, fraction)")
