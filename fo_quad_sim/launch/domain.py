"""Where a graph runs: a ``ROS_DOMAIN_ID`` held by a lock for the run, the shipped Fast DDS
profile and the environment every node process gets, the shell's record of its last graph,
and the clean-up of shared-memory files a killed process left behind.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Dict, List, Optional


from fo_quad_msgs.errors import GraphError

__all__ = ["stale_shm_files", "clean_stale_shm", "DomainLease", "profile_path", "graph_env", "shell_record",
           "graph_of_this_shell"]


def stale_shm_files(shm_dir: str = "/dev/shm") -> List[Path]:
    """Fast DDS shared-memory files that no running process has open or mapped.

    A process killed with SIGKILL cannot remove its segments; these are they.
    """
    root = Path(shm_dir)
    files = [p for p in root.glob("fastrtps*")] if root.is_dir() else []
    if not files:
        return []
    import psutil

    used = set()
    for proc in psutil.process_iter():
        try:
            used.update(m.path.replace(" (deleted)", "") for m in proc.memory_maps(grouped=False)
                        if m.path.startswith(shm_dir))
            used.update(f.path for f in proc.open_files() if f.path.startswith(shm_dir))
        except psutil.Error:
            continue
    return [p for p in files if str(p) not in used]


def clean_stale_shm(shm_dir: str = "/dev/shm") -> int:
    """Remove stale Fast DDS shared-memory files (see :func:`stale_shm_files`); return how many."""
    n = 0
    for p in stale_shm_files(shm_dir):
        try:
            p.unlink()
            n += 1
        except OSError:
            pass
    return n


def profile_path() -> str:
    """Path of the shipped Fast DDS loopback profile (installed share, else the source tree)."""
    from fo_quad_msgs.ros.node import shipped_profile

    prof = shipped_profile()
    if prof is not None:
        return prof
    raise FileNotFoundError("fastdds_loopback.xml not found; is fo_quad installed?")


class DomainLease:
    """A ROS_DOMAIN_ID (1..101) held for this process by an exclusive lock file."""

    def __init__(self, preferred: Optional[int] = None):
        env = os.environ.get("ROS_DOMAIN_ID", "").strip()
        asked = preferred if preferred is not None else (int(env) if env.isdigit() else None)
        #: Why the domain is not the one asked for (the exported ROS_DOMAIN_ID), or "".
        self.moved = ""
        lock_dir = Path(tempfile.gettempdir()) / "fo_quad_domains"
        lock_dir.mkdir(exist_ok=True)
        if asked is not None and 0 <= asked <= 101:
            fh = self._take(lock_dir, asked)
            if fh is not None:
                self.domain, self._fh = asked, fh
                return
            self.moved = f"ROS_DOMAIN_ID {asked} is in use by another fo_quad graph"
        elif asked is not None:
            self.moved = f"ROS_DOMAIN_ID {asked} is outside the 0..101 the graphs use"
        start = asked if asked is not None and 1 <= asked <= 101 else os.getpid() % 101 + 1
        for i in range(101):
            dom = (start - 1 + i) % 101 + 1
            fh = self._take(lock_dir, dom)
            if fh is not None:
                self.domain, self._fh = dom, fh
                return
        raise GraphError("no free ROS_DOMAIN_ID in 1..101")

    @staticmethod
    def _take(lock_dir: Path, dom: int):
        fh = open(lock_dir / f"{dom}.lock", "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            return None
        return fh

    def fileno(self) -> int:
        """The lock file's descriptor (a child that inherits it holds the lock as well)."""
        return self._fh.fileno()

    def release(self) -> None:
        """Give the domain back."""
        if self._fh:
            fcntl.flock(self._fh, fcntl.LOCK_UN)
            self._fh.close()
            self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()


def _shell_record() -> Path:
    # keyed by the shell that started us: fo-quad run and fo-quad swap typed into one shell share it
    return Path(tempfile.gettempdir()) / "fo_quad_domains" / f"shell-{os.getuid()}-{os.getppid()}.json"


@contextlib.contextmanager
def shell_record(domain: int, bag: Optional[str]):
    """While a graph runs: where a ``fo-quad swap`` started from the same shell finds it."""
    path = _shell_record()
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps({"domain": domain, "pid": os.getpid(), "bag": bag}))
    try:
        yield path
    finally:
        try:
            if json.loads(path.read_text()).get("pid") == os.getpid():
                path.unlink()
        except (OSError, ValueError):
            pass


def graph_of_this_shell() -> Optional[Dict[str, Any]]:
    """The graph a ``fo-quad run`` started from this shell is running (``{"domain", "pid",
    "bag"}``), or None.
    """
    try:
        rec = json.loads(_shell_record().read_text())
        os.kill(int(rec["pid"]), 0)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return rec


def graph_env(domain: int, base: Optional[Dict[str, str]] = None) -> Dict[str, str]:
    """Environment of a graph process: loopback DDS, the shipped profile, the domain."""
    env = dict(os.environ if base is None else base)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain)
    prof = profile_path()
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = prof   # read by the Fast DDS 2.x of Jazzy
    env["FASTDDS_DEFAULT_PROFILES_FILE"] = prof    # the name newer Fast DDS reads
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


