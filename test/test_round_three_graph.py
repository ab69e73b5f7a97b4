"""The graph under hostile input: a node that refuses its parameters stops `fo-quad run` at once,
with that node's own words (not a wait for the others' start-up timeout and an empty bag)."""

import json
import sys

import pytest

from fo_quad_sim.cli import main
from fo_quad_sim.launch import bringup
from fo_quad_sim.model.scenario import Scenario

pytestmark = pytest.mark.ros

REFUSER = ("import sys; print('[ERROR] [my_attitude]: bad parameters: gain k must be > 0, got -1', flush=True); "
           "sys.exit(2)")


def test_a_node_of_yours_that_refuses_its_parameters_stops_the_run_with_its_error(tmp_path, ros_domain, capsys):
    code = main(["run", "--duration", "1", "--bag", str(tmp_path / "bag"), "--pin", "off",
                 "--attitude-node", f"{sys.executable} -c \"{REFUSER}\"", "--json"])
    out, err = capsys.readouterr()
    assert code == 2, err
    report = json.loads(out)
    assert report["refused"] == ["attitude_controller"]
    assert "gain k must be > 0, got -1" in err and "attitude_controller refused its parameters" in err
    # every other node was stopped by the bringup, none left for its start-up timeout
    assert report["codes"]["attitude_controller"] == 2
    assert "no odometry" not in err + out


def test_a_plant_that_refuses_its_parameters_stops_the_others_at_once(tmp_path, ros_domain, monkeypatch):
    real = bringup.node_parameters

    def bad_plant(*a, **kw):
        params = real(*a, **kw)
        params["plant"]["timeout"] = -1.0
        return params

    monkeypatch.setattr(bringup, "node_parameters", bad_plant)
    res = bringup.run_graph(Scenario(duration=1.0), bag=str(tmp_path / "bag"), domain=ros_domain, pin="off")
    assert res.refused == ["plant"]
    assert res.codes["plant"] == 2
    assert set(res.stopped) == {"recorder", "reference", "position_controller", "attitude_controller"}
    assert res.error.startswith("plant: exit code 2") and "timeout" in res.error


def test_one_metric_on_one_grid_when_the_control_period_is_longer_than_the_plant_step(tmp_path, ros_domain):
    from fo_quad_sim.offline.analysis import analyze
    from fo_quad_sim.run.runner import simulate

    sc = Scenario(controller="lqr", duration=0.6, control_dt=0.004, window=(0.0, 0.6))
    log = simulate(sc)
    res = bringup.run_graph(sc, bag=str(tmp_path / "bag"), compose=True, domain=ros_domain)
    assert res.ok, res.error
    out = analyze(str(tmp_path / "bag"))
    m = log.metrics()
    assert out["rmse"] == pytest.approx(m["rmse"], rel=1e-9, abs=0)
    assert out["u_rms"] == pytest.approx(m["u_rms"], rel=1e-9, abs=0)
    # the figure is over the 150 control steps, not the 600 plant steps
    k = slice(None, None, 4)
    import numpy as np

    err = log.x[k][:, [0, 2, 4]] - log.ref[k][:, :3]
    assert m["rmse"] == pytest.approx(float(np.sqrt(np.mean(np.sum(err * err, axis=1)))), rel=1e-12)


def test_fo_quad_run_says_its_domain_and_why_it_is_not_the_exported_one(tmp_path, ros_domain, capfd):
    # the test holds the exported domain (ros_domain): the run must take another, and say so
    code = main(["run", "--duration", "0.3", "--compose", "--bag", str(tmp_path / "bag")])
    _, err = capfd.readouterr()
    assert code == 0, err
    line = next(ln for ln in err.splitlines() if ln.startswith("graph on ROS_DOMAIN_ID"))
    assert f"(ROS_DOMAIN_ID {ros_domain} is in use by another fo_quad graph)" in line
    assert "fo-quad swap from this shell finds it" in line
