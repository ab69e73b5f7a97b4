"""A fo_quad node's health on ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``), for ROS
tools (rqt_robot_monitor, Foxglove's Diagnostics panels); a part of
:class:`fo_quad_msgs.ros.node.FoQuadNode`.
"""

from __future__ import annotations

from typing import Any, Dict

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from fo_quad_msgs.jsonio import strict_json
from fo_quad_msgs.ros.qos import profile

__all__ = ["HealthMixin", "DIAGNOSTICS_PERIOD_S", "PROGRESS_KEYS"]

#: Wall time between two ``/diagnostics`` messages of a node whose health did not change [s].
DIAGNOSTICS_PERIOD_S = 1.0
#: Status fields that count progress: a new value alone is not a change of health.
PROGRESS_KEYS = frozenset({"steps", "t", "step"})


class HealthMixin:
    """The node's status (``_status``), readiness (``unmatched``) and the plant's state, told on
    ``/diagnostics`` once a second of wall time and on every change.
    """

    def setup_health(self) -> None:
        """The ``/diagnostics`` publisher and its 1 Hz timer (on the steady clock)."""
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, "/diagnostics", profile("diagnostics"))
        self._health_sent: Any = None
        self.wall_timer(DIAGNOSTICS_PERIOD_S, lambda: self.publish_diagnostics(force=True))

    def health(self) -> tuple:
        """``(level, message)`` of the node's health: ERROR with the cause, WARN while stopped or
        not ready (what it waits for), else OK with the run's state.
        """
        st = self._status
        state = st.get("state")
        if state == "error":
            return DiagnosticStatus.ERROR, f"error: {st.get('error', '?')}"
        if state == "stopped":
            return DiagnosticStatus.WARN, f"stopped ({st.get('reason', 'signal')})"
        if state in ("done", "interrupted"):
            return DiagnosticStatus.OK if state == "done" else DiagnosticStatus.WARN, str(state)
        plant = self._plant_state if self._status["node"] != "plant" else state
        if plant in ("running", "done", "error", "interrupted"):
            return DiagnosticStatus.OK, f"running ({plant})" if plant != "running" else "running"
        if not st.get("ready"):
            waiting = self.unmatched()
            return DiagnosticStatus.WARN, "waiting" + (f" for {', '.join(waiting)}" if waiting else "")
        return DiagnosticStatus.OK, "ready"

    def diagnostic_values(self) -> Dict[str, Any]:
        """Hook: the key/values of the node's ``/diagnostics`` status (default: its status fields,
        and the external loops the graph has).
        """
        out = {k: v for k, v in self._status.items() if k not in ("node", "graph")}
        if self._external:
            out["external"] = self._external
        return out

    def publish_diagnostics(self, force: bool = False) -> None:
        """Publish the node's health on ``/diagnostics`` (``diagnostic_msgs/DiagnosticArray``): on
        every change of level, message or value (progress counters aside), and with ``force``
        (the 1 Hz wall timer) whatever it is.
        """
        level, message = self.health()
        values = self.diagnostic_values()
        key = (level, message, {k: v for k, v in values.items() if k not in PROGRESS_KEYS})
        if not force and key == self._health_sent:
            return
        self._health_sent = key
        status = DiagnosticStatus(level=level, name="fo_quad" + self.get_fully_qualified_name(), message=message,
                                  hardware_id="fo_quad" + (self.get_namespace().rstrip("/") or ""))
        status.values = [KeyValue(key=k, value=v if isinstance(v, str) else strict_json(v, default=str))
                         for k, v in sorted(values.items())]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(arr)
