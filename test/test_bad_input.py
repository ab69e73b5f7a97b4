"""Bad input gets a clear error (exit 2, the field or path named) before any work starts."""

import json
import math

import pytest

from fo_quad_sim.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _strict(text):
    def bad(name):
        raise ValueError(f"non-standard JSON constant {name}")
    return json.loads(text, parse_constant=bad)


@pytest.mark.parametrize("argv, needle", [
    (["sim", "--duration", "1e-9"], "scenario.duration must be at least one control period"),
    (["sim", "--duration", "0.0004"], "scenario.duration must be at least one control period"),
    (["sim", "--duration", "1e308"], "more control steps than fit in any memory"),
    (["sim", "--duration", "1e7"], "would need 2.24e+03 GiB"),
    (["paper", "--grids", ","], "--grids must list some of A, B, C, D"),
    (["margin", "--controller", "lqr", "--factor", "nan"], "--factor must be a finite number > 1"),
    (["margin", "--controller", "lqr", "--factor", "1"], "--factor must be a finite number > 1"),
    (["margin", "--controller", "lqr", "--factor", "-1"], "--factor must be a finite number > 1"),
    (["margin", "--controller", "lqr", "--probes", "1000000000"], "--probes must be in 1..256"),
    (["margin", "--controller", "lqr", "--jobs", "0"], "--jobs must be >= 1"),
    (["margin", "--controller", "lqr", "--payload", "inf"], "--payload must be finite"),
    (["margin", "--controller", "lqr", "--gains", "[1]"], "--gains takes a mapping of the law's parameters"),
    (["margin", "--controller", "lqr", "--gains", "{r: -1}"], "lqr.r must be > 0"),
    (["margin", "--controller", "rbf_adfobc", "--gains", "{tau_estimaton: no}"], "['tau_estimaton']"),
    (["margin", "--controller", "lqr", "--gains", "{a: [}"], "--gains is not valid YAML"),
    (["variants", "rl", "--duration", "nan"], "--duration must be a finite number of seconds > 0"),
    (["variants", "rl", "--jobs", "0"], "--jobs must be >= 1"),
    (["run", "--timeout", "nan"], "--timeout must be in (0, 3600] s"),
    (["run", "--timeout", "inf"], "--timeout must be in (0, 3600] s"),
    (["run", "--timeout", "-1"], "--timeout must be in (0, 3600] s"),
    (["run", "--timeout", "0"], "--timeout must be in (0, 3600] s"),
    (["bench", "--batch-seconds", "nan", "--no-graph", "--no-paper"], "--batch-seconds must be in (0, 600] s"),
    (["bench", "--batch-seconds", "inf", "--no-graph", "--no-paper"], "--batch-seconds must be in (0, 600] s"),
    (["bench-graph", "--repeat", "0"], "--repeat must be at least 1, got 0"),
    (["bench-graph", "--repeat", "-2", "--no-floor"], "--repeat must be at least 1, got -2"),
    (["run", "--pin", "fast"], "pin item 'fast': expected NODE=CPU[+CPU...]; pin is auto, off, or"),
    (["run", "--pin", "plnt=0"], "pin item 'plnt=0': no node 'plnt' in this graph (nodes: plant, reference,"),
    (["run", "--pin", "plant=4096"], "pin item 'plant=4096': CPU 4096 is not one this process may run on (CPUs 0"),
    (["run", "--pin", "plant=0,plant=0"], "pin item 'plant=0': plant is placed twice"),
    (["bench-graph", "--pin", "recorder=one"], "pin item 'recorder=one': CPUs are whole numbers joined by '+'"),
    (["bench-graph", "--pin", "recorder="], "pin item 'recorder=': expected NODE=CPU[+CPU...]"),
    (["swap", "pid9000"], "LAW must be one of"),
    (["swap", "lqr", "--set", "r=5"], "--set takes LAW.FIELD=VALUE"),
])
def test_bad_flags_exit_2_naming_the_flag(capsys, argv, needle):
    code, out, err = _run(capsys, *argv)
    assert code == 2, (code, err)
    assert needle in err and "Traceback" not in err
    assert out == ""


def test_duplicate_yaml_keys_are_refused_by_name(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text("payload: 2\ntau: 0.05\npayload: 3\n")
    code, _, err = _run(capsys, "sim", "--config", str(f))
    assert code == 2 and "duplicate key 'payload' (line 1 and line 3)" in err


def test_exponent_numbers_without_a_dot_read_as_numbers(tmp_path, capsys):
    # YAML 1.1 reads 1e-1 as a string; people mean 0.1.
    f = tmp_path / "s.yaml"
    f.write_text("tau: 1e-1\nduration: 2E-2\n")
    code, out, _ = _run(capsys, "sim", "--config", str(f), "--controller", "lqr", "--json")
    assert code == 0
    res = _strict(out)
    assert res["tau"] == 0.1 and res["duration"] == 0.02


@pytest.mark.parametrize("content, needle", [
    (b"\xff\xfepayload: 2\n", "is not UTF-8 text"),
    ("payload: 2\n".encode("utf-16"), "is not UTF-8 text"),
    (b"payload: 2\x00\x00\n", "holds NUL bytes"),
])
def test_a_config_that_is_not_text_is_refused(tmp_path, capsys, content, needle):
    f = tmp_path / "s.yaml"
    f.write_bytes(content)
    code, _, err = _run(capsys, "sim", "--config", str(f))
    assert code == 2 and needle in err and str(f) in err


def test_a_config_folder_or_fifo_is_named_for_what_it_is(tmp_path, capsys):
    import os
    code, _, err = _run(capsys, "sim", "--config", str(tmp_path))
    assert code == 2 and "is a directory" in err
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    code, _, err = _run(capsys, "sim", "--config", str(fifo))
    assert code == 2 and "is not a regular file" in err


def test_a_disturbance_channel_must_be_a_whole_number(tmp_path, capsys):
    f = tmp_path / "s.yaml"
    f.write_text("disturbances:\n  - {kind: constant, channel: 3.0, value: 1.0}\n")
    code, _, err = _run(capsys, "sim", "--config", str(f))
    assert code == 2 and "disturbances[0]: disturbance channel must be 1..6" in err


@pytest.mark.parametrize("argv, flag", [
    (["paper", "--grids", "A", "--out", "{file}"], "--out"),
    (["paper", "--grids", "A", "--out", "{file}/sub"], "--out"),
    (["analyze", "{bag}", "--csv", "{dir}"], "--csv"),
    (["analyze", "{bag}", "--plot", "{file}"], "--plot"),
    (["export", "{bag}", "--csv", "{file}"], "--csv"),
    (["run", "--bag", "{file}/bag"], "--bag"),
    (["run", "--logs", "{file}", "--bag", "{dir}/newbag"], "--logs"),
])
def test_an_output_that_cannot_be_written_is_refused_before_the_work(tmp_path, capsys, argv, flag):
    f = tmp_path / "afile"
    f.write_text("x")
    argv = [a.format(file=f, dir=tmp_path, bag=tmp_path / "nobag") for a in argv]
    code, _, err = _run(capsys, *argv)
    assert code == 2, err
    assert f"fo-quad: error: {flag} " in err and "Traceback" not in err


def test_a_second_report_in_the_same_folder_leaves_no_stale_file(tmp_path):
    from fo_quad_sim.cli.study import report_dir

    (tmp_path / "table8.csv").write_text("old")
    (tmp_path / "fig3_grid_a_tracks.png").write_text("old")
    (tmp_path / "notes.txt").write_text("mine")
    report_dir(str(tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_json_output_is_strict_json():
    # Non-finite numbers become null, and the object says where they were.
    from fo_quad_sim.cli.common import strict_json

    import numpy as np
    text = strict_json({"rmse": math.inf, "u_rms": [1.0, math.nan, np.float64("-inf")], "ok": np.float64(2.0),
                        "nested": {"x": float("nan")}})
    got = _strict(text)
    assert got["rmse"] is None and got["u_rms"] == [1.0, None, None] and got["ok"] == 2.0
    assert got["nested"]["x"] is None
    assert got["non_finite"] == ["rmse: inf", "u_rms[1]: nan", "u_rms[2]: -inf", "nested.x: nan"]


def test_messages_name_what_is_wrong(tmp_path, capsys):
    code, _, err = _run(capsys, "sim", "--dt", "0.002", "--control-dt", "0.001")
    assert code == 2 and "control_dt/dt = 0.5); choose control_dt = k*dt" in err and "tau" not in err
    meta_only = tmp_path / "meta_only"
    meta_only.mkdir()
    (meta_only / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n")
    code, _, err = _run(capsys, "analyze", str(meta_only))
    assert code == 2 and "has metadata.yaml but no .mcap file" in err
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "metadata.yaml").write_text("rosbag2: [unclosed\n")
    code, _, err = _run(capsys, "analyze", str(garbage))
    assert code == 2 and "metadata.yaml is not rosbag2 metadata" in err and "recorder killed" not in err


def test_the_text_summary_shows_values_as_given_and_the_window_that_applies(capsys):
    code, out, _ = _run(capsys, "sim", "--controller", "lqr", "--beta", "0.9999999", "--duration", "0.5")
    assert code == 0
    assert "beta 0.9999999 " in out
    assert "window 0-0.5 s (of 0-30 s; the run ends at 0.5 s)" in out


@pytest.mark.ros
def test_replay_of_an_absent_topic_lists_the_bag_topics(tmp_path, capsys):
    from test_analysis import _write_known_bag
    bag = _write_known_bag(tmp_path / "known", n=10)
    code, _, err = _run(capsys, "replay", str(bag), "--topics", "/nope")
    assert code == 2 and "no topic(s) ['/nope']" in err and "'/odom'" in err and "it has []" not in err


@pytest.mark.parametrize("argv, needle", [
    (["--executor", "dask"], "--executor dask needs --scheduler ADDRESS"),
    (["--executor", "dask", "--scheduler", "nonsense::x"], "no dask scheduler reached within 5 s"),
    (["--executor", "dask", "--scheduler", "tcp://127.0.0.1:1"], "no dask scheduler reached within 5 s"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler applies to --executor dask"),
])
def test_paper_checks_its_dask_scheduler_before_any_run(tmp_path, capsys, argv, needle):
    out = tmp_path / "rep"
    code, _, err = _run(capsys, "paper", "--grids", "A", "--out", str(out), *argv)
    assert code == 2 and needle in err and "Traceback" not in err
    assert not out.exists()        # nothing was started, not even the report folder


def test_a_yaml_alias_bomb_is_refused_quickly(tmp_path, capsys):
    lines, prev = ["a: &a [x, x, x, x, x, x, x, x, x, x]"], "a"
    for name in "bcdefghi":            # 10^9 values once expanded, in ten lines
        lines.append(f"{name}: &{name} [" + ", ".join([f"*{prev}"] * 10) + "]")
        prev = name
    lines.append("disturbances: *i")
    f = tmp_path / "bomb.yaml"
    f.write_text("\n".join(lines) + "\n")
    code, _, err = _run(capsys, "sim", "--config", str(f))
    assert code == 2 and "expands to more than 1,000,000 values" in err and len(err) < 500


@pytest.mark.parametrize("text, needle", [
    ("disturbances:\n" + "".join("  - {kind: constant, channel: 3, value: 0.001}\n" for _ in range(1001)),
     "scenario.disturbances has 1001 entries; at most 1000"),
    ("disturbances:\n  - {kind: gust, channel: 3, rms: 1.0, n: 100000000}\n",
     "gust n (sinusoids) must be a whole number in 1..1000"),
])
def test_disturbance_counts_are_bounded(tmp_path, capsys, text, needle):
    f = tmp_path / "s.yaml"
    f.write_text(text)
    code, _, err = _run(capsys, "sim", "--config", str(f))
    assert code == 2 and needle in err
