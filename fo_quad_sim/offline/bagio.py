"""rosbag2 (MCAP) writing and reading helpers shared by the recorder and the analysis.

No ROS runtime is needed: bags are written and read with :mod:`rosbags`.
Timestamps are integer nanoseconds of simulated time.
"""

from __future__ import annotations

import functools
import os
import struct
from pathlib import Path
from typing import Optional

__all__ = ["finalize_bag", "finalize_mcap", "rosbags_qos", "cdr_stamp_ns", "open_writer", "typestore",
           "CUSTOM_SCENARIO_KEY",
           "STAMPED_TYPES"]

CUSTOM_SCENARIO_KEY = "fo_quad.scenario"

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
    latched = kind == "latched"
    return Qos(QosHistory.KEEP_LAST, 1 if latched else 10_000, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if latched else QosDurability.VOLATILE,
               zero, zero, QosLiveliness.AUTOMATIC, zero, False)


def finalize_mcap(path, compression: str = "zstd", chunk_size: int = 1 << 20) -> None:
    """Rewrite one MCAP file of a bag with CRCs and compressed chunks; the same records.

    rosbags writes chunks uncompressed and without CRCs (all zero).  Each chunk is compressed
    as it stands (``zstd``, ``lz4`` or ``none``) and given its CRC; the records inside a chunk,
    and so the message indexes that point into it, stay byte for byte the same.  The data
    section and summary get their CRCs, and the summary its new chunk, metadata and
    attachment indexes.  So ``metadata.yaml`` stays valid and every reader (rosbags, rosbag2,
    Foxglove) reads the same messages.  A file with messages outside chunks is rewritten
    message by message instead (:func:`_rewrite_mcap_by_message`).
    """
    import zlib

    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import (Attachment, AttachmentIndex, Channel, Chunk, ChunkIndex, DataEnd, Header, Message,
                              MessageIndex, Metadata, MetadataIndex, Schema, Statistics)
    from mcap.stream_reader import StreamReader

    compress = _compressor(compression)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    magic = b"\x89MCAP0\r\n"
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        crc = zlib.crc32(magic)
        pos = len(magic)
        dst.write(magic)

        def put(record) -> tuple:
            """Write one record; its (offset, length).  The data-section CRC covers it."""
            nonlocal crc, pos
            b = RecordBuilder()
            record.write(b)
            data = b.end()
            dst.write(data)
            crc = zlib.crc32(data, crc)
            start, pos = pos, pos + len(data)
            return start, len(data)

        schemas, channels, stats = {}, {}, None
        chunk_indexes, metadata_indexes, attachment_indexes = [], [], []
        open_chunk = None   # the index of the chunk whose message indexes follow
        in_summary = False
        for rec in StreamReader(src, emit_chunks=True).records:
            if isinstance(rec, Schema):
                schemas.setdefault(rec.id, rec)
            elif isinstance(rec, Channel):
                channels.setdefault(rec.id, rec)
            elif isinstance(rec, Statistics):
                stats = rec
            elif isinstance(rec, Message):
                break   # messages outside chunks: rewritten message by message below
            if in_summary:
                continue   # the summary is rebuilt from what the data section holds
            if not isinstance(rec, MessageIndex):
                open_chunk = None
            if isinstance(rec, Chunk):
                raw = _decompress(rec)
                name, data = compress(raw)
                start, length = put(Chunk(compression=name, data=data, message_start_time=rec.message_start_time,
                                          message_end_time=rec.message_end_time, uncompressed_crc=zlib.crc32(raw),
                                          uncompressed_size=len(raw)))
                open_chunk = ChunkIndex(message_start_time=rec.message_start_time,
                                        message_end_time=rec.message_end_time, chunk_start_offset=start,
                                        chunk_length=length, message_index_offsets={}, message_index_length=0,
                                        compression=name, compressed_size=len(data), uncompressed_size=len(raw))
                chunk_indexes.append(open_chunk)
            elif isinstance(rec, MessageIndex):
                start, length = put(rec)
                if open_chunk is not None:
                    open_chunk.message_index_offsets[rec.channel_id] = start
                    open_chunk.message_index_length += length
            elif isinstance(rec, Metadata):
                start, length = put(rec)
                metadata_indexes.append(MetadataIndex(offset=start, length=length, name=rec.name))
            elif isinstance(rec, Attachment):
                start, length = put(rec)
                attachment_indexes.append(AttachmentIndex(offset=start, length=length, log_time=rec.log_time,
                                                          create_time=rec.create_time, data_size=len(rec.data),
                                                          name=rec.name, media_type=rec.media_type))
            elif isinstance(rec, DataEnd):
                put(DataEnd(data_section_crc=crc))
                in_summary = True
            elif isinstance(rec, (Header, Schema, Channel)):
                put(rec)
        else:
            _write_summary(dst, pos, [
                (Opcode.SCHEMA, list(schemas.values())), (Opcode.CHANNEL, list(channels.values())),
                (Opcode.STATISTICS, [stats] if stats is not None else []), (Opcode.CHUNK_INDEX, chunk_indexes),
                (Opcode.ATTACHMENT_INDEX, attachment_indexes), (Opcode.METADATA_INDEX, metadata_indexes)])
            dst.write(magic)
    if in_summary:
        os.replace(tmp, path)
    else:
        tmp.unlink()
        _rewrite_mcap_by_message(path, compression, chunk_size)


def _write_summary(dst, summary_start: int, groups) -> None:
    """The summary section (each group of records, then their summary offsets) and the footer,
    with the summary CRC, written to ``dst`` at file offset ``summary_start``.
    """
    import zlib

    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import Footer, SummaryOffset

    b = RecordBuilder()
    offsets = []
    for opcode, records in groups:
        if records:
            g0 = b.count
            for r in records:
                r.write(b)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0,
                                         group_length=b.count - g0))
    offset_start = summary_start + b.count
    for o in offsets:
        o.write(b)
    data = b.end()
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), zlib.crc32(data))
    dst.write(data)
    Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc).write(b)
    dst.write(b.end())


def _decompress(chunk) -> bytes:
    """The records of a chunk, uncompressed."""
    if chunk.compression == "":
        return chunk.data
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    if chunk.compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(chunk.data)
    raise ValueError(f"chunk compression {chunk.compression!r} is not supported")


def _compressor(compression: str):
    """``raw -> (name, data)`` of a chunk compression: ``zstd``, ``lz4`` or ``none``."""
    if compression == "zstd":
        import zstandard

        c = zstandard.ZstdCompressor()
        return lambda raw: ("zstd", c.compress(raw))
    if compression == "lz4":
        import lz4.frame

        return lambda raw: ("lz4", lz4.frame.compress(raw))
    if compression == "none":
        return lambda raw: ("", raw)
    raise ValueError(f"unknown compression {compression!r} (zstd, lz4 or none)")


def _rewrite_mcap_by_message(path, compression: str = "zstd", chunk_size: int = 1 << 20) -> None:
    """:func:`finalize_mcap` for a file with messages outside chunks: every record copied
    through the ``mcap`` library's reader and writer.
    """
    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        reader = make_reader(src)
        header = reader.get_header()
        w = Writer(dst, chunk_size=chunk_size, compression=comp, enable_crcs=True, enable_data_crcs=True)
        w.start(profile=header.profile, library=header.library)
        schemas, channels = {}, {}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = w.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding,
                                                          schemas.get(channel.schema_id, 0), channel.metadata)
            w.add_message(channels[channel.id], msg.log_time, msg.data, msg.publish_time, msg.sequence)
        summary = reader.get_summary()
        if summary is not None:
            for cid, channel in summary.channels.items():   # channels without messages
                if cid not in channels:
                    sch = summary.schemas.get(channel.schema_id)
                    if sch is not None and sch.id not in schemas:
                        schemas[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
                    channels[cid] = w.register_channel(channel.topic, channel.message_encoding,
                                                       schemas.get(channel.schema_id, 0), channel.metadata)
        for m in reader.iter_metadata():
            w.add_metadata(m.name, m.metadata)
        for a in reader.iter_attachments():
            w.add_attachment(a.log_time, a.create_time, a.name, a.media_type, a.data)
        w.finish()
    os.replace(tmp, path)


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
    which bounds that loss; the chunks are compressed at close as they stand.  Returns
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
