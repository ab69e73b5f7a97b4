"""How our tools start one of our modules in a child process (the bringup's nodes, the
benchmark's helper processes): with this interpreter and this process's copy of fo_quad; and
what such a process has cost so far (:func:`cpu_seconds`).

``python -m`` alone puts the current directory first on the child's ``sys.path``, so a
command started inside a checkout ran its nodes from the checkout's sources while it ran
itself from the installed package (two versions of one graph, if they differ), and any
directory holding a ``numpy`` or ``fo_quad_sim`` of its own could shadow ours.  The child runs
with ``-P`` (no such entry) and, when our packages were not imported from an installed
location, with their directory on ``PYTHONPATH``.

``python -m fo_quad_msgs.spawn`` prints the directory the packages come from.
"""

from __future__ import annotations

import os
import site
import sys
import sysconfig
from pathlib import Path
from typing import Dict, List, Optional

__all__ = ["cpu_seconds", "package_root", "module_argv"]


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


def cpu_seconds(pid: int) -> Optional[float]:
    """CPU time [s] process ``pid`` has used so far (user and system, all its threads), from
    ``/proc/PID/stat``; None when it is gone (or on a system without ``/proc``).
    """
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields_ = fh.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields_[11]) + int(fields_[12])) / os.sysconf("SC_CLK_TCK")


if __name__ == "__main__":
    print(package_root())
