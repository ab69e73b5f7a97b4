"""Laws as plugins: examples/my_law, pip-installed into this environment, is a law everywhere
(sim, the node graph by parameter and by swap, montecarlo, tune, margin) with no change to
fo_quad; a broken plugin is named and left out; uninstalled, nothing of it remains.

The plugin reaches only the processes started after it is installed: this test process fixed
its own registry before installing it (plugins are read once per process), so no other test
sees a fourth law.
"""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from fo_quad_control.contract import (ControllerSpec, PluginError, available, checked_spec)
from fo_quad_control.laws.lqr import LQRConfig

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "my_law"
FO_QUAD = str(Path(sys.prefix) / "bin" / "fo-quad")
LAWS = ["fopid", "lqr", "rbf_adfobc"]


def _cli(*argv, env=None, timeout=600):
    return subprocess.run([FO_QUAD, *argv], capture_output=True, text=True, timeout=timeout, env=env)


def _plugin_laws():
    """The entry points of fo_quad.laws a fresh interpreter finds."""
    out = subprocess.run([sys.executable, "-c", "from importlib.metadata import entry_points; "
                          "print(sorted(e.name for e in entry_points(group='fo_quad.laws')))"],
                         capture_output=True, text=True, timeout=60)
    return out.stdout.strip()


@pytest.fixture(scope="module")
def my_law():
    assert available() == LAWS            # this process's registry is fixed from here on
    assert _plugin_laws() == "[]", "a law plugin is installed already"
    out = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                          str(EXAMPLE)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    try:
        yield
    finally:
        subprocess.run([sys.executable, "-m", "pip", "uninstall", "-q", "-y", "fo-quad-my-law"],
                       capture_output=True, timeout=120)


# ---- the contract check, in-process (nothing registered) -----------------------------------
def _spec(**kw):
    from dataclasses import replace

    from fo_quad_control.contract import get_spec

    return replace(get_spec("lqr"), **kw)


class _NoInternals:
    def __init__(self, *args, **kwargs):
        self.dt = 0.001

    def reset(self):
        pass

    def step(self, t, x, sp):
        return (0.0, 0.0, 0.0)


class _Says:
    dt = 0.001

    def __init__(self, *args, **kwargs):
        pass

    def reset(self):
        pass

    def step(self, t, x, sp):
        return (0.0, float("nan"), 0.0)

    def internals(self):
        return {"secret": 1.0}


@pytest.mark.parametrize("name, obj, says", [
    ("Bad-Name", _spec(), "'Bad-Name' is not a law name"),
    ("x", 42, "the entry point gives a int, not a ControllerSpec"),
    ("x", lambda: 1 / 0, "its factory failed: ZeroDivisionError"),
    ("x", _spec(config_type=dict), "config_type <class 'dict'> is not a dataclass"),
    ("x", _spec(diagnostics=(("t",), ())), "diagnostics ['t'] are the layout's own columns"),
    ("x", _spec(diagnostics=["a", "b"]), "diagnostics must be two tuples of names"),
    ("x", _spec(attitude=_NoInternals), "its attitude loop (_NoInternals) lacks ['internals'] of AttitudeController"),
    ("x", _spec(attitude=_Says), "a step at hover gives thrust and setpoint"),
])
def test_a_spec_that_breaks_the_contract_is_refused_with_the_reason(name, obj, says):
    with pytest.raises(PluginError) as exc:
        checked_spec(name, obj)
    assert says in str(exc.value)


def test_a_kept_spec_takes_the_entry_points_name():
    spec = checked_spec("lqr_again", _spec())
    assert isinstance(spec, ControllerSpec) and spec.name == "lqr_again" and spec.config_type is LQRConfig
    assert "lqr_again" not in available()      # checking registers nothing


# ---- broken plugins beside a good one, as dist-info folders on PYTHONPATH ------------------
GOOD = '''
from dataclasses import replace
from fo_quad_control.contract import get_spec
SPEC = replace(get_spec("lqr"), description="lqr under another name")
'''
BROKEN = '''
from dataclasses import replace
from fo_quad_control.contract import get_spec
class Loop:
    dt = 0.001
    def __init__(self, *a, **k): pass
    def reset(self): pass
    def step(self, t, x, sp): return (0.0, 0.0, 0.0)
    def internals(self): return {"undeclared": 0.0}
SPEC = replace(get_spec("lqr"), attitude=Loop)
'''


def _fake_dist(root, dist, entry_points, modules):
    info = root / f"{dist}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[fo_quad.laws]\n" + "".join(f"{k} = {v}\n" for k, v in entry_points))
    for name, text in modules.items():
        (root / f"{name}.py").write_text(text)


def test_a_broken_plugin_is_named_and_left_out_and_every_other_law_works(tmp_path):
    _fake_dist(tmp_path, "fakes", [("good_law", "fake_good:SPEC"), ("gone", "no_such_module_here:SPEC"),
                                   ("lqr", "fake_good:SPEC"), ("broken", "fake_broken:SPEC")],
               {"fake_good": GOOD, "fake_broken": BROKEN})
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    out = _cli("controllers", env=env)
    assert out.returncode == 0, out.stderr
    lines = out.stderr.splitlines()
    assert len(lines) == 3, out.stderr                     # one line for each plugin left out
    assert lines[0].startswith("fo_quad: law plugin 'broken' (fake_broken:SPEC, from fakes 0.1) left out: its "
                               "attitude loop's internals() returns ['undeclared']")
    assert lines[1].startswith("fo_quad: law plugin 'gone' (no_such_module_here:SPEC, from fakes 0.1) left out: "
                               "cannot import it: ModuleNotFoundError")
    assert lines[2] == ("fo_quad: law plugin 'lqr' (fake_good:SPEC, from fakes 0.1) left out: the name clashes "
                        "with fo_quad's own law 'lqr'")
    listed = [ln.split()[0] for ln in out.stdout.splitlines() if not ln.startswith(" ")]
    assert listed == ["fopid", "good_law", "lqr", "rbf_adfobc", "broken", "gone", "lqr"]   # laws, then left out
    # the good plugin flies, and equals the law it copies (same gains, same numbers)
    a = json.loads(_cli("sim", "--controller", "good_law", "--duration", "2", "--json", env=env).stdout)
    b = json.loads(_cli("sim", "--controller", "lqr", "--duration", "2", "--json").stdout)
    assert a["controller"] == "good_law" and a["rmse"] == b["rmse"] and a["u_rms"] == b["u_rms"]


# ---- examples/my_law, installed -------------------------------------------------------------
def test_controllers_lists_the_installed_plugin_with_its_parameters(my_law):
    out = _cli("controllers", "--params")
    assert out.returncode == 0 and out.stderr == "", out.stderr
    assert "my_law       example plugin: position PD with gravity, attitude PD" in out.stdout
    assert "    my_law.kp_pos = 4.0  position stiffness [1/s^2]; > 0" in out.stdout
    assert "    my_law.kd_att = 40.0  attitude damping [1/s]; >= 0" in out.stdout


def test_sim_flies_the_plugin_and_its_gains_reach_it(my_law, tmp_path):
    out = _cli("sim", "--controller", "my_law", "--duration", "5", "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["controller"] == "my_law" and r["stable"] is True and 0 < r["rmse"] < 5
    cfg = tmp_path / "stiff.yaml"
    cfg.write_text("controller: my_law\nduration: 5.0\ngains: {kp_pos: 8.0, kd_pos: 5.0}\n")
    stiff = json.loads(_cli("sim", "--config", str(cfg), "--json").stdout)
    assert stiff["stable"] is True and stiff["rmse"] != r["rmse"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: my_law\ngains: {kp_pos: -1.0}\n")
    refused = _cli("sim", "--config", str(bad))
    assert refused.returncode == 2 and "my_law.kp_pos must be > 0, got -1.0" in refused.stderr


@pytest.mark.ros
def test_the_graph_flies_the_plugin_by_parameter_as_in_process(my_law, tmp_path, ros_domain):
    from graph_helpers import fly_by_hand

    law = ["controller:=my_law"]
    procs, _logs = fly_by_hand(tmp_path, ("plant", "recorder", "reference", "position_controller",
                                          "attitude_controller"),
                               params={"position_controller": law, "attitude_controller": law}, duration=3.0)
    assert {n: p.returncode for n, p in procs.items()} == {n: 0 for n in procs}
    from fo_quad_sim.offline.analysis import analyze, read_run

    r = analyze(tmp_path / "bag")
    sim = json.loads(_cli("sim", "--controller", "my_law", "--duration", "3", "--json").stdout)
    assert r["controller"] == "my_law" and r["stable"] and r["steps"] == 3000
    assert r["rmse"] == pytest.approx(sim["rmse"], rel=1e-9, abs=1e-12)
    diag = read_run(tmp_path / "bag").diagnostics
    assert (diag["position"]["active.my_law"] == 1.0).all() and "my_law.ex" in diag["position"]
    assert "my_law.e_phi" in diag["attitude"]


@pytest.mark.ros
def test_a_running_graph_swaps_to_the_plugin_and_back(my_law, tmp_path, ros_domain):
    from fo_quad_sim.launch.bringup import run_graph
    from fo_quad_sim.model.scenario import Scenario
    from fo_quad_sim.offline.analysis import analyze

    sc = Scenario(controller="lqr", duration=20.0, tau=0.0, payload=0.0)
    box = {}
    th = threading.Thread(target=lambda: box.update(res=run_graph(sc, bag=str(tmp_path / "bag"), domain=ros_domain,
                                                                  log_dir=str(tmp_path / "logs"))), daemon=True)
    th.start()
    time.sleep(2.0)
    # a gain out of the plugin's range is refused by its own check, and nothing changes
    bad = _cli("swap", "my_law", "--set", "my_law.kp_pos=-1.0", "--lead", "1.0", timeout=120)
    assert bad.returncode != 0 and "my_law.kp_pos must be > 0, got -1.0" in bad.stdout + bad.stderr
    for law, sets in (("my_law", ["--set", "my_law.kp_pos=5.0"]), ("lqr", [])):
        out = _cli("swap", law, *sets, "--lead", "1.0", "--json", timeout=120)
        assert out.returncode == 0, out.stdout + out.stderr
        time.sleep(2.0)
    th.join(timeout=300)
    assert box["res"].ok, box["res"].error
    r = analyze(tmp_path / "bag")
    assert r["stable"] and r["controller"] == "lqr -> my_law -> lqr"
    for loop in ("position", "attitude"):
        segs = [s for s in r["segments"] if s["loop"] == loop]
        assert [s["law"] for s in segs] == ["lqr", "my_law", "lqr"]
        assert segs[1]["gains"] == {"kp_pos": 5.0, "kd_pos": 3.0, "kp_att": 400.0, "kd_att": 40.0}


def test_montecarlo_and_tune_fly_the_plugin_one_run_at_a_time(my_law, tmp_path):
    out = _cli("montecarlo", "--samples", "3", "--laws", "my_law,lqr", "--duration", "2", "--jobs", "1",
               "--out", str(tmp_path / "mc"), "--json")
    assert out.returncode == 0, out.stderr
    assert out.stderr.count("fo_quad: law 'my_law' has no batched form: its runs are flown one at a time") == 1
    summary = json.loads(out.stdout)
    assert summary["laws"]["my_law"]["runs"] == 3 and summary["laws"]["my_law"]["stable"] == 3
    assert "my_law" in (tmp_path / "mc" / "report.md").read_text()
    cfg = tmp_path / "tune.yaml"
    cfg.write_text("tune:\n  law: my_law\n  params:\n    kp_pos: [1.0, 10.0, log]\n"
                   "  scenarios:\n    - {payload: 2.0, tau: 0.05}\n  generations: 1\n  population: 5\n")
    gains = tmp_path / "my_law_tuned.yaml"
    out = _cli("tune", "--config", str(cfg), "--duration", "2", "--jobs", "1", "--out", str(gains))
    assert out.returncode == 0, out.stderr
    text = gains.read_text()
    assert "controller: my_law" in text and "my_law.kp_pos:" in text
    flown = _cli("sim", "--config", str(gains), "--duration", "2", "--json")
    assert flown.returncode == 0 and json.loads(flown.stdout)["controller"] == "my_law"


@pytest.mark.slow
def test_margin_scans_the_plugin(my_law):
    out = _cli("margin", "--controller", "my_law", "--scan", "0.1", "--probes", "3", "--json")
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert r["controller"] == "my_law" and 0.0 < r["margin"] <= 0.5


def test_uninstalled_nothing_of_the_plugin_remains(my_law):
    out = subprocess.run([sys.executable, "-m", "pip", "uninstall", "-y", "fo-quad-my-law"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert _plugin_laws() == "[]"
    assert not list(Path(sys.prefix).glob("lib/python*/site-packages/my_law*"))
    assert not list(Path(sys.prefix).glob("lib/python*/site-packages/fo_quad_my_law*"))
    listed = _cli("controllers")
    assert [ln.split()[0] for ln in listed.stdout.splitlines()] == LAWS and listed.stderr == ""
    refused = _cli("sim", "--controller", "my_law")
    assert refused.returncode == 2 and "got 'my_law'" in refused.stderr


# ---- a law written from docs/writing_a_law.md alone ------------------------------------------
DOC = Path(__file__).resolve().parents[1] / "docs" / "writing_a_law.md"


def _doc_files():
    """The page's fenced blocks that begin ``# file: PATH``, by path."""
    import re

    out = {}
    for block in re.findall(r"```[a-z]*\n(.*?)```", DOC.read_text(), flags=re.S):
        first, _, body = block.partition("\n")
        if first.startswith("# file: "):
            out[first[len("# file: "):].strip()] = body
    return out


@pytest.mark.ros
def test_a_law_built_from_the_guide_alone_flies_in_process_and_on_the_graph(tmp_path, ros_domain):
    files = _doc_files()
    assert sorted(files) == ["my_pd/__init__.py", "pyproject.toml"]
    pkg, site = tmp_path / "my_pd_package", tmp_path / "site"
    for rel, text in files.items():
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text(text)
    out = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                          "--target", str(site), str(pkg)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    env = dict(os.environ, PYTHONPATH=str(site))
    listed = _cli("controllers", "--params", env=env)
    assert listed.stderr == "" and "my_pd        PD cascade: position PD with gravity, attitude PD" in listed.stdout
    assert "    my_pd.kp = 4.0  position stiffness [1/s^2]; > 0" in listed.stdout
    sim = _cli("sim", "--controller", "my_pd", "--duration", "3", "--json", env=env)
    assert sim.returncode == 0, sim.stderr
    s = json.loads(sim.stdout)
    assert s["stable"] is True and s["controller"] == "my_pd"
    run = _cli("run", "--controller", "my_pd", "--duration", "3", "--bag", str(tmp_path / "bag"), "--pin", "off",
               "--json", env=env)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    r = json.loads(run.stdout)
    assert r["controller"] == "my_pd" and r["stable"] and r["rmse"] == pytest.approx(s["rmse"], rel=1e-9)
