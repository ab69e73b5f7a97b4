"""What a benchmark reads of running processes: memory, CPU time, each thread's context switches,
and :class:`SteppingCpu`, each node process's CPU while the plant steps.
"""

from __future__ import annotations

import os
import threading
import time
from typing import Dict, List, Optional

import psutil

from fo_quad_msgs.spawn import cpu_seconds

__all__ = ["rss_kib", "thread_switches", "SteppingCpu", "SWITCHES_EVERY_S"]


def rss_kib(pid: int) -> Optional[int]:
    """Resident memory of process ``pid`` [KiB]; None when it is gone."""
    try:
        return psutil.Process(pid).memory_info().rss // 1024
    except psutil.Error:
        return None


def thread_switches(pid: int) -> Optional[Dict[int, int]]:
    """Context switches so far, voluntary and not, of each thread of process ``pid``
    (``/proc/PID/task/TID/status``), by thread id; None when the process is gone.

    (psutil counts a process's switches from its main thread's status alone, so the threads
    are read here one by one.)
    """
    out: Dict[int, int] = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return None
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/status") as fh:
                out[int(tid)] = sum(int(line.split()[1]) for line in fh
                                    if line.startswith(("voluntary_ctxt_switches:", "nonvoluntary_ctxt_switches:")))
        except (OSError, ValueError, IndexError):
            continue   # a thread that ended between the listing and the read
    return out or None


#: every thread's status file, a few dozen files, so less often than the CPU times).
SWITCHES_EVERY_S = 0.25


class SteppingCpu:
    """Each node process's CPU while the plant steps, in % of one core: its CPU time from the
    plant's log saying ``starting:`` to its saying ``done:`` (read every 20 ms, the last
    reading with every process alive), over the wall time between the two readings.  Also
    each process's context switches a second from ``starting:`` to ``done:`` (every thread,
    read every :data:`SWITCHES_EVERY_S` and at ``done:``): :meth:`switch_rates`.

    ``on_start`` is :func:`~fo_quad_sim.launch.bringup.run_graph`'s hook (with ``log_dir``);
    :meth:`result` is None when the run never got from one line to the other.
    """

    def __init__(self, log_dir: str):
        self.log = os.path.join(log_dir, "plant.log")
        self.stop = threading.Event()
        self.marks: List[tuple] = []
        self.switch_marks: List[tuple] = []
        self.thread = None

    def on_start(self, procs) -> None:  # noqa: D102
        self.thread = threading.Thread(target=self._watch, args=(dict(procs),), daemon=True)
        self.thread.start()

    def _watch(self, procs) -> None:
        pos, text = 0, ""

        def said(line: str) -> bool:
            nonlocal pos, text
            try:
                with open(self.log, "rb") as fh:
                    fh.seek(pos)
                    new = fh.read()
            except OSError:
                return False
            pos += len(new)
            text = text[-100:] + new.decode("utf-8", "replace")
            return line in text

        def sample(count=cpu_seconds):
            return time.monotonic(), {n: count(p.pid) for n, p in procs.items()}

        while not said("starting:"):
            if procs["plant"].poll() is not None or self.stop.wait(0.005):
                return
        self.marks = [sample()]
        # switches: each reading adds every thread's switches since the one before, so a thread
        # that ends (a node tearing down at the end) takes nothing out of what was counted
        t_sw, last = sample(thread_switches)
        counted = {n: 0 for n in procs}
        self.switch_marks = [(t_sw, dict(counted))]
        text = text[text.index("starting:"):]
        while True:
            done = said("done:") or procs["plant"].poll() is not None or self.stop.is_set()
            now = sample()
            if all(v is not None for v in now[1].values()):
                self.marks[1:] = [now]   # the last reading with every process still there
            if done or now[0] - t_sw >= SWITCHES_EVERY_S:
                t_new, cur = sample(thread_switches)
                if all(v is not None for v in (*cur.values(), *last.values())):
                    for n, threads in cur.items():
                        counted[n] += sum(max(0, c - last[n].get(tid, 0)) for tid, c in threads.items())
                    t_sw, last = t_new, cur
                    self.switch_marks[1:] = [(t_sw, dict(counted))]
            if done or self.stop.wait(0.02):
                return

    def result(self) -> Optional[Dict[str, float]]:  # noqa: D102
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=5.0)
        if len(self.marks) < 2:
            return None
        (t0, a), (t1, b) = self.marks
        out = {n: round(100.0 * (b[n] - a[n]) / (t1 - t0), 1) for n in a
               if a[n] is not None and b.get(n) is not None}
        out["total"] = round(sum(out.values()), 1)
        return out

    def switch_rates(self) -> Optional[Dict[str, float]]:
        """Each process's context switches a second while the plant stepped, and their sum
        (call after :meth:`result`); None without two readings.
        """
        if len(self.switch_marks) < 2:
            return None
        (t0, a), (t1, b) = self.switch_marks
        out = {n: (b[n] - a[n]) / (t1 - t0) for n in a}
        out["total"] = sum(out.values())
        return out

