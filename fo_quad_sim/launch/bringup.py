"""``fo-quad run``: start the node graph as a launch file would, record, analyse.

Separate processes (default): one per node (``plant``, ``reference``,
``position_controller``, ``attitude_controller``, ``recorder``), each with the
parameter file this module writes from the scenario (``<node>: ros__parameters:``).
``compose=True`` runs the same nodes in this process under one executor.

Every child gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, the shipped Fast DDS
profile (loopback UDP and shared memory, no multicast) and a ``ROS_DOMAIN_ID`` taken
for this run (held by a lock file, so two runs at once never share one).
"""
from __future__ import annotations

import functools
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Union


from fo_quad_msgs.contract import LOOP_OUTPUTS
from fo_quad_msgs.errors import GraphError
from fo_quad_msgs.spawn import cpu_plan, module_argv, pin_to
from fo_quad_sim.model.scenario import Scenario
from fo_quad_sim.launch.domain import (DomainLease, clean_stale_shm, graph_env, graph_of_this_shell, profile_path,
                                      shell_record, stale_shm_files)
from fo_quad_sim.launch.node_params import START_ORDER, gain_as_declared, node_parameters, write_params


__all__ = ["stale_shm_files", "clean_stale_shm", "node_parameters", "write_params", "gain_as_declared",
           "DomainLease", "profile_path", "graph_env", "shell_record", "graph_of_this_shell", "run_graph",
           "GraphResult", "NODE_MODULES"]

NODE_MODULES: Dict[str, str] = {
    "recorder": "fo_quad_sim.ros.recorder",
    "reference": "fo_quad_sim.ros.reference",
    "position_controller": "fo_quad_control.ros.position",
    "attitude_controller": "fo_quad_control.ros.attitude",
    "plant": "fo_quad_sim.ros.plant",
}


@dataclass
class GraphResult:
    """Outcome of a graph run."""

    bag: Optional[str]
    codes: Dict[str, Optional[int]] = field(default_factory=dict)
    error: str = ""
    wall_time: float = 0.0
    log_dir: Optional[str] = None
    stopped: List[str] = field(default_factory=list)
    #: Nodes that did not exit when asked and were killed (their logs, kept, hold their stacks).
    hung: List[str] = field(default_factory=list)
    #: A composed run's messages delivered intra-process (None: the streams went over DDS).
    intra_process: Optional[int] = None
    #: Nodes that refused their parameters at start-up (exit 2): the graph was stopped at once.
    refused: List[str] = field(default_factory=list)
    #: Nodes that died before the plant began its run: the graph was stopped at once (no plant
    #: start-up timeout to wait out).
    died_early: List[str] = field(default_factory=list)
    #: The CPUs each node process was placed on (``pin``); a node not listed ran where the
    #: scheduler put it (all of them in a composed run).
    cpus: Dict[str, List[int]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the plant finished and no node failed."""
        return not self.error


#: The exit code of a node that refuses its parameters (every entry point's ConfigError).
BAD_PARAMETERS = 2


def _describe(code: Optional[int]) -> str:
    if code is None:
        return "still running"
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


def run_graph(sc: Scenario, *, bag: Optional[str], compose: bool = False, mode: str = "lockstep",
              timeout: float = 5.0, domain: Optional[int] = None, log_dir: Optional[str] = None,
              progress: Union[bool, Callable[[float], None]] = False,
              on_start: Optional[Callable[[Dict[str, subprocess.Popen]], None]] = None,
              foxglove: Optional[int] = None, intra_process: Optional[bool] = None,
              pin: str = "auto", external: Optional[Dict[str, List[str]]] = None) -> GraphResult:
    """Run the graph on ``sc`` until the plant finishes; return exit codes and the bag path.

    ``progress``: a callable gets the simulated time [s] the plant has reached, four times a
    second; ``True`` prints it every 2 s.  After a failed run without ``log_dir`` the node logs
    are kept, in ``GraphResult.log_dir``.

    ``domain``: a ROS_DOMAIN_ID to use as is (the caller holds it), or a :class:`DomainLease`
    the caller holds (the nodes then hold it too); by default one is leased for the run.
    ``on_start`` is called with the child processes once started.
    ``foxglove``: serve the run live on this port (the recorder does, see :mod:`fo_quad_sim.ros.live`).
    ``intra_process`` (composed runs): deliver the streams intra-process (default: yes in
    lockstep, see :func:`intra_process_wanted`); False: over DDS in the one process.
    ``pin``: on which CPUs each node process runs (:func:`fo_quad_msgs.spawn.cpu_plan`; ``auto``
    places them on a two-CPU machine, nothing elsewhere); a composed run is one process and
    stays where the scheduler puts it.
    ``external``: loop (``position_controller``, ``attitude_controller``) -> the command of a
    node of the user's own that holds that loop instead of ours (docs/contract.md); it gets the
    graph's environment (domain, loopback DDS) and no parameter file.
    """
    plan = cpu_plan(pin, START_ORDER)   # (a bad value fails before anything starts)
    held = domain if isinstance(domain, DomainLease) else None   # a lease the caller holds
    if held is not None:
        domain = held.domain
    lease = DomainLease() if domain is None else None
    try:
        env = graph_env(lease.domain if lease else domain)
        params = node_parameters(sc, bag=bag, mode=mode, timeout=timeout, foxglove=foxglove)
        external = dict(external or {})
        unknown = sorted(set(external) - set(LOOP_OUTPUTS))
        if unknown:
            raise GraphError(f"only the loops {sorted(LOOP_OUTPUTS)} can be your own nodes, not {unknown}")
        for loop in external:
            params.pop(loop)
        if compose:
            if external:
                raise GraphError("a node of your own runs as a process of its own: not with compose")
            if intra_process is not None:
                env["FO_QUAD_INTRA_PROCESS"] = "1" if intra_process else "0"
            return _run_composed(params, env, bag)
        # The children hold the domain's lock too (the same open lock file): if this process is
        # killed, the domain stays taken until the last of them has left.
        fds = (lease.fileno(),) if lease else (held.fileno(),) if held else ()
        return _run_processes(params, env, bag, log_dir, progress, timeout, on_start, sc.duration, fds, plan,
                              external)
    finally:
        if lease:
            lease.release()


def _progress_line(log: Path) -> Optional[str]:
    try:
        with open(log, "rb") as fh:
            fh.seek(0, os.SEEK_END)
            fh.seek(max(0, fh.tell() - 4096))
            lines = [ln for ln in fh.read().decode(errors="replace").splitlines() if "progress" in ln]
    except OSError:
        return None
    return lines[-1].split("progress", 1)[1].strip(" :") if lines else None


def _run_began(log: Path) -> bool:
    """Whether the plant's log says its run began (its ``starting:`` line)."""
    try:
        with open(log, "rb") as fh:
            return b"starting:" in fh.read()
    except OSError:
        return False


def _progress_t(log: Path) -> float:
    """Simulated time [s] of the plant's last progress line (0 before the first)."""
    line = _progress_line(log) or ""
    try:
        return float(line.split("t=", 1)[1].split()[0])
    except (IndexError, ValueError):
        return 0.0


def _child_setup(cpus=None) -> None:
    """In a node's child process, before it runs: SIGINT and SIGTERM at their defaults, whatever
    we inherited, so the SIGINT that stops a node is never ignored; and its CPUs, when placed
    (every thread it starts keeps them).
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    pin_to(cpus)


def _run_processes(params, env, bag, log_dir, progress, timeout, on_start, duration, fds=(),
                   plan=None, external=None) -> GraphResult:
    tmp = Path(tempfile.mkdtemp(prefix="fo_quad_"))
    pfile = write_params(params, tmp / "params.yaml")
    logs = Path(log_dir) if log_dir else tmp
    logs.mkdir(parents=True, exist_ok=True)
    procs: Dict[str, subprocess.Popen] = {}
    t0 = time.monotonic()
    external = external or {}
    plan = {n: c for n, c in (plan or {}).items() if n in params or n in external}
    result = GraphResult(bag=bag, cpus={n: sorted(c) for n, c in plan.items()})
    interrupted = False
    stopped: set = set()
    hung: List[str] = []
    try:
        for name in START_ORDER:
            if name not in params and name not in external:
                continue
            out = open(logs / f"{name}.log", "w")
            argv = external.get(name) or (   # our nodes run the code this process runs
                module_argv(NODE_MODULES[name], env) + ["--ros-args", "--params-file", str(pfile)])
            procs[name] = subprocess.Popen(
                argv,
                env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                preexec_fn=functools.partial(_child_setup, plan.get(name)), pass_fds=fds)
        plant = procs["plant"]
        if on_start:
            on_start(procs)
        last = 0.0
        others_done_at = None
        while plant.poll() is None:
            refused = [n for n, p in procs.items() if p.poll() == BAD_PARAMETERS]
            if refused:
                break   # a node refused its parameters: the graph cannot run, stop it now (below)
            if all(p.poll() is not None for n, p in procs.items() if n != "plant"):
                # Everyone else left (the run is over); a plant that lingers is stopped below.
                others_done_at = others_done_at or time.monotonic()
                if time.monotonic() - others_done_at > 10.0:
                    break
            dead = [n for n, p in procs.items() if n != "plant" and p.poll() not in (None, 0)]
            if dead and not _run_began(logs / "plant.log"):
                result.died_early = dead
                break   # the run never began: the plant would only wait out its start-up timeout
            if dead:
                # The plant's lockstep timeout names the silent topic; give it time to say so.
                try:
                    plant.wait(timeout=timeout + 10.0)
                except subprocess.TimeoutExpired:
                    pass
                break
            time.sleep(0.05)
            if callable(progress) and time.monotonic() - last > 0.25:
                last = time.monotonic()
                progress(_progress_t(logs / "plant.log"))
            elif progress and time.monotonic() - last > 2.0:
                last = time.monotonic()
                where = _progress_line(logs / "plant.log") or "starting"
                print(f"  {where} of {duration:g} s simulated, {time.monotonic() - t0:.0f} s wall",
                      file=sys.stderr, flush=True)
        refused = [n for n, p in procs.items() if p.poll() == BAD_PARAMETERS]
        if refused:
            result.refused = refused
        if refused or result.died_early:
            for name, p in procs.items():
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
                    stopped.add(name)
        elif "recorder" in procs:
            if plant.returncode is not None and plant.returncode < 0 and procs["recorder"].poll() is None:
                # The plant died without a last word: the recorder closes the bag now, not after 120 s.
                procs["recorder"].send_signal(signal.SIGINT)
                stopped.add("recorder")
            try:
                procs["recorder"].wait(timeout=120.0)  # it leaves by itself after finish_grace of silence
            except subprocess.TimeoutExpired:
                procs["recorder"].send_signal(signal.SIGINT)
    except KeyboardInterrupt:
        interrupted = True
        result.error = "interrupted"
    finally:
        # Nodes leave by themselves once the plant reports done; stop whoever is left.
        t_end = time.monotonic() + (0.0 if interrupted else 5.0)
        while time.monotonic() < t_end and any(p.poll() is None for p in procs.values()):
            time.sleep(0.05)
        for name, p in procs.items():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                stopped.add(name)
        for name, p in procs.items():
            try:
                p.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                # Hung (in a C call, since its stop path did not run): SIGUSR1 first, on which
                # every node writes its threads' stacks to its log (fo_quad_msgs.ros.node.DUMP_SIGNAL).
                p.send_signal(signal.SIGUSR1)
                time.sleep(0.5)
                p.kill()
                p.wait()
                hung.append(name)
        result.codes = {n: p.returncode for n, p in procs.items()}
        result.stopped = sorted(stopped)
        result.hung = hung
        result.wall_time = time.monotonic() - t0
        if any(c is not None and c < 0 for c in result.codes.values()):
            clean_stale_shm()  # a killed node leaves its Fast DDS segments behind
    if not interrupted:
        bad = {n: c for n, c in result.codes.items()
               if c != 0 and not (n in stopped and (n != "plant" or result.refused or result.died_early))}
        if bad:
            lines = []
            for n, c in bad.items():
                tail = ""
                try:
                    text = (logs / f"{n}.log").read_text().strip().splitlines()
                    errs = [ln for ln in text if "ERROR" in ln or "Error" in ln]
                    tail = (errs or text or [""])[-1]
                except OSError:
                    pass
                lines.append(f"{n}: {_describe(c)}" + (f" -- {tail}" if tail else ""))
            result.error = "; ".join(lines)
    result.log_dir = str(logs)
    if not log_dir:
        # The parameter file (and, without log_dir, the node logs) live in a temporary folder:
        # removed after a clean run, kept after a failed one so its logs can be read.
        if not result.error and not result.hung:
            shutil.rmtree(tmp, ignore_errors=True)
            result.log_dir = None
    else:
        shutil.rmtree(tmp, ignore_errors=True)
    for name in result.hung:
        print(f"fo-quad: {name} did not exit when asked and was killed; the stacks of its threads are at "
              f"the end of {Path(result.log_dir or logs) / (name + '.log')}", file=sys.stderr)
    return result


def intra_process_wanted(params, env=None) -> bool:
    """Whether a composed run delivers its streams intra-process: lockstep runs, unless the
    environment says ``FO_QUAD_INTRA_PROCESS=0`` (then the nodes talk over DDS in one process).
    """
    env = os.environ if env is None else env
    lockstep = params.get("plant", {}).get("mode", "lockstep") == "lockstep"
    return lockstep and env.get("FO_QUAD_INTRA_PROCESS", "1") != "0"


def _run_composed(params, env, bag) -> GraphResult:
    """All nodes in this process under one executor (:func:`fo_quad_sim.ros.composed.run_composed`)."""
    from fo_quad_sim.ros.composed import run_composed

    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID",
                                            "FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")})
    out = run_composed(params, START_ORDER, intra_process=intra_process_wanted(params, env))
    result = GraphResult(bag=bag, codes=out["codes"], error=out["error"], wall_time=out["wall_time"],
                         stopped=out["stopped"], intra_process=out["intra_process"])
    bad = {n: c for n, c in result.codes.items() if c not in (0, None) or (n == "plant" and c != 0)}
    if bad and not result.error:
        result.error = "; ".join(f"{n}: {_describe(c)}" for n, c in bad.items())
    return result
