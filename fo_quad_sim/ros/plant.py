"""``plant`` node: integrates Eq. 11, owns simulated time, publishes ``/clock`` and ``odom``.

Modes
-----
``lockstep`` (default): the plant publishes ``/clock`` and ``odom`` stamped ``t_k``,
waits for ``cmd/thrust`` and ``cmd/torque`` stamped ``t_k``, then advances one control
period.  A run is deterministic and as fast as the graph allows.  If a command does
not arrive within ``timeout`` seconds of wall time, the run ends with an error naming
the silent topic.

``realtime``: simulated time follows the wall clock: the clock starts when the commands of
step 0 are in (the graph's first messages carry one-time costs), then step ``k`` is due
``k`` control periods later, and each tick of a wall timer applies every step that is due (a
late tick catches up), with the latest commands held (hover thrust and zero torques until
the first arrive).  Each step goes out on ``diagnostics/plant``: the commands applied
(``u1``..``u4``, which a loop that skipped steps did not send for that step), the age of the thrust and
torque commands applied (the simulated time between the odometry they were computed from
and the step they act on: the graph's own latency, on top of ``tau``) and how late the
step was applied on the wall clock.  The final status sums them up; ``fo-quad analyze``
turns them into the effective delay.

The plant starts once every node of ``graph_nodes`` reports ready on its status topic
and its own publishers have matched their subscribers (never a fixed sleep).  With
``graph_nodes`` not given at start it also lets ``join_window`` (2 s from its own start) pass
unless a recorder is already in the graph: a recorder started together with the others but
slower to come up then records from step 0.
Exit codes: 0 done, 1 error (timeout, startup), 3 the run diverged.
"""

from __future__ import annotations

import json
import signal
import time
from typing import Dict, List, Optional

from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String

from fo_quad_control.params import NOMINAL
from fo_quad_msgs.contract import LOCKSTEP_TIMEOUT, LOOP_OUTPUTS, NODES, PROGRESS_STATUS_S
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import ParamSpec, spec_of
from fo_quad_msgs.ros.layout import FixedLayoutPublisher
from fo_quad_msgs.ros.health import DIAGNOSTICS_PERIOD_S
from fo_quad_msgs.ros.node import (FLUSH_AT_END, FLUSH_AT_STOP, STARTUP_TIMEOUT, FoQuadNode, declare, exit_process,
                                   run_node)
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.yamlio import load_yaml
from fo_quad_msgs.ros.codecs import clock_packer, odometry_packer, thrust_codec, torque_codec
from fo_quad_sim.model.noise import MeasurementNoise
from fo_quad_sim.model.plant import Plant
from fo_quad_sim.model.scenario import Scenario, scenario_from_mapping
from fo_quad_sim.ros.plant_realtime import RealtimeMixin

__all__ = ["PlantNode", "main", "PLANT_FIELDS"]

TIMEOUT = LOCKSTEP_TIMEOUT
#: ``join_window``: with ``graph_nodes`` not given at start, the plant starts no earlier than
#: this long after it came up (unless the recorder is already in the graph), so that a
#: recorder started together with the others, but slower to come up, records from step 0.
JOIN_WINDOW = ParamSpec("with graph_nodes not given: wall time after the plant comes up during which it "
                        "waits for a recorder still starting (0: start once the graph_nodes are ready)", "s",
                        lo=0.0, hi=60.0)
#: A gap between two of the plant's 20 ms housekeeping ticks longer than this [s] means the
#: plant process itself was paused.
PAUSE_S = 1.0
#: Wall time after which the odometry of step 0 goes out again while an external loop has not
#: answered it [s].
RESEND_S = 0.2
#: Labels of ``diagnostics/plant`` (realtime mode), sorted as every diagnostics layout is.
RT_LAYOUT = ("cmd_age_thrust", "cmd_age_torque", "lateness", "t", "u1", "u2", "u3", "u4")

#: Scenario fields the plant takes as parameters (same names, same meaning).
PLANT_FIELDS = ("payload", "tau", "delay_channels", "jitter", "duration", "dt", "control_dt",
                "initial_position", "initial_yaw", "divergence_bound", "seed")


class PlantNode(RealtimeMixin, FoQuadNode, Node):
    """The simulated vehicle (see module docstring)."""

    def __init__(self, **kwargs):
        super().__init__("plant", **kwargs)
        d = Scenario()
        self.mode = declare(self, "mode", "lockstep", "lockstep | realtime")
        self.timeout = declare(self, "timeout", 5.0, spec=TIMEOUT)
        self.startup_timeout = declare(self, "startup_timeout", 30.0, spec=STARTUP_TIMEOUT)
        graph = declare(self, "graph_nodes", list(NODES[:4]), "nodes that must be ready before the start")
        # Nodes found on the status topic join; a list given at start is complete (the bringup's).
        window = declare(self, "join_window", 2.0, spec=JOIN_WINDOW)
        self.join_window = 0.0 if "graph_nodes" in self._parameter_overrides else window
        vals = {f: declare(self, f, getattr(d, f), spec=spec_of(Scenario, f))
                for f in PLANT_FIELDS}
        dist = declare(self, "disturbances", "[]", "extra disturbances as a JSON/YAML list")
        sched = declare(self, "tau_schedule", "[]", "delay that changes during the run: a JSON/YAML list of "
                        "[t, tau] pairs (from t on, tau)")
        noise = declare(self, "noise", "{}", "measurement noise on odom: JSON/YAML mapping of state channel "
                        "(x, vx, ..., dpsi) to standard deviation; the true state goes to ground_truth/odom")
        mism = {k: declare(self, f"plant.{k}", getattr(NOMINAL, k), f"true plant {k} (model mismatch)")
                for k in ("m", "Ix", "Iy", "Iz")}
        self.scenario_json = declare(self, "scenario_json", "", "full scenario (JSON) to record")
        self.publish_clock = declare(self, "publish_clock", self.get_namespace() == "/",
                                     "publish the global /clock (default: only a plant in the root namespace)")
        try:
            # JSON as the bringup writes it, or YAML by hand; YAML 1.2 numbers either way (1e-05)
            vals["disturbances"] = tuple(load_yaml(dist, "plant.disturbances") or [])
            vals["tau_schedule"] = load_yaml(sched, "plant.tau_schedule") or ()
            vals["noise"] = load_yaml(noise, "plant.noise") or {}
            vals["plant"] = {k: v for k, v in mism.items() if v != getattr(NOMINAL, k)}
            if self.mode not in ("lockstep", "realtime"):
                raise ConfigError(f"plant.mode must be 'lockstep' or 'realtime', got {self.mode!r}")
            self.sc = scenario_from_mapping(vals)
        except (ConfigError, ValueError) as exc:
            raise ConfigError(f"plant: bad parameters: {exc}") from None
        self.add_on_set_parameters_callback(self._on_set)
        self.refuse_fixed_parameters(live=frozenset({"timeout"}))
        self.plant = Plant(self.sc)
        # A throwaway step loads the compiled integrator now, not at the run's first step.
        Plant(self.sc).step([self.plant.params.m * self.plant.params.g, 0.0, 0.0, 0.0])
        self.every = int(round(self.sc.control_dt / self.sc.dt))
        self.n_steps = int(round(self.sc.duration / self.sc.dt))
        self.setup_common("plant", graph)
        self.pub_clock = self.streams.publisher(Clock, "/clock", profile("clock")) if self.publish_clock else None
        self.pub_odom = self.streams.publisher(Odometry, "odom", profile("control"))
        self.pub_scn = self.create_publisher(String, "scenario", profile("latched"))
        if self.pub_clock is not None:
            self.watch_ready("/clock", self.pub_clock)
        self.watch_ready("odom", self.pub_odom)
        self.watch_ready("scenario", self.pub_scn)
        self.pub_rt = self.streams.publisher(Float64MultiArray, "diagnostics/plant", profile("control"))
        # With measurement noise, odom carries what the sensors report and this the true state.
        self.pub_truth = self.streams.publisher(Odometry, "ground_truth/odom", profile("control"))
        self.noise = MeasurementNoise(self.sc) if self.sc.noise_sigma() is not None else None
        if self.noise is not None:
            self.watch_ready("ground_truth/odom", self.pub_truth)
        if self.mode == "realtime":
            self.watch_ready("diagnostics/plant", self.pub_rt)
        self.thrust: Dict[int, float] = {}
        self.torque: Dict[int, tuple] = {}
        # Commands arrive as bytes, read where they sit (no per-step message conversion).
        self._read_thrust, self._read_torque = thrust_codec.reader(), torque_codec.reader()
        subs = (self.streams.subscription(WrenchStamped, "cmd/thrust", self._on_thrust, profile("control")),
                self.streams.subscription(WrenchStamped, "cmd/torque", self._on_torque, profile("control")))
        self.watch_subscription("cmd/thrust", subs[0])
        self.watch_subscription("cmd/torque", subs[1])
        self.ready_nodes: Dict[str, bool] = {}
        self._pack_clock, self._pack_odom = clock_packer(), odometry_packer()   # bytes from templates
        self.started = False
        self._said_joining = False
        self.t_wall0 = time.monotonic()
        self.last_publish = time.monotonic()
        self.control_steps = 0
        self._next_progress = max(1, self.n_steps // 10)
        self._status_every = max(1, int(round(PROGRESS_STATUS_S / self.sc.control_dt)))
        self._progress_at = time.monotonic()
        self.publish_status(state="waiting", steps=0, mode=self.mode)
        self._last_tick = time.monotonic()
        self.wall_timer(0.02, self._tick)
        self._realtime_timer = None
        self._held = [self.plant.params.m * self.plant.params.g, 0.0, 0.0, 0.0]
        self._held_ns = [None, None]          # stamps of the held thrust and torque commands
        self._rt_log: Dict[str, list] = {"age_thrust": [], "age_torque": [], "lateness": []}
        self._rt_diag = FixedLayoutPublisher(self.pub_rt, RT_LAYOUT)
        self._rt_warned = False
        self._rx = [0, 0]          # thrust and torque commands received (one per step a loop computed)
        self._rt_diag_at, self._rt_diag_values = -DIAGNOSTICS_PERIOD_S, {}
        self._external_check_at = 0.0

    # ---- parameters -------------------------------------------------
    def _on_set(self, params):
        """The one parameter a running plant takes (every other is refused: ``refuse_fixed_parameters``)."""
        for p in params:
            if p.name == "timeout":
                if not (isinstance(p.value, float) and TIMEOUT.contains(p.value)):
                    return SetParametersResult(successful=False, reason=f"timeout must be {TIMEOUT.range_text()} s")
                self.timeout = p.value
        return SetParametersResult(successful=True)

    # ---- readiness and start ---------------------------------------------
    @property
    def others(self) -> List[str]:
        """The nodes the plant waits for (``graph_nodes`` and any found before the start)."""
        return [n for n in self._graph_nodes if n != "plant"]

    def run_started(self) -> bool:
        """Whether the run has started (the graph is fixed from then on)."""
        return self.started

    def on_peer_status(self, name: str, st: Dict) -> None:
        """Readiness of the others; a node that stops or fails ends the run."""
        self.ready_nodes[name] = bool(st.get("ready"))
        if self.finishing:
            return
        if st.get("state") == "stopped":
            # Another node was stopped (Ctrl-C, SIGTERM): the run cannot go on without it.
            self._end("interrupted", f"{name} stopped ({st.get('reason', 'signal')}) at t = {self.plant.t:.3f} s", 1)
        elif st.get("state") == "error":
            self._fail(f"{name}: {st.get('error', 'error')}", 1)

    def _tick(self):
        now = time.monotonic()
        gap, self._last_tick = now - self._last_tick, now
        if self.finishing:
            return
        if gap > PAUSE_S and self.started:
            # This timer runs every 20 ms: a gap this long means the plant itself was stopped
            # (SIGSTOP, a suspended terminal, a starved machine), not that the others are
            # silent.  The lockstep wait starts again instead of blaming them.
            self.get_logger().warning(f"the plant was paused for {gap:.1f} s (stopped or starved); "
                                      f"waiting for the step's commands again")
            self.last_publish = now
        if not self.started:
            external = self.external_loops()
            waiting = [n for n in self.others if not self.ready_nodes.get(n) and n not in external]
            if not waiting and self.publishers_matched():
                if self._joining(now):
                    return
                self._start()
            elif now - self.t_wall0 > self.startup_timeout:
                named = [f"{n} (no fo_quad {n} and no node publishing "
                         f"{self.resolve_topic_name(LOOP_OUTPUTS[n][0])})"
                         if n in LOOP_OUTPUTS and n not in self._peer_status else n for n in waiting]
                self._fail(f"startup timeout after {self.startup_timeout:g} s: not ready: "
                           f"{', '.join(named + self.unmatched()) or '?'}", 1)
            return
        if self._external and now - self._external_check_at > 0.1:
            # An external loop has no status to say it was stopped: its command writer leaving
            # the graph says it (Ctrl-C on it ends the run at once, not after the lockstep timeout).
            self._external_check_at = now
            for loop, node in sorted(self._external.items()):
                if self.count_publishers(self.resolve_topic_name(LOOP_OUTPUTS[loop][0])) == 0:
                    self._end("interrupted", f"{loop} ({node}, external) left the graph at t = {self.plant.t:.3f} s",
                              1)
                    return
        if self._external and self.control_steps == 0 and not (0 in self.thrust and 0 in self.torque) \
                and now - self._sent_at > RESEND_S:
            # An external loop's readers may match the odometry's writer a moment after that
            # writer matched them (discovery runs both ways; only the writer's side can be seen
            # from here), and a volatile reader drops what came before: step 0 goes out again
            # until its commands are in.  Our nodes answer a repeat with the commands they sent.
            self._sent_at = now
            self.pub_odom.publish(self._odom_raw)
        if self.mode == "lockstep" and now - self.last_publish > self.timeout:
            k = self.plant.ns
            missing = [t for t, have in (("cmd/thrust", k in self.thrust), ("cmd/torque", k in self.torque))
                       if not have]
            self._fail(f"lockstep timeout: no message on {', '.join(self.resolve_topic_name(t) for t in missing)} "
                       f"for t={self.plant.t:.6g} s within {self.timeout:g} s", 1)

    def _joining(self, now: float) -> bool:
        """Whether a ready graph still waits out ``join_window`` for a recorder not yet heard of."""
        left = self.t_wall0 + self.join_window - now
        if left <= 0 or "recorder" in self.others:
            return False
        if not self._said_joining:
            self._said_joining = True
            self.get_logger().info(f"the graph is ready; starting in {left:.1f} s unless a recorder shows up "
                                   f"first (join_window; -p join_window:=0.0 starts at once)")
        return True

    def _start(self):
        self.started = True
        self.fix_external_loops(self.external_loops())
        self.t_run0 = time.monotonic()
        msg = String()
        msg.data = self.scenario_json or json.dumps(self.sc.to_dict())
        self.pub_scn.publish(msg)
        self.publish_status(state="running", ready=True, steps=0, mode=self.mode, external=self._external)
        held = "".join(f"; {loop} held by {node} (external)" for loop, node in sorted(self._external.items()))
        self.get_logger().info(f"starting: {self.n_steps * self.sc.dt:g} s in {self.mode} mode{held}")
        self._publish_step()
        # Realtime: the wall clock starts once step 0's commands are in (below), so the
        # one-time costs of a graph's first messages (type support, transport buffers, each
        # law's first call) are not charged to the first steps as latency.

    # ---- stepping -------------------------------------------------------
    def _publish_step(self):
        # Odometry first: the loops wait for it; /clock (which no loop steps on) follows.
        ns = self.plant.ns
        if self.noise is None:
            self._odom_raw = self._pack_odom(ns, self.plant.x)
            self.pub_odom.publish(self._odom_raw)
        else:
            self._odom_raw = self._pack_odom(ns, self.noise.observe(self.plant.x))
            self.pub_odom.publish(self._odom_raw)
            self.pub_truth.publish(self._pack_odom(ns, self.plant.x))
        if self.pub_clock is not None:
            self.pub_clock.publish(self._pack_clock(ns))
        self.last_publish = self._sent_at = time.monotonic()

    def _on_thrust(self, raw):
        ns, (u1,) = self._read_thrust(raw)
        if self.mode == "lockstep" and ns < self.plant.ns:
            return   # a step already applied
        if ns not in self.thrust:
            self._rx[0] += 1
        self.thrust[ns] = u1
        self._try_advance()

    def _on_torque(self, raw):
        ns, t = self._read_torque(raw)
        if self.mode == "lockstep" and ns < self.plant.ns:
            return
        if ns not in self.torque:
            self._rx[1] += 1
        self.torque[ns] = t
        self._try_advance()

    def _try_advance(self):
        if self.mode == "realtime" and self.started and self._realtime_timer is None \
                and 0 in self.thrust and 0 in self.torque:
            self.t_run0 = time.monotonic() - self.sc.control_dt   # step 0 is due now
            self._realtime_timer = self.wall_timer(self.sc.control_dt / 4, self._realtime_step)
            self._realtime_step()
            return
        if self.mode != "lockstep" or not self.started or self.finishing:
            return
        k = self.plant.ns
        if k in self.thrust and k in self.torque:
            tq = self.torque.pop(k)
            u = [self.thrust.pop(k), tq[0], tq[1], tq[2]]
            self._advance(u)

    def _advance(self, u: List[float]):
        for _ in range(self.every):
            if not self.plant.step(u):
                self.control_steps += 1
                self._fail(f"unstable: {self.plant.failure}{self._latency_note()}", 3)
                return
            if self.plant.k >= self.n_steps:
                break
        self.control_steps += 1
        if self.control_steps % self._status_every == 0 and self.plant.k < self.n_steps:
            self.publish_status(steps=self.control_steps, t=self.plant.t)
        if self.plant.k >= self._next_progress or (self.control_steps % 100 == 0
                                                    and time.monotonic() - self._progress_at > 1.0):
            # every tenth of the run, and at least once a second of wall time (progress bars)
            while self._next_progress <= self.plant.k:
                self._next_progress += max(1, self.n_steps // 10)
            self._progress_at = time.monotonic()
            self.get_logger().info(f"progress t={self.plant.t:.3f} s")
        if self.plant.k >= self.n_steps:
            extra = {"realtime": self.realtime_summary()} if self.mode == "realtime" else {}
            self.publish_status(state="done", steps=self.control_steps, t=self.plant.t,
                                wall_s=round(time.monotonic() - self.t_run0, 4), **extra)
            if extra:
                self.get_logger().info(f"realtime: {extra['realtime']}")
            self.get_logger().info(f"done: {self.control_steps} control steps, t={self.plant.t:g} s")
            self.finish(0, flush=True, within=FLUSH_AT_END)
            return
        self._publish_step()

    def _fail(self, reason: str, code: int):
        self._end("error", reason, code)

    def _end(self, state: str, reason: str, code: int):
        """End the run: the final status (``error`` or ``interrupted``) with its cause, flushed
        (an interrupted run within :data:`FLUSH_AT_STOP`, as every node stopped by a signal:
        the whole graph is to be gone within 2 s of a Ctrl-C on any node).
        """
        if state == "error":
            self.get_logger().error(reason)
        else:
            self.get_logger().warning(reason)
        extra = {"realtime": self.realtime_summary()} if self.mode == "realtime" and self.started else {}
        if extra:
            self.get_logger().info(f"realtime: {extra['realtime']}")
        self.publish_status(state=state, error=reason, steps=self.control_steps, t=self.plant.t, **extra)
        self.finish(code, flush=True, **({"within": FLUSH_AT_STOP} if state == "interrupted" else {}))

    def on_stop(self, signame: str) -> None:
        """Stopped by a signal: tell the graph the run was interrupted (every node then leaves)."""
        self._end("interrupted", f"interrupted at t = {self.plant.t:.3f} s ({signame})", 128 + signal.Signals[signame])


def main(args: Optional[List[str]] = None) -> int:
    """``ros2 run fo_quad plant``."""
    return run_node(PlantNode, args, name="plant")


if __name__ == "__main__":
    exit_process(main())
