"""A picture of what the shipped Foxglove layout shows for a bag, drawn with matplotlib.

No Foxglove or Lichtblick build could be installed here (see the README), so this draws the
layout's own panels from a recorded bag instead: the 3-D panel (reference path, flown path,
last pose) and every plot panel with the message paths the layout names, read from the bag with
rosbags.  It is a preview of the layout's content, not a screenshot of a viewer.

``python -m fo_quad_sim.offline.layout_preview BAG OUT.png``
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from fo_quad_sim.offline.foxglove import layout

__all__ = ["series", "preview"]

_STEP = re.compile(r"([A-Za-z_]\w*)(?:\[(\d+)\])?")


def _resolve(msg: Any, path: str) -> float:
    v = msg
    for name, idx in _STEP.findall(path):
        v = getattr(v, name)
        if idx:
            v = v[int(idx)]
    return float(v)


def series(bag, lay: Optional[Dict[str, Any]] = None, points: int = 3000):
    """``({panel: [(label, t [s], values)]}, {topic: last decoded message})`` of a bag: every plot
    path of the layout resolved on its topic's messages (at most ``points`` per series), time from
    the header stamp where the layout says so, else the bag's log time.
    """
    from rosbags.highlevel import AnyReader

    lay = lay or layout()
    want: Dict[str, List[Tuple[str, str, str, str]]] = {}
    for pid, cfg in lay["configById"].items():
        for p in cfg.get("paths", []):
            topic, _, rest = p["value"].partition(".")
            want.setdefault(topic, []).append((pid, p.get("label", rest), rest, p.get("timestampMethod", "")))
    three_d = [t for cfg in lay["configById"].values() for t in cfg.get("topics", {})]
    out: Dict[str, List[Tuple[str, np.ndarray, np.ndarray]]] = {pid: [] for pid in lay["configById"]}
    last: Dict[str, Any] = {}
    with AnyReader([Path(bag)]) as reader:
        for topic, specs in want.items():
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                continue
            n = sum(c.msgcount for c in conns)
            every = max(1, n // points)
            rows: List[Tuple[float, List[float]]] = []
            for i, (_c, ns, raw) in enumerate(reader.messages(connections=conns)):
                if i % every:
                    continue
                msg = reader.deserialize(raw, conns[0].msgtype)
                hs = getattr(getattr(msg, "header", None), "stamp", None)
                t_head = (hs.sec * 1_000_000_000 + hs.nanosec) / 1e9 if hs is not None else ns / 1e9
                rows.append((t_head, ns / 1e9, [_resolve(msg, s[2]) for s in specs]))
            for j, (pid, label, _path, how) in enumerate(specs):
                t = np.array([r[0] if how == "headerStamp" else r[1] for r in rows])
                out[pid].append((label, t, np.array([r[2][j] for r in rows])))
        for topic in three_d:
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:   # (no connections would mean every message to rosbags)
                continue
            for _c, _ns, raw in reader.messages(connections=conns):
                last[topic] = (conns[0].msgtype, raw)
        last = {t: reader.deserialize(raw, typ) for t, (typ, raw) in last.items()}
    return out, last


def preview(bag, out_png, lay: Optional[Dict[str, Any]] = None):
    """Draw the layout's panels for ``bag`` into ``out_png``; return the figure's axes by panel id."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lay = lay or layout()
    data, last = series(bag, lay)
    fig = plt.figure(figsize=(16, 9))
    grid = fig.add_gridspec(3, 4, width_ratios=[1.6, 1.6, 1, 1])
    axes: Dict[str, Any] = {}
    ax3 = fig.add_subplot(grid[:, :2], projection="3d")
    axes["3D!flight"] = ax3
    # the flown path first, the reference dashed over it (the two lie close together)
    for topic, style, label in (("/flown_path", dict(color="#1e88e5", lw=2.0), "flown"),
                                ("/reference_path", dict(color="#22aa33", lw=1.0, ls="--"), "reference")):
        msg = last.get(topic)
        if msg is not None and msg.poses:
            p = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z] for q in msg.poses])
            ax3.plot(p[:, 0], p[:, 1], p[:, 2], label=label, **style)
    pose = last.get("/pose")
    if pose is not None:
        q = pose.pose.position
        ax3.scatter([q.x], [q.y], [q.z], color="k", s=30, label="vehicle (last pose)")
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    if ax3.get_legend_handles_labels()[0]:
        ax3.legend(loc="upper left", fontsize=8)
    else:   # a bag without the recorder's derived topics: say so, as the other panels do
        ax3.text2D(0.5, 0.5, "no data in this bag", ha="center", va="center", transform=ax3.transAxes)
    ax3.set_title("3D!flight")
    slots = {"Plot!position": grid[0, 2], "Plot!thrust": grid[0, 3], "Plot!attitude": grid[1, 2],
             "Plot!torques": grid[1, 3], "Plot!delay": grid[2, 2], "Plot!law": grid[2, 3]}
    for pid, slot in slots.items():
        ax = fig.add_subplot(slot)
        axes[pid] = ax
        for label, t, v in data.get(pid, []):
            ax.plot(t, v, lw=0.8, label=label)
        ax.set_title(lay["configById"][pid].get("title", pid), fontsize=9)
        ax.grid(alpha=0.3)
        if data.get(pid):
            ax.legend(fontsize=6, ncol=2, loc="best")
        else:
            ax.text(0.5, 0.5, "no data in this bag", ha="center", va="center", transform=ax.transAxes)
        ax.tick_params(labelsize=7)
    fig.suptitle(f"config/foxglove/fo_quad.json on {Path(bag).name}: the layout's panels drawn with matplotlib "
                 "(a preview, not a Foxglove screenshot)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return axes


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        sys.exit(2)
    preview(sys.argv[1], sys.argv[2])
    print(sys.argv[2])
