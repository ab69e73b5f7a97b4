"""The parameter files the bringup writes: each node's ``ros__parameters`` from a scenario,
every gain as the type its node declares.
"""

from __future__ import annotations

import json
import math
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Dict, Optional

import yaml

from fo_quad_msgs.errors import GraphError
from fo_quad_sim.model.scenario import Scenario

__all__ = ["node_parameters", "write_params", "gain_as_declared", "START_ORDER"]

#: The order the bringup starts the nodes in (the plant last: it starts the run).
START_ORDER = ("recorder", "reference", "position_controller", "attitude_controller", "plant")


def _inf(v: Optional[float], sign: float) -> float:
    return sign * math.inf if v is None else float(v)


def gain_as_declared(law: str, name: str, value: object) -> object:
    """Gain ``law.name``'s ``value`` in the ROS type the controller nodes declare it with: a
    whole number for a float gain (``r: 1`` in YAML) as 1.0, else rcl refuses its type; a
    mapping gain (``per_channel``) as JSON text.  A name the law lacks is left to the node,
    which refuses it by name.
    """
    from fo_quad_control.contract import get_spec

    f = next((f for f in fields(get_spec(law).config_type) if f.name == name), None)
    default = None if f is None else f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]

    def one(d, v):
        return float(v) if isinstance(d, float) and isinstance(v, int) and not isinstance(v, bool) else v

    if isinstance(value, dict):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        ref = default[0] if isinstance(default, (list, tuple)) and default else None
        return [one(ref, v) for v in value]
    return one(default, value)


def node_parameters(sc: Scenario, *, bag: Optional[str], mode: str = "lockstep",
                    timeout: float = 5.0, foxglove: Optional[int] = None) -> Dict[str, Dict[str, object]]:
    """The ROS parameters of each node for scenario ``sc``.

    ``foxglove``: a port on which the recorder also serves the graph live (Foxglove WebSocket).
    """
    graph = [n for n in START_ORDER if n != "recorder" or bag]
    from fo_quad_control.contract import get_spec

    spec = get_spec(sc.controller)
    own = dict(sc.gains)
    # The law's beta (a gain override wins over the scenario's, as in-process) is the nodes' "beta".
    beta = own.pop("beta", sc.beta) if spec.takes_beta() else sc.beta
    gains = {f"{sc.controller}.{k}": gain_as_declared(sc.controller, k, v) for k, v in own.items()}
    plant = {
        "mode": mode, "timeout": float(timeout), "graph_nodes": graph,
        "payload": float(sc.payload), "tau": float(sc.tau), "delay_channels": list(sc.delay_channels),
        "duration": float(sc.duration), "dt": float(sc.dt), "control_dt": float(sc.control_dt),
        "initial_position": [float(v) for v in sc.initial_position], "initial_yaw": float(sc.initial_yaw),
        "divergence_bound": float(sc.divergence_bound), "seed": int(sc.seed),
        "disturbances": json.dumps(list(sc.disturbances)),
        "jitter": float(sc.jitter), "tau_schedule": json.dumps([list(e) for e in sc.tau_schedule]),
        "noise": json.dumps(dict(sc.noise)),
        "scenario_json": json.dumps(sc.to_dict()),
    }
    for k, v in sc.plant.items():
        plant[f"plant.{k}"] = float(v)
    common = {"controller": sc.controller, "control_dt": float(sc.control_dt), "graph_nodes": graph,
              "beta": float(beta), **gains}
    params = {
        "plant": plant,
        "reference": {"trajectory": sc.trajectory, "trajectory_params": json.dumps(sc.trajectory_params),
                      "dt": float(sc.dt), "control_dt": float(sc.control_dt), "duration": float(sc.duration),
                      "graph_nodes": graph},
        "position_controller": {**common, "yaw_source": sc.yaw_source, "max_tilt": float(sc.max_tilt),
                                "u1_min": _inf(sc.u1_min, -1.0), "u1_max": _inf(sc.u1_max, 1.0)},
        "attitude_controller": dict(common),
    }
    if bag:
        params["recorder"] = {"bag": str(bag), "graph_nodes": graph}
        if foxglove is not None:
            params["recorder"]["foxglove_port"] = int(foxglove)
    elif foxglove is not None:
        raise GraphError("the live view is served by the recorder: it needs a bag")
    return params


def write_params(params: Dict[str, Dict[str, object]], path: Path) -> Path:
    """Write a ROS 2 parameter file (``node: ros__parameters: ...``)."""
    class _NoAlias(yaml.SafeDumper):
        def ignore_aliases(self, data):
            return True

    doc = {node: {"ros__parameters": p} for node, p in params.items()}
    path.write_text(yaml.dump(doc, Dumper=_NoAlias, sort_keys=False))
    return path
