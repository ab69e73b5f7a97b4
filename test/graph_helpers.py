"""Helpers of the tests that start real node graphs."""

import os
import signal
import threading
import time
from pathlib import Path


def kill_when_running(name, logs, sig=signal.SIGKILL, poll=0.05, lines=1):
    """An ``on_start`` hook for ``run_graph``: send ``sig`` to process ``name`` once the plant
    has logged progress ``lines`` times (``hook.pids`` then holds every process's pid)."""
    def hook(procs):
        def later():
            log = Path(logs) / "plant.log"
            t_end = time.monotonic() + 60
            while time.monotonic() < t_end:
                if log.exists() and log.read_text().count("progress") >= lines:
                    break
                time.sleep(poll)
            procs[name].send_signal(sig)
        hook.pids = {n: p.pid for n, p in procs.items()}
        threading.Thread(target=later, daemon=True).start()
    return hook


def hung_report(res):
    """For an assertion message: the nodes ``run_graph`` had to kill, and the end of their logs
    (where the stacks of their threads are)."""
    out = [f"hung: {res.hung}"]
    for name in res.hung:
        log = Path(res.log_dir) / f"{name}.log"
        lines = log.read_text(errors="replace").splitlines() if log.exists() else ["(no log)"]
        out.append(f"--- {name}\n" + "\n".join(lines[-60:]))
    return "\n".join(out)


def thread_cpus(pid):
    """The set of CPUs each thread of process ``pid`` may run on (empty once gone)."""
    import psutil

    out = []
    try:
        threads = psutil.Process(int(pid)).threads()
    except psutil.Error:
        return out
    for t in threads:
        try:
            out.append(frozenset(os.sched_getaffinity(t.id)))
        except OSError:
            continue   # a thread that ended meanwhile
    return out


def fly_by_hand(tmp_path, order, *, commands=None, params=None, duration=None, wait=True, timeout=120):
    """Start the graph by hand, one executable (or command) a process, in ``order``, as a user
    in one terminal per node would: ours are ``lib/fo_quad/<name>`` with default parameters but
    ``params[name]`` (``-p`` items), the recorder's bag in ``tmp_path/bag`` and, with
    ``duration``, the run's length on the plant and the reference; ``commands[name]`` is the
    argv of a node of another project.  With ``wait`` every process is waited for (their
    stacks and logs reported if one hangs) and all are stopped on the way out; returns
    ``(procs, logs)``.
    """
    import sys

    from test_handstart import _launch, _stop_all, _wait_all

    lib = Path(sys.prefix) / "lib" / "fo_quad"
    commands, params = commands or {}, params or {}
    procs, logs = {}, {}
    try:
        for name in order:
            if name in commands:
                args = list(commands[name])
            else:
                args = [str(lib / name), "--ros-args"] + [a for p in params.get(name, ()) for a in ("-p", p)]
                if duration is not None and name in ("plant", "reference"):
                    args += ["-p", f"duration:={duration}"]
                if name == "recorder":
                    args += ["-p", f"bag:={tmp_path / 'bag'}"]
            _launch(procs, logs, name, args, tmp_path / f"{name}.log")
        if wait:
            _wait_all(procs, logs, timeout=timeout)
    finally:
        if wait:
            _stop_all(procs)
    return procs, logs
