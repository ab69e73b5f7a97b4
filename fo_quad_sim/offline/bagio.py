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

    rosbags writes chunks uncompressed and without CRCs (all zero); the ``mcap`` library
    writes the chunk, data-section and summary CRCs and compresses each chunk (``zstd``,
    ``lz4`` or ``none``).  Schemas, channels, messages (with their times and sequence
    numbers), metadata and attachments are copied as they are, so ``metadata.yaml`` stays
    valid and every reader (rosbags, rosbag2, Foxglove) reads the same bag.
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


def open_writer(path: str | Path):
    """An opened rosbags rosbag2 writer (version 9, MCAP storage) and the Jazzy typestore."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    writer = Writer(Path(path), version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    return writer, typestore()
