"""``recorder`` node: writes every topic of the graph to a rosbag2 directory (MCAP).

It subscribes with serialized (raw) subscriptions, so messages are stored exactly as
they travelled, with their ros2msg schemas, and ``ros2 bag info``, Foxglove and
rosbags read the bag without this package.  Each message is stamped with the
simulated time it carries (its header stamp, a diagnostics message's ``t`` value,
else the latest stamp seen).  The scenario JSON goes to ``metadata.yaml`` custom data as well.
It also writes, into the bag only, the derived topics of :mod:`fo_quad_sim.offline.derived`
(reference path and markers, pose, tf, flown path) for 3-D viewers.

When the plant reports ``done``, ``error`` or ``interrupted`` the recorder waits until every
stream holds every step the plant ran from the step the recorder joined at (a recorder
started after the run began counts from its first message; or until no message arrived
for ``finish_grace`` seconds), then closes the bag and exits.  SIGINT/SIGTERM also close the bag (in a ``finally``).
Parameters: ``bag`` (output directory, must not exist), ``graph_nodes``,
``finish_grace``.
"""

from __future__ import annotations

import json
import os
import signal
import time
from typing import Any, Callable, List, Optional, Sequence

from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray, String

from fo_quad_msgs.contract import ANY_NODE, BY_NAME, NODES, TOPICS, TopicSpec, own_only_topics
from fo_quad_msgs.convert import DiagnosticsReader
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.ros.node import FINAL_STATES, FoQuadNode, declare, exit_process, lower_priority, run_node
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.types import msg_class
from fo_quad_sim.offline.bagio import CHUNK_FLUSH_S, CUSTOM_SCENARIO_KEY, STAMPED_TYPES, cdr_stamp_ns, typestore
from fo_quad_sim.offline.bagwriter import BagWriter
from fo_quad_sim.offline.derived import CUSTOM_DERIVED_KEY, DERIVED, Deriver
from fo_quad_sim.ros.live import LiveView, check_port

__all__ = ["RecorderNode", "main", "offered_qos", "CUSTOM_EXTERNAL_KEY"]

#: ``metadata.yaml`` custom data: the loops held by nodes of other projects (loop -> node), JSON.
CUSTOM_EXTERNAL_KEY = "fo_quad.external_loops"


def offered_qos(qos) -> list:
    """An rclpy QoS profile as ``metadata.yaml`` records a topic's offered QoS (rosbag2's form)."""
    def span(d) -> dict:
        return {"sec": d.nanoseconds // 10**9, "nsec": d.nanoseconds % 10**9}

    return [{"history": qos.history.name.lower(), "depth": qos.depth, "reliability": qos.reliability.name.lower(),
             "durability": qos.durability.name.lower(), "deadline": span(qos.deadline),
             "lifespan": span(qos.lifespan), "liveliness": qos.liveliness.name.lower(),
             "liveliness_lease_duration": span(qos.liveliness_lease_duration),
             "avoid_ros_namespace_conventions": qos.avoid_ros_namespace_conventions}]


class SimClock:
    """The simulated time of a stream of raw messages: each message's own stamp (its header
    stamp, a diagnostics message's ``t``), else the latest stamp seen on any topic.
    """

    def __init__(self):
        self.last_ns = 0

    def tap(self, typ: str, sink: Callable[[int, bytes], None]) -> Callable[[Any], None]:
        """A raw-subscription callback for type ``typ`` that calls ``sink(ns, bytes)``.

        A stamped message repeated byte for byte (sent again by a publisher) is the same
        message: passed on once.
        """
        stamped = typ in STAMPED_TYPES
        diag = (DiagnosticsReader(lambda raw, _t: deserialize_message(raw, Float64MultiArray))
                if typ == "std_msgs/msg/Float64MultiArray" else None)
        last = [None]

        def cb(data):
            raw = bytes(data)
            if stamped:
                if raw == last[0]:
                    return
                last[0] = raw
                ns = cdr_stamp_ns(data)
            else:
                t = diag.value(raw, typ, "t") if diag is not None else None
                ns = None if t is None else int(round(t * 1e9))
            if ns is None:
                ns = self.last_ns
            elif ns > self.last_ns:
                self.last_ns = ns
            sink(ns, raw)
        return cb


def tapped_topics(node, graph: Sequence[str], *, record_clock: bool, own: str = "recorder") -> List[TopicSpec]:
    """The contract's topics a tap of node ``node`` subscribes to: those published by a node
    of ``graph`` (not by ``own``) or by every node (``/diagnostics``), the global ``/clock``
    only with ``record_clock``.
    """
    return [spec for spec in TOPICS if spec.publisher != own and (spec.publisher in graph or spec.publisher == ANY_NODE)
            and (spec.name != "/clock" or record_clock)]


def serve_live(node, typestore, topics) -> Optional[LiveView]:
    """The node's live view from its ``foxglove_port`` / ``foxglove_host`` parameters (port
    ``-1``: none), advertising ``topics`` (``(resolved name, type, latched)``) and the
    derived topics; None when off.
    """
    port = node.get_parameter("foxglove_port").value
    if port == -1:
        return None
    live = LiveView(typestore, host=node.get_parameter("foxglove_host").value, port=check_port(port))
    for name, typ, latched in topics:
        live.add_topic(name, typ, latched=latched)
    for topic, (typ, latched, _what) in DERIVED.items():
        live.add_topic(node.resolve_topic_name(topic), typ, latched=latched)
    node.get_logger().info(f"live view on {live.url} (Foxglove: Open connection -> Foxglove WebSocket)")
    return live


class RecorderNode(FoQuadNode, Node):
    """The ``recorder`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("recorder", **kwargs)
        default_bag = os.path.join("bags", time.strftime("run-%Y%m%d-%H%M%S"))
        self.bag = declare(self, "bag", default_bag, "output rosbag2 directory (must not exist)")
        graph = declare(self, "graph_nodes", list(NODES), "nodes of the graph")
        self.grace = declare(self, "finish_grace", 5.0, "seconds to wait for in-flight messages at the end")
        self.compression = declare(self, "compression", "zstd", "MCAP chunk compression: zstd | lz4 | none")
        if self.compression not in ("zstd", "lz4", "none"):
            raise ConfigError(f"recorder.compression must be zstd, lz4 or none, got {self.compression!r}")
        self.setup_common("recorder", graph)
        if os.path.exists(self.bag):
            raise ConfigError(f"recorder: bag directory {self.bag!r} already exists")
        root = self.get_namespace() == "/"
        record_clock = declare(self, "record_clock", root,
                               "record the global /clock (default: only a recorder in the root namespace)")
        declare(self, "foxglove_port", -1, "also serve every recorded topic live over the Foxglove WebSocket "
                "protocol on this port (-1: off, 0: any free port)")
        declare(self, "foxglove_host", "127.0.0.1", "address the live view binds to")
        specs = tapped_topics(self, graph, record_clock=record_clock)
        self.live = None   # (close() may run if the bag cannot be opened)
        self.closed = True
        # The live view first: a port in use fails the start before the bag directory exists.
        self.live = serve_live(self, typestore(), [(self.resolve_topic_name(s.name), s.type, s.qos == "latched")
                                                   for s in specs])
        os.makedirs(os.path.dirname(os.path.abspath(self.bag)), exist_ok=True)
        # Each chunk is compressed, with its CRC, as it is written, and the file's CRC is kept as
        # its bytes go out, so closing the bag writes the summary and reads nothing back: a
        # Ctrl-C is over fast, however long the run.
        self.writer = BagWriter(self.bag, self.compression)
        ts = typestore()
        self._write = self.writer.write
        self.closed = False
        self.clock = SimClock()
        self.counts = {}
        self.first_ns = {}   # stamp of each topic's first message (a late recorder's starts later)
        self.stream = []
        self.control_dt = None   # from the scenario: the steps a late recorder did not see
        self._said_late = False
        self._have_first_reference = False
        self._external_noted = False
        for spec in specs:
            name = self.resolve_topic_name(spec.name)
            conn = self.writer.add_connection(name, spec.type, offered_qos(profile(spec.qos)))
            self.counts[spec.name] = 0
            if spec.per_step:
                self.stream.append(spec.name)
            sub = self.streams.subscription(msg_class(spec.type), spec.name,
                                            self.clock.tap(spec.type, self._sink(spec.name, name, conn)),
                                            profile(spec.qos))
            self.watch_subscription(spec.name, sub)
        # Derived topics (bag only): reference path and markers, pose, tf, flown path.
        self.deriver = Deriver(ts)
        self.derived_conns = {}
        self.derived_names = {t: self.resolve_topic_name(t) for t in DERIVED}
        for topic, (typ, latched, _what) in DERIVED.items():
            self.derived_conns[topic] = self.writer.add_connection(
                self.resolve_topic_name(topic), typ, offered_qos(profile("latched" if latched else "control")))
        self.writer.set_custom_data(CUSTOM_DERIVED_KEY, json.dumps(
            {self.resolve_topic_name(t): what for t, (_typ, _l, what) in DERIVED.items()}))
        self._reference_written = False
        self.create_subscription(String, "scenario", self._on_scenario, profile("latched"))
        self.expected = None
        self._stopping = None   # wall time of a stop signal
        self._stop_code = 0
        self.done_at = None
        self.last_rx = time.monotonic()
        self._flushed_at = time.monotonic()
        self.publish_status(ready=False, bag=os.path.abspath(self.bag),
                            **({"foxglove": self.live.url} if self.live else {}))
        self.wall_timer(0.05, self._tick)
        self.refuse_fixed_parameters()

    def _sink(self, topic, name, conn):
        live = self.live
        # Every node's health (/diagnostics) keeps coming while the run stands still: it says
        # nothing of the run's progress, which last_rx measures (a vanished or stuck plant).
        run_topic = BY_NAME[topic].publisher != ANY_NODE

        def sink(ns, raw):
            if self.closed:
                return
            self._write(conn, ns, raw)
            if not self.counts[topic]:
                self.first_ns[topic] = ns
                if ns and topic in self.stream and not self._said_late:
                    self._said_late = True
                    self.get_logger().warning(f"joined the run late: {topic} starts at t = {ns * 1e-9:.3f} s "
                                              f"in the bag; the steps before are not in it")
            self.counts[topic] += 1
            if live is not None:
                live.log(name, ns, raw)
            if topic == "odom":
                self._write_derived(self.deriver.odom(ns, raw))
            if run_topic:
                self.last_rx = time.monotonic()
            if topic == "reference" and ns == 0:
                self._have_first_reference = True
        return sink

    def _write_derived(self, items) -> None:
        for topic, ns, raw in items:
            self._write(self.derived_conns[topic], ns, raw)
            if self.live is not None:
                self.live.log(self.derived_names[topic], ns, raw)

    def _on_scenario(self, msg):
        if not self.closed:
            self.writer.set_custom_data(CUSTOM_SCENARIO_KEY, msg.data)
            try:
                dt = float(json.loads(msg.data).get("control_dt"))
                self.control_dt = dt if dt > 0 else None
            except (TypeError, ValueError, AttributeError):
                pass
            if not self._reference_written:
                self._reference_written = True
                try:
                    self._write_derived(self.deriver.reference(json.loads(msg.data)))
                except Exception as exc:  # a scenario from another tool: the bag goes on without them
                    self.get_logger().warning(f"no reference path in the bag: {exc!r}")

    def on_plant_status(self, st):
        """The run is over: note how many steps the plant ran; the bag closes once they are in."""
        rt = "diagnostics/plant"
        if st.get("mode") == "realtime":
            # The control loops come first on a busy machine: the recorder has deep queues and
            # catches up afterwards, a late loop cannot.  (In lockstep the same made no
            # difference that the machine's spread did not hide: docs/node_graph.md.)
            lower_priority(self, "realtime plant: the control loops come first")
        if st.get("mode") == "realtime" and rt in self.counts and rt not in self.stream:
            # Realtime: the plant's streams have one message per step; the controllers skip
            # steps when they fall behind, so they are not counted.
            self.stream = [t for t in self.stream if BY_NAME[t].publisher == "plant"] + [rt]
        external = st.get("external")
        if external and not self._external_noted and not self.closed:
            # A loop held by another project's node sends its commands only: the bag says so,
            # and the streams only our node of that loop publishes are not waited for.
            self._external_noted = True
            skip = {t for loop in external for t in own_only_topics(loop)}
            self.stream = [t for t in self.stream if t not in skip]
            self.writer.set_custom_data(CUSTOM_EXTERNAL_KEY, json.dumps(external))
            self.get_logger().info("external loops: " + ", ".join(f"{k} held by {v}" for k, v in
                                                                   sorted(external.items())))
        if st.get("state") in FINAL_STATES and self.expected is None:
            self.expected = int(st.get("steps", 0))
            self.done_at = time.monotonic()

    def _tick(self):
        if self.live is not None:
            self.live.tick(self.clock.last_ns)
        now = time.monotonic()
        if not self.closed and now - self._flushed_at >= CHUNK_FLUSH_S:
            # what came in is on disk within CHUNK_FLUSH_S: a recorder killed outright loses no more
            self._flushed_at = now
            self.writer.flush()
        if not self._status.get("matched") and self.publishers_matched():
            # Its readers have matched their writers (a replay waits for this: nothing sent
            # from now on is lost), before "ready", which also wants the reference of step 0.
            self.publish_status(matched=True)
        if not self._status.get("ready") and self.publishers_matched() and (
                self._have_first_reference or "reference" not in self.counts or self.run_started()):
            # Ready once the reference of step 0 is in the bag: its segment is sent before the
            # run starts (and kept for late readers), so a recorder that reported ready
            # without it could let the run start having missed it.
            self.publish_status(ready=True)
        if self.expected is None or self.closed:
            return
        short = self.short_streams()
        # Wait while messages still arrive (a loaded machine can put the recorder seconds
        # behind the plant); give up only after finish_grace seconds of silence.
        if not short or time.monotonic() - max(self.done_at, self.last_rx) > self.grace:
            if short:
                self.get_logger().warning(f"closing with streams short of {self.expected}: {short}")
            missed = {t: n for t in self.stream if (n := self.missed_at_start(t))}
            if missed:
                self.get_logger().warning(f"joined the run late: the bag lacks each stream's first steps {missed}")
            self.close()
            self.finish(self._stop_code)

    def missed_at_start(self, topic: str) -> int:
        """Steps of stream ``topic`` before its first message: 0 for a recorder there from the
        start, else the steps its first message's stamp lies after step 0 (one message a
        control step, ``control_dt`` from the scenario).
        """
        first = self.first_ns.get(topic, 0)   # (none yet: nothing missed that can be told)
        return 0 if not first or self.control_dt is None else int(round(first * 1e-9 / self.control_dt))

    def short_streams(self) -> dict:
        """The streams still short of the plant's final step count (those a late recorder
        missed at the start counted as in), with their message counts.
        """
        return {t: self.counts[t] for t in self.stream
                if not self.counts[t] or self.counts[t] + self.missed_at_start(t) < self.expected}

    def plant_lost_after(self) -> float:
        """The recorder waits ``finish_grace`` s for a vanished plant (messages may still arrive)."""
        return self.grace

    def on_plant_lost(self) -> None:
        """The plant left mid-run without a final status: close the bag with what came, exit 1."""
        if time.monotonic() - self.last_rx < self.grace:
            return   # messages still arrive: wait for them
        self.get_logger().error("the plant left the graph without a final status: closing the bag "
                                f"({sum(self.counts.values())} messages)")
        self.publish_status(state="error", error="the plant left without a final status")
        self.close()
        self.finish(1, flush=True, within=1.0)

    def progress_mark(self) -> float:
        """When the last message came in."""
        return self.last_rx

    def on_plant_stalled(self, silent_s: float) -> None:
        """The plant is on the graph but no longer steps: close the bag with what came, exit 1."""
        reason = self.stall_reason(silent_s)
        self.get_logger().error(f"{reason}: closing the bag ({sum(self.counts.values())} messages)")
        self.publish_status(state="error", error=reason)
        self.close()
        self.finish(1, flush=True, within=1.0)

    def on_stop(self, signame: str) -> None:
        """Stop on a signal: say so, record the plant's last status (how the run ended), close.

        Called every tick until finished: the bag closes once the plant's final status is in
        (the plant ends the run when it hears the recorder stopped) or after 1.5 s.
        """
        if self._stopping is None:
            self._stopping = time.monotonic()
            self._stop_code = 128 + signal.Signals[signame]
            self.get_logger().info(f"{signame}: closing the bag after the plant's last status")
            self.publish_status(state="stopped", reason=signame)
        if self.expected is not None or time.monotonic() - self._stopping > 1.5:
            self.close()
            self.finish(self._stop_code, flush=True)

    def close(self):
        """Finish the bag (its summary, CRCs and metadata.yaml); safe to call twice."""
        if not self.closed:
            self._write_derived(self.deriver.final())
            self.closed = True
            # The bag takes no more messages: the other nodes, which stay until then (their
            # unread messages vanish with them), may leave.
            self.publish_status(done_recording=True)
            self.writer.close()
            self.get_logger().info(f"bag written: {self.bag} ({sum(self.counts.values())} messages, "
                                   f"{self.compression} chunks with CRCs)")
        if self.live is not None:
            self.live.close()


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad recorder``."""
    return run_node(RecorderNode, args, name="recorder")


if __name__ == "__main__":
    exit_process(main())
