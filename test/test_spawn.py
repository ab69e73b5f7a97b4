"""Child processes our tools start (the bringup's nodes, the benchmark's helpers) run the copy
of fo_quad their parent runs, whatever the directory they start in holds."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

from fo_quad_msgs import spawn
from fo_quad_msgs.spawn import module_argv, package_root

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("fo_quad_msgs", "fo_quad_control", "fo_quad_sim")


def _shadow(where: Path) -> None:
    """A directory holding a package of our name that says where it is."""
    (where / "fo_quad_msgs").mkdir(parents=True)
    (where / "fo_quad_msgs" / "__init__.py").write_text("")
    (where / "fo_quad_msgs" / "spawn.py").write_text("print('shadow')\n")


def _env() -> dict:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


def test_a_child_started_in_a_directory_with_our_package_names_runs_the_parents_copy(tmp_path):
    _shadow(tmp_path)
    env = _env()
    out = subprocess.run(module_argv("fo_quad_msgs.spawn", env), cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == str(package_root())
    # plain "python -m" would have run the directory's own
    plain = subprocess.run([sys.executable, "-m", "fo_quad_msgs.spawn"], cwd=tmp_path, env=env,
                           capture_output=True, text=True, timeout=120)
    assert plain.stdout.strip() == "shadow"


def test_a_parent_run_from_a_copy_that_is_not_installed_gives_its_children_that_copy(tmp_path):
    tmp_path = tmp_path.resolve()
    copy = tmp_path / "copy"
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, copy / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    elsewhere = tmp_path / "elsewhere"
    _shadow(elsewhere)
    parent = ("import os, subprocess\n"
              "from fo_quad_msgs.spawn import module_argv\n"
              "env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}\n"
              "argv = module_argv('fo_quad_msgs.spawn', env)\n"
              "module_argv('fo_quad_msgs.spawn', env)\n"   # twice: the directory goes in once
              "print(env['PYTHONPATH'])\n"
              f"print(subprocess.run(argv, cwd={str(elsewhere)!r}, env=env, capture_output=True,"
              " text=True).stdout.strip())\n")
    env = _env()
    env["PYTHONPATH"] = str(copy)
    out = subprocess.run([sys.executable, "-P", "-c", parent], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    pythonpath, child = out.stdout.split("\n")[:2]
    assert pythonpath == str(copy)
    assert child == str(copy)


def test_an_installed_copy_leaves_the_childs_path_alone(monkeypatch):
    monkeypatch.setattr(spawn, "_installed_paths", lambda: {str(package_root())})
    env = {"PYTHONPATH": "/somewhere"}
    argv = module_argv("fo_quad_sim.ros.plant", env)
    assert env == {"PYTHONPATH": "/somewhere"}
    assert argv == [sys.executable, "-P", "-m", "fo_quad_sim.ros.plant"]
