"""A ``std_msgs/Float64MultiArray`` publisher for one fixed, labelled layout.

The diagnostics streams carry their labels in every message (``layout.dim[i].label`` names
``data[i]``), so a bag explains itself.  Built as a Python message, those 50-60 labelled
dimensions would be converted and serialized again every control step, for a layout that
never changes.  Here the message is serialized once with its layout; each step
appends only the values to the serialized layout and publishes the bytes (rclpy's raw
publish), so subscribers and bags see exactly the message the slow path would send.
"""

from __future__ import annotations

import struct
from typing import Sequence

from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

__all__ = ["FixedLayoutPublisher", "layout_message"]


def layout_message(labels: Sequence[str], values: Sequence[float]) -> Float64MultiArray:
    """The message the slow path builds: one dimension per label (size 1, stride 1), in order."""
    msg = Float64MultiArray()
    dims = []
    for k in labels:
        d = MultiArrayDimension()
        d.label, d.size, d.stride = k, 1, 1
        dims.append(d)
    msg.layout.dim = dims
    msg.layout.data_offset = 0
    msg.data = [float(v) for v in values]
    return msg


class FixedLayoutPublisher:
    """Publish ``values`` (a sequence in ``labels`` order) as a labelled Float64MultiArray.

    ``publisher`` is the node's ``Float64MultiArray`` publisher (readiness checks keep using it).
    """

    def __init__(self, publisher, labels: Sequence[str]):
        self.publisher = publisher
        self.labels = tuple(labels)
        n = len(self.labels)
        self._pack = struct.Struct(f"<{n}d").pack
        probe = [float(i) + 0.5 for i in range(n)]
        raw = serialize_message(layout_message(self.labels, probe))
        if raw[:2] != b"\x00\x01":
            raise RuntimeError("FixedLayoutPublisher expects little-endian CDR")
        self._prefix = bytes(raw[:len(raw) - 8 * n])
        if self._prefix + self._pack(*probe) != raw:   # the data sequence is the message's tail
            raise RuntimeError("unexpected CDR layout of std_msgs/Float64MultiArray")
        back = deserialize_message(self.serialize(probe), Float64MultiArray)
        if [d.label for d in back.layout.dim] != list(self.labels) or list(back.data) != probe:
            raise RuntimeError("FixedLayoutPublisher: serialized layout does not read back")

    def serialize(self, values: Sequence[float]) -> bytes:
        """The serialized message of ``values``."""
        return self._prefix + self._pack(*values)

    def publish(self, values: Sequence[float]) -> None:
        """Publish one message of ``values`` (floats, in label order)."""
        self.publisher.publish(self.serialize(values))
