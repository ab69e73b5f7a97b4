"""Scenario definition: one closed-loop run, as a validated frozen dataclass.

A scenario loads from a YAML file (``config/*.yaml``, keys as below, optionally under
a top-level ``scenario:`` key) and from CLI flags; every field is checked and a bad
value raises :class:`ConfigError` naming the field, the value and the allowed range.
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Dict, Mapping, Optional, Tuple

from fo_quad_control import defaults
from fo_quad_control.config import ConfigError
from fo_quad_control.contract import available, get_spec
from fo_quad_control.laws.rbf_adfobc import RBFADFOBCConfig
from fo_quad_control.ops.inversion import InversionConfig
from fo_quad_control.params import QuadParams
from fo_quad_msgs.params import MAX_SEED, check_number, check_seed, param, param_like, spec_of
from fo_quad_msgs.yamlio import load_yaml
from fo_quad_sim.model.delay import delay_steps, transport_lags
from fo_quad_sim.model.disturbances import make_disturbance
from fo_quad_sim.model.trajectories import TRAJECTORIES

__all__ = ["Scenario", "ConfigError", "load_scenario", "scenario_from_mapping", "STATE_CHANNELS", "NOISE_STREAM"]

#: The 12 states in order (positions and velocities, then each angle and its rate).
STATE_CHANNELS = ("x", "vx", "y", "vy", "z", "vz", "phi", "dphi", "theta", "dtheta", "psi", "dpsi")
#: Second word of the measurement-noise generator's seed (``SeedSequence([seed, NOISE_STREAM])``).
NOISE_STREAM = 0x4E015E


@dataclass(frozen=True)
class Scenario:
    """One closed-loop run.

    Attributes
    ----------
    controller : str
        Registered law for both loops (``lqr``, ``fopid``, ``rbf_adfobc``).
    beta : float
        Fractional order of RBF-ADFOBC, in (-1, 1) (ignored by the baselines).
    payload : float
        The paper's payload, the constant disturbance d3 [m/s^2].
    tau : float
        Transport delay [s] on the channels in ``delay_channels``; a multiple of ``dt``.
    delay_channels : tuple of int
        Inputs (1..4) the delay acts on; the paper's scenarios delay the thrust path (1).
    tau_schedule : tuple of (t, tau) pairs
        A delay that changes during the run: from time ``t`` on, commands travel ``tau``
        (``tau`` before the first pair); times increasing, delays multiples of ``dt``.
    jitter : float
        Random extra delay [s] per command, uniform in whole plant steps of ``[0, jitter]``
        (a multiple of ``dt``), seeded by ``seed``.  With a schedule or jitter the link keeps
        the commands' order: see :mod:`fo_quad_sim.model.delay`.
    noise : dict
        Measurement noise: standard deviation per observed state channel (``x``, ``vx``,
        ``y``, ``vy``, ``z``, ``vz``, ``phi``, ``dphi``, ``theta``, ``dtheta``, ``psi``,
        ``dpsi``; m, m/s, rad, rad/s), added to the state the controllers observe at each
        control step, seeded by ``seed``; empty (the default) is none.  Metrics use the true state.
    duration : float
        Simulated time [s].
    dt : float
        Plant (RK4) step [s].
    control_dt : float
        Control period [s]; a multiple of ``dt``.
    trajectory : str
        ``helix`` (the paper's), ``hover`` or ``figure8``.
    trajectory_params : dict
        The trajectory's own fields by name (the helix's ``radius``, ``omega``, ``climb``, ``yaw``).
    initial_position : tuple of 3 floats
        Start position [m]; the vehicle starts at rest, level.
    initial_yaw : float
        Start yaw [rad] (0 by default; the reference yaw is pi).
    yaw_source : str
        Yaw used by the Eq. 15 inversion: ``desired`` (the paper's) or ``measured``.
    max_tilt : float
        Tilt limit of the inversion [rad], in (0, pi/2].
    u1_min, u1_max : float or None
        Thrust limits [N] of the inversion; None (the default) is unlimited, the
        convention that reproduces the paper's baseline tables.  Use ``u1_min: 0``
        and a finite ``u1_max`` for a physical vehicle.
    disturbances : tuple of dict
        Extra disturbances (see :mod:`fo_quad_sim.model.disturbances`), added to the payload.
    plant : dict
        Overrides of the plant's Table 1 parameters (model mismatch); the controllers
        keep the nominal values.
    gains : dict
        Overrides of the chosen controller's config (keys of its dataclass).
    window : tuple of 2 floats
        Metrics window [s].
    divergence_bound : float
        A position beyond this [m] on any axis ends the run as unstable.
    seed : int
        Seed of the gusts that have no ``seed`` of their own: the i-th disturbance, if such a
        gust, is seeded ``seed + i``.
    """

    controller: str = param(defaults.CONTROLLER, doc="law of both loops")
    beta: float = param_like(spec_of(RBFADFOBCConfig, "beta"), defaults.BETA)
    payload: float = param(2.0, unit="m/s^2", doc="the paper's payload, the constant disturbance d3")
    tau: float = param(0.05, lo=0.0, unit="s", doc="transport delay on delay_channels, a multiple of dt")
    delay_channels: Tuple[int, ...] = param((1,), doc="inputs (1..4) the delay acts on")
    tau_schedule: Tuple[Tuple[float, float], ...] = ()
    jitter: float = param(0.0, lo=0.0, unit="s", doc="random extra delay per command, up to this, a multiple of dt")
    noise: Dict[str, float] = field(default_factory=dict)
    duration: float = param(30.0, lo=0.0, lo_open=True, unit="s", doc="simulated time")
    dt: float = param(0.001, lo=0.0, hi=1.0, lo_open=True, unit="s", doc="plant (RK4) step")
    control_dt: float = param(defaults.CONTROL_DT, lo=0.0, lo_open=True, unit="s",
                              doc="control period, a multiple of dt")
    trajectory: str = param("helix", doc="reference trajectory")
    trajectory_params: Dict[str, float] = field(default_factory=dict)
    initial_position: Tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m", doc="start position")
    initial_yaw: float = param(0.0, unit="rad", doc="start yaw")
    yaw_source: str = param_like(spec_of(InversionConfig, "yaw_source"), defaults.YAW_SOURCE)
    max_tilt: float = param_like(spec_of(InversionConfig, "max_tilt"), defaults.MAX_TILT)
    u1_min: Optional[float] = param(None, unit="N", doc="thrust floor of the inversion (None: none)")
    u1_max: Optional[float] = param(None, lo=0.0, lo_open=True, unit="N",
                                    doc="thrust ceiling of the inversion (None: none)")
    disturbances: Tuple[Dict[str, Any], ...] = ()
    plant: Dict[str, float] = field(default_factory=dict)
    gains: Dict[str, Any] = field(default_factory=dict)
    window: Tuple[float, float] = param((0.0, 30.0), lo=0.0, unit="s", doc="metrics window [t0, t1]")
    divergence_bound: float = param(100.0, lo=0.0, lo_open=True, unit="m",
                                    doc="a position beyond this on any axis ends the run as unstable")
    seed: int = param(0, lo=0, hi=MAX_SEED, integer=True,
                      doc="seed of the gusts without their own (the i-th gets seed + i)")

    def __post_init__(self) -> None:
        at = [""]
        try:
            for check in (self._check_law, self._check_timing, self._check_path, self._check_inversion,
                          self._check_world, self._check_metrics):
                check(at)
        except ConfigError:
            raise
        except (TypeError, ValueError, AttributeError) as exc:
            name = at[0]
            raise ConfigError(f"scenario.{name} has an invalid value {getattr(self, name, None)!r}: {exc}") from None

    def _spec(self, at: list, name: str) -> Any:
        """Check field ``name`` against its spec; ``at[0]`` names the field being checked."""
        at[0] = name
        return spec_of(Scenario, name).check("scenario", name, getattr(self, name))

    def _multiple_of_dt(self, at: list, name: str, dt: float) -> float:
        """Field ``name`` checked against its spec and as a whole number of plant steps."""
        value = self._spec(at, name)
        try:
            delay_steps(value, dt, name=name)
        except ValueError as exc:
            raise ConfigError(f"scenario.{exc}") from None
        return value

    def _check_law(self, at: list) -> None:
        at[0] = "controller"
        if not isinstance(self.controller, str) or self.controller not in available():
            raise ConfigError(f"scenario.controller must be one of {available()}, got {self.controller!r}")
        self._spec(at, "beta")
        at[0] = "gains"
        if not isinstance(self.gains, Mapping):
            raise ConfigError(f"scenario.gains must be a mapping, got {self.gains!r}")
        try:   # the chosen law must accept the gain overrides
            get_spec(self.controller).config_type.from_dict(dict(self.gains))
        except ConfigError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"scenario.gains: {exc}") from None

    def _check_timing(self, at: list) -> None:
        check_number("scenario.payload", self.payload)
        dt = self._spec(at, "dt")
        if abs(dt * 1e9 - round(dt * 1e9)) > 1e-3 or dt < 1e-6:
            raise ConfigError(f"scenario.dt must be a whole number of nanoseconds >= 1 us, got {self.dt!r}")
        cdt = self._multiple_of_dt(at, "control_dt", dt)
        if cdt < dt:
            raise ConfigError(f"scenario.control_dt must be >= dt ({dt}), got {self.control_dt!r}")
        self._multiple_of_dt(at, "tau", dt)
        at[0] = "delay_channels"
        chans = tuple(self.delay_channels)
        if not chans or any(isinstance(c, bool) or c not in (1, 2, 3, 4) for c in chans):
            raise ConfigError(f"scenario.delay_channels must list inputs among 1..4, got {self.delay_channels!r}")
        object.__setattr__(self, "delay_channels", chans)
        self._multiple_of_dt(at, "jitter", dt)
        at[0] = "tau_schedule"
        if not isinstance(self.tau_schedule, (list, tuple)):
            raise ConfigError(f"scenario.tau_schedule must be a list of [t, tau] pairs, got {self.tau_schedule!r}")
        pairs = []
        for i, entry in enumerate(self.tau_schedule):
            if not isinstance(entry, (list, tuple)) or len(entry) != 2:
                raise ConfigError(f"scenario.tau_schedule[{i}] must be a pair [t, tau], got {entry!r}")
            pairs.append((check_number(f"scenario.tau_schedule[{i}]", entry[0]),
                          check_number(f"scenario.tau_schedule[{i}]", entry[1])))
        object.__setattr__(self, "tau_schedule", tuple(pairs))
        try:
            transport_lags(1, dt, self.tau, self.tau_schedule, self.jitter, 0)
        except ValueError as exc:
            raise ConfigError(f"scenario.{exc}") from None
        at[0] = "noise"
        if not isinstance(self.noise, Mapping):
            raise ConfigError(f"scenario.noise must be a mapping of state channels to standard deviations, "
                              f"got {self.noise!r}")
        for key, value in self.noise.items():
            if key not in STATE_CHANNELS:
                raise ConfigError(f"scenario.noise has unknown channel {key!r}; allowed: {list(STATE_CHANNELS)}")
            if check_number(f"scenario.noise.{key}", value) < 0:
                raise ConfigError(f"scenario.noise.{key} must be a standard deviation >= 0, got {value!r}")
        object.__setattr__(self, "noise", {k: float(v) for k, v in self.noise.items()})
        self._spec(at, "duration")
        if self.duration < cdt - 1e-12:
            raise ConfigError(f"scenario.duration must be at least one control period ({cdt:g} s), "
                              f"got {self.duration!r}")
        steps = self.duration / cdt
        if steps > MAX_CONTROL_STEPS:
            need = steps * BYTES_PER_STEP / 2 ** 30
            if not math.isfinite(need):
                raise ConfigError(f"scenario.duration {self.duration:g} s is more control steps than fit in "
                                  f"any memory; at most {MAX_CONTROL_STEPS:.3g} "
                                  f"({MAX_CONTROL_STEPS * cdt / 3600:g} h at this control_dt)")
            raise ConfigError(f"scenario.duration {self.duration:g} s is {steps:.3g} control steps; at most "
                              f"{MAX_CONTROL_STEPS:.3g} ({MAX_CONTROL_STEPS * cdt / 3600:g} h at this control_dt) "
                              f"fit: a run keeps about {BYTES_PER_STEP} B per step, so this one would need "
                              f"{need:.3g} GiB")

    def _check_path(self, at: list) -> None:
        at[0] = "trajectory"
        if self.trajectory not in TRAJECTORIES:
            raise ConfigError(f"scenario.trajectory must be one of {sorted(TRAJECTORIES)}, got {self.trajectory!r}")
        at[0] = "trajectory_params"
        if not isinstance(self.trajectory_params, Mapping):
            raise ConfigError(f"scenario.trajectory_params must be a mapping, got {self.trajectory_params!r}")
        for key, value in self.trajectory_params.items():
            check_number(f"scenario.trajectory_params.{key}", value)
        try:
            TRAJECTORIES[self.trajectory](**dict(self.trajectory_params))
        except TypeError as exc:
            raise ConfigError(f"scenario.trajectory_params: {exc}") from None
        at[0] = "initial_position"
        if len(tuple(self.initial_position)) != 3:
            raise ConfigError(f"scenario.initial_position must have 3 entries, got {self.initial_position!r}")
        object.__setattr__(self, "initial_position",
                           tuple(check_number("scenario.initial_position", v) for v in self.initial_position))
        self._spec(at, "initial_yaw")

    def _check_inversion(self, at: list) -> None:
        at[0] = "yaw_source"
        if self.yaw_source not in ("desired", "measured"):
            raise ConfigError(f"scenario.yaw_source must be 'desired' or 'measured', got {self.yaw_source!r}")
        at[0] = "max_tilt"
        tilt = check_number("scenario.max_tilt", self.max_tilt)
        if not spec_of(Scenario, "max_tilt").contains(tilt):
            raise ConfigError(f"scenario.max_tilt must lie in (0, pi/2] rad, got {self.max_tilt!r}")
        at[0] = "u1_min"
        lo = -math.inf if self.u1_min is None else check_number("scenario.u1_min", self.u1_min)
        hi = math.inf if self.u1_max is None else check_number("scenario.u1_max", self.u1_max)
        if hi <= 0 or lo >= hi:
            raise ConfigError(f"scenario.u1_max must be > 0 N and above u1_min, got "
                              f"u1_min={self.u1_min!r}, u1_max={self.u1_max!r}")

    def _check_world(self, at: list) -> None:
        at[0] = "disturbances"
        if isinstance(self.disturbances, (str, bytes, Mapping)):
            raise ConfigError(f"scenario.disturbances must be a list of mappings, got {self.disturbances!r}")
        dists = tuple(self.disturbances)
        if len(dists) > MAX_DISTURBANCES:
            raise ConfigError(f"scenario.disturbances has {len(dists)} entries; at most {MAX_DISTURBANCES} "
                              f"(each is evaluated at every plant step)")
        for i, d in enumerate(dists):
            if not isinstance(d, Mapping):
                raise ConfigError(f"scenario.disturbances[{i}] must be a mapping, got {d!r}")
            for key, value in d.items():
                if key not in ("kind", "channel", "seed", "n"):
                    check_number(f"scenario.disturbances[{i}].{key}", value)
            try:
                make_disturbance(d)
            except (ValueError, TypeError) as exc:
                raise ConfigError(f"scenario.disturbances[{i}]: {exc}") from None
        object.__setattr__(self, "disturbances", tuple(dict(d) for d in dists))
        at[0] = "plant"
        names = {f.name for f in fields(QuadParams)}
        if not isinstance(self.plant, Mapping):
            raise ConfigError(f"scenario.plant must be a mapping of Table 1 names to values, got {self.plant!r}")
        for key, value in dict(self.plant).items():
            if key not in names:
                raise ConfigError(f"scenario.plant has unknown key {key!r}; allowed: {sorted(names)}")
            if check_number(f"scenario.plant.{key}", value) <= 0:
                raise ConfigError(f"scenario.plant.{key} must be > 0, got {value!r}")
        self._spec(at, "divergence_bound")
        at[0] = "seed"
        check_seed("scenario.seed", self.seed)

    def _check_metrics(self, at: list) -> None:
        at[0] = "window"
        w = tuple(self.window)
        if (len(w) != 2 or check_number("scenario.window", w[0]) < 0
                or check_number("scenario.window", w[1]) <= w[0]):
            raise ConfigError(f"scenario.window must be [t0, t1] with 0 <= t0 < t1, got {self.window!r}")
        object.__setattr__(self, "window", (float(w[0]), float(w[1])))

    def initial_state(self) -> list:
        """The 12-state at t = 0: at rest at ``initial_position``, level, yaw ``initial_yaw``."""
        x = [0.0] * 12
        x[0], x[2], x[4] = self.initial_position
        x[10] = float(self.initial_yaw)
        return x

    def with_(self, **changes: Any) -> "Scenario":
        """A validated copy with some fields changed."""
        return replace(self, **changes)

    def to_dict(self) -> Dict[str, Any]:
        """Plain-data form (YAML/JSON ready)."""
        d = asdict(self)
        for k, v in d.items():
            if isinstance(v, tuple):
                d[k] = [list(e) if isinstance(e, tuple) else e for e in v]
        return d

    def noise_sigma(self) -> Optional[Tuple[float, ...]]:
        """The 12 standard deviations of the measurement noise, state order; None without noise."""
        if not any(self.noise.values()):
            return None
        return tuple(float(self.noise.get(name, 0.0)) for name in STATE_CHANNELS)


#: Control steps a run may have: a run keeps its log in memory, about :data:`BYTES_PER_STEP`
#: a step (time, state, reference, inputs; docs/benchmarks.md, *Memory of a run*), so 2e7 steps
#: (5.6 h at 1 kHz) need about 4.5 GiB.
MAX_CONTROL_STEPS = 20_000_000
#: Disturbances a scenario may list.
MAX_DISTURBANCES = 1000
BYTES_PER_STEP = 240


def scenario_from_mapping(data: Mapping[str, Any], base: Scenario | None = None) -> Scenario:
    """Build a scenario from a mapping, rejecting unknown keys by name."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"a scenario must be a mapping of keys to values, got {type(data).__name__}")
    if "scenario" in data and len(data) == 1 and isinstance(data["scenario"], Mapping):
        data = data["scenario"]
    if data and all(isinstance(v, Mapping) and "ros__parameters" in v for v in data.values()):
        data = _from_ros_parameters(data)
    allowed = {f.name for f in fields(Scenario)}
    unknown = sorted(k for k in data if k not in allowed)
    if unknown:
        raise ConfigError(f"unknown scenario key(s) {unknown}; allowed: {sorted(allowed)}")
    try:
        return replace(base or Scenario(), **dict(data))
    except TypeError as exc:  # pragma: no cover - guarded by the key check
        raise ConfigError(str(exc)) from None


#: Controller nodes whose parameters a ROS parameter file may give a scenario.
_CONTROLLER_NODES = ("position_controller", "attitude_controller")


def _from_ros_parameters(doc: Mapping[str, Any]) -> Dict[str, Any]:
    """A scenario's law and gains from a ROS 2 parameter file of the controller nodes (the file
    ``fo-quad tune`` writes): ``controller``, ``beta`` and ``<law>.<gain>`` of each node, which
    must agree.
    """
    out: Dict[str, Any] = {}
    for node, entry in doc.items():
        name = node.rsplit("/", 1)[-1]
        if name not in _CONTROLLER_NODES:
            raise ConfigError(f"parameter file: {node!r} is not a controller node ({', '.join(_CONTROLLER_NODES)})")
        params = entry["ros__parameters"] or {}
        law = params.get("controller")
        if not isinstance(law, str):
            raise ConfigError(f"parameter file: {node} sets no controller")
        mine: Dict[str, Any] = {"controller": law, "gains": {}}
        for k, v in params.items():
            if k == "controller":
                continue
            if k == "beta":
                mine["beta"] = v
            elif k.startswith(law + "."):
                mine["gains"][k[len(law) + 1:]] = tuple(v) if isinstance(v, list) else v
            else:
                raise ConfigError(f"parameter file: {node}.{k} is not {law}'s (a scenario takes controller, beta "
                                  f"and {law}.<gain> from it)")
        if out and mine != out:
            raise ConfigError("parameter file: the controller nodes set different laws or gains")
        out = mine
    return out


def load_scenario(path: str | os.PathLike, **overrides: Any) -> Scenario:
    """Load a scenario YAML file, then apply ``overrides`` (e.g. from CLI flags)."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise ConfigError(f"scenario file {path!r} does not exist")
    if os.path.isdir(path):
        raise ConfigError(f"scenario file {path!r} is a directory; give a YAML file")
    if not os.path.isfile(path):
        raise ConfigError(f"scenario file {path!r} is not a regular file (a FIFO or device?); give a YAML file")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except UnicodeDecodeError:
        raise ConfigError(f"scenario file {path!r} is not UTF-8 text (binary, or UTF-16?); "
                          f"save it as UTF-8 YAML") from None
    except OSError as exc:
        raise ConfigError(f"scenario file {path!r} cannot be read: {exc.strerror}") from None
    if "\x00" in text:
        raise ConfigError(f"scenario file {path!r} holds NUL bytes: not a text file")
    data = load_yaml(text, f"scenario file {path!r}")
    if data is None:
        data = {}
    sc = scenario_from_mapping(data)
    return scenario_from_mapping(overrides, sc) if overrides else sc
