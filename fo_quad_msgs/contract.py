"""Topic names, message types, QoS classes and who publishes and subscribes, defined once.

Every name is relative (a ``__ns`` remap runs a second vehicle), except ``/clock``,
which ROS defines as global: only a plant in the root namespace publishes it by default,
and no node of the graph steps on it (each vehicle's time is its own plant's ``odom``
stamps).  This module is plain data: it imports no ROS package,
so the offline tools use it too.

QoS classes (built into rclpy profiles by :mod:`fo_quad_msgs.ros.qos`):

* ``control``  -- reliable, volatile, keep-last 10000: the lockstep streams;
* ``clock``    -- reliable, volatile, keep-last 10000: ``/clock`` from the plant;
* ``trajectory`` -- reliable, transient-local, keep-last 10000: the reference's segments (a
  reader that joins late gets the segments still ahead of the plant, and those before);
* ``latched``  -- reliable, transient-local, keep-last 1: scenario and status;
* ``diagnostics`` -- reliable, volatile, keep-last 100: ``/diagnostics`` (ROS tools' default
  reliability and durability, a deeper queue);
* ``latest``   -- best effort, volatile, keep-last 1: a controller's inputs with a realtime plant
  (no topic of its own: a class the controllers switch their input subscriptions to).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterable, Tuple

from fo_quad_msgs.params import ParamSpec

__all__ = ["TopicSpec", "TOPICS", "NODES", "ANY_NODE", "BY_NAME", "STREAM_TOPICS", "expected_subscribers",
           "topics_published_by", "LOOP_OUTPUTS", "own_only_topics"]

#: The publisher of a topic every fo_quad node publishes (``/diagnostics``).
ANY_NODE = "*"

NODES: Tuple[str, ...] = ("plant", "reference", "position_controller", "attitude_controller", "recorder")


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the graph."""

    name: str
    type: str                   # ROS 2 type name, e.g. "nav_msgs/msg/Odometry"
    qos: str                    # "control" | "clock" | "trajectory" | "latched" | "diagnostics"
    publisher: str              # node that publishes it (ANY_NODE: every node)
    subscribers: Tuple[str, ...]
    description: str
    per_step: bool = True       # one message per control step


TOPICS: Tuple[TopicSpec, ...] = (
    TopicSpec("/clock", "rosgraph_msgs/msg/Clock", "clock", "plant", ("recorder",),
              "simulated time, one tick per control step (from a plant in the root namespace)"),
    TopicSpec("odom", "nav_msgs/msg/Odometry", "control", "plant",
              ("position_controller", "attitude_controller", "recorder"),
              "vehicle state: pose in 'world' (ENU, z up), twist in 'base_link' (REP 103/105)"),
    TopicSpec("ground_truth/odom", "nav_msgs/msg/Odometry", "control", "plant", ("recorder",),
              "with measurement noise only, one per step: the true state (odom then carries the noisy one)",
              per_step=False),
    TopicSpec("reference", "trajectory_msgs/msg/MultiDOFJointTrajectory", "trajectory", "reference",
              ("position_controller", "recorder"),
              "the reference in segments sent ahead of the plant (10 samples each by default): point i "
              "holds at the stamp plus its time_from_start, one point per control step; position, "
              "velocity, acceleration, yaw", per_step=False),
    TopicSpec("cmd/thrust", "geometry_msgs/msg/WrenchStamped", "control", "position_controller",
              ("plant", "recorder"), "u1 [N] as force.z in base_link"),
    TopicSpec("cmd/attitude", "geometry_msgs/msg/Vector3Stamped", "control", "position_controller",
              ("attitude_controller", "recorder"), "attitude setpoint x=phi_d, y=theta_d, z=psi_d [rad] (ZYX)"),
    TopicSpec("cmd/torque", "geometry_msgs/msg/WrenchStamped", "control", "attitude_controller",
              ("plant", "recorder"), "u2, u3, u4 [N m] as torque.x/y/z in base_link"),
    TopicSpec("diagnostics/position", "std_msgs/msg/Float64MultiArray", "control", "position_controller",
              ("recorder",), "position-loop internals; layout.dim[i].label names data[i]"),
    TopicSpec("diagnostics/attitude", "std_msgs/msg/Float64MultiArray", "control", "attitude_controller",
              ("recorder",), "attitude-loop internals; layout.dim[i].label names data[i]"),
    TopicSpec("diagnostics/plant", "std_msgs/msg/Float64MultiArray", "control", "plant", ("recorder",),
              "realtime mode only, one per step: age of the commands applied and tick lateness",
              per_step=False),
    TopicSpec("scenario", "std_msgs/msg/String", "latched", "plant", ("recorder",),
              "the run's scenario as JSON (self-describing bags)", per_step=False),
    TopicSpec("status/plant", "std_msgs/msg/String", "latched", "plant", ("recorder",),
              "plant state as JSON: waiting, running (with steps and t every 0.05 s of simulated time), "
              "done, error", per_step=False),
    TopicSpec("status/position_controller", "std_msgs/msg/String", "latched", "position_controller",
              ("recorder",), "active law, its gains and readiness as JSON", per_step=False),
    TopicSpec("status/attitude_controller", "std_msgs/msg/String", "latched", "attitude_controller",
              ("recorder",), "active law, its gains and readiness as JSON", per_step=False),
    TopicSpec("status/reference", "std_msgs/msg/String", "latched", "reference", ("recorder",),
              "trajectory and readiness as JSON", per_step=False),
    TopicSpec("status/recorder", "std_msgs/msg/String", "latched", "recorder", (),
              "recorder readiness and bag path as JSON", per_step=False),
    TopicSpec("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "diagnostics", ANY_NODE, ("recorder",),
              "each node's health for ROS tools (rqt_robot_monitor, Foxglove's Diagnostics panels): level, "
              "message and key/values, about once a second of wall time and on every change", per_step=False),
)

BY_NAME: Dict[str, TopicSpec] = {t.name: t for t in TOPICS}
STREAM_TOPICS: Tuple[str, ...] = tuple(t.name for t in TOPICS if t.per_step)


def expected_subscribers(topic: str, graph_nodes: Iterable[str]) -> int:
    """How many subscriptions a publisher of ``topic`` waits for, given the running nodes."""
    nodes = set(graph_nodes)
    return sum(1 for n in BY_NAME[topic].subscribers if n in nodes)


def topics_published_by(node: str) -> Tuple[TopicSpec, ...]:
    """The topics that ``node`` publishes."""
    return tuple(t for t in TOPICS if t.publisher == node)


#: The graph's two loops, which a node of any project may hold in place of ours, with the
#: topics such a node publishes (the contract: docs/contract.md).  The first topic names the
#: loop's holder: a publisher of it that has no ``status/<loop>`` topic is an *external* loop.
LOOP_OUTPUTS: Dict[str, Tuple[str, ...]] = {
    "position_controller": ("cmd/thrust", "cmd/attitude"),
    "attitude_controller": ("cmd/torque",),
}


def own_only_topics(role: str) -> Tuple[str, ...]:
    """What only our node of ``role`` publishes (its status, its diagnostics): not expected of
    an external node holding that loop.
    """
    outputs = LOOP_OUTPUTS.get(role, ())
    return tuple(t.name for t in TOPICS if t.publisher == role and t.name not in outputs)


#: Simulated time between the running plant's progress statuses (``steps``, ``t``): the
#: reference sends its segments ahead of the last one it heard, so its ``lookahead`` must
#: exceed this (a node that waits for no step hears the run's progress this way too).
PROGRESS_STATUS_S = 0.05
#: Samples of the reference a segment holds by default (its ``segment`` parameter); the
#: position loop reads segments of this length straight from their bytes, any other decoded.
REFERENCE_SEGMENT = 10


#: The plant's lockstep ``timeout``: wall time to wait for a step's commands (CLI, bringup
#: and the node's parameter descriptor share it).
LOCKSTEP_TIMEOUT = ParamSpec("lockstep: wall time to wait for a command", "s", lo=0.0, hi=3600.0, lo_open=True)
