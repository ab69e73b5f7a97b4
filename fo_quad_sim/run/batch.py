"""Batched closed loop: many scenarios stepped together, one numpy array per signal.

:func:`simulate_batch` runs scenarios that share the time grid, trajectory and
inversion limits (they may differ in controller, gains, beta, payload, delay (constant,
scheduled or jittered), measurement noise, initial position and yaw, plant parameters
(mismatch) and disturbances) with the state of all runs in one ``(12, runs)`` array.
Every step is the per-run loop of :mod:`fo_quad_sim.run.runner`, written on arrays:

* the plant is :func:`~fo_quad_sim.model.dynamics.derivatives`, compiled, on each column with
  that run's own parameters and its d1..d6 (the same disturbance objects the plant sums);
* the delay line is one ring buffer for every run and channel, read at each run's lag (its
  :func:`~fo_quad_sim.model.plant.plant_lags` table when the delay varies);
* measurement noise is :class:`~fo_quad_sim.model.noise.NoiseBlocks`, each run's own stream;
* the observation and the Eq. 15 inversion are the array forms in
  :mod:`fo_quad_sim.run.observation` and :mod:`fo_quad_control.ops.inversion`;
* each controller group (runs of one law whose shared settings agree; every run keeps its
  own gains: FOPID's and LQR's :data:`PER_RUN_GAINS`, any RBF-ADFOBC field outside the
  config's ``BATCH_SHARED``) steps its own laws on its columns: LQR and FOPID are the
  per-run classes fed arrays, RBF-ADFOBC the batched loops of
  :mod:`fo_quad_control.laws.rbf_adfobc` over the same arithmetic.

Every operation repeats the scalar one on each element, so each run's log, and so its
metrics, is bit-identical to :func:`~fo_quad_sim.run.runner.simulate` of that scenario
(``test_batch`` checks it).  :func:`simulate_many` groups any list of scenarios into
batches (runs alone only what differs in a shared field, such as the time step).
"""

from __future__ import annotations

import sys
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np

from fo_quad_control.config import freeze
from fo_quad_control.contract import BUILTIN, get_spec
from fo_quad_control.laws.fopid import PER_RUN as FOPID_PER_RUN
from fo_quad_control.laws.lqr import PER_RUN as LQR_PER_RUN
from fo_quad_control.laws.rbf_adfobc import BatchError, RBFAttitudeBatch, RBFPositionBatch
from fo_quad_control.laws.rbf_adfobc.predictor import PredictorAttitudeBatch, PredictorPositionBatch
from fo_quad_control.ops.inversion import InversionConfig, invert_batch
from fo_quad_control.params import NOMINAL
from fo_quad_msgs.codec import observe_reference
from fo_quad_sim.model.delay import delay_steps
from fo_quad_sim.model.disturbances import DisturbanceTable
from fo_quad_sim.model.dynamics import rk4_many
from fo_quad_sim.model.noise import NoiseBlocks
from fo_quad_sim.model.plant import RATE_BOUND, disturbance_set, plant_lags, plant_params
from fo_quad_sim.model.plant import dt_ns as to_ns
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.model.trajectories import make_trajectory
from fo_quad_sim.run.observation import observe_state_batch
from fo_quad_sim.run.runner import SimLog, simulate

__all__ = ["simulate_batch", "simulate_many", "batch_key", "BatchError"]

#: Fields every run of one batch must share.
SHARED = ("dt", "control_dt", "duration", "trajectory", "trajectory_params", "yaw_source", "max_tilt",
          "u1_min", "u1_max", "window", "divergence_bound")


def batch_key(sc: Scenario):
    """Hashable key of the runs ``sc`` can share a batch with."""
    return tuple(freeze(getattr(sc, f)) for f in SHARED)


#: The laws with a batched form (fo_quad's own); a plugin's law is flown one run at a time.
BATCHED = BUILTIN
#: The unbatched laws this process has said so of (once each).
_SAID_UNBATCHED: set = set()

#: Gains that may differ between the runs of one group, per law (the law takes one value per run).
PER_RUN_GAINS = {"fopid": FOPID_PER_RUN, "lqr": LQR_PER_RUN}


def _law_key(sc: Scenario):
    spec = get_spec(sc.controller)
    if sc.controller == "rbf_adfobc":   # every run its own config: only the loops' shared fields split
        return sc.controller, spec.config_type.from_dict(spec.overrides(sc.gains, sc.beta)).batch_key()
    gains = dict(sc.gains)
    if spec.takes_beta():
        gains.pop("beta", None)   # beta may differ inside a batch
    for k in PER_RUN_GAINS.get(sc.controller, ()):
        gains.pop(k, None)
    return sc.controller, freeze(gains)


def _build_group(scs: Sequence[Scenario], inv: InversionConfig):
    """Position and attitude loops for the runs of one group (one law, one :func:`_law_key`)."""
    sc0 = scs[0]
    spec = get_spec(sc0.controller)
    runs = len(scs)
    if sc0.controller == "rbf_adfobc":
        cfgs = [spec.config_type.from_dict(spec.overrides(sc.gains, sc.beta)) for sc in scs]
        if cfgs[0].variant == "predictor":
            return (PredictorPositionBatch(cfgs, NOMINAL, sc0.control_dt, inv),
                    PredictorAttitudeBatch(cfgs, NOMINAL, sc0.control_dt))
        return RBFPositionBatch(cfgs, NOMINAL, sc0.control_dt), RBFAttitudeBatch(cfgs, NOMINAL, sc0.control_dt)
    cfg = spec.config_type.from_dict(dict(sc0.gains))
    if sc0.controller in PER_RUN_GAINS:
        cfgs = [spec.config_type.from_dict(dict(sc.gains)) for sc in scs]
        return (spec.position(cfg, NOMINAL, sc0.control_dt, inv, batch=runs, cfgs=cfgs),
                spec.attitude(cfg, NOMINAL, sc0.control_dt, batch=runs, cfgs=cfgs))
    return (spec.position(cfg, NOMINAL, sc0.control_dt, inv, batch=runs),
            spec.attitude(cfg, NOMINAL, sc0.control_dt, batch=runs))


def simulate_batch(scenarios: Sequence[Scenario], *,
                   progress: Optional[Callable[[int, int], None]] = None) -> List[SimLog]:
    """Run scenarios that share :data:`SHARED` together, stepped as one batch.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Runs of one law with a batched path that agree on every field of :data:`SHARED`
        (:func:`batch_key` tells which can share a batch); each keeps its own payload,
        delay, gains, start and plant.
    progress : callable, optional
        ``progress(done, total)`` with the run-steps done so far.

    Returns
    -------
    list of SimLog
        One log per scenario, in order, the numbers :func:`~fo_quad_sim.run.runner.simulate`
        gives for each alone.

    Raises
    ------
    BatchError
        When the scenarios cannot share a batch (they differ in a shared field, or the law
        has no batched path).
    """
    scs = list(scenarios)
    if not scs:
        return []
    keys = {batch_key(sc) for sc in scs}
    if len(keys) != 1:
        raise BatchError("these scenarios cannot share a batch (they differ in " +
                         ", ".join(f for f in SHARED if len({freeze(getattr(s, f)) for s in scs}) > 1) + ")")
    sc0 = scs[0]
    R = len(scs)
    inv = InversionConfig(max_tilt=sc0.max_tilt, u1_max=sc0.u1_max, yaw_source=sc0.yaw_source, u1_min=sc0.u1_min)
    groups: Dict[tuple, List[int]] = {}
    for i, sc in enumerate(scs):
        groups.setdefault(_law_key(sc), []).append(i)
    laws = []
    for idx in groups.values():
        pos, att = _build_group([scs[i] for i in idx], inv)
        pos.reset()
        att.reset()
        laws.append((np.array(idx), len(idx) == R, pos, att))

    traj = make_trajectory(sc0.trajectory, **sc0.trajectory_params)
    dt, step_ns = sc0.dt, to_ns(sc0.dt)
    n = int(round(sc0.duration / dt))
    every = int(round(sc0.control_dt / dt))
    bound = sc0.divergence_bound
    # Delay line: slot k % L holds the command of step k; channel i of run r reads k - N[i, r].
    N = np.array([[delay_steps(sc.tau if (i + 1) in sc.delay_channels else 0.0, dt) for sc in scs]
                  for i in range(4)])
    # A time-varying delay: per step and run, the lag of the delayed channels (plant_lags).
    tables = [plant_lags(sc) for sc in scs]
    lag_table = None
    if any(tb is not None for tb in tables):
        lag_table = np.empty((n, R), dtype=np.int64)
        for r, tb in enumerate(tables):
            lag_table[:, r] = tb[:n] if tb is not None else N[scs[r].delay_channels[0] - 1, r]
        delayed = np.array([[(i + 1) in sc.delay_channels for sc in scs] for i in range(4)])
        L = max(int(N.max()), int(lag_table.max())) + 1
    else:
        L = int(N.max()) + 1
    # Each run's vehicle (mismatch) and disturbances, as its Plant would have them.
    pars = [plant_params(sc) for sc in scs]
    P = {k: np.array([getattr(q, k) for q in pars], dtype=float) for k in ("m", "g", "Ix", "Iy", "Iz")}
    buf = np.zeros((L, 4, R))
    buf[:, 0, :] = np.array([q.m * q.g for q in pars])[None, :]   # the delay line's initial history
    ci, ri = np.arange(4)[:, None], np.arange(R)[None, :]
    dist = DisturbanceTable([disturbance_set(sc) for sc in scs])
    D = dist.const.copy()

    x = np.array([sc.initial_state() for sc in scs], dtype=float).T.copy()
    x_next = np.empty_like(x)
    t_log = np.empty(n)
    x_log = np.empty((n, 12, R))
    r_log = np.empty((n, 4))
    u_log = np.empty((n, 4, R))
    s_log = np.empty((n, 3, R))
    U = np.zeros((4, R))
    V = np.zeros((3, R))
    SP = np.zeros((3, R))
    PH, TH = np.zeros(R), np.zeros(R)
    alive = np.ones(R, dtype=bool)
    m = np.full(R, n)
    fail = [None] * R
    cause = [""] * R
    clips = np.zeros(R, dtype=int)
    final: List[Optional[np.ndarray]] = [None] * R
    obs, ref_yaw, ref = None, None, None
    noise = NoiseBlocks(scs)
    report = max(1, n // 100)
    with np.errstate(all="ignore"):
        for k in range(n):
            t = (k * step_ns) / 1e9
            if k % every == 0:
                ref = traj(t)
                obs = observe_state_batch(noise.observe(x) if noise else x, obs)
                seen = observe_reference(ref, ref_yaw)
                ref_yaw = seen.yaw
                # Position loops of every group, one Eq. 15 inversion for all runs, attitude loops.
                subs = []
                for idx, whole, pos, _att in laws:
                    xs = obs if whole else [o[idx] for o in obs]
                    cols = slice(None) if whole else idx
                    V[0, cols], V[1, cols], V[2, cols] = pos.virtual(t, xs, seen)
                    subs.append(xs)
                psi = seen.yaw if inv.yaw_source == "desired" else obs[10]
                PH[:], TH[:] = obs[6], obs[8]
                for (idx, whole, pos, _att), xs in zip(laws, subs):
                    if hasattr(pos, "inversion_attitude"):   # a law that names the angles Eq. 15 divides by
                        cols = slice(None) if whole else idx
                        PH[cols], TH[cols] = pos.inversion_attitude(xs)
                u1, phd, thd, clipped = invert_batch(V[0], V[1], V[2], PH, TH, psi, inv)
                for (idx, whole, _pos, att), xs in zip(laws, subs):
                    cols = slice(None) if whole else idx
                    tq = att.step(t, xs, (phd, thd, seen.yaw) if whole else (phd[idx], thd[idx], seen.yaw))
                    U[1, cols], U[2, cols], U[3, cols] = tq[0], tq[1], tq[2]
                U[0] = u1
                for idx, whole, pos, _att in laws:
                    if hasattr(pos, "commit"):   # laws that keep their own command history
                        pos.commit(u1 if whole else u1[idx])
                SP[0], SP[1], SP[2] = phd, thd, seen.yaw
                clips += clipped & alive
                bad = alive & ~np.isfinite(U).all(axis=0)
                for r in np.flatnonzero(bad):
                    alive[r], m[r], fail[r] = False, k, k
                    final[r] = x[:, r].copy()
                    cause[r] = f"non-finite command {U[:, r].tolist()} at t={t:.6g} s"
            t_log[k] = t
            x_log[k] = x
            r_log[k] = (ref.pos[0], ref.pos[1], ref.pos[2], ref.yaw)
            u_log[k] = U
            s_log[k] = SP
            slot = k % L
            buf[slot] = U
            if lag_table is not None:
                N = np.where(delayed, lag_table[k][None, :], 0)
            applied = buf[(k - N) % L, ci, ri]
            if dist.varies:
                dist(t, D)
            rk4_many(x, applied, D, P["m"], P["g"], P["Ix"], P["Iy"], P["Iz"], dt, x_next)
            x, x_next = x_next, x
            finite = np.isfinite(x).all(axis=0)
            out = (np.abs(x[0]) > bound) | (np.abs(x[2]) > bound) | (np.abs(x[4]) > bound)
            spin = (np.abs(x[7]) > RATE_BOUND) | (np.abs(x[9]) > RATE_BOUND) | (np.abs(x[11]) > RATE_BOUND)
            for r in np.flatnonzero(alive & (~finite | out | spin)):
                t1 = ((k + 1) * step_ns) / 1e9
                alive[r], m[r], fail[r] = False, k + 1, k + 1
                final[r] = x[:, r].copy()
                cause[r] = (f"non-finite state at t={t1:.6g} s" if not finite[r]
                            else f"position beyond {bound} m at t={t1:.6g} s" if out[r]
                            else f"angular rate beyond {RATE_BOUND:g} rad/s at t={t1:.6g} s")
            if not alive.any():
                break
            if progress is not None and (k + 1) % report == 0:
                progress(k + 1, n)
    if progress is not None:
        progress(n, n)
    logs = []
    for r, sc in enumerate(scs):
        mr = int(m[r])
        end = x[:, r].copy() if final[r] is None else final[r]
        logs.append(SimLog(sc, t_log[:mr].copy(), x_log[:mr, :, r].copy(), r_log[:mr].copy(),
                           u_log[:mr, :, r].copy(), s_log[:mr, :, r].copy(), bool(alive[r]), cause[r], fail[r],
                           int(clips[r]), end))
    return logs


def simulate_many(scenarios: Sequence[Scenario], *, max_batch: Optional[int] = None,
                  progress: Optional[Callable[[int, int], None]] = None) -> List[SimLog]:
    """Logs of ``scenarios`` (in order), batching every group that can share a batch; a law
    without a batched form (a plugin's) is flown one run at a time, said once per law on stderr.

    Parameters
    ----------
    scenarios : sequence of Scenario
        Any runs: they are grouped by :func:`batch_key`.
    max_batch : int, optional
        Most runs one batch steps at once (default: all of a group).
    progress : callable, optional
        ``progress(done, total)`` with the run-steps done so far, over every group.

    Returns
    -------
    list of SimLog
        One log per scenario, in the order given.
    """
    scs = list(scenarios)
    out: List[Optional[SimLog]] = [None] * len(scs)
    groups: Dict[object, List[int]] = {}
    for i, sc in enumerate(scs):
        if sc.controller not in BATCHED:
            # a law of a plugin: the batched loops are ours alone; its runs go one at a time
            if sc.controller not in _SAID_UNBATCHED:
                _SAID_UNBATCHED.add(sc.controller)
                print(f"fo_quad: law {sc.controller!r} has no batched form: its runs are flown one at a time",
                      file=sys.stderr)
            out[i] = simulate(sc)
            continue
        key = batch_key(sc)
        groups.setdefault(key, []).append(i)
    for idx in groups.values():
        size = max_batch or len(idx)
        for j in range(0, len(idx), size):
            part = idx[j:j + size]
            if len(part) == 1:   # one run: the scalar loop is faster, same numbers
                logs = [simulate(scs[part[0]])]
            else:
                logs = simulate_batch([scs[i] for i in part], progress=progress)
            for i, log in zip(part, logs):
                out[i] = log
    return out  # type: ignore[return-value]

