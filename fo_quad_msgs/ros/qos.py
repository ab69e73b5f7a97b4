"""rclpy QoS profiles of the contract's QoS classes (imports rclpy)."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["profile"]

#: Depth of the stream topics: 10 s of backlog at 1 kHz before a slow reader (the
#: recorder) could lose a sample.
STREAM_DEPTH = 10_000

_PROFILES = {
    "control": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
    "clock": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                        reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
    # The reference's segments: sent ahead of the plant, and kept for a reader that joins
    # late (a recorder or position loop started after the reference).
    "trajectory": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
    # A controller's inputs in realtime mode (ROS's sensor-data choice): only the newest sample
    # waits, so a reader that falls behind skips to the present instead of working through a
    # growing backlog, and best effort, so a sample lost in transport is skipped too rather
    # than holding every later one back until it is repaired (a reliable reader delivers in order).
    "latest": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE),
    "diagnostics": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                              reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE),
    "latched": QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL),
}


def profile(kind: str) -> QoSProfile:
    """The QoS profile of a QoS class of :mod:`fo_quad_msgs.contract` (``control``, ``clock``,
    ``trajectory``, ``latched``, ``diagnostics``, ``latest``).
    """
    return _PROFILES[kind]
