"""``reference`` node: publishes the trajectory on ``reference`` (MultiDOFJointTrajectory).

The trajectory goes out in segments of ``segment`` samples, one per control step (point ``i``
holds at the header stamp plus ``time_from_start`` = ``i * control_dt``), sent ahead of the
plant: at the start up to ``lookahead`` seconds, then, whenever the plant's status tells its
progress (every 0.05 s of simulated time, ``steps`` and ``t``), up to ``lookahead`` seconds
past it.  So the position loop holds the reference of a step before its odometry arrives,
and the node takes the plant's progress twenty times a simulated second instead of an
odometry every step.  The topic is transient-local: a reader that joins late (a recorder or
a position loop started after the reference) gets the segments sent so far.  No sample at
or beyond ``duration`` is sent.  Parameters: ``trajectory`` (helix | hover | figure8),
``trajectory_params`` (JSON object), ``dt``, ``control_dt``, ``duration``, ``segment``,
``lookahead``, ``graph_nodes``.
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Optional

from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from fo_quad_msgs.contract import NODES, PROGRESS_STATUS_S, REFERENCE_SEGMENT
from fo_quad_msgs.convert import ns_to_s
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import ParamSpec, spec_of
from fo_quad_msgs.ros.node import FoQuadNode, declare, exit_process, run_node
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.codecs import segment_packer
from fo_quad_sim.model.plant import dt_ns
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.model.trajectories import make_trajectory

__all__ = ["ReferenceNode", "main", "SEGMENT", "LOOKAHEAD"]

#: Samples a segment holds (``segment``): 10 ms of reference at 1 kHz a message.
SEGMENT = ParamSpec("samples of the reference a message holds (one per control step)", lo=1, hi=10_000,
                    integer=True)
#: How far ahead of the plant's last progress the segments reach (``lookahead``), simulated
#: seconds: more than the plant's progress period, so a step never waits for its reference.
LOOKAHEAD = ParamSpec("how far ahead of the plant's last progress status the segments reach", "s",
                      lo=2 * PROGRESS_STATUS_S, hi=3600.0)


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
        self.segment = declare(self, "segment", REFERENCE_SEGMENT, spec=SEGMENT)
        self.lookahead = declare(self, "lookahead", 0.25, spec=LOOKAHEAD)
        graph = declare(self, "graph_nodes", list(NODES[:4]), "nodes of the graph")
        try:
            Scenario(trajectory=name, trajectory_params=json.loads(tparams), dt=self.dt,
                     control_dt=self.control_dt, duration=self.duration)
            self.traj = make_trajectory(name, **json.loads(tparams))
        except (ConfigError, ValueError) as exc:
            raise ConfigError(f"reference: bad parameters: {exc}") from None
        self.step_ns = dt_ns(self.control_dt)
        self.end_ns = int(round(self.duration / self.dt)) * dt_ns(self.dt)
        self.lookahead_ns = int(round(self.lookahead * 1e9))
        self.setup_common("reference", graph)
        self.pub = self.create_publisher(MultiDOFJointTrajectory, "reference", profile("trajectory"))
        self.watch_ready("reference", self.pub)
        self._pack = segment_packer(self.segment, self.step_ns)   # bytes from a template
        self.next_ns = 0          # stamp of the first sample not sent yet
        self.plant_ns = 0         # the plant's time in its last progress status
        self.publish_status(trajectory=name, trajectory_params=json.loads(tparams))
        self._send_ahead()        # transient-local: readers that match later get these too
        self.wall_timer(0.02, self._tick)
        self.refuse_fixed_parameters()

    def _send_ahead(self) -> None:
        """Send segments until they reach ``lookahead`` past the plant's last progress (or the end)."""
        until = min(self.end_ns, self.plant_ns + self.lookahead_ns + self.step_ns)
        while self.next_ns < until:
            n = min(self.segment, -(-(self.end_ns - self.next_ns) // self.step_ns))
            ns = self.next_ns
            refs = [self.traj(ns_to_s(ns + i * self.step_ns)) for i in range(n)]
            self.pub.publish(self._pack(ns, refs))
            self.next_ns = ns + n * self.step_ns

    def _tick(self):
        if not self._status.get("ready") and self.publishers_matched():
            self.publish_status(ready=True)

    def on_plant_status(self, status: Dict[str, Any]) -> None:
        """The plant's progress moves the segments' horizon; its end ends the node."""
        t = status.get("t")
        if isinstance(t, (int, float)) and not isinstance(t, bool):
            self.plant_ns = max(self.plant_ns, int(round(float(t) * 1e9)))
            self._send_ahead()
        super().on_plant_status(status)

    def progress_mark(self) -> Any:
        """The plant's last progress heard (every 0.05 s of its simulated time)."""
        return self.plant_ns


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad reference``."""
    return run_node(ReferenceNode, args, name="reference")


if __name__ == "__main__":
    exit_process(main())
