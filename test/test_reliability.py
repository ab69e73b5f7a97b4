"""Faults injected on purpose: dead nodes, Ctrl-C, a diverging run, two graphs at once."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from graph_helpers import kill_when_running

from fo_quad_sim.launch.bringup import run_graph
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.offline.analysis import analyze, read_run
from fo_quad_sim.run.runner import simulate

pytestmark = pytest.mark.ros


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize("victim", ["plant", "recorder", "reference"])
def test_any_node_killed(tmp_path, ros_domain, victim):
    logs = tmp_path / "logs"
    # (the plant's first progress line can come at step 100, before the recorder wrote its
    # first chunk, which it does every 0.5 s: the second comes a second of wall time later)
    hook = kill_when_running(victim, logs, lines=2 if victim == "recorder" else 1)
    res = run_graph(Scenario(controller="lqr", duration=60.0), bag=str(tmp_path / "bag"), domain=ros_domain,
                    timeout=2.0, log_dir=str(logs), on_start=hook)
    assert res.codes[victim] == -signal.SIGKILL
    assert f"{victim}: killed by SIGKILL" in res.error
    assert not any(_alive(pid) for pid in hook.pids.values()), "a child outlived the run"
    from fo_quad_sim.launch.bringup import stale_shm_files
    assert stale_shm_files() == [], "Fast DDS shared-memory files left behind"
    out = analyze(tmp_path / "bag")          # the bag up to that point is readable
    assert out["steps"] > 50
    if victim == "recorder":
        assert out["truncated"] and "last complete chunk" in out["warning"]
    if victim == "reference":
        # The position loop starves, so the plant's timeout names the topic that went silent.
        assert "lockstep timeout: no message on /cmd/thrust" in (logs / "plant.log").read_text()
        assert res.codes["plant"] == 1


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # as a background job of a non-interactive shell


@pytest.mark.parametrize("sig, inherited", [(signal.SIGINT, None), (signal.SIGTERM, None),
                                            (signal.SIGINT, _ignore_sigint)])
def test_signal_to_bringup_stops_children_and_finalizes_bag(tmp_path, ros_domain, sig, inherited):
    bag = tmp_path / "bag"
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    proc = subprocess.Popen([str(exe), "run", "--controller", "lqr", "--duration", "60", "--bag", str(bag),
                             "--logs", str(tmp_path / "logs")], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=inherited)
    plant_log = tmp_path / "logs" / "plant.log"
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and not (plant_log.exists() and "progress" in plant_log.read_text()):
        time.sleep(0.1)
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
    assert len(children) == 5
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert not any(_alive(int(c)) for c in children)
    assert (bag / "metadata.yaml").exists()
    run = read_run(bag)
    assert run.warning is None and len(run.t) > 50
    # 60 s over a few seconds' wall time is no real-time factor: the run stopped short
    assert "real-time factor n/a: the run did not reach its end" in out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_to_a_composed_run_stops_its_nodes_between_callbacks(tmp_path, ros_domain, sig):
    # One process, five nodes: the signal is noted and every node stops at its next timer, as in
    # a process of its own. It used to raise KeyboardInterrupt inside whichever callback ran
    # (a FATAL "Exception in 'timers' callback" from the recorder's bag writer, mid-chunk), and
    # the bag then said the plant had stopped "without a final status (killed?)".
    bag = tmp_path / "bag"
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    err_path = tmp_path / "stderr.txt"
    with open(err_path, "w") as err_file:
        proc = subprocess.Popen([str(exe), "run", "--compose", "--controller", "lqr", "--duration", "120",
                                 "--bag", str(bag)], env=env, stdout=subprocess.PIPE, stderr=err_file, text=True,
                                start_new_session=True)
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and "progress t=" not in err_path.read_text():
            time.sleep(0.05)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=120)
    err = err_path.read_text()
    name = signal.Signals(sig).name
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "Exception in" not in err, err
    assert "interrupted at t = " in err and f"({name})" in err, err
    assert "graph       interrupted" in out
    assert (bag / "metadata.yaml").exists()
    res = analyze(bag)
    assert res["interrupted"] and res["cause"].startswith("interrupted at t = ") and res["cause"].endswith(f"({name})")
    run = read_run(bag)
    assert run.warning is None and len(run.t) == res["steps"] > 500


def test_diverging_graph_run_exits_nonzero_with_cause(tmp_path, ros_domain):
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    bag = tmp_path / "bag"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    out = subprocess.run([str(exe), "run", "--controller", "lqr", "--tau", "0.13", "--duration", "30",
                          "--bag", str(bag), "--json"], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 3, out.stderr
    import json
    summary = json.loads(out.stdout)
    assert summary["stable"] is False and "beyond" in summary["cause"]
    assert (bag / "metadata.yaml").exists()
    log = simulate(Scenario(controller="lqr", tau=0.13))
    assert summary["steps"] == len(log.t)            # same failing step as in-process


def test_two_graphs_at_once_are_isolated(tmp_path):
    scs = [Scenario(controller="lqr", duration=1.0, payload=0.0), Scenario(controller="fopid", duration=1.0,
                                                                            payload=4.0, initial_yaw=np.pi)]
    results = [None, None]

    def go(i):
        results[i] = run_graph(scs[i], bag=str(tmp_path / f"bag{i}"))

    threads = [threading.Thread(target=go, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    for i in range(2):
        assert results[i].ok, results[i].error
        run = read_run(tmp_path / f"bag{i}")
        assert run.scenario["controller"] == scs[i].controller
        # Every step is recorded, from step 0 (the recorder is one of the graph's nodes, so the
        # plant waits for it), and is this graph's own: its commands equal its in-process run.
        assert {t: run.counts[t] for t in ("/odom", "/cmd/thrust", "/cmd/torque", "/reference")} == {
            "/odom": 1000, "/cmd/thrust": 1000, "/cmd/torque": 1000, "/reference": 100}   # 10 steps a segment
        log = simulate(scs[i])
        np.testing.assert_array_equal(np.rint(run.t / 1e-3).astype(int), np.arange(1000))
        np.testing.assert_array_equal(run.u, log.u[:1000])


def test_rejected_parameter_keeps_old_value(ros_domain):
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from fo_quad_control.ros.position import PositionControllerNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    node = ex = None
    try:
        node = PositionControllerNode(context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        for name, value, needle in (("controller", "mpc", "controller must be one of"),
                                    ("beta", 1.0, "beta must lie in (-1, 1)"),
                                    ("fopid.lam", 2.5, "out of range"),
                                    ("rbf_adfobc.variant", "wild",
                                     "variant must be one of ['paper', 'stable', 'predictor']"),
                                    ("lqr.q", [1.0, float("nan"), 2.0], "lqr.q[1] must be finite")):
            before = node.get_parameter(name).value
            res = node.set_parameters([Parameter(name, value=value)])[0]
            assert not res.successful and needle in res.reason, (name, res.reason)
            after = node.get_parameter(name).value
            if hasattr(before, "tolist") or isinstance(before, (list, tuple)):
                assert list(after) == list(before)
            else:
                assert after == before
        ok = node.set_parameters([Parameter("controller", value="fopid")])[0]
        assert ok.successful and node.get_parameter("controller").value == "fopid"
    finally:
        release_context(ctx, ex, [node])


def test_parameters_read_at_start_refuse_a_set_and_keep_their_value(ros_domain, tmp_path):
    # The reference and the recorder read their parameters once: a set must say so, not
    # report a change that never happens.  The timeouts are read when used: they take a set.
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from fo_quad_sim.ros.recorder import RecorderNode
    from fo_quad_sim.ros.reference import ReferenceNode

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    nodes = []
    try:
        nodes.append(ReferenceNode(context=ctx))
        nodes.append(RecorderNode(context=ctx, parameter_overrides=[Parameter("bag", value=str(tmp_path / "bag"))]))
        for node, name, value in ((nodes[0], "duration", 5.0), (nodes[0], "trajectory", "hover"),
                                  (nodes[0], "control_dt", 0.004), (nodes[1], "bag", str(tmp_path / "other")),
                                  (nodes[1], "compression", "none"), (nodes[1], "finish_grace", 1.0)):
            before = node.get_parameter(name).value
            res = node.set_parameters([Parameter(name, value=value)])[0]
            who = node.get_name()
            assert not res.successful and res.reason == f"{name} is fixed for a run; restart the {who} to change it"
            assert node.get_parameter(name).value == before
        for node in nodes:
            res = node.set_parameters([Parameter("startup_timeout", value=7.0)])[0]
            assert res.successful and node.get_parameter("startup_timeout").value == 7.0
            assert node._startup_timeout == 7.0   # what the node's own start-up check reads
    finally:
        for node in nodes:
            if hasattr(node, "close"):
                node.close()
        release_context(ctx, None, nodes)


def test_non_atomic_and_atomic_parameter_sets_apply_what_they_report(ros_domain):
    # set_parameters (non-atomic) calls the node's check once per parameter: each change must
    # build on the accepted ones before it, or the law would run without the earlier ones.
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from fo_quad_control.ros.position import PositionControllerNode
    from fo_quad_msgs.reference import RefSample

    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    node = ex = None
    try:
        node = PositionControllerNode(context=ctx, parameter_overrides=[Parameter("controller", value="lqr")])
        ref = RefSample((0.0, 4.0, 0.0), (2.0, 0.0, 0.2), (0.0, -1.0, 0.0), (0.0, 0.0, 0.0), 3.14159)
        x = [0.0] * 12
        res = node.set_parameters([Parameter("lqr.r", value=5.0), Parameter("lqr.q", value=[500.0, 10.0, 50.0])])
        assert all(r.successful for r in res)
        node.apply_pending(0.0, x, ref)
        assert node.law.cfg.r == 5.0 and tuple(node.law.cfg.q) == (500.0, 10.0, 50.0)
        assert node.get_parameter("lqr.r").value == 5.0
        res = node.set_parameters([Parameter("controller", value="fopid"), Parameter("fopid.kp", value=2.0)])
        assert all(r.successful for r in res)
        node.apply_pending(0.001, x, ref)
        assert node.law_name == "fopid" and node.law.cfg.kp == 2.0
        res = node.set_parameters_atomically([Parameter("controller", value="rbf_adfobc"),
                                              Parameter("rbf_adfobc.k_pos", value=3.0)])
        assert res.successful
        node.apply_pending(0.002, x, ref)
        assert node.law_name == "rbf_adfobc" and node.law.cfg.k_pos == 3.0 and node.law.cfg.variant == "predictor"
        # a rejected change in the middle of a non-atomic set leaves the accepted ones in force
        res = node.set_parameters([Parameter("rbf_adfobc.k_att", value=10.0),
                                   Parameter("rbf_adfobc.k_pos", value=-1.0)])
        assert res[0].successful and not res[1].successful and "k_pos" in res[1].reason
        node.apply_pending(0.003, x, ref)
        assert node.law.cfg.k_att == 10.0 and node.law.cfg.k_pos == 3.0
    finally:
        release_context(ctx, ex, [node])


def _tagged_pids(tag):
    import psutil

    pids = []
    for p in psutil.process_iter():
        try:
            if p.environ().get("FO_QUAD_TEST_TAG") == tag:
                pids.append(p.pid)
        except psutil.Error:
            pass
    return pids


def _alive(pid: int) -> bool:
    """Whether process ``pid`` may still hold descriptors: it exists and is not a zombie whose
    threads have all gone (a multi-threaded process's main thread turns zombie while its other
    threads, which share its descriptors, may still be exiting).
    """
    import psutil

    try:
        p = psutil.Process(pid)
        return p.status() != psutil.STATUS_ZOMBIE or p.num_threads() > 1
    except psutil.Error:
        return False


def test_a_killed_bringup_keeps_its_domain_until_its_nodes_leave(tmp_path):
    # The domain lease is an exclusive lock the node processes share: SIGKILL on `fo-quad run`
    # does not hand the domain to another graph while its nodes still use it.
    from fo_quad_sim.launch.bringup import DomainLease

    with DomainLease() as probe:
        dom = probe.domain
    tag = f"{os.getpid()}-{time.monotonic_ns()}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(dom), FO_QUAD_TEST_TAG=tag,
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    logs = tmp_path / "logs"
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    children = []
    parent = subprocess.Popen([str(exe), "run", "--controller", "lqr", "--duration", "120", "--bag",
                               str(tmp_path / "bag"), "--logs", str(logs)], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t_end = time.monotonic() + 90
        while time.monotonic() < t_end and not ((logs / "plant.log").exists()
                                                and "progress" in (logs / "plant.log").read_text()):
            time.sleep(0.1)
        assert "progress" in (logs / "plant.log").read_text()
        parent.kill()
        parent.wait()
        children[:] = [p for p in _tagged_pids(tag) if p != parent.pid]
        assert len(children) == 5, children
        with DomainLease(preferred=dom) as other:
            assert other.domain != dom          # still held by the nodes
    finally:
        for pid in _tagged_pids(tag):
            try:
                os.kill(pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        t_end = time.monotonic() + 30
        while _tagged_pids(tag) and time.monotonic() < t_end:
            time.sleep(0.1)
        for pid in _tagged_pids(tag):
            os.kill(pid, signal.SIGKILL)
    assert not _tagged_pids(tag)
    # A process whose environment is gone is not yet one whose files are closed: the kernel
    # releases its memory first, its descriptors (and so the lock) after.  Wait for each to be
    # reaped or a zombie (descriptors closed) before asking for the domain.
    t_end = time.monotonic() + 10
    while time.monotonic() < t_end and any(_alive(pid) for pid in children):
        time.sleep(0.05)
    with DomainLease(preferred=dom) as again:
        assert again.domain == dom              # free once they are gone


def test_a_paused_plant_resumes_without_blaming_the_others(tmp_path, ros_domain):
    # SIGSTOP on the plant for longer than its lockstep timeout, then SIGCONT: the plant sees
    # that it was the one paused, waits for the step's commands again, and the run completes.
    logs = tmp_path / "logs"

    def hook(procs):
        def later():
            log = logs / "plant.log"
            t_end = time.monotonic() + 60
            while time.monotonic() < t_end and not (log.exists() and "progress" in log.read_text()):
                time.sleep(0.05)
            procs["plant"].send_signal(signal.SIGSTOP)
            time.sleep(4.5)
            procs["plant"].send_signal(signal.SIGCONT)
        threading.Thread(target=later, daemon=True).start()

    sc = Scenario(controller="lqr", duration=4.0)
    res = run_graph(sc, bag=str(tmp_path / "bag"), domain=ros_domain, timeout=3.0, log_dir=str(logs),
                    on_start=hook)
    assert res.ok, res.error
    text = (logs / "plant.log").read_text()
    assert "the plant was paused for" in text and "lockstep timeout" not in text
    out = analyze(tmp_path / "bag")
    assert out["stable"] and out["steps"] == 4000 and "warning" not in out


@pytest.mark.skipif(__import__("shutil").which("gdb") is None, reason="needs gdb")
def test_the_teardown_guards_cover_the_dds_participant_destruction(ros_domain):
    # rcl finalizes a node, and so destroys its DDS participant, only once the executor
    # releases the node's handles.  That destruction can deadlock inside Fast DDS (a
    # controller stuck in DomainParticipant::set_listener, a discovery thread waiting on its
    # lock).  So it must happen while the teardown's exit guards are armed, not after they are
    # cancelled (not when run_node returns and frees the executor).
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    out = subprocess.run(
        ["gdb", "-batch", "-nx", "-ex", "set breakpoint pending on", "-ex", "set pagination off",
         "-ex", "break rmw_fastrtps_shared_cpp::destroy_participant",
         "-ex", "break faulthandler_cancel_dump_traceback_later_py",
         "-ex", "run", "-ex", "continue", "-ex", "continue", "-ex", "continue",
         "--args", sys.executable, "-m", "fo_quad_sim.ros.reference", "--ros-args", "-p", "startup_timeout:=0.5"],
        capture_output=True, text=True, timeout=120, env=env)
    hits = [("participant" if "destroy_participant" in ln else "guards off")
            for ln in out.stdout.splitlines() if " hit Breakpoint " in ln]
    assert "participant" in hits and "guards off" in hits, out.stdout[-3000:]
    assert hits.index("participant") < hits.index("guards off"), hits


def test_the_teardown_exit_guard_keeps_the_code_while_a_c_call_holds_the_interpreter_lock():
    # The livelock the guard is for holds the interpreter lock: a Python timer could not run,
    # and faulthandler's own exit says 1.  ctypes.PyDLL keeps the lock through libc's sleep.
    held = ("from fo_quad_msgs.ros.exits import exit_later; import ctypes; "
            "exit_later(0.5, 7); ctypes.PyDLL(None).sleep(30)")
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-c", held], capture_output=True, text=True, timeout=60)
    assert out.returncode == 7, out.stderr
    assert time.monotonic() - t0 < 20
    cancelled = ("from fo_quad_msgs.ros.exits import exit_later; import time; "
                 "g = exit_later(0.3, 7); g.cancel(); time.sleep(0.8)")
    assert subprocess.run([sys.executable, "-c", cancelled], timeout=60).returncode == 0


@pytest.mark.parametrize("ending", ["its own signal", "another node stopped", "an error"])
def test_a_plant_whose_run_is_stopped_waits_only_the_stop_window(ros_domain, ending):
    # Ctrl-C on any node ends the graph within 2 s.  A plant whose run ends by a stop (its
    # own Ctrl-C, or another node's) waits at most FLUSH_AT_STOP for its last messages to be
    # taken, as every stopped node does; with the generic 2 s flush its teardown came after
    # the 2 s.  A run that fails keeps the generic 2 s.
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from fo_quad_msgs.ros.readiness import FLUSH_AT_STOP
    from fo_quad_msgs.ros.runtime import release_context
    from fo_quad_sim.ros.plant import PlantNode

    assert FLUSH_AT_STOP <= 1.5
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    node = None
    try:
        node = PlantNode(context=ctx, parameter_overrides=[Parameter("duration", value=1.0)])
        t = time.monotonic()
        if ending == "its own signal":
            node.on_stop("SIGINT")
        elif ending == "another node stopped":
            node.on_peer_status("reference", {"state": "stopped", "reason": "SIGINT"})
        else:
            node._fail("test: an error", 1)
        end = node._flush[0]   # when the flush gives up waiting
        assert node.finished   # (no subscriber here: nothing to wait for)
    finally:
        release_context(ctx, None, [node] if node is not None else [])
    assert end - t == pytest.approx(2.0 if ending == "an error" else FLUSH_AT_STOP, abs=0.1)


@pytest.mark.skipif(__import__("shutil").which("gdb") is None, reason="needs gdb")
def test_an_in_process_teardown_is_guarded_while_it_destroys_the_dds_participant(ros_domain):
    # release_context (a composed graph, fo-quad swap and replay, the floors) destroys the
    # context's DDS participant, where Fast DDS can deadlock holding the interpreter lock: the
    # guards (a stack dump, then an exit that needs no interpreter lock) must be armed before
    # that destruction and cancelled only after it.
    script = ("import rclpy\n"
              "from rclpy.context import Context\n"
              "from std_msgs.msg import String\n"
              "from fo_quad_msgs.ros.runtime import make_executor, release_context\n"
              "from fo_quad_msgs.ros.environment import prepare_environment\n"
              "prepare_environment()\n"
              "ctx = Context(); rclpy.init(context=ctx)\n"
              "node = rclpy.create_node('fo_quad_release_probe', context=ctx)\n"
              "pub = node.create_publisher(String, 'probe', 10)\n"
              "sub = node.create_subscription(String, 'probe', lambda m: None, 10)\n"
              "ex = make_executor(context=ctx); ex.add_node(node)\n"
              "for _ in range(5):\n"
              "    ex.spin_once(timeout_sec=0.01)\n"
              "release_context(ctx, ex, [node])\n")
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    out = subprocess.run(
        ["gdb", "-batch", "-nx", "-ex", "set breakpoint pending on", "-ex", "set pagination off",
         "-ex", "break timer_settime", "-ex", "break rmw_fastrtps_shared_cpp::destroy_participant",
         "-ex", "break timer_delete",
         "-ex", "run"] + ["-ex", "continue"] * 8 + ["--args", sys.executable, "-c", script],
        capture_output=True, text=True, timeout=120, env=env)
    hits = []
    for ln in out.stdout.splitlines():
        if " hit Breakpoint " in ln:
            hits.append("participant" if "destroy_participant" in ln else
                        "armed" if "timer_settime" in ln else "disarmed" if "timer_delete" in ln else ln)
    assert "participant" in hits and "armed" in hits and "disarmed" in hits, out.stdout[-3000:]
    assert hits.index("armed") < hits.index("participant") < hits.index("disarmed"), hits
    assert hits.count("armed") == 1, hits   # nothing else here sets a POSIX timer


def test_an_in_process_teardown_that_hangs_ends_the_process_with_the_stacks(ros_domain):
    # A teardown stuck in a C call that keeps the interpreter lock (ctypes.PyDLL keeps it
    # through libc's sleep), with the guards shortened: the stacks, then exit 70, not a wait.
    script = ("import ctypes, rclpy\n"
              "from rclpy.context import Context\n"
              "import fo_quad_msgs.ros.runtime as n\n"
              "n.RELEASE_S, n.RELEASE_DUMP_S = 2.0, 1.0\n"
              "n.prepare_environment()\n"
              "ctx = Context(); rclpy.init(context=ctx)\n"
              "node = rclpy.create_node('fo_quad_hang_probe', context=ctx)\n"
              "node.destroy_node = lambda: ctypes.PyDLL(None).sleep(30)\n"
              "n.release_context(ctx, None, [node])\n")
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 70, out.stderr[-2000:]
    assert time.monotonic() - t0 < 20
    assert "in release_context" in out.stderr and "in <lambda>" in out.stderr, out.stderr[-2000:]
