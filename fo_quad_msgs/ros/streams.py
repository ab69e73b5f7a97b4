"""A node's per-step streams: DDS endpoints, or the process's intra-process bus when one is active.

Composed into every fo_quad node as ``node.streams`` (:class:`Streams`); a node makes its stream
publishers and subscriptions through it and everything else through rclpy as usual.  On a bus
(``fo-quad run --compose``, :mod:`fo_quad_msgs.ros.intra`) a stream publisher is the bus's wrap of
a DDS publisher and a stream subscription is the bus's alone; without one, both are plain rclpy
endpoints.
"""

from __future__ import annotations

from typing import Any, Callable

from fo_quad_msgs.ros.intra import BusSubscription, bus_of, on_bus

__all__ = ["Streams"]


class Streams:
    """The stream endpoints of ``node``: :meth:`publisher`, :meth:`subscription`, :meth:`destroy`."""

    def __init__(self, node):
        self._node = node

    def publisher(self, msg_type, topic: str, qos_profile):
        """A publisher of ``topic``; a stream's (QoS class ``control`` or ``clock``) goes through
        the bus when one is active in the node's context.
        """
        pub = self._node.create_publisher(msg_type, topic, qos_profile)
        bus = bus_of(self._node) if on_bus(topic) else None
        return pub if bus is None else bus.publisher(self._node, topic, pub)

    def subscription(self, msg_type, topic: str, callback: Callable[[bytes], Any], qos_profile):
        """A raw subscription of ``topic`` (``callback`` gets the serialized bytes): the bus's
        when one is active and ``topic`` is a stream, else an rclpy subscription.
        """
        bus = bus_of(self._node) if on_bus(topic) else None
        if bus is None:
            return self._node.create_subscription(msg_type, topic, callback, qos_profile, raw=True)
        return bus.subscribe(self._node, topic, callback)

    def destroy(self, subscription) -> bool:
        """Destroy a subscription made by :meth:`subscription` (a bus subscription leaves the bus)."""
        if isinstance(subscription, BusSubscription):
            subscription.bus.unsubscribe(subscription)
            return True
        return self._node.destroy_subscription(subscription)
