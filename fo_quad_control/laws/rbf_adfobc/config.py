"""Parameters of RBF-ADFOBC: Table 2 defaults, the variants' switches, per-channel overrides."""

from __future__ import annotations

import math
from dataclasses import dataclass

from fo_quad_control.config import ConfigError, check_positive, freeze, from_mapping
from fo_quad_control.laws.cascade import SetpointRate
from fo_quad_msgs.params import check_fields, param

__all__ = ["RBFADFOBCConfig"]


@dataclass(frozen=True)
class RBFADFOBCConfig:
    """Parameters of RBF-ADFOBC (Table 2 defaults, the same in every channel).

    The fields from ``k_pos`` on are the ``predictor`` variant's own (see
    :mod:`fo_quad_control.laws.rbf_adfobc.predictor`).  Of the fields before them it also uses
    ``beta``, ``r``, ``fo_*``, ``rbf_*``, ``tau_hat`` (its initial delay estimate),
    ``estimate_bounds`` (bounds of the mass and inertia estimates) and ``tilt_limit``.

    Attributes
    ----------
    a1, a2, b1, b2, c1, c2 : float
        Table 2's a, b (networks 1 and 2) and c·1, c·2.
    gamma1, gamma2, gamma3, nu1, nu2, nu3 : float
        Adaptation gains and sigma-modification rates of the three estimates.
    h, r, lam, eps : float
        Fractional-term gain, its decay rate [1/s], compensator gain, rho threshold.
    beta : float
        Fractional order, in (-1, 1).
    variant : str
        ``predictor`` (default: our delay-robust law, the fields at the end), ``stable`` or
        ``paper`` (sets the defaults of the switches below when they are "auto").
    tau_hat : float
        The controller's own delay estimate [s] (> 0; never the plant's true delay).
    fo_n, fo_wb, fo_wh : Oustaloup order and band [rad/s].
    fo_start : str
        ``caputo`` (feed z1 - z1(0)), ``rl`` (feed z1) or ``auto`` (caputo in both variants;
        rl orders beta like the paper but loses the (2, 0.10) cell, see the report).
    rbf_lo, rbf_hi, rbf_nodes, rbf_width : centers evenly on [lo, hi], common width.
    substeps : int
        Euler substeps of the compensator and adaptive states per control period.
    nominal_coords : bool or "auto"
        Use the nominal J (not the estimate) in the coordinate change tau/(2J).
    gravity_free_compensator : bool or "auto"
        Drive the z compensator with the gravity-free part of uz.
    rho_term : bool or "auto"
        Include the h z1 rho(z2, eps) E cross-term of Q.
    fractional_attitude : bool or "auto"
        Apply the fractional term in the attitude channels too.
    compensator : bool or "auto"
        Run the Pade compensation system (off: y1 = y2 = 0).
    estimate_bounds : [lo, hi], "none" or "auto"
        Projection of the inertia estimates onto [lo, hi] x nominal ("none": unbounded).
    theta1_init, theta3_init : float
        Initial network-weight estimates (>= 0; default 0).
    theta2_init_scale : float
        Initial inertia estimate as a multiple of the nominal m or I (> 0; default 1).
    y1_leak : float or "auto"
        Extra leak [1/s] of the compensator state y1 (``- y1_leak * y1`` in its equation);
        0 is the paper's.  Without it y1 integrates the steady control and becomes a
        steady tracking offset (about 1 m on the helix).
    tilt_limit : float or "auto"
        Limit [rad] of the tilt the position loop asks for: the horizontal virtual
        control is scaled to at most ``tan(tilt_limit) * uz`` (pi/2: no limit).
        "auto" (every switch's default) takes the value of ``variant``.
    gravity_ff : bool
        The z channel's u = theta2 (Q + g).
    setpoint_rate, setpoint_bandwidth : attitude-setpoint rate estimate (see cascade).
    per_channel : dict or None
        Overrides per channel, e.g. ``{"z": {"c1": 3.0}, "roll": {"beta": 0.1}}``; keys
        ``x, y, z, roll, pitch, yaw``, values any of the fields above (Table 2 per channel;
        ``paper`` and ``stable`` only).
    k_pos : float
        Backstepping gain, position [1/s]; > 0 (default 4.0).
    k_att : float
        Backstepping gain, attitude [1/s]; > 0 (default 20.0).
    filter_pos : float
        Command filter of the position virtual controls [rad/s]; > 0 (default 40.0).
    filter_att : float
        Command filter of the roll and pitch setpoints [rad/s]; > 0 (default 60.0).
    filter_rate : float
        Command filter of the attitude loop's virtual rates [rad/s]; > 0 (default 150.0).
    filter_yaw : float
        Command filter of the yaw setpoint (the heading turns smoothly) [rad/s]; > 0 (default 2.0).
    filter_zeta : float
        Damping ratio of the command filters; > 0 (default 1.0).
    tau_hat_torque : float
        Delay assumed on u2..u4 (0: torques not delayed) [s]; in [0, 1] (default 0.0).
    tau_estimation : bool
        Estimate the thrust delay online, starting from tau_hat (default True).
    tau_max : float
        Largest delay estimate [s]; in (0, 2] (default 0.6).
    tau_candidates : int
        Delay models compared, evenly on [0, tau_max]; in [2, 200] (default 61).
    tau_rate : float
        Speed of the delay estimate [1/s]; > 0 (default 4.0).
    tau_memory : float
        Memory of the delay models' residual energy [s]; > 0 (default 1.0).
    tau_contrast : float
        Residual contrast below which the delay estimate holds; in (0, 1) (default 0.3).
    observer_pos : float
        Velocity-observer gain [1/s]; > 0 (default 20.0).
    observer_att : float
        Rate-observer gain [1/s]; > 0 (default 50.0).
    learn_pos : float
        Learning rate of the position networks; >= 0 (default 20.0).
    learn_att : float
        Learning rate of the attitude networks; >= 0 (default 50.0).
    weight_radius : float
        Radius of the weight ball (projection); > 0 (default 15.0).
    gamma_mass : float
        Adaptation gain of the mass estimate; >= 0 (default 0.0).
    gamma_inertia : float
        Adaptation gain of the inertia estimates; >= 0 (default 0.0).
    yaw_correction : bool
        Hand Eq. 15 forces rotated for the measured yaw (default True).
    exact_inversion : bool
        Eq. 15 divides by the attitude that makes the force (false: by the measured one, the paper's) (default True).
    frac_gain : float
        Gain h of the fractional term (0: off); >= 0 (default 0.0).
    """

    CHANNELS = ("x", "y", "z", "roll", "pitch", "yaw")

    a1: float = param(5.0, lo=0.0, lo_open=True, doc="Table 2 a of network 1")
    a2: float = param(5.0, lo=0.0, lo_open=True, doc="Table 2 a of network 2")
    b1: float = param(1.0, lo=0.0, lo_open=True, doc="Table 2 b of network 1")
    b2: float = param(1.0, lo=0.0, lo_open=True, doc="Table 2 b of network 2")
    c1: float = param(5.0, lo=0.0, lo_open=True, doc="backstepping gain c.1 (Table 2)")
    c2: float = param(5.0, lo=0.0, lo_open=True, doc="backstepping gain c.2 (Table 2)")
    gamma1: float = param(10.0, lo=0.0, lo_open=True, doc="adaptation gain of theta1 (network 1 weight)")
    gamma2: float = param(10.0, lo=0.0, lo_open=True, doc="adaptation gain of theta2 (inertia estimate)")
    gamma3: float = param(10.0, lo=0.0, lo_open=True, doc="adaptation gain of theta3 (network 2 weight)")
    nu1: float = param(10.0, lo=0.0, unit="1/s", doc="sigma-modification rate of theta1")
    nu2: float = param(10.0, lo=0.0, unit="1/s", doc="sigma-modification rate of theta2")
    nu3: float = param(10.0, lo=0.0, unit="1/s", doc="sigma-modification rate of theta3")
    h: float = param(2.0, lo=0.0, doc="gain of the fractional term E")
    r: float = param(0.1, lo=0.0, unit="1/s", doc="decay rate of the fractional term, exp(-r t)")
    lam: float = param(2.0, lo=0.0, lo_open=True, doc="compensator gain lambda (Eq. 20)")
    eps: float = param(0.01, lo=0.0, lo_open=True, doc="threshold epsilon of rho(z, eps)")
    beta: float = param(0.5, lo=-1.0, hi=1.0, lo_open=True, hi_open=True, doc="fractional order beta")
    variant: str = param("predictor", choices=("paper", "stable", "predictor"),
                         doc="predictor (our delay-robust law, default) | stable (paper's structure, ours) | paper")
    tau_hat: float = param(0.05, lo=0.0, lo_open=True, unit="s", doc="the controller's own delay estimate")
    fo_n: int = param(5, lo=1, integer=True, doc="Oustaloup order N")
    fo_wb: float = param(1e-3, lo=0.0, lo_open=True, unit="rad/s", doc="Oustaloup band, low edge")
    fo_wh: float = param(1e3, lo=0.0, lo_open=True, unit="rad/s", doc="Oustaloup band, high edge")
    fo_start: str = param("auto", choices=("caputo", "rl", "auto"), doc="fractional operator start")
    rbf_lo: float = param(-2.0, doc="lowest RBF center")
    rbf_hi: float = param(2.0, doc="highest RBF center")
    rbf_nodes: int = param(5, lo=1, integer=True, doc="RBF nodes per network")
    rbf_width: float = param(2.0, lo=0.0, lo_open=True, doc="common RBF width eta")
    substeps: int = param(10, lo=1, integer=True, doc="Euler substeps of the internal states per control period")
    nominal_coords: object = param("auto", doc="nominal J in tau/(2J): true, false or auto (the variant's)")
    gravity_free_compensator: object = param("auto", doc="z compensator fed without gravity: true, false or auto")
    rho_term: object = param("auto", doc="the h z1 rho(z2, eps) E cross-term: true, false or auto")
    fractional_attitude: object = param("auto", doc="fractional term in the attitude channels: true, false or auto")
    compensator: object = param("auto", doc="run the Pade compensation system: true, false or auto")
    estimate_bounds: object = param("auto", doc="inertia-estimate projection 'lo,hi' x nominal, none or auto")
    theta1_init: float = param(0.0, lo=0.0, doc="initial theta1")
    theta3_init: float = param(0.0, lo=0.0, doc="initial theta3")
    theta2_init_scale: float = param(1.0, lo=0.0, lo_open=True, doc="initial inertia estimate / nominal")
    y1_leak: object = param("auto", doc="extra leak of y1 [1/s] (>= 0) or auto")
    tilt_limit: object = param("auto", doc="tilt the position loop may ask for [rad] (> 0) or auto")
    gravity_ff: bool = param(True, doc="the z channel's u = theta2 (Q + g)")
    setpoint_rate: str = param("filtered", choices=SetpointRate.MODES, doc="attitude-setpoint rate estimate")
    setpoint_bandwidth: float = param(50.0, lo=0.0, lo_open=True, unit="rad/s",
                                      doc="bandwidth of the filtered setpoint rate")
    per_channel: object = param(None, doc="overrides per channel (x, y, z, roll, pitch, yaw): a mapping, or "
                                          "as a ROS parameter its JSON/YAML text ('' for none)")
    # --- the predictor variant only (docs/rbf_adfobc_reproduction.md, "Our variant")
    k_pos: float = param(4.0, lo=0.0, lo_open=True, unit="1/s", doc="predictor: backstepping gain, position")
    k_att: float = param(20.0, lo=0.0, lo_open=True, unit="1/s", doc="predictor: backstepping gain, attitude")
    filter_pos: float = param(40.0, lo=0.0, lo_open=True, unit="rad/s",
                              doc="predictor: command filter of the position virtual controls")
    filter_att: float = param(60.0, lo=0.0, lo_open=True, unit="rad/s",
                              doc="predictor: command filter of the roll and pitch setpoints")
    filter_rate: float = param(150.0, lo=0.0, lo_open=True, unit="rad/s",
                               doc="predictor: command filter of the attitude loop's virtual rates")
    filter_yaw: float = param(2.0, lo=0.0, lo_open=True, unit="rad/s",
                              doc="predictor: command filter of the yaw setpoint (the heading turns smoothly)")
    filter_zeta: float = param(1.0, lo=0.0, lo_open=True, doc="predictor: damping ratio of the command filters")
    tau_hat_torque: float = param(0.0, lo=0.0, hi=1.0, unit="s",
                                  doc="predictor: delay assumed on u2..u4 (0: torques not delayed)")
    tau_estimation: bool = param(True, doc="predictor: estimate the thrust delay online, starting from tau_hat")
    tau_max: float = param(0.6, lo=0.0, hi=2.0, lo_open=True, unit="s", doc="predictor: largest delay estimate")
    tau_candidates: int = param(61, lo=2, hi=200, integer=True,
                                doc="predictor: delay models compared, evenly on [0, tau_max]")
    tau_rate: float = param(4.0, lo=0.0, lo_open=True, unit="1/s", doc="predictor: speed of the delay estimate")
    tau_memory: float = param(1.0, lo=0.0, lo_open=True, unit="s",
                              doc="predictor: memory of the delay models' residual energy")
    tau_contrast: float = param(0.3, lo=0.0, hi=1.0, lo_open=True, hi_open=True,
                                doc="predictor: residual contrast below which the delay estimate holds")
    observer_pos: float = param(20.0, lo=0.0, lo_open=True, unit="1/s", doc="predictor: velocity-observer gain")
    observer_att: float = param(50.0, lo=0.0, lo_open=True, unit="1/s", doc="predictor: rate-observer gain")
    learn_pos: float = param(20.0, lo=0.0, doc="predictor: learning rate of the position networks")
    learn_att: float = param(50.0, lo=0.0, doc="predictor: learning rate of the attitude networks")
    weight_radius: float = param(15.0, lo=0.0, lo_open=True, doc="predictor: radius of the weight ball (projection)")
    gamma_mass: float = param(0.0, lo=0.0, doc="predictor: adaptation gain of the mass estimate")
    gamma_inertia: float = param(0.0, lo=0.0, doc="predictor: adaptation gain of the inertia estimates")
    yaw_correction: bool = param(True, doc="predictor: hand Eq. 15 forces rotated for the measured yaw")
    exact_inversion: bool = param(True, doc="predictor: Eq. 15 divides by the attitude that makes the force "
                                            "(false: by the measured one, the paper's)")
    frac_gain: float = param(0.0, lo=0.0, doc="predictor: gain h of the fractional term (0: off)")

    _STABLE = {"nominal_coords": True, "gravity_free_compensator": True, "rho_term": False,
               "fractional_attitude": False, "compensator": True, "estimate_bounds": (0.5, 2.0),
               "y1_leak": 20.0, "tilt_limit": 1.0, "fo_start": "caputo"}
    _PREDICTOR = {"nominal_coords": True, "gravity_free_compensator": True, "rho_term": False,
                  "fractional_attitude": False, "compensator": False, "estimate_bounds": (0.5, 2.0),
                  "y1_leak": 0.0, "tilt_limit": 1.3, "fo_start": "caputo"}
    _PAPER = {"nominal_coords": False, "gravity_free_compensator": False, "rho_term": True,
              "fractional_attitude": True, "compensator": True, "estimate_bounds": None,
              "y1_leak": 0.0, "tilt_limit": math.pi / 2, "fo_start": "caputo"}
    _NUMERIC = ("y1_leak", "tilt_limit")
    _SWITCHES = ("nominal_coords", "gravity_free_compensator", "rho_term", "fractional_attitude", "compensator",
                 "estimate_bounds", "y1_leak", "tilt_limit", "gravity_ff", "per_channel", "tau_estimation",
                 "yaw_correction", "exact_inversion")

    def __post_init__(self) -> None:
        o = "rbf_adfobc"
        check_fields(self, o, skip=self._SWITCHES)
        for name in ("tau_estimation", "yaw_correction", "exact_inversion"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{o}.{name} must be true or false, got {getattr(self, name)!r}")
        if self.variant == "predictor" and self.tau_hat > self.tau_max:
            raise ConfigError(f"{o}.tau_hat must not exceed tau_max, got {self.tau_hat!r} > {self.tau_max!r}")
        if self.fo_wb >= self.fo_wh:
            raise ConfigError(f"{o}.fo_wb must be below fo_wh, got {self.fo_wb!r} >= {self.fo_wh!r}")
        defaults = {"stable": self._STABLE, "paper": self._PAPER}.get(self.variant, self._PREDICTOR)
        for name, default in defaults.items():
            v = getattr(self, name)
            if isinstance(v, str) and v in ("auto", "none"):
                # ROS parameters cannot be null: "auto" = the variant's default, "none" = off.
                v = None if v == "auto" else ("none" if name == "estimate_bounds" else v)
                object.__setattr__(self, name, v)
            if v is None or (name == "estimate_bounds" and v == "none"):
                object.__setattr__(self, name, default if v is None else None)
            elif name == "fo_start":
                pass
            elif name in self._NUMERIC:
                check_positive(o, name, v, allow_zero=name == "y1_leak")
                object.__setattr__(self, name, float(v))
            elif name != "estimate_bounds" and not isinstance(v, bool):
                raise ConfigError(f"{o}.{name} must be true, false or null, got {v!r}")
        eb = self.estimate_bounds
        if isinstance(eb, str):
            try:
                eb = tuple(float(v) for v in eb.split(","))
            except ValueError:
                raise ConfigError(f"{o}.estimate_bounds must be 'lo,hi', 'none' or 'auto', got {eb!r}") from None
        if eb is not None:
            if len(tuple(eb)) != 2 or not (0 < float(eb[0]) < float(eb[1])):
                raise ConfigError(f"{o}.estimate_bounds must be [lo, hi] with 0 < lo < hi, got {eb!r}")
            object.__setattr__(self, "estimate_bounds", (float(eb[0]), float(eb[1])))

        pc = self.per_channel
        if isinstance(pc, str):   # as a ROS parameter carries it: JSON or YAML text, "" for none
            from fo_quad_msgs.yamlio import load_yaml

            pc = load_yaml(pc, f"{o}.per_channel") if pc.strip() else None
            object.__setattr__(self, "per_channel", pc)
        if pc is not None:
            if not isinstance(pc, dict) or any(k not in self.CHANNELS for k in pc):
                raise ConfigError(f"{o}.per_channel must map channel names {self.CHANNELS} to overrides, "
                                  f"got {pc!r}")
            for k, v in pc.items():
                if not isinstance(v, dict) or "per_channel" in v or "variant" in v:
                    raise ConfigError(f"{o}.per_channel.{k} must be a mapping of fields (not variant), got {v!r}")
                self.for_channel(k)  # validates

    #: Fields without a ROS type of their own, carried by the nodes as JSON/YAML text.
    TEXT_FIELDS = ("per_channel",)

    @classmethod
    def from_dict(cls, data) -> "RBFADFOBCConfig":
        """Build from a mapping, rejecting unknown keys."""
        return from_mapping(cls, data)

    #: Fields the runs of one batch of loops share, per kind of loop: the batched loops build
    #: one Oustaloup operator, one network size (the predictor), one tilt cap and one
    #: setpoint-rate filter (the paper's structure).  Any other field, beta and every gain
    #: included, may differ from run to run inside one batch, each run bit-identical to it alone.
    BATCH_SHARED = {"predictor": ("rbf_nodes", "fo_n", "fo_wb", "fo_wh"),
                    "backstepping": ("tilt_limit", "setpoint_rate", "setpoint_bandwidth", "fractional_attitude",
                                     "fo_n", "fo_wb", "fo_wh")}

    def batch_key(self) -> tuple:
        """Hashable key: configs with equal keys can run as columns of one batch of loops."""
        kind = "predictor" if self.variant == "predictor" else "backstepping"
        return kind, tuple(getattr(self, f) for f in self.BATCH_SHARED[kind]), freeze(self.per_channel)

    def for_channel(self, name: str) -> "RBFADFOBCConfig":
        """The config of one channel (this one with that channel's overrides)."""
        from dataclasses import replace

        over = (self.per_channel or {}).get(name)
        if not over:
            return self
        try:
            return replace(self, per_channel=None, **over)
        except TypeError as exc:
            raise ConfigError(f"rbf_adfobc.per_channel.{name}: {exc}") from None
