"""Monte Carlo: seeded samples, the same vehicle for every law, worst cases that replay exactly."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.model.scenario import load_scenario
from fo_quad_sim.run.runner import simulate
from fo_quad_sim.study.montecarlo import (FACTORS, MonteCarloConfig, run_montecarlo, sample_factors, scenarios,
                                          summarize)
from fo_quad_sim.study.montecarlo_report import write_report

FO_QUAD = Path(sys.prefix) / "bin" / "fo-quad"
SMALL = dict(samples=5, duration=1.5, laws=("lqr", "fopid"), payload=(0.0, 6.0), tau=(0.0, 0.15), gust=1.0,
             jitter=(0.0, 0.02), noise={"x": 0.02, "z": 0.02, "dphi": 0.05})
NOISY = dict(jitter=(0.0, 0.02), noise={"x": 0.01, "dpsi": 0.1})


def test_samples_follow_the_seed_and_their_ranges_and_not_the_laws():
    a = sample_factors(MonteCarloConfig(samples=400, seed=3, **NOISY))
    assert a == sample_factors(MonteCarloConfig(samples=400, seed=3, laws=("fopid",), **NOISY))
    assert a != sample_factors(MonteCarloConfig(samples=400, seed=4, **NOISY))
    # the first samples of a larger study are the same samples
    assert sample_factors(MonteCarloConfig(samples=10, seed=3, **NOISY)) == a[:10]
    # jitter and noise come from their own generator: the other factors do not move
    plain = sample_factors(MonteCarloConfig(samples=400, seed=3, jitter=(0.0, 0.0)))
    assert [{k: f[k] for k in FACTORS[:9]} for f in a] == [{k: f[k] for k in FACTORS[:9]} for f in plain]
    assert all(f["jitter"] == 0.0 and f["noise_scale"] == 0.0 for f in plain)
    m = np.array([[f[k] for k in FACTORS] for f in a])
    lo = np.array([0.7, 0.7, 0.7, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    hi = np.array([1.3, 1.3, 1.3, 1.3, 6.0, 0.15, 0.5, 0.5, 0.5, 0.02, 1.0])
    assert (m >= lo).all() and (m <= hi).all()
    # they fill their ranges (400 uniform draws: each within 5 % of both ends)
    assert ((m.min(axis=0) - lo) < 0.05 * (hi - lo)).all() and ((hi - m.max(axis=0)) < 0.05 * (hi - lo)).all()
    for key in ("tau", "jitter"):     # a whole number of steps
        assert all(abs(f[key] / 1e-3 - round(f[key] / 1e-3)) < 1e-9 for f in a)
    assert len({f["tau"] for f in a}) > 100 and len({f["jitter"] for f in a}) == 21


def test_each_sample_carries_its_jitter_and_noise_with_a_seed_of_its_own():
    cfg = MonteCarloConfig(samples=6, laws=("lqr", "fopid"), **NOISY)
    fs = sample_factors(cfg)
    runs = scenarios(cfg)
    for _law, i, sc in runs:
        assert sc.jitter == fs[i]["jitter"]
        assert sc.noise == {"x": 0.01 * fs[i]["noise_scale"], "dpsi": 0.1 * fs[i]["noise_scale"]}
    seeds = {(law, i): sc.seed for law, i, sc in runs}
    assert len({seeds["lqr", i] for i in range(6)}) == 6                  # each sample its own stream
    assert all(seeds["lqr", i] == seeds["fopid", i] for i in range(6))     # every law the same draws


def test_every_law_flies_the_same_vehicle():
    cfg = MonteCarloConfig(**SMALL)
    runs = scenarios(cfg)
    by = {}
    for _law, i, sc in runs:
        by.setdefault(i, []).append(sc)
    for scs in by.values():
        assert len({(sc.payload, sc.tau, tuple(sorted(sc.plant.items())), json.dumps(sc.disturbances))
                    for sc in scs}) == 1
        assert [sc.controller for sc in scs] == ["lqr", "fopid"]
        assert scs[1].initial_yaw == pytest.approx(np.pi)   # FOPID's Table 19 convention
    assert scs[0].plant["m"] != 0.53 and len(scs[0].disturbances) == 3


def test_results_are_the_per_run_simulations_and_reproducible(tmp_path):
    cfg = MonteCarloConfig(**SMALL)
    summary, rows, by_name = run_montecarlo(cfg, jobs=2)
    again = run_montecarlo(cfg, jobs=1)
    assert again[1] == rows and again[0] == summary
    for r in rows:
        s = simulate(by_name[r["run"]]).summary()
        assert (r["stable"], r["rmse"], r["u_rms"], r["fail_step"]) == (s["stable"], s["rmse"], s["u_rms"],
                                                                        s["fail_step"])
    law = summary["laws"]["lqr"]
    ok = [r["rmse"] for r in rows if r["law"] == "lqr" and r["stable"]]
    assert law["stable"] == len(ok) and law["success_rate"] == len(ok) / 5
    assert law["rmse"]["q50"] == float(np.median(ok)) and law["rmse"]["max"] == max(ok)
    # the wide ranges make some runs fail: the study is not a trivial one
    assert 0 < sum(r["stable"] for r in rows) < len(rows)


def test_worst_cases_replay_exactly_with_sim_config(tmp_path):
    cfg = MonteCarloConfig(**SMALL, worst=2)
    summary, rows, by_name = run_montecarlo(cfg, jobs=1)
    obj = write_report(cfg, summary, rows, by_name, tmp_path)
    assert sorted(p.name for p in (tmp_path / "worst").iterdir()) == ["fopid_1.yaml", "fopid_2.yaml",
                                                                      "lqr_1.yaml", "lqr_2.yaml"]
    for law in ("lqr", "fopid"):
        runs = [r for r in rows if r["law"] == law]
        picked = [next(r for r in runs if r["run"] == p["run"]) for p in obj["worst"][law]]
        left = [r for r in runs if r not in picked]
        # unstable first (earliest failure first), then the largest RMSE
        assert [r["stable"] for r in picked] == sorted(r["stable"] for r in picked)
        bad = [r["fail_step"] for r in picked if not r["stable"]]
        assert bad == sorted(bad)
        good = [r["rmse"] for r in picked if r["stable"]]
        assert good == sorted(good, reverse=True)
        if good:
            assert all(r["stable"] for r in left) and all(r["rmse"] <= min(good) for r in left)
        picked = obj["worst"][law]
        for p in picked:
            row = next(r for r in rows if r["run"] == p["run"])
            out = subprocess.run([str(FO_QUAD), "sim", "--config", p["file"], "--json"], capture_output=True,
                                 text=True, timeout=120)
            got = json.loads(out.stdout)
            assert (got["stable"], got["rmse"], got["u_rms"]) == (row["stable"], row["rmse"], row["u_rms"])
            assert load_scenario(p["file"]) == by_name[p["run"]]
    assert (tmp_path / "cdf_rmse.png").stat().st_size > 10_000 and (tmp_path / "scatter.png").stat().st_size > 10_000
    csv = (tmp_path / "runs.csv").read_text().splitlines()
    assert len(csv) == 11 and csv[0].startswith("run,law,sample,m_scale")
    assert json.loads((tmp_path / "results.json").read_text())["runs"] == json.loads(json.dumps(rows))


def test_quantiles_and_success_rate_of_a_hand_made_set():
    cfg = MonteCarloConfig(samples=4, laws=("lqr",))
    rows = [{"law": "lqr", "stable": s, "rmse": e, "u_rms": [e, 2 * e, 0.0, 1.0] if s else [None] * 4}
            for s, e in ((True, 1.0), (True, 2.0), (False, None), (True, 4.0))]
    law = summarize(cfg, rows)["laws"]["lqr"]
    assert law["success_rate"] == 0.75 and law["stable"] == 3
    assert law["rmse"]["q50"] == 2.0 and law["rmse"]["mean"] == pytest.approx(7 / 3) and law["rmse"]["max"] == 4.0
    assert law["rmse"]["q25"] == 1.5 and law["u_rms"][1]["q50"] == 4.0


@pytest.mark.parametrize("bad, needle", [
    ({"samples": 0}, "samples must be a whole number"),
    ({"laws": ("lqr", "pid")}, "laws must be distinct names"),
    ({"mass": 1.2}, "mass must be a fraction"),
    ({"tau": (0.2, 0.1)}, "tau must be a range"),
    ({"payload": "heavy"}, "payload must be a range"),
    ({"jitter": (0.0, -0.01)}, "jitter must be a range"),
    ({"noise": {"height": 0.1}}, "unknown channel 'height'"),
    ({"noise": {"z": -0.1}}, "noise.z must be a standard deviation"),
    ({"duration": -1.0}, "duration"),
])
def test_bad_settings_are_refused_by_name(bad, needle):
    with pytest.raises(ConfigError, match=needle):
        MonteCarloConfig(**bad)


def test_config_file_keys_are_checked_and_the_shipped_one_loads(tmp_path):
    import yaml

    shipped = yaml.safe_load((Path(__file__).parent.parent / "config" / "montecarlo.yaml").read_text())
    cfg = MonteCarloConfig.from_mapping(shipped, samples=7)
    assert cfg.samples == 7 and cfg.laws == ("lqr", "fopid", "rbf_adfobc") and cfg.tau == (0.0, 0.15)
    # docs/tuning's study: each variant's file found from the config's own folder
    tuning = Path(__file__).parent.parent / "docs" / "tuning"
    mc = MonteCarloConfig.from_mapping(yaml.safe_load((tuning / "montecarlo_tuned.yaml").read_text()),
                                       base_dir=str(tuning))
    assert mc.laws == ("lqr", "fopid", "rbf_adfobc", "lqr_tuned", "lqr_effort", "fopid_tuned", "fopid_effort",
                       "rbf_adfobc_tuned", "rbf_adfobc_effort", "rbf_adfobc_robust", "rbf_adfobc_robust32",
                       "rbf_adfobc_longdelay", "rbf_adfobc_minimax")
    for label, name in (("lqr_tuned", "lqr_tuned.yaml"), ("fopid_effort", "fopid_tuned_effort.yaml"),
                        ("rbf_adfobc_tuned", "rbf_adfobc_tuned.yaml"),
                        ("rbf_adfobc_robust", "rbf_adfobc_tuned_robust.yaml"),
                        ("rbf_adfobc_robust32", "rbf_adfobc_tuned_robust32.yaml"),
                        ("rbf_adfobc_longdelay", "rbf_adfobc_tuned_longdelay.yaml"),
                        ("rbf_adfobc_minimax", "rbf_adfobc_tuned_minimax.yaml")):
        sc = load_scenario(tuning / name)
        assert mc.variants[label]["controller"] == sc.controller
        assert mc.variants[label]["gains"] == {k: tuple(v) if isinstance(v, list) else v for k, v in sc.gains.items()}
    with pytest.raises(ConfigError, match=r"unknown montecarlo key\(s\) \['sample'\]"):
        MonteCarloConfig.from_mapping({"sample": 3})


def test_a_variant_flies_its_gains_on_the_same_samples_and_replays_from_its_worst_file(tmp_path):
    # LQR with the weights of a tune file, and FOPID with gains given inline, beside the defaults
    gains_file = tmp_path / "lqr_tuned.yaml"
    node = "  ros__parameters:\n    controller: lqr\n    lqr.q: [5000.0, 2.0, 5.0]\n    lqr.r: 12.0\n"
    gains_file.write_text(f"position_controller:\n{node}attitude_controller:\n{node}")
    cfg = MonteCarloConfig.from_mapping(
        {"montecarlo": dict(SMALL, samples=3, laws=["lqr"], worst=1,
                            variants={"lqr_tuned": {"file": gains_file.name},
                                      "soft_fopid": {"law": "fopid", "gains": {"kp": 2.0, "lam": 0.9}}})},
        base_dir=str(tmp_path))
    assert cfg.laws == ("lqr", "lqr_tuned", "soft_fopid")       # variants are flown after the laws listed
    runs = {(law, i): sc for law, i, sc in scenarios(cfg)}
    for i in range(3):
        plain, tuned, soft = runs["lqr", i], runs["lqr_tuned", i], runs["soft_fopid", i]
        assert tuned.gains == {"q": (5000.0, 2.0, 5.0), "r": 12.0} and plain.gains == {}
        assert soft.controller == "fopid" and soft.gains == {"kp": 2.0, "lam": 0.9}
        assert soft.initial_yaw == pytest.approx(np.pi) and tuned.initial_yaw == 0.0   # as the law it is built on
        # the same vehicle, delay and gusts as the law it is compared with
        assert (tuned.plant, tuned.tau, tuned.disturbances, tuned.seed) == (plain.plant, plain.tau,
                                                                            plain.disturbances, plain.seed)
    summary, rows, by_name = run_montecarlo(cfg, jobs=1)
    for r in rows:    # each run is the simulation of its scenario, the variant's gains in force
        got = simulate(by_name[r["run"]]).summary()
        assert (r["stable"], r["rmse"], r["u_rms"]) == (got["stable"], got["rmse"], got["u_rms"])
    assert [r["rmse"] for r in rows if r["law"] == "lqr"] != [r["rmse"] for r in rows if r["law"] == "lqr_tuned"]
    obj = write_report(cfg, summary, rows, by_name, tmp_path / "out")
    assert set(obj["laws"]) == {"lqr", "lqr_tuned", "soft_fopid"}
    worst = obj["worst"]["lqr_tuned"][0]
    assert Path(worst["file"]).name == "lqr_tuned_1.yaml"
    assert {k: tuple(v) if isinstance(v, list) else v for k, v in load_scenario(worst["file"]).gains.items()} == {
        "q": (5000.0, 2.0, 5.0), "r": 12.0}
    row = next(r for r in rows if r["run"] == worst["run"])
    out = subprocess.run([str(FO_QUAD), "sim", "--config", worst["file"], "--json"], capture_output=True, text=True,
                         timeout=120)
    got = json.loads(out.stdout)
    assert (got["stable"], got["rmse"], got["u_rms"]) == (row["stable"], row["rmse"], row["u_rms"])
    report = (tmp_path / "out" / "report.md").read_text()
    assert "- lqr_tuned: lqr with q = [5000, 2, 5], r = 12" in report and "| soft_fopid |" in report
    # results.json's config builds the same study again
    again = json.loads((tmp_path / "out" / "results.json").read_text())["config"]
    assert MonteCarloConfig.from_mapping(again).variants == cfg.variants


@pytest.mark.parametrize("variants, needle", [
    ({"lqr": {"law": "lqr", "gains": {"r": 5.0}}}, "would hide the law of that name"),
    ({"Tuned LQR": {"law": "lqr"}}, "lower-case letters"),
    ({"lqr_x": {"law": "pid"}}, "law must be one of"),
    ({"lqr_x": {"law": "lqr", "gains": {"kp": 2.0}}}, "variant lqr_x: .*unknown LQRConfig key"),
    ({"lqr_x": {"law": "lqr", "file": "a.yaml"}}, "got keys"),
    ({"lqr_x": {"file": "no_such_file.yaml"}}, "does not exist"),
])
def test_bad_variants_are_refused_by_name(variants, needle):
    with pytest.raises(ConfigError, match=needle):
        MonteCarloConfig(variants=variants)


def test_tuned_flag_flies_a_tune_file_and_refuses_a_bad_item(tmp_path):
    tuned = Path(__file__).parent.parent / "docs" / "tuning" / "lqr_tuned.yaml"
    out = subprocess.run([str(FO_QUAD), "montecarlo", "--samples", "2", "--duration", "0.5", "--laws", "lqr",
                          "--tuned", f"lqr_tuned={tuned}", "--out", str(tmp_path / "mc"), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert list(got["laws"]) == ["lqr", "lqr_tuned"] and got["laws"]["lqr_tuned"]["runs"] == 2
    assert got["config"]["variants"]["lqr_tuned"]["gains"]["r"] == load_scenario(str(tuned)).gains["r"]
    for item, needle in (("lqr_tuned", "--tuned takes LABEL=FILE"), ("lqr=" + str(tuned), "would hide the law")):
        bad = subprocess.run([str(FO_QUAD), "montecarlo", "--samples", "1", "--tuned", item, "--out",
                              str(tmp_path / "bad")], capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2 and needle in bad.stderr and "Traceback" not in bad.stderr, bad.stderr
        assert not (tmp_path / "bad").exists()


def test_extra_is_checked_with_every_law_flown():
    # LQR weights in extra suit a study of LQR alone, and are refused, naming the law, beside FOPID
    cfg = MonteCarloConfig(**dict(SMALL, laws=("lqr",), extra={"gains": {"r": 5.0}}))
    assert cfg.laws == ("lqr",) and scenarios(cfg)[0][2].gains == {"r": 5.0}
    with pytest.raises(ConfigError, match=r"extra with law fopid \(fopid\): .*unknown FOPIDConfig key"):
        MonteCarloConfig(laws=("lqr", "fopid"), extra={"gains": {"r": 5.0}})


@pytest.mark.slow
def test_dask_gives_the_local_results():
    from distributed import Client, LocalCluster

    cfg = MonteCarloConfig(**SMALL)
    local = run_montecarlo(cfg, jobs=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        remote = run_montecarlo(cfg, executor="dask", scheduler=client)
    assert remote[1] == local[1] and remote[0] == local[0]


def test_an_interrupted_study_leaves_no_worker_running(tmp_path):
    # SIGINT to the command alone (not to its process group, as a supervisor or a script may send
    # it): the pool's workers, mid-batch for minutes, are ended with it.
    import os
    import signal
    import time

    proc = subprocess.Popen([str(FO_QUAD), "montecarlo", "--samples", "60", "--laws", "lqr,fopid", "--jobs", "2",
                             "--out", str(tmp_path / "mc")], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)

    def session():
        out = subprocess.run(["pgrep", "-s", str(proc.pid)], capture_output=True, text=True).stdout.split()
        return [int(p) for p in out if int(p) != proc.pid]

    t_end = time.monotonic() + 120
    while time.monotonic() < t_end and len(session()) < 4:   # fork server, manager, two workers
        time.sleep(0.2)
    assert len(session()) >= 4, session()
    time.sleep(2.0)                                            # the workers are inside their batches
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    t_end = time.monotonic() + 15
    while session() and time.monotonic() < t_end:
        time.sleep(0.2)
    assert session() == []


def test_a_lost_run_is_saved_by_the_fixes_that_make_it_fly_and_by_no_other(tmp_path):
    from fo_quad_sim.study.losses import FIXES, explain_losses, losses_lines
    from fo_quad_sim.study.montecarlo import scenario_of

    cfg = MonteCarloConfig(samples=2, seed=0, laws=("lqr",), duration=5.0)
    nominal = {"m_scale": 1.0, "Ix_scale": 1.0, "Iy_scale": 1.0, "Iz_scale": 1.0, "payload": 2.0, "tau": 0.14,
               "gust_x": 0.0, "gust_y": 0.0, "gust_z": 0.0, "jitter": 0.0, "noise_scale": 0.0}
    lost = dict(nominal, run="lqr/0", law="lqr", sample=0, stable=False)
    kept = dict(nominal, run="lqr/1", law="lqr", sample=1, stable=True, tau=0.05)
    got = explain_losses(cfg, [lost, kept], jobs=1)
    # the truth: each fix flown alone with the runner that flies one scenario
    want = [name for name, fix in FIXES
            if simulate(scenario_of(cfg, "lqr", 0, fix({k: lost[k] for k in FACTORS}))).stable]
    assert not simulate(scenario_of(cfg, "lqr", 0, {k: lost[k] for k in FACTORS})).stable
    assert "delay capped at 0.10 s" in want and "no gusts" not in want
    assert got["lqr"]["runs"] == {"lqr/0": want} and got["lqr"]["lost"] == 1
    assert got["lqr"]["saved_by"] == {name: int(name in want) for name, _ in FIXES}
    row = next(ln for ln in losses_lines(got) if ln.startswith("| lqr |"))
    assert row == "| lqr | 1 | " + " | ".join(str(int(n in want)) for n, _ in FIXES) + " |"
