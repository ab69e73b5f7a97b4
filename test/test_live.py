"""The live view: a client speaking the Foxglove WebSocket protocol (the ``websockets``
library, not the SDK) watches a run and gets the plant's states, as Foxglove would."""

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from fo_quad_msgs.convert import odometry_to_state
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.offline.bagio import typestore
from fo_quad_sim.bench.foxglove_client import LiveClient
from fo_quad_sim.ros.live import LiveView
from fo_quad_sim.run.runner import simulate

FO_QUAD = Path(sys.prefix) / "bin" / "fo-quad"
LIB = Path(sys.prefix) / "lib" / "fo_quad"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _assert_states(client, log, dt):
    """Every odometry the client got decodes (rosbags, not rclpy) to the in-process run's state
    at that step: the plant's states, as the graph computed them."""
    ts = typestore()
    odoms = [(ns, raw) for topic, ns, raw in client.messages if topic == "/odom"]
    assert len(odoms) > 100
    steps = set()
    prev = None
    for ns, raw in odoms:
        k = int(round(ns * 1e-9 / dt))
        msg = ts.deserialize_cdr(raw, "nav_msgs/msg/Odometry")
        assert (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) == ns
        x = odometry_to_state(msg, prev)
        prev = x
        # Positions travel as they are; angles and rates go through the quaternion and the body
        # rates (exact to round-off, which near theta = pi/2 grows to about 1e-9).
        np.testing.assert_array_equal(np.asarray(x)[[0, 2, 4]], log.x[k, [0, 2, 4]])
        np.testing.assert_allclose(x, log.x[k], rtol=1e-7, atol=1e-9)
        steps.add(k)
    return steps


@pytest.mark.ros
def test_run_foxglove_serves_the_plant_states_with_ros2_schemas(tmp_path):
    sc = Scenario(controller="lqr", duration=3.0, payload=2.0)
    port = _free_port()
    client = LiveClient(f"ws://127.0.0.1:{port}").start()
    out = subprocess.run([str(FO_QUAD), "run", "--controller", "lqr", "--duration", "3", "--payload", "2",
                          "--bag", str(tmp_path / "bag"), "--foxglove", str(port)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert f"ws://127.0.0.1:{port}" in out.stderr
    assert client.wait_closed(15.0), "the server did not close with the run"
    assert client.error is None, client.error
    chans = {c.topic: c for c in client.channels.values()}
    for topic, typ in (("/odom", "nav_msgs/msg/Odometry"), ("/cmd/thrust", "geometry_msgs/msg/WrenchStamped"),
                       ("/tf", "tf2_msgs/msg/TFMessage"), ("/reference_path", "nav_msgs/msg/Path")):
        assert chans[topic].schema_name == typ
        assert chans[topic].encoding == "cdr" and chans[topic].schema_encoding == "ros2msg"
    assert "MSG: geometry_msgs/Quaternion" in chans["/odom"].schema   # full definitions, as in the bag
    steps = _assert_states(client, simulate(sc), sc.control_dt)
    # Connected before the run started: every step of the run arrived, in order.
    assert steps == set(range(3000))
    assert [ns for t, ns, _ in client.messages if t == "/odom"] == sorted(
        ns for t, ns, _ in client.messages if t == "/odom")
    # The server's clock is simulated time.
    assert client.times and max(client.times) <= 3_000_000_000 and client.times == sorted(client.times)
    assert client.counts["/reference_path"] >= 1 and client.counts["/tf"] >= 100


def test_a_client_that_subscribes_late_gets_the_latched_topics():
    # The reference path and the scenario are sent once; a viewer that connects afterwards
    # gets them again when it subscribes.
    ts = typestore()
    live = LiveView(ts, port=0)
    try:
        live.add_topic("/scenario", "std_msgs/msg/String", latched=True)
        live.add_topic("/odom", "nav_msgs/msg/Odometry")
        raw = bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data='{"a": 1}'), "std_msgs/msg/String"))
        live.log("/scenario", 0, raw)
        live.log("/odom", 5, b"\x00\x01\x00\x00")          # nobody subscribed: not kept
        client = LiveClient(live.url).start()
        assert client.subscribed.wait(10)
        end = time.monotonic() + 10
        while not (client.counts.get("/scenario") and 7 in client.times) and time.monotonic() < end:
            live.tick(7)   # (the time frame and the resent message may arrive in either order)
            time.sleep(0.02)
        assert client.messages[0][:2] == ("/scenario", 0)
        assert ts.deserialize_cdr(client.messages[0][2], "std_msgs/msg/String").data == '{"a": 1}'
        assert "/odom" not in client.counts
        assert 7 in client.times
    finally:
        live.close()
    assert client.wait_closed(10)


def test_close_lets_the_server_send_what_it_queued():
    # The server has no flush and its stop drops what it still holds for a client: a run that
    # ended right after its last message lost the tail of it (141 odometry messages once, in
    # CI).  Stopped at once, this client got 484-718 of the 800 messages (ten tries); close()
    # lets the server send them first, counted from the last message sent.
    live = LiveView(typestore(), port=0)
    client = LiveClient(live.url).start()
    n = 800   # within the server's backlog of 1024: none dropped for a slow client
    try:
        live.add_topic("/odom", "nav_msgs/msg/Odometry")
        end = time.monotonic() + 10
        while not live._channels["/odom"].has_sinks() and time.monotonic() < end:   # the server has the client
            time.sleep(0.01)
        for k in range(n):
            live.log("/odom", k, b"\x00\x01\x00\x00" + bytes(8000))
    finally:
        live.close()
    assert client.wait_closed(10)
    assert client.counts.get("/odom", 0) == n
    assert [ns for t, ns, _ in client.messages if t == "/odom"] == list(range(n))


def test_a_port_in_use_is_refused_before_anything_starts(tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        out = subprocess.run([str(FO_QUAD), "run", "--duration", "1", "--bag", str(tmp_path / "bag"),
                              "--foxglove", str(port)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2, out.stdout + out.stderr
    assert f"--foxglove {port}: cannot listen on 127.0.0.1:{port}" in out.stderr
    assert not (tmp_path / "bag").exists()


@pytest.mark.ros
def test_the_foxglove_node_rejects_a_bad_port():
    out = subprocess.run([str(LIB / "foxglove"), "--ros-args", "-p", "foxglove_port:=70000"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "foxglove_port must be an integer in 0..65535" in out.stdout + out.stderr


@pytest.mark.ros
def test_the_foxglove_node_serves_a_graph_and_leaves_with_it(tmp_path, ros_domain):
    # A viewer of a hand-started graph: the foxglove executable, the graph started apart.
    from fo_quad_sim.launch.bringup import run_graph

    port = _free_port()
    log = open(tmp_path / "foxglove.log", "w")
    node = subprocess.Popen([str(LIB / "foxglove"), "--ros-args", "-p", f"foxglove_port:={port}"],
                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True, env=dict(os.environ))
    client = LiveClient(f"ws://127.0.0.1:{port}", topics=["/odom", "/scenario", "/reference_path", "/tf"]).start()
    try:
        assert client.subscribed.wait(60), (tmp_path / "foxglove.log").read_text()
        sc = Scenario(controller="fopid", duration=2.0)
        res = {}
        t = threading.Thread(target=lambda: res.update(r=run_graph(sc, bag=None, domain=ros_domain)))
        t.start()
        t.join(300)
        assert res["r"].ok, res["r"].error
        assert node.wait(timeout=30) == 0          # it leaves when the run is over
    finally:
        if node.poll() is None:
            node.send_signal(signal.SIGINT)
            node.wait(10)
        client.stop()
    assert client.error is None, client.error
    steps = _assert_states(client, simulate(sc), sc.control_dt)
    # The viewer is not in the graph: nobody waits for its readers to match the graph's writers,
    # so it can miss the first steps; from its first step on it is best effort: a viewer
    # starved of CPU skips some.
    first = min(steps)
    assert first < 1000, first
    assert len(steps) > 0.5 * (2000 - first), (first, len(steps))
    assert client.counts.get("/scenario") == 1 and client.counts.get("/reference_path") == 1
    assert client.counts.get("/tf", 0) >= 50
