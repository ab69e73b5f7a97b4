"""MCAP files, record by record: the chunks the recorder closes, the CRCs rosbags leaves at zero,
and the rewrite or in-place seal that makes a bag final (no ROS runtime, no rosbags).
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path
from typing import Optional, Sequence

__all__ = ["finalize_mcap", "seal_mcap", "CrcTracker", "chunk_record", "compressor_for"]

#: The bytes an MCAP file starts and ends with, and its little-endian integers.
_MAGIC = b"\x89MCAP0\r\n"
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


def finalize_mcap(path, compression: str = "zstd", chunk_size: int = 1 << 20) -> None:
    """Rewrite one MCAP file of a bag with CRCs and compressed chunks; the same records.

    rosbags writes chunks uncompressed and without CRCs (all zero).  Each chunk is compressed
    as it stands (``zstd``, ``lz4`` or ``none``) and given its CRC; the records inside a chunk,
    and so the message indexes that point into it, stay byte for byte the same.  The data
    section and summary get their CRCs, and the summary its new chunk, metadata and
    attachment indexes.  So ``metadata.yaml`` stays valid and every reader (rosbags, rosbag2,
    Foxglove) reads the same messages.  A file with messages outside chunks is rewritten
    message by message instead (:func:`_rewrite_mcap_by_message`).

    Every record but a chunk is copied as the bytes it is (only its opcode, length and the
    few fields an index needs are read), so the rewrite takes about the time the chunks take
    to compress.  (The recorder compresses its chunks as it writes them and needs only
    :func:`seal_bag`.)
    """
    import mmap
    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import AttachmentIndex, ChunkIndex, DataEnd, MetadataIndex

    compress = compressor_for(compression)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    magic, u16, u32, u64 = _MAGIC, _U16, _U32, _U64

    def string(buf, at: int) -> tuple:
        """The MCAP string at ``at`` of ``buf`` and the offset after it."""
        n = u32.unpack_from(buf, at)[0]
        return bytes(buf[at + 4:at + 4 + n]).decode(), at + 4 + n

    with open(path, "rb") as src, open(tmp, "wb") as dst:
        buf = mmap.mmap(src.fileno(), 0, access=mmap.ACCESS_READ)
        view = rec = None
        try:
            view = memoryview(buf)
            if bytes(view[:8]) != magic:
                raise ValueError(f"{path}: not an MCAP file")
            crc = zlib.crc32(magic)
            pos = len(magic)
            dst.write(magic)

            def put(data) -> tuple:
                """Write one record's bytes; its (offset, length).  The data-section CRC covers it."""
                nonlocal crc, pos
                dst.write(data)
                crc = zlib.crc32(data, crc)
                start, pos = pos, pos + len(data)
                return start, len(data)

            def built(record) -> bytes:
                b = RecordBuilder()
                record.write(b)
                return b.end()

            summary = {Opcode.SCHEMA: {}, Opcode.CHANNEL: {}, Opcode.STATISTICS: {}}   # id -> record bytes
            chunk_indexes, metadata_indexes, attachment_indexes = [], [], []
            open_chunk = None   # the index of the chunk whose message indexes follow
            in_summary = False
            at, size = 8, len(buf)
            while at + 9 <= size:
                op, length = buf[at], u64.unpack_from(buf, at + 1)[0]
                body_at, end = at + 9, at + 9 + length
                if end > size:
                    raise ValueError(f"{path}: record at {at} runs past the end of the file")
                rec = view[at:end]
                at = end
                if op == Opcode.FOOTER:
                    break
                if op in (Opcode.SCHEMA, Opcode.CHANNEL):
                    summary[op].setdefault(u16.unpack_from(buf, body_at)[0], bytes(rec))
                elif op == Opcode.STATISTICS:
                    summary[op].setdefault(0, bytes(rec))
                elif op == Opcode.MESSAGE:
                    break   # messages outside chunks: rewritten message by message below
                if in_summary:
                    continue   # the summary is rebuilt from what the data section holds
                if op != Opcode.MESSAGE_INDEX:
                    open_chunk = None
                if op == Opcode.CHUNK:
                    t0, t1, raw_size = struct.unpack_from("<QQQ", buf, body_at)
                    name, q = string(buf, body_at + 28)
                    n = u64.unpack_from(buf, q)[0]
                    raw = _decompress_bytes(name, view[q + 8:q + 8 + n], raw_size)
                    cname, data = compress(raw)
                    start, length = put(chunk_record(t0, t1, len(raw), zlib.crc32(raw), cname, data))
                    open_chunk = ChunkIndex(message_start_time=t0, message_end_time=t1, chunk_start_offset=start,
                                            chunk_length=length, message_index_offsets={}, message_index_length=0,
                                            compression=cname, compressed_size=len(data), uncompressed_size=len(raw))
                    chunk_indexes.append(open_chunk)
                elif op == Opcode.MESSAGE_INDEX:
                    start, length = put(rec)
                    if open_chunk is not None:
                        open_chunk.message_index_offsets[u16.unpack_from(buf, body_at)[0]] = start
                        open_chunk.message_index_length += length
                elif op == Opcode.METADATA:
                    start, length = put(rec)
                    metadata_indexes.append(MetadataIndex(offset=start, length=length, name=string(buf, body_at)[0]))
                elif op == Opcode.ATTACHMENT:
                    start, length = put(rec)
                    log_time, create_time = struct.unpack_from("<QQ", buf, body_at)
                    name, q = string(buf, body_at + 16)
                    media_type, q = string(buf, q)
                    attachment_indexes.append(AttachmentIndex(
                        offset=start, length=length, log_time=log_time, create_time=create_time,
                        data_size=u64.unpack_from(buf, q)[0], name=name, media_type=media_type))
                elif op == Opcode.DATA_END:
                    put(built(DataEnd(data_section_crc=crc)))
                    in_summary = True
                elif op in (Opcode.HEADER, Opcode.SCHEMA, Opcode.CHANNEL):
                    put(rec)
            if in_summary:
                _write_summary(dst, pos, [
                    (Opcode.SCHEMA, list(summary[Opcode.SCHEMA].values())),
                    (Opcode.CHANNEL, list(summary[Opcode.CHANNEL].values())),
                    (Opcode.STATISTICS, list(summary[Opcode.STATISTICS].values())),
                    (Opcode.CHUNK_INDEX, [built(r) for r in chunk_indexes]),
                    (Opcode.ATTACHMENT_INDEX, [built(r) for r in attachment_indexes]),
                    (Opcode.METADATA_INDEX, [built(r) for r in metadata_indexes])])
                dst.write(magic)
        finally:
            rec = None   # (no view of the map may outlive it)
            if view is not None:
                view.release()
            buf.close()
    if in_summary:
        os.replace(tmp, path)
    else:
        tmp.unlink()
        _rewrite_mcap_by_message(path, compression, chunk_size)


def _write_summary(dst, summary_start: int, groups) -> None:
    """The summary section (each group of records, given as their bytes, then their summary
    offsets) and the footer, with the summary CRC, written to ``dst`` at file offset
    ``summary_start``.
    """
    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import Footer, SummaryOffset

    parts, offsets, n = [], [], 0
    for opcode, records in groups:
        if records:
            g0 = n
            for r in records:
                parts.append(r)
                n += len(r)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0, group_length=n - g0))
    offset_start = summary_start + n
    b = RecordBuilder()
    for o in offsets:
        o.write(b)
    parts.append(b.end())
    data = b"".join(parts)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offset_start), zlib.crc32(data))
    dst.write(data)
    Footer(summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc).write(b)
    dst.write(b.end())


def _decompress_bytes(compression: str, data, size: int) -> bytes:
    """The records of a chunk's ``data`` (compressed with ``compression``), uncompressed."""
    if compression == "":
        return bytes(data)
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"chunk compression {compression!r} is not supported")


def compressor_for(compression: str):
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



def chunk_record(t0: int, t1: int, raw_size: int, crc: int, compression: str, data) -> bytes:
    """An MCAP chunk record: messages from ``t0`` to ``t1``, ``raw_size`` bytes with CRC ``crc``
    uncompressed, ``data`` compressed with ``compression`` (the record's name for it).
    """
    name = compression.encode()
    return b"".join((struct.pack("<BQQQQII", 0x06, 8 * 3 + 4 + 4 + len(name) + 8 + len(data), t0, t1, raw_size,
                                 crc, len(name)), name, _U64.pack(len(data)), data))



class CrcTracker:
    """The file object of a rosbags MCAP writer, wrapped to keep the CRC of every byte written
    (see :func:`track_data_crc`): :func:`seal_mcap` then has the data section's CRC without
    reading the file back.

    rosbags writes each record's opcode as a write of its own, so the CRC of the bytes before
    the data-end record is the running CRC when its one-byte opcode comes.
    """

    def __init__(self, file, crc: int):
        self._file = file
        self.crc = crc
        self.size = file.tell()
        self.before_data_end: dict = {}   # offset of a data-end opcode -> CRC of the bytes before it

    def write(self, data) -> int:
        """Write ``data`` through, adding it to the CRC."""
        if len(data) == 1 and bytes(data) == b"\x0f":   # Opcode.DATA_END
            self.before_data_end[self.size] = self.crc
        n = self._file.write(data)
        self.crc = zlib.crc32(data, self.crc)
        self.size += len(data)
        return n

    def data_section_crc(self, data_end_at: int, size: int) -> Optional[int]:
        """The CRC of the file's first ``data_end_at`` bytes, if every byte of a file of ``size``
        bytes went through here and a data-end record was written at ``data_end_at``; else None.
        """
        return self.before_data_end.get(data_end_at) if size == self.size else None

    def __getattr__(self, name):   # tell, flush, close, ...: the file's own
        return getattr(self._file, name)



def seal_mcap(path, compression: str, crcs: Sequence[int], tracker: Optional[CrcTracker] = None) -> bool:
    """Write the CRCs into an MCAP file that rosbags closed with chunks compressed as
    :func:`compress_chunks` set up, in place: each chunk's (``crcs``, in order) where its record
    holds 0, the data section's and the summary's.  The data section's comes from ``tracker``
    (:func:`track_data_crc`) when it saw the whole file and no chunk needed its CRC; else the
    file is read once for it.  The file is checked first (footer, summary, each chunk's
    compression and CRC, the data-end record); returns False, the file untouched, if it is not
    such a file.  A zero CRC means "not computed" to every reader, so the file is valid at
    every step.
    """
    from mcap.opcode import Opcode

    name = compressor_for(compression)(b"")[0]
    u32, u64 = _U32, _U64
    with open(path, "r+b") as f:
        size = f.seek(0, os.SEEK_END)
        footer_at = size - 8 - 29
        if footer_at < 8:
            return False
        f.seek(footer_at)
        tail = f.read(29 + 8)
        if tail[0] != Opcode.FOOTER or tail[29:] != _MAGIC:
            return False
        summary_start = u64.unpack_from(tail, 9)[0]
        data_end_at = summary_start - 13
        if not 8 < data_end_at < footer_at:
            return False
        f.seek(data_end_at)
        data_end = f.read(13)
        if data_end[0] != Opcode.DATA_END or u64.unpack_from(data_end, 1)[0] != 4:
            return False
        summary = f.read(footer_at - summary_start)
        chunks, at = [], 0
        while at + 9 <= len(summary):
            op, length = summary[at], u64.unpack_from(summary, at + 1)[0]
            if op == Opcode.CHUNK_INDEX:
                chunks.append(u64.unpack_from(summary, at + 9 + 16)[0])
            at += 9 + length
        if len(chunks) != len(crcs):
            return False
        want = name.encode()
        unset = []   # chunks whose record holds CRC 0 (rosbags' own chunk closer wrote them)
        for off, crc in zip(chunks, crcs):
            f.seek(off)
            head = f.read(9 + 28 + 4 + len(want))
            if head[0] != Opcode.CHUNK or u32.unpack_from(head, 37)[0] != len(want) or head[41:] != want:
                return False
            have = u32.unpack_from(head, 9 + 24)[0]
            if have != crc:
                if have != 0:
                    return False
                unset.append((off, crc))
        for off, crc in unset:
            f.seek(off + 9 + 24)
            f.write(u32.pack(crc))
        f.flush()
        crc = None if tracker is None or unset else tracker.data_section_crc(data_end_at, size)
        if crc is None:
            f.seek(0)
            crc, left = 0, data_end_at
            while left:
                block = f.read(min(left, 1 << 22))
                if not block:
                    raise ValueError(f"{path}: shorter than its summary says")
                crc = zlib.crc32(block, crc)
                left -= len(block)
        f.seek(data_end_at + 9)
        f.write(u32.pack(crc))
        f.seek(size - 12)   # the summary CRC covers the summary and the footer up to it
        f.write(u32.pack(zlib.crc32(tail[:25], zlib.crc32(summary))))
    return True


