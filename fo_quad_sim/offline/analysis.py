"""Offline analysis of recorded runs: read a rosbag2 (MCAP) bag with rosbags alone.

No ROS runtime is needed.  :func:`~fo_quad_sim.offline.rundata.read_run` aligns the streams
by stamp (:mod:`~fo_quad_sim.offline.rundata`); :func:`analyze` turns that into the same summary
keys as ``fo-quad sim``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, Optional, Tuple

import numpy as np

from fo_quad_msgs.errors import BagError, ConfigError
from fo_quad_sim.offline.rundata import RunData, controller_label, read_run
from fo_quad_sim.run.metrics import DEFAULT_WINDOW, control_rms, rmse, window_mask

__all__ = ["BagError", "RunData", "read_run", "analyze", "export_csv", "format_table", "format_segments",
           "format_realtime", "realtime_stats",
           "controller_label"]


def analyze(path: str | Path, window: Optional[Tuple[float, float]] = None) -> Dict[str, Any]:
    """Metrics of a recorded run, with the same keys as ``fo-quad sim --json``."""
    run = read_run(path)
    sc = run.scenario
    w = tuple(window or sc.get("window") or DEFAULT_WINDOW)
    if window is not None and len(run.t) and not window_mask(run.t, w).any():
        raise ConfigError(f"--window {w[0]:g}:{w[1]:g} holds no step of {path} (it has t = {run.t[0]:g} to "
                          f"{run.t[-1]:g} s)")
    state = run.plant_status.get("state")
    # An interrupted run did not diverge: its metrics are those of the steps it completed.
    # So is one whose plant vanished mid-run (killed: its last status still says running).
    lost = state in ("running", "waiting")
    stable = state in ("done", "interrupted") or lost if state else True
    cause = None
    if state in ("error", "interrupted"):
        cause = run.plant_status.get("error")
    elif lost and not run.warning:
        t_last = float(run.t[-1]) if len(run.t) else 0.0
        cause = (f"interrupted at t = {t_last:.3f} s: the plant stopped without a final status "
                 f"(killed?); metrics of the steps recorded")
        state = "interrupted"
    segments = run.segments()
    out = {
        "bag": str(path), "controller": controller_label(segments) or sc.get("controller"), "beta": sc.get("beta"),
        "payload": sc.get("payload"), "tau": sc.get("tau"), "duration": sc.get("duration"),
        "stable": bool(stable), "cause": cause, "steps": int(len(run.t)), "window": list(w),
    }
    if run.external_loops():
        out["external"] = run.external_loops()
    if state == "interrupted":
        out["interrupted"] = True
    expected = run.plant_status.get("steps")
    if run.warning:
        out["warning"] = run.warning
        out["truncated"] = True
        if run.plant_status.get("state") not in ("done", "error", "interrupted"):
            # Nothing in the bag says the run diverged: the metrics are those of the steps it
            # holds, and the cause says where the bag ends.
            t_last = float(run.t[-1]) if len(run.t) else 0.0
            out["cause"] = f"the bag ends at t = {t_last:.3f} s (truncated or damaged); metrics of the steps recorded"
    notes = []
    cdt = float(sc.get("control_dt") or 0.001)
    if len(run.t) and run.t[0] > 0.5 * cdt:
        notes.append(f"the bag starts at t = {run.t[0]:.3f} s: the first {int(round(run.t[0] / cdt))} control "
                     f"steps were not recorded (the recorder joined after the run began)")
    if expected is not None and int(expected) > len(run.t) and not run.warning:
        notes.append(f"{int(expected) - len(run.t)} of {int(expected)} control steps are missing from the bag; "
                     f"metrics use the {len(run.t)} complete ones")
    if notes and not run.warning:
        out["warning"] = f"{path}: " + "; ".join(notes)
    if stable and len(run.t):
        out["rmse"] = rmse(run.t, run.x[:, [0, 2, 4]], run.ref[:, :3], w)
        out["u_rms"] = control_rms(run.t, run.u, w)
    else:
        out["rmse"], out["u_rms"] = None, [None] * 4
    for seg in segments:
        # each segment's own metrics, over the steps it ran
        sw = (seg["t_start"], seg["t_end"] + 0.5 * cdt)
        ok = stable and bool(window_mask(run.t, sw).any())
        seg["rmse"] = rmse(run.t, run.x[:, [0, 2, 4]], run.ref[:, :3], sw) if ok else None
        seg["u_rms"] = control_rms(run.t, run.u, sw) if ok else [None] * 4
    out["segments"] = segments
    rt = realtime_stats(run)
    if rt:
        out["realtime"] = rt
    return out


def format_outcome(r: Dict[str, Any]) -> Optional[str]:
    """One line on how a run ended when it did not run its course (its ``cause``: interrupted,
    diverged, truncated), with the steps the metrics cover; None for a complete run.
    """
    cause = r.get("cause")
    if not cause:
        return None
    if r.get("rmse") is None:
        return f"{cause}; no metrics"
    if "metrics of the steps recorded" in cause:   # (the cause of a killed plant or a cut bag says so)
        return cause
    return f"{cause}; metrics of the {r.get('steps')} steps recorded"


def format_realtime(r: Dict[str, Any]) -> Optional[str]:
    """One line on a realtime run's timing (None for lockstep)."""
    rt = r.get("realtime")
    if not rt:
        return None

    def ms(q):
        return "/".join("–" if q[k] is None else f"{1e3 * q[k]:.2f}" for k in ("p50", "p99", "max"))

    return (f"realtime    command age p50/p99/max thrust {ms(rt['command_age_s']['thrust'])} ms, torque "
            f"{ms(rt['command_age_s']['torque'])} ms; effective delay thrust {ms(rt['effective_delay_s']['thrust'])}"
            f" ms; lateness {ms(rt['lateness_s'])} ms; {rt['deadline_misses']} of {rt['steps']} steps more than "
            f"a period late; loops at {rt['loop_rate_hz']['thrust']:g} / {rt['loop_rate_hz']['torque']:g} Hz")


def _spread(a: np.ndarray) -> Dict[str, Optional[float]]:
    a = a[np.isfinite(a)]
    if not a.size:
        return {"p50": None, "p99": None, "max": None}
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


def realtime_stats(run: RunData) -> Optional[Dict[str, Any]]:
    """A realtime run's timing from the plant's ``diagnostics/plant`` (None for lockstep).

    ``command_age_s``: simulated time between the odometry a command was computed from and the
    step it acted on (the graph's latency; 0 in lockstep), per path, p50/p99/max;
    ``effective_delay_s``: that plus the scenario's transport delay on the path (``tau`` on
    ``delay_channels``: the thrust path is u1, the torque path u2..u4, the larger where they
    differ); ``lateness_s``: how late on the wall clock each step was applied;
    ``deadline_misses``: steps applied more than one control period late; ``loop_rate_hz``:
    commands each loop computed per second (the control rate when it kept up).
    """
    d = run.diagnostics.get("plant") or {}
    if "cmd_age_thrust" not in d:
        return None
    sc = run.scenario or {}
    tau = float(sc.get("tau") or 0.0)
    chans = set(sc.get("delay_channels") or (1,))
    cdt = float(sc.get("control_dt") or 0.001)
    delay = {"thrust": tau if 1 in chans else 0.0, "torque": tau if chans & {2, 3, 4} else 0.0}
    age = {"thrust": _spread(np.asarray(d["cmd_age_thrust"])), "torque": _spread(np.asarray(d["cmd_age_torque"]))}
    eff = {p: {k: (None if v is None else v + delay[p]) for k, v in q.items()} for p, q in age.items()}
    late = np.asarray(d["lateness"])
    span = max(len(late), 1) * cdt
    rates = {p: round(sum(n for t, n in run.counts.items() if t.endswith(f"cmd/{p}")) / span, 1)
             for p in ("thrust", "torque")}
    return {"steps": int(len(late)), "command_age_s": age, "effective_delay_s": eff,
            "lateness_s": _spread(late), "deadline_misses": int(np.count_nonzero(late > cdt)),
            "loop_rate_hz": rates}


def format_segments(rows: list) -> str:
    """Markdown table of the segments of runs with a run-time swap (empty if none has one)."""
    lines = []
    for r in rows:
        segs = r.get("segments") or []
        if len(segs) <= len({s["loop"] for s in segs}):
            continue
        if not lines:
            lines = ["| bag | loop | law | from t [s] | to t [s] | steps | RMSE | gains |",
                     "|---|---|---|---|---|---|---|---|"]
        for s in segs:
            g = "–" if s.get("gains") is None else ", ".join(f"{k}={v}" for k, v in sorted(s["gains"].items()))
            rm = "–" if s.get("rmse") is None else f"{s['rmse']:.4f}"
            lines.append(f"| {Path(str(r['bag'])).name} | {s['loop']} | {s['law']} | {s['t_start']:.3f} | "
                         f"{s['t_end']:.3f} | {s['steps']} | {rm} | {g} |")
    return "\n".join(lines)


def export_csv(path: str | Path, out_dir: str | Path, *, with_warning: bool = False):
    """Write ``run.csv`` (t, the 12-state, reference, u1..u4, one row per control step) and
    ``diagnostics_<loop>.csv`` for a bag; return the files written (and, ``with_warning``,
    the reader's warning for a salvaged bag, or None).
    """
    import csv

    run = read_run(path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    head = (["t"] + ["x", "vx", "y", "vy", "z", "vz", "phi", "dphi", "theta", "dtheta", "psi", "dpsi"]
            + ["x_ref", "y_ref", "z_ref", "yaw_ref", "u1", "u2", "u3", "u4"])
    f = out / "run.csv"
    with open(f, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for i in range(len(run.t)):
            w.writerow([repr(float(v)) for v in (run.t[i], *run.x[i], *run.ref[i], *run.u[i])])
    files.append(f)
    for loop, cols in run.diagnostics.items():
        keys = sorted(cols)
        f = out / f"diagnostics_{loop}.csv"
        with open(f, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(keys)
            for i in range(len(cols[keys[0]]) if keys else 0):
                w.writerow([repr(float(cols[k][i])) for k in keys])
        files.append(f)
    return (files, run.warning) if with_warning else files


def format_table(rows: list) -> str:
    """Markdown table of several analysed runs, in the layout of Tables 19-20."""
    lines = ["| bag | controller | β | payload | τ | stable | RMSE | u1 | u2 | u3 | u4 |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def f(v, fmt="{:.4f}"):
        return "–" if v is None else fmt.format(v)

    for r in rows:
        u = r.get("u_rms") or [None] * 4
        lines.append(f"| {Path(str(r['bag'])).name} | {r.get('controller')} | {f(r.get('beta'), '{:g}')} | "
                     f"{f(r.get('payload'), '{:g}')} | {f(r.get('tau'), '{:g}')} | "
                     f"{'yes' if r.get('stable') else 'NO'} | {f(r.get('rmse'))} | "
                     + " | ".join(f(v) for v in u) + " |")
    return "\n".join(lines)
