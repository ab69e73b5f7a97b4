"""The bare rclpy floor of a lockstep step, measured the way the graph talks.

``two_process_round_trips``: one process publishes an Odometry on ``floor/ping``, a second
answers each with a WrenchStamped on ``floor/pong`` (the plant's odometry out, a controller's
command back), with the graph's QoS and executor; round trips per second.  A lockstep step
is three such hops in sequence (plant -> position loop -> attitude loop -> plant), so the
step floor over processes is two thirds of the round-trip rate.

``one_process_message_cost``: the same ping-pong between two nodes of one process under one
executor (as a composed graph runs): seconds per message delivered.  A composed step moves
seven messages (eight until the reference sent its samples in segments), so its floor is one
over seven times that.

Run as a module, ``pong`` is the answering side (``python -m fo_quad_sim.bench.ros.pingpong pong``).
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import time
from typing import Any, Dict, FrozenSet, Optional, Tuple

import rclpy
from rclpy.task import Future
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry

from fo_quad_msgs.ros.environment import prepare_environment
from fo_quad_msgs.ros.runtime import make_executor, release_context
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.spawn import cpu_seconds, module_argv, pin_to, running_on

__all__ = ["two_process_round_trips", "one_process_message_cost", "floor", "floor_of", "graph_shaped_floor", "SHAPE"]


def _pong_node(ctx, name: str = "fo_quad_floor_pong"):
    node = rclpy.create_node(name, context=ctx)
    pub = node.create_publisher(WrenchStamped, "floor/pong", profile("control"))
    reply = WrenchStamped()

    def cb(msg):
        reply.header.stamp = msg.header.stamp
        pub.publish(reply)

    node.create_subscription(Odometry, "floor/ping", cb, profile("control"))
    return node


def _ping_node(ctx, name: str = "fo_quad_floor_ping"):
    node = rclpy.create_node(name, context=ctx)
    pub = node.create_publisher(Odometry, "floor/ping", profile("control"))
    state = {"n": 0}
    msg = Odometry()

    def send():
        msg.header.stamp.nanosec = state["n"] % 1_000_000_000
        pub.publish(msg)

    def cb(_reply):
        if not state.get("go"):
            return
        state["n"] += 1
        if time.monotonic() < state["until"]:
            send()
        else:
            state["go"] = False
            state["done"].set_result(True)

    state["sub"] = node.create_subscription(WrenchStamped, "floor/pong", cb, profile("control"))
    return node, pub, state, send


def _spin_until(ex, fut, limit: float) -> None:
    """Spin ``ex`` until ``fut`` is done, the context shuts down or the monotonic ``limit``."""
    while not fut.done() and ex.context.ok() and time.monotonic() < limit:
        ex.spin_until_future_complete(fut, 0.1)


def _measure(ex, node, pub, state, send, seconds: float, timeout: float = 20.0) -> float:
    t_end = time.monotonic() + timeout

    def matched():
        return pub.get_subscription_count() >= 1 and state["sub"].get_publisher_count() >= 1

    while not matched() and time.monotonic() < t_end:
        ex.spin_once(timeout_sec=0.05)
    if not matched():
        raise RuntimeError("floor: the answering side never matched")
    time.sleep(0.5)   # let both sides finish matching (reader side too)
    for _ in range(10):
        ex.spin_once(timeout_sec=0.01)
    state["done"] = Future()
    state["n"] = 0
    t0 = time.monotonic()
    state["until"] = t0 + seconds
    state["go"] = True
    send()
    # spun as the nodes spin (until a future, see fo_quad_msgs.ros.node.spin); the last
    # reply after ``seconds`` ends it
    _spin_until(ex, state["done"], t0 + seconds + 10.0)
    state["go"] = False
    if not state["done"].done():
        raise RuntimeError("floor: the ping-pong stalled (a reply never came)")
    return state["n"] / (time.monotonic() - t0)


def two_process_round_trips(seconds: float = 3.0, executor: Optional[str] = None,
                            cpus: Optional[Tuple[FrozenSet[int], FrozenSet[int]]] = None) -> float:
    """Round trips per second between two processes (Odometry out, WrenchStamped back).

    ``cpus``: the CPUs of this process's side and of the other process (as the graph's node
    processes are placed, :func:`fo_quad_msgs.spawn.cpu_plan`); None: where the scheduler puts them.
    """
    with running_on(cpus[0] if cpus else None):
        return _two_process_round_trips(seconds, executor, cpus[1] if cpus else None)


def _two_process_round_trips(seconds, executor, pong_cpus) -> float:
    prepare_environment()
    env = dict(os.environ)
    if executor:
        env["FO_QUAD_EXECUTOR"] = executor
    pong = subprocess.Popen(module_argv("fo_quad_sim.bench.ros.pingpong", env) + ["pong"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            preexec_fn=functools.partial(pin_to, pong_cpus) if pong_cpus else None)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = ex = None
    try:
        node, pub, state, send = _ping_node(ctx)
        ex = make_executor(executor, context=ctx)
        ex.add_node(node)
        return _measure(ex, node, pub, state, send, seconds)
    finally:
        pong.terminate()
        try:
            pong.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pong.kill()
        release_context(ctx, ex, [node])


def one_process_message_cost(seconds: float = 3.0, executor: Optional[str] = None) -> float:
    """Seconds per message delivered between two nodes of one process, one executor."""
    prepare_environment()
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = other = ex = None
    try:
        node, pub, state, send = _ping_node(ctx)
        other = _pong_node(ctx)
        ex = make_executor(executor, context=ctx)
        ex.add_node(node)
        ex.add_node(other)
        rate = _measure(ex, node, pub, state, send, seconds)   # round trips: two messages each
        return 1.0 / (2.0 * rate)
    finally:
        release_context(ctx, ex, [node, other])


def floor(seconds: float = 3.0, control_dt: float = 0.001, executor: Optional[str] = None) -> Dict[str, float]:
    """The lockstep floors as real-time factors at ``control_dt``: over processes and composed."""
    rt = two_process_round_trips(seconds, executor)
    cost = one_process_message_cost(seconds, executor)
    return floor_of(rt, cost, control_dt)


def floor_of(rt: float, cost: float, control_dt: float = 0.001) -> Dict[str, float]:
    """The step floors of ``rt`` two-process round trips per second and ``cost`` seconds a
    message in one process.
    """
    steps_proc = rt * 2.0 / 3.0          # three hops a step, two a round trip
    steps_comp = 1.0 / (7.0 * cost)      # seven messages a step
    return {"round_trips_per_s": round(rt, 1), "message_cost_us": round(cost * 1e6, 2),
            "processes_floor_steps_per_s": round(steps_proc, 1), "composed_floor_steps_per_s": round(steps_comp, 1),
            "processes_floor_real_time_factor": round(steps_proc * control_dt, 3),
            "composed_floor_real_time_factor": round(steps_comp * control_dt, 3)}


# --- the graph's shape with nothing computed --------------------------------------------------

#: role -> (subscribes, publishes) on the graph's topics (under ``floor/``), as the five nodes do
SHAPE = {
    "plant": (("cmd/thrust", "cmd/torque"), ("clock", "odom")),
    # The reference sends its segments ahead and wakes only for the plant's progress statuses
    # (a few a simulated tenth of a second): nothing a step.
    "reference": ((), ()),
    "position": (("odom",), ("cmd/thrust", "cmd/attitude", "diagnostics/position")),
    "attitude": (("odom", "cmd/attitude"), ("cmd/torque", "diagnostics/attitude")),
    "recorder": (("clock", "odom", "cmd/thrust", "cmd/attitude", "cmd/torque",
                  "diagnostics/position", "diagnostics/attitude"), ()),
}


def _shape_types():
    from fo_quad_msgs.contract import BY_NAME
    from fo_quad_msgs.ros.types import msg_class

    return {name.lstrip("/"): msg_class(t.type) for name, t in BY_NAME.items()}


def _shape_bytes() -> Dict[str, Any]:
    """One message per topic, serialized as the nodes send it (their templates and layouts)."""
    from fo_quad_control.contract import diagnostics_layout
    from fo_quad_msgs.ros.layout import FixedLayoutPublisher
    from fo_quad_msgs.ros.codecs import clock_packer, odometry_packer, stamped_packer

    w, a = WrenchStamped(), Vector3Stamped()
    diag = {loop: FixedLayoutPublisher(None, diagnostics_layout(loop)) for loop in ("position", "attitude")}
    return {"clock": clock_packer(), "odom": odometry_packer(),
            "cmd/thrust": stamped_packer(w, ("wrench.force.z",)), "cmd/torque": stamped_packer(
                w, ("wrench.torque.x", "wrench.torque.y", "wrench.torque.z")),
            "cmd/attitude": stamped_packer(a, ("vector.x", "vector.y", "vector.z")),
            "diagnostics/position": diag["position"], "diagnostics/attitude": diag["attitude"]}


def _shape_node(ctx, role: str, state: Optional[dict] = None):
    """A node of ``role`` that forwards stamps along the graph's topics and computes nothing."""
    from fo_quad_sim.offline.bagio import cdr_stamp_ns

    node = rclpy.create_node(f"fo_quad_floor_{role}", context=ctx)
    types, pk = _shape_types(), _shape_bytes()
    subs, pubs_ = SHAPE[role]
    pubs = {t: node.create_publisher(types[t], f"floor/{t}", profile("clock" if t == "clock" else "control"))
            for t in pubs_}
    need = subs   # what a step waits for (the position loop's reference came ahead)
    have: Dict[str, set] = {t: set() for t in need}
    n_pos, n_att = len(pk["diagnostics/position"].labels), len(pk["diagnostics/attitude"].labels)
    step = 1_000_000

    def send(ns: int) -> None:
        if role == "plant":   # odometry first, as the plant sends it
            pubs["odom"].publish(pk["odom"](ns, [0.0] * 12))
            pubs["clock"].publish(pk["clock"](ns))
        elif role == "position":
            pubs["cmd/thrust"].publish(pk["cmd/thrust"](ns, (20.0,)))
            pubs["cmd/attitude"].publish(pk["cmd/attitude"](ns, (0.0, 0.0, 0.0)))
            pubs["diagnostics/position"].publish(pk["diagnostics/position"].serialize([0.0] * n_pos))
        elif role == "attitude":
            pubs["cmd/torque"].publish(pk["cmd/torque"](ns, (0.0, 0.0, 0.0)))
            pubs["diagnostics/attitude"].publish(pk["diagnostics/attitude"].serialize([0.0] * n_att))

    def make_cb(topic):
        def cb(data):
            if role == "recorder":
                bytes(data)   # the recorder copies each message out
                return
            if topic not in have:
                return
            ns = cdr_stamp_ns(data)
            have[topic].add(ns)
            if all(ns in have[t] for t in need):
                for t in need:
                    have[t].discard(ns)
                if role == "plant":
                    if state is not None:
                        state["steps"] += 1
                        if state.get("go") and time.monotonic() < state["until"]:
                            send(ns + step)
                        elif state.get("go"):
                            state["go"] = False
                            state["done"].set_result(True)
                else:
                    send(ns)
        return cb

    subs_ = [node.create_subscription(types[t], f"floor/{t}", make_cb(t),
                                      profile("clock" if t == "clock" else "control"), raw=True) for t in subs]
    return node, pubs, subs_, send


def graph_shaped_floor(seconds: float = 3.0, executor: Optional[str] = None, timeout: float = 30.0,
                       stats: Optional[Dict[str, float]] = None,
                       cpus: Optional[Dict[str, FrozenSet[int]]] = None) -> float:
    """Lockstep steps per second of the graph's five processes when they compute nothing: the
    same topics, fan-out, message types (sent as the nodes send them), QoS and executor.

    With a dict ``stats``, also puts there ``cpu_us_per_step``: the CPU time of the five
    processes (this one, which plays the plant, and the four helpers) while they stepped, per
    step: what moving a step's messages costs, to set beside the graph's CPU a step; and
    ``cpu_us_per_step_by_role``: the same for each process, keyed by the role it plays
    (``plant``, ``reference``, ``position``, ``attitude``, ``recorder``; :data:`SHAPE`).

    ``cpus``: the CPUs of each role's process, keyed by role (the graph's placement); a role
    not in it runs where the scheduler puts it.
    """
    cpus = dict(cpus or {})
    if cpus:
        # a stand-in placed nowhere runs where this process may, not where its plant side is held
        free = frozenset(os.sched_getaffinity(0))
        cpus.update({r: free for r in ("reference", "position", "attitude", "recorder") if not cpus.get(r)})
    with running_on(cpus.get("plant")):
        return _graph_shaped_floor(seconds, executor, timeout, stats, cpus)


def _graph_shaped_floor(seconds, executor, timeout, stats, cpus) -> float:
    prepare_environment()
    env = dict(os.environ)
    if executor:
        env["FO_QUAD_EXECUTOR"] = executor
    roles = ("reference", "position", "attitude", "recorder")
    helpers = [subprocess.Popen(module_argv("fo_quad_sim.bench.ros.pingpong", env) + ["shape", role], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                preexec_fn=functools.partial(pin_to, cpus[role]) if cpus.get(role) else None)
               for role in roles]
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    node = ex = None
    try:
        state = {"steps": 0}
        node, pubs, subs, send = _shape_node(ctx, "plant", state)
        ex = make_executor(executor, context=ctx)
        ex.add_node(node)
        want = {"clock": 1, "odom": 3}   # the recorder; both loops and the recorder
        t_end = time.monotonic() + timeout

        def matched():
            return (all(p.get_subscription_count() >= want[t] for t, p in pubs.items())
                    and all(s.get_publisher_count() >= 1 for s in subs)
                    and node.count_subscribers("floor/cmd/attitude") >= 2
                    and node.count_subscribers("floor/diagnostics/position") >= 1
                    and node.count_subscribers("floor/diagnostics/attitude") >= 1)

        while not matched() and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        if not matched():
            raise RuntimeError("graph-shaped floor: the helper processes never matched")
        time.sleep(1.0)   # let every reader finish matching its writers
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        # warm up, then measure
        state.update(go=True, until=time.monotonic() + 0.5, steps=0, done=Future())
        send(0)
        _spin_until(ex, state["done"], time.monotonic() + 10.0)
        time.sleep(0.2)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.01)
        pids = [os.getpid()] + [h.pid for h in helpers]
        cpu0 = [cpu_seconds(p) for p in pids]
        t0 = time.monotonic()
        state.update(go=True, until=t0 + seconds, steps=0, done=Future())
        send(10_000_000_000)   # stamps apart from the warm-up's
        _spin_until(ex, state["done"], t0 + seconds + 10.0)
        if state["go"]:
            raise RuntimeError("graph-shaped floor: a step never completed")
        rate = state["steps"] / (time.monotonic() - t0)
        cpu1 = [cpu_seconds(p) for p in pids]
        if stats is not None and state["steps"] and None not in cpu0 + cpu1:
            per = [(b - a) / state["steps"] * 1e6 for a, b in zip(cpu0, cpu1)]
            stats["cpu_us_per_step"] = round(sum(per), 1)
            stats["cpu_us_per_step_by_role"] = {r: round(v, 1) for r, v in zip(("plant",) + roles, per)}
        return rate
    finally:
        for h in helpers:
            h.terminate()
        for h in helpers:
            try:
                h.wait(timeout=10)
            except subprocess.TimeoutExpired:
                h.kill()
        release_context(ctx, ex, [node])


def _serve(make_node) -> None:
    """Spin the node ``make_node(None)`` builds until the process is stopped (a helper process)."""
    prepare_environment()
    rclpy.init()
    node = make_node(None)
    ex = make_executor()
    ex.add_node(node)
    try:
        _spin_until(ex, Future(), math.inf)
    except (KeyboardInterrupt, Exception):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    if sys.argv[1:2] == ["pong"]:
        _serve(_pong_node)
    elif sys.argv[1:2] == ["shape"]:
        _serve(lambda ctx: _shape_node(ctx, sys.argv[2])[0])
