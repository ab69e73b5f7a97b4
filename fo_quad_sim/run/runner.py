"""In-process closed loop: plant + delay line + cascade controllers, in lockstep.

``simulate(scenario)`` runs one scenario and returns a :class:`SimLog` of numpy
arrays.  Per plant step ``k`` (``t_k = k dt``):

1. if ``k`` is a multiple of ``control_dt / dt``, the reference is sampled at
   ``t_k`` and the position then attitude controller compute u1..u4 from the
   state ``x_k`` (otherwise the last command is held);
   The controllers see the state (plus the scenario's measurement noise, if any) and the
   reference exactly as the node graph's messages carry them (:mod:`fo_quad_msgs.codec`);
2. the :class:`~fo_quad_sim.model.plant.Plant` delays the command and advances
   ``x_k -> x_{k+1}`` by RK4 with ``d(t_k)`` held over the step.

``t_k = k * dt_ns / 1e9`` with ``dt_ns`` the step in integer nanoseconds, exactly
as the nodes derive it from message stamps.

Row ``k`` of the log holds ``t_k``, ``x_k``, the reference at ``t_k`` and the
command applied over ``[t_k, t_{k+1})``.  A non-finite state or command, a
position beyond ``divergence_bound`` or an angular rate beyond ``RATE_BOUND`` (1000 rad/s)
ends the run early as unstable with the step
and the cause; that is a result, not an exception.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import numpy as np

from fo_quad_control.contract import get_spec, make_controllers
from fo_quad_control.ops.inversion import InversionConfig
from fo_quad_control.params import NOMINAL
from fo_quad_msgs.codec import observe_reference, observe_state
from fo_quad_sim.model.noise import MeasurementNoise
from fo_quad_sim.model.plant import Plant
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.model.trajectories import make_trajectory
from fo_quad_sim.run.metrics import control_rms, rmse

__all__ = ["SimLog", "simulate", "build_controllers", "control_rows"]


def _variant_of(sc: Scenario) -> Dict[str, Any]:
    """``{"variant": ...}`` for a law that has variants (RBF-ADFOBC's predictor, stable, paper)."""
    from dataclasses import fields as _fields

    from fo_quad_control.contract import get_spec

    cls = get_spec(sc.controller).config_type
    for f in _fields(cls):
        if f.name == "variant":
            return {"variant": sc.gains.get("variant", f.default)}
    return {}


def control_rows(sc: Scenario) -> slice:
    """The rows of a run's plant-step arrays that fall on its control steps (every
    ``control_dt / dt``-th, from t = 0): the one grid every figure of merit is computed on.

    Parameters
    ----------
    sc : Scenario
        The run's scenario (its ``dt`` and ``control_dt``).

    Returns
    -------
    slice
        The rows of ``SimLog.t``, ``x``, ``ref`` and ``u`` on the control grid.
    """
    return slice(None, None, max(1, int(round(sc.control_dt / sc.dt))))


@dataclass
class SimLog:
    """Arrays of one run; ``n`` rows, one per plant step actually taken."""

    scenario: Scenario
    t: np.ndarray          # (n,) s
    x: np.ndarray          # (n, 12) state at t
    ref: np.ndarray        # (n, 4) reference x, y, z [m] and yaw [rad]
    u: np.ndarray          # (n, 4) commanded u1..u4 (before the delay line)
    setpoint: np.ndarray   # (n, 3) attitude setpoint phi_d, theta_d, psi_d [rad]
    stable: bool = True
    cause: str = ""
    fail_step: Optional[int] = None
    clip_steps: int = 0
    final_state: np.ndarray = field(default_factory=lambda: np.zeros(12))

    def metrics(self, window=None) -> Dict[str, Any]:
        """RMSE and control RMS over ``window`` (default: the scenario's)."""
        w = tuple(window or self.scenario.window)
        if not self.stable:
            return {"rmse": math.inf, "u_rms": [math.inf] * 4}
        # on the control grid (t = k control_dt), the samples the graph's odometry and bag hold
        k = control_rows(self.scenario)
        return {"rmse": rmse(self.t[k], self.x[k][:, [0, 2, 4]], self.ref[k][:, :3], w),
                "u_rms": control_rms(self.t[k], self.u[k], w)}

    def summary(self) -> Dict[str, Any]:
        """The JSON-ready result: metrics plus the scenario's key values."""
        m = self.metrics()
        sc = self.scenario
        return {
            "controller": sc.controller, "beta": sc.beta, "payload": sc.payload, "tau": sc.tau,
            "duration": sc.duration,
            "simulated": round(len(self.t) * sc.dt, 9),
            "stable": self.stable, "cause": self.cause or None, "fail_step": self.fail_step,
            "rmse": None if not math.isfinite(m["rmse"]) else m["rmse"],
            "u_rms": [None if not math.isfinite(v) else v for v in m["u_rms"]],
            "clip_steps": self.clip_steps, "steps": int(len(self.t)),
            **_variant_of(sc),
        }


def build_controllers(sc: Scenario):
    """The position and attitude loops of the scenario, on the nominal model.

    Parameters
    ----------
    sc : Scenario
        The run: its ``controller`` (or the two loops' own laws), ``beta`` and ``gains``.

    Returns
    -------
    tuple
        ``(position, attitude)``: a :class:`~fo_quad_control.contract.PositionController` and
        an :class:`~fo_quad_control.contract.AttitudeController`, both reset.
    """
    inv = InversionConfig(max_tilt=sc.max_tilt, u1_max=sc.u1_max, yaw_source=sc.yaw_source, u1_min=sc.u1_min)
    overrides = get_spec(sc.controller).overrides(sc.gains, sc.beta)
    return make_controllers(sc.controller, params=NOMINAL, dt=sc.control_dt, inversion=inv,
                            overrides=overrides)


def simulate(sc: Scenario) -> SimLog:
    """Run one scenario in-process and return its log (see the module docstring).

    Parameters
    ----------
    sc : Scenario
        The run: law, gains, payload, delay, duration and the rest of its fields.

    Returns
    -------
    SimLog
        Time, state, reference, commanded inputs and attitude setpoint of every plant step,
        how the run ended (``stable``, ``cause``, ``fail_step``), and ``summary()``: RMSE and
        control RMS on the metrics window.
    """
    plant = Plant(sc)
    traj = make_trajectory(sc.trajectory, **sc.trajectory_params)
    pos, att = build_controllers(sc)
    pos.reset()
    att.reset()
    n = int(round(sc.duration / sc.dt))
    every = int(round(sc.control_dt / sc.dt))
    t_log = np.empty(n)
    x_log = np.empty((n, 12))
    r_log = np.empty((n, 4))
    u_log = np.empty((n, 4))
    s_log = np.empty((n, 3))
    u = [0.0, 0.0, 0.0, 0.0]
    sp = (0.0, 0.0, 0.0)
    ref = None
    stable, cause, fail = True, "", None
    clips = 0
    isfinite = math.isfinite
    m = n
    obs, ref_yaw = None, None
    noise = MeasurementNoise(sc) if sc.noise_sigma() is not None else None
    for k in range(n):
        t = plant.t
        x = plant.x
        if k % every == 0:
            ref = traj(t)
            try:
                obs = observe_state(x if noise is None else noise.observe(x), obs)
                seen = observe_reference(ref, ref_yaw)
                ref_yaw = seen.yaw
                cmd = pos.step(t, obs, seen)
                sp = cmd.setpoint
                tq = att.step(t, obs, sp)
            except (OverflowError, ZeroDivisionError, ValueError) as exc:
                # A law whose internal states ran away: a result, not a crash.
                stable, cause, fail, m = False, f"controller fault at t={t:.6g} s: {exc!r}", k, k
                break
            u = [cmd.u1, tq[0], tq[1], tq[2]]
            clips += cmd.clipped
            if not all(isfinite(v) for v in u):
                stable, cause, fail, m = False, f"non-finite command {u} at t={t:.6g} s", k, k
                break
        t_log[k] = t
        x_log[k] = x
        r_log[k] = (ref.pos[0], ref.pos[1], ref.pos[2], ref.yaw)
        u_log[k] = u
        s_log[k] = sp
        if not plant.step(u):
            stable, cause, fail, m = False, plant.failure, k + 1, k + 1
            break
    return SimLog(sc, t_log[:m], x_log[:m], r_log[:m], u_log[:m], s_log[:m], stable, cause, fail,
                  clips, np.array(plant.x))
