"""``reference`` node: publishes the trajectory on ``reference`` (MultiDOFJointTrajectory).

In lockstep the node publishes the sample for step ``k + 1`` when the plant's ``odom``
of step ``k`` arrives (and the sample for step 0 before it reports ready), so the position loop
already holds its reference when the odometry of a step arrives.  Each message is
stamped with the time it describes; no sample beyond ``duration`` is sent.
Parameters: ``trajectory`` (helix | hover | figure8), ``trajectory_params`` (JSON
object), ``dt``, ``control_dt``, ``duration``, ``graph_nodes``.
"""

from __future__ import annotations

import json
import time
from typing import List, Optional

from rclpy.node import Node
from nav_msgs.msg import Odometry
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fo_quad_msgs.contract import NODES
from fo_quad_msgs.convert import ns_to_s
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import spec_of
from fo_quad_msgs.ros.node import FoQuadNode, declare, exit_process, run_node
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.raw import odometry_reader, reference_packer
from fo_quad_sim.model.plant import dt_ns
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.model.trajectories import make_trajectory

__all__ = ["ReferenceNode", "main"]


class ReferenceNode(FoQuadNode, Node):
    """The ``reference`` node (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("reference", **kwargs)
        d = Scenario()
        name = declare(self, "trajectory", d.trajectory, "helix | hover | figure8")
        tparams = declare(self, "trajectory_params", "{}", "trajectory options as a JSON object")
        self.dt = declare(self, "dt", d.dt, spec=spec_of(Scenario, "dt"))
        self.control_dt = declare(self, "control_dt", d.control_dt, spec=spec_of(Scenario, "control_dt"))
        self.duration = declare(self, "duration", d.duration, spec=spec_of(Scenario, "duration"))
        graph = declare(self, "graph_nodes", list(NODES[:4]), "nodes of the graph")
        try:
            Scenario(trajectory=name, trajectory_params=json.loads(tparams), dt=self.dt,
                     control_dt=self.control_dt, duration=self.duration)
            self.traj = make_trajectory(name, **json.loads(tparams))
        except (ConfigError, ValueError) as exc:
            raise ConfigError(f"reference: bad parameters: {exc}") from None
        self.step_ns = dt_ns(self.control_dt)
        self.end_ns = int(round(self.duration / self.dt)) * dt_ns(self.dt)
        self.setup_common("reference", graph)
        self.pub = self.create_publisher(MultiDOFJointTrajectory, "reference", profile("control"))
        self.watch_ready("reference", self.pub)
        # Step on this vehicle's own plant (its odometry), not on the global /clock, so two
        # namespaced graphs in one domain never drive each other.
        sub = self.create_subscription(Odometry, "odom", self._on_odom, profile("control"), raw=True)
        self.watch_subscription("odom", sub)
        # bytes from and into templates: no per-step message conversion
        self._pack, self._read_odom = reference_packer(), odometry_reader()
        self.sent_first = False
        self.last_sent = -1
        self.publish_status(trajectory=name, trajectory_params=json.loads(tparams))
        self.wall_timer(0.02, self._tick)
        self.refuse_fixed_parameters()

    def _send(self, ns: int):
        if ns >= self.end_ns or ns <= self.last_sent:
            return
        self.pub.publish(self._pack(ns, self.traj(ns_to_s(ns))))
        self.last_sent = ns

    def _tick(self):
        if not self.sent_first and self.publishers_matched():
            self._send(0)
            self.sent_first = True
            self._resent = time.monotonic()
            self.publish_status(ready=True)
        elif self.sent_first and self.last_sent == 0 and not self.run_started() \
                and time.monotonic() - self._resent > 0.1:
            # Until the run starts, send step 0 again every 0.1 s: a reader that matched our
            # writer after the first send would otherwise never get it (volatile QoS), and
            # the position loop cannot compute step 0 without it.  Readers drop repeats.
            self.pub.publish(self._pack(0, self.traj(0.0)))
            self._resent = time.monotonic()

    def _on_odom(self, raw):
        self._send(self._read_odom(raw)[0] + self.step_ns)

    def progress_mark(self) -> int:
        """The last sample sent (one per step of the plant)."""
        return self.last_sent

    def on_graph_grew(self, name: str) -> None:
        """A node joined before the start: send the first sample again once it is matched."""
        self.sent_first = False
        self.last_sent = -1


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad reference``."""
    return run_node(ReferenceNode, args, name="reference")


if __name__ == "__main__":
    exit_process(main())
