"""The batched runner against the per-run runner: same numbers, bit for bit."""

import math

import numpy as np
import pytest

from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.run.batch import BatchError, simulate_batch, simulate_many
from fo_quad_sim.run.runner import simulate


def test_compiled_plant_observation_inversion_equal_the_scalar_code():
    from fo_quad_control.ops.inversion import InversionConfig, invert, invert_batch
    from fo_quad_control.params import NOMINAL as P
    from fo_quad_msgs.codec import observe_state
    from fo_quad_sim.model.dynamics import rk4_many, rk4_step
    from fo_quad_sim.run.observation import observe_state_batch

    rng = np.random.default_rng(7)
    n = 500
    x = rng.normal(0, 2, (12, n))
    u = rng.normal(0, 5, (4, n))
    d = rng.normal(0, 3, (6, n))
    # every run its own plant: each Table 1 parameter the dynamics use, within +-30 %
    par = {k: getattr(P, k) * rng.uniform(0.7, 1.3, n) for k in ("m", "g", "Ix", "Iy", "Iz")}
    out = np.empty_like(x)
    rk4_many(x, u, d, par["m"], par["g"], par["Ix"], par["Iy"], par["Iz"], 1e-3, out)
    for r in range(n):
        pr = P.with_mismatch(**{k: float(v[r]) for k, v in par.items()})
        ref = rk4_step(x[:, r].tolist(), u[:, r].tolist(), d[:, r].tolist(), pr, 1e-3)
        assert out[:, r].tolist() == ref
    prev = x + rng.normal(0, 0.1, x.shape)
    obs = observe_state_batch(x, prev)
    for r in range(n):
        assert obs[:, r].tolist() == observe_state(x[:, r].tolist(), prev[:, r].tolist())
    # Inversion, with the corner cases: non-finite, tiny thrust, clipped arguments.
    ux, uy, uz = rng.normal(0, 8, n), rng.normal(0, 8, n), rng.normal(15, 10, n)
    uz[:5] = [np.nan, np.inf, 0.0, 1e-12, -3.0]
    ux[5:8] = [1e3, -1e3, np.nan]
    phi, th, psi = rng.normal(0, 0.5, n), rng.normal(0, 0.5, n), rng.normal(0, 3, n)
    for cfg in (InversionConfig(), InversionConfig(max_tilt=0.6, u1_min=0.0, u1_max=30.0)):
        u1, pd, td, clip = invert_batch(ux, uy, uz, phi, th, psi, cfg)
        for r in range(n):
            ref = invert(ux[r], uy[r], uz[r], phi[r], th[r], psi[r], cfg)
            got = (u1[r], pd[r], td[r], bool(clip[r]))
            assert np.array_equal(np.array(got[:3]), np.array(ref[:3]), equal_nan=True) and got[3] == ref.clipped


def test_compiled_disturbances_equal_each_runs_own_sum():
    from fo_quad_sim.model.disturbances import DisturbanceSet, DisturbanceTable, make_disturbance

    rng = np.random.default_rng(5)
    sets = []
    for _ in range(40):
        items = []
        for _k in range(int(rng.integers(0, 5))):
            kind = ["constant", "step", "sine", "gust"][int(rng.integers(0, 4))]
            ch = int(rng.integers(1, 7))
            d = {"constant": {"value": rng.normal()},
                 "step": {"value": rng.normal(), "t0": rng.uniform(0, 2), "t1": rng.uniform(2, 4)},
                 "sine": {"amplitude": rng.normal(), "freq": rng.uniform(0, 3), "phase": rng.normal(),
                          "offset": rng.normal()},
                 "gust": {"rms": rng.uniform(0, 2), "seed": int(rng.integers(0, 99)), "n": int(rng.integers(1, 12))},
                 }[kind]
            items.append(make_disturbance({"kind": kind, "channel": ch, **{k: float(v) if k not in ("seed", "n")
                                                                            else v for k, v in d.items()}}))
        sets.append(DisturbanceSet(items))
    table = DisturbanceTable(sets)
    assert table.varies
    out = np.empty((6, len(sets)))
    for t in np.concatenate(([0.0, 2.0, 4.0], rng.uniform(0, 5, 200))):
        table(t, out)
        for r, ds in enumerate(sets):
            assert out[:, r].tolist() == ds(float(t)), (r, t)


def test_numba_is_loaded_only_by_processes_that_compile():
    import subprocess
    import sys

    code = ("import sys, fo_quad_sim.model.plant, fo_quad_sim.run.observation;"
            "import fo_quad_control.laws.lqr, fo_quad_control.laws.fopid;"
            "from fo_quad_sim.run.runner import simulate; from fo_quad_sim.model.scenario import Scenario;"
            "simulate(Scenario(controller='lqr', duration=0.05)); a = 'numba' in sys.modules;"
            "simulate(Scenario(controller='rbf_adfobc', duration=0.05)); print(a, 'numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "True"]


def test_compiled_rbf_kernel_equals_interpreted():
    from fo_quad_control.laws.rbf_adfobc import kernel as rk

    rng = np.random.default_rng(11)
    m = 60
    c = np.abs(rng.normal(1.0, 0.5, (len(rk.C_ROWS), m)))
    for i, name in enumerate(rk.C_ROWS):
        if name in ("compensator", "nominal_coords", "rho_term", "bounded"):
            c[i] = rng.integers(0, 2, m)
    c[rk.C_ROWS.index("nodes")] = 5
    c[rk.C_ROWS.index("substeps")] = 10
    c[rk.C_ROWS.index("hstep")] = 1e-4
    c[rk.C_ROWS.index("hi2")] += 2.0
    centers, w2 = np.tile(np.linspace(-2, 2, 5)[:, None], (1, m)), np.full((5, m), 4.0)
    st0, held = rng.normal(0, 1, (7, m)), rng.normal(0, 1, (4, m))
    a_st, b_st = st0.copy(), st0.copy()
    a_out, b_out = np.empty((5, m)), np.empty((5, m))
    rk.step_kernel(c, centers, w2, a_st, held, a_out)
    rk.step_python(c, centers, w2, b_st, held, b_out)
    assert rk.compiled()
    assert np.array_equal(a_st, b_st) and np.array_equal(a_out, b_out)


CELLS = [  # controller, beta, payload, tau, initial yaw, gains
    ("lqr", 0.5, 2.0, 0.05, 0.0, {}),
    ("lqr", 0.5, 4.0, 0.10, 0.0, {}),
    ("fopid", 0.5, 2.0, 0.05, math.pi, {}),
    ("fopid", 0.5, 0.0, 0.0, math.pi, {}),
    ("rbf_adfobc", 0.5, 2.0, 0.05, 0.0, {}),
    ("rbf_adfobc", -0.5, 0.0, 0.10, 0.0, {}),
    ("rbf_adfobc", 0.0, 4.0, 0.0, 0.0, {}),
    ("rbf_adfobc", 0.9, 6.0, 0.0, 0.0, {}),
    ("rbf_adfobc", 0.5, 2.0, 0.05, 0.0, {"variant": "stable"}),
    ("rbf_adfobc", 0.5, 0.0, 0.0, 0.0, {"variant": "paper"}),       # diverges within milliseconds
    ("rbf_adfobc", 0.1, 2.0, 0.0, 0.0, {"variant": "stable", "per_channel": {"z": {"c1": 3.0}}}),
    ("rbf_adfobc", -0.5, 2.0, 0.10, 0.0, {"frac_gain": 0.3}),     # our variant, fractional term on
    ("rbf_adfobc", 0.5, 4.0, 0.05, 0.0, {"tau_estimation": False, "gamma_mass": 1.0, "gamma_inertia": 1.0}),
]


@pytest.fixture(scope="module")
def pair():
    scs = [Scenario(controller=c, beta=b, payload=pl, tau=tau, initial_yaw=y, gains=g, duration=2.0,
                    window=(0.0, 2.0)) for c, b, pl, tau, y, g in CELLS]
    return scs, simulate_batch(scs), [simulate(sc) for sc in scs]


def test_batched_logs_equal_per_run_bit_for_bit(pair):
    _, batched, single = pair
    for b, s in zip(batched, single):
        assert b.stable == s.stable and b.fail_step == s.fail_step and b.cause == s.cause
        assert len(b.t) == len(s.t)
        for name in ("t", "x", "ref", "u", "setpoint"):
            assert np.array_equal(getattr(b, name), getattr(s, name)), (b.scenario.controller, name)
        if np.isfinite(s.final_state).all():
            assert np.array_equal(b.final_state, s.final_state)
        else:   # the scalar plant turns an inf inside math.sin into an all-NaN state
            assert not np.isfinite(b.final_state).all()
        assert b.clip_steps == s.clip_steps


def test_batched_metrics_equal_per_run(pair):
    _, batched, single = pair
    for b, s in zip(batched, single):
        sb, ss = b.summary(), s.summary()
        assert sb == ss
    # The grid is not trivial: stable and unstable runs, different numbers.
    stable = [s.summary()["rmse"] for s in single if s.stable]
    assert len(stable) == len(CELLS) - 1 and len(set(stable)) == len(stable)
    assert not single[9].stable and single[9].fail_step < 100


def test_a_run_alone_equals_the_same_run_in_a_batch(pair):
    scs, batched, _ = pair
    alone = simulate_batch([scs[5]])[0]
    assert np.array_equal(alone.x, batched[5].x) and np.array_equal(alone.u, batched[5].u)


def test_simulate_many_batches_what_it_can_and_runs_the_rest_alone():
    base = dict(controller="lqr", duration=0.5, window=(0.0, 0.5))
    scs = [Scenario(payload=2.0, **base),
           Scenario(payload=2.0, disturbances=({"kind": "gust", "channel": 1, "rms": 0.5, "seed": 3},), **base),
           Scenario(payload=4.0, dt=5e-4, control_dt=1e-3, **base),
           Scenario(payload=4.0, **base)]
    many = simulate_many(scs)
    for m, sc in zip(many, scs):
        assert m.scenario is sc
        assert m.summary() == simulate(sc).summary()


MIXED = [  # controller, gains, plant mismatch, disturbances, initial position, initial yaw, seed
    ("lqr", {}, {"m": 0.53 * 1.3, "Iz": 1.121e-2 * 0.7}, ({"kind": "gust", "channel": 1, "rms": 0.5},),
     (0.3, -0.2, 0.0), 0.0, 4),
    ("lqr", {}, {}, ({"kind": "step", "channel": 3, "value": -1.5, "t0": 0.4, "t1": 1.1},), (0.0, 0.0, 0.0), 0.3, 0),
    ("fopid", {}, {"Ix": 6.228e-3 * 1.2, "Iy": 6.228e-3 * 0.8},
     ({"kind": "sine", "channel": 2, "amplitude": 0.8, "freq": 0.7, "phase": 0.2, "offset": 0.1},),
     (0.0, 0.0, 0.0), math.pi, 0),
    ("fopid", {}, {"g": 9.81}, ({"kind": "constant", "channel": 4, "value": 0.3},
                                {"kind": "gust", "channel": 6, "rms": 0.2, "n": 3}), (0.1, 0.1, 0.1), math.pi, 9),
    ("rbf_adfobc", {}, {"m": 0.53 * 0.8}, ({"kind": "gust", "channel": 3, "rms": 1.0, "seed": 11},),
     (0.0, 0.2, 0.0), 0.0, 0),
    ("rbf_adfobc", {}, {}, (), (0.0, 0.0, 0.0), 0.0, 0),
    ("rbf_adfobc", {"variant": "stable"}, {"Iz": 1.121e-2 * 1.3},
     ({"kind": "sine", "channel": 5, "amplitude": 0.5, "freq": 1.5},), (0.0, 0.0, 0.0), 0.0, 0),
    ("rbf_adfobc", {"variant": "stable"}, {"m": 0.53 * 1.3, "Ix": 6.228e-3 * 0.7, "Iy": 6.228e-3 * 0.7},
     ({"kind": "gust", "channel": 1, "rms": 0.8}, {"kind": "gust", "channel": 2, "rms": 0.8}), (0.2, 0.0, 0.1),
     0.0, 21),
]


def _batch_equals_each_run(scs):
    """The batch of ``scs``, each log checked bit for bit against ``simulate`` of its scenario."""
    batched = simulate_batch(scs)
    for b, sc in zip(batched, scs):
        s = simulate(sc)
        assert b.stable == s.stable and b.cause == s.cause, sc
        for name in ("t", "x", "ref", "u", "setpoint"):
            assert np.array_equal(getattr(b, name), getattr(s, name)), (sc, name)
        assert b.summary() == s.summary()
    return batched


def test_mismatch_disturbances_and_initial_states_batch_bit_for_bit():
    # Every law, every disturbance kind (seeded gusts with and without their own seed),
    # per-run plant parameters and initial states, all in one batch.
    scs = [Scenario(controller=c, gains=g, plant=pl, disturbances=d, initial_position=p0, initial_yaw=y,
                    seed=seed, payload=2.0, tau=0.05, duration=1.5, window=(0.0, 1.5))
           for c, g, pl, d, p0, y, seed in MIXED]
    batched = _batch_equals_each_run(scs)
    # The runs differ from their nominal, undisturbed twins: the mismatch and disturbances act.
    nominal = simulate_batch([sc.with_(plant={}, disturbances=()) for sc in scs])
    for b, n in zip(batched, nominal):
        if b.scenario.plant or b.scenario.disturbances:
            assert not np.array_equal(b.x, n.x)


#: Delays and noise that differ per run: (law, tau, channels, schedule, jitter, noise, seed).
LINKS = [
    ("lqr", 0.05, (1,), (), 0.0, {}, 0),                                        # the paper's
    ("lqr", 0.05, (1,), ((0.5, 0.02), (1.0, 0.08)), 0.0, {}, 0),               # shrinks, then grows
    ("fopid", 0.03, (1,), (), 0.01, {}, 3),                                     # jitter
    ("rbf_adfobc", 0.02, (1, 2, 3, 4), ((0.7, 0.0),), 0.004, {"z": 0.01, "psi": 0.002}, 5),
    ("rbf_adfobc", 0.05, (1,), (), 0.0, {"x": 0.02, "vx": 0.05, "dphi": 0.01}, 6),   # noise only
    ("rbf_adfobc", 0.05, (1,), (), 0.0, {"x": 0.02, "vx": 0.05, "dphi": 0.01}, 7),   # another seed
]


def test_time_varying_delays_jitter_and_noise_batch_bit_for_bit():
    scs = [Scenario(controller=c, tau=tau, delay_channels=ch, tau_schedule=sch, jitter=j, noise=nz, seed=seed,
                    payload=2.0, duration=1.5, window=(0.0, 1.5))
           for c, tau, ch, sch, j, nz, seed in LINKS]
    # and everything at once: mismatch, a gust, a schedule, jitter and noise on one run
    scs.append(Scenario(controller="fopid", initial_yaw=math.pi, plant={"m": 0.6, "Iz": 1.3 * 1.1e-2}, seed=8,
                        disturbances=({"kind": "gust", "channel": 2, "rms": 0.5},), tau=0.04,
                        tau_schedule=((0.8, 0.06),), jitter=0.005, noise={"y": 0.01, "dpsi": 0.02},
                        payload=2.0, duration=1.5, window=(0.0, 1.5)))
    batched = _batch_equals_each_run(scs)
    # Each option acts: against the same run with a constant delay and no noise.
    plain = simulate_batch([sc.with_(tau_schedule=(), jitter=0.0, noise={}) for sc in scs])
    for b, p in zip(batched[1:], plain[1:]):
        assert not np.array_equal(b.x, p.x)
    assert np.array_equal(batched[0].x, plain[0].x)
    assert not np.array_equal(batched[4].x, batched[5].x)     # the seed draws the noise
    assert batched[-1].stable
    # Noise reaches the observation, not the plant: the first rows (before any command the
    # noise changed could act) are the true state; the commands differ from the first step.
    assert np.array_equal(batched[4].x[0], plain[4].x[0]) and batched[4].u[0, 0] != plain[4].u[0, 0]


def test_the_loops_observe_the_state_plus_sigma_times_the_seeded_normals():
    # By hand: the first command comes from observing x0 + sigma * z, z the first 12 normals of
    # default_rng([seed, NOISE_STREAM]); the plant still starts from x0.
    from fo_quad_msgs.codec import observe_reference, observe_state
    from fo_quad_sim.model.scenario import NOISE_STREAM
    from fo_quad_sim.model.trajectories import make_trajectory
    from fo_quad_sim.run.runner import build_controllers

    sc = Scenario(controller="lqr", noise={"x": 0.3, "z": 0.2, "dtheta": 0.1}, seed=9, duration=0.01)
    log = simulate(sc)
    z = np.random.default_rng([9, NOISE_STREAM]).standard_normal(12)
    x0 = sc.initial_state()
    sigma = [0.3 if i == 0 else 0.2 if i == 4 else 0.1 if i == 9 else 0.0 for i in range(12)]
    seen = [x0[i] + sigma[i] * z[i] for i in range(12)]
    pos, att = build_controllers(sc)
    pos.reset()
    att.reset()
    obs = observe_state(seen)
    cmd = pos.step(0.0, obs, observe_reference(make_trajectory(sc.trajectory)(0.0)))
    assert log.u[0, 0] == cmd.u1 and list(log.setpoint[0]) == list(cmd.setpoint)
    assert list(log.u[0, 1:]) == list(att.step(0.0, obs, cmd.setpoint))
    assert list(log.x[0]) == x0
    assert log.u[0, 0] != simulate(sc.with_(noise={})).u[0, 0]


def test_fopid_runs_with_their_own_gains_and_orders_share_one_group_bit_for_bit():
    from fo_quad_sim.run.batch import _law_key

    gains = [{}, {"kp": 6.0, "ki": 1.0}, {"lam": 1.0}, {"lam": 1.4, "mu": 1.0}, {"kd": 4.0, "mu": 0.7},
             {"kp": 2.0, "lam": 0.3, "mu": 1.5}]
    scs = [Scenario(controller="fopid", gains=g, payload=2.0, tau=0.05, initial_yaw=math.pi, duration=1.5,
                    window=(0.0, 1.5)) for g in gains]
    assert len({_law_key(sc) for sc in scs}) == 1        # one group: one law step for all of them
    for b, sc in zip(simulate_batch(scs), scs):
        s = simulate(sc)
        for name in ("x", "u", "setpoint"):
            assert np.array_equal(getattr(b, name), getattr(s, name)), (sc.gains, name)
    # a shared setting still splits the group
    assert _law_key(scs[0]) != _law_key(scs[0].with_(gains={"n": 4}))


def test_lqr_runs_with_their_own_weights_share_one_group_bit_for_bit():
    from fo_quad_sim.run.batch import _law_key

    gains = [{}, {"r": 1.0}, {"q": (500.0, 50.0, 10.0)}, {"q": (3000.0, 5.0, 300.0), "r": 10.0}]
    scs = [Scenario(controller="lqr", gains=g, payload=4.0, tau=0.05, duration=1.5, window=(0.0, 1.5),
                    plant={"Ix": 6.228e-3 * (1 + 0.1 * i)}) for i, g in enumerate(gains)]
    assert len({_law_key(sc) for sc in scs}) == 1
    for b, sc in zip(simulate_batch(scs), scs):
        s = simulate(sc)
        for name in ("x", "u", "setpoint"):
            assert np.array_equal(getattr(b, name), getattr(s, name)), (sc.gains, name)
    assert _law_key(scs[0]) != _law_key(scs[0].with_(gains={"gravity_ff": False}))


def test_rbf_adfobc_runs_with_their_own_gains_share_one_group_bit_for_bit():
    from fo_quad_sim.run.batch import _law_key

    # our variant: the four gains a tune searches, the delay model, the fractional term, the tilt cap
    ours = [{}, {"k_pos": 2.0, "k_att": 40.0}, {"filter_pos": 90.0, "filter_att": 25.0},
            {"tau_hat": 0.12, "tau_max": 0.3, "tau_candidates": 11}, {"tau_hat_torque": 0.02, "frac_gain": 0.5},
            {"tilt_limit": 0.8, "exact_inversion": False, "gamma_mass": 0.5, "beta": 0.3}]
    # the paper's structure, ours: its gains, network size and delay estimate
    stable = [{"c1": 3.0, "gamma1": 2.0}, {"rbf_nodes": 3, "tau_hat": 0.1}, {"beta": 0.7, "lam": 1.0}, {}]
    groups = [[Scenario(controller="rbf_adfobc", gains=g, payload=2.0, tau=0.05, duration=1.5, window=(0.0, 1.5),
                        plant={"Iy": 6.228e-3 * (1 + 0.1 * i)}) for i, g in enumerate(gs)]
              for gs in (ours, [dict(g, variant="stable") for g in stable])]
    for scs in groups:
        assert len({_law_key(sc) for sc in scs}) == 1    # one group: one law step for all of them
        rmse = set()
        for b, sc in zip(simulate_batch(scs), scs):
            s = simulate(sc)
            for name in ("x", "u", "setpoint"):
                assert np.array_equal(getattr(b, name), getattr(s, name)), (sc.gains, name)
            rmse.add(b.summary()["rmse"])
        assert len(rmse) == len(scs)                     # each run flew its own gains
    # what the batched loops build once still splits the group, and so does the kind of loop
    ours0, stable0 = groups[0][0], groups[1][0]
    assert _law_key(ours0) != _law_key(ours0.with_(gains={"rbf_nodes": 7}))
    assert _law_key(ours0) != _law_key(ours0.with_(gains={"fo_n": 3}))
    assert _law_key(stable0) != _law_key(stable0.with_(gains={"variant": "stable", "tilt_limit": 0.9}))
    assert _law_key(stable0) != _law_key(stable0.with_(gains={"variant": "paper"}))
    assert _law_key(ours0) != _law_key(stable0)


def test_batch_refuses_runs_that_cannot_share_a_time_grid():
    scs = [Scenario(controller="lqr", duration=0.1), Scenario(controller="lqr", duration=0.2)]
    with pytest.raises(BatchError, match="duration"):
        simulate_batch(scs)
