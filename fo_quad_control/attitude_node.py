"""``attitude_controller`` node: the inner loop.

Subscribes ``odom`` and ``cmd/attitude``; for each control step (matched by stamp)
runs the active law's attitude loop and publishes u2..u4 on ``cmd/torque``
(torque.x/y/z) and the loop's internals on ``diagnostics/attitude``.
Parameters: ``controller``, every law's gains as ``<law>.<field>``, ``beta``,
``control_dt``, ``graph_nodes``.
"""

from __future__ import annotations

import json
import sys
from typing import Any, Dict, List, Optional

from fo_quad_msgs.node_util import declare, run_node

__all__ = ["AttitudeControllerNode", "main"]


def AttitudeControllerNode(**kwargs):  # noqa: N802
    """Build the attitude controller node."""
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

    from fo_quad_control.contract import AttitudeSetpoint, make_controllers
    from fo_quad_control.inversion import InversionConfig
    from fo_quad_msgs.contract import NODES
    from fo_quad_msgs.convert import fill_diagnostics, ns_to_s, ns_to_stamp, odometry_to_state, stamp_to_ns
    from fo_quad_msgs.qos import profile
    from fo_quad_sim.params import NOMINAL
    from fo_quad_sim.scenario import Scenario

    from .controller_node import ControllerNodeMixin

    class _Attitude(ControllerNodeMixin, Node):
        loop = "attitude_controller"

        def __init__(self):
            super().__init__("attitude_controller", **kwargs)
            graph = declare(self, "graph_nodes", list(NODES[:4]), "nodes of the graph")
            d = Scenario()

            def extra():
                self.extra = {"beta": declare(self, "beta", d.beta, "fractional order of RBF-ADFOBC, in (-1, 1)")}

            self.setup_controller(graph, extra)
            self.pub_torque = self.create_publisher(WrenchStamped, "cmd/torque", profile("control"))
            self.pub_diag = self.create_publisher(Float64MultiArray, "diagnostics/attitude", profile("control"))
            self.watch_ready("cmd/torque", self.pub_torque)
            self.watch_ready("diagnostics/attitude", self.pub_diag)
            self.odom: Dict[int, Any] = {}
            self.sps: Dict[int, Any] = {}
            self.prev_x = None
            self.create_subscription(Odometry, "odom", self._on_odom, profile("control"))
            self.create_subscription(Vector3Stamped, "cmd/attitude", self._on_sp, profile("control"))
            self.watch_subscription("odom")
            self.watch_subscription("cmd/attitude")
            self.create_subscription(String, "status/plant", self._on_plant, profile("latched"))
            # Messages are reused: publish() serializes at once.
            self._msgs = (WrenchStamped(), Float64MultiArray(), MultiArrayDimension)
            self._msgs[0].header.frame_id = "base_link"
            self.publish_status(**self.status_fields())
            self.create_timer(0.02, self._tick)

        def extra_values(self):
            return dict(self.extra)

        def set_extra_values(self, values):
            self.extra = dict(values)

        def _build_law(self, name, gains, extra=None):
            e = extra or self.extra
            if not -1.0 < float(e["beta"]) < 1.0:
                raise ValueError(f"beta must lie in (-1, 1), got {e['beta']!r}")
            g = dict(gains)
            if name == "rbf_adfobc":
                g.setdefault("beta", e["beta"])
            _, att = make_controllers(name, params=NOMINAL, dt=self.control_dt, inversion=InversionConfig(),
                                      overrides=g)
            return att

        def _tick(self):
            if not self._status.get("ready") and self.publishers_matched():
                self.publish_status(ready=True)

        def _on_plant(self, msg):
            if json.loads(msg.data).get("state") in ("done", "error"):
                self.finish(0, flush=True)

        def _on_odom(self, msg):
            ns = stamp_to_ns(msg.header.stamp)
            self.odom[ns] = msg
            self._try(ns)

        def _on_sp(self, msg):
            ns = stamp_to_ns(msg.header.stamp)
            self.sps[ns] = msg
            self._try(ns)

        def _try(self, ns):
            if ns not in self.odom or ns not in self.sps:
                return
            x = odometry_to_state(self.odom.pop(ns), self.prev_x)
            v = self.sps.pop(ns).vector
            sp = AttitudeSetpoint(v.x, v.y, v.z)
            self.prev_x = x
            t = ns_to_s(ns)
            self.apply_pending(t, x, sp)
            u = self.law.step(t, x, sp)
            self.last_output = tuple(u)
            m, d, dim = self._msgs
            ns_to_stamp(ns, m.header.stamp)
            m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = (float(s) for s in u)
            diag = dict(self.law.internals())
            diag["t"] = t
            diag["law"] = float(sorted(self.gains).index(self.law_name))
            self.pub_torque.publish(m)
            self.pub_diag.publish(fill_diagnostics(diag, d, dim))
            self.steps += 1

    return _Attitude()


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad attitude_controller``."""
    return run_node(AttitudeControllerNode, args)


if __name__ == "__main__":
    sys.exit(main())
