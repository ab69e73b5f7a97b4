"""``position_controller`` node: the outer loop.

Subscribes ``odom`` and ``reference``; for each control step (matched by stamp) runs
the active law's position loop and the Eq. 15 inversion, and publishes u1 on
``cmd/thrust`` (force.z), the attitude setpoint on ``cmd/attitude`` and the loop's
internals on ``diagnostics/position``.  Parameters: ``controller`` (lqr | fopid | ...),
every law's gains as ``<law>.<field>``, ``yaw_source``, ``max_tilt``, ``u1_min`` and
``u1_max`` (-inf/+inf for unlimited), ``beta``, ``control_dt``, ``graph_nodes``.
"""

from __future__ import annotations

from typing import List, Optional

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fo_quad_control import defaults
from fo_quad_control.contract import make_controllers
from fo_quad_control.laws.rbf_adfobc import RBFADFOBCConfig
from fo_quad_control.ops.inversion import InversionConfig
from fo_quad_control.params import NOMINAL
from fo_quad_control.ros.controller import ControllerNodeMixin, finite_or_none
from fo_quad_msgs.contract import NODES, REFERENCE_SEGMENT
from fo_quad_msgs.codec import decode_state
from fo_quad_msgs.convert import ns_to_s, reference_from_values
from fo_quad_msgs.params import spec_of
from fo_quad_msgs.reference import RefSample
from fo_quad_msgs.ros.layout import FixedLayoutPublisher
from fo_quad_msgs.ros.node import declare, exit_process, run_node
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.codecs import attitude_codec, segment_reader, thrust_codec

__all__ = ["PositionControllerNode", "main"]


class PositionControllerNode(ControllerNodeMixin, Node):
    """The ``position_controller`` node (see the module docstring)."""

    loop = "position_controller"

    def __init__(self, **kwargs):
        super().__init__("position_controller", **kwargs)
        graph = declare(self, "graph_nodes", list(NODES[:4]), "nodes of the graph")

        def extra():
            self.extra = {
                "yaw_source": declare(self, "yaw_source", defaults.YAW_SOURCE,
                                      spec=spec_of(InversionConfig, "yaw_source")),
                "max_tilt": declare(self, "max_tilt", defaults.MAX_TILT, spec=spec_of(InversionConfig, "max_tilt")),
                "u1_min": declare(self, "u1_min", float("-inf"), "-inf = none",
                                  spec=spec_of(InversionConfig, "u1_min")),
                "u1_max": declare(self, "u1_max", float("inf"), "inf = none",
                                  spec=spec_of(InversionConfig, "u1_max")),
                "beta": declare(self, "beta", defaults.BETA, "RBF-ADFOBC", spec=spec_of(RBFADFOBCConfig, "beta")),
            }

        self.setup_controller(graph, extra)
        self.pub_thrust = self.streams.publisher(WrenchStamped, "cmd/thrust", profile("control"))
        self.pub_att = self.streams.publisher(Vector3Stamped, "cmd/attitude", profile("control"))
        self.pub_diag = self.streams.publisher(Float64MultiArray, "diagnostics/position", profile("control"))
        self._diag = FixedLayoutPublisher(self.pub_diag, self._layout)
        for t, p in (("cmd/thrust", self.pub_thrust), ("cmd/attitude", self.pub_att),
                     ("diagnostics/position", self.pub_diag)):
            self.watch_ready(t, p)
        self.prev_x = None
        self.prev_yaw = None
        # The reference comes in segments sent ahead (transient-local: kept for a late reader),
        # whatever the plant's mode.
        self.pair_inputs(MultiDOFJointTrajectory, "reference", segment_reader(REFERENCE_SEGMENT,
                                                                    int(round(self.control_dt * 1e9))),
                         second_qos="trajectory", many=True)
        # bytes from templates: no per-step message conversion
        self._pack_thrust, self._pack_att = thrust_codec.packer(), attitude_codec.packer()
        self.publish_status(**self.status_fields())

    def inputs_ready(self) -> bool:
        """Ready only once the reference of step 0 is in (it may have been sent before this
        node's reader matched the reference's writer; the reference sends it again until
        the run starts).
        """
        return self.steps > 0 or 0 in self._waiting["reference"]

    def warm_target(self):
        """Hover at the origin, yaw 0."""
        zero = (0.0, 0.0, 0.0)
        return RefSample(pos=zero, vel=zero, acc=zero, jerk=zero, yaw=0.0, yaw_rate=0.0)

    def _build_law(self, name, gains, extra=None):
        e = extra or self.extra
        beta = e["beta"]
        inv = InversionConfig(max_tilt=float(e["max_tilt"]), yaw_source=e["yaw_source"],
                              u1_min=finite_or_none(float(e["u1_min"])),
                              u1_max=finite_or_none(float(e["u1_max"])))
        g = self.law_overrides(name, gains, beta)
        pos, _ = make_controllers(name, params=NOMINAL, dt=self.control_dt, inversion=inv, overrides=g)
        return pos

    def on_pair(self, ns, odom, ref_values):
        """One control step: odometry and reference of the same stamp in, thrust and setpoint out."""
        x = decode_state(odom, self.prev_x)
        ref = reference_from_values(ref_values, self.prev_yaw)
        self.prev_x, self.prev_yaw = x, ref.yaw
        t = ns_to_s(ns)
        self.apply_pending(t, x, ref)
        cmd = self.law.step(t, x, ref)
        self.last_output = getattr(self.law, "last_virtual", None)
        # The setpoint first: the attitude loop computes on it while the thrust goes out.
        att = self._pack_att(ns, tuple(float(s) for s in cmd.setpoint))
        self.pub_att.publish(att)
        thrust = self._pack_thrust(ns, (float(cmd.u1),))
        self.pub_thrust.publish(thrust)
        self.sent = ((self.pub_att, att), (self.pub_thrust, thrust))
        self._diag.publish(self.diagnostics_row(t))
        self.steps += 1


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad position_controller``."""
    return run_node(PositionControllerNode, args, name="position_controller")


if __name__ == "__main__":
    exit_process(main())
