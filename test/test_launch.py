"""``launch/sim.launch.py``: installed where ``ros2 launch fo_quad sim.launch.py`` finds it, with
the arguments the nodes and the CLI name; run through the launch API where launch_ros exists."""

import ast
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

from fo_quad_sim.offline.analysis import analyze

SOURCE = Path(__file__).resolve().parents[1] / "launch" / "sim.launch.py"
INSTALLED = Path(sys.prefix) / "share" / "fo_quad" / "launch" / "sim.launch.py"
ARGUMENTS = ("controller", "position_controller", "attitude_controller", "payload", "tau", "beta", "duration",
             "mode", "bag", "namespace", "use_sim_time", "params_file")


def _declared(path):
    """The argument names of the file's ARGUMENTS table, read without importing launch."""
    tree = ast.parse(path.read_text())
    table = next(n.value for n in tree.body if isinstance(n, ast.Assign) and n.targets[0].id == "ARGUMENTS")
    return tuple(row.elts[0].value for row in table.elts)


def test_the_launch_file_is_installed_with_every_argument():
    assert INSTALLED.read_text() == SOURCE.read_text()
    assert _declared(SOURCE) == ARGUMENTS
    assert (Path(sys.prefix) / "share" / "fo_quad" / "config" / "launch_params.yaml").is_file()


RUN = """
import sys
from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
args = dict(a.split(":=", 1) for a in sys.argv[2:])
ls = LaunchService()
ls.include_launch_description(LaunchDescription([IncludeLaunchDescription(
    PythonLaunchDescriptionSource(sys.argv[1]), launch_arguments=args.items())]))
sys.exit(ls.run())
"""


@pytest.mark.ros
@pytest.mark.skipif(importlib.util.find_spec("launch_ros") is None,
                    reason="launch_ros is not importable: launch and launch_ros are not on the package "
                           "registry these machines reach (a full Jazzy install has them)")
def test_ros2_launch_runs_the_scenario_to_the_end(tmp_path, ros_domain):
    bag = tmp_path / "bag"
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    out = subprocess.run([sys.executable, "-c", RUN, str(INSTALLED), "controller:=lqr", "payload:=4", "tau:=0.1",
                          "duration:=3.0", f"bag:={bag}"], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-4000:]
    r = analyze(bag)
    assert (r["controller"], r["payload"], r["tau"], r["stable"], r["steps"]) == ("lqr", 4.0, 0.1, True, 3000)
