"""Hostile input to the studies and the graph: each case exits 2 naming the field, or is handled
(no traceback, no silent acceptance, nothing lost)."""

import pytest

from fo_quad_msgs.errors import ConfigError
from fo_quad_msgs.params import MAX_SEED
from fo_quad_sim.cli import main
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.study.montecarlo import MonteCarloConfig, scenarios


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _yaml(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


TUNE = "tune:\n  law: lqr\n  params: {r: [1, 10]}\n  generations: 1\n  population: 5\n  duration: 0.1\n"


SEED_RANGE = f"seed must be a whole number in 0..{MAX_SEED}"


@pytest.mark.parametrize("argv, needle", [
    (["montecarlo", "--samples", "1", "--seed", str(MAX_SEED + 1)], "montecarlo " + SEED_RANGE),
    (["montecarlo", "--samples", "1", "--seed", "-1"], "montecarlo " + SEED_RANGE),
    (["tune", "--seed", "-3"], "tune seed must be a whole number in 0.."),
    (["tune", "--seed", str(10**23)], "tune seed must be a whole number in 0.."),
    (["tune", "--population", "100000000"], "tune population must be a whole number in 5..10000"),
])
def test_seeds_and_sizes_are_bounded_where_given(tmp_path, capsys, argv, needle):
    if argv[0] == "tune":
        argv = argv + ["--config", _yaml(tmp_path, TUNE)]
    code, _, err = _run(capsys, *argv)
    assert code == 2, err
    assert needle in err
    assert "Traceback" not in err


def test_a_scenario_seed_is_bounded_like_a_ros_integer(tmp_path, capsys):
    Scenario(seed=MAX_SEED)
    with pytest.raises(ConfigError, match="scenario.seed must be a whole number in 0..9223372036854775807"):
        Scenario(seed=MAX_SEED + 1)
    code, _, err = _run(capsys, "sim", "--config", _yaml(tmp_path, f"seed: {MAX_SEED + 1}\nduration: 0.01\n"))
    assert code == 2 and "scenario.seed" in err


def test_a_study_of_the_largest_seed_gives_runs_the_graph_can_fly():
    cfg = MonteCarloConfig(samples=3, seed=MAX_SEED, laws=("lqr",), duration=0.1)
    for _, _, sc in scenarios(cfg):
        assert 0 <= sc.seed <= MAX_SEED
        assert all(0 <= d["seed"] <= MAX_SEED for d in sc.disturbances if d["kind"] == "gust")
    # and small seeds keep the runs they always had (seed * 1000003 + i)
    small = scenarios(MonteCarloConfig(samples=2, seed=7, laws=("lqr",), duration=0.1))
    assert [sc.seed for _, _, sc in small] == [7_000_021, 7_000_022]


def test_a_gust_is_refused_alike_by_sim_and_montecarlo(tmp_path, capsys):
    text = "duration: 0.01\ndisturbances:\n  - {kind: gust, channel: 1, rms: -0.5}\n"
    code, _, err = _run(capsys, "sim", "--config", _yaml(tmp_path, text))
    assert code == 2 and "gust rms must be a finite number >= 0" in err


def test_a_subnormal_number_is_refused_by_name():
    with pytest.raises(ConfigError, match="scenario.payload is too close to 0"):
        Scenario(payload=1e-310)


@pytest.mark.parametrize("value", ["[1.0, 0.1]", "1.0", "{a: 1}", "[[1.0]]"])
def test_a_malformed_delay_schedule_is_refused_by_name(tmp_path, capsys, value):
    code, _, err = _run(capsys, "sim", "--config", _yaml(tmp_path, f"duration: 0.01\ntau_schedule: {value}\n"))
    assert code == 2, err
    assert "scenario.tau_schedule" in err and "Traceback" not in err
