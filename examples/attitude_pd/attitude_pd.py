#!/usr/bin/env python3
"""A PD attitude controller for the fo_quad graph, in plain rclpy: it imports nothing of fo_quad.

It holds the graph's attitude loop in place of fo_quad's ``attitude_controller`` by its topics
alone (docs/contract.md): it takes ``odom`` (nav_msgs/Odometry) and ``cmd/attitude``
(geometry_msgs/Vector3Stamped: roll, pitch and yaw setpoints), pairs them by header stamp, and
answers each step with ``cmd/torque`` (geometry_msgs/WrenchStamped, torque.x/y/z = u2..u4 in
N m) stamped like the step it answers.  It leaves when the plant's status says the run is over.

    python3 attitude_pd.py [--ros-args -p kp:=225.0 -p kd:=27.0]
"""

import json
import math
import os
import sys
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")   # DDS on loopback

import rclpy
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_msgs.msg import String

#: What we read each step: reliable, the newest sample only (in lockstep a step brings one of
#: each; with a realtime plant a node that falls behind skips to the present, as fo_quad's do).
INPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
#: What we send each step: reliable, a deep history, so a recorder seconds behind loses nothing.
OUTPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: The plant's status: latched JSON.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The vehicle's inertia [kg m^2] (the paper's Table 1).
INERTIA = (6.228e-3, 6.228e-3, 1.121e-2)


def stamp_ns(header):
    """A header's stamp in integer nanoseconds: the key that pairs a step's messages."""
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def euler_zyx(q):
    """Roll, pitch, yaw of a quaternion (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    x, y, z, w = q.x, q.y, q.z, q.w
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def euler_rates(roll, pitch, p, q, r):
    """ZYX Euler angle rates of the body rates (p, q, r) that odom's twist carries."""
    a = q * math.sin(roll) + r * math.cos(roll)
    return p + a * math.tan(pitch), q * math.cos(roll) - r * math.sin(roll), a / math.cos(pitch)


def wrap(a):
    """An angle in (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


class AttitudePD(Node):
    """u_i = I_i (kp e_i - kd rate_i) on roll, pitch and yaw, one answer per step."""

    def __init__(self):
        super().__init__("attitude_pd")
        self.kp = self.declare_parameter("kp", 225.0).value
        self.kd = self.declare_parameter("kd", 27.0).value
        self.odom, self.setpoint = {}, {}
        self.last, self.sent = -1, None
        self.pub = self.create_publisher(WrenchStamped, "cmd/torque", OUTPUT)
        self.create_subscription(Odometry, "odom", self.on_odom, INPUT)
        self.create_subscription(Vector3Stamped, "cmd/attitude", self.on_setpoint, INPUT)
        self.create_subscription(String, "status/plant", self.on_plant, LATCHED)
        self.done = Future()

    def on_odom(self, msg):
        """A step's odometry (or the step last answered, sent again)."""
        ns = stamp_ns(msg.header)
        if ns == self.last and self.sent is not None:
            self.pub.publish(self.sent)   # the plant sent this step again: so is its answer
            return
        self.take(ns, msg, self.odom, self.setpoint, odom_first=True)

    def on_setpoint(self, msg):
        """A step's attitude setpoint."""
        self.take(stamp_ns(msg.header), msg, self.setpoint, self.odom, odom_first=False)

    def take(self, ns, msg, mine, theirs, odom_first):
        """Hold one input of step ``ns``; answer the step once both are in."""
        if ns <= self.last:
            return            # a step already answered
        if ns not in theirs:
            mine[ns] = msg
            return
        other = theirs.pop(ns)
        odom, sp = (msg, other) if odom_first else (other, msg)
        self.last = ns
        for d in (self.odom, self.setpoint):
            for k in [k for k in d if k < ns]:
                del d[k]
        self.answer(odom, sp)

    def answer(self, odom, sp):
        """The torques of one step, stamped like its odometry."""
        roll, pitch, yaw = euler_zyx(odom.pose.pose.orientation)
        w = odom.twist.twist.angular
        rates = euler_rates(roll, pitch, w.x, w.y, w.z)
        errors = (sp.vector.x - roll, sp.vector.y - pitch, wrap(sp.vector.z - yaw))
        out = WrenchStamped()
        out.header.stamp = odom.header.stamp        # the step this command answers
        out.header.frame_id = "base_link"
        u = [i * (self.kp * e - self.kd * r) for i, e, r in zip(INERTIA, errors, rates)]
        out.wrench.torque.x, out.wrench.torque.y, out.wrench.torque.z = u
        self.pub.publish(out)
        self.sent = out

    def on_plant(self, msg):
        """Leave once the plant says the run is over."""
        if json.loads(msg.data).get("state") in ("done", "error", "interrupted") and not self.done.done():
            self.done.set_result(True)


def main():
    """Spin until the run is over (or Ctrl-C)."""
    rclpy.init(args=sys.argv)
    node = AttitudePD()
    try:
        rclpy.spin_until_future_complete(node, node.done)
        # let the last commands reach their readers before the writer goes away
        node.pub.wait_for_all_acked(Duration(seconds=2.0))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        # Ctrl-C can land inside a call into rclpy's C code, which then fails with an error of
        # its own; rclpy's handler shuts the context down a moment later: wait for that
        for _ in range(100):
            if not rclpy.ok():
                break
            time.sleep(0.01)
        else:
            raise
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
