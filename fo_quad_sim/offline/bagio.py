"""Bag helpers shared by the recorder and the analysis: the Jazzy typestore, message stamps,
the custom-data key of the scenario.  (Bags are written by :mod:`fo_quad_sim.offline.bagwriter`
and read with :mod:`rosbags`.)  No ROS runtime is needed; timestamps are integer nanoseconds
of simulated time.
"""

from __future__ import annotations

import functools
import struct
from typing import Optional

__all__ = ["cdr_stamp_ns", "typestore", "CUSTOM_SCENARIO_KEY", "STAMPED_TYPES", "CHUNK_FLUSH_S"]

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


@functools.lru_cache(maxsize=None)
def typestore():
    """The rosbags typestore of ROS 2 Jazzy (message classes, CDR, message definitions)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


#: Wall seconds between two flushes of the recorder's bag (``BagWriter.flush``): what a recorder
#: killed outright loses.
CHUNK_FLUSH_S = 0.5
