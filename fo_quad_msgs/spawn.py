"""How our tools start one of our modules in a child process (the bringup's nodes, the
benchmark's helper processes): with this interpreter and this process's copy of fo_quad; and
what such a process has cost so far (:func:`cpu_seconds`); and on which CPUs each may run
(:func:`cpu_plan`).

``python -m`` alone puts the current directory first on the child's ``sys.path``, so a
command started inside a checkout ran its nodes from the checkout's sources while it ran
itself from the installed package (two versions of one graph, if they differ), and any
directory holding a ``numpy`` or ``fo_quad_sim`` of its own could shadow ours.  The child runs
with ``-P`` (no such entry) and, when our packages were not imported from an installed
location, with their directory on ``PYTHONPATH``.

``python -m fo_quad_msgs.spawn`` prints the directory the packages come from.
"""

from __future__ import annotations

import contextlib
import os
import site
import sys
import sysconfig
from pathlib import Path
from typing import Dict, FrozenSet, List, Optional, Sequence, Tuple

from fo_quad_msgs.errors import ConfigError

__all__ = ["cpu_seconds", "package_root", "module_argv", "cpu_plan", "allowed_cpus", "pin_to",
           "describe_plan", "running_on", "TWO_CPU_GROUPS", "PIN_FORMS"]

#: ``pin="auto"`` where this process may run on exactly two CPUs: the first group's processes
#: share the first CPU, the second group's the second.  The plant and the position loop take
#: turns on a step's critical path (odometry out, the position loop's work, the plant waiting),
#: so they share a CPU; the attitude loop's work overlaps the position loop's, next to the
#: recorder and the reference (what it gains against the scheduler's placement:
#: docs/node_graph.md, *CPU placement*).  With any other number of CPUs ``auto`` places
#: nothing: the placement is for two.
TWO_CPU_GROUPS: Tuple[Tuple[str, ...], ...] = (("plant", "position_controller"),
                                                ("attitude_controller", "recorder", "reference"))
#: What a ``pin`` value may be (for error messages and help texts).
PIN_FORMS = "auto, off, or NODE=CPU[+CPU...] items joined by commas (e.g. plant=0,recorder=1)"


def package_root() -> Path:
    """The directory this process imports ``fo_quad_msgs`` (and its sibling packages) from."""
    return Path(__file__).resolve().parent.parent


def _installed_paths() -> set:
    """Where this interpreter finds installed packages by itself (site-packages)."""
    paths = set(getattr(site, "getsitepackages", list)())
    if getattr(site, "ENABLE_USER_SITE", False):
        paths.add(site.getusersitepackages())
    paths |= {sysconfig.get_paths().get(k) for k in ("purelib", "platlib")}
    return {str(Path(p).resolve()) for p in paths if p}


def module_argv(module: str, env: Dict[str, str]) -> List[str]:
    """The command that runs ``module`` (``-m``) as this process would import it; puts our
    packages' directory first on ``env["PYTHONPATH"]`` when a child would not find it by
    itself.  ``env`` is the child's environment, changed in place.
    """
    root = str(package_root())
    if root not in _installed_paths():
        rest = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
        env["PYTHONPATH"] = os.pathsep.join([root] + rest)
    return [sys.executable, "-P", "-m", module]


def allowed_cpus() -> Tuple[int, ...]:
    """The CPUs this process may run on (its affinity), sorted; () where the system does not tell."""
    try:
        return tuple(sorted(os.sched_getaffinity(0)))
    except (AttributeError, OSError):   # (not Linux)
        return ()


def cpu_plan(pin: str, nodes: Sequence[str], allowed: Optional[Sequence[int]] = None) -> Dict[str, FrozenSet[int]]:
    """The CPUs each of ``nodes`` is to run on, from a ``pin`` value; a node not in the result
    is left to the scheduler.

    ``pin``: ``auto`` (:data:`TWO_CPU_GROUPS` where ``allowed`` holds exactly two CPUs, else
    nothing), ``off`` (nothing), or ``NODE=CPU[+CPU...]`` items joined by commas, each CPU one of
    ``allowed`` (default: those this process may run on).  Anything else raises
    :class:`ConfigError` naming the item and what is allowed.
    """
    allowed = tuple(sorted(allowed_cpus() if allowed is None else allowed))
    if not isinstance(pin, str):
        raise ConfigError(f"pin must be {PIN_FORMS}; got {pin!r}")
    if pin == "off":
        return {}
    if pin == "auto":
        if len(allowed) != 2:
            return {}
        return {n: frozenset({allowed[i]}) for i, group in enumerate(TWO_CPU_GROUPS) for n in group if n in nodes}
    plan: Dict[str, FrozenSet[int]] = {}
    for item in pin.split(","):
        name, sep, cpus = (part.strip() for part in item.partition("="))
        if not sep or not name or not cpus:
            raise ConfigError(f"pin item {item!r}: expected NODE=CPU[+CPU...]; pin is {PIN_FORMS}")
        if name not in nodes:
            raise ConfigError(f"pin item {item!r}: no node {name!r} in this graph (nodes: {', '.join(nodes)})")
        if name in plan:
            raise ConfigError(f"pin item {item!r}: {name} is placed twice")
        try:
            chosen = frozenset(int(c) for c in cpus.split("+"))
        except ValueError:
            raise ConfigError(f"pin item {item!r}: CPUs are whole numbers joined by '+'") from None
        bad = sorted(chosen - set(allowed))
        if bad:
            raise ConfigError(f"pin item {item!r}: CPU {bad[0]} is not one this process may run on "
                              f"(CPUs {', '.join(map(str, allowed)) or 'unknown'})")
        plan[name] = chosen
    return plan


def describe_plan(plan: Dict[str, Sequence[int]]) -> str:
    """A placement in one line: ``plant, position_controller on CPU 0; recorder on CPU 1+2``;
    ``left to the scheduler`` when empty.
    """
    by_cpus: Dict[Tuple[int, ...], List[str]] = {}
    for name, cpus in plan.items():
        by_cpus.setdefault(tuple(sorted(cpus)), []).append(name)
    if not by_cpus:
        return "left to the scheduler"
    return "; ".join(f"{', '.join(names)} on CPU {'+'.join(map(str, cpus))}"
                     for cpus, names in sorted(by_cpus.items()))


def pin_to(cpus: Optional[FrozenSet[int]]) -> None:
    """Run the calling thread, and every thread it starts from now on, on ``cpus`` (None: as is).
    A process started from it keeps the placement (as ``taskset`` does), threads and all.
    """
    if cpus:
        os.sched_setaffinity(0, cpus)


@contextlib.contextmanager
def running_on(cpus: Optional[FrozenSet[int]]):
    """The calling thread, and the threads it starts meanwhile, on ``cpus`` within the block
    (None: as is); the calling thread's placement is restored after it.
    """
    if not cpus:
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cpus)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


#: The psutil handles :func:`cpu_seconds` has made, by pid (one read a call, not two).
_PROCESSES: Dict[int, object] = {}


def cpu_seconds(pid: int) -> Optional[float]:
    """CPU time [s] process ``pid`` has used so far (user and system, all its threads); None
    when it is gone.
    """
    import psutil

    try:
        proc = _PROCESSES.get(pid)
        if proc is None:
            proc = _PROCESSES[pid] = psutil.Process(pid)
        t = proc.cpu_times()
    except psutil.Error:
        _PROCESSES.pop(pid, None)
        return None
    return t.user + t.system


if __name__ == "__main__":
    print(package_root())
