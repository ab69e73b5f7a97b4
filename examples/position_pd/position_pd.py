#!/usr/bin/env python3
"""A PID position controller for the fo_quad graph, in plain rclpy: it imports nothing of fo_quad.

It holds the graph's position loop in place of fo_quad's ``position_controller`` by its topics
alone (docs/contract.md): it takes ``odom`` (nav_msgs/Odometry) and ``reference``
(trajectory_msgs/MultiDOFJointTrajectory, segments of points, point i holding at the header
stamp plus its ``time_from_start``), pairs them by time, and answers each step with
``cmd/thrust`` (geometry_msgs/WrenchStamped, force.z = u1 in N) and ``cmd/attitude``
(geometry_msgs/Vector3Stamped: roll, pitch and yaw setpoints in rad for the attitude loop), both
stamped like the step they answer.  It leaves when the plant's status says the run is over.

    python3 position_pd.py [--ros-args -p kp:=4.0 -p kd:=3.5 -p ki:=0.5]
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
from trajectory_msgs.msg import MultiDOFJointTrajectory

#: What we read each step: reliable, the newest sample only (in lockstep a step brings one of
#: each; with a realtime plant a node that falls behind skips to the present, as fo_quad's do).
INPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE)
#: What we send each step: reliable, a deep history, so a recorder seconds behind loses nothing.
OUTPUT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
#: The reference's segments are kept by their writer for late readers: ask for them.
TRAJECTORY = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
MASS, G = 0.53, 9.8          # the vehicle's nominal mass [kg] (Table 1) and gravity [m/s^2]
MAX_TILT = 0.6               # rad


def ns_of(t):
    """A time in integer nanoseconds: the key that pairs a step's messages."""
    return t.sec * 1_000_000_000 + t.nanosec


def yaw_of(q):
    """The yaw (ZYX) of a quaternion."""
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def body_to_world(q, v):
    """Rotate the body-frame vector v by the unit quaternion q (x, y, z, w)."""
    x, y, z, w = q.x, q.y, q.z, q.w
    r = ((1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
         (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
         (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)))
    return [sum(r[i][j] * v[j] for j in range(3)) for i in range(3)]


class PositionPID(Node):
    """A PID on position with the reference's acceleration fed forward; the thrust and tilt
    that give the demanded acceleration, one answer per step.
    """

    def __init__(self):
        super().__init__("position_pd")
        self.kp = self.declare_parameter("kp", 4.0).value
        self.kd = self.declare_parameter("kd", 3.5).value
        self.ki = self.declare_parameter("ki", 0.5).value
        self.odom, self.ref = {}, {}
        self.last, self.last_t, self.integral, self.sent = -1, None, [0.0, 0.0, 0.0], ()
        self.pub_att = self.create_publisher(Vector3Stamped, "cmd/attitude", OUTPUT)
        self.pub_thrust = self.create_publisher(WrenchStamped, "cmd/thrust", OUTPUT)
        self.create_subscription(Odometry, "odom", self.on_odom, INPUT)
        self.create_subscription(MultiDOFJointTrajectory, "reference", self.on_reference, TRAJECTORY)
        self.create_subscription(String, "status/plant", self.on_plant, LATCHED)
        self.done = Future()

    def on_reference(self, msg):
        """A segment of the reference: each point at the stamp plus its time_from_start."""
        t0 = ns_of(msg.header.stamp)
        for p in msg.points:
            ns = t0 + ns_of(p.time_from_start)
            tf, vel, acc = p.transforms[0], p.velocities[0].linear, p.accelerations[0].linear
            sample = ((tf.translation.x, tf.translation.y, tf.translation.z), (vel.x, vel.y, vel.z),
                      (acc.x, acc.y, acc.z), yaw_of(tf.rotation))
            if ns > self.last:
                self.ref[ns] = sample
                self.try_step(ns)

    def on_odom(self, msg):
        """A step's odometry (or the step last answered, sent again)."""
        ns = ns_of(msg.header.stamp)
        if ns == self.last and self.sent:
            for pub, out in self.sent:    # the plant sent this step again: so is its answer
                pub.publish(out)
        elif ns > self.last:
            self.odom[ns] = msg
            self.try_step(ns)

    def try_step(self, ns):
        """Answer step ``ns`` once its odometry and reference point are both in."""
        if ns not in self.odom or ns not in self.ref:
            return
        odom, (pos, vel, acc, yaw) = self.odom.pop(ns), self.ref.pop(ns)
        for k in [k for k in self.odom if k < ns]:
            del self.odom[k]
        self.last = ns
        p, q = odom.pose.pose.position, odom.pose.pose.orientation
        tw = odom.twist.twist.linear
        v = body_to_world(q, (tw.x, tw.y, tw.z))
        t = ns * 1e-9
        dt = 0.0 if self.last_t is None else t - self.last_t
        self.last_t = t
        e = [pos[0] - p.x, pos[1] - p.y, pos[2] - p.z]
        a = []
        for i in range(3):
            self.integral[i] += e[i] * dt
            a.append(acc[i] + self.kp * e[i] + self.kd * (vel[i] - v[i]) + self.ki * self.integral[i])
        az = a[2] + G
        horizontal = math.hypot(a[0], a[1])
        limit = az * math.tan(MAX_TILT)
        if horizontal > limit > 0:
            a[0], a[1] = a[0] * limit / horizontal, a[1] * limit / horizontal
        norm = math.sqrt(a[0] ** 2 + a[1] ** 2 + az ** 2)
        s, c = math.sin(yaw), math.cos(yaw)
        roll = math.asin(max(-1.0, min(1.0, (a[0] * s - a[1] * c) / norm)))
        pitch = math.atan2(a[0] * c + a[1] * s, az)
        sp = Vector3Stamped()
        sp.header.stamp, sp.header.frame_id = odom.header.stamp, "world"
        sp.vector.x, sp.vector.y, sp.vector.z = roll, pitch, yaw
        thrust = WrenchStamped()
        thrust.header.stamp, thrust.header.frame_id = odom.header.stamp, "base_link"
        thrust.wrench.force.z = MASS * norm
        self.pub_att.publish(sp)
        self.pub_thrust.publish(thrust)
        self.sent = ((self.pub_att, sp), (self.pub_thrust, thrust))

    def on_plant(self, msg):
        """Leave once the plant says the run is over."""
        if json.loads(msg.data).get("state") in ("done", "error", "interrupted") and not self.done.done():
            self.done.set_result(True)


def main():
    """Spin until the run is over (or Ctrl-C)."""
    rclpy.init(args=sys.argv)
    node = PositionPID()
    try:
        rclpy.spin_until_future_complete(node, node.done)
        for pub in (node.pub_att, node.pub_thrust):   # the last commands reach their readers first
            pub.wait_for_all_acked(Duration(seconds=2.0))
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
