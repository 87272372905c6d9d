"""``timeseries.csv`` written as the run goes: an observer of the master that appends each row.

The file has the columns and the number format of :func:`towfmu.output.results.write_timeseries_csv`
(its header :func:`~towfmu.output.results.csv_header` and rows :func:`~towfmu.output.results.csv_row`,
nondimensional or SI) and is
flushed every ``flush_rows`` rows and whenever ``flush_seconds`` of wall time passed since the
last flush, so a run that crashes or is killed leaves every row up to then (at most a second's
worth behind). It holds one row in memory, whatever the length of the run.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import towfmu.interrupts as interrupts
from towfmu.master.observers import RowObserver
from towfmu.outdir import open_in_place
from towfmu.output.results import SIGNAL_NAMES, csv_header, csv_row

__all__ = ["CsvStream"]


class CsvStream(RowObserver):
    """Writes the output rows of a run to ``path`` as they are made.

    ``every``: record every that many macro steps (as the master's recorder); ``si``: an SI
    scenario's run (the SI columns). Use as a context manager or call close().
    """

    def __init__(
        self,
        path: str | Path,
        every: int = 1,
        flush_rows: int = 500,
        flush_seconds: float = 1.0,
        si: bool = False,
        names: Sequence[str] = SIGNAL_NAMES,
    ) -> None:
        super().__init__(every)
        self.path = Path(path)
        self.si = bool(si)
        self.columns = tuple(csv_header(self.si, names))
        self.signals = tuple(names)
        self.flush_rows = max(1, int(flush_rows))
        self.flush_seconds = float(flush_seconds)
        self.rows_written = 0
        self._fh = None
        self._order: list[int] = []
        self._unflushed = 0
        self._last_flush = time.monotonic()
        self._flush_on_exit = interrupts.on_forced_exit(self.flush)

    # -- the file -----------------------------------------------------------------------
    def open(self) -> None:
        """Create the file (and its folder) with the header line."""
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # a new file renamed over the name at once: a link planted there is replaced, not followed
            self._fh = open_in_place(self.path, "w", encoding="utf-8", newline="\n")
            self._fh.write(",".join(self.columns) + "\n")
            self.flush()

    def flush(self) -> None:
        fh = self._fh
        if fh is not None and not fh.closed:
            fh.flush()
        self._unflushed = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if self._fh is not None and not self._fh.closed:
            self._fh.close()
        interrupts.remove_forced_exit(self._flush_on_exit)

    def __enter__(self) -> CsvStream:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the observer -------------------------------------------------------------------
    def begin(self, names: Sequence[str]) -> None:
        missing = [s for s in self.signals if s not in names]
        if missing:
            raise KeyError(f"the run has no signal(s) {missing} for {self.path.name}")
        self._order = [list(names).index(s) for s in self.signals]
        self.open()

    def row(self, t: float, values: Sequence[float]) -> None:
        self._fh.write(
            csv_row(t, {s: values[i] for s, i in zip(self.signals, self._order, strict=True)}, self.si, self.signals)
        )
        self.rows_written += 1
        self._unflushed += 1
        if self._unflushed >= self.flush_rows or time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()

    def end(self) -> None:
        self.flush()
        self.close()
