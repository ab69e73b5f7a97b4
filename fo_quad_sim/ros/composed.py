"""The graph composed: every node in this process under one executor, as ROS composition runs
them, the lockstep streams delivered intra-process (:mod:`fo_quad_msgs.ros.intra`) as rclcpp's
intra-process communication does.  The bringup (:mod:`fo_quad_sim.launch.bringup`) builds the
parameters and reads the outcome; this module is the part that speaks rclpy.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any, Dict, Mapping, Sequence

__all__ = ["run_composed"]


def run_composed(params: Mapping[str, Mapping[str, Any]], order: Sequence[str], *,
                 intra_process: bool) -> Dict[str, Any]:
    """Run the nodes of ``params`` (built in ``order``) until the plant and the recorder finish.

    Returns ``{"codes", "error", "stopped", "intra_process", "wall_time"}``: each node's exit
    code (None: it had not finished), ``"interrupted"`` after Ctrl-C (the plant ends the run
    between two callbacks, the others follow it), the nodes stopped, the messages delivered
    intra-process (None: over DDS) and the wall time.
    """
    import rclpy
    from rclpy.parameter import Parameter

    from fo_quad_control.ros.attitude import AttitudeControllerNode
    from fo_quad_control.ros.position import PositionControllerNode
    from fo_quad_msgs.ros.intra import IntraProcessBus
    from fo_quad_msgs.ros.node import make_executor, release_context, spin, stop_signals_in_process
    from fo_quad_sim.ros.plant import PlantNode
    from fo_quad_sim.ros.recorder import RecorderNode
    from fo_quad_sim.ros.reference import ReferenceNode

    factories = {"recorder": RecorderNode, "reference": ReferenceNode, "position_controller": PositionControllerNode,
                 "attitude_controller": AttitudeControllerNode, "plant": PlantNode}
    t0 = time.monotonic()
    out: Dict[str, Any] = {"codes": {}, "error": "", "stopped": [], "intra_process": None, "wall_time": 0.0}
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    nodes: Dict[str, Any] = {}
    ex = None
    bus = IntraProcessBus(ctx) if intra_process else contextlib.nullcontext()
    try:
        bus.__enter__()
        ex = make_executor(context=ctx)
        for name in order:
            if name not in params:
                continue
            overrides = [Parameter(k, value=v) for k, v in params[name].items()]
            nodes[name] = factories[name](parameter_overrides=overrides, context=ctx)
            ex.add_node(nodes[name])
        # the run ends with the plant, the bag with the recorder: events run in C++ until then
        with stop_signals_in_process(only="plant") as stop:
            spin(ex, *[nodes[n] for n in ("plant", "recorder") if n in nodes])
        out["codes"] = {n: (node.exit_code if node.finished else None) for n, node in nodes.items()}
        if stop["sig"] is not None:
            out["error"] = "interrupted"
            out["stopped"] = sorted(nodes)
    except KeyboardInterrupt:
        out["error"] = "interrupted"
    finally:
        for node in nodes.values():
            if hasattr(node, "close"):
                node.close()
        if isinstance(bus, IntraProcessBus):
            out["intra_process"] = bus.delivered
        bus.__exit__(None, None, None)
        release_context(ctx, ex, nodes.values())
        out["wall_time"] = time.monotonic() - t0
    return out
