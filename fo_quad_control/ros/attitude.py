"""``attitude_controller`` node: the inner loop.

Subscribes ``odom`` and ``cmd/attitude``; for each control step (matched by stamp)
runs the active law's attitude loop and publishes u2..u4 on ``cmd/torque``
(torque.x/y/z) and the loop's internals on ``diagnostics/attitude``.
Parameters: ``controller``, every law's gains as ``<law>.<field>``, ``beta``,
``control_dt``, ``graph_nodes``.
"""

from __future__ import annotations

from typing import List, Optional

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from fo_quad_control import defaults
from fo_quad_control.contract import AttitudeSetpoint, make_controllers
from fo_quad_control.laws.rbf_adfobc import RBFADFOBCConfig
from fo_quad_control.ops.inversion import InversionConfig
from fo_quad_control.params import NOMINAL
from fo_quad_control.ros.controller import ControllerNodeMixin
from fo_quad_msgs.contract import NODES
from fo_quad_msgs.codec import decode_state
from fo_quad_msgs.convert import ns_to_s
from fo_quad_msgs.params import spec_of
from fo_quad_msgs.ros.layout import FixedLayoutPublisher
from fo_quad_msgs.ros.node import declare, exit_process, run_node
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.codecs import attitude_codec, torque_codec

__all__ = ["AttitudeControllerNode", "main"]


class AttitudeControllerNode(ControllerNodeMixin, Node):
    """The ``attitude_controller`` node (see the module docstring)."""

    loop = "attitude_controller"

    def __init__(self, **kwargs):
        super().__init__("attitude_controller", **kwargs)
        graph = declare(self, "graph_nodes", list(NODES[:4]), "nodes of the graph")

        def extra():
            self.extra = {"beta": declare(self, "beta", defaults.BETA, "RBF-ADFOBC",
                                          spec=spec_of(RBFADFOBCConfig, "beta"))}

        self.setup_controller(graph, extra)
        self.pub_torque = self.streams.publisher(WrenchStamped, "cmd/torque", profile("control"))
        self.pub_diag = self.streams.publisher(Float64MultiArray, "diagnostics/attitude", profile("control"))
        self._diag = FixedLayoutPublisher(self.pub_diag, self._layout)
        self.watch_ready("cmd/torque", self.pub_torque)
        self.watch_ready("diagnostics/attitude", self.pub_diag)
        self.prev_x = None
        self.pair_inputs(Vector3Stamped, "cmd/attitude", attitude_codec.reader())
        self._pack_torque = torque_codec.packer()   # bytes from a template: no per-step message conversion
        self.publish_status(**self.status_fields())

    def warm_target(self):
        """Level attitude, yaw 0."""
        return AttitudeSetpoint(0.0, 0.0, 0.0)

    def _build_law(self, name, gains, extra=None):
        e = extra or self.extra
        g = self.law_overrides(name, gains, e["beta"])
        _, att = make_controllers(name, params=NOMINAL, dt=self.control_dt, inversion=InversionConfig(),
                                  overrides=g)
        return att

    def on_pair(self, ns, odom, sp):
        """One control step: odometry and attitude setpoint of the same stamp in, torques out."""
        x = decode_state(odom, self.prev_x)
        sp = AttitudeSetpoint(*sp)
        self.prev_x = x
        t = ns_to_s(ns)
        self.apply_pending(t, x, sp)
        u = self.law.step(t, x, sp)
        self.last_output = tuple(u)
        torque = self._pack_torque(ns, tuple(float(s) for s in u))
        self.pub_torque.publish(torque)
        self.sent = ((self.pub_torque, torque),)
        self._diag.publish(self.diagnostics_row(t))
        self.steps += 1


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad attitude_controller``."""
    return run_node(AttitudeControllerNode, args, name="attitude_controller")


if __name__ == "__main__":
    exit_process(main())
