"""A node process's environment: DDS kept on loopback, and the shipped Fast DDS profile."""

from __future__ import annotations

import os
import sys
from typing import Optional

__all__ = ["PROFILE_VARS", "shipped_profile", "prepare_environment"]

#: Environment variables naming a Fast DDS XML profile (Jazzy's Fast DDS 2.x reads the first).
PROFILE_VARS = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")


def shipped_profile() -> Optional[str]:
    """Path of the shipped Fast DDS loopback profile (installed share, else the source tree)."""
    from pathlib import Path

    name = Path("config") / "fastdds_loopback.xml"
    candidates = [Path(sys.prefix) / "share" / "fo_quad" / name,
                  Path(__file__).resolve().parents[2] / name]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.insert(0, Path(get_package_share_directory("fo_quad")) / name)
    except Exception:
        pass
    for c in candidates:
        if c.is_file():
            return str(c)
    return None


def prepare_environment() -> None:
    """Keep DDS on loopback unless the user said otherwise (call before ``rclpy.init``).

    A node started by hand (``ros2 run``) also takes the shipped Fast DDS profile, as the
    bringup's nodes do, unless a profile is named already: loopback transports only, and
    writers that ask for acknowledgements every 50 ms, so a node that flushes its last
    messages at the end of a run waits for its subscribers' acknowledgements, not for
    Fast DDS's 3 s default heartbeat.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not any(os.environ.get(v) for v in PROFILE_VARS):
        prof = shipped_profile()
        if prof is not None:
            for v in PROFILE_VARS:
                os.environ[v] = prof
