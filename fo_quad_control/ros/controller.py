"""Shared machinery of the two controller nodes: the ``controller`` parameter, gains
as parameters, validation, and run-time swaps.

Every registered law's config fields are declared as ``<law>.<field>`` parameters
(e.g. ``lqr.q``, ``fopid.kp``).  Setting ``controller`` or a gain builds the new law
first; if that fails the set is rejected with the reason and the running law keeps
going.  An accepted change takes effect at the first control step with ``t >= swap_at``
(the ``swap_at`` parameter, simulated seconds; 0 or a time already past: the next step).
The same ``swap_at`` on both controller nodes swaps both loops at the same step
(``fo-quad swap`` does that in one command).  The new law is reset and, where it supports
it (``prime``), initialized so its first output equals the last output of the law it
replaces (bumpless transfer).  A change that leaves law and gains as they are (``swap_at``
alone, say) is no swap: nothing is reset.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Dict, List, Optional

from nav_msgs.msg import Odometry
from rcl_interfaces.msg import SetParametersResult

from fo_quad_control import defaults
from fo_quad_control.contract import REGISTRY, available, diagnostics_layout, get_spec
from fo_quad_control.laws.rbf_adfobc import RBFADFOBCConfig
from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import spec_of
from fo_quad_msgs.ros.node import FoQuadNode, declare, declare_dataclass, param_value
from fo_quad_msgs.ros.qos import profile
from fo_quad_msgs.ros.codecs import odometry_reader

__all__ = ["ControllerNodeMixin"]

#: The nodes' scenario-wide beta has the range of the law that uses it.
BETA = spec_of(RBFADFOBCConfig, "beta")


class ControllerNodeMixin(FoQuadNode):
    """Mixin for a controller node; subclasses define ``_build_law(name, gains)``."""

    loop: str = ""

    def setup_controller(self, graph, extra_params: Callable[[], None]) -> None:
        """Declare the law parameters, build the active law and install the set-parameters check."""
        self.law_name = declare(self, "controller", defaults.CONTROLLER,
                                f"law of this node's loop (set it on both controller nodes to change both): "
                                f"{', '.join(available())}")
        self.control_dt = declare(self, "control_dt", defaults.CONTROL_DT, "control period [s]")
        self.swap_at = declare(self, "swap_at", 0.0,
                               "simulated time [s] from which an accepted change of law or gains applies "
                               "(0 or past: the next step); the same value on both controller nodes swaps "
                               "both loops at one step")
        self.gains: Dict[str, Dict[str, Any]] = {}
        for name in available():
            # beta is one parameter of the node ("beta"), not a gain of each law that has one.
            self.gains[name] = declare_dataclass(self, name, REGISTRY[name].config_type, skip=("beta",))
        extra_params()
        if self.law_name not in self.gains:
            raise ConfigError(f"{self.loop}: bad parameters: controller must be one of {available()}, "
                              f"got {self.law_name!r}")
        self.setup_common(self.loop, graph)
        try:
            self.law = self._build_law(self.law_name, self.gains[self.law_name])
        except ValueError as exc:
            raise ConfigError(f"{self.loop}: bad parameters: {exc}") from None
        self.law.reset()
        self._warm(self.law_name, self.gains[self.law_name])
        self.pending = None
        self.last_output: Optional[tuple] = None
        self.steps = 0
        self.swaps = 0
        self.since = 0.0          # when the running law (and its gains) took over [s]
        self._laws = available()
        self._layout = diagnostics_layout(self.loop.split("_", 1)[0])
        self._diag_index = {k: i for i, k in enumerate(self._layout)}
        self._diag_nan = [math.nan] * len(self._layout)
        self._diag_active = [self._diag_index[f"active.{n}"] for n in self._laws]
        self._unknown_diag: set = set()
        self.add_on_set_parameters_callback(self._on_set)

    def warm_target(self):  # pragma: no cover - overridden
        """A harmless target of the loop (hover) for :meth:`_warm`; the node defines it."""
        raise NotImplementedError

    def _warm(self, name: str, gains: Dict[str, Any], extra: Optional[Dict[str, Any]] = None) -> None:
        """Step a throwaway instance of the law once, so compiled kernels are loaded (or
        compiled) now, not at the law's first real step: in realtime mode that first step
        would otherwise hold the loop for as long as loading takes.
        """
        law = self._build_law(name, gains, extra)
        law.reset()
        law.step(0.0, [0.0] * 12, self.warm_target())

    def law_overrides(self, name: str, gains: Dict[str, Any], beta: Any) -> Dict[str, Any]:
        """The law's overrides with the node's ``beta`` (checked against the law's own range)."""
        BETA.check(self.get_name(), "beta", beta)
        return get_spec(name).overrides(gains, beta)

    def status_fields(self) -> Dict[str, Any]:
        """What the node's status topic says about its law."""
        return {"controller": self.law_name, "gains": self.gains.get(self.law_name, {}), "swaps": self.swaps,
                "since": self.since, "laws": self._laws,
                "pending": None if self.pending is None else {"controller": self.pending[0], "at": self.pending[4]}}

    def diagnostic_values(self) -> Dict[str, Any]:
        """``/diagnostics``: the status fields, and the steps this loop computed so far."""
        return {**super().diagnostic_values(), "step": self.steps}

    # ---- parameter changes ---------------------------------------------------
    def _on_set(self, params):
        # Start from a change accepted but not yet applied: a non-atomic set_parameters calls
        # this once per parameter, and each call must build on the ones before it.
        if self.pending is not None:
            name, base, base_extra, _, at = self.pending
        else:
            name, base, base_extra, at = self.law_name, self.gains, self.extra_values(), self.swap_at
        gains = {k: dict(v) for k, v in base.items()}
        extra = dict(base_extra)
        touched = set()
        for p in params:
            value = param_value(p.value)
            if p.name == "controller":
                name = value
            elif "." in p.name and p.name.split(".", 1)[0] in gains:
                law, field = p.name.split(".", 1)
                gains[law][field] = value
                touched.add(law)
            elif p.name in extra:
                extra[p.name] = value
            elif p.name == "swap_at":
                if not (isinstance(value, float) and math.isfinite(value)):
                    return SetParametersResult(successful=False, reason=f"swap_at must be a finite time [s], "
                                                                        f"got {value!r}")
                at = value
            elif p.name in ("control_dt", "graph_nodes", "use_sim_time"):
                if p.name == "use_sim_time":
                    continue
                return SetParametersResult(successful=False, reason=f"{p.name} is fixed for a run")
        try:
            if name not in gains:
                raise ValueError(f"controller must be one of {available()}, got {name!r}")
            for law in touched - {name}:   # gains of an inactive law are checked too
                REGISTRY[law].config_type.from_dict(gains[law])
            new = self._build_law(name, gains[name], extra)
            if name != self.law_name:
                self._warm(name, gains[name], extra)
        except ValueError as exc:
            self.get_logger().warning(f"rejected parameter change: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        self.pending = (name, gains, extra, new, at)
        self.swap_at = at
        self.publish_status(**self.status_fields())
        return SetParametersResult(successful=True)

    def apply_pending(self, t: float, x, target) -> None:
        """Swap in an accepted law before computing step ``t`` (once ``t`` reaches ``swap_at``)."""
        if self.pending is None:
            return
        name, gains, extra, new, at = self.pending
        if t < at - 1e-9:
            return
        self.pending = None
        if name == self.law_name and gains == self.gains and extra == self.extra_values():
            self.publish_status(**self.status_fields())
            return   # nothing changed (swap_at alone): the running law goes on untouched
        new.reset()
        if self.last_output is not None and hasattr(new, "prime"):
            new.prime(t, x, target, self.last_output)
        old = self.law_name
        self.law, self.law_name, self.gains = new, name, gains
        self.set_extra_values(extra)
        self.swaps += 1
        self.since = t
        self.get_logger().info(f"controller {old} -> {name} at t={t:.6g} s")
        self.publish_status(**self.status_fields())

    # loop-specific parameters (``self.extra``, declared by the node's ``extra`` callback)
    def extra_values(self) -> Dict[str, Any]:
        """The loop's own parameters (not a law's gains) as they stand."""
        return dict(getattr(self, "extra", {}))

    def set_extra_values(self, values: Dict[str, Any]) -> None:
        """Commit the loop's own parameters of an accepted change."""
        self.extra = dict(values)

    # the plumbing both loops share
    def pair_inputs(self, second_type, second_topic: str, second_reader, *, second_qos: Optional[str] = None,
                    many: bool = False) -> None:
        """Subscribe ``odom`` and ``second_topic``; call ``self.on_pair(ns, odom, other)`` once
        both messages of a control step (same stamp) are in, in whichever order they came.

        Both arrive as bytes and are read by :func:`~fo_quad_msgs.ros.raw.odometry_reader` and
        ``second_reader`` (``raw -> (ns, values)``, or with ``many`` ``raw -> [(ns, values),
        ...]``: a message that carries several steps, as the reference's segments do): ``odom``
        is the 13 numbers :func:`~fo_quad_msgs.codec.decode_state` takes, ``other`` the second
        reader's values.  ``second_qos`` fixes the second subscription's QoS class (else it
        follows odom's: ``control``, or ``latest`` with a realtime plant).

        A message of a step already computed (a sample sent again while the graph starts)
        is dropped, so every step runs exactly once; an odometry of the step last computed,
        sent again, gets that step's commands (``self.sent``, set by ``on_pair``) again.  With
        a realtime plant the inputs keep only the newest sample (QoS ``latest``): a loop that
        falls behind skips steps.
        """
        waiting: Dict[str, Dict[int, Any]] = {"odom": {}, second_topic: {}}
        other = {"odom": second_topic, second_topic: "odom"}
        self._waiting = waiting
        self._last_ns = -1
        self.sent: tuple = ()     # (publisher, bytes) of the commands of the step last computed

        pairs = [0]

        def one(topic, ns, msg):
            if ns <= self._last_ns:
                if ns == self._last_ns and topic == "odom":
                    # The plant sends step 0 again while an external loop has not answered
                    # it: the commands of that step go out again (readers drop a repeat).
                    for pub, raw in self.sent:
                        pub.publish(raw)
                return
            mine, theirs = waiting[topic], waiting[other[topic]]
            if ns in theirs:
                pair = {topic: msg, other[topic]: theirs.pop(ns)}
                self._last_ns = ns
                pairs[0] += 1
                if pairs[0] % 64 == 0:
                    # Halves of skipped steps (realtime) can never pair now (anything at or
                    # before the last step is dropped on arrival): let them go.  Not every
                    # step: the reference's dict holds the samples ahead, a few hundred.
                    for d in (mine, theirs):
                        for k in [k for k in d if k < ns]:
                            del d[k]
                self.on_pair(ns, pair["odom"], pair[second_topic])
            else:
                mine[ns] = msg

        read_odom = odometry_reader()

        def make_cb(topic):
            if topic == "odom":
                def cb(raw):
                    ns, msg = read_odom(raw)
                    one("odom", ns, msg)
            elif many:
                def cb(raw):
                    for ns, msg in second_reader(raw):
                        one(second_topic, ns, msg)
            else:
                def cb(raw):
                    ns, msg = second_reader(raw)
                    one(second_topic, ns, msg)
            return cb

        self._make_cb = make_cb
        self._second = (second_type, second_topic, second_qos)
        self._input_subs = []
        self._subscribe_inputs("control")
        self._realtime = False
        self.wall_timer(0.02, self._ready_tick)

    def _subscribe_inputs(self, qos: str) -> None:
        """(Re)create the input subscriptions with QoS class ``qos`` (a second input of a fixed
        class is created once and kept).
        """
        second_type, second_topic, second_qos = self._second
        keep = [s for s in self._input_subs[1:] if second_qos is not None]
        for sub in self._input_subs[:1] + ([] if keep else self._input_subs[1:]):
            self.streams.destroy(sub)
        odom = self.streams.subscription(Odometry, "odom", self._make_cb("odom"), profile(qos))
        second = keep or [self.streams.subscription(second_type, second_topic, self._make_cb(second_topic),
                                                    profile(second_qos or qos))]
        self._input_subs = [odom] + second
        self._watch_sub = [(t, s) for t, s in self._watch_sub if t not in ("odom", second_topic)]
        self.watch_subscription("odom", self._input_subs[0])
        self.watch_subscription(second_topic, self._input_subs[1])

    def progress_mark(self) -> Any:
        """The last step computed: it stands still while the plant does (see ``stall_timeout``)."""
        return getattr(self, "_last_ns", None)

    def on_plant_status(self, status: Dict[str, Any]) -> None:
        """A realtime plant: inputs switch to newest-only before the start (no backlog ever
        builds up behind a slow step); then the default (leave once the run is over).
        """
        if status.get("mode") == "realtime" and not self._realtime and not self.run_started():
            self._realtime = True
            self.get_logger().info("realtime plant: inputs keep only the newest sample")
            self.publish_status(ready=False)
            self._subscribe_inputs("latest")
        super().on_plant_status(status)

    def on_pair(self, ns: int, odom, other) -> None:  # pragma: no cover - overridden
        """One control step with both inputs of stamp ``ns``; the node defines it."""
        raise NotImplementedError

    def inputs_ready(self) -> bool:
        """Whether the node holds what it needs before the first odometry (default: nothing)."""
        return True

    def _ready_tick(self) -> None:
        # The plant's status comes first: it says the mode, and the mode sets the inputs' QoS.
        if not self._status.get("ready") and self._plant_state is not None and self.publishers_matched() \
                and self.inputs_ready():
            self.publish_status(ready=True)

    def diagnostics_row(self, t: float) -> List[float]:
        """The loop's diagnostics in its fixed layout (:func:`diagnostics_layout`), as values in
        label order: the law's internals (NaN where the running law has no such signal), the
        step time, the running law (``law`` index, ``active.<law>`` flags) and ``swap``, the
        number of swaps so far (a new value starts a new segment: new law or new gains).
        """
        idx = self._diag_index
        row = self._diag_nan.copy()
        for k, v in self.law.internals().items():
            i = idx.get(k)
            if i is not None:
                row[i] = v
            elif k not in self._unknown_diag:   # a law whose spec does not list a signal
                self._unknown_diag.add(k)
                self.get_logger().warning(f"diagnostic {k!r} of {self.law_name} is not in the layout: dropped")
        row[idx["t"]] = t
        law = self._laws.index(self.law_name)
        row[idx["law"]] = float(law)
        for j, i in enumerate(self._diag_active):
            row[i] = 1.0 if j == law else 0.0
        row[idx["swap"]] = float(self.swaps)
        return row

    def diagnostics(self, t: float) -> Dict[str, float]:
        """:meth:`diagnostics_row` as a mapping label -> value."""
        return dict(zip(self._layout, self.diagnostics_row(t)))


def finite_or_none(v: float) -> Optional[float]:
    """ROS parameters carry +-inf for 'unlimited'; the core wants None."""
    return None if math.isinf(v) else v

