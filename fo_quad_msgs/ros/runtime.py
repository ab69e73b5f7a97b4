"""A node's life in its process: ``run_node`` (init, build, spin, teardown), the executor, and
the release of an rclpy context built in-process.
"""

from __future__ import annotations

import os
import sys
from typing import Any, Callable, List, Optional

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import get_default_context

from fo_quad_msgs.errors import FoQuadError
from fo_quad_msgs.ros.environment import prepare_environment
from fo_quad_msgs.ros.exits import _NODES, _PROCESS, take_stop_signals, teardown_guard

__all__ = ["run_node", "spin", "make_executor", "release_context", "SPIN_CHECK_S", "TEARDOWN_S",
           "RELEASE_S", "RELEASE_EXIT"]

#: Longest stretch the executor runs in C++ before the spin loop checks the context again [s].
SPIN_CHECK_S = 0.1
#: Seconds the teardown (destroy, shutdown) may take before the process exits anyway, with the
#: node's own exit code (its work is done by then: bag closed, last messages acknowledged).
#: Short enough that a graph stopped by one Ctrl-C is gone within 2 s even when a teardown
#: hangs; docs/node_graph.md has what healthy teardowns take.
TEARDOWN_S = 1.0
#: Seconds into the teardown at which a teardown still running writes every thread's stack to the log.
TEARDOWN_DUMP_S = TEARDOWN_S - 0.3
#: Seconds an in-process teardown (``release_context``: a composed graph, ``fo-quad swap``,
#: ``replay``, the floors) may take before the process exits with RELEASE_EXIT; one that works
#: takes well under a second.  Every thread's stack goes to stderr RELEASE_DUMP_S into it.
RELEASE_S = 15.0
RELEASE_DUMP_S = 10.0
#: Exit code of a process whose in-process teardown hung (EX_SOFTWARE).
RELEASE_EXIT = 70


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
    session) has every later publisher on the same topics deliver to every earlier reader.

    The DDS participant is destroyed in here (once the executor lets go of the nodes), and
    that destruction can deadlock inside Fast DDS while holding the interpreter lock (see
    ``run_node``).  So the same two guards, which need no interpreter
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
        # teardown that hangs (a Fast DDS livelock in the participant's destruction, which
        # holds the interpreter lock) must not keep the process, and every wait on it, alive.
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
                # deadlocks there, in Fast DDS's participant destruction, would hang the process).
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
    timer in C++ without coming back to Python between them (a ``spin_once`` a message would
    cost the recorder a Python round trip each).  The timeout only bounds how long a context
    shut down from outside goes unseen.
    """
    ctx = ex.context
    if isinstance(ex, SingleThreadedExecutor) and len(nodes) == 1:
        ex.spin_until_future_complete(nodes[0].done_future)
        return
    for node in nodes:
        while ctx.ok() and not node.finished:
            ex.spin_until_future_complete(node.done_future, SPIN_CHECK_S)
