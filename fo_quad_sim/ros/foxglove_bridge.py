"""``foxglove`` node: a live view of a graph started by hand (Foxglove WebSocket protocol).

It subscribes to every topic of the graph (raw, as the recorder does) and serves them with
their ROS 2 schemas and CDR bytes over a Foxglove WebSocket server
(:mod:`fo_quad_sim.ros.live`), with the derived 3-D topics of the bag (reference path and
markers, pose, ``/tf``, flown path) and the simulated time.  In the Foxglove app (or
Lichtblick): Open connection -> Foxglove WebSocket -> ``ws://127.0.0.1:8765``, then open the
layout ``config/foxglove/fo_quad.json``.

It is an observer: the plant does not wait for it, and its subscriptions are best effort, so
a slow viewer drops messages rather than holding the graph back.  Started after the run
began, it serves from the moment it joins.  It leaves when the run is over, like the other
nodes (or on Ctrl-C).  ``fo-quad run --foxglove`` does not start it: there the recorder
serves the same view from the messages it records.

Parameters: ``foxglove_port`` (8765; 0 picks a free port, logged and put in the node's
status), ``foxglove_host`` (127.0.0.1; 0.0.0.0 serves every interface), ``graph_nodes``.
"""

from __future__ import annotations

import json
from typing import List, Optional

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from fo_quad_msgs.contract import NODES
from fo_quad_msgs.ros.node import FoQuadNode, declare, exit_process, run_node
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.types import msg_class
from fo_quad_sim.offline.bagio import typestore
from fo_quad_sim.offline.derived import DERIVED, Deriver
from fo_quad_sim.ros.live import DEFAULT_PORT, check_port
from fo_quad_sim.ros.recorder import SimClock, serve_live, tapped_topics

__all__ = ["FoxgloveNode", "main"]

#: A viewer's stream subscriptions: best effort with a short queue (a lagging viewer skips).
VIEWER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)


class FoxgloveNode(FoQuadNode, Node):
    """The ``foxglove`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("foxglove", **kwargs)
        graph = declare(self, "graph_nodes", list(NODES), "nodes whose topics are served")
        declare(self, "foxglove_port", DEFAULT_PORT, "port of the Foxglove WebSocket server (0: any free port)")
        declare(self, "foxglove_host", "127.0.0.1", "address the server binds to (0.0.0.0: every interface)")
        check_port(self.get_parameter("foxglove_port").value, "foxglove.foxglove_port")
        self.setup_common("foxglove", graph)
        specs = tapped_topics(self, graph, record_clock=self.get_namespace() == "/", own="foxglove")
        ts = typestore()
        names = {s.name: self.resolve_topic_name(s.name) for s in specs}
        self.live = serve_live(self, ts, [(names[s.name], s.type, s.qos == "latched") for s in specs])
        self.clock = SimClock()
        self.deriver = Deriver(ts)
        self.derived_names = {t: self.resolve_topic_name(t) for t in DERIVED}
        for spec in specs:
            qos = profile(spec.qos) if spec.qos == "latched" else VIEWER_QOS
            self.streams.subscription(msg_class(spec.type), spec.name,
                                      self.clock.tap(spec.type, self._sink(spec.name, names[spec.name])), qos)
        self.create_subscription(String, "scenario", self._on_scenario, profile("latched"))
        self.publish_status(ready=True, foxglove=self.live.url)
        self.wall_timer(0.05, lambda: self.live.tick(self.clock.last_ns))
        self.refuse_fixed_parameters()

    def _sink(self, topic, name):
        live = self.live

        def sink(ns, raw):
            live.log(name, ns, raw)
            if topic == "odom":
                self._derived(self.deriver.odom(ns, raw))
        return sink

    def _derived(self, items) -> None:
        for topic, ns, raw in items:
            self.live.log(self.derived_names[topic], ns, raw)

    def _on_scenario(self, msg) -> None:
        try:
            self._derived(self.deriver.reference(json.loads(msg.data)))
        except Exception as exc:  # a scenario from another tool: no reference path then
            self.get_logger().warning(f"no reference path: {exc!r}")

    def close(self) -> None:
        """Stop the server (called by ``run_node`` on the way out)."""
        self.live.close()


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad foxglove``."""
    return run_node(FoxgloveNode, args, name="foxglove")


if __name__ == "__main__":
    exit_process(main())
