"""The graph's contract is its topics: a node of another project, here the plain-rclpy examples
under examples/ (no fo_quad import), holds a loop in place of ours and is flown in lockstep."""

import importlib.util
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fo_quad_msgs.contract import LOOP_OUTPUTS, own_only_topics
from fo_quad_sim.cli import main
from fo_quad_sim.offline.analysis import analyze
from graph_helpers import fly_by_hand

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ATTITUDE_PD = EXAMPLES / "attitude_pd" / "attitude_pd.py"
POSITION_PD = EXAMPLES / "position_pd" / "position_pd.py"
DURATION = 3.0


def test_an_external_loop_is_expected_to_publish_its_commands_only():
    assert LOOP_OUTPUTS == {"position_controller": ("cmd/thrust", "cmd/attitude"),
                            "attitude_controller": ("cmd/torque",)}
    assert own_only_topics("attitude_controller") == ("diagnostics/attitude", "status/attitude_controller")
    assert own_only_topics("position_controller") == ("diagnostics/position", "status/position_controller")


def _example(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _messages(bag, topics):
    from rosbags.highlevel import AnyReader

    out = {t: {} for t in topics}
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert ns not in out[conn.topic], f"{conn.topic} holds stamp {ns} twice"
            out[conn.topic][ns] = msg
    return out


def _check_attitude_answers(bag):
    """Every step's torque is the example's PD law on that step's odometry and setpoint."""
    pd = _example(ATTITUDE_PD)
    m = _messages(bag, ("/odom", "/cmd/attitude", "/cmd/torque"))
    steps = int(round(DURATION / 0.001))
    assert sorted(m["/cmd/torque"]) == [k * 1_000_000 for k in range(steps)]
    worst = 0.0
    for ns, tq in m["/cmd/torque"].items():
        o, sp = m["/odom"][ns], m["/cmd/attitude"][ns]
        roll, pitch, yaw = pd.euler_zyx(o.pose.pose.orientation)
        w = o.twist.twist.angular
        rates = pd.euler_rates(roll, pitch, w.x, w.y, w.z)
        err = (sp.vector.x - roll, sp.vector.y - pitch, pd.wrap(sp.vector.z - yaw))
        want = [i * (225.0 * e - 27.0 * r) for i, e, r in zip(pd.INERTIA, err, rates)]
        got = (tq.wrench.torque.x, tq.wrench.torque.y, tq.wrench.torque.z)
        worst = max(worst, max(abs(a - b) for a, b in zip(got, want)))
    assert worst < 1e-12


def _health(bag):
    """``/diagnostics`` of a bag: status name -> [(level, message, values)] in the order recorded."""
    from rosbags.highlevel import AnyReader

    out = {}
    with AnyReader([Path(bag)]) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        assert conns and conns[0].msgtype == "diagnostic_msgs/msg/DiagnosticArray"
        for conn, _t, raw in reader.messages(connections=conns):
            for st in reader.deserialize(raw, conn.msgtype).status:
                out.setdefault(st.name, []).append((st.level, st.message, {kv.key: kv.value for kv in st.values}))
    return out


def _check_health(bag, ours):
    """Each of our nodes said how it is on /diagnostics; an external loop, which has no such topic, did not."""
    h = _health(bag)
    assert set(h) == {f"fo_quad/{n}" for n in ours}, sorted(h)
    level, message, values = h["fo_quad/plant"][-1]
    assert (level, message, values["state"]) == (0, "done", "done")
    for loop in ("position_controller", "attitude_controller"):
        if loop in ours:
            last = h[f"fo_quad/{loop}"][-1][2]
            assert last["controller"] == "rbf_adfobc" and int(last["step"]) > 0
    assert json.loads(h["fo_quad/plant"][-1][2]["external"]) == json.loads(values["external"])


def _all_exited_0(procs, logs):
    codes = {n: p.returncode for n, p in procs.items()}
    assert codes == {n: 0 for n in procs}, {n: logs[n].read_text()[-2000:] for n in procs if codes[n]}


def _check_bag(bag, loop, node):
    out = analyze(bag)
    assert out["stable"] is True and out["cause"] is None, out
    assert out["steps"] == int(round(DURATION / 0.001))
    assert "warning" not in out, out["warning"]
    assert out["external"] == {loop: node}
    seg = [s for s in out["segments"] if s["law"] == "external"]
    assert [(s["loop"], s["node"], s["steps"]) for s in seg] == [(loop.split("_")[0], node, out["steps"])]
    assert f"external ({node})" in out["controller"]
    assert math.isfinite(out["rmse"])
    return out


@pytest.mark.ros
@pytest.mark.parametrize("order", [
    ("attitude_pd", "recorder", "reference", "position_controller", "plant"),      # the plant last
    ("plant", "position_controller", "recorder", "reference", "attitude_pd"),      # the plant first
])
def test_the_example_attitude_node_flies_by_hand_with_our_four_nodes(tmp_path, ros_domain, order):
    procs, logs = fly_by_hand(tmp_path, order, commands={"attitude_pd": [sys.executable, str(ATTITUDE_PD)]},
                              duration=DURATION)
    _all_exited_0(procs, logs)
    assert "attitude_controller held by /attitude_pd (external)" in logs["plant"].read_text()
    assert not any("Traceback" in log.read_text() for log in logs.values())
    _check_bag(tmp_path / "bag", "attitude_controller", "/attitude_pd")
    _check_attitude_answers(tmp_path / "bag")
    _check_health(tmp_path / "bag", ("plant", "reference", "position_controller", "recorder"))


@pytest.mark.ros
def test_the_example_position_node_flies_by_hand_with_our_four_nodes(tmp_path, ros_domain):
    order = ("plant", "position_pd", "attitude_controller", "recorder", "reference")
    procs, logs = fly_by_hand(tmp_path, order, commands={"position_pd": [sys.executable, str(POSITION_PD)]},
                              duration=DURATION)
    _all_exited_0(procs, logs)
    out = _check_bag(tmp_path / "bag", "position_controller", "/position_pd")
    assert out["controller"] == "position external (/position_pd), attitude rbf_adfobc"
    _check_health(tmp_path / "bag", ("plant", "reference", "attitude_controller", "recorder"))


@pytest.mark.ros
def test_fo_quad_run_flies_your_own_attitude_node(tmp_path, ros_domain, capsys):
    code = main(["run", "--duration", str(DURATION), "--bag", str(tmp_path / "bag"), "--pin", "off",
                 "--attitude-node", f"{sys.executable} {ATTITUDE_PD}", "--json"])
    out, _err = capsys.readouterr()
    assert code == 0, out
    summary = json.loads(out)
    assert summary["codes"] == {n: 0 for n in ("recorder", "reference", "position_controller",
                                                "attitude_controller", "plant")}
    _check_bag(tmp_path / "bag", "attitude_controller", "/attitude_pd")
    _check_attitude_answers(tmp_path / "bag")


@pytest.mark.ros
def test_your_node_dying_before_the_run_stops_the_graph_naming_its_error(tmp_path, ros_domain, capsys):
    # A node that cannot start (here: it exits 1 with its own message) ends the run at once with
    # its words, rather than leaving the plant to wait out its start-up timeout.
    dies = f"{sys.executable} -c \"import sys; sys.exit('no module named rclpy here')\""
    code = main(["run", "--duration", "1", "--bag", str(tmp_path / "bag"), "--pin", "off",
                 "--logs", str(tmp_path / "logs"), "--attitude-node", dies, "--json"])
    out, err = capsys.readouterr()
    assert code == 1, (out, err)
    res = json.loads(out)
    assert res["died_early"] == ["attitude_controller"] and res["codes"]["attitude_controller"] == 1
    assert "attitude_controller: exit code 1 -- no module named rclpy here" in res["error"]
    assert "exited before the run began" in err
    plant_log = (tmp_path / "logs" / "plant.log").read_text()
    assert "starting:" not in plant_log and "startup timeout" not in plant_log
    assert all(c is not None for c in res["codes"].values())


@pytest.mark.ros
def test_a_plant_alone_names_the_loops_nobody_holds(tmp_path, ros_domain):
    from test_handstart import LIB

    t0 = time.monotonic()
    out = subprocess.run([str(LIB / "plant"), "--ros-args", "-p", "startup_timeout:=1.5"], capture_output=True,
                         text=True, timeout=60)
    text = out.stdout + out.stderr
    assert out.returncode == 1 and time.monotonic() - t0 < 30
    assert "attitude_controller (no fo_quad attitude_controller and no node publishing /cmd/torque)" in text
    assert "position_controller (no fo_quad position_controller and no node publishing /cmd/thrust)" in text


@pytest.mark.parametrize("argv, needle", [
    (["--attitude-node", ""], "--attitude-node needs a command"),
    (["--attitude-node", "no-such-command-here --x"], "'no-such-command-here' is not an executable file"),
    (["--position-node", "'unclosed"], "--position-node \"'unclosed\": No closing quotation"),
    (["--attitude-node", "python3 x.py", "--compose"], "it does not go with --compose"),
])
def test_a_bad_node_command_is_refused_before_anything_starts(tmp_path, capsys, argv, needle):
    code = main(["run", "--duration", "1", "--bag", str(tmp_path / "bag")] + argv)
    _out, err = capsys.readouterr()
    assert code == 2 and needle in err, err
    assert not (tmp_path / "bag").exists()


CONTRACT = Path(__file__).resolve().parents[1] / "docs" / "contract.md"


@pytest.mark.ros
def test_a_node_written_from_the_contract_page_alone_flies_with_our_four_nodes(tmp_path, ros_domain):
    import re

    blocks = {b.partition("\n")[0][len("# file: "):]: b.partition("\n")[2]
              for b in re.findall(r"```python\n(.*?)```", CONTRACT.read_text(), flags=re.S) if b.startswith("# file: ")}
    assert list(blocks) == ["my_attitude.py"]
    node = tmp_path / "my_attitude.py"
    node.write_text(blocks["my_attitude.py"])
    order = ("plant", "reference", "my_attitude", "recorder", "position_controller")
    procs, logs = fly_by_hand(tmp_path, order, commands={"my_attitude": [sys.executable, str(node)]},
                              duration=DURATION)
    _all_exited_0(procs, logs)
    _check_bag(tmp_path / "bag", "attitude_controller", "/my_attitude")


@pytest.mark.ros
def test_ctrl_c_on_the_external_node_ends_the_graph_at_once(tmp_path, ros_domain):
    import signal

    from test_handstart import _stop_all, _wait_running

    procs, logs = fly_by_hand(tmp_path, ("recorder", "attitude_pd", "reference", "position_controller", "plant"),
                              commands={"attitude_pd": [sys.executable, str(ATTITUDE_PD)]}, wait=False)
    try:
        _wait_running(logs)
        t0 = time.monotonic()
        procs["attitude_pd"].send_signal(signal.SIGINT)
        # it has no status to say so: the plant sees its command writer leave the graph
        for p in procs.values():
            p.wait(timeout=30)
        elapsed = time.monotonic() - t0
    finally:
        _stop_all(procs)
    codes = {n: p.returncode for n, p in procs.items()}
    assert codes == {"recorder": 0, "attitude_pd": 0, "reference": 0, "position_controller": 0, "plant": 1}, codes
    assert elapsed < 2.0, f"the graph took {elapsed:.2f} s to end"
    out = analyze(tmp_path / "bag")
    assert out["interrupted"] is True and out["stable"] is True
    assert out["cause"].startswith("attitude_controller (/attitude_pd, external) left the graph at t = ")
    assert "Traceback" not in logs["attitude_pd"].read_text()
