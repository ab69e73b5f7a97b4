"""The node graph over real processes and DDS: lockstep equality with the in-process run,
the recorded bag, run-time controller swaps, a killed controller."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from graph_helpers import hung_report, kill_when_running, thread_cpus

from fo_quad_msgs.codec import encode_state
from fo_quad_msgs.contract import REFERENCE_SEGMENT
from fo_quad_sim.launch.bringup import run_graph
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.offline.analysis import analyze, read_run
from fo_quad_sim.run.runner import simulate

pytestmark = pytest.mark.ros

#: One message a control step; the reference sends one segment of REFERENCE_SEGMENT steps.
STREAMS = ("/clock", "/odom", "/cmd/thrust", "/cmd/attitude", "/cmd/torque",
           "/diagnostics/position", "/diagnostics/attitude")


def _assert_matches_in_process(bag, sc):
    run = read_run(bag)
    log = simulate(sc)
    n = len(log.t)
    assert len(run.t) == n
    np.testing.assert_allclose(run.t, log.t, atol=1e-12, rtol=0)
    enc = np.array([encode_state(x) for x in log.x])
    if sc.noise_sigma() is None:
        np.testing.assert_allclose(run.odom, enc, atol=1e-9, rtol=0)
        assert run.truth.shape == (0, 13)
    else:   # odom carries the state plus the seeded noise, ground_truth/odom the true state
        from fo_quad_sim.model.noise import MeasurementNoise
        noise = MeasurementNoise(sc)
        np.testing.assert_allclose(run.truth, enc, atol=1e-9, rtol=0)
        np.testing.assert_allclose(run.odom, [encode_state(noise.observe(x)) for x in log.x], atol=1e-9, rtol=0)
    np.testing.assert_allclose(run.u, log.u, atol=1e-9, rtol=0)
    ours, theirs = analyze(bag), log.summary()
    assert ours["rmse"] == pytest.approx(theirs["rmse"], abs=1e-9)
    assert ours["u_rms"] == pytest.approx(theirs["u_rms"], abs=1e-9)
    return run


def test_graph_equals_in_process_and_bag_is_complete(tmp_path, ros_domain):
    import tempfile
    sc = Scenario(controller="lqr", duration=2.0, payload=2.0, tau=0.05)
    bag = tmp_path / "bag"
    before = set(Path(tempfile.gettempdir()).glob("fo_quad_*"))
    res = run_graph(sc, bag=str(bag), domain=ros_domain)
    assert res.ok, res.error
    assert res.codes == {n: 0 for n in ("recorder", "reference", "position_controller",
                                        "attitude_controller", "plant")}, hung_report(res)
    assert set(Path(tempfile.gettempdir()).glob("fo_quad_*")) - before == set()   # nothing left behind
    run = _assert_matches_in_process(bag, sc)
    steps = 2000
    for topic in STREAMS:
        assert run.counts[topic] == steps, topic
    # every step's reference (len(run.t) == steps needs it) in segments, none past the end
    assert run.counts["/reference"] == steps // REFERENCE_SEGMENT
    assert run.scenario["controller"] == "lqr" and run.scenario["tau"] == 0.05
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == sum(run.counts.values())
    listed = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    for topic in STREAMS + ("/reference",):
        assert listed[topic]["message_count"] == run.counts[topic]
        assert listed[topic]["topic_metadata"]["serialization_format"] == "cdr"
        assert listed[topic]["topic_metadata"]["type"]
    assert meta["duration"]["nanoseconds"] == (steps - 1) * 1_000_000
    assert json.loads(meta["custom_data"]["fo_quad.scenario"])["payload"] == 2.0
    assert meta["relative_file_paths"] == ["bag.mcap"]
    assert [f["path"] for f in meta["files"]] == ["bag.mcap"]
    assert (bag / "bag.mcap").stat().st_size > 0
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        schemas = {c.topic: c.msgdef.data for c in reader.connections}
    # Full ros2msg definitions, dependencies included, so other tools decode without our package.
    assert schemas["/odom"].startswith("std_msgs/Header header\nstring child_frame_id\n"
                                       "geometry_msgs/PoseWithCovariance pose\n")
    assert "MSG: geometry_msgs/Quaternion" in schemas["/odom"]
    assert "geometry_msgs/Wrench wrench" in schemas["/cmd/thrust"]
    # Bags people can keep: zstd chunks, every CRC written (and right), read back with the mcap
    # library on its own.
    from mcap.reader import make_reader
    from mcap.records import Chunk, DataEnd, Footer
    from mcap.stream_reader import StreamReader

    with open(bag / "bag.mcap", "rb") as fh:
        assert sum(1 for _ in make_reader(fh, validate_crcs=True).iter_messages()) == meta["message_count"]
    with open(bag / "bag.mcap", "rb") as fh:
        recs = list(StreamReader(fh, emit_chunks=True).records)
    chunks = [r for r in recs if isinstance(r, Chunk)]
    assert chunks and all(c.compression == "zstd" and c.uncompressed_crc != 0 for c in chunks)
    assert next(r for r in recs if isinstance(r, DataEnd)).data_section_crc != 0
    assert next(r for r in recs if isinstance(r, Footer)).summary_crc != 0
    assert sum(len(c.data) for c in chunks) < 0.5 * sum(c.uncompressed_size for c in chunks)
    _assert_derived_topics(bag, sc, run)
    _assert_layout_reads_the_bag(bag)


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="placing processes apart needs two CPUs")
def test_placed_node_processes_run_every_thread_on_their_cpus_and_fly_the_same(tmp_path, ros_domain):
    # --pin as a user writes it: the plant on the first CPU, the recorder on the last, the rest
    # where the scheduler puts them; every thread of each node (its DDS threads too) stays there
    allowed = sorted(os.sched_getaffinity(0))
    first, last = allowed[0], allowed[-1]
    sc = Scenario(controller="fopid", duration=2.0, payload=2.0, tau=0.05, initial_yaw=float(np.pi))
    seen, stop = {}, threading.Event()

    def on_start(procs):
        def sample():
            while not stop.is_set():
                for name, p in procs.items():
                    threads = thread_cpus(p.pid)
                    if len(threads) > len(seen.get(name, ())):   # the most threads seen (DDS up)
                        seen[name] = threads
                stop.wait(0.1)
        threading.Thread(target=sample, daemon=True).start()

    try:
        res = run_graph(sc, bag=str(tmp_path / "bag"), domain=ros_domain, on_start=on_start,
                        pin=f"plant={first},recorder={last}")
    finally:
        stop.set()
    assert res.ok, res.error
    assert res.cpus == {"plant": [first], "recorder": [last]}
    assert set(seen) == {"recorder", "reference", "position_controller", "attitude_controller", "plant"}
    for name, threads in seen.items():
        assert len(threads) >= 4, (name, threads)   # the interpreter and the DDS threads
        want = {"plant": {first}, "recorder": {last}}.get(name, set(allowed))
        assert all(t == want for t in threads), (name, threads)
    _assert_matches_in_process(tmp_path / "bag", sc)


def _assert_layout_reads_the_bag(bag):
    """Every topic of the shipped Foxglove layout is in the bag with the type it expects, and
    every plotted message path resolves to a number on the recorded messages."""
    import re

    from rosbags.highlevel import AnyReader

    from fo_quad_sim.offline.foxglove import EXPECTED_TYPES, layout, topics_used

    used = topics_used(layout())
    with AnyReader([bag]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for topic, paths in used.items():
            assert types.get(topic) == EXPECTED_TYPES[topic], topic
            conns = [c for c in reader.connections if c.topic == topic]
            _c, _t, raw = next(reader.messages(connections=conns))
            msg = reader.deserialize(raw, conns[0].msgtype)
            for path in paths:
                v = msg
                for name, idx in re.findall(r"([A-Za-z_]\w*)(?:\[(\d+)\])?", path):
                    v = getattr(v, name)
                    if idx:
                        v = v[int(idx)]
                assert isinstance(float(v), float), (topic, path)


def _assert_derived_topics(bag, sc, run):
    """The recorder's derived topics (3-D views): decoded with mcap-ros2-support, which knows
    nothing of this package, against the scenario and the recorded odometry."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from fo_quad_sim.model.trajectories import make_trajectory

    got = {}
    with open(bag / "bag.mcap", "rb") as fh:
        for _schema, channel, message, msg in make_reader(fh, decoder_factories=[DecoderFactory()]
                                                         ).iter_decoded_messages(
                topics=["/reference_path", "/reference_markers", "/pose", "/tf", "/flown_path"]):
            got.setdefault(channel.topic, []).append((message.log_time, msg))
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    derived = json.loads(meta["custom_data"]["fo_quad.derived_topics"])
    assert set(derived) == set(got) and all(v.startswith("derived:") for v in derived.values())
    (t0, path), = got["/reference_path"]
    traj = make_trajectory(sc.trajectory, **sc.trajectory_params)
    assert t0 == 0 and path.header.frame_id == "world" and len(path.poses) == int(sc.duration / 0.05) + 1
    for p in path.poses:
        t = p.header.stamp.sec + p.header.stamp.nanosec * 1e-9
        np.testing.assert_allclose([p.pose.position.x, p.pose.position.y, p.pose.position.z], traj(t).pos, atol=1e-12)
    (_, markers), = got["/reference_markers"]
    assert len(markers.markers[0].points) == len(path.poses) and markers.markers[0].type == 4   # LINE_STRIP
    # pose and tf at 50 Hz from odom, equal to the recorded odometry at their stamps
    poses = got["/pose"]
    assert len(poses) == len(got["/tf"]) == int(round(sc.duration / 0.02))
    rows = {int(round(t * 1e9)): i for i, t in enumerate(run.t)}
    for (ns, ps), (_, tf) in zip(poses, got["/tf"]):
        i = rows[ns]
        np.testing.assert_allclose([ps.pose.position.x, ps.pose.position.y, ps.pose.position.z], run.odom[i][:3],
                                   atol=0, rtol=0)
        tr = tf.transforms[0]
        assert (tr.header.frame_id, tr.child_frame_id) == ("world", "base_link")
        assert tr.transform.translation.x == ps.pose.position.x
    flown = got["/flown_path"]
    assert len(flown[-1][1].poses) == int(round(sc.duration / 0.1))      # 10 Hz, the whole run
    assert [len(m.poses) for _, m in flown] == sorted(len(m.poses) for _, m in flown)


@pytest.mark.parametrize("intra", [True, False], ids=["intra-process", "over-dds"])
def test_composed_graph_equals_in_process(tmp_path, ros_domain, intra):
    # --compose delivers the streams intra-process; FO_QUAD_INTRA_PROCESS=0 sends them over
    # DDS in the one process: both equal the in-process run
    sc = Scenario(controller="fopid", duration=1.0, initial_yaw=np.pi, payload=4.0, tau=0.1)
    bag = tmp_path / "bag"
    res = run_graph(sc, bag=str(bag), compose=True, domain=ros_domain, intra_process=intra)
    assert res.ok, res.error
    _assert_matches_in_process(bag, sc)
    if intra:
        # twelve deliveries a step: odometry to three readers, /clock to one, both commands
        # and the attitude setpoint to two, the diagnostics to one each (the reference's
        # segments go over DDS: transient-local, for readers that join late)
        steps = len(read_run(bag).t)
        assert steps == 1000 and res.intra_process == 12 * steps
    else:
        assert res.intra_process is None


def test_graph_takes_the_scenario_beta(tmp_path, ros_domain):
    # beta reaches the law over the graph: the graph equals sim at beta = -0.5, which differs
    # from the default 0.5 (a law built with the wrong beta would fail the comparison).  Our
    # variant with its fractional term on, so beta matters.
    sc = Scenario(controller="rbf_adfobc", beta=-0.5, duration=0.5, payload=2.0, tau=0.05,
                  gains={"frac_gain": 0.3})
    bag = tmp_path / "bag"
    res = run_graph(sc, bag=str(bag), domain=ros_domain)
    assert res.ok, res.error
    _assert_matches_in_process(bag, sc)
    other = simulate(sc.with_(beta=0.5))
    assert np.max(np.abs(np.asarray(other.u) - np.asarray(simulate(sc).u))) > 1e-3


def _ros_client(domain):
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("fo_quad_test_client", context=ctx)
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    return rclpy, ctx, node, ex


def _set(node, ex, target, name, value):
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    # One client per target for the whole test: a new client's first answer waits for its reply
    # path to be discovered, which can make back-to-back sets outlast a 1 s swap lead.
    clients = node.__dict__.setdefault("_test_param_clients", {})
    if target not in clients:
        clients[target] = AsyncParameterClient(node, target)
        assert clients[target].wait_for_services(timeout_sec=20.0)
    client = clients[target]
    fut = client.set_parameters([Parameter(name, value=value)])
    ex.spin_until_future_complete(fut, timeout_sec=20.0)
    res = fut.result().results[0]

    return res


def _run_in_thread(sc, bag, domain, logs):
    """run_graph in a thread; the box gets its result, or the exception it raised."""
    box = {}

    def target():
        try:
            box["res"] = run_graph(sc, bag=str(bag), domain=domain, log_dir=str(logs))
        except BaseException as exc:  # reported by the test, not lost in the thread
            box["exc"] = exc

    th = threading.Thread(target=target, daemon=True)
    th.start()
    return th, box


def _graph_result(th, box, logs, wait=300.0):
    th.join(timeout=wait)
    tails = "\n".join(f"--- {f.name}\n" + "\n".join(f.read_text(errors="replace").splitlines()[-8:])
                      for f in sorted(Path(logs).glob("*.log")))
    assert not th.is_alive(), f"the graph was still running after {wait:g} s; node logs:\n{tails}"
    if "exc" in box:
        raise box["exc"]
    assert box["res"].ok, f"{box['res'].error}\n{tails}"
    return box["res"]


def test_controller_swap_on_running_graph(tmp_path, ros_domain):
    """Swaps three ways (each node on its own, both at one swap_at with ros2-param-style sets,
    ``fo-quad swap`` with a gain), every one in the bag as segments with one fixed layout.
    """
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    from fo_quad_control.contract import diagnostics_layout
    from fo_quad_msgs.ros.runtime import release_context
    from fo_quad_msgs.ros.qos import profile

    sc = Scenario(controller="lqr", duration=25.0, tau=0.0, payload=0.0)
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    th, box = _run_in_thread(sc, bag, ros_domain, logs)
    rclpy, ctx, node, ex = _ros_client(ros_domain)
    try:
        state, clock = {}, {"t": 0.0}
        node.create_subscription(String, "status/plant", lambda m: state.update(json.loads(m.data)),
                                 profile("latched"))
        # the newest odometry only: through the graph's deep reliable queue, this node's clock
        # can fall far behind the graph on a loaded machine, and the run end before step 3
        node.create_subscription(Odometry, "odom", lambda m: clock.update(
            t=m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec), profile("latest"))
        t_end = time.monotonic() + 60
        while state.get("state") != "running" and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.1)
        assert state.get("state") == "running"
        # Invalid values are rejected with a reason; the old law keeps running.
        bad = _set(node, ex, "position_controller", "controller", "pid9000")
        assert not bad.successful and "controller must be one of" in bad.reason
        bad = _set(node, ex, "attitude_controller", "fopid.lam", 2.5)
        assert not bad.successful and "fopid.lam out of range" in bad.reason  # descriptor range, from the spec
        bad = _set(node, ex, "attitude_controller", "lqr.r", -1.0)
        assert not bad.successful and "lqr.r must be > 0" in bad.reason      # the spec's own check
        bad = _set(node, ex, "attitude_controller", "lqr.q", [1000.0, -20.0, 100.0])
        assert not bad.successful and "lqr.q[1] must be > 0" in bad.reason   # law's own check
        bad = _set(node, ex, "attitude_controller", "swap_at", float("nan"))
        assert not bad.successful and "swap_at must be a finite time" in bad.reason
        bad = _set(node, ex, "position_controller", "u1_max", -1.0)   # the CLI's own check, on the node
        assert not bad.successful and "u1_max must be > 0" in bad.reason
        bad = _set(node, ex, "attitude_controller", "lqr.rr", 5.0)    # rclpy alone says "parameter(s): []"
        assert not bad.successful and "'lqr.rr' (did you mean 'lqr.r'?)" in bad.reason, bad.reason
        assert "attitude_controller has no such parameter" in bad.reason
        # 1. each node on its own: each loop swaps at the next step of its own
        for target in ("position_controller", "attitude_controller"):
            ok = _set(node, ex, target, "controller", "fopid")
            assert ok.successful, ok.reason
        # 2. both loops at one step the ros2 param way: swap_at on both, then the law on both
        for _ in range(5):
            ex.spin_once(timeout_sec=0.05)
        t_both = round(clock["t"] + 3.0, 3)   # lead enough for four sets on a loaded machine
        for name, value in (("swap_at", t_both), ("controller", "lqr")):
            for target in ("position_controller", "attitude_controller"):
                ok = _set(node, ex, target, name, value)
                assert ok.successful, ok.reason
        t_end = time.monotonic() + 30
        while clock["t"] < t_both + 0.1 and time.monotonic() < t_end:
            ex.spin_once(timeout_sec=0.05)
    finally:
        release_context(ctx, ex, [node])
    # 3. fo-quad swap: both loops, a gain with it (YAML 1.2 numbers: 5e0 is 5.0), one command
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    out = subprocess.run([str(exe), "swap", "lqr", "--set", "lqr.r=5e0", "--json"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    from test_json_outputs import strict_loads
    swapped = strict_loads(out.stdout)
    assert swapped["applied"]["position_controller"] == swapped["applied"]["attitude_controller"]
    assert swapped["applied"]["position_controller"] >= swapped["at"] - 1e-9
    # the same again: both loops already run it, with those gains; nothing to wait for, no new segment
    again = subprocess.run([str(exe), "swap", "lqr", "--set", "lqr.r=5"], capture_output=True, text=True,
                           timeout=120)
    assert again.returncode == 0, again.stderr
    assert again.stdout.splitlines() == [f"{n}: already lqr with these gains" for n in
                                         ("position_controller", "attitude_controller")]
    # a swap after the run's end is refused, naming the run's length (it would never apply)
    late = subprocess.run([str(exe), "swap", "fopid", "--at", "1000"], capture_output=True, text=True, timeout=120)
    assert late.returncode == 2, late.stderr
    assert "--at 1000 s is past the run's end: it simulates 25 s" in late.stderr
    _graph_result(th, box, logs)

    # Every diagnostics message of a loop has the loop's one fixed layout.
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        for loop in ("position", "attitude"):
            conns = [c for c in reader.connections if c.topic == f"/diagnostics/{loop}"]
            layouts = {tuple(d.label for d in reader.deserialize(raw, c.msgtype).layout.dim)
                       for c, _, raw in reader.messages(connections=conns)}
            assert layouts == {diagnostics_layout(loop)}, loop
    run = read_run(bag)
    for loop in ("position", "attitude"):
        law = run.diagnostics[loop]["law"]
        # Registered names sorted: fopid = 0, lqr = 1.  LQR, FOPID, LQR (twice: new gains).
        assert law[0] == 1.0 and law[-1] == 1.0
        assert np.count_nonzero(np.diff(law)) == 2
        assert np.isnan(run.diagnostics[loop]["x.z1" if loop == "position" else "roll.z1"]).all()
    res = analyze(bag)
    assert res["stable"]
    assert res["controller"] == "lqr -> fopid -> lqr"
    segs = {loop: [s for s in res["segments"] if s["loop"] == loop] for loop in ("position", "attitude")}
    for loop, ss in segs.items():
        assert [s["law"] for s in ss] == ["lqr", "fopid", "lqr", "lqr"], loop
        assert ss[0]["t_start"] == 0.0 and ss[-1]["t_end"] == pytest.approx(sc.duration - 0.001)
        assert sum(s["steps"] for s in ss) == len(run.t)
        # gains of each segment: the defaults, then r = 5 from fo-quad swap
        assert ss[2]["gains"]["r"] == 3.0 and ss[3]["gains"]["r"] == 5.0
        assert all(s["rmse"] is not None and s["rmse"] > 0 for s in ss)
    # swaps 2 and 3 happen at one step in both loops, at the first step at or after swap_at
    for k in (2, 3):
        assert segs["position"][k]["t_start"] == segs["attitude"][k]["t_start"]
    assert segs["position"][2]["t_start"] == pytest.approx(t_both, abs=1e-9)
    assert segs["position"][3]["t_start"] == pytest.approx(swapped["applied"]["position_controller"], abs=1e-9)


def test_killed_controller_ends_run_with_clear_error(tmp_path, ros_domain):
    sc = Scenario(controller="lqr", duration=60.0)
    bag = tmp_path / "bag"

    res_logs = tmp_path / "logs"
    t0 = time.monotonic()
    res = run_graph(sc, bag=str(bag), domain=ros_domain, timeout=2.0, log_dir=str(res_logs),
                    on_start=kill_when_running("attitude_controller", res_logs, poll=0.1))
    assert time.monotonic() - t0 < 45
    assert res.codes["attitude_controller"] == -signal.SIGKILL
    assert res.codes["plant"] == 1
    assert "attitude_controller: killed by SIGKILL" in res.error
    plant_log = (res_logs / "plant.log").read_text()
    # The plant names the killed node's topic. It may name the thrust too: the position
    # controller's next publish, to the killed node's reader among others, can block in Fast
    # DDS for longer than the timeout (CI saw the setpoint of the last step in the bag, its
    # thrust never sent: "no message on /cmd/thrust, /cmd/torque").
    timeout_line = next(ln for ln in plant_log.splitlines() if "lockstep timeout: no message on " in ln)
    assert timeout_line.split("no message on ", 1)[1].split(" for ")[0] in ("/cmd/torque", "/cmd/thrust, /cmd/torque")
    run = read_run(bag)   # the bag up to the failure is complete and readable
    assert run.plant_status["state"] == "error" and "/cmd/torque" in run.plant_status["error"]
    steps = run.plant_status["steps"]
    assert steps >= 100                     # killed after the plant's first progress line
    assert run.counts["/odom"] == steps + 1   # every state the plant published is in the bag
    # every step whose commands the recorder heard. SIGKILL can land while the dying node's
    # last torque is on its way to the plant and the recorder, which are delivered one after
    # the other: it may have reached only the plant (the bag lacks step steps - 1) or only the
    # recorder (the bag has step steps, which the plant never took).
    assert steps - 1 <= len(run.t) <= steps + 1
    assert np.array_equal(np.round(run.t / sc.dt), np.arange(len(run.t)))   # no gap before it
    assert analyze(bag)["stable"] is False


def test_ros2_run_resolves_every_executable():
    from ament_index_python.packages import get_package_prefix

    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    old = os.environ.get("AMENT_PREFIX_PATH")
    os.environ["AMENT_PREFIX_PATH"] = sys.prefix
    try:
        prefix = get_package_prefix("fo_quad")
    finally:
        if old is None:
            os.environ.pop("AMENT_PREFIX_PATH")
        else:
            os.environ["AMENT_PREFIX_PATH"] = old
    lib = Path(prefix) / "lib" / "fo_quad"
    # ros2 run lists the executable files in <prefix>/lib/<package>.
    found = sorted(p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK))
    for exe in ("plant", "reference", "position_controller", "attitude_controller", "recorder"):
        assert exe in found
    out = subprocess.run([str(lib / "plant"), "--ros-args", "-p", "startup_timeout:=0.3",
                          "-p", "graph_nodes:=[reference]"], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 1
    assert "startup timeout" in out.stdout + out.stderr and "reference" in out.stdout + out.stderr


def test_realtime_run_records_what_the_plant_applied_and_how_old_it_was(tmp_path, ros_domain):
    # Realtime at 250 Hz: simulated time follows the wall clock and the plant records, per step,
    # the commands it applied, their age and its lateness; analyze turns them into the effective
    # delay.  What this test checks is that bookkeeping, not a law's delay margin, and the
    # graph's latency depends on the machine's load (on a slow machine the torque commands can
    # arrive later than our variant or Table 18's LQR holds at 250 Hz: docs/node_graph.md).  So
    # it flies an LQR detuned to R = 3e5, which holds 0.2 s of delay on all four inputs in
    # lockstep (checked first).
    sc = Scenario(controller="lqr", gains={"r": 3e5}, duration=5.0, tau=0.05, payload=2.0,
                  initial_yaw=np.pi, control_dt=0.004)
    margin = simulate(dataclasses.replace(sc, tau=0.2, delay_channels=(1, 2, 3, 4)))
    assert margin.stable and np.abs(margin.x[:, [6, 8]]).max() < 0.5   # roll and pitch stay small
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    res = run_graph(sc, bag=str(bag), mode="realtime", domain=ros_domain, log_dir=str(logs))
    assert res.ok, res.error
    # the recorder, in a process of its own, gives the loops the first claim on the cores
    assert "runs at lower priority (nice +10): realtime plant" in (logs / "recorder.log").read_text()
    assert "lower priority" not in (logs / "position_controller.log").read_text()
    run = read_run(bag)
    status = run.plant_status
    steps = int(round(sc.duration / sc.control_dt))
    assert status["state"] == "done" and status["steps"] == steps
    d = run.diagnostics["plant"]
    n = len(d["t"])
    assert n == steps                      # one record per step the plant applied
    np.testing.assert_allclose(d["t"], np.arange(n) * sc.control_dt, atol=1e-12)
    for path in ("thrust", "torque"):
        age = d[f"cmd_age_{path}"]
        seen = age[np.isfinite(age)]
        assert seen.size and seen.min() >= 0     # whole steps, never from the future
        np.testing.assert_allclose(seen / sc.control_dt, np.round(seen / sc.control_dt), atol=1e-6)
    # Each step applied the thrust command computed from the odometry ``age`` before it (hover
    # thrust while none had arrived): checked against the commands in the bag.
    from rosbags.highlevel import AnyReader

    from fo_quad_sim.model.plant import Plant
    sent = {}
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/cmd/thrust"]
        for c, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, c.msgtype)
            sent[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = m.wrench.force.z
    p = Plant(sc).params
    for k in range(n):
        a = d["cmd_age_thrust"][k]
        want = p.m * p.g if np.isnan(a) else sent[int(round((d["t"][k] - a) * 1e9))]
        assert d["u1"][k] == want, k
    out = analyze(bag)
    rt = out["realtime"]
    age = d["cmd_age_thrust"]
    assert out["stable"] and out["steps"] == steps and rt["steps"] == n
    assert rt["command_age_s"]["thrust"]["p50"] == pytest.approx(float(np.percentile(age[np.isfinite(age)], 50)))
    assert rt["effective_delay_s"]["thrust"]["max"] == pytest.approx(sc.tau + np.nanmax(age))
    assert rt["effective_delay_s"]["torque"]["max"] == pytest.approx(np.nanmax(d["cmd_age_torque"]))
    assert rt["deadline_misses"] == int(np.count_nonzero(d["lateness"] > sc.control_dt))
    assert rt["loop_rate_hz"]["thrust"] == pytest.approx(run.counts["/cmd/thrust"] / sc.duration)
    # The analysis runs on the commands the plant applied, step by step.
    np.testing.assert_array_equal(run.u[:, 0], d["u1"][:len(run.t)])
    np.testing.assert_array_equal(run.u[:, 3], d["u4"][:len(run.t)])
    # Whatever the machine's timing, the flight is Eq. 11 driven by the recorded commands:
    # integrating them open loop (through the tau queue) gives the recorded odometry.
    plant, every = Plant(sc), int(round(sc.control_dt / sc.dt))
    for k in range(len(run.t)):
        np.testing.assert_allclose(plant.x, run.x[k], rtol=1e-9, atol=1e-9, err_msg=f"step {k}")
        for _ in range(every):
            assert plant.step([d[c][k] for c in ("u1", "u2", "u3", "u4")])


def test_a_composed_realtime_run_leaves_the_process_priority_alone(tmp_path, ros_domain):
    # The recorder lowers its priority with a realtime plant only in a process of its own: a
    # composed recorder once niced the whole process, its control loops (and this test session).
    sc = Scenario(controller="lqr", gains={"r": 3e5}, duration=1.0, control_dt=0.004)
    nice = os.nice(0)
    res = run_graph(sc, bag=str(tmp_path / "bag"), mode="realtime", compose=True, domain=ros_domain)
    assert res.ok, res.error
    assert read_run(tmp_path / "bag").plant_status["state"] == "done"
    assert os.nice(0) == nice


def test_a_realtime_divergence_says_how_old_the_commands_were(tmp_path, ros_domain):
    # FOPID with Table 18's gains diverges at 250 Hz (t = 0.019 s in lockstep): in realtime the
    # plant's error names the command ages it applied, the graph's latency a law may not take.
    sc = Scenario(controller="fopid", duration=2.0, tau=0.05, payload=2.0, control_dt=0.004)
    res = run_graph(sc, bag=None, mode="realtime", domain=ros_domain, log_dir=str(tmp_path / "logs"))
    assert not res.ok and res.codes["plant"] == 3
    assert "unstable: angular rate beyond" in res.error
    assert "realtime: torque commands applied up to" in res.error and "lockstep mode" in res.error


def test_bench_graph_realtime_compares_with_lockstep_at_the_measured_delay(ros_domain):
    # The realtime-vs-lockstep target is a benchmark (it depends on the machine's load): its
    # lockstep side is simulate at the effective delay it reports, and the ratio is theirs.  The
    # law is the detuned LQR of the realtime test above (--set reaches the scenario's gains), so
    # that a slow machine's latency does not end the run.
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    out = subprocess.run([str(exe), "bench-graph", "--realtime", "1", "--duration", "1", "--controller",
                          "lqr", "--set", "r=3e5", "--json"], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    (row,) = res["runs"]
    assert row["ok"] and res["control_dt"] == 0.004 and res["gains"] == {"r": 3e5}
    sc = Scenario(controller="lqr", gains={"r": 3e5}, duration=1.0, payload=2.0, tau=row["effective_delay_s"],
                  initial_yaw=np.pi, control_dt=0.004)
    assert row["effective_delay_s"] >= 0.05
    assert row["lockstep_rmse"] == simulate(sc).summary()["rmse"]
    assert row["lockstep_rmse"] != simulate(sc.with_(gains={})).summary()["rmse"]   # the gains were used
    assert row["ratio"] == round(row["rmse"] / row["lockstep_rmse"], 4)
    assert res["within_5_percent"] == int(abs(row["ratio"] - 1) <= 0.05)
    bad = subprocess.run([str(exe), "bench-graph", "--realtime", "1", "--controller", "lqr", "--set", "rr=5"],
                         capture_output=True, text=True, timeout=120, env=env)
    assert bad.returncode == 2 and "unknown LQRConfig key(s) ['rr']" in bad.stderr, bad.stderr


def test_the_rclpy_floor_is_measured_with_the_graphs_types(ros_domain):
    # bench-graph's reference: a real two-process ping-pong (Odometry out, WrenchStamped back)
    # and a one-process one; both must move messages and give consistent step floors.
    from fo_quad_sim.bench.ros.pingpong import floor

    fl = floor(seconds=0.5, control_dt=0.001)
    assert fl["round_trips_per_s"] > 20 and fl["message_cost_us"] > 0
    from fo_quad_sim.bench.ros.pingpong import graph_shaped_floor
    stats = {}
    rate = graph_shaped_floor(seconds=1.0, stats=stats)
    assert rate > 20   # five processes forwarding stamps: steps complete
    # their CPU a step, times the steps a second, is the share of the machine they kept busy:
    # more than a fifth of a core (they pass messages all the time), at most every core
    # (with the 10 ms ticks of /proc over 1 s)
    share = stats["cpu_us_per_step"] * 1e-6 * rate
    assert 0.2 < share <= 1.1 * os.cpu_count()
    # each of the five processes by its role: the four that pass messages worked, the
    # reference's stand-in next to nothing (the reference sends no message a step), and they add up
    by_role = stats["cpu_us_per_step_by_role"]
    assert set(by_role) == {"plant", "reference", "position", "attitude", "recorder"}
    assert all(by_role[r] > 0 for r in ("plant", "position", "attitude", "recorder"))
    assert by_role["reference"] < 0.25 * min(by_role[r] for r in ("plant", "position", "attitude", "recorder"))
    assert sum(by_role.values()) == pytest.approx(stats["cpu_us_per_step"], abs=0.5)
    assert fl["processes_floor_steps_per_s"] == pytest.approx(fl["round_trips_per_s"] * 2 / 3, rel=1e-3)
    assert fl["composed_floor_steps_per_s"] == pytest.approx(1e6 / (7 * fl["message_cost_us"]), rel=1e-2)
    assert fl["processes_floor_real_time_factor"] == pytest.approx(fl["processes_floor_steps_per_s"] / 1000,
                                                                    abs=1e-3)


def _children_thread_cpus(seen, stop):
    """Sample, until ``stop``, the CPUs of every thread of this process's children running our
    ping-pong module: ``seen[pid]`` = (role argument, the thread sets of the most threads seen).
    """
    import psutil

    me = psutil.Process()
    while not stop.is_set():
        for child in me.children():
            try:
                argv = child.cmdline()
            except psutil.Error:
                continue
            if "fo_quad_sim.bench.ros.pingpong" not in argv:
                continue
            threads = thread_cpus(child.pid)
            role = [x for x in argv[argv.index("fo_quad_sim.bench.ros.pingpong") + 1:] if x]
            if len(threads) > len(seen.get(str(child.pid), (None, ()))[1]):
                seen[str(child.pid)] = (" ".join(role), threads)
        stop.wait(0.05)


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="placing processes apart needs two CPUs")
def test_placed_floors_run_each_process_where_it_was_placed(ros_domain):
    # bench-graph places its floors as it places the graph: the ping-pong's two sides a CPU
    # each, the shaped floor's stand-ins their nodes' CPUs; the calling thread is given back
    # its own placement after each
    from fo_quad_sim.bench.ros.pingpong import graph_shaped_floor, two_process_round_trips

    allowed = os.sched_getaffinity(0)
    a, b = sorted(allowed)[:2]
    seen, stop = {}, threading.Event()
    th = threading.Thread(target=_children_thread_cpus, args=(seen, stop), daemon=True)
    th.start()
    try:
        rate = two_process_round_trips(0.5, cpus=(frozenset({a}), frozenset({b})))
    finally:
        stop.set()
        th.join()
    assert rate > 20 and os.sched_getaffinity(0) == allowed
    (role, threads), = seen.values()
    assert role.endswith("pong") and len(threads) >= 4 and all(t == {b} for t in threads), (role, threads)

    seen, stop = {}, threading.Event()
    th = threading.Thread(target=_children_thread_cpus, args=(seen, stop), daemon=True)
    th.start()
    try:
        rate = graph_shaped_floor(seconds=0.5, cpus={"plant": frozenset({a}), "position": frozenset({a}),
                                                     "recorder": frozenset({b})})
    finally:
        stop.set()
        th.join()
    assert rate > 20 and os.sched_getaffinity(0) == allowed
    by_role = {role.split()[-1]: threads for role, threads in seen.values()}
    assert set(by_role) == {"reference", "position", "attitude", "recorder"}
    want = {"position": {a}, "recorder": {b}, "reference": allowed, "attitude": allowed}
    for role, threads in by_role.items():
        assert len(threads) >= 4 and all(t == want[role] for t in threads), (role, threads)


def test_a_released_context_leaves_no_reader_behind(ros_domain):
    # The floors and the composed graph build one context after another in one process. A
    # context that is only shut down keeps its DDS participant until the garbage collector
    # runs, and its readers stay matched: a later publisher on the same topic delivers to them
    # too.
    import gc

    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String

    from fo_quad_msgs.ros.runtime import make_executor, release_context
    from fo_quad_msgs.ros.qos import profile

    gc.disable()   # what keeps a leaked context alive is a reference cycle
    try:
        old = Context()
        rclpy.init(context=old)
        reader = rclpy.create_node("fo_quad_old_reader", context=old)
        reader.create_subscription(String, "leak_probe", lambda m: None, profile("control"))
        ex = make_executor(context=old)
        ex.add_node(reader)
        ex.spin_once(timeout_sec=0.05)
        release_context(old, ex, [reader])

        new = Context()
        rclpy.init(context=new)
        writer = rclpy.create_node("fo_quad_new_writer", context=new)
        pub = writer.create_publisher(String, "leak_probe", profile("control"))
        try:
            end = time.monotonic() + 3.0   # ample for two participants on one host to match
            while time.monotonic() < end and pub.get_subscription_count() == 0:
                time.sleep(0.05)
            assert pub.get_subscription_count() == 0
        finally:
            release_context(new, None, [writer])
    finally:
        gc.enable()
