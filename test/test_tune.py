"""Gain tuning: the optimizers on planted minima, resumable, never an unstable result, and a
gains file that sim --config and the controller nodes load."""

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from fo_quad_msgs.errors import ConfigError
from fo_quad_sim.model.scenario import load_scenario
from fo_quad_sim.run.runner import simulate
from fo_quad_sim.study.tune import Param, TuneConfig, _strict, de, evaluate, pso, tune

FO_QUAD = Path(sys.prefix) / "bin" / "fo-quad"
LIB = Path(sys.prefix) / "lib" / "fo_quad"
PLANTED = np.array([0.3, 0.7, 0.55])


def _bowl(U):
    return np.sum((np.asarray(U) - PLANTED) ** 2, axis=1) + 1.0


@pytest.mark.parametrize("opt", [pso, de])
def test_optimizers_find_a_planted_minimum(opt):
    calls = []

    def f(U):
        calls.append(len(U))
        return _bowl(U)

    st = opt(f, 3, population=16, generations=40, seed=1)
    assert np.max(np.abs(np.asarray(st["g_x"]) - PLANTED)) < 0.02
    assert st["g_cost"] == pytest.approx(1.0, abs=1e-3)
    assert set(calls) == {16}          # a whole generation per call: one batch each


def test_pso_resumes_exactly_from_a_checkpoint():
    saved = {}

    def keep(st):
        if st["generation"] == 3:
            saved.update(json.loads(json.dumps(_strict(st))))   # as a checkpoint file holds it

    full = pso(_bowl, 3, population=8, generations=6, seed=4, on_generation=keep)
    resumed = pso(_bowl, 3, population=8, generations=6, seed=4, state=saved)
    assert np.array_equal(full["g_x"], resumed["g_x"]) and full["g_cost"] == resumed["g_cost"]
    assert np.array_equal(full["x"], resumed["x"])


def _fake_run(stable_if):
    """A stand-in for the batched runner: RMSE falls with the gain r, and a run is stable only
    where ``stable_if(r)``."""
    def run(scs):
        out = []
        for sc in scs:
            r = sc.gains["r"]
            ok = stable_if(r)
            out.append({"stable": ok, "rmse": 1.0 / r if ok else None, "u_rms": [1.0, 1.0, 1.0, 1.0] if ok else
                        [None] * 4, "steps": 1000 if ok else 10, "duration": 1.0})
        return out
    return run


def _cfg(**kw):
    base = dict(law="lqr", params=(Param("r", 0.5, 20.0, "log"),), scenarios=({"duration": 1.0},), population=8,
                generations=4)
    base.update(kw)
    return TuneConfig(**base)


def test_tune_returns_the_best_stable_candidate_even_when_unstable_ones_cost_less():
    # A tiny penalty makes the unstable candidates (r > 5) the cheapest; the result is still the
    # best stable one, close to r = 5.
    cfg = _cfg(unstable_penalty=1e-6, generations=15, population=12)
    res = tune(cfg, run=_fake_run(lambda r: r <= 5.0))
    assert res["stable"] and res["gains"]["r"] <= 5.0
    assert res["gains"]["r"] > 4.0 and res["cost"] == pytest.approx(1.0 / res["gains"]["r"])
    assert res["history"] == sorted(res["history"], reverse=True)      # the best so far never gets worse
    with pytest.raises(ConfigError, match="no candidate flew every scenario stably"):
        tune(_cfg(), run=_fake_run(lambda r: False))


def test_unstable_cost_grows_the_earlier_a_run_fails():
    cfg = _cfg()

    def run(scs):
        return [{"stable": False, "rmse": None, "u_rms": [None] * 4, "steps": s, "duration": 1.0}
                for s in (900, 100)]
    ev = evaluate(cfg, np.array([[0.2], [0.8]]), run=run)
    assert 100.0 < ev.cost[0] < ev.cost[1] < 200.0 and not ev.stable.any()


def test_a_minimax_tune_costs_each_candidate_its_worst_scenario(tmp_path):
    # scenario k of candidate r: RMSE (1 + payload) / r, control RMS 2 on every channel; the
    # payload-4 scenario is lost for r > 10 after a quarter of its steps
    def run(scs):
        out = []
        for sc in scs:
            r = sc.gains["r"]
            ok = not (sc.payload == 4.0 and r > 10.0)
            out.append({"stable": ok, "rmse": (1.0 + sc.payload) / r if ok else None,
                        "u_rms": [2.0] * 4 if ok else [None] * 4, "steps": 1000 if ok else 250, "duration": 1.0})
        return out

    cells = tuple({"payload": p, "duration": 1.0} for p in (0.0, 2.0, 4.0))
    mean, worst = (_cfg(scenarios=cells, u_weight=0.1, aggregate=a) for a in ("mean", "max"))
    U = np.array([[0.2], [0.5], [0.95]])
    r = [mean.gains_of(u)["r"] for u in U]
    assert r[1] < 10.0 < r[2]
    ev_mean, ev_max = evaluate(mean, U, run=run), evaluate(worst, U, run=run)
    for i in (0, 1):
        assert ev_mean.cost[i] == pytest.approx(3.0 / r[i] + 0.2) and ev_max.cost[i] == pytest.approx(5.0 / r[i] + 0.2)
    lost = 100.0 * (2.0 - 0.25)
    assert ev_max.cost[2] == pytest.approx(lost)
    assert ev_mean.cost[2] == pytest.approx((1.0 / r[2] + 3.0 / r[2] + 0.4 + lost) / 3)
    assert list(ev_max.stable) == [True, True, False]
    # the minimax tune: the best stable candidate is just below r = 10, its cost its worst scenario's
    res = tune(_cfg(scenarios=cells, aggregate="max", generations=12, population=10), run=run)
    assert 9.0 < res["gains"]["r"] <= 10.0 and res["cost"] == pytest.approx(5.0 / res["gains"]["r"])
    # a checkpoint of a mean tune is not resumed by a max tune
    ck = tmp_path / "ck.json"
    tune(_cfg(scenarios=cells, generations=1, population=5), checkpoint=str(ck), run=run)
    with pytest.raises(ConfigError, match="another tune configuration"):
        tune(_cfg(scenarios=cells, aggregate="max", generations=2, population=5), checkpoint=str(ck), run=run)


def test_parameters_map_the_unit_cube_on_their_scale_and_vector_entries():
    p = Param("q[1]", 1.0, 1000.0, "log")
    assert p.value(0.0) == pytest.approx(1.0) and p.value(0.5) == pytest.approx(31.6227766) \
        and p.value(1.0) == pytest.approx(1000.0)
    assert p.unit(p.value(0.37)) == pytest.approx(0.37)
    cfg = TuneConfig(law="lqr", params=(p, Param("r", 1.0, 5.0)))
    g = cfg.gains_of([0.5, 0.25])
    assert g["q"][0] == 1000.0 and g["q"][2] == 100.0 and g["q"][1] == pytest.approx(31.6227766)  # Table 18 kept
    assert g["r"] == 2.0


@pytest.mark.parametrize("bad, needle", [
    (dict(law="pid"), "tune law"),
    (dict(params=(Param("kz", 0.1, 1.0),)), "lqr has no gain 'kz'"),
    (dict(optimizer="ga"), "optimizer must be de or pso"),
    (dict(population=2), "population must be a whole number in 5..10000"),
    (dict(scenarios=({"payload": "heavy"},)), "tune scenario 1"),
    (dict(aggregate="median"), "aggregate must be mean or max, got 'median'"),
    (dict(aggregate=["max"]), "aggregate must be mean or max"),
])
def test_bad_tune_settings_are_refused_by_name(bad, needle):
    with pytest.raises(ConfigError, match=needle):
        _cfg(**bad)
    with pytest.raises(ConfigError, match="scale must be linear or log"):
        Param("r", 1.0, 2.0, "exp")
    with pytest.raises(ConfigError, match="low < high"):
        Param("r", 0.0, 2.0, "log")


def test_tune_samples_are_the_monte_carlo_study_vehicles_of_that_seed_and_ranges():
    from fo_quad_control.params import NOMINAL
    from fo_quad_sim.study.montecarlo import MonteCarloConfig, sample_factors

    cfg = _cfg(scenarios=({"payload": 2.0, "tau": 0.05},), samples={"count": 3, "seed": 1, "tau": [0.10, 0.15]},
               duration=2.0)
    listed, *drawn = cfg.scenario_list()
    assert listed.payload == 2.0 and listed.tau == 0.05 and len(drawn) == 3
    # the first three vehicles of a 10-sample study of the same seed and ranges
    ref = sample_factors(MonteCarloConfig(samples=10, seed=1, tau=(0.10, 0.15)))[:3]
    for sc, f in zip(drawn, ref, strict=True):
        assert sc.controller == "lqr" and sc.duration == 2.0
        assert 0.10 <= sc.tau <= 0.15 and sc.tau == pytest.approx(f["tau"]) and sc.payload == f["payload"]
        assert sc.plant["m"] == pytest.approx(NOMINAL.m * f["m_scale"])
        assert sc.plant["Iz"] == pytest.approx(NOMINAL.Iz * f["Iz_scale"])
        assert len(sc.disturbances) == 3 and sc.jitter == f["jitter"]
    assert len({sc.plant["m"] for sc in drawn}) == 3
    # another seed draws other vehicles; samples alone need no scenarios
    alone = TuneConfig.from_mapping({"law": "lqr", "params": {"r": [0.5, 20.0, "log"]},
                                     "samples": {"count": 2, "seed": 2}})
    assert [sc.plant["m"] for sc in alone.scenario_list()] != [sc.plant["m"] for sc in drawn[:2]]
    # every candidate flies every sample: two candidates x four scenarios, each RMSE that of a
    # single run of that vehicle with the candidate's gains, the cost their mean
    U = np.array([[0.6], [0.7]])
    ev = evaluate(cfg, U)
    assert ev.stable.all() and [len(r) for r in ev.rmse] == [4, 4]
    for u, rmse in zip(U, ev.rmse):
        assert rmse == [simulate(sc.with_(gains=cfg.gains_of(u))).summary()["rmse"] for sc in (listed, *drawn)]
    assert ev.cost == pytest.approx([np.mean(r) for r in ev.rmse])


def test_a_checkpoint_of_other_samples_is_refused(tmp_path):
    ck = tmp_path / "ck.json"
    run = _fake_run(lambda r: True)
    tune(_cfg(samples={"count": 1, "seed": 1}, generations=1, population=5), checkpoint=str(ck), run=run)
    assert json.loads(ck.read_text())["state"]["generation"] == 1
    with pytest.raises(ConfigError, match="another tune configuration"):
        tune(_cfg(samples={"count": 1, "seed": 2}, generations=2, population=5), checkpoint=str(ck), run=run)


@pytest.mark.parametrize("samples, needle", [
    ({"seed": 1}, "samples count must be a whole number"),
    ({"count": 0}, "samples count must be a whole number"),
    ({"count": 2, "mas": 0.1}, r"unknown tune samples key\(s\) \['mas'\]"),
    ({"count": 2, "tau": [0.2, 0.1]}, "tune samples: montecarlo tau must be a range"),
    ({"count": 2, "inertia": 1.5}, "tune samples: montecarlo inertia must be a fraction"),
    ([2], "tune samples must be a mapping"),
])
def test_bad_tune_samples_are_refused_by_name(samples, needle):
    with pytest.raises(ConfigError, match=needle):
        _cfg(samples=samples)


def test_every_registered_law_is_one_a_study_flies_under_its_own_name():
    # (a plugin's law too: test_plugins flies one in montecarlo and tune)
    from fo_quad_control.contract import available
    from fo_quad_sim.study.montecarlo import MC_LAWS, mc_laws

    laws = mc_laws()
    assert set(laws) == set(MC_LAWS) | set(available())
    assert all(laws[n] == (n, {}) for n in available())
    assert laws["rbf_adfobc_paper"] == ("rbf_adfobc", {"variant": "paper"})


def test_shipped_tune_files_load():
    root = Path(__file__).parent.parent / "config"
    for name, law, n in (("tune_fopid.yaml", "fopid", 5), ("tune_lqr.yaml", "lqr", 4),
                         ("tune_rbf_adfobc.yaml", "rbf_adfobc", 4)):
        cfg = TuneConfig.from_mapping(yaml.safe_load((root / name).read_text()))
        assert cfg.law == law and len(cfg.params) == n and len(cfg.scenario_list()) == 4
        assert cfg.optimizer == "de" and cfg.generations == 20 and cfg.population == 32
    robust = TuneConfig.from_mapping(yaml.safe_load(
        (root.parent / "docs" / "tuning" / "tune_rbf_adfobc_robust.yaml").read_text()))
    assert robust.law == "rbf_adfobc" and len(robust.scenario_list()) == 16
    assert robust.sample_study().seed == 1 and robust.scenarios == ()   # the study's seed 0 checks it
    twice = TuneConfig.from_mapping(yaml.safe_load(
        (root.parent / "docs" / "tuning" / "tune_rbf_adfobc_robust32.yaml").read_text()))
    assert len(twice.scenario_list()) == 32 and twice.sample_study().seed == 1
    assert twice.scenario_list()[:16] == robust.scenario_list()         # the same 16, and 16 more
    assert twice.params == robust.params and twice.generations == robust.generations
    long = TuneConfig.from_mapping(yaml.safe_load(
        (root.parent / "docs" / "tuning" / "tune_rbf_adfobc_longdelay.yaml").read_text()))
    assert len(long.scenario_list()) == 24 and long.params == robust.params
    assert all(0.10 <= sc.tau <= 0.15 + 1e-9 for sc in long.scenario_list())    # long delays only
    assert max(sc.tau for sc in long.scenario_list()) > 0.14
    worst = TuneConfig.from_mapping(yaml.safe_load(
        (root.parent / "docs" / "tuning" / "tune_rbf_adfobc_minimax.yaml").read_text()))
    assert worst.aggregate == "max" and robust.aggregate == "mean"
    assert worst.scenario_list() == robust.scenario_list() and worst.params == robust.params


@pytest.mark.slow
def test_committed_tuned_gains_fly_the_rmse_their_header_records():
    # docs/tuning's gain files, each against the tune config its first line names (the findings quote them)
    root = Path(__file__).parent.parent
    files = sorted(f for f in (root / "docs" / "tuning").glob("*_tuned*.yaml") if f.name != "montecarlo_tuned.yaml")
    assert [f.name for f in files] == ["fopid_tuned.yaml", "fopid_tuned_effort.yaml", "lqr_tuned.yaml",
                                       "lqr_tuned_effort.yaml", "rbf_adfobc_tuned.yaml", "rbf_adfobc_tuned_effort.yaml",
                                       "rbf_adfobc_tuned_longdelay.yaml", "rbf_adfobc_tuned_minimax.yaml",
                                       "rbf_adfobc_tuned_robust.yaml",
                                       "rbf_adfobc_tuned_robust32.yaml"]
    from fo_quad_sim.study.sweep import run_scenarios

    runs, wanted = [], []
    for f in files:
        head = f.read_text().splitlines()[0]
        m = re.match(r"# fo-quad tune --config (\S+): .*RMSE per scenario \[([^]]+)\]", head)
        assert m, head
        cfg = TuneConfig.from_mapping(yaml.safe_load((root / m.group(1)).read_text()))
        sc = load_scenario(f)
        assert sc.controller == cfg.law
        runs += [base.with_(gains=sc.gains) for base in cfg.scenario_list()]
        wanted += [(f.name, float(v)) for v in m.group(2).split(",")]
    # the batched runner, as the tune ran them (its runs equal simulate's bit for bit: test_batch)
    for (name, want), got in zip(wanted, run_scenarios(runs, jobs=2), strict=True):
        assert got["stable"] and got["rmse"] == pytest.approx(want, abs=6e-7), name


def test_cli_tune_writes_a_gains_file_that_sim_replays(tmp_path):
    conf = tmp_path / "t.yaml"
    conf.write_text(yaml.safe_dump({"tune": {
        "law": "lqr", "params": {"r": [0.5, 20.0, "log"]},
        "scenarios": [{"payload": 2.0, "tau": 0.05}, {"payload": 4.0, "tau": 0.0}],
        "optimizer": "de", "generations": 2, "population": 6, "duration": 2.0, "aggregate": "max"}}))
    out = tmp_path / "gains.yaml"
    ck = tmp_path / "ck.json"
    p = subprocess.run([str(FO_QUAD), "tune", "--config", str(conf), "--out", str(out), "--checkpoint", str(ck),
                        "--json"], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    doc = yaml.safe_load(out.read_text())
    assert set(doc) == {"position_controller", "attitude_controller"}
    params = doc["position_controller"]["ros__parameters"]
    assert params["controller"] == "lqr" and params["lqr.r"] == res["gains"]["r"]
    sc = load_scenario(out)
    assert sc.controller == "lqr" and sc.gains["r"] == res["gains"]["r"]
    # the file's gains fly the tuned cost: each scenario's RMSE again
    for i, cell in enumerate(({"payload": 2.0, "tau": 0.05}, {"payload": 4.0, "tau": 0.0})):
        log = simulate(sc.with_(duration=2.0, window=(0.0, 2.0), **cell))
        assert log.summary()["rmse"] == res["rmse"][i]
    assert res["cost"] == max(res["rmse"])                                  # a minimax tune: the worst cell
    assert "; cost " + f"{res['cost']:.6g} (max over 2 scenario(s)); RMSE" in out.read_text().splitlines()[0]
    assert json.loads(ck.read_text())["state"]["generation"] == 2
    # a second call with the finished checkpoint runs nothing more and gives the same gains
    p2 = subprocess.run([str(FO_QUAD), "tune", "--config", str(conf), "--out", str(tmp_path / "g2.yaml"),
                         "--checkpoint", str(ck), "--json"], capture_output=True, text=True, timeout=600)
    assert p2.returncode == 0, p2.stderr
    assert json.loads(p2.stdout)["gains"] == res["gains"]
    # without --json the start line says what a candidate costs (the same finished checkpoint)
    p3 = subprocess.run([str(FO_QUAD), "tune", "--config", str(conf), "--out", str(tmp_path / "g3.yaml"),
                         "--checkpoint", str(ck)], capture_output=True, text=True, timeout=600)
    assert p3.returncode == 0, p3.stderr
    assert p3.stderr.splitlines()[0] == ("fo-quad tune: lqr, 1 gains (r), DE 2 generations x 6 candidates on 2 "
                                         "scenario(s); cost: the worst scenario's")


def test_cli_tune_on_samples_names_them_and_its_file_flies_each_vehicle_again(tmp_path):
    from fo_quad_sim.study.montecarlo import MonteCarloConfig, sample_factors, scenario_of

    conf = tmp_path / "t.yaml"
    conf.write_text(yaml.safe_dump({"tune": {
        "law": "lqr", "params": {"r": [2.0, 8.0, "log"]}, "scenarios": [{"payload": 2.0, "tau": 0.05}],
        "samples": {"count": 2, "seed": 3, "tau": [0.0, 0.05]},
        "optimizer": "de", "generations": 1, "population": 5, "duration": 2.0}}))
    out = tmp_path / "gains.yaml"
    p = subprocess.run([str(FO_QUAD), "tune", "--config", str(conf), "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert "on 3 scenario(s), 2 of them Monte Carlo samples of seed 3" in p.stderr
    m = re.match(r"# .*; cost (\S+) \(mean over 3 scenario\(s\), 2 of them Monte Carlo samples of seed 3\); "
                 r"RMSE per scenario \[([^]]+)\]", out.read_text().splitlines()[0])
    assert m, out.read_text()
    res = {"cost": float(m.group(1)), "rmse": [float(v) for v in m.group(2).split(",")]}
    # the listed cell, then vehicles 0 and 1 of that study, each flown again with the file's gains
    sc = load_scenario(out)
    mc = MonteCarloConfig(samples=2, seed=3, tau=(0.0, 0.05), laws=("lqr",), duration=2.0)
    again = [sc.with_(duration=2.0, window=(0.0, 2.0), payload=2.0, tau=0.05)]
    again += [v.with_(gains=sc.gains) for v in (scenario_of(mc, "lqr", i, f) for i, f in enumerate(sample_factors(mc)))]
    assert [simulate(v).summary()["rmse"] for v in again] == pytest.approx(res["rmse"], abs=6e-7)
    assert res["cost"] == pytest.approx(np.mean(res["rmse"]), abs=1e-5)


@pytest.mark.ros
def test_a_controller_node_loads_the_gains_file(tmp_path, ros_domain):
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter_client import AsyncParameterClient

    from fo_quad_sim.study.tune import gains_file

    f = tmp_path / "gains.yaml"
    f.write_text(gains_file("lqr", {"r": 7.25, "q": [500.0, 10.0, 50.0]}))
    node = subprocess.Popen([str(LIB / "position_controller"), "--ros-args", "--params-file", str(f),
                             "-p", "startup_timeout:=30.0"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env=dict(os.environ))
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    me = ex = None
    try:
        me = rclpy.create_node("gains_reader", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(me)
        cli = AsyncParameterClient(me, "position_controller")
        assert cli.wait_for_services(timeout_sec=30.0)
        fut = cli.get_parameters(["controller", "lqr.r", "lqr.q"])
        end = time.monotonic() + 10
        while not fut.done() and time.monotonic() < end:
            ex.spin_once(timeout_sec=0.1)
        vals = fut.result().values
        assert vals[0].string_value == "lqr" and vals[1].double_value == 7.25
        assert list(vals[2].double_array_value) == [500.0, 10.0, 50.0]
    finally:
        release_context(ctx, ex, [me])
        node.terminate()
        node.wait(10)
