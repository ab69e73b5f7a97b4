"""The import-layer check (``.importlinter``, run by ``make test``) passes on the tree and
fails on each kind of import that runs back up."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")
PACKAGES = ("fo_quad_msgs", "fo_quad_control", "fo_quad_sim")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed (pip install .[test])")


def _copy(tmp_path):
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / ".importlinter", tmp_path / ".importlinter")
    return tmp_path


def _lint(cwd):
    return subprocess.run([str(LINT), "--no-cache"], cwd=cwd, capture_output=True, text=True)


def test_the_tree_keeps_every_contract(tmp_path):
    out = _lint(_copy(tmp_path))
    assert out.returncode == 0, out.stdout + out.stderr
    assert "0 broken" in out.stdout


@pytest.mark.parametrize("module, line, contract", [
    ("fo_quad_msgs/convert.py", "from fo_quad_control.params import NOMINAL", "One-way layers"),
    ("fo_quad_control/laws/lqr.py", "from fo_quad_sim.model.scenario import Scenario", "One-way layers"),
    ("fo_quad_sim/model/dynamics.py", "import rclpy", "rclpy and ROS messages only under ros/"),
    ("fo_quad_control/ops/fractional.py", "from std_msgs.msg import String", "rclpy and ROS messages only under ros/"),
    ("fo_quad_sim/run/runner.py", "from fo_quad_sim.ros.plant import PlantNode", "rclpy and ROS messages only"),
    ("fo_quad_sim/model/plant.py", "from fo_quad_sim.run.metrics import rmse", "Inside fo_quad_sim"),
])
def test_an_import_back_up_breaks_a_contract(tmp_path, module, line, contract):
    tree = _copy(tmp_path)
    path = tree / module
    # Inside a function, as a lazy import would hide it: the check must still see it.
    path.write_text(path.read_text() + f"\n\ndef _sneaky():\n    {line}  # noqa\n")
    out = _lint(tree)
    assert out.returncode != 0
    broken = out.stdout.split("Broken contracts", 1)[1]
    assert contract in broken
    assert module.replace("/", ".")[:-3] in broken


def test_package_xml_lists_every_run_time_dependency():
    # colcon/rosdep users get their dependencies from package.xml, pip users from setup.py:
    # the two must name the same things.  A new requirement must be mapped here, too.
    import ast
    import re
    import xml.etree.ElementTree as ET

    keys = {"setuptools": ("python3-setuptools",), "numpy": ("python3-numpy",), "numba": ("python3-numba",),
            "scipy": ("python3-scipy",), "PyYAML": ("python3-yaml",), "rosbags": ("python3-rosbags-pip",),
            "mcap": ("python3-mcap-ros2-support-pip",), "zstandard": ("python3-zstandard",),
            "lz4": ("python3-lz4",), "matplotlib": ("python3-matplotlib",),
            "dask": ("python3-dask", "python3-distributed"), "tqdm": ("python3-tqdm",),
            "foxglove-sdk": ("python3-foxglove-sdk-pip",), "psutil": ("python3-psutil",)}
    tree = ast.parse((ROOT / "setup.py").read_text())
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    reqs = next(ast.literal_eval(k.value) for k in call.keywords if k.arg == "install_requires")
    deps = {e.text for e in ET.parse(ROOT / "package.xml").getroot().iter("exec_depend")}
    for req in reqs:
        name = re.match(r"[A-Za-z0-9_.-]+", req).group(0)
        assert name in keys, f"{name}: map it to its rosdep key"
        for key in keys[name]:
            assert key in deps, f"package.xml lacks {key} (for {req})"
    for ros_pkg in ("rclpy", "std_msgs", "geometry_msgs", "nav_msgs", "trajectory_msgs", "rosgraph_msgs",
                    "rcl_interfaces", "visualization_msgs", "tf2_msgs", "diagnostic_msgs", "launch", "launch_ros"):
        assert ros_pkg in deps


def _layout_sections():
    """The layout block of docs/architecture.md: top-level folder -> the text of its entry."""
    text = (ROOT / "docs" / "architecture.md").read_text()
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    sections, top = {}, None
    for line in block.splitlines():
        head = re.match(r"^([\w.]+/)", line)
        if head:
            top = head.group(1)
        if top:
            sections[top] = sections.get(top, "") + line + "\n"
    return sections


def test_the_architecture_layout_names_every_module():
    # The page's layout is written by hand: every module of the three packages must be named in
    # its package's entry (with its sub-package), and every file the entry names must exist.
    sections = _layout_sections()
    missing, stale = [], []
    for pkg in ("fo_quad_msgs", "fo_quad_control", "fo_quad_sim"):
        text = sections.get(pkg + "/", "")
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path.name == "__init__.py":
                continue
            rel = path.relative_to(ROOT / pkg)
            words = [p + "/" for p in rel.parts[:-1]] + [path.stem]
            if not all(re.search(r"(?<!\w)" + re.escape(w) + r"(?![\w])", text) for w in words):
                missing.append(str(path.relative_to(ROOT)))
        for name in re.findall(r"\b(\w+)\.py\b", text):
            if not any((ROOT / pkg).rglob(name + ".py")):
                stale.append(f"{pkg}: {name}.py")
    assert not missing, f"docs/architecture.md's layout does not name {missing}"
    assert not stale, f"docs/architecture.md's layout names files that are not there: {stale}"
