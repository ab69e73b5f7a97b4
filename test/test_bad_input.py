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
    (["margin", "--controller", "lqr", "--payload", "inf"], "--payload must be finite"),
    (["run", "--timeout", "nan"], "--timeout must be in (0, 3600] s"),
    (["run", "--timeout", "inf"], "--timeout must be in (0, 3600] s"),
    (["run", "--timeout", "-1"], "--timeout must be in (0, 3600] s"),
    (["run", "--timeout", "0"], "--timeout must be in (0, 3600] s"),
    (["bench", "--batch-seconds", "nan", "--no-graph", "--no-paper"], "--batch-seconds must be in (0, 600] s"),
    (["bench", "--batch-seconds", "inf", "--no-graph", "--no-paper"], "--batch-seconds must be in (0, 600] s"),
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


def test_sim_json_of_a_diverging_run_parses_strictly(capsys):
    code, out, _ = _run(capsys, "sim", "--controller", "lqr", "--payload", "1e308", "--duration", "0.05", "--json")
    res = _strict(out)
    assert res["stable"] is False and code == 0   # a diverging run is a result, not an error
