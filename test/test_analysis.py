"""Offline analysis: hand-built bags with known signals, plots, export, bad inputs, replay."""

import json
import math
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fo_quad_sim import cli
from fo_quad_sim.offline.analysis import BagError, analyze, export_csv, read_run

N = 1000
DT = 0.001


def _write_known_bag(path: Path, offset=(0.3, 0.4, 0.0), u1=5.0, amp=2.0, controller="lqr", n=N, skip=(),
                     on_step=None, final=None, compression=None, segment=1):
    """A bag written here with rosbags: p = p_ref + offset, u1 constant, u2 = amp sin
    (the topics in ``skip`` left out, as a bag from another tool might); ``on_step(k, writer)``
    runs after each step's messages; ``final``: the plant's last status (default done);
    ``compression``: written by the recorder's BagWriter instead, chunks so compressed;
    ``segment``: reference points a message (point i at the stamp plus i ms, as the reference
    node sends them; the last message holds what is left).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Time = T["builtin_interfaces/msg/Time"]
    Header = T["std_msgs/msg/Header"]
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    P, Pose = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Pose"]
    PWC, TW, TWC = T["geometry_msgs/msg/PoseWithCovariance"], T["geometry_msgs/msg/Twist"], \
        T["geometry_msgs/msg/TwistWithCovariance"]
    Odom = T["nav_msgs/msg/Odometry"]
    Wr, WrS = T["geometry_msgs/msg/Wrench"], T["geometry_msgs/msg/WrenchStamped"]
    Tf = T["geometry_msgs/msg/Transform"]
    Pt, Traj = T["trajectory_msgs/msg/MultiDOFJointTrajectoryPoint"], T["trajectory_msgs/msg/MultiDOFJointTrajectory"]
    Dur = T["builtin_interfaces/msg/Duration"]
    Str = T["std_msgs/msg/String"]
    cov = np.zeros(36)
    if compression is None:
        bag = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    else:
        from fo_quad_sim.offline.bagwriter import BagWriter

        bag = BagWriter(path, compression)
    with bag as w:
        c = {name: (w.add_connection(name, typ, typestore=ts) if compression is None else w.add_connection(name, typ))
             for name, typ in (
            ("/odom", "nav_msgs/msg/Odometry"), ("/reference", "trajectory_msgs/msg/MultiDOFJointTrajectory"),
            ("/cmd/thrust", "geometry_msgs/msg/WrenchStamped"), ("/cmd/torque", "geometry_msgs/msg/WrenchStamped"),
            ("/scenario", "std_msgs/msg/String"), ("/status/plant", "std_msgs/msg/String"))}
        real_write = w.write

        def write(conn, ns, data):
            if conn.topic not in skip:
                real_write(conn, ns, data)
        sc = {"controller": controller, "beta": 0.5, "payload": 2.0, "tau": 0.05, "duration": n * DT}
        write(c["/scenario"], 0, ts.serialize_cdr(Str(json.dumps(sc)), "std_msgs/msg/String"))
        for k in range(n):
            ns = k * 1_000_000
            hd = Header(Time(ns // 10**9, ns % 10**9), "world")
            t = ns / 1e9
            ref = (4 * math.sin(0.5 * t), 4 * math.cos(0.5 * t), 0.2 * t)
            pos = P(ref[0] + offset[0], ref[1] + offset[1], ref[2] + offset[2])
            odom = Odom(hd, "base_link", PWC(Pose(pos, Q(0.0, 0.0, 0.0, 1.0)), cov),
                        TWC(TW(V3(0.0, 0.0, 0.0), V3(0.0, 0.0, 0.0)), cov))
            write(c["/odom"], ns, ts.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
            if k % segment == 0:
                pts = []
                for i in range(min(segment, n - k)):
                    ti = (ns + i * 1_000_000) / 1e9
                    tf = Tf(V3(4 * math.sin(0.5 * ti), 4 * math.cos(0.5 * ti), 0.2 * ti), Q(0.0, 0.0, 1.0, 0.0))
                    pts.append(Pt([tf], [TW(V3(0.0, 0.0, 0.0), V3(0.0, 0.0, 0.0))],
                                  [TW(V3(0.0, 0.0, 0.0), V3(0.0, 0.0, 0.0))], Dur(0, i * 1_000_000)))
                write(c["/reference"], ns, ts.serialize_cdr(Traj(hd, ["base_link"], pts),
                                                              "trajectory_msgs/msg/MultiDOFJointTrajectory"))
            write(c["/cmd/thrust"], ns, ts.serialize_cdr(WrS(hd, Wr(V3(0.0, 0.0, u1), V3(0.0, 0.0, 0.0))),
                                                           "geometry_msgs/msg/WrenchStamped"))
            tq = V3(amp * math.sin(2 * math.pi * t), 0.0, 0.0)
            write(c["/cmd/torque"], ns, ts.serialize_cdr(WrS(hd, Wr(V3(0.0, 0.0, 0.0), tq)),
                                                           "geometry_msgs/msg/WrenchStamped"))
            if on_step is not None:
                on_step(k, w)
        st = final or {"state": "done", "steps": n}
        write(c["/status/plant"], (n - 1) * 1_000_000, ts.serialize_cdr(Str(json.dumps(st)), "std_msgs/msg/String"))
    return path


def test_a_bag_with_a_final_status_but_no_odometry_says_the_recorder_came_too_late(tmp_path):
    # a recorder started after the run's last step still hears the plant's latched final status
    late = _write_known_bag(tmp_path / "late", skip=("/odom", "/reference", "/cmd/thrust", "/cmd/torque"))
    with pytest.raises(BagError, match="no odometry but the plant's final status .'done'.: was the recorder "
                                       "started after the run's last step"):
        read_run(late)
    other = _write_known_bag(tmp_path / "other", skip=("/odom", "/status/plant"))
    with pytest.raises(BagError, match="holds no odometry .topic 'odom'.; is it a fo_quad run"):
        read_run(other)


def test_hand_built_bag_gives_hand_computed_metrics(tmp_path):
    bag = _write_known_bag(tmp_path / "known")
    out = analyze(bag)
    assert out["rmse"] == pytest.approx(0.5, abs=1e-12)          # |(0.3, 0.4, 0)| = 0.5
    t = np.arange(N) * DT
    u2 = 2.0 * np.sin(2 * np.pi * t)
    assert out["u_rms"][0] == pytest.approx(5.0, abs=1e-12)
    assert out["u_rms"][1] == pytest.approx(float(np.sqrt(np.mean(u2 ** 2))), abs=1e-12)
    assert out["u_rms"][2:] == [0.0, 0.0]
    assert out["controller"] == "lqr" and out["stable"] is True and out["steps"] == N
    # A window selects samples: t in [0.5, 1.0) only.
    half = analyze(bag, (0.5, 1.0))
    assert half["u_rms"][1] == pytest.approx(float(np.sqrt(np.mean(u2[500:] ** 2))), abs=1e-12)


@pytest.mark.parametrize("segment", [10, 7, N])
def test_a_reference_sent_in_segments_reads_as_one_sample_a_step(tmp_path, segment):
    # The reference node sends segments (point i at the stamp plus its time_from_start); the
    # analysis must place every point at its own step, the last, shorter segment too, and
    # give what the one-point-a-message bag gives.
    one = read_run(_write_known_bag(tmp_path / "one"))
    seg = read_run(_write_known_bag(tmp_path / f"seg{segment}", segment=segment))
    assert len(seg.t) == len(one.t) == N
    np.testing.assert_array_equal(seg.t, one.t)
    np.testing.assert_array_equal(seg.ref, one.ref)
    assert analyze(tmp_path / f"seg{segment}")["rmse"] == pytest.approx(0.5, abs=1e-12)


def test_cli_table_json_csv_and_plots(tmp_path, capsys):
    a = _write_known_bag(tmp_path / "a", offset=(0.3, 0.4, 0.0), controller="lqr")
    b = _write_known_bag(tmp_path / "b", offset=(0.0, 1.0, 0.0), controller="fopid")
    assert cli.main(["analyze", str(a), str(b), "--json", "--csv", str(tmp_path / "t.csv"),
                     "--plot", str(tmp_path / "fig")]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["controller"] for r in rows] == ["lqr", "fopid"]
    assert [round(r["rmse"], 9) for r in rows] == [0.5, 1.0]
    lines = (tmp_path / "t.csv").read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("bag,controller")
    figs = sorted(p.name for p in (tmp_path / "fig").iterdir())
    assert figs == ["controls.png", "error.png", "track3d.png"]  # no RBF internals recorded
    assert all((tmp_path / "fig" / f).stat().st_size > 10_000 for f in figs)
    assert cli.main(["analyze", str(a)]) == 0
    table = capsys.readouterr().out
    assert "| a | lqr |" in table and "0.5000" in table


def test_cli_table_says_how_a_run_ended(tmp_path, capsys):
    # The table alone shows an interrupted run as stable with metrics: the line under it says
    # it stopped early and over how many steps; a diverged run gets its cause, a complete none.
    done = _write_known_bag(tmp_path / "done")
    stopped = _write_known_bag(tmp_path / "stopped", n=700, final={
        "state": "interrupted", "steps": 700, "error": "interrupted at t = 0.699 s (SIGINT)"})
    bad = _write_known_bag(tmp_path / "bad", n=300, final={
        "state": "error", "steps": 300, "error": "diverged at t = 0.299 s: |attitude| > 1.5 rad"})
    assert cli.main(["analyze", str(done), str(stopped), str(bad)]) == 0
    out = capsys.readouterr().out
    assert "| stopped | lqr | 0.5 | 2 | 0.05 | yes | 0.5000 |" in out
    assert "| bad | lqr | 0.5 | 2 | 0.05 | NO | – |" in out
    assert "\nstopped: interrupted at t = 0.699 s (SIGINT); metrics of the 700 steps recorded\n" in out
    assert "\nbad: diverged at t = 0.299 s: |attitude| > 1.5 rad; no metrics\n" in out
    assert "done:" not in out


def test_track_plot_spans_the_helix(tmp_path):
    from fo_quad_sim.offline.plots import plot_track

    run = read_run(_write_known_bag(tmp_path / "a", n=13000))  # 13 s: more than a half turn
    fig = plot_track([("a", run)])
    ax = fig.axes[0]
    ref_line = ax.get_lines()[0]
    xs, ys, _ = ref_line.get_data_3d()
    assert max(xs) - min(xs) == pytest.approx(8.0, abs=0.1)   # helix radius 4 m
    assert max(np.hypot(xs, ys)) == pytest.approx(4.0, abs=1e-9)
    track = ax.get_lines()[1].get_data_3d()
    assert np.allclose(np.hypot(track[0] - xs, track[1] - ys), 0.5)


def _swapped_run():
    """3 s at 1 kHz: the position loop swaps lqr -> fopid at 1 s, the attitude loop at 2 s; the
    error is 0.1, 0.2, 0.3 m (along x) in the three intervals."""
    from fo_quad_sim.offline.analysis import RunData

    n = 3000
    t = np.arange(n) * 1e-3
    x = np.zeros((n, 12))
    x[:, 0] = np.where(t < 1.0 - 1e-9, 0.1, np.where(t < 2.0 - 1e-9, 0.2, 0.3))
    ref = np.zeros((n, 4))

    def diag(at):
        lqr = (t < at - 1e-9).astype(float)
        return {"t": t, "active.fopid": 1.0 - lqr, "active.lqr": lqr, "active.rbf_adfobc": np.zeros(n),
                "swap": 1.0 - lqr}

    return RunData(path="mem", t=t, x=x, ref=ref, u=np.zeros((n, 4)),
                   diagnostics={"position": diag(1.0), "attitude": diag(2.0)})


def test_error_figure_per_law_segment():
    from fo_quad_sim.offline.plots import law_intervals, plot_segments

    run = _swapped_run()
    parts = law_intervals(run)
    assert [(p["t_start"], p["position"], p["attitude"]) for p in parts] == [
        (0.0, "lqr", "lqr"), (1.0, "fopid", "lqr"), (2.0, "fopid", "fopid")]
    fig = plot_segments("swapped", run)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == ["position loop lqr, attitude loop lqr: t = 0 to 1 s, RMSE 0.1000 m",
                      "position loop fopid, attitude loop lqr: t = 1 to 2 s, RMSE 0.2000 m",
                      "position loop fopid, attitude loop fopid: t = 2 to 2.999 s, RMSE 0.3000 m"]
    # each panel holds its own steps only: |e| is the interval's constant
    for ax, (lo, e) in zip(fig.axes, ((0.0, 0.1), (1.0, 0.2), (2.0, 0.3))):
        tt, norm = ax.get_lines()[-1].get_data()
        assert tt[0] == pytest.approx(lo) and np.allclose(norm, e)
        assert len(tt) == 1000


def test_export_csv(tmp_path):
    bag = _write_known_bag(tmp_path / "a", n=50)
    files = export_csv(bag, tmp_path / "csv")
    rows = (tmp_path / "csv" / "run.csv").read_text().splitlines()
    assert files[0].name == "run.csv" and len(rows) == 51
    head = rows[0].split(",")
    first = dict(zip(head, (float(v) for v in rows[1].split(","))))
    assert first["x"] == pytest.approx(0.3) and first["y"] == pytest.approx(4.4) and first["u1"] == 5.0


def test_bad_bag_paths_give_clear_errors(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    notbag = tmp_path / "notes.txt"
    notbag.write_text("hello")
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage.mcap").write_bytes(np.random.default_rng(0).bytes(5000))
    for p in (tmp_path / "missing", empty, notbag, garbage):
        with pytest.raises(BagError, match=str(p.name)):
            read_run(p)
        assert cli.main(["analyze", str(p)]) == 2
        err = capsys.readouterr().err
        assert err.startswith("fo-quad: error:") and p.name in err and "Traceback" not in err


def test_truncated_bag_is_read_up_to_last_complete_chunk(tmp_path, capsys):
    good = _write_known_bag(tmp_path / "good", n=20000)
    trunc = tmp_path / "trunc"
    trunc.mkdir()
    mcap = next(good.glob("*.mcap"))
    data = mcap.read_bytes()
    (trunc / mcap.name).write_bytes(data[: len(data) // 2])    # and no metadata.yaml
    out = analyze(trunc)
    assert out["truncated"] and "last complete chunk" in out["warning"] and "trunc" in out["warning"]
    assert 0 < out["steps"] < 20000
    run = read_run(trunc)
    full = read_run(good)
    n = len(run.t)
    np.testing.assert_array_equal(run.x, full.x[:n])           # what was read is exact
    assert cli.main(["analyze", str(trunc)]) == 0
    assert "warning" in capsys.readouterr().err


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_a_recorder_killed_outright_keeps_every_message_it_flushed(tmp_path, compression):
    # What a SIGKILLed recorder leaves: the file as it stands on disk, no metadata.yaml, no
    # summary.  Without a flush the writer holds up to 1 MiB of messages in memory (about 1500
    # steps here), so a recorder killed before that would leave a bag with nothing in it.
    killed = {}

    def on_step(k, w):
        if k == 299:
            w.flush()
            size = next((tmp_path / "bag").glob("*.mcap")).stat().st_size
            w.flush()   # nothing pending: nothing written
            assert next((tmp_path / "bag").glob("*.mcap")).stat().st_size == size
        if k in (299, 399):   # the bytes on disk now (399: 100 steps written since the flush)
            d = tmp_path / f"killed{k}"
            d.mkdir()
            (d / "killed.mcap").write_bytes(next((tmp_path / "bag").glob("*.mcap")).read_bytes())
            killed[k] = d

    _write_known_bag(tmp_path / "bag", n=600, on_step=on_step, compression=compression)
    for k in (299, 399):
        out = analyze(killed[k])
        assert out["truncated"] and "last complete chunk" in out["warning"]
        assert out["steps"] == 300                  # every step flushed, and only those
    np.testing.assert_array_equal(read_run(killed[399]).x, read_run(tmp_path / "bag").x[:300])


def test_cli_subprocess_exit_code_2_without_traceback(tmp_path):
    exe = Path(sys.prefix) / "bin" / "fo-quad"
    out = subprocess.run([str(exe), "analyze", str(tmp_path / "nope")], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "nope" in out.stderr


@pytest.mark.ros
def test_replay_round_trip(tmp_path, ros_domain):
    """Replay a graph bag and record it again: counts, stamps and payloads match."""
    from fo_quad_sim.launch.bringup import graph_env, run_graph
    from fo_quad_sim.model.scenario import Scenario

    src = tmp_path / "src"
    res = run_graph(Scenario(controller="lqr", duration=0.5), bag=str(src), domain=ros_domain)
    assert res.ok, res.error
    again = tmp_path / "again"
    env = graph_env(ros_domain)
    rec = subprocess.Popen([sys.executable, "-m", "fo_quad_sim.ros.recorder", "--ros-args", "-p", f"bag:={again}"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        from fo_quad_sim.ros.replay import replay
        n = replay(src, rate=4.0, wait_subscribers=1, wait_timeout=30.0)
        assert rec.wait(timeout=60) == 0, rec.stdout.read()
    finally:
        if rec.poll() is None:
            rec.kill()
    from rosbags.highlevel import AnyReader

    def dump(path):
        with AnyReader([path]) as r:
            out = {}
            for c, ts, raw in r.messages():
                out.setdefault(c.topic, []).append((ts, bytes(raw)))
            return out

    a, b = dump(src), dump(again)
    from fo_quad_msgs.ros.types import msg_class

    def installed(typ):
        try:
            return bool(msg_class(typ))
        except ImportError:   # tf2_msgs has no PyPI wheel: replay skips /tf here, with a warning
            return False
    with AnyReader([src]) as r:
        types = {c.topic: c.msgtype for c in r.connections}
    assert n == sum(len(v) for t, v in a.items() if installed(types[t]))
    for topic, n_msgs in (("/clock", 500), ("/odom", 500), ("/reference", 50), ("/cmd/thrust", 500),
                          ("/cmd/attitude", 500), ("/cmd/torque", 500), ("/diagnostics/position", 500),
                          ("/diagnostics/attitude", 500)):   # the reference: 10 steps a segment
        assert len(a[topic]) == len(b[topic]) == n_msgs, topic
        assert [ts for ts, _ in a[topic]] == [ts for ts, _ in b[topic]], topic
        assert [d for _, d in a[topic]] == [d for _, d in b[topic]], topic
    assert analyze(again)["rmse"] == pytest.approx(analyze(src)["rmse"], abs=1e-12)


@pytest.mark.parametrize("skip, needle", [
    (("/reference",), "it has no reference"),
    (("/reference", "/cmd/thrust", "/cmd/torque"), "it has no reference, cmd/thrust, cmd/torque"),
    (("/cmd/torque",), "it has no cmd/torque"),
])
def test_a_bag_missing_streams_says_which_and_exits_2(tmp_path, capsys, skip, needle):
    bag = _write_known_bag(tmp_path / "partial", n=50, skip=skip)
    with pytest.raises(BagError, match=needle):
        analyze(bag)
    for argv in (["analyze", str(bag)], ["export", str(bag), "--csv", str(tmp_path / "csv")]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert needle in err and "Traceback" not in err
    assert not (tmp_path / "csv" / "run.csv").exists()   # no header-only CSV


def test_a_window_outside_the_bag_is_an_error(tmp_path, capsys):
    bag = _write_known_bag(tmp_path / "known", n=200)
    assert cli.main(["analyze", str(bag), "--window", "10:20"]) == 2
    assert "--window 10:20 holds no step of" in capsys.readouterr().err
    assert cli.main(["analyze", str(bag), "--window", "0:inf"]) == 2
    assert "both finite" in capsys.readouterr().err


def _chunks(mcap_path):
    from mcap.reader import SeekingReader
    with open(mcap_path, "rb") as fh:
        return SeekingReader(fh).get_summary().chunk_indexes


def _damaged_bag(tmp_path):
    """A known bag, and a copy with 4 KB of random bytes inside its middle chunk."""
    good = _write_known_bag(tmp_path / "good", n=20000)
    mcap = next(good.glob("*.mcap"))
    idx = _chunks(mcap)
    assert len(idx) >= 3
    hit = idx[len(idx) // 2]
    data = bytearray(mcap.read_bytes())
    start = hit.chunk_start_offset + hit.chunk_length // 2 - 2048
    data[start:start + 4096] = np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes()
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / mcap.name).write_bytes(bytes(data))
    (bad / "metadata.yaml").write_bytes((good / "metadata.yaml").read_bytes())
    return good, bad, idx


def test_damaged_bytes_mid_file_lose_only_their_chunk(tmp_path, capsys):
    # 4 KB of random bytes inside one chunk: every other chunk, before and after, is read.
    good, bad, idx = _damaged_bag(tmp_path)
    run, full = read_run(bad), read_run(good)
    assert "1 damaged chunk(s) skipped" in run.warning
    t_full = set(np.round(full.t * 1e9).astype(int))
    t_got = set(np.round(run.t * 1e9).astype(int))
    lost = t_full - t_got
    # what is lost is one chunk's time span, strictly inside the run: steps after it are read
    assert lost and min(lost) > 0 and max(lost) < max(t_full)
    assert len(lost) < len(t_full) / len(idx) * 1.5
    assert max(t_got) == max(t_full)
    rows = {int(round(t * 1e9)): i for i, t in enumerate(full.t)}
    for i, t in enumerate(run.t):
        np.testing.assert_array_equal(run.x[i], full.x[rows[int(round(t * 1e9))]])
    out = analyze(bad)
    assert out["truncated"] and out["rmse"] == pytest.approx(0.5, abs=1e-12)   # the offset is 0.5 m everywhere
    assert cli.main(["export", str(bad), "--csv", str(tmp_path / "csv")]) == 0
    assert "damaged chunk(s) skipped" in capsys.readouterr().err


@pytest.mark.ros
def test_replay_of_a_damaged_bag_publishes_the_intact_chunks_and_says_so(tmp_path, ros_domain):
    # Before: an exception from the MCAP reader part-way through publishing.  Now the bag is read
    # through first, and the intact chunks before and after the damage are what goes out.
    from fo_quad_sim.offline.bagread import salvage as _salvage
    from fo_quad_sim.ros.replay import replay

    good, bad, _ = _damaged_bag(tmp_path)
    said = []
    n = replay(bad, rate=1000.0, topics=["/odom"], log=said.append)
    intact = sum(1 for m in _salvage(bad)[0] if m[0] == "/odom")
    assert n == intact and 0 < n < 20000
    assert "1 damaged chunk(s) skipped" in said[0] and f"replaying the {n} messages" in said[1], said
    said.clear()
    assert replay(good, rate=1000.0, topics=["/odom"], log=said.append) == 20000 and said == []
    # a bag whose recorder died before writing metadata.yaml: its chunks, with a warning
    (bad / "metadata.yaml").unlink()
    said.clear()
    assert replay(bad, rate=1000.0, topics=["/odom"], log=said.append) == n
    assert "1 damaged chunk(s) skipped" in said[0], said


def test_a_bag_cut_short_gives_the_metrics_of_what_it_holds(tmp_path):
    good = _write_known_bag(tmp_path / "good", n=20000)
    trunc = tmp_path / "trunc"
    trunc.mkdir()
    mcap = next(good.glob("*.mcap"))
    data = mcap.read_bytes()
    (trunc / mcap.name).write_bytes(data[: int(len(data) * 0.99)])
    out = analyze(trunc)
    assert out["truncated"] and out["stable"] is True
    assert out["rmse"] == pytest.approx(0.5, abs=1e-12)
    assert out["cause"].startswith("the bag ends at t = ") and "truncated" in out["cause"]
    inside = analyze(trunc, window=(1.0, 5.0))
    assert inside["rmse"] == pytest.approx(0.5, abs=1e-12)


def test_the_shipped_foxglove_layout_is_the_generated_one():
    # config/foxglove/fo_quad.json names data[i] of the fixed diagnostics layouts: regenerated
    # (python -m fo_quad_sim.offline.foxglove) whenever a layout changes, or this fails.
    from fo_quad_sim.offline.foxglove import EXPECTED_TYPES, layout, topics_used

    shipped = json.loads((Path(__file__).parents[1] / "config" / "foxglove" / "fo_quad.json").read_text())
    assert shipped == layout()
    used = topics_used(shipped)
    assert set(used) == set(EXPECTED_TYPES)
    panels = shipped["configById"]
    assert any(k.startswith("3D!") for k in panels) and sum(k.startswith("Plot!") for k in panels) >= 5
    ids = set()

    def leaves(node):
        if isinstance(node, str):
            ids.add(node)
        else:
            leaves(node["first"])
            leaves(node["second"])
    leaves(shipped["layout"])
    assert ids == set(panels)     # every panel is placed, and only those


def test_the_derived_topics_follow_the_odometry_at_their_rates():
    from rosbags.typesys import Stores, get_typestore

    from fo_quad_sim.offline.derived import Deriver

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    d = Deriver(ts)
    out = []
    for k in range(2500):                       # 2.5 s at 1 kHz, x = t
        ns = k * 1_000_000
        odom = T["nav_msgs/msg/Odometry"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9,
                                                                                     nanosec=ns % 10**9),
                                            frame_id="world"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=k * 1e-3, y=0.0, z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](
                linear=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
                angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)), covariance=np.zeros(36)))
        out += d.odom(ns, bytes(ts.serialize_cdr(odom, "nav_msgs/msg/Odometry")))
    out += d.final()
    by = {}
    for topic, ns, _raw in out:
        by.setdefault(topic, []).append(ns)
    assert len(by["pose"]) == len(by["/tf"]) == 125 and by["pose"][:3] == [0, 20_000_000, 40_000_000]
    assert by["flown_path"] == [1_000_000_000, 2_000_000_000, 2_499_000_000]   # each second, and the end
    last = ts.deserialize_cdr(out[-1][2], "nav_msgs/msg/Path")
    assert [round(p.pose.position.x, 9) for p in last.poses] == [round(0.1 * i, 9) for i in range(25)]


def test_layout_preview_draws_the_layout_paths_from_the_bag(tmp_path):
    from fo_quad_sim.offline.layout_preview import preview, series

    bag = _write_known_bag(tmp_path / "known", n=400)
    run = read_run(bag)
    data, _last = series(bag)
    pos = {label: (t, v) for label, t, v in data["Plot!position"]}
    t, x = pos["x"]
    assert np.array_equal(t, run.t) and np.array_equal(x, run.x[:, 0])    # header stamps, every message
    assert np.array_equal(pos["y ref"][1], run.ref[:, 1])
    thrust = dict((label, v) for label, _t, v in data["Plot!thrust"])
    assert np.array_equal(thrust["u1"], run.u[:, 0])
    axes = preview(bag, tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 20_000
    assert axes["Plot!position"].get_title() == "position against reference [m]"
    # the bag has no diagnostics: those panels say so instead of drawing nothing silently
    assert any("no data" in txt.get_text() for txt in axes["Plot!delay"].texts)
    assert any("no data" in txt.get_text() for txt in axes["3D!flight"].texts)   # no derived paths either
    assert axes["3D!flight"].get_legend() is None


def _decompressed(chunk) -> bytes:
    """The records of an MCAP chunk (as the mcap library's StreamReader emits it), uncompressed."""
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(chunk.data)
    assert chunk.compression == ""
    return bytes(chunk.data)


def _mcap_records(f):
    from mcap.reader import make_reader

    with open(f, "rb") as fh:
        r = make_reader(fh, validate_crcs=True)
        msgs = [(c.topic, m.log_time, m.publish_time, m.sequence, m.data) for _s, c, m in r.iter_messages()]
        meta = [(m.name, m.metadata) for m in r.iter_metadata()]
        return msgs, meta, r.get_summary()


def _two_ways(tmp_path, compression):
    """The same messages written by the recorder's BagWriter and by rosbags' own Writer: three
    topics plus one added late, out of time order, payloads that compress, chunks closed by
    size and by flushes.  Returns the two bag directories and the messages sent.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    from fo_quad_msgs.ros.qos import profile
    from fo_quad_sim.offline.bagio import typestore
    from fo_quad_sim.offline.bagwriter import BagWriter
    from fo_quad_sim.ros.recorder import offered_qos

    def rosbags_qos(kind):   # the QoS the graph's publishers offer, as rosbags describes it
        p = profile(kind)

        def span(d):
            return QosTime(d.nanoseconds // 10**9, d.nanoseconds % 10**9)
        return Qos(QosHistory[p.history.name], p.depth, QosReliability[p.reliability.name],
                   QosDurability[p.durability.name], span(p.deadline), span(p.lifespan),
                   QosLiveliness[p.liveliness.name], span(p.liveliness_lease_duration),
                   p.avoid_ros_namespace_conventions)

    ts = typestore()
    String = ts.types["std_msgs/msg/String"]
    rng = np.random.default_rng(11)
    plan = [(int(rng.integers(0, 3)), int(rng.integers(0, 10**9)),
             bytes(ts.serialize_cdr(String(data="z" * int(rng.integers(0, 3000)) + str(k)), "std_msgs/msg/String")))
            for k in range(3000)]
    ours, theirs = BagWriter(tmp_path / "ours" / "bag", compression), \
        Writer(tmp_path / "theirs" / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
    theirs.open()
    add = {"ours": lambda t, q: ours.add_connection(t, "std_msgs/msg/String", offered_qos(profile(q))),
           "theirs": lambda t, q: theirs.add_connection(t, "std_msgs/msg/String", typestore=ts,
                                                        offered_qos_profiles=[rosbags_qos(q)])}
    sent = []
    for way, w in (("ours", ours), ("theirs", theirs)):
        conns = [add[way](t, q) for t, q in (("/a", "control"), ("/b", "latest"), ("/c", "diagnostics"))]
        late = None
        for k, (c, t, raw) in enumerate(plan):
            w.write(conns[c], t, raw)
            if way == "ours":
                sent.append((("/a", "/b", "/c")[c], t, raw))
            if k == 1500:
                late = add[way]("/late", "latched")
            if late is not None and k % 5 == 0:
                short = bytes(ts.serialize_cdr(String(data=f"late {k}"), "std_msgs/msg/String"))
                w.write(late, t, short)
                if way == "ours":
                    sent.append(("/late", t, short))
            if way == "ours" and k % 400 == 399:
                w.flush()
        w.set_custom_data("fo_quad.test", "kept")
        w.close()
    return tmp_path / "ours" / "bag", tmp_path / "theirs" / "bag", sent


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_the_recorders_bag_reads_as_the_bag_rosbags_writes(tmp_path, compression):
    # The recorder writes with the mcap package's Writer and its own metadata.yaml; rosbags
    # must read it as it reads a bag of its own writer: the same connections (type, message
    # definition, type hash, offered QoS), messages, counts, times and custom data.
    import yaml
    from rosbags.rosbag2 import Reader

    ours, theirs, sent = _two_ways(tmp_path, compression)
    read = {}
    for way, bag in (("ours", ours), ("theirs", theirs)):
        with Reader(bag) as r:
            read[way] = dict(
                conns=[(c.topic, c.msgtype, c.msgdef, c.digest, c.msgcount, c.ext) for c in r.connections],
                msgs=[(c.topic, t, bytes(raw)) for c, t, raw in r.messages()],
                times=(r.message_count, r.start_time, r.end_time, r.duration))
    assert read["ours"] == read["theirs"]
    assert read["ours"]["msgs"] == sorted(sent, key=lambda m: m[1]) and len(sent) > 3000
    meta = {way: yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            for way, bag in (("ours", ours), ("theirs", theirs))}
    for m in meta.values():
        m.pop("ros_distro")   # (the writer's name: "jazzy", "rosbags")
    assert meta["ours"] == meta["theirs"] and meta["ours"]["custom_data"] == {"fo_quad.test": "kept"}


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_the_recorders_bag_has_every_crc_and_every_reader_reads_it(tmp_path, compression):
    # Each chunk compressed as asked, with the CRC of its records; the data section's and the
    # summary's CRCs; the independent reader (mcap-ros2-support) decodes every message with
    # every CRC checked, and the rosbag2 metadata record holds metadata.yaml's content.
    import zlib

    import yaml
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    from fo_quad_sim.offline.bagio import typestore

    ours, theirs, sent = _two_ways(tmp_path, compression)
    f = next(ours.glob("*.mcap"))
    msgs, meta, summary = _mcap_records(f)   # every CRC checked on the way
    assert sorted((t, lt, d) for t, lt, _pt, _s, d in msgs) == sorted(sent)
    recs = list(StreamReader(open(f, "rb"), emit_chunks=True).records)
    chunks = [r for r in recs if type(r).__name__ == "Chunk"]
    assert len(chunks) == len(summary.chunk_indexes) > 7   # by size and by every flush
    assert all(c.compression == ("" if compression == "none" else compression) for c in chunks)
    assert [c.uncompressed_crc for c in chunks] == [zlib.crc32(_decompressed(c)) for c in chunks]
    assert all(c.uncompressed_crc for c in chunks)
    data = f.read_bytes()
    start = struct.unpack_from("<Q", data, len(data) - 8 - 20)[0]   # the footer's summary start
    data_end = next(r for r in recs if type(r).__name__ == "DataEnd")
    assert data_end.data_section_crc == zlib.crc32(data[:start - 13]) != 0
    assert struct.unpack_from("<I", data, len(data) - 12)[0] == zlib.crc32(data[start:len(data) - 12])
    if compression != "none":
        assert len(data) < 0.5 * sum(len(m[2]) for m in sent)
    with open(f, "rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()], validate_crcs=True)
        decoded = [(c.topic, m.log_time, d.data) for _s, c, m, d in r.iter_decoded_messages(log_time_order=False)]
    ts = typestore()
    assert sorted(decoded) == sorted((t, lt, ts.deserialize_cdr(raw, "std_msgs/msg/String").data)
                                     for t, lt, raw in sent)
    ((name, record),) = meta
    info = yaml.safe_load((ours / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert name == "rosbag2" and yaml.safe_load(record["serialized_metadata"]) == info


def test_diagnostics_read_from_their_bytes_equal_a_full_decode():
    # analyze reads a stream's diagnostics from the bytes after the layout it has seen; every
    # message must give what a full decode gives, layout changes and unlabelled values included.
    from rosbags.typesys import Stores, get_typestore

    from fo_quad_msgs.convert import DiagnosticsReader, diagnostics_from_msg

    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    typ = "std_msgs/msg/Float64MultiArray"
    rng = np.random.default_rng(7)

    def message(labels, n):
        dims = [T["std_msgs/msg/MultiArrayDimension"](label=lab, size=1, stride=1) for lab in labels]
        data = rng.normal(size=n) * 10.0 ** rng.integers(-6, 6, size=n)
        return bytes(ts.serialize_cdr(T[typ](layout=T["std_msgs/msg/MultiArrayLayout"](dim=dims, data_offset=0),
                                             data=data), typ))

    a, b = ["t", "law", "x.z1", "u1"], ["t", "law", "y.z1", "u1", "extra"]
    stream = ([message(a, 4) for _ in range(5)] + [message(b, 5) for _ in range(4)]
              + [message(a[:3], 4), message(a, 4), message(a, 4), message(["t", "t"], 2)])
    calls = []

    def deserialize(raw, mt):
        calls.append(mt)
        return ts.deserialize_cdr(raw, mt)

    read = DiagnosticsReader(deserialize)
    for raw in stream:
        assert read(raw, typ) == diagnostics_from_msg(ts.deserialize_cdr(raw, typ))
    # full decodes: the first of a, of b, the unlabelled one, a again, the repeated label
    assert len(calls) == 5
