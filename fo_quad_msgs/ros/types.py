"""Message classes by ROS type name (imports the ROS message packages lazily)."""

from __future__ import annotations

import importlib
from functools import lru_cache

__all__ = ["msg_class"]


@lru_cache(maxsize=None)
def msg_class(type_name: str):
    """``"nav_msgs/msg/Odometry"`` -> the rclpy message class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
