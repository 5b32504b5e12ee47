"""The results of a sweep in one SQLite file: a row per run, with the run's time series.

``DIR/results.sqlite`` has one table, ``runs``: the run's hash ``run_id`` (primary key), its
setting and repeat, ``status``, the record as JSON (setting, seeds, wall time and the full
``icf run --json`` record) and the time series of the run (``t``, ``x``, ``u``, ``stage``, ``y``
of :class:`~intuitive_control.sim.simulate.SimulationResult`) as compressed ``.npz`` bytes.
Each row is written in its own transaction in write-ahead-log mode with full synchronisation:
a process killed while writing leaves the run out, never half a row, and the runs committed
before it stay on disk.
"""

from __future__ import annotations

import io
import json
import sqlite3
import time
import zipfile
import zlib
from collections.abc import Collection, Mapping
from pathlib import Path

import numpy as np

__all__ = ["RESULTS_FILE", "ResultStore", "pack_series", "read_records", "read_series"]

#: Name of the results file in a sweep's output directory.
RESULTS_FILE = "results.sqlite"

_SERIES = ("t", "x", "u", "stage", "y")
_SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY,
    setting_index INTEGER NOT NULL,
    repeat INTEGER NOT NULL,
    status TEXT NOT NULL,
    record TEXT NOT NULL,
    series BLOB
)
"""


#: zlib level of the stored series. The states' last digits are noise and hardly compress: a
#: ``helicopter-pitch`` run packs into 3.05 MB at level 1 and 3.01 MB at ``numpy``'s level 6,
#: in 0.095 s instead of 0.14 s (a loaded 2-core machine).
SERIES_COMPRESSION = 1

#: A series whose first :data:`SERIES_PROBE` bytes deflate to more than this fraction of their
#: size is stored as it is: a noisy run's states and inputs hardly compress (a
#: ``helicopter-pitch`` run's ``x`` to 94 % of its 2.0 MB in 67 ms, ``u`` to 96 % in 16 ms of
#: the 0.12 s that packing the run took), its times and stages do (to 28 % and 1 %).
SERIES_STORED_ABOVE = 0.9
SERIES_PROBE = 65536


def pack_series(simulation) -> bytes:
    """A run's time series as ``.npz`` bytes (what ``numpy.savez_compressed`` writes, at zlib
    level :data:`SERIES_COMPRESSION`, except the series that a probe of their first bytes shows
    not to compress, stored as they are: :data:`SERIES_STORED_ABOVE`); ``numpy.load`` reads
    both kinds of member.

    Parameters
    ----------
    simulation : SimulationResult
        What :func:`~intuitive_control.experiments.run.run_scenario` simulated.
    """
    buffer = io.BytesIO()
    with zipfile.ZipFile(
        buffer, "w", zipfile.ZIP_DEFLATED, compresslevel=SERIES_COMPRESSION
    ) as archive:
        for key in _SERIES:
            array = np.asanyarray(getattr(simulation, key))
            name = f"{key}.npy"
            if not _compresses(array):
                name = zipfile.ZipInfo(name, date_time=time.localtime(time.time())[:6])
                name.compress_type = zipfile.ZIP_STORED
            with archive.open(name, "w", force_zip64=True) as member:
                np.lib.format.write_array(member, array)
    return buffer.getvalue()


def _compresses(array: np.ndarray) -> bool:
    """Whether the first :data:`SERIES_PROBE` bytes of ``array`` deflate to at most
    :data:`SERIES_STORED_ABOVE` of their size."""
    probe = memoryview(np.ascontiguousarray(array).reshape(-1).view(np.uint8))[:SERIES_PROBE]
    if len(probe) == 0:
        return True
    return len(zlib.compress(probe, SERIES_COMPRESSION)) <= SERIES_STORED_ABOVE * len(probe)


class ResultStore:
    """The runs of a sweep in ``DIR/results.sqlite`` (created on first use).

    Parameters
    ----------
    out_dir : path-like
        The sweep's output directory (created).

    Attributes
    ----------
    path : Path
        The database file.
    """

    def __init__(self, out_dir):
        self.path = Path(out_dir) / RESULTS_FILE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._conn = sqlite3.connect(self.path, timeout=60)
        self._conn.execute("PRAGMA journal_mode=WAL")
        self._conn.execute("PRAGMA synchronous=FULL")
        with self._conn:
            self._conn.execute(_SCHEMA)

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Close the database connection."""
        self._conn.close()

    def run_ids(self) -> set[str]:
        """The hashes of the runs stored."""
        return {row[0] for row in self._conn.execute("SELECT run_id FROM runs")}

    def add(self, record: Mapping, series: bytes | None = None) -> None:
        """Store one run in one transaction (a run already stored is kept as it is).

        Parameters
        ----------
        record : mapping
            The run's record (:func:`~intuitive_control.sweep.execute.run_task`, without its
            series), JSON-ready without NaN.
        series : bytes, optional
            :func:`pack_series` of the run; ``None`` for a run that failed.
        """
        text = json.dumps(record, allow_nan=False)
        with self._conn:
            self._conn.execute(
                "INSERT OR IGNORE INTO runs VALUES (?, ?, ?, ?, ?, ?)",
                (
                    record["run_id"],
                    record["setting_index"],
                    record["repeat"],
                    record["status"],
                    text,
                    series,
                ),
            )

    def records(self, run_ids: Collection[str] | None = None) -> list[dict]:
        """The stored records in the order they were written.

        Parameters
        ----------
        run_ids : collection of str, optional
            Only these runs (all by default).
        """
        rows = self._conn.execute("SELECT run_id, record FROM runs ORDER BY rowid")
        wanted = None if run_ids is None else set(run_ids)
        return [json.loads(text) for rid, text in rows if wanted is None or rid in wanted]

    def series(self, run_id: str) -> dict[str, np.ndarray] | None:
        """The time series of a run (``t``, ``x``, ``u``, ``stage``, ``y``), or ``None`` when
        the run is not stored or failed.

        Parameters
        ----------
        run_id : str
            The run's hash.
        """
        row = self._conn.execute("SELECT series FROM runs WHERE run_id = ?", (run_id,)).fetchone()
        if row is None or row[0] is None:
            return None
        with np.load(io.BytesIO(row[0]), allow_pickle=False) as data:
            return {key: data[key] for key in _SERIES}


def read_records(out_dir, run_ids: Collection[str] | None = None) -> list[dict]:
    """The records of the runs stored in ``out_dir/results.sqlite`` (none without the file).

    Parameters
    ----------
    out_dir : path-like
        The sweep's output directory.
    run_ids : collection of str, optional
        Only these runs (all by default).

    Returns
    -------
    list of dict
    """
    if not (Path(out_dir) / RESULTS_FILE).is_file():
        return []
    with ResultStore(out_dir) as store:
        return store.records(run_ids)


def read_series(out_dir, run_id: str) -> dict[str, np.ndarray] | None:
    """The time series of one run stored in ``out_dir/results.sqlite`` (see
    :meth:`ResultStore.series`).

    Parameters
    ----------
    out_dir : path-like
        The sweep's output directory.
    run_id : str
        The run's hash.
    """
    if not (Path(out_dir) / RESULTS_FILE).is_file():
        return None
    with ResultStore(out_dir) as store:
        return store.series(run_id)
