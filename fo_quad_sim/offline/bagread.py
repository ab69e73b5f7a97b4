"""A recorded bag's messages, read with rosbags; a bag that was not closed (a recorder killed
outright, a truncated copy) is salvaged up to its last complete chunk.
"""

from __future__ import annotations

from pathlib import Path
from typing import Dict, Optional, Tuple

from fo_quad_msgs.errors import BagError, FoQuadError
from fo_quad_sim.offline.bagio import CUSTOM_SCENARIO_KEY

__all__ = ["messages", "open_reader", "salvage"]


def open_reader(path: Path):
    """An opened rosbags ``AnyReader`` of the bag at ``path``; BagError when it cannot be read."""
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


def salvage(path: Path, *, timed: bool = False):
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


def messages(path: Path):
    """``(messages, deserialize, custom_scenario, warning)`` of a bag, salvaging if needed."""
    if not path.exists():
        raise BagError(f"{path}: no such file or directory")
    if path.is_dir() and not (path / "metadata.yaml").exists() and not any(path.glob("*.mcap")):
        raise BagError(f"{path}: not a rosbag2 bag (no metadata.yaml and no .mcap file)")
    try:
        reader = open_reader(path)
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
    msgs, des, warning = salvage(path)
    return msgs, des, None, warning


