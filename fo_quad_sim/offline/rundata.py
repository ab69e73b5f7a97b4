"""A recorded run as arrays: :func:`read_run` aligns a bag's streams by stamp.

* ``odom`` -> state rows (one per control step); a run with measurement noise also has
  ``ground_truth/odom``, the true state, which the rows and metrics then use;
* ``reference`` -> reference position and yaw at the same stamps;
* ``cmd/thrust`` (force.z) and ``cmd/torque`` -> u1..u4 at the same stamps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

import numpy as np

from fo_quad_msgs.codec import decode_state, quat_to_euler
from fo_quad_msgs.convert import DiagnosticsReader
from fo_quad_msgs.errors import BagError
from fo_quad_sim.offline.bagio import typestore
from fo_quad_sim.offline.bagread import messages
from fo_quad_sim.offline.columns import read_columns

__all__ = ["RunData", "read_run", "controller_label", "ODOMETRY_FIELDS", "STAMP_FIELDS"]


@dataclass
class RunData:
    """Aligned arrays of one recorded run (``n`` control steps)."""

    path: str
    t: np.ndarray            # (n,) s
    x: np.ndarray            # (n, 12) true state (ground_truth/odom when recorded, else odom)
    ref: np.ndarray          # (n, 4) x, y, z, yaw
    u: np.ndarray            # (n, 4)
    odom: np.ndarray = field(default_factory=lambda: np.zeros((0, 13)))  # (n, 13) raw fields of odom (as seen)
    scenario: Dict[str, Any] = field(default_factory=dict)
    plant_status: Dict[str, Any] = field(default_factory=dict)
    counts: Dict[str, int] = field(default_factory=dict)
    diagnostics: Dict[str, Dict[str, np.ndarray]] = field(default_factory=dict)
    warning: Optional[str] = None    # set when the bag was salvaged (not closed / truncated)
    #: the controller nodes' statuses by loop, then by swap count (the gains of each segment)
    loop_status: Dict[str, Dict[int, Dict[str, Any]]] = field(default_factory=dict)
    #: (n, 13) raw fields of ground_truth/odom (runs with measurement noise), else (0, 13)
    truth: np.ndarray = field(default_factory=lambda: np.zeros((0, 13)))

    def segments(self) -> list:
        """What ran, loop by loop: one segment per law and gains, from the diagnostics.

        Each is ``{"loop", "law", "t_start", "t_end", "steps", "gains"}``: ``t_end`` is the
        last step of the segment, ``gains`` the law's parameters the controller node
        reported for it (None when the bag holds no status of that loop).  A loop held by a
        node of another project (the plant's ``external``) is one segment of law
        ``external`` over the whole run, with ``node``, that node's name.
        """
        out = []
        external = self.external_loops()
        for loop in ("position", "attitude"):
            d = self.diagnostics.get(loop) or {}
            if f"{loop}_controller" in external and len(self.t):
                # a loop of another project's node: no diagnostics, one segment over the run
                out.append({"loop": loop, "law": "external", "node": external[f"{loop}_controller"],
                            "t_start": float(self.t[0]), "t_end": float(self.t[-1]), "steps": int(len(self.t)),
                            "gains": None})
                continue
            if "t" not in d or not len(d["t"]):
                continue
            t = d["t"]
            names = _law_names(d, self.loop_status.get(loop, {}))
            swap = d["swap"] if "swap" in d else np.concatenate(([0], np.cumsum(names[1:] != names[:-1])))
            cuts = np.flatnonzero((np.diff(swap) != 0) | (names[1:] != names[:-1])) + 1
            starts = np.concatenate(([0], cuts))
            ends = np.concatenate((cuts, [len(t)])) - 1
            for i0, i1 in zip(starts, ends):
                st = self.loop_status.get(loop, {}).get(int(swap[i0])) or {}
                out.append({"loop": loop, "law": str(names[i0]), "t_start": float(t[i0]), "t_end": float(t[i1]),
                            "steps": int(i1 - i0 + 1),
                            "gains": st.get("gains") if st.get("controller") == names[i0] else None})
        return out


    def external_loops(self) -> Dict[str, str]:
        """The loops a node of another project held (loop -> its node), as the plant reported them."""
        return dict(self.plant_status.get("external") or {})


def _law_names(d: Dict[str, np.ndarray], statuses: Dict[int, Dict[str, Any]]) -> np.ndarray:
    """The running law's name at each step of a loop's diagnostics.

    From the ``active.<law>`` flags; a bag without them (older recordings) decodes ``law``,
    the index into the sorted law names (the node's status lists them as ``laws``).
    """
    active = sorted(k for k in d if k.startswith("active."))
    n = len(d["t"])
    if active:
        flags = np.column_stack([d[k] for k in active])
        names = np.array([k.split(".", 1)[1] for k in active] + ["?"])
        idx = np.where(np.isfinite(flags).all(axis=1) & (flags.max(axis=1) == 1.0), flags.argmax(axis=1), -1)
        return names[idx]
    if "law" not in d:
        return np.array(["?"] * n)
    laws = next((s["laws"] for s in statuses.values() if s.get("laws")), None)
    if laws is None:
        from fo_quad_control.contract import available

        laws = available()
    idx = d["law"]
    ok = np.isfinite(idx) & (idx >= 0) & (idx < len(laws))
    return np.where(ok, np.array(list(laws) + ["?"])[np.where(ok, idx, len(laws)).astype(int)], "?")


def controller_label(segments: list) -> Optional[str]:
    """One name for what ran: ``lqr``; ``lqr -> fopid`` (both loops swapped alike); or the
    loops apart, ``position lqr -> fopid, attitude lqr``.
    """
    seq: Dict[str, list] = {}
    for s in segments:
        laws = seq.setdefault(s["loop"], [])
        law = f"external ({s['node']})" if s.get("node") else s["law"]
        if not laws or laws[-1] != law:
            laws.append(law)
    if not seq:
        return None
    chains = {loop: " -> ".join(laws) for loop, laws in seq.items()}
    if len(set(chains.values())) == 1:
        return next(iter(chains.values()))
    return ", ".join(f"{loop} {c}" for loop, c in chains.items())



def read_run(path: str | Path) -> RunData:
    """Read a bag written by the recorder into aligned arrays (salvaging an unclosed one)."""
    path = Path(path)
    msgs, deserialize, custom, warning = messages(path)
    diags: Dict[str, Dict[int, Dict[str, float]]] = {}
    scenario: Dict[str, Any] = json.loads(custom) if custom else {}
    status: Dict[str, Any] = {}
    loop_status: Dict[str, Dict[int, Dict[str, Any]]] = {}
    counts: Dict[str, int] = {}
    diag_readers: Dict[str, DiagnosticsReader] = {}
    # The per-step streams are read as columns once all their messages are in (columns.py):
    # odom and ground_truth/odom (the true state of a run with measurement noise) give stamp ->
    # the 13 numbers of ODOMETRY_FIELDS, the reference stamp -> (x, y, z, yaw), the commands
    # stamp -> u1 and stamp -> (u2, u3, u4).
    per_step: Dict[str, list] = {"odom": [], "truth": [], "reference": [], "thrust": [], "torque": []}
    try:
        for topic, mt, raw in msgs:
            counts[topic] = counts.get(topic, 0) + 1
            if mt == "nav_msgs/msg/Odometry":
                per_step["truth" if topic.endswith("ground_truth/odom") else "odom"].append((mt, raw))
            elif mt == "trajectory_msgs/msg/MultiDOFJointTrajectory":
                per_step["reference"].append((mt, raw))
            elif topic.endswith("cmd/thrust"):
                per_step["thrust"].append((mt, raw))
            elif topic.endswith("cmd/torque"):
                per_step["torque"].append((mt, raw))
            elif mt == "std_msgs/msg/Float64MultiArray" and "diagnostics/" in topic:
                if topic not in diag_readers:
                    diag_readers[topic] = DiagnosticsReader(deserialize)
                vals = diag_readers[topic](raw, mt)
                key = topic.rsplit("diagnostics/", 1)[1]
                diags.setdefault(key, {})[int(round(vals.get("t", 0.0) * 1e9))] = vals
            elif mt == "std_msgs/msg/String" and topic.rsplit("/", 1)[-1] == "scenario":
                if not scenario:
                    scenario = json.loads(deserialize(raw, mt).data)
            elif mt == "std_msgs/msg/String" and topic.endswith("status/plant"):
                status = json.loads(deserialize(raw, mt).data)
            elif mt == "std_msgs/msg/String" and topic.endswith(("status/position_controller",
                                                                  "status/attitude_controller")):
                st = json.loads(deserialize(raw, mt).data)
                if "controller" in st:
                    loop = topic.rsplit("/", 1)[1].split("_", 1)[0]
                    loop_status.setdefault(loop, {})[int(st.get("swaps", 0))] = st
        odom, truth = (_odometry_rows(per_step[k]) for k in ("odom", "truth"))
        refs = {ns: (x, y, z, quat_to_euler(qx, qy, qz, qw)[2])
                for ns, (x, y, z, qx, qy, qz, qw) in _reference_rows(per_step["reference"], deserialize)}
        thrust = {ns: v[0] for ns, v in _stamped_rows(per_step["thrust"], ("wrench.force.z",))}
        torque = {ns: tuple(v) for ns, v in _stamped_rows(
            per_step["torque"], tuple(f"wrench.torque.{a}" for a in "xyz"))}
    except Exception as exc:
        raise BagError(f"{path}: cannot read messages ({type(exc).__name__}: {exc})") from None
    if not odom:
        if status.get("state") in ("done", "error", "interrupted"):
            # the plant's last status is latched: a recorder started after the run hears it
            raise BagError(f"{path}: the bag holds no odometry but the plant's final status "
                           f"({status['state']!r}): was the recorder started after the run's last step?")
        raise BagError(f"{path}: the bag holds no odometry (topic 'odom'); is it a fo_quad run?")
    applied = diags.get("plant") or {}
    if applied and all(f"u{i}" in next(iter(applied.values())) for i in range(1, 5)):
        # Realtime: the plant recorded the commands it applied at every step (the loops may
        # have skipped some); those are the run's inputs.
        stamps = sorted(ns for ns in odom if ns in refs and ns in applied)
        thrust = {ns: applied[ns]["u1"] for ns in stamps}
        torque = {ns: (applied[ns]["u2"], applied[ns]["u3"], applied[ns]["u4"]) for ns in stamps}
    else:
        stamps = sorted(ns for ns in odom if ns in thrust and ns in torque and ns in refs)
    if not stamps:
        have = {"odom": odom, "reference": refs, "cmd/thrust": thrust, "cmd/torque": torque}
        missing = [t for t, d in have.items() if not d]
        why = (f"it has no {', '.join(missing)}" if missing
               else "the stamps of odom, reference, cmd/thrust and cmd/torque never coincide")
        raise BagError(f"{path}: no control step to analyse: {why} (a fo_quad run records all four)")
    xs, raw_rows, true_rows, prev = [], [], [], None
    for ns in stamps:
        prev = decode_state(truth.get(ns, odom[ns]) if truth else odom[ns], prev)
        xs.append(prev)
        raw_rows.append(odom[ns])
        if truth:
            true_rows.append(truth.get(ns, odom[ns]))
    n = len(stamps)
    ref = np.array([refs[ns] for ns in stamps]).reshape(n, 4)
    u = np.array([(thrust[ns],) + torque[ns] for ns in stamps]).reshape(n, 4)
    diag_arrays: Dict[str, Dict[str, np.ndarray]] = {}
    for key, per in diags.items():
        diag_arrays[key] = _diagnostics_columns([per[ns] for ns in sorted(per)])
    return RunData(str(path), np.array(stamps, dtype=float) / 1e9 if n else np.zeros(0),
                   np.array(xs).reshape(n, 12), ref, u, np.array(raw_rows).reshape(n, 13), scenario, status,
                   counts, diag_arrays, warning, loop_status,
                   np.array(true_rows).reshape(len(true_rows), 13))


#: The 13 numbers of an Odometry the analysis uses: position, orientation quaternion, linear
#: and angular velocity (the order :func:`~fo_quad_msgs.codec.decode_state` takes).
ODOMETRY_FIELDS = (tuple(f"pose.pose.position.{a}" for a in "xyz")
                    + tuple(f"pose.pose.orientation.{a}" for a in "xyzw")
                    + tuple(f"twist.twist.linear.{a}" for a in "xyz")
                    + tuple(f"twist.twist.angular.{a}" for a in "xyz"))
#: What the analysis reads of each reference point: its time offset, position and rotation.
POINT_FIELDS = (("time_from_start.sec", "time_from_start.nanosec")
                + tuple(f"transforms.0.translation.{a}" for a in "xyz")
                + tuple(f"transforms.0.rotation.{a}" for a in "xyzw"))
STAMP_FIELDS = ("header.stamp.sec", "header.stamp.nanosec")


def _diagnostics_columns(rows: list) -> Dict[str, np.ndarray]:
    """``{label: column}`` of a stream's diagnostics rows (label -> value dicts), in label
    order; NaN where a row has no such label.  Rows of one layout share their labels in one
    order, so each layout's rows become one array at once.
    """
    layouts: Dict[tuple, list] = {}
    for i, r in enumerate(rows):
        layouts.setdefault(tuple(r), []).append(i)
    cols: Dict[str, np.ndarray] = {}
    for labels, idx in layouts.items():
        block = np.array([list(rows[i].values()) for i in idx], dtype=float).reshape(len(idx), len(labels))
        for j, label in enumerate(labels):
            if label not in cols:
                cols[label] = np.full(len(rows), np.nan)
            cols[label][idx] = block[:, j]
    return {k: cols[k] for k in sorted(cols)}


def _stamped_rows(items: list, fields: Tuple[str, ...]) -> list:
    """``(stamp ns, values)`` of each ``(msgtype, raw)`` in ``items``, in order: the header
    stamp and ``fields``, read as columns (the same numbers a full decode gives).
    """
    by_type: Dict[str, list] = {}
    for i, (mt, _raw) in enumerate(items):
        by_type.setdefault(mt, []).append(i)
    rows: list = [None] * len(items)
    for mt, idx in by_type.items():
        cols = read_columns([items[i][1] for i in idx], mt, STAMP_FIELDS + fields, typestore())
        stamps = (cols["header.stamp.sec"] * 1_000_000_000 + cols["header.stamp.nanosec"]).tolist()
        vals = np.column_stack([cols[f] for f in fields]).tolist()
        for i, ns, v in zip(idx, stamps, vals):
            rows[i] = (ns, v)
    return rows


def _reference_rows(items: list, deserialize) -> list:
    """``(ns, (x, y, z, qx, qy, qz, qw))`` of every point of each ``(msgtype, raw)`` reference
    message (a segment of points, or one point a message), each at its own time: the stamp
    plus its ``time_from_start``.  Messages of one size are read as columns, with the point
    count of the first; a group that does not read that way is decoded message by message.
    """
    from fo_quad_msgs.convert import reference_points

    groups: Dict[tuple, list] = {}
    for mt, raw in items:
        groups.setdefault((mt, len(raw)), []).append(raw)
    rows: list = []
    for (mt, _size), raws in groups.items():
        try:
            n = len(deserialize(raws[0], mt).points)
            per = [tuple(f"points.{i}.{f}" for f in POINT_FIELDS) for i in range(n)]
            cols = read_columns(raws, mt, STAMP_FIELDS + tuple(f for p in per for f in p), typestore())
        except (IndexError, AttributeError, TypeError):
            for raw in raws:
                rows.extend((ns, v[:7]) for ns, v in reference_points(deserialize(raw, mt)))
            continue
        t0 = cols["header.stamp.sec"].astype(np.int64) * 1_000_000_000 + cols["header.stamp.nanosec"]
        for p in per:
            t = (t0 + cols[p[0]].astype(np.int64) * 1_000_000_000 + cols[p[1]]).tolist()
            vals = np.column_stack([cols[f] for f in p[2:]]).tolist()
            rows.extend(zip(t, vals))
    return rows


def _odometry_rows(items: list) -> Dict[int, Tuple[float, ...]]:
    """Stamp -> the :data:`ODOMETRY_FIELDS` of each ``(msgtype, raw)`` Odometry (a later
    message of the same stamp replaces an earlier one).
    """
    return {ns: tuple(v) for ns, v in _stamped_rows(items, ODOMETRY_FIELDS)}


