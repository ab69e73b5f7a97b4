"""The reference sample: what the reference node sends and the position loops take.

Plain data (no ROS import): the trajectories of the simulation produce it, the
controllers consume it, and :mod:`fo_quad_msgs.convert` carries it in a
``trajectory_msgs/MultiDOFJointTrajectory``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RefSample"]


@dataclass(frozen=True)
class RefSample:
    """Reference at one instant; vectors are (x, y, z) tuples in the world frame."""

    pos: tuple
    vel: tuple
    acc: tuple
    jerk: tuple
    yaw: float
    yaw_rate: float = 0.0
