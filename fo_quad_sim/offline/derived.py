"""Topics the recorder derives and writes into the bag, so that a viewer shows the flight.

The graph's own topics (odometry, commands, diagnostics) plot well but draw nothing in a 3-D
panel.  The recorder adds, in the bag only (nothing is published on the graph):

* ``reference_path`` (nav_msgs/Path) and ``reference_markers`` (visualization_msgs/MarkerArray,
  one line strip): the whole reference trajectory, once, at t = 0, latched;
* ``pose`` (geometry_msgs/PoseStamped) and ``/tf`` (tf2_msgs/TFMessage, ``world`` ->
  ``base_link``): the vehicle's pose from ``odom``, 50 times a simulated second;
* ``flown_path`` (nav_msgs/Path): the path flown so far, 10 poses a simulated second, written
  every simulated second (every ``ceil(duration / 30)`` s in runs over 30 s) and at the end.

Messages are built with the bag library's own types (rosbags), so this needs no ROS runtime.
The bag's ``metadata.yaml`` lists these topics under ``custom_data`` key
:data:`CUSTOM_DERIVED_KEY`, marked as derived.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

__all__ = ["DERIVED", "CUSTOM_DERIVED_KEY", "Deriver"]

#: topic -> (type, latched, what it is)
DERIVED: Dict[str, Tuple[str, bool, str]] = {
    "reference_path": ("nav_msgs/msg/Path", True,
                       "derived: the whole reference trajectory, sampled every 0.05 s, written once at t = 0"),
    "reference_markers": ("visualization_msgs/msg/MarkerArray", True,
                          "derived: the reference trajectory as a line strip, written once at t = 0"),
    "pose": ("geometry_msgs/msg/PoseStamped", False, "derived: the vehicle pose from odom, 50 Hz"),
    "/tf": ("tf2_msgs/msg/TFMessage", False, "derived: world -> base_link from odom, 50 Hz"),
    "flown_path": ("nav_msgs/msg/Path", False,
                   "derived: the path flown so far (10 Hz poses), every simulated second and at the end"),
}
CUSTOM_DERIVED_KEY = "fo_quad.derived_topics"

WORLD, BODY = "world", "base_link"
POSE_NS = 20_000_000          # pose and tf every 20 ms of simulated time
PATH_POINT_NS = 100_000_000   # flown path: a pose every 100 ms
PATH_EVERY_NS = 1_000_000_000  # ... written every simulated second
REF_STEP_S = 0.05


class Deriver:
    """Builds the derived messages; each method returns ``[(topic, log_time_ns, cdr bytes)]``."""

    def __init__(self, typestore):
        self.ts = typestore
        t = typestore.types
        self._Time, self._Header = t["builtin_interfaces/msg/Time"], t["std_msgs/msg/Header"]
        self._Pose, self._PoseStamped = t["geometry_msgs/msg/Pose"], t["geometry_msgs/msg/PoseStamped"]
        self._Point, self._Quat = t["geometry_msgs/msg/Point"], t["geometry_msgs/msg/Quaternion"]
        self._Vec, self._Tf = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Transform"]
        self._TfStamped, self._TfMsg = t["geometry_msgs/msg/TransformStamped"], t["tf2_msgs/msg/TFMessage"]
        self._Path = t["nav_msgs/msg/Path"]
        self._Marker, self._Markers = t["visualization_msgs/msg/Marker"], t["visualization_msgs/msg/MarkerArray"]
        self._Color, self._Duration = t["std_msgs/msg/ColorRGBA"], t["builtin_interfaces/msg/Duration"]
        self._next_pose = 0
        self._next_point = 0
        self._path_every = PATH_EVERY_NS
        self._next_path = PATH_EVERY_NS
        self._flown: List[Any] = []
        self._last_ns: Optional[int] = None

    def _ser(self, msg, typ: str) -> bytes:
        return bytes(self.ts.serialize_cdr(msg, typ))

    def _header(self, ns: int, frame: str = WORLD):
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return self._Header(stamp=self._Time(sec=sec, nanosec=nsec), frame_id=frame)

    def _pose(self, ns: int, pos, quat):
        return self._PoseStamped(header=self._header(ns), pose=self._Pose(
            position=self._Point(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
            orientation=self._Quat(x=float(quat[0]), y=float(quat[1]), z=float(quat[2]), w=float(quat[3]))))

    def reference(self, scenario: Dict[str, Any]) -> List[Tuple[str, int, bytes]]:
        """The reference path and its markers from the run's scenario (``trajectory``,
        ``trajectory_params``, ``duration``), stamped 0.
        """
        from fo_quad_msgs.codec import euler_to_quat
        from fo_quad_sim.model.trajectories import make_trajectory

        traj = make_trajectory(scenario.get("trajectory", "helix"), **(scenario.get("trajectory_params") or {}))
        duration = float(scenario.get("duration", 30.0))
        # at most about 30 flown paths in a bag: a long run writes them less often (each holds the whole path)
        self._path_every = max(1, int(math.ceil(duration / 30.0))) * PATH_EVERY_NS
        self._next_path = self._path_every
        n = max(1, int(math.floor(duration / REF_STEP_S + 1e-9)))
        poses = []
        for k in range(n + 1):
            t = min(k * REF_STEP_S, duration)
            r = traj(t)
            poses.append(self._pose(int(round(t * 1e9)), r.pos, euler_to_quat(0.0, 0.0, r.yaw)))
        path = self._Path(header=self._header(0), poses=poses)
        ident = self._Pose(position=self._Point(x=0.0, y=0.0, z=0.0), orientation=self._Quat(x=0.0, y=0.0, z=0.0,
                                                                                             w=1.0))
        line = self._Marker(
            header=self._header(0), ns="reference", id=0, type=self._Marker.LINE_STRIP, action=self._Marker.ADD,
            pose=ident, scale=self._Vec(x=0.03, y=0.0, z=0.0), color=self._Color(r=0.1, g=0.8, b=0.2, a=1.0),
            lifetime=self._Duration(sec=0, nanosec=0), frame_locked=False,
            points=[p.pose.position for p in poses], colors=[], texture_resource="",
            texture=self.ts.types["sensor_msgs/msg/CompressedImage"](header=self._header(0), format="",
                                                                     data=np.zeros(0, np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=self.ts.types["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8)),
            mesh_use_embedded_materials=False)
        markers = self._Markers(markers=[line])
        return [("reference_path", 0, self._ser(path, "nav_msgs/msg/Path")),
                ("reference_markers", 0, self._ser(markers, "visualization_msgs/msg/MarkerArray"))]

    def odom(self, ns: int, raw: bytes) -> List[Tuple[str, int, bytes]]:
        """Pose, tf and the flown path from one ``odom`` message (most steps give nothing)."""
        self._last_ns = ns
        if ns < self._next_pose and ns < self._next_point and ns < self._next_path:
            return []
        msg = self.ts.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        out = []
        if ns >= self._next_pose:
            self._next_pose = (ns // POSE_NS + 1) * POSE_NS
            out.append(("pose", ns, self._ser(self._pose(ns, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)),
                                              "geometry_msgs/msg/PoseStamped")))
            tf = self._TfStamped(header=self._header(ns), child_frame_id=BODY, transform=self._Tf(
                translation=self._Vec(x=p.x, y=p.y, z=p.z), rotation=q))
            out.append(("/tf", ns, self._ser(self._TfMsg(transforms=[tf]), "tf2_msgs/msg/TFMessage")))
        if ns >= self._next_point:
            self._next_point = (ns // PATH_POINT_NS + 1) * PATH_POINT_NS
            self._flown.append(self._pose(ns, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w)))
        if ns >= self._next_path:
            self._next_path = (ns // self._path_every + 1) * self._path_every
            out.append(self._flown_path(ns))
        return out

    def _flown_path(self, ns: int) -> Tuple[str, int, bytes]:
        return ("flown_path", ns, self._ser(self._Path(header=self._header(ns), poses=list(self._flown)),
                                            "nav_msgs/msg/Path"))

    def final(self) -> List[Tuple[str, int, bytes]]:
        """The whole flown path, at the last odometry's time (nothing if none came)."""
        return [] if self._last_ns is None or not self._flown else [self._flown_path(self._last_ns)]
