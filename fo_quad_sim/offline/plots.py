"""Figures of recorded or simulated runs (matplotlib, no display needed).

Each function takes a list of ``(label, RunData)`` and overlays the runs on one figure,
in the manner of the paper's Figures 9 and 10: 3-D track against the reference,
position error over time, u1..u4 over time, and the RBF-ADFOBC internals (adaptive
estimates and fractional terms) where the runs recorded them.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Sequence, Tuple

import numpy as np

__all__ = ["plot_track", "plot_error", "plot_controls", "plot_internals", "plot_segments", "law_intervals",
           "plot_all", "run_label"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def run_label(run) -> str:
    """Label of a run: the laws that ran (see :func:`controller_label`), then the scenario's
    beta, payload and tau.
    """
    from fo_quad_sim.offline.analysis import controller_label

    sc = run.scenario or {}
    ctrl = controller_label(run.segments()) or sc.get("controller", "?")
    beta = f" β={sc.get('beta'):g}" if "rbf_adfobc" in ctrl and sc.get("beta") is not None else ""
    pl, tau = sc.get("payload"), sc.get("tau")
    extra = f" d3={pl:g} τ={tau:g}" if pl is not None and tau is not None else ""
    return f"{ctrl}{beta}{extra}"


def _mark_swaps(axes, runs) -> None:
    """A dotted line at each run-time swap, labelled with the law (and loop) taking over."""
    for _, run in runs:
        t0 = run.t[0] if len(run.t) else 0.0
        for s in run.segments():
            if s["t_start"] <= t0 + 1e-9:   # the law the run started with
                continue
            for i, ax in enumerate(axes):
                ax.axvline(s["t_start"], color="0.4", ls=":", lw=0.9)
                if i == 0:
                    ax.annotate(f"{s['loop'][:3]} → {s['law']}", (s["t_start"], 1.0),
                                xycoords=("data", "axes fraction"), fontsize=7, rotation=90, va="top",
                                ha="right", color="0.3")


def plot_track(runs: Sequence[Tuple[str, object]]):
    """3-D track of each run against the (first run's) reference."""
    plt = _plt()
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ref = runs[0][1].ref
    ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], "k--", lw=1.2, label="reference")
    for label, run in runs:
        ax.plot(run.x[:, 0], run.x[:, 2], run.x[:, 4], lw=1.0, label=label)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("3-D track")
    ax.legend(loc="upper left", fontsize=8)
    return fig


def plot_error(runs):
    """Position error |p - p_d| and its components over time."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    names = ("x", "y", "z")
    for label, run in runs:
        err = run.x[:, [0, 2, 4]] - run.ref[:, :3]
        for i in range(3):
            axes[i].plot(run.t, err[:, i], lw=0.9, label=label)
        axes[3].plot(run.t, np.linalg.norm(err, axis=1), lw=0.9, label=label)
    for i, n in enumerate(names):
        axes[i].set_ylabel(f"e_{n} [m]")
    axes[3].set_ylabel("|e| [m]")
    axes[3].set_xlabel("t [s]")
    axes[0].set_title("position error")
    axes[0].legend(fontsize=8)
    _mark_swaps(axes, runs)
    for a in axes:
        a.grid(alpha=0.3)
    return fig


def plot_controls(runs):
    """u1 [N] and u2..u4 [N m] over time."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    units = ("u1 [N]", "u2 [N m]", "u3 [N m]", "u4 [N m]")
    for label, run in runs:
        for i in range(4):
            axes[i].plot(run.t, run.u[:, i], lw=0.8, label=label)
    for i, u in enumerate(units):
        axes[i].set_ylabel(u)
        axes[i].grid(alpha=0.3)
    axes[3].set_xlabel("t [s]")
    axes[0].set_title("control inputs")
    axes[0].legend(fontsize=8)
    _mark_swaps(axes, runs)
    return fig


def plot_internals(runs):
    """RBF-ADFOBC internals: mass estimates, fractional terms E and z1 of the position loop."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    drawn = 0
    for label, run in runs:
        d = (run.diagnostics or {}).get("position", {})
        if "t" not in d:
            continue
        for ch in ("x", "y", "z"):
            for ax, key in zip(axes, ("theta2", "E", "z1")):
                if f"{ch}.{key}" in d and np.isfinite(d[f"{ch}.{key}"]).any():
                    ax.plot(d["t"], d[f"{ch}.{key}"], lw=0.8, label=f"{label} {ch}")
                    drawn += 1
    axes[0].set_ylabel("mass estimate θ̂2 [kg]")
    axes[1].set_ylabel("fractional term E [m]")
    axes[2].set_ylabel("z1 [m]")
    axes[2].set_xlabel("t [s]")
    axes[0].set_title("RBF-ADFOBC internals (position loop)")
    if drawn:
        axes[0].legend(fontsize=7, ncol=2)
    for a in axes:
        a.grid(alpha=0.3)
    return fig if drawn else None


def law_intervals(run) -> List[dict]:
    """The run cut where either loop's law (or gains) changed: ``{"t_start", "t_end",
    "position", "attitude"}`` per interval, the law of each loop in it ("?" where a loop
    recorded nothing); ``t_end`` is the first step of the next interval (the run's last step
    for the last one).  Empty for a run without controller diagnostics.
    """
    segs = run.segments()
    if not segs or not len(run.t):
        return []
    cuts = sorted({s["t_start"] for s in segs} | {float(run.t[0])})
    out = []
    for i, t0 in enumerate(cuts):
        t1 = cuts[i + 1] if i + 1 < len(cuts) else float(run.t[-1])
        laws = {}
        for loop in ("position", "attitude"):
            on = [s for s in segs if s["loop"] == loop and s["t_start"] <= t0 + 1e-9 <= s["t_end"] + 1e-9]
            laws[loop] = on[0]["law"] if on else "?"
        out.append({"t_start": float(t0), "t_end": float(t1), **laws})
    return out


def plot_segments(label: str, run):
    """Position error over time, one panel per law segment (an interval where neither loop's
    law changed), titled with the laws and the segment's RMSE.  None without segments.
    """
    from fo_quad_sim.run.metrics import rmse

    parts = law_intervals(run)
    if not parts:
        return None
    plt = _plt()
    fig, axes = plt.subplots(len(parts), 1, figsize=(8, 2.2 + 2.0 * len(parts)), squeeze=False)
    err = run.x[:, [0, 2, 4]] - run.ref[:, :3]
    last = len(parts) - 1
    for i, (ax, part) in enumerate(zip(axes[:, 0], parts)):
        # each segment's own steps: from its first step to the step before the next one
        sel = (run.t >= part["t_start"] - 1e-9) & ((run.t < part["t_end"] - 1e-9) if i < last
                                                    else (run.t <= part["t_end"] + 1e-9))
        t = run.t[sel]
        for k, n in enumerate(("x", "y", "z")):
            ax.plot(t, err[sel, k], lw=0.8, label=f"e_{n}")
        ax.plot(t, np.linalg.norm(err[sel], axis=1), "k", lw=1.0, label="|e|")
        e = rmse(run.t, run.x[:, [0, 2, 4]], run.ref[:, :3], (part["t_start"], t[-1] + 1e-6)) if len(t) else None
        ax.set_title(f"position loop {part['position']}, attitude loop {part['attitude']}: "
                     f"t = {part['t_start']:g} to {part['t_end']:g} s"
                     + (f", RMSE {e:.4f} m" if e is not None and np.isfinite(e) else ""), fontsize=9)
        ax.set_ylabel("error [m]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"position error by law segment: {label}", fontsize=10)
    return fig


def plot_all(runs, out_dir: str | Path, fmt: str = "png") -> List[Path]:
    """Write every figure for ``runs`` into ``out_dir``; return the files written.

    The overlays (``track3d``, ``error``, ``controls``, ``internals``) hold every run; the
    per-segment error figure is one per run (``segments``, or ``segments_<i>`` for several).
    """
    plt = _plt()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = [(name, fn(runs)) for name, fn in (("track3d", plot_track), ("error", plot_error),
                                               ("controls", plot_controls), ("internals", plot_internals))]
    for i, (label, run) in enumerate(runs):
        figs.append(("segments" if len(runs) == 1 else f"segments_{i + 1}", plot_segments(label, run)))
    files = []
    for name, fig in figs:
        if fig is None:
            continue
        path = out / f"{name}.{fmt}"
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)
    return files
