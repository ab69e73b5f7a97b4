"""Progress bars: shown on a terminal, never under --json or into a pipe."""

import os
import re
import pty
import select
import subprocess
import sys
from pathlib import Path

import pytest

EXE = Path(sys.prefix) / "bin" / "fo-quad"
PAPER = ["paper", "--grids", "A", "--duration", "0.2", "--no-margins", "--ensemble", "0"]


def _on_a_terminal(argv, env=None, timeout=300):
    """Run ``fo-quad argv`` with stdout and stderr on a pseudo-terminal; (exit code, output)."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([str(EXE), *argv], stdin=subprocess.DEVNULL, stdout=slave, stderr=slave, env=env)
    os.close(slave)
    chunks = []
    while True:
        r, _, _ = select.select([master], [], [], timeout)
        if not r:
            proc.kill()
            raise AssertionError("no output for %s s" % timeout)
        try:
            data = os.read(master, 65536)
        except OSError:   # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=60), b"".join(chunks).decode(errors="replace")


def test_paper_shows_a_bar_on_a_terminal(tmp_path):
    code, out = _on_a_terminal(PAPER + ["--out", str(tmp_path / "r")])
    assert code == 0, out
    assert "paper: 100%|" in out and "steps simulated" in out and "wall, ETA" in out, out
    assert re.search(r"(\d+)/\1 runs done", out), out


def test_no_bar_under_json_or_into_a_pipe(tmp_path):
    code, out = _on_a_terminal(PAPER + ["--out", str(tmp_path / "r1"), "--json"])
    assert code == 0 and "%|" not in out and "ETA" not in out
    res = subprocess.run([str(EXE), *PAPER, "--out", str(tmp_path / "r2")], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0 and "%|" not in res.stderr and "\r" not in res.stderr, res.stderr


@pytest.mark.ros
def test_run_shows_simulated_time_on_a_terminal(tmp_path, ros_domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    code, out = _on_a_terminal(["run", "--controller", "lqr", "--duration", "3", "--bag", str(tmp_path / "bag")],
                               env=env)
    assert code == 0, out
    assert "run lqr: 100%|" in out and "3.0/3 s simulated" in out and "wall, ETA" in out, out


def test_montecarlo_and_tune_show_bars_on_a_terminal(tmp_path):
    code, out = _on_a_terminal(["montecarlo", "--samples", "2", "--duration", "0.3", "--laws", "lqr", "--jobs", "1",
                                "--out", str(tmp_path / "mc")])
    assert code == 0, out
    assert "montecarlo: 100%|" in out and "300/300 steps simulated" in out, out   # 2 runs of 300 steps, one batch
    conf = tmp_path / "t.yaml"
    conf.write_text('{"tune": {"law": "lqr", "params": {"r": [1.0, 5.0]}, "scenarios": [{}], "generations": 2, '
                    '"population": 5, "duration": 0.3}}')
    code, out = _on_a_terminal(["tune", "--config", str(conf), "--jobs", "1", "--out", str(tmp_path / "g.yaml")])
    assert code == 0, out
    assert "tune lqr: 100%|" in out and "2/2 generations" in out and "best cost" in out, out
