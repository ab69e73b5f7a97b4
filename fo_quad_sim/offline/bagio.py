"""rosbag2 (MCAP) writing and reading helpers shared by the recorder and the analysis.

No ROS runtime is needed: bags are written and read with :mod:`rosbags`.
Timestamps are integer nanoseconds of simulated time.
"""

from __future__ import annotations

import functools
import struct
import zlib
from collections import defaultdict
from io import BytesIO
from pathlib import Path
from typing import Optional, Sequence

from fo_quad_sim.offline.mcapfile import CrcTracker, chunk_record, compressor_for, finalize_mcap, seal_mcap

__all__ = ["CrcTracker", "compress_chunks", "finalize_bag", "finalize_mcap", "message_writer", "seal_bag", "seal_mcap",
           "rosbags_qos", "cdr_stamp_ns", "open_writer", "track_data_crc", "typestore",
           "CUSTOM_SCENARIO_KEY",
           "STAMPED_TYPES", "ROSBAGS_INTERNALS"]

CUSTOM_SCENARIO_KEY = "fo_quad.scenario"

#: The names inside rosbags' MCAP writer that the recorder's writer (:func:`message_writer`,
#: :func:`compress_chunks`, :func:`track_data_crc`, :func:`flush_pending`) reads or rebinds.  They
#: are not rosbags' public API: ``setup.py`` pins rosbags to the minor version they were checked
#: against, and a test checks each on a real writer (the mcap package's own ``Writer`` costs the
#: recorder several times as much a message: ``fo-quad bench`` (f)).
ROSBAGS_INTERNALS = {
    "writer": ("storage", "counts", "min_timestamp", "max_timestamp", "compression_mode"),
    "storage": ("chunk", "chunks", "channel_stats", "message_start_time", "message_end_time", "close_chunk",
                "bio", "compressor", "compression"),
    "chunk": ("message_start_time", "message_end_time", "bio", "msgs"),
}

#: Types whose serialized form starts with a header stamp (or, for Clock, a Time).
STAMPED_TYPES = frozenset({
    "nav_msgs/msg/Odometry", "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/Vector3Stamped",
    "trajectory_msgs/msg/MultiDOFJointTrajectory", "rosgraph_msgs/msg/Clock",
})


def cdr_stamp_ns(data: bytes) -> Optional[int]:
    """Stamp [ns] at the start of a CDR message (header.stamp or Clock.clock), else None."""
    if len(data) < 12:
        return None
    little = data[1] == 1
    sec, nsec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * 1_000_000_000 + nsec


def rosbags_qos(kind: str):
    """The rosbags Qos record of a contract QoS class (for metadata.yaml)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    zero = QosTime(0, 0)
    return Qos(QosHistory.KEEP_LAST, {"latched": 1, "diagnostics": 100}.get(kind, 10_000), QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if kind in ("latched", "trajectory") else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)



def message_writer(writer):
    """``write(connection, stamp_ns, raw)`` for a rosbags MCAP ``writer``: the bytes and
    bookkeeping of ``writer.write`` (the same file, byte for byte, and the same
    ``metadata.yaml``) at a fraction of its cost, one packed record header instead of five
    small writes a message.  It also has the storage close its chunks with :func:`_close_chunk`
    (the same bytes again).  Falls back to ``writer.write`` for a rosbags without the
    internals it relies on, or a connection it was not given at the start.
    """
    storage = getattr(writer, "storage", None)
    needed = ("chunk", "channel_stats", "message_start_time", "message_end_time", "close_chunk")
    mode = getattr(getattr(writer, "compression_mode", None), "name", "NONE")   # MESSAGE: each message compressed
    if type(storage).__name__ != "McapWriter" or not all(hasattr(storage, a) for a in needed) \
            or mode == "MESSAGE" or not all(hasattr(writer, a) for a in ("counts", "min_timestamp", "max_timestamp")):
        return writer.write
    head = struct.Struct("<BQHIQQ")   # op 0x05, record length, channel id, sequence 0, log and publish time
    limit = 1 << 20                   # rosbags closes a chunk past 1 MiB
    counts, stats = writer.counts, storage.channel_stats
    if all(hasattr(storage, a) for a in ("bio", "chunks", "compressor", "compression")):
        storage.close_chunk = functools.partial(_close_chunk, storage)

    def write(connection, timestamp: int, data) -> None:
        cid = connection.id
        if cid not in counts or cid not in stats:
            return writer.write(connection, timestamp, data)
        chunk = storage.chunk
        bio = chunk.bio
        if timestamp < storage.message_start_time:
            storage.message_start_time = timestamp
        if timestamp > storage.message_end_time:
            storage.message_end_time = timestamp
        stats[cid] += 1
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(head.pack(0x05, 22 + len(data), cid, 0, timestamp, timestamp))
        bio.write(data)
        if bio.tell() > limit:
            storage.close_chunk()
        counts[cid] += 1
        if timestamp < writer.min_timestamp:
            writer.min_timestamp = timestamp
        if timestamp > writer.max_timestamp:
            writer.max_timestamp = timestamp
    return write



def _close_chunk(storage) -> None:
    """What rosbags' ``McapWriter.close_chunk`` does (the same bytes), with each channel's message index
    packed at once rather than two small writes an entry: the pending chunk compressed by
    ``storage.compressor`` into a chunk record, its message indexes, its chunk index kept for
    the summary.  The record's uncompressed CRC is the one :func:`compress_chunks`' compressor
    took (rosbags writes 0, which :func:`seal_mcap` then fills in), so the chunk is final as
    written.
    """
    chunk, bio = storage.chunk, storage.bio
    raw = chunk.bio.getvalue()
    compressed = storage.compressor(raw)
    crcs = getattr(storage.compressor, "crcs", None)   # compress_chunks' compressor: the CRC it took
    crc = crcs[-1] if crcs else 0
    name = storage.compression.encode()
    chunk_start = bio.tell()
    bio.write(chunk_record(chunk.message_start_time, chunk.message_end_time, len(raw), crc,
                            storage.compression, compressed))
    chunk_end = bio.tell()
    offsets = []
    for cid, msgs in chunk.msgs.items():
        offsets.append((cid, bio.tell()))
        flat = [v for entry in msgs for v in entry]   # (log time, offset) of each message
        bio.write(struct.pack(f"<BQHI{len(flat)}Q", 0x07, 6 + 8 * len(flat), cid, 8 * len(flat), *flat))
    rec = BytesIO()
    rec.write(struct.pack("<QQQQI", chunk.message_start_time, chunk.message_end_time, chunk_start,
                          chunk_end - chunk_start, 10 * len(offsets)))
    for cid, offset in offsets:
        rec.write(struct.pack("<HQ", cid, offset))
    rec.write(struct.pack("<QI", bio.tell() - chunk_end, len(name)) + name)
    rec.write(struct.pack("<QQ", len(compressed), len(raw)))
    storage.chunks.append(rec)
    storage.chunk = type(chunk)(2**63 - 1, 0, BytesIO(), defaultdict(list))


def compress_chunks(writer, compression: str) -> Optional[list]:
    """Have ``writer`` (from :func:`open_writer`) compress each MCAP chunk as it writes it
    (``zstd``, ``lz4`` or ``none``), so closing the bag costs no compression; returns the list
    to which the uncompressed CRC of each chunk is appended, in the order written, for
    :func:`seal_bag`.  None (and the chunks stay as rosbags writes them) if this rosbags has
    no such hook.
    """
    storage = getattr(writer, "storage", None)
    if not (hasattr(storage, "compressor") and hasattr(storage, "compression")
            and hasattr(storage, "close_chunk")):
        return None
    compress = compressor_for(compression)
    name = compress(b"")[0]
    crcs: list = []

    def compressor(raw: bytes) -> bytes:
        crcs.append(zlib.crc32(raw))
        return compress(raw)[1]

    compressor.crcs = crcs   # _close_chunk writes each into its chunk record
    storage.compressor, storage.compression = compressor, name
    return crcs


def track_data_crc(writer) -> Optional[CrcTracker]:
    """Wrap the MCAP file of ``writer`` (from :func:`open_writer`) in a :class:`CrcTracker`, which
    it returns; the bytes written so far (the file's header) are read back once.  None, and
    nothing changed, if the writer has no such file.
    """
    storage = getattr(writer, "storage", None)
    file = getattr(storage, "bio", None)
    if file is None or not hasattr(file, "name") or not hasattr(file, "tell") or isinstance(file, CrcTracker):
        return None
    file.flush()
    n = file.tell()
    with open(file.name, "rb") as f:
        head = f.read(n)
    if len(head) != n:
        return None
    storage.bio = CrcTracker(file, zlib.crc32(head))
    return storage.bio


def seal_bag(bag_dir, compression: str, crcs: Optional[Sequence[int]],
             tracker: Optional[CrcTracker] = None) -> None:
    """Close the MCAP file of a bag the recorder wrote: :func:`seal_mcap` when its chunks were
    compressed as they were written (``crcs`` from :func:`compress_chunks`, ``tracker`` from
    :func:`track_data_crc`), else (no CRCs, several files, or a file seal_mcap does not
    recognise) :func:`finalize_bag`'s rewrite.
    """
    files = sorted(Path(bag_dir).glob("*.mcap"))
    if crcs is not None and len(files) == 1 and seal_mcap(files[0], compression, crcs, tracker):
        return
    finalize_bag(bag_dir, compression)


def finalize_bag(bag_dir, compression: str = "zstd") -> None:
    """:func:`finalize_mcap` on every MCAP file of a rosbag2 directory."""
    for f in sorted(Path(bag_dir).glob("*.mcap")):
        finalize_mcap(f, compression)


@functools.lru_cache(maxsize=None)
def typestore():
    """The rosbags typestore of ROS 2 Jazzy (message classes, CDR, message definitions)."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def flush_pending(writer) -> bool:
    """Write the messages of ``writer``'s pending MCAP chunk to disk as a chunk of their own.

    rosbags keeps up to 1 MiB of messages in memory before it writes a chunk, so a recorder
    killed outright (SIGKILL, a crash) loses them, and a bag killed before its first chunk
    holds nothing at all.  A recorder calls this every :data:`CHUNK_FLUSH_S` of wall time,
    which bounds that loss; each such chunk is compressed as it is written when
    :func:`compress_chunks` set the writer up (the recorder's), else at close.  Returns
    whether a chunk was written.
    """
    storage = getattr(writer, "storage", None)
    chunk = getattr(storage, "chunk", None)
    if chunk is None or not getattr(chunk, "msgs", None):
        return False
    storage.close_chunk()
    storage.bio.flush()
    return True


#: Wall seconds between two chunks a recorder writes at least (see :func:`flush_pending`).
CHUNK_FLUSH_S = 0.5


def open_writer(path: str | Path):
    """An opened rosbags rosbag2 writer (version 9, MCAP storage) and the Jazzy typestore."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    return writer, typestore()
