"""The plant's realtime mode: each tick applies the newest commands of the steps due by the
wall clock, and the command age and lateness it logs, warns of and reports.
"""

from __future__ import annotations

import time
from typing import Dict

from fo_quad_msgs.ros.health import DIAGNOSTICS_PERIOD_S

__all__ = ["RealtimeMixin"]


class RealtimeMixin:
    """The realtime half of :class:`~fo_quad_sim.ros.plant.PlantNode` (lockstep is the node's own)."""

    #: Steps a late realtime tick applies at most (the rest waits for the next tick).
    MAX_CATCH_UP = 50

    def _realtime_step(self):
        if self.finishing:
            return
        now = time.monotonic()
        cdt = self.sc.control_dt
        due = min(int((now - self.t_run0) / cdt), self.control_steps + self.MAX_CATCH_UP)
        while self.control_steps < due and not self.finishing:
            if self.thrust:
                k = max(self.thrust)
                self._held[0], self._held_ns[0] = self.thrust[k], k
                self.thrust.clear()
            if self.torque:
                k = max(self.torque)
                self._held[1:], self._held_ns[1] = list(self.torque[k]), k
                self.torque.clear()
            ns = self.plant.ns
            age = [(ns - h) * 1e-9 if h is not None else float("nan") for h in self._held_ns]
            late = now - (self.t_run0 + (self.control_steps + 1) * cdt)
            log = self._rt_log
            log["age_thrust"].append(age[0])
            log["age_torque"].append(age[1])
            log["lateness"].append(late)
            u = self._held
            self._rt_diag.publish((age[0], age[1], late, ns * 1e-9, u[0], u[1], u[2], u[3]))   # RT_LAYOUT order
            self._advance(list(self._held))
            if not self._rt_warned and self.control_steps == int(round(1.0 / cdt)):
                self._check_keeping_up()

    def _check_keeping_up(self) -> None:
        """After 1 s: say so if the graph does not keep up with the wall clock at this rate."""
        self._rt_warned = True
        st = self.realtime_summary()
        cdt = self.sc.control_dt
        slow = min(st["loop_rate_hz"].values())
        if st["lateness_p99_ms"] > 1e3 * cdt or st["age_torque_p99_ms"] > 2e3 * cdt or slow < 0.9 / cdt:
            self.get_logger().warning(
                f"realtime: the graph does not keep up at {1 / cdt:g} Hz: steps late by "
                f"{st['lateness_p99_ms']:.2f} ms (p99), commands up to {st['age_torque_p99_ms']:.1f} ms old (p99); "
                f"the loops computed thrust at {st['loop_rate_hz']['thrust']:.0f} Hz and torques at "
                f"{st['loop_rate_hz']['torque']:.0f} Hz, so about {slow:.0f} Hz is what this machine holds "
                f"(control_dt >= {1 / max(slow, 1.0):.3g} s); lockstep (the default) runs at the graph's own pace")

    def realtime_summary(self) -> Dict[str, float]:
        """Command age and tick lateness so far (ms): p50, p99, max; and steps late by more than a period."""
        import numpy as np

        out: Dict[str, float] = {}
        for key, vals in self._rt_log.items():
            a = np.asarray(vals, dtype=float) * 1e3
            a = a[np.isfinite(a)]
            for q, name in ((50, "p50"), (99, "p99")):
                out[f"{key}_{name}_ms"] = round(float(np.percentile(a, q)), 4) if a.size else float("nan")
            out[f"{key}_max_ms"] = round(float(a.max()), 4) if a.size else float("nan")
        lat = np.asarray(self._rt_log["lateness"])
        out["deadline_misses"] = int(np.count_nonzero(lat > self.sc.control_dt))
        span = max(len(lat), 1) * self.sc.control_dt
        out["loop_rate_hz"] = {"thrust": round(self._rx[0] / span, 1), "torque": round(self._rx[1] / span, 1)}
        return out

    def diagnostic_values(self) -> Dict:
        """``/diagnostics``: the status fields; in realtime mode, the lateness and command age so far."""
        out = super().diagnostic_values()
        if self.mode == "realtime" and getattr(self, "_rt_log", {}).get("lateness"):   # (none before the start)
            now = time.monotonic()
            if now - self._rt_diag_at >= DIAGNOSTICS_PERIOD_S:   # (a summary reads the whole run so far)
                st = self.realtime_summary()
                self._rt_diag_at, self._rt_diag_values = now, {
                    "lateness_p99_ms": st["lateness_p99_ms"], "age_torque_p99_ms": st["age_torque_p99_ms"],
                    "deadline_misses": st["deadline_misses"]}
            out.update(self._rt_diag_values)
        return out

    def _latency_note(self) -> str:
        """In realtime mode, how old the applied commands were: latency a law may not take."""
        if self.mode != "realtime" or not self._rt_log["age_torque"]:
            return ""
        st = self.realtime_summary()
        return (f" (realtime: torque commands applied up to {st['age_torque_max_ms']:.0f} ms old, "
                f"{st['age_torque_p99_ms']:.0f} ms at p99, thrust up to {st['age_thrust_max_ms']:.0f} ms, "
                f"on top of tau; a law tuned without that latency can diverge: a larger control_dt "
                f"or lockstep mode removes it)")
