"""Progress bars of the long commands (``run``, ``soak``, ``paper``, ``margin``).

A tqdm bar on stderr with the simulated time (or runs) done, the wall time and an ETA.  It is
shown only where someone watches: not with ``--json``, and not when stdout or stderr is not a
terminal (a pipe, a file, CI), where a bar's carriage returns would only be noise.
"""

from __future__ import annotations

import argparse
import sys
from typing import Optional

__all__ = ["wanted", "Bar"]


def wanted(args: Optional[argparse.Namespace] = None) -> bool:
    """Whether to show a bar: a terminal on stdout and stderr, and no ``--json``."""
    if args is not None and getattr(args, "json", False):
        return False
    return sys.stdout.isatty() and sys.stderr.isatty()


class Bar:
    """A progress bar, or nothing when ``enabled`` is false (every method is then a no-op).

    ``unit`` names what ``total`` counts (``s simulated``, ``delays``, ``steps``).
    """

    def __init__(self, total: float, desc: str, *, unit: str = "s simulated", enabled: bool = True):
        self._bar = None
        if not enabled:
            return
        import shutil

        from tqdm import tqdm

        size = shutil.get_terminal_size((100, 24))   # a terminal that reports 0 x 0 gets 100 x 24
        num = "{n:.1f}/{total:g}" if unit.startswith("s ") else "{n:.0f}/{total:.0f}"
        self._bar = tqdm(total=total, desc=desc, file=sys.stderr, ncols=size.columns, nrows=size.lines, leave=True,
                         bar_format=("{desc}: {percentage:3.0f}%|{bar}| " + num + " " + unit
                                     + " [{elapsed} wall, ETA {remaining}]{postfix}"))

    @property
    def enabled(self) -> bool:
        """Whether the bar is shown."""
        return self._bar is not None

    def set_total(self, total: float) -> None:
        """Change what the bar counts up to (a sweep learns its total once it starts); a total
        below what is already done is ignored.
        """
        if self._bar is not None and self._bar.total != total and total >= self._bar.n:
            self._bar.total = total
            self._bar.refresh()

    def sweep_callback(self):
        """A ``progress(done, total, label)`` callback for a sweep whose total grows as its
        batches start (None when the bar is off).
        """
        if self._bar is None:
            return None

        def on_progress(done, total, label):
            if done >= total:
                self.finish(label)
            else:
                self.set_total(total)
                self.to(done, label)
        return on_progress

    def finish(self, note: Optional[str] = None) -> None:
        """Fill the bar: the work is done."""
        if self._bar is not None:
            self.to(self._bar.total, note)

    def to(self, n: float, note: Optional[str] = None) -> None:
        """Move the bar to ``n`` done (never backwards), with an optional note after it."""
        if self._bar is None:
            return
        n = min(max(n, self._bar.n), self._bar.total)
        if note is not None:
            self._bar.set_postfix_str(note, refresh=False)
        self._bar.update(n - self._bar.n)

    def close(self) -> None:
        """End the bar (its last state stays on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
