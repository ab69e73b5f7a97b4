"""What every fo_quad node shares: environment, parameters, readiness, the main loop.

Imports rclpy; the core never imports this module.
"""

from __future__ import annotations

import contextlib
import faulthandler
import json
import os
import signal
import sys
import threading
import time
from dataclasses import MISSING, fields
from typing import Any, Callable, Dict, List, Optional, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rcl_interfaces.msg import ParameterType as T
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.utilities import get_default_context
from std_msgs.msg import String

from fo_quad_msgs.contract import BY_NAME, LOOP_OUTPUTS, NODES, expected_subscribers
from fo_quad_msgs.errors import FoQuadError
from fo_quad_msgs.jsonio import strict_json
from fo_quad_msgs.params import ParamSpec, spec_of
from fo_quad_msgs.ros.external import ExternalLoopsMixin
from fo_quad_msgs.ros.health import HealthMixin
from fo_quad_msgs.ros.intra import BusSubscription, bus_of, on_bus
from fo_quad_msgs.ros.qos import profile

__all__ = ["prepare_environment", "shipped_profile", "exit_process", "FoQuadNode", "run_node",
           "declare_dataclass", "param_value", "make_executor", "release_context", "stop_signals_in_process",
           "lower_priority"]

#: Environment variables naming a Fast DDS XML profile (Jazzy's Fast DDS 2.x reads the first).
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def shipped_profile() -> Optional[str]:
    """Path of the shipped Fast DDS loopback profile (installed share, else the source tree)."""
    from pathlib import Path

    name = Path("config") / "fastdds_loopback.xml"
    candidates = [Path(sys.prefix) / "share" / "fo_quad" / name,
                  Path(__file__).resolve().parents[2] / name]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, Path(get_package_share_directory("fo_quad")) / name)
    except Exception:
        pass
    for c in candidates:
        if c.is_file():
            return str(c)
    return None


def prepare_environment() -> None:
    """Keep DDS on loopback unless the user said otherwise (call before ``rclpy.init``).

    A node started by hand (``ros2 run``) also takes the shipped Fast DDS profile, as the
    bringup's nodes do, unless a profile is named already: loopback transports only, and
    writers that ask for acknowledgements every 50 ms, so a node that flushes its last
    messages at the end of a run waits for its subscribers' acknowledgements, not for
    Fast DDS's 3 s default heartbeat.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not any(os.environ.get(v) for v in PROFILE_VARS):
        prof = shipped_profile()
        if prof is not None:
            for v in PROFILE_VARS:
                os.environ[v] = prof


def exit_process(code: int) -> None:
    """End a node's process with ``code`` once ``run_node`` returned (its bag closed, its DDS
    participant gone): stdio is flushed and Python's finalization, which takes 0.3-1 s on a
    busy machine and does nothing a node needs, is skipped.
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


def make_executor(kind: Optional[str] = None, context=None):
    """The executor: ``events`` (rclpy's EventsExecutor, the default) or ``single``
    (environment ``FO_QUAD_EXECUTOR`` chooses when ``kind`` is None).
    """
    kind = kind or os.environ.get("FO_QUAD_EXECUTOR", "events")
    if kind == "events":
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def release_context(ctx, ex=None, nodes=()) -> None:
    """End an rclpy context built in-process: its nodes, its executor, then the context itself.

    A context that is only shut down keeps its DDS participant (threads, shared-memory ports,
    matched readers) until the garbage collector breaks the cycles that keep the context object
    alive (an executor and its nodes refer to each other).  Until then its readers stay matched:
    a process that builds contexts one after the other (``bench-graph``, the floors, a test
    session) had every later publisher on the same topics deliver to every earlier reader
    (five ping-pongs in a row fell from 2 800 to 720 round trips/s).

    The DDS participant is destroyed in here (once the executor lets go of the nodes), and
    that destruction can deadlock inside Fast DDS while holding the interpreter lock (seen in
    a node process, see ``run_node``).  So the same two guards, which need no interpreter
    lock, are armed meanwhile: every thread's stack to stderr after RELEASE_DUMP_S, then exit
    RELEASE_EXIT after RELEASE_S, rather than a process (a CLI command, a test session) that
    never ends.
    """
    with teardown_guard(RELEASE_DUMP_S, RELEASE_S, RELEASE_EXIT):
        for node in nodes:
            if node is not None:
                node.destroy_node()
                if node in _NODES:   # (kept there for a node process's stop-signal watcher)
                    _NODES.remove(node)
        if ex is not None:
            ex.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)
        ctx.destroy()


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


def _ros_type(value: Any):
    if isinstance(value, bool):
        return T.PARAMETER_BOOL
    if isinstance(value, int):
        return T.PARAMETER_INTEGER
    if isinstance(value, float):
        return T.PARAMETER_DOUBLE
    if isinstance(value, str):
        return T.PARAMETER_STRING
    if isinstance(value, (tuple, list)):
        if value and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return T.PARAMETER_INTEGER_ARRAY
        if value and all(isinstance(v, str) for v in value):
            return T.PARAMETER_STRING_ARRAY
        return T.PARAMETER_DOUBLE_ARRAY
    raise TypeError(f"no ROS parameter type for {value!r}")


def param_value(value: Any) -> Any:
    """A ROS parameter value as a plain Python value (arrays become tuples)."""
    if hasattr(value, "tolist"):
        value = value.tolist()
    if isinstance(value, list):
        return tuple(value)
    return value


def descriptor(name: str, default: Any, description: str = "", spec: Optional[ParamSpec] = None, *,
               read_only: bool = False) -> ParameterDescriptor:
    """The ROS descriptor of one parameter: type, description and, from ``spec``, its range.

    ROS ranges are closed, so an open bound (``beta`` in (-1, 1)) is stated in the
    description and enforced by the law's own check when the value is set.
    """
    text = description if spec is None else (f"{description}: " if description else "") + spec.describe()
    desc = ParameterDescriptor(description=text, type=_ros_type(default), read_only=read_only)
    if spec is None or spec.lo is None or spec.hi is None:
        return desc
    if isinstance(default, float) or (isinstance(default, (list, tuple)) and default
                                      and isinstance(default[0], float)):
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi))]
    elif isinstance(default, int) and not isinstance(default, bool):
        desc.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi))]
    return desc


def declare(node, name: str, default: Any, description: str = "", *, spec: Optional[ParamSpec] = None,
            read_only: bool = False) -> Any:
    """Declare one parameter with its descriptor (type, description, range from ``spec``)."""
    if isinstance(default, tuple):
        default = list(default)
    desc = descriptor(name, default, description, spec, read_only=read_only)
    return param_value(node.declare_parameter(name, default, desc).value)


def declare_dataclass(node, prefix: str, cls: type, *, skip: Sequence[str] = ()) -> Dict[str, Any]:
    """Declare every field of a config dataclass as ``prefix.field``; return the values.

    Each descriptor comes from the field's :class:`~fo_quad_msgs.params.ParamSpec`; fields
    named in ``skip`` are left out (the node carries them as parameters of its own).
    """
    out = {}
    for f in fields(cls):
        if f.name.startswith("_") or f.name in skip:
            continue
        default = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]
        spec = spec_of(f)
        if f.name in getattr(cls, "TEXT_FIELDS", ()):   # a mapping carried as JSON/YAML text
            out[f.name] = declare(node, f"{prefix}.{f.name}", "", (spec.doc if spec else f.name)
                                  + "; JSON/YAML text, '' for none")
            continue
        if default is None or isinstance(default, dict) or (isinstance(default, float) and default != default):
            continue  # no ROS parameter type
        out[f.name] = declare(node, f"{prefix}.{f.name}", default, "" if spec else f"{cls.__name__}.{f.name}",
                              spec=spec)
    return out


#: Parameters of every node that take effect when set on a running node (read when used).
LIVE_PARAMETERS = frozenset({"startup_timeout", "stall_timeout", "use_sim_time"})


#: The signals that stop a node: Ctrl-C and SIGTERM.
STOP_SIGNALS = frozenset({signal.SIGINT, signal.SIGTERM})
#: A node process that has not finished this long after a stop signal exits anyway.
STOP_GRACE_S = 5.0
#: What a stop-signal watcher saw: the signal's number, or None; ``only``: the one node name
#: that acts on it (None: every node; see :func:`stop_signals_in_process`).
_STOP: Dict[str, Any] = {"sig": None, "only": None}
#: The fo_quad nodes of this process (the stop-signal watcher reads their exit codes).
_NODES: List[Any] = []

#: How long a node waits for the run to start (the plant's ``running``) before it gives up.
STARTUP_TIMEOUT = ParamSpec("wall time to wait for the graph and the plant's start", "s", lo=0.0, hi=86400.0,
                            lo_open=True)
STALL_TIMEOUT = ParamSpec("wall time mid-run without a step from a plant still on the graph (a stuck plant) "
                          "before the node gives up", "s", lo=0.0, hi=86400.0, lo_open=True)
#: Default of ``stall_timeout``: far above any step's wall time, and above the plant's own
#: lockstep timeout, so that a stuck controller is named by the plant first.
STALL_S = 30.0
#: A gap this long between two checks of the plant means this node itself was stopped or
#: starved (its inputs wait unread), so the stall clock starts again.
SELF_PAUSE_S = 2.0

#: States of ``status/plant`` after which the run is over for every node.
FINAL_STATES = ("done", "error", "interrupted")
#: Seconds a node waits at the end of a run for its subscribers to acknowledge the last
#: messages (a recorder on a loaded machine can be seconds behind the plant).
FLUSH_AT_END = 15.0
#: Seconds without a plant on the graph, mid-run and with no final status heard, after which
#: a node gives up (the plant was killed, or its last word was lost).
PLANT_LOST_S = 5.0
#: Seconds between two checks of a finishing node's acknowledgements.
FLUSH_POLL_S = 0.005
#: Seconds a node stopped by a signal (or the plant, on another node's stop) waits for the same
#: (its "stopped" status above all): the whole graph is to be gone within 2 s of a Ctrl-C,
#: and the process still has its node, executor and DDS participant to take down after it.
FLUSH_AT_STOP = 1.5
#: Longest stretch the executor runs in C++ before the spin loop checks the context again [s].
SPIN_CHECK_S = 0.1
#: Seconds the teardown (destroy, shutdown) may take before the process exits anyway, with the
#: node's own exit code (its work is done by then: bag closed, last messages acknowledged).
TEARDOWN_S = 3.0
#: Seconds into the teardown at which a teardown still running writes every thread's stack to the log.
TEARDOWN_DUMP_S = TEARDOWN_S - 0.5
#: Seconds an in-process teardown (``release_context``: a composed graph, ``fo-quad swap``,
#: ``replay``, the floors) may take before the process exits with RELEASE_EXIT; one that works
#: takes well under a second.  Every thread's stack goes to stderr RELEASE_DUMP_S into it.
RELEASE_S = 15.0
RELEASE_DUMP_S = 10.0
#: Exit code of a process whose in-process teardown hung (EX_SOFTWARE).
RELEASE_EXIT = 70
#: The signal on which a node writes every thread's stack to its log and carries on (the
#: bringup sends it to a node that does not exit before it kills it).
DUMP_SIGNAL = signal.SIGUSR1


#: Niceness the recorder takes with a realtime plant: on two cores the plant and the loops,
#: which have a deadline, then win each wake-up against it.
NICE_OFF_PATH = 10

#: Whether this process runs one node (``run_node``); a composed process shares its priority.
_PROCESS = {"own": False, "niced": False}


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


def _did_you_mean(name: str, known: Sequence[str]) -> str:
    """`` (did you mean 'x'?)`` for the known name closest to a mistyped ``name``, or ``""``."""
    import difflib

    m = difflib.get_close_matches(name, known, n=1)
    return f" (did you mean {m[0]!r}?)" if m else ""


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


class FoQuadNode(HealthMixin, ExternalLoopsMixin):
    """Mixin for fo_quad nodes: status topic, readiness, a finish flag and exit code (its
    ``/diagnostics`` from :class:`HealthMixin`, the loops of other projects' nodes from
    :class:`ExternalLoopsMixin`).

    A node is *ready* when each of its stream publishers has matched the number of
    subscriptions the contract expects for the running ``graph_nodes``.
    """

    exit_code: int = 0
    finishing: bool = False
    finished: bool = False
    _watches_plant: bool = False   # every node but the plant (which has timeouts of its own)

    def setup_common(self, node_name: str, graph_nodes: Sequence[str]) -> None:
        """Create the status publisher and the readiness bookkeeping of node ``node_name``."""
        self.done_future = Future()
        _NODES.append(self)
        self._graph_nodes = tuple(graph_nodes)
        self._status_pub = self.create_publisher(String, f"status/{node_name}", profile("latched"))
        self._status: Dict[str, Any] = {"node": node_name, "ready": False, "graph": list(self._graph_nodes)}
        self._String = String
        self._watch: List[tuple] = []
        self._watch_sub: List[str] = []
        self._by_name = BY_NAME
        self._t_setup = time.monotonic()
        self._plant_state: Optional[str] = None
        self._plant_seen_at = time.monotonic()
        self._plant_check_at = 0.0
        self._peer_status: Dict[str, Dict[str, Any]] = {}
        self.setup_external_loops()
        if node_name != "plant":   # the plant waits for the others with a timeout of its own
            declare(self, "startup_timeout", 120.0, spec=STARTUP_TIMEOUT)
            declare(self, "stall_timeout", STALL_S, spec=STALL_TIMEOUT)
            self._watches_plant = True
            self._mark: Any = None
            self._mark_at = time.monotonic()
            self.create_subscription(String, "status/plant", self._note_plant_state, profile("latched"))
        for peer in NODES:
            if peer not in (node_name, "plant"):
                self.create_subscription(String, f"status/{peer}", self._peer_cb(peer), profile("latched"))
        self._stop_timer = self.wall_timer(0.05, self._check_stop)
        self.setup_health()

    # ---- streams: DDS, or the process's intra-process bus (fo_quad_msgs.ros.intra) ------
    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        """A publisher; a stream's goes through the bus when one is active in this context."""
        pub = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        bus = bus_of(self) if on_bus(topic) else None
        return pub if bus is None else bus.publisher(self, topic, pub)

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """A subscription; a raw stream subscription is the bus's when one is active."""
        bus = bus_of(self) if on_bus(topic) and kwargs.get("raw") else None
        if bus is None:
            return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)
        return bus.subscribe(self, topic, callback)

    def destroy_subscription(self, subscription) -> bool:
        """Destroy a subscription (a bus subscription leaves the bus)."""
        if isinstance(subscription, BusSubscription):
            subscription.bus.unsubscribe(subscription)
            return True
        return super().destroy_subscription(subscription)

    def _check_undeclared_parameters(self, parameter_list) -> None:
        """Refuse a set of a parameter the node does not have, naming it (and its likely
        intended name): rclpy's own check names none (``undeclared parameter(s): []``).
        """
        unknown = [p.name for p in parameter_list if p.name not in self._parameters]
        if unknown and not self._allow_undeclared_parameters:
            from rclpy.exceptions import ParameterNotDeclaredException

            known = sorted(self._parameters)
            hints = [repr(n) + _did_you_mean(n, known) for n in unknown]
            raise ParameterNotDeclaredException(
                f"{', '.join(hints)}: {self.get_name()} has no such parameter; `ros2 param list "
                f"{self.get_fully_qualified_name()}` lists its {len(known)} parameters")

    def refuse_fixed_parameters(self, live: frozenset = LIVE_PARAMETERS) -> None:
        """Reject a set (``ros2 param set``) of every parameter but ``live``, with the reason:
        the node reads them once, at start, so rclpy's default acceptance would report a change
        that never happens.  Call it after the last ``declare``; a live parameter's own value
        check is a callback of the node's.
        """
        def check(params):
            for p in params:
                if p.name not in live:
                    return SetParametersResult(successful=False, reason=(
                        f"{p.name} is fixed for a run; restart the {self.get_name()} to change it"))
            return SetParametersResult(successful=True)
        self.add_on_set_parameters_callback(check)

    def warn_unknown_overrides(self) -> None:
        """Warn of each parameter given at start (``-p``, ``--params-file``) that the node does
        not have, with its likely intended name: rclpy ignores such a value without a word, so
        ``-p duraton:=5`` would run the default.
        """
        known = sorted(self._parameters)
        for n in sorted(n for n in self._parameter_overrides if n not in self._parameters):
            self.get_logger().warning(
                f"parameter {n!r} given at start is ignored: {self.get_name()} has no such parameter"
                + (_did_you_mean(n, known)
                   or f"; `ros2 param list {self.get_fully_qualified_name()}` lists the {len(known)} it has"))

    def wall_timer(self, period: float, callback):
        """A timer on the steady clock: it runs with ``use_sim_time`` too, where a ROS-time
        timer would wait for a ``/clock`` that only starts once every node is ready.
        """
        if not hasattr(self, "_steady_clock"):
            self._steady_clock = RosClock(clock_type=ClockType.STEADY_TIME)
        return self.create_timer(period, callback, clock=self._steady_clock)

    def _note_plant_state(self, msg) -> None:
        try:
            st = json.loads(msg.data)
        except ValueError:
            return
        self._plant_state = st.get("state")
        if self.run_started() and not self._external_fixed:
            self.fix_external_loops(st.get("external") or {})
        self.on_plant_status(st)

    def on_plant_status(self, status: Dict[str, Any]) -> None:
        """Hook: the plant's status changed; by default a node leaves once the run is over."""
        if status.get("state") in FINAL_STATES:
            # the run is over: give a lagging recorder time to take the last steps
            self.finish(0, flush=True, within=FLUSH_AT_END)

    def _check_stop(self) -> None:
        if self.finishing:
            return
        sig = _STOP["sig"]
        if sig is not None and _STOP["only"] in (None, self.get_name()):
            self.on_stop(signal.Signals(sig).name)
            return
        if self.run_started() and self._plant_state not in FINAL_STATES and self._watches_plant:
            self._watch_plant()
            if self.finishing:
                return
        if (self._plant_state is None or self._plant_state == "waiting") and self._watches_plant \
                and time.monotonic() - self._t_setup > self._startup_timeout:
            waiting = self.unmatched()
            if self._plant_state is None:
                waiting.append(f"the plant ({self.resolve_topic_name('status/plant')}: nothing heard)")
            else:
                waiting.append("the plant's start (it is still waiting for the graph)")
            reason = f"startup timeout after {self._startup_timeout:g} s: waited for {', '.join(waiting)}"
            self.get_logger().error(reason)
            self.publish_status(state="error", error=reason)
            self.finish(1, flush=True)

    @property
    def _startup_timeout(self) -> float:
        return self.get_parameter("startup_timeout").value   # (a `ros2 param set` counts at once)

    @property
    def _stall_timeout(self) -> float:
        return self.get_parameter("stall_timeout").value

    def _watch_plant(self) -> None:
        now = time.monotonic()
        if now - self._plant_check_at < 0.25:
            return
        if now - self._plant_check_at > SELF_PAUSE_S:
            self._mark_at = now   # this node was the one stopped: its inputs wait unread
        self._plant_check_at = now
        if self.count_publishers(self.resolve_topic_name("status/plant")) > 0:
            self._plant_seen_at = now
            # A plant on the graph that no longer steps (hung in a C call, say: its DDS
            # participant lives on, so it never leaves) would otherwise keep every node waiting.
            mark = self.progress_mark()
            if mark is None:
                return
            if mark != self._mark:
                self._mark, self._mark_at = mark, now
            elif now - self._mark_at > self._stall_timeout:
                self.on_plant_stalled(now - self._mark_at)
        elif now - self._plant_seen_at > self.plant_lost_after():
            self.on_plant_lost()

    def progress_mark(self) -> Any:
        """Hook: a value that changes whenever the run advances as this node sees it (the last
        step it computed or sent, the last message it took); ``None``: no stall watch.
        """
        return None

    def stall_reason(self, silent_s: float) -> str:
        """What :meth:`on_plant_stalled` says: how long the plant has been on the graph without a step."""
        return (f"the plant has not stepped for {silent_s:.0f} s (stall_timeout {self._stall_timeout:g} s), "
                f"though it is still on the graph: it is stuck (kill -USR1 its pid for its stacks); giving up")

    def on_plant_stalled(self, silent_s: float) -> None:
        """Hook: the plant is on the graph but has not stepped for ``stall_timeout``; the node leaves (exit 1)."""
        reason = self.stall_reason(silent_s)
        self.get_logger().error(reason)
        self.publish_status(state="error", error=reason)
        self.finish(1, flush=True, within=FLUSH_AT_STOP)

    def plant_lost_after(self) -> float:
        """Seconds without a plant mid-run before :meth:`on_plant_lost` (default :data:`PLANT_LOST_S`)."""
        return PLANT_LOST_S

    def on_plant_lost(self) -> None:
        """Hook: the plant left mid-run without a final status; by default the node leaves (exit 1)."""
        reason = "the plant left the graph without a final status (killed?)"
        self.get_logger().error(reason)
        self.publish_status(state="error", error=reason)
        self.finish(1, flush=True, within=FLUSH_AT_STOP)

    def on_stop(self, signame: str) -> None:
        """Stop on a signal: say so on the status topic (the plant ends the run) and finish."""
        self.get_logger().info(f"{signame}: stopping")
        self.publish_status(state="stopped", reason=signame)
        self.finish(128 + signal.Signals[signame].value, flush=True, within=FLUSH_AT_STOP)

    def watch_ready(self, topic: str, publisher) -> None:
        """Count ``publisher`` among those that must be matched before ready."""
        self._watch.append((topic, publisher))

    def watch_subscription(self, topic: str, subscription=None) -> None:
        """Count a subscription among those that must see their publisher before ready.

        A writer can see a reader before the reader sees the writer; samples sent in
        that window are lost to a volatile reader, so both sides are waited for.  With the
        ``subscription`` object the reader's own match count is used (the reader has
        matched the writer: nothing the writer sends from then on is dropped); without it,
        the ROS graph's publisher count (discovery only).
        """
        self._watch_sub.append((topic, subscription))

    def publishers_matched(self) -> bool:
        """True when every watched publisher has its expected subscriptions and every
        watched subscription has discovered its publisher.
        """
        return not self.unmatched()

    def unmatched(self) -> List[str]:
        """Watched topics still short of subscriptions (or of their publisher)."""
        out = []
        for t, p in self._watch:
            n = expected_subscribers(t, self._graph_nodes)
            if p.get_subscription_count() < n:
                out.append(f"{t} ({p.get_subscription_count()}/{n})")
        external = self.external_loops()
        for t, sub in self._watch_sub:
            pub = self._by_name[t].publisher
            if pub not in self._graph_nodes or (pub in external and t not in LOOP_OUTPUTS[pub]):
                continue   # (an external loop publishes only its commands: no status, no diagnostics)
            if self.count_publishers(self.resolve_topic_name(t)) < 1:
                out.append(f"{t} (no publisher yet)")
            elif sub is not None and sub.get_publisher_count() < 1:
                out.append(f"{t} (publisher not matched yet)")
        return out

    # ---- who is in the graph ------------------------------------------------------
    def _peer_cb(self, name: str):
        def cb(msg):
            try:
                st = json.loads(msg.data)
            except ValueError:
                return
            if not self.run_started():
                # A peer, or a node a peer knows of (its status lists its graph), joins ours.
                for n in [name] + [g for g in st.get("graph", ()) if g in NODES]:
                    if n not in self._graph_nodes and n != self._status["node"]:
                        self.join_graph(n)
            self._peer_status[name] = st
            self.on_peer_status(name, st)
        return cb

    def run_started(self) -> bool:
        """Whether the plant has started the run (the graph is fixed from then on)."""
        return self._plant_state not in (None, "waiting")

    def join_graph(self, name: str) -> None:
        """Count node ``name`` in the graph: found on its status topic, so wait for it too.

        ``graph_nodes`` names the nodes a node waits for at the start; a node that shows up
        before the run starts (a recorder started by hand, say) joins, so it hears the
        run from step 0.  Every status carries the node's graph, so a node also learns of
        nodes its peers found.  Readiness is withdrawn until the new node is matched too.
        """
        self._graph_nodes = self._graph_nodes + (name,)
        self.get_logger().info(f"{name} found in the graph: waiting for it too")
        self.publish_status(ready=False, graph=list(self._graph_nodes))
        self.on_graph_grew(name)

    def on_graph_grew(self, name: str) -> None:
        """Hook: node ``name`` joined the graph before the start."""

    def on_peer_status(self, name: str, status: Dict[str, Any]) -> None:
        """Hook: the status of node ``name`` changed."""

    def publish_status(self, **fields_: Any) -> None:
        """Publish the node's status (latched JSON) with ``fields_`` merged in; ``/diagnostics``
        too when the node's health changed.
        """
        self._status.update(fields_)
        if hasattr(self, "_diagnostics_pub"):
            # before the status: a recorder closes its bag soon after a final status, and the
            # health that says so is to be in it
            self.publish_diagnostics()
        msg = self._String()
        msg.data = strict_json(self._status, default=str)
        self._status_pub.publish(msg)

    def finish(self, code: int = 0, *, flush: bool = False, within: float = 2.0) -> None:
        """End the node: ``run_node`` returns ``code``; the first call decides, later ones are ignored.

        ``flush`` first waits (up to ``within`` seconds in all) until every subscriber
        acknowledged what each of the node's publishers sent, so neither a final
        ``done``/``error`` nor the last steps' commands or diagnostics are lost when the
        process exits (a recorder on a loaded machine can be seconds behind).  The node keeps
        spinning meanwhile: a reader only acknowledges what its node takes, so nodes that all
        waited blocked would wait on one another.  ``finishing`` is true from the first call,
        ``finished`` once the wait is over.
        """
        if self.finishing:
            return
        self.finishing = True
        pubs = getattr(self, "publishers", ()) if flush else ()
        if not flush or not pubs:
            self._finished(code)
            return
        self._flush = (time.monotonic() + within, code, list(pubs))
        self._flush_timer = self.wall_timer(FLUSH_POLL_S, self._poll_flush)
        self._poll_flush()

    def _poll_flush(self) -> None:
        if self.finished:
            return
        end, code, pubs = self._flush
        try:
            pubs[:] = [p for p in pubs if not p.wait_for_all_acked(Duration(seconds=0))]
        except Exception:  # pragma: no cover - best effort (a publisher destroyed meanwhile)
            pubs.clear()
        if (not pubs and not self._recorder_still_reading()) or time.monotonic() >= end:
            self._flush_timer.cancel()
            self._finished(code)

    def _recorder_still_reading(self) -> bool:
        """Whether a recorder is there and has not yet taken its last message.

        An acknowledged message can still wait, unread, in the recorder's queue, and Fast DDS
        drops the unread messages of a writer that leaves; so a finishing node stays until the
        recorder says it has done recording (or leaves, or ``within`` runs out).
        """
        # (Any recorder on the status topic counts, in the graph or not: one whose status came
        # after the plant's start is recording this run all the same.)
        if self._status["node"] == "recorder":
            return False
        if self._peer_status.get("recorder", {}).get("done_recording"):
            return False
        return self.count_publishers(self.resolve_topic_name("status/recorder")) > 0

    def _finished(self, code: int) -> None:
        self.exit_code = code
        self.finished = True
        fut = getattr(self, "done_future", None)
        if fut is not None and not fut.done():
            fut.set_result(code)


def run_node(factory: Callable[..., Any], args: Optional[List[str]] = None,
             *, executor_kind: Optional[str] = None, name: str = "") -> int:
    """Init rclpy, build the node, spin until it finishes or is interrupted; return its code."""
    prepare_environment()
    argv = sys.argv[1:] if args is None else list(args)
    if "-h" in argv or "--help" in argv:
        print(_usage(factory, name))
        return 0
    take_stop_signals()
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except rclpy._rclpy_pybind11.RCLError as exc:   # a bad --ros-args (say, a params file it cannot read)
        print(f"{name or 'node'}: cannot start: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    node = ex = None
    code = 0
    _PROCESS["own"] = True
    try:
        node = factory()
        node.warn_unknown_overrides()
        ex = make_executor(executor_kind)
        ex.add_node(node)
        spin(ex, node)
        code = node.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except FoQuadError as exc:  # a node rejects its parameters at start-up
        rclpy.logging.get_logger("fo_quad").error(str(exc))
        code = 2
    except ParameterException as exc:   # a -p value of the wrong type or out of its declared range
        rclpy.logging.get_logger("fo_quad").error(f"{name or 'node'}: bad parameter: {exc}")
        code = 2
    finally:
        # The node's work is done (its bag closed, its last messages acknowledged); a DDS
        # teardown that hangs (a Fast DDS livelock in the participant's destruction, seen in CI;
        # it holds the interpreter lock) must not keep the process, and every wait on it, alive.
        # (The guards start after close(): a recorder compressing a long bag takes its time.)
        # Neither needs the interpreter lock: faulthandler writes every thread's stack to the
        # log, then a C timer exits with the node's own code.
        try:
            if node is not None and hasattr(node, "close"):
                node.close()
        finally:
            with teardown_guard(TEARDOWN_DUMP_S, TEARDOWN_S, code):
                if node is not None:
                    node.destroy_node()
                # The executor holds the node's handles in use, and rcl finalizes the node, and
                # with it the DDS participant, only once they are released: so the executor goes
                # here, inside the guards, not when this function returns (a teardown that
                # deadlocked there, in Fast DDS's participant destruction, hung the process for good).
                ex = None
                rclpy.try_shutdown()
                # the DDS participant goes now (its shared-memory files with it), not at exit
                get_default_context().destroy()
    return code


def _usage(factory: Callable[..., Any], name: str) -> str:
    """``--help`` of a node executable: how to start it and where its parameters are told."""
    doc = (sys.modules[factory.__module__].__doc__ or "").strip()
    usage = f"usage: ros2 run fo_quad {name or '<node>'} [--ros-args -p NAME:=VALUE ... | --params-file FILE]"
    return (f"{usage}\n\n{doc}\n\n"
            "Parameters, their units and ranges: ros2 param describe on the running node, "
            "or docs/node_graph.md.")


def spin(ex, *nodes) -> None:
    """Spin ``ex`` until every node in ``nodes`` has finished (or the context shuts down).

    Each node's ``done_future`` ends the wait: the EventsExecutor then runs every message and
    timer in C++ without coming back to Python between them (one ``spin_once`` a message cost
    the recorder about a seventh of its time).  The timeout only bounds how long a context
    shut down from outside goes unseen.
    """
    ctx = ex.context
    if isinstance(ex, SingleThreadedExecutor) and len(nodes) == 1:
        ex.spin_until_future_complete(nodes[0].done_future)
        return
    for node in nodes:
        while ctx.ok() and not node.finished:
            ex.spin_until_future_complete(node.done_future, SPIN_CHECK_S)
