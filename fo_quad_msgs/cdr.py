"""The few numbers a node needs, read straight from a serialized (CDR) message.

Turning a received nav_msgs/Odometry into a Python message costs about 60 us (two covariances
of 36 doubles, nested messages), every control step, in three nodes, to read 13 numbers.  The
per-step inputs are taken raw instead and these functions read the stamp and the values at
their CDR offsets (plain little- or big-endian CDR, as ROS 2 sends these types; the offsets
follow from the frame id strings, so any publisher's frame ids work).  Anything else raises
``ValueError`` and the caller deserializes the usual way.
"""

from __future__ import annotations

import struct
from typing import Tuple

__all__ = ["stamp_ns", "odometry_values", "wrench_values"]

_PLAIN = (b"\x00\x00", b"\x00\x01")   # CDR big-endian, little-endian


def _endian(raw: bytes) -> str:
    if len(raw) < 12 or raw[:2] not in _PLAIN:
        raise ValueError("not plain CDR")
    return "<" if raw[1] == 1 else ">"


def _align(off: int, n: int) -> int:
    """``off`` (an index into the buffer) aligned to ``n`` bytes of the payload (which starts at 4)."""
    return 4 + (off - 4 + n - 1) // n * n


def _skip_string(raw: bytes, off: int, e: str) -> int:
    off = _align(off, 4)
    (n,) = struct.unpack_from(e + "I", raw, off)
    return off + 4 + n


def stamp_ns(raw: bytes) -> int:
    """``header.stamp`` [ns] of a message that starts with a std_msgs/Header."""
    sec, nsec = struct.unpack_from(_endian(raw) + "iI", raw, 4)   # _endian checked the length
    return sec * 1_000_000_000 + nsec


def odometry_values(raw: bytes) -> Tuple[int, tuple]:
    """``(stamp_ns, (position 3, orientation xyzw 4, linear 3, angular 3))`` of a nav_msgs/Odometry."""
    try:
        return _odometry_values(raw)
    except struct.error:   # lengths that point outside the buffer: not an Odometry
        raise ValueError("not a nav_msgs/Odometry") from None


def wrench_values(raw: bytes) -> Tuple[int, tuple]:
    """``(stamp_ns, (force 3, torque 3))`` of a geometry_msgs/WrenchStamped."""
    try:
        return _wrench_values(raw)
    except struct.error:
        raise ValueError("not a geometry_msgs/WrenchStamped") from None


def _odometry_values(raw: bytes) -> Tuple[int, tuple]:
    e = _endian(raw)
    sec, nsec = struct.unpack_from(e + "iI", raw, 4)
    off = _skip_string(raw, 12, e)          # header.frame_id
    off = _skip_string(raw, off, e)         # child_frame_id
    off = _align(off, 8)                    # pose.pose: 7 doubles, then the 36 of its covariance
    pose = struct.unpack_from(e + "7d", raw, off)
    twist = struct.unpack_from(e + "6d", raw, off + 43 * 8)
    if off + (43 + 6 + 36) * 8 != len(raw):
        raise ValueError("not a nav_msgs/Odometry")
    return sec * 1_000_000_000 + nsec, pose + twist


def _wrench_values(raw: bytes) -> Tuple[int, tuple]:
    e = _endian(raw)
    sec, nsec = struct.unpack_from(e + "iI", raw, 4)
    off = _align(_skip_string(raw, 12, e), 8)
    if off + 6 * 8 != len(raw):
        raise ValueError("not a geometry_msgs/WrenchStamped")
    return sec * 1_000_000_000 + nsec, struct.unpack_from(e + "6d", raw, off)
