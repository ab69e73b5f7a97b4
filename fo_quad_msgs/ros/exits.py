"""How a node process ends: its stop signals (Ctrl-C, SIGTERM), its exit code, and guards
that end a teardown stuck in a C call that holds the interpreter lock.
"""

from __future__ import annotations

import contextlib
import faulthandler
import os
import signal
import sys
import threading
from typing import Any, Dict, List, Optional

__all__ = ["exit_process", "exit_later", "teardown_guard", "take_stop_signals", "stop_signals_in_process",
           "lower_priority", "STOP_SIGNALS", "STOP_GRACE_S", "DUMP_SIGNAL", "NICE_OFF_PATH"]

#: The signals that stop a node: Ctrl-C and SIGTERM.
STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
#: A node process that has not finished this long after a stop signal exits anyway.
STOP_GRACE_S = 5.0
#: What a stop-signal watcher saw: the signal's number, or None; ``only``: the one node name
#: that acts on it (None: every node; see :func:`stop_signals_in_process`).
_STOP: Dict[str, Any] = {"sig": None, "only": None}
#: The fo_quad nodes of this process (the stop-signal watcher reads their exit codes).
_NODES: List[Any] = []
#: The signal on which a node writes every thread's stack to its log and carries on (the
#: bringup sends it to a node that does not exit before it kills it).
DUMP_SIGNAL = signal.SIGUSR1


#: Niceness the recorder takes with a realtime plant: on two cores the plant and the loops,
#: which have a deadline, then win each wake-up against it.
NICE_OFF_PATH = 10

#: Whether this process runs one node (``run_node``); a composed process shares its priority.
_PROCESS = {"own": False, "niced": False}


def exit_process(code: int) -> None:
    """End a node's process with ``code`` once ``run_node`` returned (its bag closed, its DDS
    participant gone): stdio is flushed and Python's finalization, which takes its time and
    does nothing a node needs, is skipped.
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # pragma: no cover - a closed pipe
            pass
    try:
        # the ROS log lines are written through C's stdio, which os._exit does not flush
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # pragma: no cover - no C library to ask
        pass
    os._exit(code)


class _ExitLater:
    """A POSIX timer whose expiry calls ``_exit(code)`` in a thread of the C library's own: it
    needs no Python interpreter lock, so it ends a process whose main thread hangs in a C call
    that holds the lock (``faulthandler``'s own exit cannot keep the code: it exits 1).
    """

    def __init__(self, seconds: float, code: int):
        import ctypes

        class timespec(ctypes.Structure):
            _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]

        class itimerspec(ctypes.Structure):
            _fields_ = [("it_interval", timespec), ("it_value", timespec)]

        class sigevent(ctypes.Structure):   # glibc x86-64/aarch64 layout, 64 bytes
            _fields_ = [("sigev_value", ctypes.c_void_p), ("sigev_signo", ctypes.c_int),
                        ("sigev_notify", ctypes.c_int), ("function", ctypes.c_void_p),
                        ("attribute", ctypes.c_void_p), ("_pad", ctypes.c_int * 8)]

        self._libc = libc = ctypes.CDLL(None, use_errno=True)
        sev = sigevent(sigev_value=code & 0xFF, sigev_notify=2,   # SIGEV_THREAD: function(sigev_value)
                       function=ctypes.cast(libc._exit, ctypes.c_void_p).value)
        self._timer = ctypes.c_void_p()
        if libc.timer_create(1, ctypes.byref(sev), ctypes.byref(self._timer)) != 0:   # CLOCK_MONOTONIC
            raise OSError(ctypes.get_errno(), "timer_create")
        whole = int(seconds)
        when = itimerspec(timespec(0, 0), timespec(whole, int(round((seconds - whole) * 1e9))))
        if libc.timer_settime(self._timer, 0, ctypes.byref(when), None) != 0:
            libc.timer_delete(self._timer)
            raise OSError(ctypes.get_errno(), "timer_settime")

    def cancel(self) -> None:
        """Disarm the timer."""
        self._libc.timer_delete(self._timer)


def exit_later(seconds: float, code: int):
    """End this process with ``code`` after ``seconds`` unless cancelled (``.cancel()``), even
    while a C call holds the interpreter lock; a Python timer where the C library has no POSIX timers.
    """
    try:
        return _ExitLater(seconds, code)
    except (OSError, AttributeError):   # pragma: no cover - no timer_create in this C library
        guard = threading.Timer(seconds, lambda: os._exit(code))
        guard.daemon = True
        guard.start()
        return guard


@contextlib.contextmanager
def teardown_guard(dump_after: float, exit_after: float, code: int):
    """Guard a teardown that may hang in a C call holding the interpreter lock: every thread's
    stack to stderr after ``dump_after`` seconds (faulthandler), then ``_exit(code)`` after
    ``exit_after`` (:func:`exit_later`); neither needs the lock.  Both are disarmed on leaving.
    """
    dump = _real_stderr()
    if dump is not None:
        faulthandler.dump_traceback_later(dump_after, file=dump)
    guard = exit_later(exit_after, code)
    try:
        yield
    finally:
        if dump is not None:
            faulthandler.cancel_dump_traceback_later()
        guard.cancel()


def _real_stderr():
    """A stderr that has a file descriptor for faulthandler (a test's captured stream may not)."""
    for stream in (sys.stderr, sys.__stderr__):
        try:
            stream.fileno()
            return stream
        except Exception:
            continue
    return None


def lower_priority(node, why: str) -> None:
    """Lower this process's priority by :data:`NICE_OFF_PATH` (once), when ``node`` runs in a
    process of its own (``ros2 run``, the bringup's processes): never in a composed process,
    whose other nodes share the priority.  Logs ``why``.
    """
    if not _PROCESS["own"] or _PROCESS["niced"]:
        return
    _PROCESS["niced"] = True
    try:
        os.nice(NICE_OFF_PATH)
    except OSError:
        return
    node.get_logger().info(f"runs at lower priority (nice +{NICE_OFF_PATH}): {why}")


def take_stop_signals() -> None:
    """Route SIGINT and SIGTERM of this process to the nodes' own stop path.

    rclpy's own handlers are not installed (see :func:`run_node`).  Python's C-level handler
    writes each signal to a wakeup pipe, which a watcher thread reads, so a signal is seen
    even while the main thread sits in a C call (an executor wait, a DDS teardown).  The
    first signal is noted, and each node's timer then stops the node cleanly between two
    callbacks (the plant tells the graph, the recorder closes its bag), never in the middle
    of one.  A second signal, a process whose nodes have all finished (stuck in teardown),
    or a node still running :data:`STOP_GRACE_S` after the first signal, ends the process at
    once, with the nodes' own exit code where they finished.
    """
    # A thread that blocks inside a C call while holding the interpreter lock (a DDS lock taken
    # the other way round by a middleware thread: rclpy #1722 describes one) stops every Python
    # thread, this watcher and the teardown guard below included; faulthandler's handler runs
    # without that lock, so a hung node can still say where it hangs.
    faulthandler.register(DUMP_SIGNAL, all_threads=True)
    r, w = os.pipe()
    os.set_blocking(w, False)
    for sig in STOP_SIGNALS:
        signal.signal(sig, lambda signum, frame: None)   # the work is done by the watcher below
    signal.set_wakeup_fd(w, warn_on_full_buffer=False)

    def exit_now(sig: int) -> None:
        codes = [n.exit_code for n in _NODES if n.finished]
        os._exit(codes[0] if _NODES and len(codes) == len(_NODES) else 128 + sig)

    def watch() -> None:
        while True:
            data = os.read(r, 1)
            if not data or data[0] not in STOP_SIGNALS:
                continue
            sig = data[0]
            if _STOP["sig"] is not None or (_NODES and all(n.finished for n in _NODES)):
                exit_now(sig)
            _STOP["sig"] = sig
            timer = threading.Timer(STOP_GRACE_S, exit_now, args=(sig,))
            timer.daemon = True
            timer.start()

    threading.Thread(target=watch, name="fo_quad-stop-signals", daemon=True).start()


@contextlib.contextmanager
def stop_signals_in_process(only: Optional[str] = None):
    """SIGINT and SIGTERM of a process that runs the nodes in-process (``fo-quad run --compose``).

    The first signal is noted, and the node named ``only`` (None: every node) stops at its next
    timer, between two callbacks, as in a node's own process (:func:`take_stop_signals`).  With
    ``only="plant"`` the plant ends the run ("interrupted at t = ... (SIGINT)") and the others
    leave on its final status, the recorder after closing its bag.  A second signal raises
    KeyboardInterrupt.  Without this, Ctrl-C raised KeyboardInterrupt inside whichever callback
    ran, the recorder's bag writer included.  Yields ``{"sig": number or None}``; the previous
    handlers come back at the end.  Off the main thread (where Python takes no signals) it does
    nothing.
    """
    seen: Dict[str, Any] = {"sig": None}
    if threading.current_thread() is not threading.main_thread():
        yield seen
        return

    def handler(signum, frame):
        if _STOP["sig"] is not None:
            raise KeyboardInterrupt
        _STOP["only"] = only
        _STOP["sig"] = seen["sig"] = signum

    old = {sig: signal.getsignal(sig) for sig in STOP_SIGNALS}
    for sig in STOP_SIGNALS:
        signal.signal(sig, handler)
    try:
        yield seen
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
        _STOP.update(sig=None, only=None)   # the next graph of this process starts afresh

