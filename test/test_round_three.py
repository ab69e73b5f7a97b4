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


# ---- studies that keep their work -------------------------------------------------------------

def _mc_argv(out, samples=40, duration="1"):
    return ["montecarlo", "--samples", str(samples), "--laws", "lqr,fopid", "--duration", duration,
            "--jobs", "1", "--out", str(out)]


def test_an_interrupted_study_keeps_its_runs_and_the_same_command_resumes_it(tmp_path, capsys, monkeypatch):
    from fo_quad_sim.study import outdir

    assert main(_mc_argv(tmp_path / "whole")) == 0
    capsys.readouterr()
    real, calls = outdir.RunJournal.append, []

    def append_then_stop(self, rows):
        real(self, rows)
        calls.append(len(rows))
        if len(calls) == 2:
            raise KeyboardInterrupt   # Ctrl-C once two batches are on disk

    monkeypatch.setattr(outdir.RunJournal, "append", append_then_stop)
    assert main(_mc_argv(tmp_path / "cut")) == 130
    _, err = capsys.readouterr()
    kept = sum(calls)
    assert 0 < kept < 80
    assert f"interrupted; {kept} of 80 runs are kept in {tmp_path / 'cut' / 'runs.csv'}" in err
    assert len((tmp_path / "cut" / "runs.csv").read_text().splitlines()) == 1 + kept
    monkeypatch.setattr(outdir.RunJournal, "append", real)
    assert main(_mc_argv(tmp_path / "cut")) == 0
    _, err = capsys.readouterr()
    assert f"resuming: {kept} of 80 runs are kept" in err
    # the resumed study is the uninterrupted one, to the last digit
    assert (tmp_path / "cut" / "runs.csv").read_bytes() == (tmp_path / "whole" / "runs.csv").read_bytes()


def test_a_torn_last_row_is_flown_again(tmp_path, capsys):
    assert main(_mc_argv(tmp_path / "a", samples=4)) == 0
    whole = (tmp_path / "a" / "runs.csv").read_bytes()
    lines = whole.decode().splitlines(keepends=True)
    (tmp_path / "a" / "runs.csv").write_text("".join(lines[:4]) + lines[4][:30])   # killed mid-write
    assert main(_mc_argv(tmp_path / "a", samples=4)) == 0
    _, err = capsys.readouterr()
    assert "resuming: 3 of 8 runs are kept" in err
    assert (tmp_path / "a" / "runs.csv").read_bytes() == whole


def test_a_folder_of_another_study_is_refused_by_name(tmp_path, capsys):
    assert main(_mc_argv(tmp_path / "a", samples=2)) == 0
    capsys.readouterr()
    code, _, err = _run(capsys, *_mc_argv(tmp_path / "a", samples=3))
    assert code == 2
    assert f"--out {tmp_path / 'a'} holds another Monte Carlo study (it differs in montecarlo)" in err


def test_a_second_study_on_the_same_folder_is_refused_naming_the_first(tmp_path, capsys):
    from fo_quad_sim.study.outdir import OutputLock

    with OutputLock(str(tmp_path / "a")):
        code, _, err = _run(capsys, *_mc_argv(tmp_path / "a", samples=2))
    assert code == 2
    assert f"--out {tmp_path / 'a'} is in use by another study (pid {__import__('os').getpid()}, started" in err
    assert not (tmp_path / "a" / "runs.csv").exists()
    assert main(_mc_argv(tmp_path / "a", samples=2)) == 0   # free again once the first has left


@pytest.mark.parametrize("make, needle", [
    (lambda d: (d / "worst").write_text("x"), "worst is a file, where the worst cases' folder goes"),
    (lambda d: (d / "report.md").mkdir(), "report.md is a folder, where the study writes its report.md"),
])
def test_report_paths_of_the_wrong_kind_are_refused_before_the_runs(tmp_path, capsys, make, needle):
    d = tmp_path / "out"
    d.mkdir()
    make(d)
    code, _, err = _run(capsys, *_mc_argv(d, samples=2))
    assert code == 2 and needle in err
    assert not (d / "runs.csv").exists()


def _session(sid):
    import os

    import psutil

    out = []
    for pid in psutil.pids():
        try:
            if os.getsid(pid) == sid:
                out.append(pid)
        except OSError:
            pass
    return out


@pytest.mark.slow
def test_a_killed_study_leaves_no_worker_behind(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "mc"
    from pathlib import Path

    p = subprocess.Popen([str(Path(sys.executable).parent / "fo-quad"), *_mc_argv(out, samples=200, duration="5"),
                          "--jobs", "2"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while len(_session(p.pid)) < 4 and time.monotonic() < deadline:   # the study, its server and workers
            time.sleep(0.2)
        assert len(_session(p.pid)) >= 4
        p.send_signal(signal.SIGKILL)
        p.wait()
        deadline = time.monotonic() + 30
        while _session(p.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert _session(p.pid) == []
    finally:
        for pid in _session(p.pid):
            os.kill(pid, signal.SIGKILL)


# ---- tune: checkpoints that resume exactly ------------------------------------------------------

def _bumpy_run(scs):
    """A stand-in for the batched runner with a cost of many minima in the gains r and q[1]."""
    import math

    out = []
    for sc in scs:
        r, q1 = sc.gains["r"], sc.gains["q"][1]
        ok = r < 15.0
        rmse = 1.0 + 0.3 * math.sin(3.0 * r) * math.cos(0.2 * q1) + 0.01 * (r - 4.0) ** 2
        out.append({"stable": ok, "rmse": rmse if ok else None, "u_rms": [1.0] * 4 if ok else [None] * 4,
                    "steps": 1000 if ok else 10, "duration": 1.0})
    return out


def _tune_cfg(optimizer, generations=8):
    from fo_quad_sim.study.tune import Param, TuneConfig

    return TuneConfig(law="lqr", params=(Param("r", 0.5, 20.0, "log"), Param("q[1]", 1.0, 100.0, "log")),
                      scenarios=({"duration": 1.0},), population=10, generations=generations, seed=5,
                      optimizer=optimizer)


@pytest.mark.parametrize("optimizer", ["de", "pso"])
def test_a_tune_interrupted_and_resumed_ends_where_the_uninterrupted_one_does(tmp_path, optimizer):
    from fo_quad_sim.study.tune import tune

    whole = tune(_tune_cfg(optimizer), run=_bumpy_run)
    ck = tmp_path / "ck.json"

    def stop_after_2(g, total, best):
        if g == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        tune(_tune_cfg(optimizer), run=_bumpy_run, checkpoint=str(ck), progress=stop_after_2)
    at = []
    again = tune(_tune_cfg(optimizer), run=_bumpy_run, checkpoint=str(ck), resumed=at.append)
    assert at == [2] and again["resumed_at"] == 2
    assert again["gains"] == whole["gains"] and again["cost"] == whole["cost"]
    assert again["history"] == whole["history"]


def test_a_checkpoint_is_strict_json_even_before_any_stable_candidate(tmp_path):
    import json

    from fo_quad_sim.study.tune import read_checkpoint, tune

    def unstable(scs):
        return [{"stable": False, "rmse": None, "u_rms": [None] * 4, "steps": 10, "duration": 1.0} for _ in scs]

    ck = tmp_path / "ck.json"
    with pytest.raises(ConfigError, match="no candidate flew every scenario stably"):
        tune(_tune_cfg("de", generations=1), run=unstable, checkpoint=str(ck))

    def refuse(name):
        raise ValueError(f"non-standard JSON constant {name}")

    doc = json.loads(ck.read_text(), parse_constant=refuse)
    assert doc["best_cost"] == "inf"
    assert read_checkpoint(str(ck), _tune_cfg("de", generations=1))["best_cost"] == float("inf")
    assert not list(tmp_path.glob(".*tmp"))   # written through a temporary file, renamed


@pytest.mark.parametrize("content, needle", [
    ("{not json", "is damaged: not JSON"),
    ('{"some": "other file"}', "is not a checkpoint of fo-quad tune"),
    ('{"format": "fo_quad tune checkpoint 2", "config": "x"}', "was written for another tune configuration"),
])
def test_a_damaged_or_foreign_checkpoint_is_exit_2_naming_it(tmp_path, capsys, content, needle):
    ck = tmp_path / "ck.json"
    ck.write_text(content)
    code, _, err = _run(capsys, "tune", "--config", _yaml(tmp_path, TUNE), "--checkpoint", str(ck),
                        "--out", str(tmp_path / "g.yaml"))
    assert code == 2, err
    assert f"--checkpoint {ck}" in err and needle in err and "Traceback" not in err


def test_the_checkpoint_and_the_gains_file_must_be_two_paths(tmp_path, capsys):
    p = str(tmp_path / "x.yaml")
    code, _, err = _run(capsys, "tune", "--config", _yaml(tmp_path, TUNE), "--checkpoint", p, "--out", p)
    assert code == 2 and "are the same file" in err


def test_a_tune_resumed_with_more_generations_says_which_applies_and_its_file_tells_the_truth(tmp_path, capsys):
    ck, out = tmp_path / "ck.json", tmp_path / "g.yaml"
    conf = _yaml(tmp_path, TUNE.replace("generations: 1", "generations: 2"))
    assert main(["tune", "--config", conf, "--checkpoint", str(ck), "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["tune", "--config", conf, "--checkpoint", str(ck), "--out", str(out), "--generations", "3"]) == 0
    _, err = capsys.readouterr()
    assert f"resuming {ck} at generation 2: flying generations 3..3 (--generations says 3)" in err
    head = out.read_text().splitlines()[0]
    assert "de 3 x 5" in head and "resumed at generation 2 from ck.json" in head


# ---- tune and montecarlo settings: exit 2 with the field named, before any run ---------------

@pytest.mark.parametrize("params, needle", [
    ("{'q[5]': [1, 10]}", "tune parameter 'q[5]': lqr.q has 3 entries, q[0]..q[2]"),
    ("{q: [1, 10]}", "tune parameter 'q': lqr.q is a vector of 3; tune its entries by index"),
    ("{'r[0]': [1, 10]}", "tune parameter 'r[0]': lqr.r is a single number, not a vector"),
    ("{r: [-10, -1]}", "tune parameter 'r': bounds [-10, -1] leave lqr.r's own range (> 0)"),
    ("{setpoint_rate: [1, 2]}", "lqr.setpoint_rate is not a number"),
])
def test_tune_parameters_name_one_number_of_the_law_within_its_range(tmp_path, capsys, params, needle):
    text = TUNE.replace("params: {r: [1, 10]}", f"params: {params}")
    code, _, err = _run(capsys, "tune", "--config", _yaml(tmp_path, text), "--out", str(tmp_path / "g.yaml"))
    assert code == 2, err
    assert needle in err and "Traceback" not in err


def test_fopid_bounds_past_its_own_range_are_refused_before_any_run(tmp_path, capsys):
    text = TUNE.replace("law: lqr", "law: fopid").replace("params: {r: [1, 10]}", "params: {lam: [1.5, 5]}")
    code, _, err = _run(capsys, "tune", "--config", _yaml(tmp_path, text), "--out", str(tmp_path / "g.yaml"))
    assert code == 2 and "bounds [1.5, 5] leave fopid.lam's own range (in (0, 2))" in err


@pytest.mark.parametrize("cmd, text, needle", [
    ("tune", "tune:\n", "the tune: section is empty"),
    ("montecarlo", "montecarlo:\n", "the montecarlo: section is empty"),
    ("montecarlo", "montecarlo:\n  extra: {foo: 1}\n", "montecarlo extra has unknown key(s) ['foo']"),
    ("montecarlo", "montecarlo:\n  extra: {payload: 3}\n", "montecarlo extra sets ['payload'], which the study draws"),
    ("montecarlo", "montecarlo:\n  extra: {tau: 0.1}\n", "montecarlo extra sets ['tau'], which the study draws"),
])
def test_empty_sections_and_bad_extras_are_refused_by_name(tmp_path, capsys, cmd, text, needle):
    code, _, err = _run(capsys, cmd, "--config", _yaml(tmp_path, text), "--out", str(tmp_path / "o"))
    assert code == 2, err
    assert needle in err and "Traceback" not in err


def test_tuned_gains_never_leave_their_bounds():
    from fo_quad_sim.study.tune import Param

    for lo, hi in ((1.0, 10000.0), (0.5, 20.0), (1e-3, 7.3)):
        p = Param("r", lo, hi, "log")
        assert p.value(1.0) == hi and p.value(0.0) == lo
        assert all(lo <= p.value(u) <= hi for u in (0.0, 1e-17, 0.5, 1 - 1e-16, 1.0))


# ---- the graph's commands ---------------------------------------------------------------------

@pytest.mark.parametrize("argv, needle", [
    (["bench-graph", "--foxglove", "-1"], "--foxglove takes PAIRS of runs: a whole number in 1..1000, got -1"),
    (["bench-graph", "--foxglove", "0"], "--foxglove takes PAIRS of runs: a whole number in 1..1000, got 0"),
    (["bench-graph", "--realtime", "-1"], "--realtime takes RUNS: a whole number in 1..1000, got -1"),
    (["swap", "lqr", "--namespace", "bad ns"], "--namespace 'bad ns' is not a ROS namespace"),
    (["swap", "lqr", "--namespace", "/uav1/9x"], "--namespace '/uav1/9x' is not a ROS namespace"),
    (["swap", "lqr", "--timeout", "nan"], "--timeout must be in (0, 3600] s, got nan"),
    (["swap", "lqr", "--timeout", "0"], "--timeout must be in (0, 3600] s, got 0.0"),
    (["swap", "lqr", "--at", "nan"], "--at must be a simulated time >= 0 s, got nan"),
    (["swap", "lqr", "--at", "-2"], "--at must be a simulated time >= 0 s, got -2.0"),
    (["run", "--bag", ""], "--bag '' is empty"),
    (["run", "--bag", "  "], "--bag '  ' is empty"),
])
def test_graph_command_flags_are_refused_by_name(capsys, argv, needle):
    code, _, err = _run(capsys, *argv)
    assert code == 2, err
    assert needle in err and "Traceback" not in err


def test_a_worst_case_hint_for_a_path_with_spaces_is_quoted(tmp_path, capsys):
    out = tmp_path / "my study"
    assert main(["montecarlo", "--samples", "1", "--laws", "lqr", "--duration", "0.2", "--jobs", "1",
                 "--out", str(out)]) == 0
    text, _ = capsys.readouterr()
    import shlex

    line = next(ln for ln in text.splitlines() if ln.strip().startswith("worst lqr:"))
    assert shlex.split(line.split(":", 1)[1]) == ["fo-quad", "sim", "--config", str(out / "worst" / "lqr_1.yaml")]


def test_an_exported_domain_is_kept_or_the_move_is_said(monkeypatch):
    from fo_quad_sim.launch.bringup import DomainLease

    monkeypatch.setenv("ROS_DOMAIN_ID", "0")
    with DomainLease() as a:
        assert a.domain == 0 and a.moved == ""
        with DomainLease() as b:   # the same domain, held: another is taken, and the reason kept
            assert b.domain != 0 and b.moved == "ROS_DOMAIN_ID 0 is in use by another fo_quad graph"
    monkeypatch.setenv("ROS_DOMAIN_ID", "150")
    with DomainLease() as c:
        assert 1 <= c.domain <= 101 and c.moved == "ROS_DOMAIN_ID 150 is outside the 0..101 the graphs use"


def test_swap_finds_the_graph_fo_quad_run_started_in_this_shell():
    from fo_quad_sim.launch.bringup import graph_of_this_shell, shell_record

    assert graph_of_this_shell() is None
    with shell_record(42, "/tmp/bag"):
        rec = graph_of_this_shell()
        assert rec["domain"] == 42 and rec["bag"] == "/tmp/bag"
    assert graph_of_this_shell() is None


def test_a_second_paper_or_tune_on_the_same_output_is_refused_naming_the_first(tmp_path, capsys):
    from fo_quad_sim.study.outdir import OutputLock

    with OutputLock(str(tmp_path / "rep")):
        code, _, err = _run(capsys, "paper", "--grids", "A", "--out", str(tmp_path / "rep"))
    assert code == 2 and "is in use by another study (pid" in err
    gains = tmp_path / "g.yaml"
    with OutputLock(str(gains), folder=False):
        code, _, err = _run(capsys, "tune", "--config", _yaml(tmp_path, TUNE), "--out", str(gains))
    assert code == 2 and f"--out {gains} is in use by another study" in err
    assert not gains.exists()


# ---- dask: a scheduler without workers, a worker lost, an address that is no scheduler --------

def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_address_that_is_no_dask_scheduler_is_named_as_such(tmp_path, capsys):
    import socket
    import threading

    pytest.importorskip("distributed")
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    port = srv.getsockname()[1]

    def talk():   # answers in another protocol
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            c.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n" + b"\xff" * 64)

    threading.Thread(target=talk, daemon=True).start()
    try:
        code, _, err = _run(capsys, *_mc_argv(tmp_path / "o", samples=1), "--executor", "dask",
                            "--scheduler", f"tcp://127.0.0.1:{port}")
    finally:
        srv.close()
    assert code == 2
    assert "something answers there, but not as a dask scheduler" in err and "MemoryError" not in err
    code, _, err = _run(capsys, *_mc_argv(tmp_path / "o", samples=1), "--executor", "dask",
                        "--scheduler", f"tcp://127.0.0.1:{_free_port()}")
    assert code == 2 and "no dask scheduler reached within 5 s" in err


@pytest.mark.slow
def test_a_study_on_a_scheduler_without_workers_says_so_and_goes_on_when_one_comes(tmp_path):
    import subprocess
    import sys
    import time
    from pathlib import Path

    pytest.importorskip("distributed")
    bin_ = Path(sys.executable).parent
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(bin_ / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 60
        import socket

        while time.monotonic() < deadline:   # the scheduler listens
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.2)
        study = subprocess.Popen([str(bin_ / "fo-quad"), *_mc_argv(tmp_path / "o", samples=3), "--executor", "dask",
                                  "--scheduler", addr], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(study)
        lines = []
        t0 = time.monotonic()
        while not any(ln.startswith("dask: no worker at") for ln in lines):
            ln = study.stderr.readline()
            assert ln, "".join(lines)
            lines.append(ln)
        assert time.monotonic() - t0 < 60
        assert any("has no worker yet; the runs wait for one" in ln for ln in lines)
        assert f"dask: no worker at {addr}; 2 of 2 batches wait for one" in lines[-1]
        procs.append(subprocess.Popen([str(bin_ / "dask"), "worker", addr, "--nthreads", "1", "--no-dashboard"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out, err = study.communicate(timeout=300)
        assert study.returncode == 0, err
        assert "report:" in out and len((tmp_path / "o" / "runs.csv").read_text().splitlines()) == 1 + 6
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
                try:
                    p.wait(20)
                except subprocess.TimeoutExpired:
                    p.kill()


def test_the_attitude_error_has_one_sign_in_every_law():
    from fo_quad_control.contract import make_controllers
    from fo_quad_control.ops.inversion import InversionConfig
    from fo_quad_control.params import NOMINAL

    x = [0.0] * 12
    x[6], x[8], x[10] = 0.1, -0.2, 0.3          # phi, theta, psi
    sp = (0.0, 0.0, 0.0)                         # setpoint: level, yaw 0
    for law in ("lqr", "fopid"):
        _, att = make_controllers(law, params=NOMINAL, dt=1e-3, inversion=InversionConfig(), overrides={})
        att.reset()
        att.step(0.0, x, sp)
        d = att.internals()
        assert (d["e_phi"], d["e_theta"], d["e_psi"]) == pytest.approx((-0.1, 0.2, -0.3)), law   # setpoint - state


def test_sim_names_the_variant_it_flew(capsys):
    import json

    assert main(["sim", "--variant", "stable", "--duration", "0.05"]) == 0
    out, _ = capsys.readouterr()
    assert out.splitlines()[0].startswith("controller rbf_adfobc (variant stable)")
    assert main(["sim", "--variant", "stable", "--duration", "0.05", "--json"]) == 0
    out, _ = capsys.readouterr()
    assert json.loads(out)["variant"] == "stable"


def test_a_gains_file_says_how_to_fly_it_again_and_that_line_gives_the_tuned_rmse(tmp_path, capsys):
    import json
    import shlex

    text = TUNE.replace("params: {r: [1, 10]}", "params: {r: [1, 10]}\n  scenarios:\n"
                        "    - {payload: 4.0, tau: 0.1, initial_yaw: 3.141592653589793}")
    out = tmp_path / "g.yaml"
    assert main(["tune", "--config", _yaml(tmp_path, text), "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr()[0])
    head = [ln[2:] for ln in out.read_text().splitlines() if ln.startswith("# ")]
    assert "and the same for attitude_controller (both loops take the gains)" in head[1]
    argv = shlex.split(head[2].split(": ", 1)[1])
    assert argv[:4] == ["fo-quad", "sim", "--config", "g.yaml"]
    assert main(["sim", "--config", str(out), *argv[4:], "--json"]) == 0
    assert json.loads(capsys.readouterr()[0])["rmse"] == res["rmse"][0]
