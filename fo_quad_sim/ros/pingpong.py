"""The bare rclpy floor of a lockstep step, measured the way the graph talks.

``two_process_round_trips``: one process publishes an Odometry on ``floor/ping``, a second
answers each with a WrenchStamped on ``floor/pong`` (the plant's odometry out, a controller's
command back), with the graph's QoS and executor; round trips per second.  A lockstep step
is three such hops in sequence (plant -> position loop -> attitude loop -> plant), so the
step floor over processes is two thirds of the round-trip rate.

``one_process_message_cost``: the same ping-pong between two nodes of one process under one
executor (as a composed graph runs): seconds per message delivered.  A composed step moves
eight messages, so its floor is one over eight times that.

Run as a module, ``pong`` is the answering side (``python -m fo_quad_sim.ros.pingpong pong``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Dict, Optional

import rclpy
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry

from fo_quad_msgs.ros.node import make_executor, prepare_environment
from fo_quad_msgs.ros.qos import profile

__all__ = ["two_process_round_trips", "one_process_message_cost", "floor"]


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
    from rclpy.task import Future

    state["done"] = Future()
    state["n"] = 0
    t0 = time.monotonic()
    state["until"] = t0 + seconds
    state["go"] = True
    send()
    # spun as the nodes spin (short spin_once calls, see fo_quad_msgs.ros.node.spin); the
    # last reply after ``seconds`` ends it
    limit = t0 + seconds + 10.0
    while not state["done"].done() and time.monotonic() < limit:
        ex.spin_once(timeout_sec=0.1)
    state["go"] = False
    if not state["done"].done():
        raise RuntimeError("floor: the ping-pong stalled (a reply never came)")
    return state["n"] / (time.monotonic() - t0)


def two_process_round_trips(seconds: float = 3.0, executor: Optional[str] = None) -> float:
    """Round trips per second between two processes (Odometry out, WrenchStamped back)."""
    prepare_environment()
    env = dict(os.environ)
    if executor:
        env["FO_QUAD_EXECUTOR"] = executor
    pong = subprocess.Popen([sys.executable, "-m", "fo_quad_sim.ros.pingpong", "pong"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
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
        rclpy.try_shutdown(context=ctx)


def one_process_message_cost(seconds: float = 3.0, executor: Optional[str] = None) -> float:
    """Seconds per message delivered between two nodes of one process, one executor."""
    prepare_environment()
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    try:
        node, pub, state, send = _ping_node(ctx)
        other = _pong_node(ctx)
        ex = make_executor(executor, context=ctx)
        ex.add_node(node)
        ex.add_node(other)
        rate = _measure(ex, node, pub, state, send, seconds)   # round trips: two messages each
        return 1.0 / (2.0 * rate)
    finally:
        rclpy.try_shutdown(context=ctx)


def floor(seconds: float = 3.0, control_dt: float = 0.001, executor: Optional[str] = None) -> Dict[str, float]:
    """The lockstep floors as real-time factors at ``control_dt``: over processes and composed."""
    rt = two_process_round_trips(seconds, executor)
    cost = one_process_message_cost(seconds, executor)
    steps_proc = rt * 2.0 / 3.0          # three hops a step, two a round trip
    steps_comp = 1.0 / (8.0 * cost)      # eight messages a step
    return {"round_trips_per_s": round(rt, 1), "message_cost_us": round(cost * 1e6, 2),
            "processes_floor_steps_per_s": round(steps_proc, 1), "composed_floor_steps_per_s": round(steps_comp, 1),
            "processes_floor_real_time_factor": round(steps_proc * control_dt, 3),
            "composed_floor_real_time_factor": round(steps_comp * control_dt, 3)}


def _serve_pong() -> None:
    prepare_environment()
    rclpy.init()
    node = _pong_node(None)
    ex = make_executor()
    ex.add_node(node)
    try:
        while True:
            ex.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, Exception):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    if sys.argv[1:2] == ["pong"]:
        _serve_pong()
