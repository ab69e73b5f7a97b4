"""``fo-quad swap``: change the law (and gains) of both loops of a running graph at one step.

Reads the graph's simulated time from ``odom``, then sets ``controller``, the given gains
and ``swap_at`` = that time plus ``lead`` on both controller nodes, each in one atomic
``set_parameters_atomically`` call, and waits until both report the swap.  The same
``swap_at`` makes both apply it at the first step with ``t >= swap_at``; with ``ros2 param``
the same is done by setting ``swap_at`` on both nodes first, then ``controller``.
"""

from __future__ import annotations

import json
import math
import time
from typing import Any, Dict, Optional

import rclpy
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from std_msgs.msg import String

from fo_quad_msgs.convert import stamp_to_ns
from fo_quad_msgs.errors import GraphError
from fo_quad_msgs.ros.node import prepare_environment, release_context
from fo_quad_msgs.ros.qos import profile

__all__ = ["swap_both", "LOOP_NODES"]

LOOP_NODES = ("position_controller", "attitude_controller")


def _join(ns: str, name: str) -> str:
    ns = "/" + ns.strip("/") if ns.strip("/") else ""
    return f"{ns}/{name}"


def _unchanged(status: Dict[str, Any], law: str, gains: Optional[Dict[str, Any]]) -> bool:
    """Whether a node whose status is ``status`` already runs ``law`` with every gain of
    ``gains`` (``{"lqr.r": 5.0}``) at the value given (a gain of another law changes the node).
    """
    if status.get("controller") != law:
        return False
    running = status.get("gains") or {}
    for key, value in (gains or {}).items():
        name, _, field = key.partition(".")
        if name != law or field not in running or _plain(running[field]) != _plain(value):
            return False
    return True


def _plain(value: Any) -> Any:
    """A gain as JSON carries it (tuples as lists), for comparison."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _scenario_of(text: str) -> Dict[str, Any]:
    try:
        data = json.loads(text)
    except ValueError:
        return {}
    return data if isinstance(data, dict) else {}


def swap_both(law: str, gains: Optional[Dict[str, Any]] = None, *, at: Optional[float] = None,
              lead: float = 0.5, namespace: str = "", timeout: float = 20.0, log=print) -> Dict[str, Any]:
    """Swap both loops to ``law`` (with ``gains``, ``{"lqr.r": 5.0, ...}``) at one step.

    ``at``: the simulated time [s] of the swap (default: the graph's time plus ``lead``).
    Returns ``{"at": ..., "applied": {node: t}}``; raises :class:`GraphError` when a node
    is not found, rejects the change (with its reason) or does not apply it in ``timeout``.
    """
    if not (lead > 0 and math.isfinite(lead)):
        raise GraphError(f"--lead must be a positive number of seconds, got {lead!r}")
    prepare_environment()
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node("fo_quad_swap", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        clock = {"t": None}
        status: Dict[str, Dict[str, Any]] = {}
        # the newest sample only: a deep reliable queue, worked through one by one on a loaded
        # machine, put the clock read here seconds behind the graph's
        node.create_subscription(Odometry, _join(namespace, "odom"),
                                 lambda m: clock.update(t=stamp_to_ns(m.header.stamp) / 1e9), profile("latest"))
        run: Dict[str, Any] = {}
        node.create_subscription(String, _join(namespace, "scenario"),
                                 lambda m: run.update(_scenario_of(m.data)), profile("latched"))
        for n in LOOP_NODES:
            node.create_subscription(String, _join(namespace, f"status/{n}"),
                                     lambda m, n=n: status.__setitem__(n, json.loads(m.data)), profile("latched"))
        end = time.monotonic() + timeout
        while (clock["t"] is None or len(status) < 2) and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.05)
        if len(status) < 2:
            missing = [n for n in LOOP_NODES if n not in status]
            raise GraphError(f"no {', '.join(missing)} found on {_join(namespace, 'status/...')} within {timeout:g} s")
        # Find both nodes' parameter services first (discovery can take a second): the swap
        # time is taken from the graph's clock only once both can be set at once.
        clients = {}
        for n in LOOP_NODES:
            clients[n] = AsyncParameterClient(node, _join(namespace, n))
            if not clients[n].wait_for_services(timeout_sec=timeout):
                raise GraphError(f"{_join(namespace, n)}: parameter services not found within {timeout:g} s")
            # One round trip first: a service's first answer can wait for its reply path to be
            # discovered (a second or more), which the swap's lead must not have to cover.
            fut = clients[n].get_parameters(["controller"])
            ex.spin_until_future_complete(fut, timeout_sec=timeout)
            if fut.result() is None:
                raise GraphError(f"{_join(namespace, n)}: no answer to a parameter request within {timeout:g} s")
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)   # the newest odometry
        now = clock["t"] if clock["t"] is not None else 0.0   # no odometry yet: the run has not started
        when = now + lead if at is None else float(at)
        if when < now:
            raise GraphError(f"--at {when:g} s is already past: the graph is at t = {now:.3f} s")
        end_t = run.get("duration")
        if isinstance(end_t, (int, float)) and when >= end_t:
            raise GraphError(f"{'--at' if at is not None else 'the swap time'} {when:g} s is past the run's end: "
                             f"it simulates {end_t:g} s" + (f" and is at t = {now:.3f} s" if now else ""))
        same = {n: _unchanged(status[n], law, gains) for n in LOOP_NODES}
        if all(same.values()):
            log(f"both loops already run {law}{' with these gains' if gains else ''}: nothing to swap")
            return {"at": when, "applied": {n: None for n in LOOP_NODES}, "law": law}
        before = {n: int(status[n].get("swaps", 0)) for n in LOOP_NODES}
        params = [Parameter("controller", value=law), Parameter("swap_at", value=float(when))]
        params += [Parameter(k, value=v) for k, v in (gains or {}).items()]
        # both requests out at once: neither waits for the other's answer
        futs = {n: clients[n].set_parameters_atomically(params) for n in LOOP_NODES}
        for n, fut in futs.items():
            ex.spin_until_future_complete(fut, timeout_sec=timeout)
            if fut.result() is None:
                raise GraphError(f"{_join(namespace, n)}: no answer to the parameter change within {timeout:g} s")
            res = fut.result().result
            if not res.successful:
                raise GraphError(f"{_join(namespace, n)} rejected the change: {res.reason}")
        log(f"both loops -> {law} at t = {when:.3f} s (graph at t = {now:.3f} s)")
        # A loop already running ``law`` with the gains given (or none) has nothing to swap:
        # the node keeps its law and counts no swap (a repeated `fo-quad swap` waited for one).
        applied: Dict[str, Optional[float]] = {n: None for n in LOOP_NODES if same[n]}
        while len(applied) < 2 and time.monotonic() < end + timeout:
            ex.spin_once(timeout_sec=0.05)
            for n in LOOP_NODES:
                if n not in applied and int(status[n].get("swaps", 0)) > before[n]:
                    applied[n] = float(status[n].get("since", when))
        if len(applied) < 2:
            raise GraphError(f"the swap at t = {when:.3f} s was accepted but not seen applied by "
                             f"{', '.join(n for n in LOOP_NODES if n not in applied)} (did the run end first?)")
        times = {t for t in applied.values() if t is not None}
        if len(times) > 1:
            where = ", ".join(f"{n} t = {t:.3f} s" for n, t in applied.items())
            raise GraphError(f"the loops swapped at different steps ({where}): the graph passed "
                             f"t = {when:.3f} s before both had the change; a longer --lead helps")
        return {"at": when, "applied": applied, "law": law}
    finally:
        release_context(ctx, ex, [node])
