"""The fo_quad node base: status topic, the stop path and the finish of a node.

Its parts, a module each: :mod:`~fo_quad_msgs.ros.environment` (DDS on loopback, the Fast DDS
profile), :mod:`~fo_quad_msgs.ros.exits` (stop signals, exit codes, teardown guards),
:mod:`~fo_quad_msgs.ros.parameters` (descriptors, declaration, checks of a set),
:mod:`~fo_quad_msgs.ros.readiness` (matching, peers, the watch on the plant),
:mod:`~fo_quad_msgs.ros.streams` (DDS or the intra-process bus) and
:mod:`~fo_quad_msgs.ros.runtime` (``run_node``, the executor, teardown).  The names a node
module needs are imported here from them.

Imports rclpy; the core never imports this module.
"""

from __future__ import annotations

import signal
import time
from typing import Any, Dict, List, Optional, Sequence

from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.duration import Duration
from rclpy.task import Future
from std_msgs.msg import String

from fo_quad_msgs.contract import BY_NAME, NODES
from fo_quad_msgs.jsonio import strict_json
from fo_quad_msgs.ros.environment import prepare_environment, shipped_profile
from fo_quad_msgs.ros.exits import _NODES, _STOP, exit_process, lower_priority, stop_signals_in_process
from fo_quad_msgs.ros.external import ExternalLoopsMixin
from fo_quad_msgs.ros.health import HealthMixin
from fo_quad_msgs.ros.parameters import ParametersMixin, declare, declare_dataclass, param_value
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.readiness import (FINAL_STATES, FLUSH_AT_END, FLUSH_AT_STOP, FLUSH_POLL_S, STALL_S,
                                        STALL_TIMEOUT, STARTUP_TIMEOUT, ReadinessMixin)
from fo_quad_msgs.ros.runtime import make_executor, release_context, run_node, spin
from fo_quad_msgs.ros.streams import Streams

__all__ = ["FoQuadNode", "prepare_environment", "shipped_profile", "exit_process", "run_node", "spin",
           "declare", "declare_dataclass", "param_value", "make_executor", "release_context",
           "stop_signals_in_process", "lower_priority", "FINAL_STATES", "FLUSH_AT_END", "FLUSH_AT_STOP",
           "STARTUP_TIMEOUT"]


class FoQuadNode(ParametersMixin, ReadinessMixin, HealthMixin, ExternalLoopsMixin):
    """Mixin for fo_quad nodes: status topic, readiness, a finish flag and exit code (its
    parameter checks from :class:`ParametersMixin`, readiness and peers from
    :class:`ReadinessMixin`, its ``/diagnostics`` from :class:`HealthMixin`, the loops of other
    projects' nodes from :class:`ExternalLoopsMixin`).  Stream endpoints are made through
    :attr:`streams`.

    A node is *ready* when each of its stream publishers has matched the number of
    subscriptions the contract expects for the running ``graph_nodes``.
    """

    exit_code: int = 0
    finishing: bool = False
    finished: bool = False
    _watches_plant: bool = False   # every node but the plant (which has timeouts of its own)

    @property
    def streams(self) -> Streams:
        """The node's stream endpoints: DDS, or the process's intra-process bus (:class:`Streams`)."""
        if "_streams" not in self.__dict__:
            self._streams = Streams(self)
        return self._streams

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
    def wall_timer(self, period: float, callback):
        """A timer on the steady clock: it runs with ``use_sim_time`` too, where a ROS-time
        timer would wait for a ``/clock`` that only starts once every node is ready.
        """
        if not hasattr(self, "_steady_clock"):
            self._steady_clock = RosClock(clock_type=ClockType.STEADY_TIME)
        return self.create_timer(period, callback, clock=self._steady_clock)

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

    def on_stop(self, signame: str) -> None:
        """Stop on a signal: say so on the status topic (the plant ends the run) and finish."""
        self.get_logger().info(f"{signame}: stopping")
        self.publish_status(state="stopped", reason=signame)
        self.finish(128 + signal.Signals[signame].value, flush=True, within=FLUSH_AT_STOP)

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


