"""Every ``--json`` output of ``fo-quad`` is JSON a strict parser reads, and nothing else.

Each command runs as a user runs it (the installed ``fo-quad`` executable, stdout piped), so a
log line on stdout or a ``NaN``/``Infinity`` anywhere fails the test.  The command list is taken
from the parser itself: a new command with ``--json`` and no entry here fails the coverage test.
"""

import json
import os
import subprocess
import time
import sys
from pathlib import Path

import pytest

from fo_quad_sim.cli import build_parser

EXE = Path(sys.prefix) / "bin" / "fo-quad"


def strict_loads(text):
    """``json.loads`` that refuses ``NaN``, ``Infinity`` and ``-Infinity``."""
    def bad(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=bad)


# Cheap invocations; {tmp} is the test's folder, {bag} a small bag written with rosbags.
PURE = {
    # a diverging run: its RMSE is inf, which must come out as null
    "sim": ["sim", "--controller", "lqr", "--payload", "1e308", "--duration", "0.05"],
    "analyze": ["analyze", "{bag}", "{bag}"],
    "margin": ["margin", "--controller", "lqr", "--scan", "0.1"],
    "bench": ["bench", "--steps", "20", "--no-graph", "--no-paper", "--batch-seconds", "0.05"],
    "paper": ["paper", "--grids", "A", "--duration", "0.1", "--no-margins", "--ensemble", "0",
              "--out", "{tmp}/report"],
    "tune": ["tune", "--config", "{tune}", "--out", "{tmp}/gains.yaml", "--jobs", "1"],
    "variants": ["variants", "rl", "--duration", "0.05", "--jobs", "1"],
    "montecarlo": ["montecarlo", "--samples", "3", "--duration", "0.2", "--laws", "lqr,fopid", "--jobs", "1",
                   "--explain-losses",
                   "--out", "{tmp}/mc"],
}
ROS = {
    "run": ["run", "--controller", "lqr", "--duration", "0.3", "--bag", "{tmp}/bag"],
    "bench-graph": ["bench-graph", "--duration", "0.3", "--no-floor", "--repeat", "2"],
    "soak": ["soak", "--duration", "0.5"],
}
# Needs a running graph to talk to: test_graph.py's swap test parses its output with strict_loads.
ELSEWHERE = {"swap"}


def _json_commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return {name for name, p in sub.choices.items()
            if any("--json" in a.option_strings for a in p._actions)}


def test_every_command_with_json_is_checked():
    assert _json_commands() == set(PURE) | set(ROS) | ELSEWHERE


def _check(argv, tmp_path, env=None):
    from test_analysis import _write_known_bag
    subs = {"tmp": str(tmp_path)}
    if any("{bag}" in a for a in argv):
        subs["bag"] = str(_write_known_bag(tmp_path / "known", n=200))
    if any("{tune}" in a for a in argv):
        subs["tune"] = str(tmp_path / "tune.yaml")
        (tmp_path / "tune.yaml").write_text(json.dumps({"tune": {
            "law": "lqr", "params": {"r": [0.5, 20.0, "log"]}, "scenarios": [{"payload": 2.0}],
            "generations": 1, "population": 5, "duration": 0.2}}))
    argv = [a.format(**subs) for a in argv] + ["--json"]
    out = subprocess.run([str(EXE), *argv], capture_output=True, text=True, timeout=600,
                         env=env, stdin=subprocess.DEVNULL)
    assert out.returncode in (0, 3), out.stderr        # 3: a run that diverged, still a result
    return strict_loads(out.stdout)


def test_sim_json_of_a_diverging_run_is_strict(tmp_path):
    res = _check(PURE["sim"], tmp_path)
    assert res["stable"] is False and res["rmse"] is None and res["u_rms"] == [None] * 4


@pytest.mark.parametrize("command", sorted(set(PURE) - {"sim"}))
def test_pure_command_json_is_strict(command, tmp_path):
    res = _check(PURE[command], tmp_path)
    assert res
    if command == "analyze":
        assert isinstance(res, list) and len(res) == 2     # one object per bag
    if command == "paper":
        strict_loads((tmp_path / "report" / "results.json").read_text())


@pytest.mark.ros
@pytest.mark.parametrize("command", sorted(ROS))
def test_graph_command_json_is_strict(command, tmp_path, ros_domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    res = _check(ROS[command], tmp_path, env=env)
    assert isinstance(res, dict) and res
    if command == "bench-graph":   # two rounds, and the top level holds their medians
        rounds = res["rounds"]
        assert len(rounds) == 2
        for key in ("processes_real_time_factor", "composed_real_time_factor", "composed_over_processes"):
            assert res[key] == pytest.approx(sum(r[key] for r in rounds) / 2, abs=1e-3)
        # each node process's CPU while the plant stepped, and their sum
        from fo_quad_msgs.contract import NODES

        for r in rounds:
            cpu = r["processes_cpu_percent"]
            assert set(cpu) == set(NODES) | {"total"}
            assert cpu["total"] == pytest.approx(sum(v for n, v in cpu.items() if n != "total"), abs=0.2)
            assert 0 < cpu["plant"] and cpu["total"] <= 100 * os.cpu_count() + 5
            # the same shares as CPU a step, and what the cores allow at that cost
            us, steps_per_s = r["processes_cpu_us_per_step"], r["processes_real_time_factor"] * 1000.0
            assert us["plant"] == pytest.approx(cpu["plant"] / 100.0 / steps_per_s * 1e6, rel=0.01)
            assert r["processes_cpu_bound_real_time_factor"] == pytest.approx(
                os.cpu_count() / (us["total"] * 1e-6) / 1000.0, rel=0.01)
            # context switches a step of every node process (each wakes during the run: the
            # reference only on the plant's progress statuses, so no count a step is owed), and
            # their sum; how many is the machine's to say, a benchmark's figure
            sw = r["processes_switches_per_step"]
            assert set(sw) == set(NODES) | {"total"}
            assert sw["total"] == pytest.approx(sum(v for n, v in sw.items() if n != "total"), abs=0.3)
            assert min(v for n, v in sw.items() if n != "total") > 0 and sw["total"] > 5


def test_cpu_seconds_of_a_process_match_its_own_clock():
    # /proc's user + system time of this process against Python's own process clock, over a
    # spell of work (the bench's CPU shares come from cpu_seconds)
    from fo_quad_msgs.spawn import cpu_seconds

    a, pa = cpu_seconds(os.getpid()), time.process_time()
    x = 0
    while time.process_time() - pa < 0.3:
        x += 1
    b, pb = cpu_seconds(os.getpid()), time.process_time()
    assert b - a == pytest.approx(pb - pa, abs=0.03) and b - a > 0.25
    assert cpu_seconds(2 ** 22 + 1) is None   # above Linux's largest pid: no such process


def test_thread_switches_read_each_thread_of_a_process():
    # A second thread sleeps 50 times (each sleep switches it out), then waits, and is read
    # while it is still there, by its id, against its own status file and the main thread's.
    import threading

    from fo_quad_sim.bench.procstat import thread_switches

    slept, done = threading.Event(), threading.Event()

    def sleeper():
        for _ in range(50):
            time.sleep(0.002)
        slept.set()
        done.wait(10.0)

    t = threading.Thread(target=sleeper)
    t.start()
    try:
        assert slept.wait(10.0)
        counts = thread_switches(os.getpid())
        with open(f"/proc/self/task/{t.native_id}/status") as fh:
            own = sum(int(ln.split()[1]) for ln in fh if "ctxt_switches:" in ln)
    finally:
        done.set()
        t.join()
    assert {os.getpid(), t.native_id} <= set(counts)
    assert 50 <= counts[t.native_id] <= own    # read first, so at most what it has a moment later
    assert thread_switches(2 ** 22 + 1) is None


def test_stepping_switches_keep_what_a_thread_that_ended_had_made(monkeypatch, tmp_path):
    # The readings of one process's threads, as a node tearing down gives them: thread 2 ends
    # after the first reading and thread 3 starts. The sum over the threads still there falls
    # from 150 to 130 and ends at 160; the counted switches add each thread's own increase.
    import fo_quad_sim.bench.procstat as procstat

    log = tmp_path / "plant.log"
    log.write_text("[plant]: starting: 1 s in lockstep mode\n")
    readings = iter([{11: 100, 12: 50}, {11: 130}, {11: 150, 13: 10}])
    last = {}

    def thread_switches(pid):
        try:
            last["r"] = next(readings)
        except StopIteration:
            log.write_text(log.read_text() + "[plant]: done: 1000 control steps\n")
        return dict(last["r"])

    class Proc:
        pid = 2 ** 22 + 1   # no such process: its CPU time reads None

        def poll(self):
            return None

    monkeypatch.setattr(procstat, "thread_switches", thread_switches)
    monkeypatch.setattr(procstat, "SWITCHES_EVERY_S", 0.0)
    cpu = procstat.SteppingCpu(str(tmp_path))
    cpu._watch({"plant": Proc()})
    (t0, a), (t1, b) = cpu.switch_marks
    assert a == {"plant": 0} and b == {"plant": 60}        # 30, then 20 + 10
    assert cpu.switch_rates()["plant"] == pytest.approx(60 / (t1 - t0))


def test_bench_graph_medians_keep_a_key_only_some_rounds_have():
    from fo_quad_sim.bench.graph import _median_round

    rounds = [{"x": 1.0, "cpu": {"plant": 40.0, "total": 100.0}}, {"x": 3.0},
              {"x": 2.0, "cpu": {"plant": 50.0, "total": 120.0}}]
    assert _median_round(rounds) == {"x": 2.0, "cpu": {"plant": 45.0, "total": 110.0}}


def test_bench_graph_medians_take_each_ratio_within_its_round():
    from fo_quad_sim.bench.graph import _median_round

    rounds = [{"processes_real_time_factor": 1.0, "processes_of_floor": 0.5, "floor": {"round_trips_per_s": 3000.0}},
              {"processes_real_time_factor": 2.0, "processes_of_floor": 0.9, "floor": {"round_trips_per_s": 2000.0}},
              {"processes_real_time_factor": 1.5, "processes_of_floor": 0.6, "floor": {"round_trips_per_s": 2500.0}}]
    med = _median_round(rounds)
    assert med == {"processes_real_time_factor": 1.5, "processes_of_floor": 0.6,
                   "floor": {"round_trips_per_s": 2500.0}}
    # not the ratio of the medians: 1.5 / (2500 * 2 / 3 / 1000) = 0.9
    assert med["processes_of_floor"] != pytest.approx(1.5 / (2500.0 * 2 / 3 / 1000))


def test_bench_graph_measures_the_ping_pong_right_before_and_after_the_run_over_processes(monkeypatch, capsys):
    # The order of a round and what it makes of its measurements, with every run and floor
    # replaced by a stand-in that logs its call (the real ones are checked over DDS above and
    # in test_graph.py). The machine's speed drifts by tens of percent within a minute, so the
    # floor of the run over processes is taken on both sides of it.
    import types

    import fo_quad_sim.bench.graph as graph
    import fo_quad_sim.launch.bringup as bringup
    import fo_quad_sim.offline.analysis as analysis
    import fo_quad_sim.bench.ros.pingpong as pingpong

    calls, pings, placed = [], iter([3000.0, 1500.0]), []

    def run_graph(sc, *, bag, compose=False, intra_process=None, pin="auto", **kw):
        calls.append("composed" if compose else "processes")
        placed.append(("graph", pin))
        return types.SimpleNamespace(error=None, wall_time=5.0)

    class Cpu:
        def __init__(self, _logs):
            self.on_start = None

        def result(self):
            return {"plant": 50.0, "recorder": 25.0, "total": 75.0}

        def switch_rates(self):
            return {"plant": 5000.0, "recorder": 2500.0, "total": 7500.0}

    def ping_pong(seconds, cpus=None):
        calls.append("ping-pong")
        placed.append(("ping-pong", cpus))
        return next(pings)

    def one_process(seconds):
        calls.append("one-process")
        return 50e-6

    def shaped(seconds, stats=None, cpus=None):
        calls.append("shaped")
        placed.append(("shaped", cpus))
        stats["cpu_us_per_step"] = 600.0
        stats["cpu_us_per_step_by_role"] = {"plant": 400.0, "reference": 50.0, "position": 60.0,
                                            "attitude": 40.0, "recorder": 50.0}
        return 1200.0

    monkeypatch.setattr(bringup, "run_graph", run_graph)
    monkeypatch.setattr(analysis, "read_run", lambda _bag: types.SimpleNamespace(plant_status={"wall_s": 4.0}))
    monkeypatch.setattr(graph, "SteppingCpu", Cpu)
    monkeypatch.setattr(pingpong, "two_process_round_trips", ping_pong)
    monkeypatch.setattr(pingpong, "one_process_message_cost", one_process)
    monkeypatch.setattr(pingpong, "graph_shaped_floor", shaped)
    args = types.SimpleNamespace(duration=2.0, no_floor=False, pin="off")
    out = graph._bench_round(args, types.SimpleNamespace(control_dt=0.001))
    # unplaced: the floors too
    assert placed == [("ping-pong", None), ("graph", "off"), ("ping-pong", None), ("graph", "off"),
                      ("graph", "off"), ("shaped", {})]

    assert calls == ["ping-pong", "processes", "ping-pong", "composed", "composed", "one-process", "shaped"]
    fl = out["floor"]
    assert (fl["round_trips_per_s_before"], fl["round_trips_per_s_after"], fl["drift"]) == (3000.0, 1500.0, 0.5)
    assert fl["placed"] is False   # (--pin off)
    assert fl["round_trips_per_s"] == 2250.0 and fl["processes_floor_steps_per_s"] == 1500.0
    assert out["processes_real_time_factor"] == 0.5                     # 2 s simulated in 4 s of stepping
    assert out["processes_of_floor"] == pytest.approx(0.5 / 1.5, abs=1e-3)
    assert fl["composed_floor_steps_per_s"] == 2857.1                   # 1 / (7 x 50 us)
    # 500 steps a second: half a core is 1 ms of CPU a step
    assert out["processes_cpu_us_per_step"] == {"plant": 1000.0, "recorder": 500.0, "total": 1500.0}
    # at 1.5 ms of CPU a step, each core gives at most 667 steps a second
    cores = os.cpu_count()
    assert out["processes_cpu_bound_real_time_factor"] == pytest.approx(cores / 1.5, abs=1e-3)
    assert out["processes_cpu_bound_of_floor"] == pytest.approx(cores / 1.5 / 1.5, abs=1e-3)
    # and 5 000 context switches a second are 10 a step
    assert out["processes_switches_per_step"] == {"plant": 10.0, "recorder": 5.0, "total": 15.0}
    assert out["shaped_floor_cpu_us_per_step"] == 600.0
    # each stand-in under its node's name, and each node's CPU a step less its stand-in's
    # (the fake graph measured only the plant and the recorder)
    assert out["shaped_floor_cpu_us_per_step_by_node"] == {
        "plant": 400.0, "reference": 50.0, "position_controller": 60.0, "attitude_controller": 40.0,
        "recorder": 50.0}
    assert out["processes_own_work_us_per_step"] == {"plant": 600.0, "recorder": 450.0}

    # the printed summary says the floor moved across the run
    pings = iter([3000.0, 1500.0])
    monkeypatch.setattr(pingpong, "two_process_round_trips", lambda seconds, cpus=None: next(pings))
    graph.bench_graph(types.SimpleNamespace(duration=2.0, no_floor=False, controller="lqr", sets=None,
                                            foxglove=None, realtime=None, repeat=1, json=False))
    text = capsys.readouterr().out
    assert "the mean of 3000 right before and 1500 right after the run over processes" in text
    assert "the ping-pong after it ran 0.50x the one before" in text
    assert "plant 50 % (1000 us a step)" in text
    assert f"CPU bound: at 1500 us of CPU a step, {cores} cores allow at most RTF {cores / 1.5:.2f}x" in text
    assert "context switches a step, separate processes" in text and "plant 10.0, recorder 5.0; together 15.0" in text
    # the graph's 1500 us of CPU a step against the 600 us that moving its messages costs
    assert ("CPU a step: 600 us to move the messages (the shaped floor), 1500 us in the graph: "
            "the nodes' own work 900 us (60% of it)") in text
    assert ("the nodes' own work a step (the graph's CPU a step less its stand-in's in the shaped floor): "
            "plant 600 us, recorder 450 us") in text
    # and which speed targets this measured: 0.5x and 0.33 of the floor miss; the composed
    # runs (2 s simulated in 4 s) miss 2.5x, and 0.5 / (2857 steps/s) = 0.17 of their floor
    assert ("targets: RTF over processes >= 1.5: missed (0.50); RTF composed >= 2.5: missed (0.50); "
            "processes / floor >= 0.7: missed (0.33); composed / floor >= 0.7: missed (0.17)") in text


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="placing processes apart needs two CPUs")
def test_bench_graph_places_its_floors_as_it_places_the_graph(monkeypatch):
    # With the node processes pinned, the ping-pong's two processes each get a CPU of their own
    # and each stand-in of the shaped floor its node's CPUs (stand-ins that log their calls).
    import types

    import fo_quad_sim.bench.graph as graph
    import fo_quad_sim.launch.bringup as bringup
    import fo_quad_sim.offline.analysis as analysis
    import fo_quad_sim.bench.ros.pingpong as pingpong

    a, b = sorted(os.sched_getaffinity(0))[:2]
    placed = []
    monkeypatch.setattr(bringup, "run_graph", lambda sc, *, bag, pin="auto", **kw: (
        placed.append(("graph", pin)), types.SimpleNamespace(error=None, wall_time=5.0))[1])
    monkeypatch.setattr(analysis, "read_run", lambda _bag: types.SimpleNamespace(plant_status={"wall_s": 4.0}))
    monkeypatch.setattr(graph, "SteppingCpu", lambda _logs: types.SimpleNamespace(
        on_start=None, result=lambda: None, switch_rates=lambda: None))
    monkeypatch.setattr(pingpong, "two_process_round_trips", lambda seconds, cpus=None: (
        placed.append(("ping-pong", cpus)), 3000.0)[1])
    monkeypatch.setattr(pingpong, "one_process_message_cost", lambda seconds: 50e-6)
    monkeypatch.setattr(pingpong, "graph_shaped_floor", lambda seconds, stats=None, cpus=None: (
        placed.append(("shaped", cpus)), 1200.0)[1])
    pin = f"plant={a},position_controller={a},recorder={b}"
    graph._bench_round(types.SimpleNamespace(duration=2.0, no_floor=False, pin=pin),
                       types.SimpleNamespace(control_dt=0.001))
    pair = (frozenset({a}), frozenset({b}))
    assert placed == [("ping-pong", pair), ("graph", pin), ("ping-pong", pair), ("graph", pin), ("graph", pin),
                      ("shaped", {"plant": {a}, "position": {a}, "recorder": {b}})]


def test_bench_graph_says_which_targets_each_round_met():
    from fo_quad_sim.bench.graph import _median_round, _targets

    rounds = [{"processes_real_time_factor": 1.6, "processes_of_floor": 0.65, "composed_real_time_factor": 2.4},
              {"processes_real_time_factor": 1.4, "processes_of_floor": 0.75, "composed_real_time_factor": 2.6},
              {"processes_real_time_factor": 1.5, "processes_of_floor": 0.71, "composed_real_time_factor": 3.0}]
    t = _targets(_median_round(rounds), rounds)
    assert t == {"processes_real_time_factor": {"target": 1.5, "value": 1.5, "met": True, "rounds_met": 2},
                 "composed_real_time_factor": {"target": 2.5, "value": 2.6, "met": True, "rounds_met": 2},
                 "processes_of_floor": {"target": 0.7, "value": 0.71, "met": True, "rounds_met": 2}}
