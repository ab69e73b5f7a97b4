"""rosbag2 (MCAP) writing and reading helpers shared by the recorder and the analysis.

No ROS runtime is needed: bags are written and read with :mod:`rosbags`.
Timestamps are integer nanoseconds of simulated time.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Optional

__all__ = ["rosbags_qos", "cdr_stamp_ns", "open_writer", "CUSTOM_SCENARIO_KEY", "STAMPED_TYPES"]

CUSTOM_SCENARIO_KEY = "fo_quad.scenario"

#: Types whose serialized form starts with a header stamp (or, for Clock, a Time).
STAMPED_TYPES = frozenset({
    "nav_msgs/msg/Odometry", "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/Vector3Stamped",
    "trajectory_msgs/msg/MultiDOFJointTrajectory", "rosgraph_msgs/msg/Clock",
})


def cdr_stamp_ns(data: bytes) -> Optional[int]:
    """Stamp [ns] at the start of a CDR message (header.stamp or Clock.clock), else None."""
    if len(data) < 12:
        return None
    little = data[1] == 1
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


def rosbags_qos(kind: str):
    """The rosbags Qos record of a contract QoS class (for metadata.yaml)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    latched = kind == "latched"
    return Qos(QosHistory.KEEP_LAST, 1 if latched else 10_000, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


def open_writer(path: str | Path):
    """An opened rosbags rosbag2 writer (version 9, MCAP storage) and the Jazzy typestore."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    return writer, get_typestore(Stores.ROS2_JAZZY)
