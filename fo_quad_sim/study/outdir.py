"""A study's output folder: held by one study at a time, and written as the runs finish.

* :class:`OutputLock`: an exclusive ``flock`` on ``<folder>/.fo_quad.lock`` (or ``<file>.lock``
  beside a file output) for as long as the study runs.  A second study given the same output is
  refused at once, naming the first (its PID and command); the lock goes with the process that
  holds it, however it ends (SIGKILL included), so a stale lock never blocks a later study.
* :class:`RunJournal`: ``study.json`` (what the study is) and ``runs.csv`` (one row a run,
  appended and fsync'd as each batch of runs finishes).  A study started again on the same
  folder with the same settings reads the rows back and flies only the runs that are missing;
  a folder that holds another study is refused by name.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence

from fo_quad_msgs.errors import ConfigError

__all__ = ["OutputLock", "RunJournal", "csv_rows", "fsync_write"]


def fsync_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically: a temporary file beside it, fsync'd, renamed over it."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class OutputLock:
    """Hold ``target`` (a folder, or a file's path) for one study; see the module docstring."""

    def __init__(self, target: str, flag: str = "--out", *, folder: bool = True) -> None:
        p = Path(target)
        self.path = p / ".fo_quad.lock" if folder else p.with_name(f".{p.name}.lock")
        self.flag, self.target = flag, target
        self.fh: Optional[io.TextIOWrapper] = None

    def __enter__(self) -> "OutputLock":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fh = open(self.path, "a+")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            fh.close()
            raise ConfigError(f"{self.flag} {self.target} is in use by another study ({holder}); wait for it "
                              f"to end or choose another {self.flag}") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}, started {time.strftime('%Y-%m-%d %H:%M:%S')}: "
                 f"{' '.join(Path(sys.argv[0]).name if i == 0 else a for i, a in enumerate(sys.argv))[:300]}\n")
        fh.flush()
        self.fh = fh
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.fh is not None:
            try:
                self.path.unlink()
            except OSError:
                pass
            self.fh.close()   # closing the file releases the lock
            self.fh = None


def _cell(v: Any) -> str:
    return "" if v is None else repr(v) if isinstance(v, float) else str(v)


def csv_rows(columns: Sequence[str], rows: Sequence[Mapping[str, Any]], *, header: bool = False) -> str:
    """``rows`` (dicts) as CSV text in ``columns``: None as empty, floats to the last digit."""
    text = io.StringIO()
    w = csv.writer(text)
    if header:
        w.writerow(columns)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in columns])
    return text.getvalue()


class RunJournal:
    """``study.json`` and an append-only ``runs.csv`` in ``out``; rows are dicts with ``columns``.

    ``parse`` maps a column name to a function of its text (for the columns that are not text).
    """

    def __init__(self, out: str, study: Mapping[str, Any], columns: Sequence[str],
                 parse: Mapping[str, Any], *, what: str = "study") -> None:
        self.out = Path(out)
        self.study = json.loads(json.dumps(study))   # plain JSON, as it reads back
        self.columns, self.parse, self.what = list(columns), dict(parse), what
        self.csv = self.out / "runs.csv"
        self.rows: Dict[str, Dict[str, Any]] = {}
        self.resumed = 0

    def open(self) -> "RunJournal":
        """Read what the folder holds of this study (refusing another study's folder); start the files."""
        self.out.mkdir(parents=True, exist_ok=True)
        meta = self.out / "study.json"
        if meta.exists():
            try:
                held = json.loads(meta.read_text())
            except (OSError, ValueError) as exc:
                raise ConfigError(f"--out {self.out}: its study.json cannot be read ({exc}); remove it to "
                                  "start afresh") from None
            if held != self.study:
                diff = sorted(k for k in set(held) | set(self.study) if held.get(k) != self.study.get(k))
                raise ConfigError(f"--out {self.out} holds another {self.what} (it differs in {', '.join(diff)}); "
                                  "choose another --out, or remove that folder to start afresh")
            self.rows = self._read()
            self.resumed = len(self.rows)
        else:
            fsync_write(meta, json.dumps(self.study, indent=1) + "\n")
        # runs.csv: the rows kept, then each new one as it comes (a torn last line is dropped)
        fsync_write(self.csv, csv_rows(self.columns, list(self.rows.values()), header=True))
        return self

    def _read(self) -> Dict[str, Dict[str, Any]]:
        rows: Dict[str, Dict[str, Any]] = {}
        try:
            raw = self.csv.read_text()
        except OSError:
            return rows
        lines = raw.splitlines(keepends=True)
        if lines and not lines[-1].endswith("\n"):
            lines = lines[:-1]   # a row cut short by a kill
        reader = csv.DictReader(lines)
        if reader.fieldnames is not None and list(reader.fieldnames) != self.columns:
            return rows          # another layout: fly again
        for rec in reader:
            try:
                row = {c: (self.parse[c](rec[c]) if c in self.parse else rec[c]) for c in self.columns}
            except (KeyError, TypeError, ValueError):
                continue         # a damaged row: that run is flown again
            rows[row["run"]] = row
        return rows

    def append(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Add finished runs: appended to ``runs.csv`` and on disk (fsync) before this returns."""
        for r in rows:
            self.rows[r["run"]] = dict(r)
        with open(self.csv, "a") as fh:
            fh.write(csv_rows(self.columns, rows))
            fh.flush()
            os.fsync(fh.fileno())

    def done(self) -> List[str]:
        """The names of the runs kept so far."""
        return list(self.rows)
