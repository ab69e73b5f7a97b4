"""The Foxglove (and Lichtblick) layout shipped as ``config/foxglove/fo_quad.json``.

Built here from the topic contract and the fixed diagnostics layouts, so a plot of, say, the
delay estimate names the right ``data[i]`` of ``/diagnostics/position``; a test checks the
shipped file equals :func:`layout` and that every topic it names is in a recorded bag with the
type the panel expects.  Regenerate with ``python -m fo_quad_sim.offline.foxglove > FILE``.
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Tuple

from fo_quad_control.contract import available, diagnostics_layout

__all__ = ["layout", "topics_used", "EXPECTED_TYPES"]


def _diag(loop: str, label: str) -> str:
    return f"/diagnostics/{loop}.data[{diagnostics_layout(loop).index(label)}]"


def _plot(title: str, series: List[Tuple[str, str]]) -> Dict[str, Any]:
    return {"title": title, "paths": [{"value": path, "enabled": True, "timestampMethod": "headerStamp"
                                       if not path.startswith("/diagnostics") else "receiveTime",
                                       "label": label} for path, label in series],
            "showXAxisLabels": True, "showYAxisLabels": True, "showLegend": True, "legendDisplay": "floating",
            "showPlotValuesInLegend": True, "isSynced": True, "xAxisVal": "timestamp", "sidebarDimension": 240}


def layout() -> Dict[str, Any]:
    """The layout: a 3-D view of the vehicle, reference and flown path, and plots of u1..u4,
    position against reference, attitude setpoints and errors, the delay estimate and the
    law running in each loop; and a Diagnostics summary of every node's ``/diagnostics``.
    """
    ref = "/reference.points[0].transforms[0].translation"
    panels = {
        "3D!flight": {
            "followMode": "follow-none", "followTf": "world",
            "cameraState": {"distance": 18, "perspective": True, "phi": 55, "thetaOffset": 45,
                            "targetOffset": [0, 0, 3], "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
                            "fovy": 45, "near": 0.01, "far": 5000},
            "scene": {"enableStats": False}, "transforms": {"frame:base_link": {"visible": True}},
            "topics": {"/reference_markers": {"visible": True},
                       "/reference_path": {"visible": True, "type": "line", "lineWidth": 0.02,
                                           "gradient": ["#22cc33ff", "#22cc33ff"]},
                       "/flown_path": {"visible": True, "type": "line", "lineWidth": 0.04,
                                       "gradient": ["#1e88e5ff", "#1e88e5ff"]},
                       "/pose": {"visible": True, "type": "axis", "axisScale": 0.6}},
            "layers": {"grid": {"visible": True, "layerId": "foxglove.Grid", "frameId": "world", "size": 20,
                                "divisions": 20, "lineWidth": 1, "color": "#248eff55", "position": [0, 0, 0],
                                "rotation": [0, 0, 0], "order": 1}},
            "publish": {"type": "point"}, "imageMode": {},
        },
        "Plot!thrust": _plot("u1: thrust [N]", [("/cmd/thrust.wrench.force.z", "u1")]),
        "Plot!torques": _plot("u2..u4: torques [N m]", [("/cmd/torque.wrench.torque.x", "u2"),
                                                         ("/cmd/torque.wrench.torque.y", "u3"),
                                                         ("/cmd/torque.wrench.torque.z", "u4")]),
        "Plot!position": _plot("position against reference [m]", [
            ("/odom.pose.pose.position.x", "x"), (f"{ref}.x", "x ref"),
            ("/odom.pose.pose.position.y", "y"), (f"{ref}.y", "y ref"),
            ("/odom.pose.pose.position.z", "z"), (f"{ref}.z", "z ref")]),
        "Plot!attitude": _plot("attitude setpoint and error [rad]", [
            ("/cmd/attitude.vector.x", "phi_d"), ("/cmd/attitude.vector.y", "theta_d"),
            ("/cmd/attitude.vector.z", "psi_d"), (_diag("attitude", "e_phi"), "e_phi"),
            (_diag("attitude", "e_theta"), "e_theta"), (_diag("attitude", "e_psi"), "e_psi")]),
        "Plot!delay": _plot("delay estimate tau_hat [s] (RBF-ADFOBC, ours)",
                            [(_diag("position", "tau_est"), "tau_hat")]),
        "Plot!law": _plot("law per loop (index into " + ", ".join(available()) + "); swaps", [
            (_diag("position", "law"), "position law"), (_diag("attitude", "law"), "attitude law"),
            (_diag("position", "swap"), "position swaps"), (_diag("attitude", "swap"), "attitude swaps")]),
        # every node's /diagnostics (level, message, key/values), worst first
        "DiagnosticSummary!health": {"topicToRender": "/diagnostics", "pinnedIds": [], "hardwareIdFilter": "",
                                     "sortByLevel": True},
    }
    mosaic = {
        "direction": "row", "splitPercentage": 45,
        "first": "3D!flight",
        "second": {
            "direction": "column", "splitPercentage": 66,
            "first": {"direction": "row", "splitPercentage": 50,
                      "first": {"direction": "column", "first": "Plot!position", "second": "Plot!attitude"},
                      "second": {"direction": "column", "first": "Plot!thrust", "second": "Plot!torques"}},
            "second": {"direction": "row", "splitPercentage": 33, "first": "Plot!delay",
                       "second": {"direction": "row", "first": "Plot!law", "second": "DiagnosticSummary!health"}},
        },
    }
    return {"configById": panels, "globalVariables": {}, "userNodes": {}, "linkedGlobalVariables": [],
            "playbackConfig": {"speed": 1.0, "messageOrder": "headerStamp"}, "layout": mosaic}


#: The type each topic of the layout must have.
EXPECTED_TYPES = {
    "/reference_markers": "visualization_msgs/msg/MarkerArray", "/reference_path": "nav_msgs/msg/Path",
    "/flown_path": "nav_msgs/msg/Path", "/pose": "geometry_msgs/msg/PoseStamped",
    "/cmd/thrust": "geometry_msgs/msg/WrenchStamped", "/cmd/torque": "geometry_msgs/msg/WrenchStamped",
    "/cmd/attitude": "geometry_msgs/msg/Vector3Stamped", "/odom": "nav_msgs/msg/Odometry",
    "/reference": "trajectory_msgs/msg/MultiDOFJointTrajectory",
    "/diagnostics/position": "std_msgs/msg/Float64MultiArray",
    "/diagnostics/attitude": "std_msgs/msg/Float64MultiArray",
    "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


def topics_used(lay: Dict[str, Any]) -> Dict[str, List[str]]:
    """Every topic a layout names, with the message paths it reads from it."""
    out: Dict[str, List[str]] = {}
    for cfg in lay["configById"].values():
        for t in cfg.get("topics", {}):
            out.setdefault(t, [])
        if "topicToRender" in cfg:
            out.setdefault(cfg["topicToRender"], [])
        for p in cfg.get("paths", []):
            topic, _, rest = p["value"].partition(".")
            out.setdefault(topic, []).append(rest)
    return out


if __name__ == "__main__":
    print(json.dumps(layout(), indent=2))
