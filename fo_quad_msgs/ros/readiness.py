"""Readiness and peers of a fo_quad node: which publishers and subscriptions must match before
the run, which nodes are in the graph, and what the node does when the plant stalls or leaves.
"""

from __future__ import annotations

import json
import time
from typing import Any, Dict, List

from fo_quad_msgs.contract import LOOP_OUTPUTS, NODES, expected_subscribers
from fo_quad_msgs.params import ParamSpec

__all__ = ["ReadinessMixin", "STARTUP_TIMEOUT", "STALL_TIMEOUT", "STALL_S", "FINAL_STATES", "FLUSH_AT_END",
           "FLUSH_AT_STOP", "FLUSH_POLL_S", "PLANT_LOST_S"]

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


class ReadinessMixin:
    """Readiness, peers and the watch on the plant (mixed into :class:`~fo_quad_msgs.ros.node.FoQuadNode`)."""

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

