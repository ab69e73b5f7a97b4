"""Intra-process delivery of the per-step streams between nodes of one process (``--compose``).

In a composed graph the five nodes share one process and one executor.  Over DDS each message
still goes writer -> reader history -> executor event -> take -> callback, and a step makes
twelve deliveries (their cost: docs/node_graph.md).  Like rclcpp's intra-process
communication, the bus hands the very bytes a node publishes to the callbacks of the
subscriptions of the same process, in publish order, through a queue the executor drains:

* a stream publisher (a topic of QoS class ``control`` or ``clock`` in the contract) stays a
  DDS publisher, so ``ros2 topic echo``, a live viewer or a second recorder outside the
  process see every topic; it writes to DDS only while such a reader is matched;
* a stream subscription of a bus node is not a DDS subscription: it hears the publishers of
  its process only (in a composed graph every stream's publisher is one of them);
* readiness counts both: a publisher's subscription count is its DDS readers plus the bus's
  subscribers of that topic, a subscription's publisher count the bus's publishers;
* the reference's segments (QoS class ``trajectory``: transient-local, a DDS history for
  readers that join late) stay on DDS, a message every ten steps.

Delivery never runs inside ``publish`` (a node would re-enter itself: the plant's odometry
leads, through both loops, back to the plant's own command callbacks): ``publish`` queues a
callback per subscriber and, when no drain is pending, sends one empty message on the bus's
own hidden topic (``/_fo_quad_intra_<pid>_<n>/wake``, heard by this process alone).  Its
callback runs the queue and, after :data:`BUDGET_S`, sends the next wake and hands the
executor back, so timers, parameter services and status messages keep their turn: the
executor runs its events in order, and a wake waits behind them.  (A zero-period timer
re-armed each time would starve the plant's own timers: the events executor's timers are not
served in order of their due time.)  A slow timer (:data:`SAFETY_S`) sends
a wake again when the queue has waited that long (a wake sent before its subscription matched
is lost).  A callback's exception leaves the executor's spin as any
callback's does.

Lockstep only: a realtime graph's controllers keep just the newest input (QoS ``latest``),
which is a DDS history, so the bringup turns the bus on for lockstep runs alone.
"""

from __future__ import annotations

import itertools
import os
import time
from collections import defaultdict, deque
from typing import Any, Callable, Dict, List, Optional

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from std_msgs.msg import Empty

from fo_quad_msgs.contract import BY_NAME

__all__ = ["IntraProcessBus", "BusPublisher", "BusSubscription", "bus_of", "on_bus", "BUDGET_S"]

#: Wall time a drain runs the queue before it hands the executor back (timers, services).
BUDGET_S = 0.002
#: How often a stream publisher asks DDS whether a reader outside the process is matched.
EXTERNAL_CHECK_S = 0.05
#: Period of the timer that drains what a lost wake would leave queued.
SAFETY_S = 0.01
_WAKE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
_WAKE = serialize_message(Empty())
_SERIAL = itertools.count()

_BUSES: List["IntraProcessBus"] = []


def on_bus(topic: str) -> bool:
    """Whether contract topic ``topic`` (as a node names it) travels on the bus: the streams."""
    spec = BY_NAME.get(topic)
    return spec is not None and spec.qos in ("control", "clock")


def bus_of(node) -> Optional["IntraProcessBus"]:
    """The active bus of ``node``'s context, or None."""
    for bus in _BUSES:
        if bus.context is node.context:
            return bus
    return None


class BusSubscription:
    """A stream subscription served by the bus (see the module docstring)."""

    def __init__(self, bus: "IntraProcessBus", key: str, callback: Callable[[bytes], Any]):
        self.bus, self.topic_name, self.callback = bus, key, callback

    def get_publisher_count(self) -> int:
        """The bus's publishers of this topic (DDS publishers outside the process are not heard)."""
        return self.bus.publisher_count(self.topic_name)


class BusPublisher:
    """A stream publisher: the bus's subscribers get its bytes; DDS gets them while a reader
    outside the process is matched.  Everything else is the DDS publisher's.
    """

    def __init__(self, bus: "IntraProcessBus", key: str, publisher):
        self._bus, self._key, self._pub = bus, key, publisher
        self._external = 0
        self._checked_at = -1.0

    def publish(self, msg) -> None:
        """Deliver ``msg`` (bytes of the serialized message, or a message) to the process's
        subscribers and, when one is matched, to DDS.
        """
        data = msg if isinstance(msg, bytes) else (bytes(msg) if isinstance(msg, (bytearray, memoryview))
                                                    else serialize_message(msg))
        self._bus.deliver(self._key, data)
        now = time.monotonic()
        if now - self._checked_at > EXTERNAL_CHECK_S:
            self._checked_at = now
            self._external = self._pub.get_subscription_count()
        if self._external:
            self._pub.publish(data)

    def get_subscription_count(self) -> int:
        """DDS readers (outside the process) plus the bus's subscribers of this topic."""
        return self._pub.get_subscription_count() + self._bus.subscriber_count(self._key)

    def __getattr__(self, name):
        return getattr(self._pub, name)


class IntraProcessBus:
    """The bus of one rclpy context: ``with IntraProcessBus(ctx):`` while the nodes are built
    and run (nodes built inside take their streams from it).
    """

    def __init__(self, context):
        self.context = context
        self._subs: Dict[str, List[BusSubscription]] = defaultdict(list)
        self._pubs: Dict[str, int] = defaultdict(int)
        self._queue: deque = deque()
        self._wake_pub = None
        self._armed = False
        self._drained_at = 0.0
        self.delivered = 0

    def __enter__(self) -> "IntraProcessBus":
        _BUSES.append(self)
        return self

    def __exit__(self, *exc) -> None:
        _BUSES.remove(self)

    # ---- the nodes' side ---------------------------------------------------------
    def attach(self, node) -> None:
        """Create the wake topic's publisher and subscription, and the safety timer, on
        ``node`` (the first node that uses the bus).
        """
        if self._wake_pub is None:
            topic = f"/_fo_quad_intra_{os.getpid()}_{next(_SERIAL)}/wake"
            self._wake_pub = node.create_publisher(Empty, topic, _WAKE_QOS)
            node.create_subscription(Empty, topic, self._on_wake, _WAKE_QOS, raw=True)
            node.create_timer(SAFETY_S, self._on_safety, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def publisher(self, node, topic: str, dds_publisher) -> BusPublisher:
        """Wrap ``dds_publisher`` of ``node`` on ``topic``."""
        self.attach(node)
        key = node.resolve_topic_name(topic)
        self._pubs[key] += 1
        return BusPublisher(self, key, dds_publisher)

    def subscribe(self, node, topic: str, callback: Callable[[bytes], Any]) -> BusSubscription:
        """A bus subscription of ``node`` on ``topic``; ``callback`` gets the message's bytes."""
        self.attach(node)
        sub = BusSubscription(self, node.resolve_topic_name(topic), callback)
        self._subs[sub.topic_name].append(sub)
        return sub

    def unsubscribe(self, sub: BusSubscription) -> None:
        """Remove ``sub``; messages queued for it before are dropped."""
        subs = self._subs.get(sub.topic_name, [])
        if sub in subs:
            subs.remove(sub)
        keep = [item for item in self._queue if item[0] is not sub]
        self._queue.clear()
        self._queue.extend(keep)

    def subscriber_count(self, key: str) -> int:
        """Bus subscribers of resolved topic ``key``."""
        return len(self._subs.get(key, ()))

    def publisher_count(self, key: str) -> int:
        """Bus publishers of resolved topic ``key``."""
        return self._pubs.get(key, 0)

    # ---- delivery -----------------------------------------------------------------
    def deliver(self, key: str, data: bytes) -> None:
        """Queue ``data`` for every bus subscriber of ``key``; the executor runs them next."""
        subs = self._subs.get(key)
        if not subs:
            return
        q = self._queue
        for sub in subs:
            q.append((sub, data))
        if not self._armed:
            self._arm()

    def _arm(self) -> None:
        self._armed = True
        self._wake_pub.publish(_WAKE)

    def _on_wake(self, _data) -> None:
        self._drain()

    def _on_safety(self) -> None:
        # (It only sends a wake: a timer callback that ran the queue itself would starve the
        # executor's other timers much as a zero-period timer would.)
        if self._queue and time.monotonic() - self._drained_at > SAFETY_S:
            self._arm()

    def _drain(self) -> None:
        self._drained_at = time.monotonic()
        q = self._queue
        end = time.perf_counter() + BUDGET_S
        n = 0
        try:
            while q:
                sub, data = q.popleft()
                sub.callback(data)
                n += 1
                if not n & 15 and time.perf_counter() > end:
                    break
        finally:
            self.delivered += n
            if self._queue:
                self._arm()
            else:
                self._armed = False
