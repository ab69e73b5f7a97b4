"""The graph as a ROS user starts it: the five lib/fo_quad executables by hand (what
``ros2 run fo_quad <node>`` execs), then Ctrl-C on one of them ends the whole graph."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fo_quad_sim.offline.analysis import analyze, read_run

pytestmark = pytest.mark.ros

LIB = Path(sys.prefix) / "lib" / "fo_quad"
NODES = ("recorder", "reference", "position_controller", "attitude_controller", "plant")
GRAPH = "graph_nodes:=[" + ",".join(NODES) + "]"


def _start(tmp_path, order, duration=60.0, graph=GRAPH, pause=0.0, law="lqr"):
    procs, logs = {}, {}
    for name in order:
        args = [str(LIB / name), "--ros-args"] + (["-p", f"controller:={law}"] if law else []) \
            + (["-p", graph] if graph else [])
        if name in ("plant", "reference"):
            args += ["-p", f"duration:={duration}"]
        if name == "recorder":
            args += ["-p", f"bag:={tmp_path / 'bag'}"]
        _launch(procs, logs, name, args, tmp_path / f"{name}.log")
        time.sleep(pause)
    return procs, logs


def _launch(procs, logs, key, args, log):
    """Start one executable with its output in ``log``, as its own session (Ctrl-C goes to it alone)."""
    logs[key] = log
    procs[key] = subprocess.Popen(args, stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True)


def _wait_running(logs, timeout=60.0, after=0):
    """Wait for the plant's first progress line (with ``after``: for more than that many)."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if logs["plant"].read_text().count("progress") > after:
            return
        time.sleep(0.05)
    raise AssertionError("the plant never made progress:\n" + logs["plant"].read_text())


def _niceness(pid):
    """The nice value of a running process."""
    import psutil

    return psutil.Process(pid).nice()


def _wait_all(procs, logs, timeout):
    """Wait for every process; one still running at ``timeout`` fails the test with its
    threads' stacks (SIGUSR1) and every node's log, so a hang says where it hangs."""
    t_end = time.monotonic() + timeout
    try:
        for p in procs.values():
            p.wait(timeout=max(0.1, t_end - time.monotonic()))
    except subprocess.TimeoutExpired:
        hung = [n for n, p in procs.items() if p.poll() is None]
        for n in hung:
            procs[n].send_signal(signal.SIGUSR1)
        time.sleep(2.0)
        text = "\n".join(f"--- {n}.log ---\n{logs[n].read_text()[-6000:]}" for n in procs)
        text += "".join(f"\n--- {n}: native stacks ---\n{_native_stacks(procs[n].pid)}" for n in hung)
        raise AssertionError(f"still running after {timeout} s: {hung}\n{text}") from None


def _native_stacks(pid):
    """Every thread's C stack of process ``pid`` (gdb, where the machine has it): a node hung
    in a C call holding a lock shows which one."""
    import shutil

    if shutil.which("gdb") is None:
        return "(no gdb on this machine)"
    try:
        out = subprocess.run(["gdb", "-p", str(pid), "-batch", "-nx", "-ex", "thread apply all bt 25"],
                             capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        return "(gdb timed out)"
    import re

    # "#3  0x... in func (args...) at file.c:12" -> "#3 func at file.c:12": the frames, short
    frame = re.compile(r"^#(\d+)\s+(?:0x[0-9a-f]+ in )?(\S+).*?((?: at | from )\S+)?$")
    lines = [ln.split(" (LWP")[0] if ln.startswith("Thread ") else frame.sub(r"#\1 \2\3", ln)
             for ln in out.stdout.splitlines() if ln.startswith(("Thread ", "#"))]
    return "\n".join(lines)[-12000:]


def _stop_all(procs):
    for p in procs.values():
        if p.poll() is None:
            p.kill()
            p.wait()


@pytest.mark.parametrize("victim, cause", [
    ("plant", "interrupted at t = "),
    ("position_controller", "position_controller stopped (SIGINT) at t = "),
    ("recorder", "recorder stopped (SIGINT) at t = "),
])
def test_ctrl_c_on_any_node_ends_the_graph_and_closes_the_bag(tmp_path, ros_domain, victim, cause):
    procs, logs = _start(tmp_path, NODES)
    try:
        _wait_running(logs)
        t0 = time.monotonic()
        procs[victim].send_signal(signal.SIGINT)
        # The whole graph, the recorder with its bag closed, is gone within 2 s.
        gone = {}
        while len(gone) < len(procs) and time.monotonic() - t0 < 30:
            for n, p in procs.items():
                if n not in gone and p.poll() is not None:
                    gone[n] = time.monotonic() - t0
            time.sleep(0.01)
        late = sorted(n for n in procs if gone.get(n, 99.0) >= 2.0)
        elapsed = max(gone.values(), default=99.0)
    finally:
        _stop_all(procs)
    codes = {n: p.returncode for n, p in procs.items()}
    assert codes[victim] == 128 + signal.SIGINT
    assert all(c >= 0 for c in codes.values()), codes          # nobody killed, nobody crashed
    assert not any("Traceback" in log.read_text() for log in logs.values())
    assert not late and elapsed < 2.0, (f"still running 2 s after the signal: {late}; exits after "
                                        f"{ {n: round(t, 2) for n, t in gone.items()} } s\n"
                                        + "".join(f"--- {n}.log ---\n{logs[n].read_text()[-3000:]}" for n in late))
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    out = analyze(tmp_path / "bag")
    assert out["interrupted"] is True and out["stable"] is True
    assert out["cause"].startswith(cause)
    assert out["rmse"] is not None
    expected = read_run(tmp_path / "bag").plant_status["steps"]
    # Every node stays until the recorder has taken its last message (what a leaving writer
    # left unread would be lost), so the bag holds every step the plant ran; the step it stopped
    # at may be in the bag whole too (its commands were computed) though the plant never applied them.
    assert expected > 100
    assert expected <= out["steps"] <= expected + 1
    assert "warning" not in out
    assert "short of" not in logs["recorder"].read_text()
    # a node's last log lines survive its exit (they go through C's stdio, flushed before it)
    assert "bag written" in logs["recorder"].read_text()
    last_words = {"plant": "interrupted at t = ", "position_controller": "SIGINT: stopping",
                  "recorder": "SIGINT: closing the bag after the plant's last status"}
    assert last_words[victim] in logs[victim].read_text()


def test_node_help_prints_usage_and_starts_nothing():
    out = subprocess.run([str(LIB / "plant"), "--help"], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ))
    assert out.returncode == 0
    assert out.stdout.startswith("usage: ros2 run fo_quad plant [--ros-args")
    assert "integrates Eq. 11" in out.stdout


@pytest.mark.parametrize("node, param, says", [
    ("reference", "startup_timeout:=-5", "expecting type 'DOUBLE'"),
    ("reference", "segment:=0", "Parameter segment out of range. Min: 1"),
    # the segments must reach past the plant's next progress status (every 0.05 s)
    ("reference", "lookahead:=0.05", "lookahead out of range Min: 0.1"),
    ("plant", "startup_timeout:=-5.0", "startup_timeout out of range Min: 0.0"),
])
def test_a_bad_parameter_value_ends_the_node_with_the_reason(tmp_path, ros_domain, node, param, says):
    out = subprocess.run([str(LIB / node), "--ros-args", "-p", param], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 2
    assert f"{node}: bad parameter: " in out.stderr + out.stdout and says in out.stderr + out.stdout
    assert "Traceback" not in out.stderr


def test_a_parameter_the_node_does_not_have_is_named_at_start(tmp_path, ros_domain):
    # rclpy ignores such an override without a word: -p duraton:=5 would run the default 30 s
    out = subprocess.run([str(LIB / "reference"), "--ros-args", "-p", "duraton:=5.0", "-p", "zzz:=1",
                          "-p", "startup_timeout:=0.5"], capture_output=True, text=True, timeout=60)
    text = out.stdout + out.stderr
    assert out.returncode == 1 and "startup timeout after 0.5 s" in text
    assert "parameter 'duraton' given at start is ignored: reference has no such parameter " \
           "(did you mean 'duration'?)" in text
    assert "parameter 'zzz' given at start is ignored" in text and "`ros2 param list /reference` lists the" in text
    assert "'startup_timeout' given" not in text


def test_a_lone_node_gives_up_naming_what_it_waited_for(tmp_path, ros_domain):
    log = tmp_path / "position_controller.log"
    t0 = time.monotonic()
    out = subprocess.run([str(LIB / "position_controller"), "--ros-args", "-p", "startup_timeout:=1.0"],
                         stdout=open(log, "w"), stderr=subprocess.STDOUT, timeout=60)
    assert out.returncode == 1 and time.monotonic() - t0 < 30
    text = log.read_text()
    assert "startup timeout after 1 s: waited for" in text
    assert "odom (no publisher yet)" in text and "reference (no publisher yet)" in text
    assert "the plant (/status/plant: nothing heard)" in text


def test_a_node_writes_its_stacks_on_sigusr1_and_carries_on(tmp_path, ros_domain):
    # What the bringup sends a node that does not exit before it kills it: the node's threads'
    # stacks go to its log (from a handler that needs no interpreter lock), and it runs on.
    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from fo_quad_msgs.ros.qos import profile

    log = tmp_path / "reference.log"
    p = subprocess.Popen([str(LIB / "reference"), "--ros-args", "-p", "startup_timeout:=4.0"],
                         stdout=open(log, "w"), stderr=subprocess.STDOUT)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    node = ex = None
    try:
        node = rclpy.create_node("fo_quad_test_client", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        heard = []
        node.create_subscription(String, "status/reference", heard.append, profile("latched"))
        t_end = time.monotonic() + 60
        while not heard and time.monotonic() < t_end:   # its status is out: it is spinning
            ex.spin_once(timeout_sec=0.1)
        assert heard
        # its status goes out from its constructor, a little before it spins: a dump taken in
        # between shows the constructor, so it is asked again until a dump shows it spinning
        for _ in range(20):
            p.send_signal(signal.SIGUSR1)
            time.sleep(0.15)
            if " in spin\n" in log.read_text():
                break
        assert p.wait(timeout=60) == 1          # it went on, to its own startup timeout
    finally:
        release_context(ctx, ex, [node])
        _stop_all({"reference": p})
    text = log.read_text()
    # (the signal may land on a DDS thread, and then no Python thread is the "Current" one)
    assert "(most recent call first)" in text and " in spin\n" in text and " in watch\n" in text, text
    assert "startup timeout after 4 s" in text


@pytest.mark.parametrize("who", ["reference", "recorder"])
def test_a_plant_that_stops_stepping_but_stays_on_the_graph_is_given_up_on(tmp_path, ros_domain, who):
    # A plant hung in a C call keeps its DDS participant, so it never leaves the graph, and
    # sends nothing more.  Stand-in: a node of this test named plant that starts a run and
    # steps slowly (every 0.5 s: no stall), then stops stepping while staying on the graph.
    import json

    import rclpy

    from fo_quad_msgs.ros.runtime import release_context
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from fo_quad_msgs.ros.qos import profile

    log = tmp_path / f"{who}.log"
    args = [str(LIB / who), "--ros-args", "-p", f"graph_nodes:=[plant,{who}]", "-p", "stall_timeout:=2.0"]
    if who == "recorder":
        args += ["-p", f"bag:={tmp_path / 'bag'}"]
    p = subprocess.Popen(args, stdout=open(log, "w"), stderr=subprocess.STDOUT)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    node = ex = None
    try:
        node = rclpy.create_node("plant", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        status = node.create_publisher(String, "status/plant", profile("latched"))
        odom = node.create_publisher(Odometry, "odom", profile("control"))
        sent = []   # transient-local, as the position loop's: it gets the segments sent before it matched
        node.create_subscription(MultiDOFJointTrajectory, "reference", sent.append, profile("trajectory"))
        heard = []
        node.create_subscription(String, f"status/{who}", lambda m: heard.append(json.loads(m.data)),
                                 profile("latched"))

        def up():   # the reference says ready; the recorder (waiting for streams no one sends) is matched
            return any(st.get("ready") for st in heard) if who == "reference" else \
                bool(heard) and odom.get_subscription_count() > 0

        t_end = time.monotonic() + 60
        while not up() and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
        assert up(), log.read_text()
        status.publish(String(data=json.dumps({"node": "plant", "state": "running", "ready": True})))
        for k in range(7):                      # 3 s of slow steps: longer than stall_timeout in all
            msg = Odometry()
            msg.header.stamp.nanosec = k * 1_000_000
            odom.publish(msg)
            if k:   # the plant's progress status, as every 50 steps of a run: the reference's clock
                status.publish(String(data=json.dumps({"node": "plant", "state": "running", "ready": True,
                                                       "steps": 50 * k, "t": 0.05 * k})))
            t_last = time.monotonic()
            t_next = time.monotonic() + 0.5
            while time.monotonic() < t_next:
                ex.spin_once(timeout_sec=0.05)
        assert p.poll() is None, log.read_text()   # a slow plant is not a stuck one
        t_stuck = time.monotonic()
        while p.poll() is None and time.monotonic() < t_stuck + 60:
            ex.spin_once(timeout_sec=0.05)
        waited = time.monotonic() - t_last     # since the last step it could have seen
        assert p.returncode == 1, log.read_text()
    finally:
        release_context(ctx, ex, [node])
        _stop_all({who: p})
    text = log.read_text()
    assert "the plant has not stepped for " in text and "(stall_timeout 2 s)" in text
    assert "though it is still on the graph" in text
    assert 2.0 <= waited < 30.0
    if who == "reference":
        # It answered each progress: segments of 10 ms up to 0.25 s (its lookahead) past the
        # plant's last t (0.30 s), plus the step it reaches into: 0 .. 0.56 s in 56 segments.
        stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in sent]
        assert stamps == [i * 10_000_000 for i in range(56)]
        assert all(len(m.points) == 10 for m in sent)
    else:
        # the bag is closed (metadata.yaml) and holds the steps it took before the plant stuck
        from rosbags.rosbag2 import Reader

        assert "closing the bag" in text and "bag written" in text
        with Reader(tmp_path / "bag") as r:
            odoms = [c for c in r.connections if c.topic == "/odom"]
            stamps = [t for _c, t, _raw in r.messages(connections=odoms)]
        assert 1 <= len(stamps) <= 7 and stamps[-1] == 6_000_000, stamps


@pytest.mark.parametrize("order", [
    NODES,
    ("position_controller", "attitude_controller", "recorder", "reference", "plant"),
    # the plant before a controller and the reference last: this order stalled at t = 0 in
    # one of three runs while the reference sent step 0 only once
    ("position_controller", "recorder", "plant", "attitude_controller", "reference"),
    ("plant", "reference", "recorder", "attitude_controller", "position_controller"),
])
def test_default_parameters_and_the_recorder_hears_every_step(tmp_path, ros_domain, order):
    # Every node with its defaults (the law too: our RBF-ADFOBC variant), no graph_nodes
    # anywhere: the recorder is found on its status topic and waited for.
    procs, logs = _start(tmp_path, order, duration=2.0, graph=None, pause=0.5, law=None)
    try:
        t_end = time.monotonic() + 60
        while "starting:" not in logs["plant"].read_text() and time.monotonic() < t_end:
            time.sleep(0.02)
        nice = {n: _niceness(p.pid) for n, p in procs.items()}
        _wait_all(procs, logs, 120)
    finally:
        _stop_all(procs)
    assert {n: p.returncode for n, p in procs.items()} == {n: 0 for n in order}
    # lockstep: every node at the priority it was started with (this session's)
    assert nice == {n: os.nice(0) for n in order}
    assert "recorder found in the graph" in logs["plant"].read_text()
    run = read_run(tmp_path / "bag")
    assert run.plant_status["state"] == "done" and len(run.t) == 2000
    for topic in ("/clock", "/odom", "/cmd/thrust", "/cmd/attitude", "/cmd/torque",
                  "/diagnostics/position", "/diagnostics/attitude"):
        assert run.counts[topic] == 2000, topic
    assert run.counts["/reference"] == 200   # segments of 10 steps
    assert "warning" not in analyze(tmp_path / "bag")


def _start_recorder_late(tmp_path, duration):
    """The graph with defaults but the recorder, then the recorder once the run is on."""
    procs, logs = _start(tmp_path, NODES[1:], duration=duration, graph=None)
    try:
        _wait_running(logs)
        late, late_logs = _start(tmp_path, ("recorder",), graph=None)
    except BaseException:
        _stop_all(procs)
        raise
    procs.update(late)
    logs.update(late_logs)
    return procs, logs


def test_a_plant_without_graph_nodes_holds_the_start_for_a_recorder_still_coming_up(tmp_path, ros_domain):
    # No graph_nodes anywhere: the reference, both loops and the plant, then the recorder only
    # once the plant says it is holding the start (as when a script starts the five together
    # and the recorder is the slowest to come up).  Within its join_window the plant takes the
    # recorder in, so the bag holds every step.  (The window is 2 s by default; 10 s here,
    # so that a slow machine cannot close it before the recorder is up.)
    procs, logs = _start(tmp_path, NODES[1:4], duration=1.0, graph=None)
    try:
        _launch(procs, logs, "plant", [str(LIB / "plant"), "--ros-args", "-p",
                                       "duration:=1.0", "-p", "join_window:=10.0"], tmp_path / "plant.log")
        t_end = time.monotonic() + 60
        while "the graph is ready; starting in" not in logs["plant"].read_text():
            assert time.monotonic() < t_end and procs["plant"].poll() is None, logs["plant"].read_text()
            time.sleep(0.02)
        assert "starting:" not in logs["plant"].read_text()
        rec, rec_logs = _start(tmp_path, ("recorder",), graph=None)
        procs.update(rec)
        logs.update(rec_logs)
        _wait_all(procs, logs, 120)
    finally:
        _stop_all(procs)
    assert {n: p.returncode for n, p in procs.items()} == {n: 0 for n in procs}
    assert "recorder found in the graph" in logs["plant"].read_text()
    assert "joined the run late" not in logs["recorder"].read_text()
    run = read_run(tmp_path / "bag")
    assert run.plant_status["state"] == "done" and len(run.t) == 1000 and run.t[0] == 0.0
    assert run.counts["/odom"] == run.counts["/cmd/torque"] == 1000 and run.counts["/reference"] == 100


def test_a_recorder_started_late_says_what_it_missed(tmp_path, ros_domain):
    # 15 s simulated: a short run can end, on a loaded machine, before the late recorder's
    # readers have matched any writer but the plant's /clock.
    procs, logs = _start_recorder_late(tmp_path, duration=15.0)
    try:
        _wait_all(procs, logs, 120)
    finally:
        _stop_all(procs)
    out = analyze(tmp_path / "bag")
    run = read_run(tmp_path / "bag")
    first = int(round(run.t[0] / 1e-3))
    assert first > 0 and len(run.t) == 15000 - first
    assert f"the first {first} control steps were not recorded" in out["warning"]
    assert f"{first} of 15000 control steps are missing" in out["warning"]
    assert out["rmse"] is not None
    # what it missed at the start it does not wait for at the end
    assert "joined the run late" in logs["recorder"].read_text()
    assert "short of" not in logs["recorder"].read_text()


def test_ctrl_c_on_the_plant_with_a_late_recorder_ends_the_graph_within_2_s(tmp_path, ros_domain):
    # A recorder that joins after the start never gets the first steps: the nodes, which
    # stay until it has taken their last messages, must not wait out its finish_grace.
    procs, logs = _start_recorder_late(tmp_path, duration=60.0)
    try:
        t_end = time.monotonic() + 60
        while not (tmp_path / "bag").exists() and time.monotonic() < t_end:   # the recorder is up
            time.sleep(0.05)
        _wait_running(logs, after=logs["plant"].read_text().count("progress") + 1)   # and recording
        t0 = time.monotonic()
        procs["plant"].send_signal(signal.SIGINT)
        _wait_all(procs, logs, 30)
        elapsed = time.monotonic() - t0
    finally:
        _stop_all(procs)
    assert {n: p.returncode for n, p in procs.items()} == {**{n: 0 for n in procs}, "plant": 128 + signal.SIGINT}
    assert elapsed < 2.0, f"the graph took {elapsed:.2f} s to stop"
    text = logs["recorder"].read_text()
    assert "joined the run late" in text and "short of" not in text
    out = analyze(tmp_path / "bag")
    run = read_run(tmp_path / "bag")
    first = int(round(run.t[0] / 1e-3))
    assert out["interrupted"] is True and out["cause"].startswith("interrupted at t = ")
    assert first > 0 and f"the first {first} control steps were not recorded" in out["warning"]
    # every step from the one it joined at to the last the plant ran is in the bag
    assert run.plant_status["steps"] - first <= len(run.t) <= run.plant_status["steps"] - first + 1


def test_use_sim_time_on_every_node(tmp_path, ros_domain):
    # Nodes that follow /clock (the plant's sim time) still start, run and stop: their own
    # timers are on the steady clock, the run's time comes from the message stamps.
    procs, logs = {}, {}
    for name in NODES:
        # every node names the five (started at once, a recorder not yet heard of would join late)
        args = [str(LIB / name), "--ros-args", "-p", "use_sim_time:=true", "-p", GRAPH]
        if name in ("plant", "reference"):
            args += ["-p", "duration:=1.0"]
        if name == "recorder":
            args += ["-p", f"bag:={tmp_path / 'bag'}"]
        _launch(procs, logs, name, args, tmp_path / f"{name}.log")
    try:
        _wait_all(procs, logs, 120)
    finally:
        _stop_all(procs)
    assert {n: p.returncode for n, p in procs.items()} == {n: 0 for n in NODES}
    run = read_run(tmp_path / "bag")
    assert run.plant_status["state"] == "done" and len(run.t) == 1000
    assert run.counts["/clock"] == 1000 and run.counts["/cmd/torque"] == 1000


def test_two_vehicles_in_one_domain_each_equal_their_in_process_run(tmp_path, ros_domain):
    # Two graphs, namespaces /uav1 and /uav2, started by hand and interleaved in one domain.
    # Each vehicle's time is its own plant's odometry; neither plant in a namespace publishes
    # the global /clock.  Each bag must equal its own in-process run.  Ten processes start at
    # once on two cores, so each plant names its five nodes: a recorder it has not yet heard
    # of when the others are ready would join late, as the README says (the late-recorder test
    # covers that case).
    import numpy as np

    from fo_quad_msgs.codec import encode_state
    from fo_quad_sim.model.scenario import Scenario
    from fo_quad_sim.run.runner import simulate

    vehicles = {
        "uav1": (Scenario(duration=1.0, payload=2.0, tau=0.05), []),
        "uav2": (Scenario(controller="lqr", duration=1.0, payload=4.0, tau=0.10), ["-p", "controller:=lqr"]),
    }
    procs, logs = {}, {}
    for name in NODES:
        for ns, (sc, law) in vehicles.items():
            args = [str(LIB / name), "--ros-args", "-r", f"__ns:=/{ns}", "-p", GRAPH]
            if name in ("position_controller", "attitude_controller"):
                args += law
            if name == "plant":
                args += ["-p", f"payload:={sc.payload}", "-p", f"tau:={sc.tau}"]
            if name in ("plant", "reference"):
                args += ["-p", f"duration:={sc.duration}"]
            if name == "reference" and ns == "uav2":
                # segments of another length (the position loop decodes them; the last is
                # shorter: 1000 steps = 142 * 7 + 6) reaching further ahead
                args += ["-p", "segment:=7", "-p", "lookahead:=1.5"]
            if name == "recorder":
                args += ["-p", f"bag:={tmp_path / ns}"]
            _launch(procs, logs, f"{ns}/{name}", args, tmp_path / f"{ns}_{name}.log")
    try:
        _wait_all(procs, logs, 150)
    finally:
        _stop_all(procs)
    assert {n: p.returncode for n, p in procs.items()} == {n: 0 for n in procs}
    results = {}
    for ns, (sc, _) in vehicles.items():
        run = read_run(tmp_path / ns)
        log = simulate(sc)
        assert run.plant_status["state"] == "done" and len(run.t) == len(log.t) == 1000
        assert "/clock" not in run.counts and run.counts[f"/{ns}/odom"] == 1000
        assert run.counts[f"/{ns}/reference"] == {"uav1": 100, "uav2": 143}[ns]
        np.testing.assert_allclose(run.odom, np.array([encode_state(x) for x in log.x]), atol=1e-9, rtol=0)
        np.testing.assert_allclose(run.u, log.u, atol=1e-9, rtol=0)
        results[ns] = analyze(tmp_path / ns)["rmse"]
        assert results[ns] == pytest.approx(log.summary()["rmse"], abs=1e-9)
    assert results["uav1"] != results["uav2"]


def test_a_killed_plant_ends_the_hand_started_graph_and_the_bag_is_closed(tmp_path, ros_domain):
    # SIGKILL: the plant says nothing.  The recorder sees it leave the graph, closes the bag
    # after finish_grace (5 s) of silence and exits 1; the other nodes leave too.
    procs, logs = _start(tmp_path, NODES)
    try:
        _wait_running(logs)
        procs["plant"].kill()
        t0 = time.monotonic()
        for p in procs.values():
            p.wait(timeout=max(0.1, t0 + 40.0 - time.monotonic()))
    finally:
        _stop_all(procs)
    codes = {n: p.returncode for n, p in procs.items()}
    assert codes["plant"] == -signal.SIGKILL
    assert codes["recorder"] == 1, codes
    assert "the plant left the graph without a final status" in logs["recorder"].read_text()
    assert (tmp_path / "bag" / "metadata.yaml").exists()
    out = analyze(tmp_path / "bag")
    assert out["steps"] > 100 and out["interrupted"] is True and out["rmse"] is not None
    assert out["cause"].startswith("interrupted at t = ") and "without a final status" in out["cause"]


def test_a_hand_started_node_takes_the_shipped_profile_unless_one_is_named(tmp_path):
    import xml.etree.ElementTree as ET

    code = ("import os; from fo_quad_msgs.ros.environment import prepare_environment; prepare_environment(); "
            "print(os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE'), os.environ.get('FASTDDS_DEFAULT_PROFILES_FILE'))")
    base = {k: v for k, v in os.environ.items() if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE",
                                                              "FASTDDS_DEFAULT_PROFILES_FILE")}
    out = subprocess.run([sys.executable, "-c", code], env=base, cwd=tmp_path, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == out[1] == str(Path(sys.prefix) / "share" / "fo_quad" / "config" / "fastdds_loopback.xml")
    # its writers ask for acknowledgements every 50 ms (Fast DDS's default is every 3 s)
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    hb = ET.parse(out[0]).getroot().find(".//f:data_writer[@is_default_profile='true']/f:times/f:heartbeatPeriod", ns)
    assert (int(hb.find("f:sec", ns).text), int(hb.find("f:nanosec", ns).text)) == (0, 50_000_000)
    mine = tmp_path / "mine.xml"
    out = subprocess.run([sys.executable, "-c", code], env=dict(base, FASTRTPS_DEFAULT_PROFILES_FILE=str(mine)),
                         cwd=tmp_path, capture_output=True, text=True, check=True).stdout.split()
    assert out == [str(mine), "None"]   # a profile the user named is theirs: nothing is added


#: Run in a child process (a Fast DDS profile is read when the process's first participant is
#: made): the two-process ping-pong, and the context switches of this process's Fast DDS event
#: threads (``dds.ev.*``) while it runs, per message this process sent.
_EVENT_THREAD_PROBE = r"""
import json, os
import fo_quad_sim.bench.ros.pingpong as pp
from fo_quad_sim.bench.procstat import thread_switches

def switches():
    def event_thread(tid):
        try:
            with open(f"/proc/self/task/{tid}/comm") as fh:
                return fh.read().startswith("dds.ev")
        except OSError:   # a thread that ended since the count
            return False
    return sum(c for tid, c in thread_switches(os.getpid()).items() if event_thread(tid))

measure, out = pp._measure, {}
def counted(ex, node, pub, state, send, seconds, timeout=20.0):
    before = switches()
    rate = measure(ex, node, pub, state, send, seconds, timeout)
    out.update(switches=switches() - before, sent=state["n"])
    return rate
pp._measure = counted
pp.two_process_round_trips(1.5)
print(json.dumps(out))
"""


def test_the_shipped_profile_does_not_wake_the_dds_event_thread_for_every_sample(ros_domain, tmp_path):
    """With Fast DDS's default nack suppression (0 s), a reliable writer arms a timer on its
    event thread for every sample to every reader in another process; the shipped profile's
    20 ms lets one timer cover the samples of 20 ms.  The same ping-pong under a copy of the
    profile without that element shows that the probe counts what it should.
    """
    import json
    import xml.etree.ElementTree as ET

    from fo_quad_msgs.ros.environment import shipped_profile

    shipped = shipped_profile()
    uri = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
    ns = "{" + uri + "}"
    ET.register_namespace("", uri)   # written back unprefixed: Fast DDS reads no prefixed tags
    tree = ET.parse(shipped)
    times = tree.getroot().find(f".//{ns}data_writer[@is_default_profile='true']/{ns}times")
    nack = times.find(f"{ns}nackSupressionDuration")
    assert (int(nack.find(f"{ns}sec").text), int(nack.find(f"{ns}nanosec").text)) == (0, 20_000_000)
    times.remove(nack)
    default = tmp_path / "default_nack.xml"
    tree.write(default)

    per_sample = {}
    for name, prof in (("shipped", shipped), ("default", str(default))):
        env = dict(os.environ, FASTRTPS_DEFAULT_PROFILES_FILE=prof, FASTDDS_DEFAULT_PROFILES_FILE=prof)
        run = subprocess.run([sys.executable, "-c", _EVENT_THREAD_PROBE], env=env, capture_output=True,
                             text=True, timeout=120, cwd=Path(__file__).resolve().parents[1])
        assert run.returncode == 0, run.stderr[-2000:]
        # a profile Fast DDS cannot parse is dropped for its built-in defaults: say so, not measure them
        assert "XMLPARSER" not in run.stdout + run.stderr, (name, run.stderr[-2000:])
        out = json.loads(run.stdout.strip().splitlines()[-1])
        assert out["sent"] > 200, out
        per_sample[name] = out["switches"] / out["sent"]
    # the default wakes the event thread for about every sample, the shipped profile for few
    # (docs/node_graph.md, *Fast DDS's event thread*, has the measured figures)
    assert per_sample["default"] > 1.0, per_sample
    assert per_sample["shipped"] < 0.5, per_sample


@pytest.mark.parametrize("node", ["position_controller", "attitude_controller"])
def test_an_unknown_law_ends_a_controller_node_with_the_laws_it_has(tmp_path, ros_domain, node):
    out = subprocess.run([str(LIB / node), "--ros-args", "-p", "controller:=bogus"], capture_output=True, text=True,
                         timeout=60)
    text = out.stdout + out.stderr
    assert out.returncode == 2, text
    assert f"{node}: bad parameters: controller must be one of ['fopid', 'lqr', 'rbf_adfobc'], got 'bogus'" in text
    assert "Traceback" not in text
