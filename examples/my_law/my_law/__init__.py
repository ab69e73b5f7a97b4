"""``my_law``: an example law plugin for fo_quad, a PD cascade.

Position loop: the acceleration the reference asks for, plus a PD on the position error and
gravity, is the force u = m a; fo_quad's Eq. 15 inversion turns it into the thrust u1 and
the roll and pitch setpoints (the yaw setpoint is the reference's).  Attitude loop: a PD on
each Euler angle, scaled by the nominal inertia.

Installed (``pip install examples/my_law``), it is a law everywhere: ``fo-quad sim
--controller my_law``, ``ros2 run fo_quad position_controller --ros-args -p
controller:=my_law``, ``fo-quad montecarlo --laws my_law,lqr``, ``fo-quad tune``, ``fo-quad
margin``.  See docs/writing_a_law.md in fo_quad.
"""

from dataclasses import dataclass
from math import atan2, cos, pi, sin

from fo_quad_control.config import from_mapping
from fo_quad_control.contract import AttitudeSetpoint, ControllerSpec, PositionCommand
from fo_quad_control.ops.inversion import invert
from fo_quad_msgs.params import check_fields, param


@dataclass(frozen=True)
class MyLawConfig:
    """The law's gains: each field a ROS parameter ``my_law.<field>`` with this unit and range."""

    kp_pos: float = param(4.0, lo=0.0, lo_open=True, unit="1/s^2", doc="position stiffness")
    kd_pos: float = param(3.0, lo=0.0, unit="1/s", doc="position damping")
    kp_att: float = param(400.0, lo=0.0, lo_open=True, unit="1/s^2", doc="attitude stiffness")
    kd_att: float = param(40.0, lo=0.0, unit="1/s", doc="attitude damping")

    def __post_init__(self):
        check_fields(self, "my_law")        # every field against its range: a bad value is refused

    @classmethod
    def from_dict(cls, data):
        """Build from a mapping, refusing unknown keys by name."""
        return from_mapping(cls, data)


class MyPosition:
    """Outer loop: ``step(t, x, ref) -> PositionCommand``."""

    def __init__(self, cfg, params, dt, inversion):
        self.cfg, self.p, self.dt, self.inv = cfg, params, dt, inversion
        self.reset()

    def reset(self):
        """No state but the last errors (for internals)."""
        self.err = (0.0, 0.0, 0.0)

    def step(self, t, x, ref):
        """Thrust and attitude setpoint for the sample at ``t`` (x: the 12-state, paper order)."""
        c, m, g = self.cfg, self.p.m, self.p.g
        pos, vel = (x[0], x[2], x[4]), (x[1], x[3], x[5])
        self.err = tuple(r - q for r, q in zip(ref.pos, pos))
        a = [ref.acc[i] + c.kp_pos * self.err[i] + c.kd_pos * (ref.vel[i] - vel[i]) for i in range(3)]
        u = invert(m * a[0], m * a[1], m * (a[2] + g), x[6], x[8], ref.yaw, self.inv)
        return PositionCommand(u.u1, AttitudeSetpoint(u.phi_d, u.theta_d, ref.yaw), u.clipped)

    def internals(self):
        """The last position errors [m]."""
        return {"my_law.ex": self.err[0], "my_law.ey": self.err[1], "my_law.ez": self.err[2]}


class MyAttitude:
    """Inner loop: ``step(t, x, setpoint) -> (u2, u3, u4)`` [N m]."""

    def __init__(self, cfg, params, dt):
        self.cfg, self.p, self.dt = cfg, params, dt
        self.reset()

    def reset(self):
        """No state but the last errors (for internals)."""
        self.err = (0.0, 0.0, 0.0)

    def step(self, t, x, sp):
        """Torques for the sample at ``t``: a PD on roll, pitch and yaw (the yaw error wrapped)."""
        c = self.cfg
        dpsi = sp.psi - x[10]
        self.err = (sp.phi - x[6], sp.theta - x[8], atan2(sin(dpsi), cos(dpsi)))
        rates = (x[7], x[9], x[11])
        inertia = (self.p.Ix, self.p.Iy, self.p.Iz)
        return tuple(i * (c.kp_att * e - c.kd_att * r) for i, e, r in zip(inertia, self.err, rates))

    def internals(self):
        """The last attitude errors [rad] (setpoint minus state)."""
        return {"my_law.e_phi": self.err[0], "my_law.e_theta": self.err[1], "my_law.e_psi": self.err[2]}


SPEC = ControllerSpec(
    name="my_law", config_type=MyLawConfig, position=MyPosition, attitude=MyAttitude,
    description=f"example plugin: position PD with gravity, attitude PD (yaw wrapped to +-{pi:.4g})",
    diagnostics=(("my_law.ex", "my_law.ey", "my_law.ez"), ("my_law.e_phi", "my_law.e_theta", "my_law.e_psi")))
