"""Offline analysis of recorded runs: read a rosbag2 (MCAP) bag with rosbags alone.

No ROS runtime is needed.  :func:`read_run` aligns the streams by stamp:

* ``odom`` -> state rows (one per control step); a run with measurement noise also has
  ``ground_truth/odom``, the true state, which the rows and metrics then use;
* ``reference`` -> reference position and yaw at the same stamps;
* ``cmd/thrust`` (force.z) and ``cmd/torque`` -> u1..u4 at the same stamps.

:func:`analyze` turns that into the same summary keys as ``fo-quad sim``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Optional, Tuple

import numpy as np

from fo_quad_msgs.codec import decode_state, quat_to_euler
from fo_quad_msgs.convert import DiagnosticsReader
from fo_quad_msgs.errors import BagError, ConfigError, FoQuadError
from fo_quad_sim.offline.bagio import CUSTOM_SCENARIO_KEY, typestore
from fo_quad_sim.offline.columns import read_columns
from fo_quad_sim.run.metrics import DEFAULT_WINDOW, control_rms, rmse, window_mask

__all__ = ["BagError", "RunData", "read_run", "analyze", "export_csv", "format_table", "format_segments",
           "format_realtime", "realtime_stats",
           "controller_label"]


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


def _open_reader(path: Path):
    from rosbags.highlevel import AnyReader

    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    try:
        reader = AnyReader([path])
        reader.open()
    except Exception as exc:  # rosbags raises several types for malformed input
        raise BagError(f"{path}: not a readable rosbag2 bag ({type(exc).__name__}: {exc})") from None
    return reader


def _salvage_chunks(f: Path, schemas: Dict[int, str], chans: Dict[int, Tuple[str, Optional[str]]], msgs: list):
    """Messages of ``f`` read chunk by chunk through its summary (its index), skipping a chunk
    that does not read back (corrupt bytes, bad CRC).  Returns the number of chunks skipped,
    or None when the file has no readable summary (then it is read as a stream).
    """
    from io import BytesIO

    from mcap.reader import SeekingReader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    try:
        with open(f, "rb") as fh:
            summary = SeekingReader(fh).get_summary()
    except Exception:  # no footer, no summary: a file cut short
        return None
    if summary is None or not summary.chunk_indexes:
        return None
    for sid, sch in summary.schemas.items():
        schemas[sid] = sch.name
    for cid, ch in summary.channels.items():
        chans[cid] = (ch.topic, schemas.get(ch.schema_id))
    data = f.read_bytes()
    bad = 0
    for ci in summary.chunk_indexes:
        try:
            raw = data[ci.chunk_start_offset:ci.chunk_start_offset + ci.chunk_length]
            chunk = next(r for r in StreamReader(BytesIO(raw), skip_magic=True, emit_chunks=True).records)
            if not isinstance(chunk, Chunk):
                raise ValueError("not a chunk")
            got = [(chans[r.channel_id][0], chans[r.channel_id][1], r.log_time, r.data)
                   for r in breakup_chunk(chunk, validate_crc=True)
                   if isinstance(r, Message) and r.channel_id in chans]
        except Exception:  # this chunk is damaged: the others still count
            bad += 1
            continue
        msgs.extend(got)
    return bad


def _salvage(path: Path, *, timed: bool = False):
    """Messages of an MCAP file that does not read whole: every intact chunk (through the
    file's index when it has one, else read as a stream up to its last complete chunk).

    For bags whose recorder died before closing them (no ``metadata.yaml``, no summary) and
    for files with damaged bytes.  Returns ``(messages, deserialize, warning)``; a message is
    ``(topic, type, raw)``, or ``(topic, type, log_time_ns, raw)`` with ``timed``.
    """
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.typesys import Stores, get_typestore

    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files:
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml and no .mcap file)")
    ts = get_typestore(Stores.ROS2_JAZZY)
    msgs, schemas, chans, stop, skipped = [], {}, {}, None, 0
    for f in files:
        bad = _salvage_chunks(f, schemas, chans, msgs)
        if bad is not None:
            skipped += bad
            continue
        try:
            with open(f, "rb") as fh:
                for rec in StreamReader(fh, skip_magic=False).records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    elif isinstance(rec, Channel):
                        chans[rec.id] = (rec.topic, schemas.get(rec.schema_id))
                    elif isinstance(rec, Message) and rec.channel_id in chans:
                        topic, typ = chans[rec.channel_id]
                        msgs.append((topic, typ, rec.log_time, rec.data))
        except Exception as exc:  # truncated or corrupt: keep what was complete
            stop = f"{type(exc).__name__}"
            if not msgs and not chans:
                raise BagError(f"{f}: not a readable MCAP file ({stop})") from None
    msgs.sort(key=lambda m: m[2])
    if skipped:
        warning = (f"{path}: {skipped} damaged chunk(s) skipped; read {len(msgs)} messages from the intact "
                   f"ones, before and after")
    else:
        warning = (f"{path}: bag was not closed (recorder killed?) or is truncated; read {len(msgs)} messages "
                   f"up to the last complete chunk" + (f" (stopped at {stop})" if stop else ""))
    out = msgs if timed else [(t, ty, raw) for t, ty, _, raw in msgs]
    return out, (lambda raw, typ: ts.deserialize_cdr(raw, typ)), warning


def _messages(path: Path):
    """``(messages, deserialize, custom_scenario, warning)`` of a bag, salvaging if needed."""
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if path.is_dir() and not (path / "metadata.yaml").exists() and not any(path.glob("*.mcap")):
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml and no .mcap file)")
    try:
        reader = _open_reader(path)
    except BagError:
        if path.is_file() and path.suffix != ".mcap":
            raise
        if path.is_dir() and not any(path.glob("*.mcap")):
            meta = path / "metadata.yaml"
            try:
                from fo_quad_msgs.yamlio import load_yaml

                ok = isinstance(load_yaml(meta.read_text(), str(meta)), dict)
            except (OSError, UnicodeDecodeError, FoQuadError):
                ok = False
            raise BagError(f"{path}: has metadata.yaml but no .mcap file (the messages were not copied?)" if ok
                           else f"{path}: metadata.yaml is not rosbag2 metadata (not YAML, or damaged) and "
                                f"there is no .mcap file") from None
        return _salvaged(path)
    custom = None
    for r in getattr(reader, "readers", []):
        meta = getattr(r, "metadata", None)
        if isinstance(meta, dict):
            custom = (meta.get("custom_data") or {}).get(CUSTOM_SCENARIO_KEY)
    try:
        msgs = [(c.topic, c.msgtype, bytes(raw)) for c, _ts, raw in reader.messages()]
    except Exception:
        reader.close()
        return _salvaged(path)
    reader.close()
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)  # the graph uses standard Jazzy types only
    return msgs, (lambda raw, typ: ts.deserialize_cdr(raw, typ)), custom, None


def _salvaged(path: Path):
    msgs, des, warning = _salvage(path)
    return msgs, des, None, warning


def read_run(path: str | Path) -> RunData:
    """Read a bag written by the recorder into aligned arrays (salvaging an unclosed one)."""
    path = Path(path)
    msgs, deserialize, custom, warning = _messages(path)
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
