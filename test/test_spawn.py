"""Child processes our tools start (the bringup's nodes, the benchmark's helpers) run the copy
of fo_quad their parent runs, whatever the directory they start in holds."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from graph_helpers import thread_cpus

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


# --- where the node processes run (``--pin``) ---

GRAPH = ("plant", "reference", "position_controller", "attitude_controller", "recorder")


def test_auto_places_the_nodes_two_and_three_to_a_cpu_on_a_two_cpu_machine_and_nowhere_else():
    from fo_quad_msgs.spawn import cpu_plan

    # the plant and the position loop share the first CPU, the others the second, whatever their numbers
    assert cpu_plan("auto", GRAPH, allowed=(5, 2)) == {
        "plant": {2}, "position_controller": {2},
        "attitude_controller": {5}, "recorder": {5}, "reference": {5}}
    # only the nodes of the graph (a graph without a recorder)
    assert set(cpu_plan("auto", GRAPH[:4], allowed=(0, 1))) == set(GRAPH[:4])
    for n in (1, 3, 4, 8, 64):   # placement was measured on two CPUs only
        assert cpu_plan("auto", GRAPH, allowed=tuple(range(n))) == {}
    assert cpu_plan("off", GRAPH, allowed=(0, 1)) == {}


def test_an_explicit_placement_reads_each_item_and_leaves_the_rest_to_the_scheduler():
    from fo_quad_msgs.spawn import cpu_plan, describe_plan

    plan = cpu_plan("plant=3, recorder=0+2", GRAPH, allowed=range(4))
    assert plan == {"plant": {3}, "recorder": {0, 2}}
    assert describe_plan(plan) == "recorder on CPU 0+2; plant on CPU 3"
    assert describe_plan(cpu_plan("auto", GRAPH, allowed=(0, 1))) == (
        "plant, position_controller on CPU 0; attitude_controller, recorder, reference on CPU 1")
    assert describe_plan({}) == "left to the scheduler"


@pytest.mark.parametrize("pin, needle", [
    ("", "pin item '': expected NODE=CPU[+CPU...]"),
    ("plant", "pin item 'plant': expected NODE=CPU[+CPU...]"),
    ("=1", "pin item '=1': expected NODE=CPU[+CPU...]"),
    ("plant=0,", "pin item '': expected NODE=CPU[+CPU...]"),
    ("plant=0+", "pin item 'plant=0+': CPUs are whole numbers joined by '+'"),
    ("plant=-1", "pin item 'plant=-1': CPU -1 is not one this process may run on (CPUs 0, 1)"),
    ("plant=2", "pin item 'plant=2': CPU 2 is not one this process may run on (CPUs 0, 1)"),
    ("foxglove=0", "pin item 'foxglove=0': no node 'foxglove' in this graph"),
    ("plant=0,plant=1", "pin item 'plant=1': plant is placed twice"),
    ("AUTO", "pin item 'AUTO': expected NODE=CPU[+CPU...]"),
])
def test_a_bad_placement_is_refused_naming_the_item(pin, needle):
    from fo_quad_msgs.errors import ConfigError
    from fo_quad_msgs.spawn import cpu_plan

    with pytest.raises(ConfigError) as exc:
        cpu_plan(pin, GRAPH, allowed=(0, 1))
    assert needle in str(exc.value)


def test_a_placed_block_runs_its_thread_and_the_threads_it_starts_there_then_restores_it():
    import threading

    from fo_quad_msgs.spawn import allowed_cpus, running_on

    allowed = set(allowed_cpus())
    assert allowed == os.sched_getaffinity(0)
    one = {min(allowed)}
    seen = {}
    with running_on(frozenset(one)):
        seen["inside"] = os.sched_getaffinity(0)
        th = threading.Thread(target=lambda: seen.setdefault("thread", os.sched_getaffinity(0)))
        th.start()
        th.join()
    assert seen == {"inside": one, "thread": one}
    assert os.sched_getaffinity(0) == allowed
    with running_on(None):
        assert os.sched_getaffinity(0) == allowed


def test_a_child_placed_before_it_runs_has_every_thread_there():
    from fo_quad_msgs.spawn import pin_to

    cpu = min(os.sched_getaffinity(0))
    code = "import threading, time; [threading.Thread(target=time.sleep, args=(3,)).start() for _ in range(3)]; " \
           "print('up', flush=True); time.sleep(3)"
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                             preexec_fn=lambda: pin_to(frozenset({cpu})))
    try:
        assert child.stdout.readline().strip() == "up"
        threads = thread_cpus(child.pid)
        assert len(threads) == 4 and all(t == {cpu} for t in threads)
    finally:
        child.kill()
        child.wait()
