"""Loops held by nodes of other projects: found by DDS discovery, fixed for a run (a part of
:class:`fo_quad_msgs.ros.node.FoQuadNode`; the contract they keep: docs/contract.md).

Imports rclpy through the node it is mixed into; the core never imports this module.
"""

from __future__ import annotations

import time
from typing import Dict

from fo_quad_msgs.contract import LOOP_OUTPUTS

__all__ = ["ExternalLoopsMixin", "EXTERNAL_SETTLE_S"]

#: Wall time a loop must be seen held by a node with no fo_quad status before it counts as
#: external [s] (the plant starts no earlier).
EXTERNAL_SETTLE_S = 0.5


class ExternalLoopsMixin:
    """Which of the graph's loops a node of another project holds, as a fo_quad node sees it
    (its ``_graph_nodes`` and ``_status["node"]`` set by the node).
    """

    def setup_external_loops(self) -> None:
        """None known yet: looked for until the run starts."""
        self._external: Dict[str, str] = {}
        self._external_fixed = False
        self._external_at = -1.0
        self._external_since: Dict[str, float] = {}

    def find_external_loops(self) -> Dict[str, str]:
        """The graph's loops held by a node that is not one of ours: loop -> that node's name.

        A loop is ours when a node publishes its ``status/<loop>`` topic; otherwise a node that
        publishes the loop's first command topic (``cmd/thrust``, ``cmd/torque``) holds it, in
        whatever language it is written: only DDS discovery is asked.
        """
        out: Dict[str, str] = {}
        me = self._status["node"]
        for loop, outputs in LOOP_OUTPUTS.items():
            if loop not in self._graph_nodes or loop == me:
                continue
            if self.count_publishers(self.resolve_topic_name(f"status/{loop}")) > 0:
                continue
            # (a node named as our loop is ours, its status not discovered yet: discovery
            # announces a node's endpoints in no fixed order)
            infos = [i for i in self.get_publishers_info_by_topic(self.resolve_topic_name(outputs[0]))
                     if i.node_name != loop]
            if infos:
                out[loop] = infos[0].node_namespace.rstrip("/") + "/" + infos[0].node_name
        return out

    def external_loops(self) -> Dict[str, str]:
        """:meth:`find_external_loops` until the run starts (asked at most every 0.1 s), then the
        plant's word (its ``running`` status lists them): fixed for the run.
        """
        now = time.monotonic()
        if not self._external_fixed and now - self._external_at >= 0.1:
            self._external_at = now
            found = self.find_external_loops()
            # One look is not enough: a node of ours whose status writer is discovered after
            # its command writer would pass for external for a moment.
            self._external_since = {k: self._external_since.get(k, now) for k in found}
            held = {k: v for k, v in found.items() if now - self._external_since[k] >= EXTERNAL_SETTLE_S}
            for loop in sorted(set(held) - set(self._external)):
                self.get_logger().info(f"{loop}: held by {held[loop]}, a node with no fo_quad status "
                                       f"(an external loop: ready once its topics are matched)")
            self._external = held
        return self._external

    def fix_external_loops(self, loops: Dict[str, str]) -> None:
        """The run's external loops, fixed from the start on."""
        self._external, self._external_fixed = dict(loops), True
