"""rosbag2 bags (version 9, MCAP storage) written through public APIs only: the ``mcap``
package's ``Writer`` for the file (chunks, compression, CRCs, message indexes, summary) and
the rosbags typestore's public methods for the message definitions and type hashes;
``metadata.yaml`` is written here, in rosbag2's own layout.

No ROS runtime is needed.  Timestamps are integer nanoseconds of simulated time.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Dict, List, NamedTuple, Sequence

import yaml

from fo_quad_msgs.errors import BagError

__all__ = ["BagWriter", "Connection"]

#: Bytes of messages a chunk holds before it is compressed and written.
CHUNK_SIZE = 1 << 20
#: rosbag2's bag format version written in ``metadata.yaml``.
ROSBAG2_VERSION = 9


class Connection(NamedTuple):
    """One topic of a bag: the MCAP channel ``id`` its messages go to."""

    id: int
    topic: str
    msgtype: str


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("fo_quad")
    except PackageNotFoundError:   # run from a source tree
        return "source"


def _yaml(data) -> str:
    return yaml.safe_dump(data, default_flow_style=False, sort_keys=False)


class BagWriter:
    """A rosbag2 bag being written: ``add_connection``, ``write``, ``flush``, ``close``.

    Parameters
    ----------
    path : str or Path
        The bag directory; it must not exist yet.
    compression : str
        Chunk compression: ``zstd``, ``lz4`` or ``none``.
    chunk_size : int
        Bytes of messages a chunk holds before it is written.

    Notes
    -----
    The MCAP file (``<bag>/<name>.mcap``) has every CRC (chunks, data section, summary), the
    message indexes and the summary; ``metadata.yaml`` is written at :meth:`close`.  A bag whose
    writer died before :meth:`close` holds every chunk written so far (:meth:`flush` writes the
    pending one), which ``fo-quad analyze`` salvages.
    """

    def __init__(self, path, compression: str = "zstd", chunk_size: int = CHUNK_SIZE):
        from mcap.writer import CompressionType, Writer

        from fo_quad_sim.offline.bagio import typestore

        kinds = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in kinds:
            raise ValueError(f"unknown compression {compression!r} (zstd, lz4 or none)")
        self.path = Path(path)
        try:
            self.path.mkdir(mode=0o755, parents=True)
        except FileExistsError:
            raise BagError(f"{self.path} exists already, not overwriting") from None
        self.file_name = f"{self.path.name}.mcap"
        self._file = open(self.path / self.file_name, "xb")
        self._mcap = Writer(self._file, chunk_size=chunk_size, compression=kinds[compression],
                            enable_crcs=True, enable_data_crcs=True)
        self._mcap.start(profile="ros2", library=f"fo_quad {_version()}")
        self._typestore = typestore()
        self._schemas: Dict[str, int] = {}
        self._topics: List[dict] = []
        self.connections: List[Connection] = []
        self.counts: Dict[int, int] = {}
        self.custom_data: Dict[str, str] = {}
        self.min_ns, self.max_ns = 2**63 - 1, 0
        self.closed = False

    def add_connection(self, topic: str, msgtype: str, offered_qos: Sequence[dict] = ()) -> Connection:
        """Register ``topic`` of type ``msgtype``, whose publishers offer ``offered_qos`` (QoS
        profiles in ``metadata.yaml``'s form: ``history``, ``depth``, ``reliability``, ...).
        """
        if any(c.topic == topic for c in self.connections):
            raise BagError(f"{self.path}: topic {topic} added twice")
        ts = self._typestore
        if msgtype not in self._schemas:
            msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
            encoding = "ros2idl" if msgdef.startswith("=" * 80 + "\nIDL: ") else "ros2msg"
            self._schemas[msgtype] = self._mcap.register_schema(msgtype, encoding, msgdef.encode())
        profiles = [dict(q) for q in offered_qos]
        cid = self._mcap.register_channel(topic, "cdr", self._schemas[msgtype],
                                          {"offered_qos_profiles": _yaml(profiles).strip()})
        conn = Connection(cid, topic, msgtype)
        self.connections.append(conn)
        self.counts[cid] = 0
        self._topics.append({"name": topic, "type": msgtype, "serialization_format": "cdr",
                             "offered_qos_profiles": profiles, "type_description_hash": ts.hash_rihs01(msgtype)})
        return conn

    def write(self, connection: Connection, timestamp: int, data) -> None:
        """Add one serialized (CDR) message of ``connection`` at ``timestamp`` [ns]."""
        cid = connection.id
        self._mcap.add_message(cid, timestamp, data, timestamp)
        self.counts[cid] += 1
        if timestamp < self.min_ns:
            self.min_ns = timestamp
        if timestamp > self.max_ns:
            self.max_ns = timestamp

    def set_custom_data(self, key: str, value: str) -> None:
        """Set ``custom_data[key]`` of ``metadata.yaml`` (a string)."""
        if not isinstance(value, str):
            raise TypeError(f"custom data {key!r} must be a string, not {type(value).__name__}")
        self.custom_data[key] = value

    def flush(self) -> None:
        """Write the pending chunk (if it holds a message) and flush the file: what was written
        is on disk and survives a writer killed outright.
        """
        if not self.closed:
            self._mcap.flush()

    def metadata(self) -> dict:
        """The bag's ``rosbag2_bagfile_information``, as ``metadata.yaml`` holds it."""
        count = sum(self.counts.values())
        start = self.min_ns if count else 0
        duration = {"nanoseconds": max(0, self.max_ns - self.min_ns) if count else 0}
        return {
            "version": ROSBAG2_VERSION, "storage_identifier": "mcap",
            "relative_file_paths": [self.file_name],
            "duration": duration, "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [{"topic_metadata": t, "message_count": self.counts[c.id]}
                                          for t, c in zip(self._topics, self.connections)],
            "compression_format": "", "compression_mode": "",
            "files": [{"path": self.file_name, "starting_time": {"nanoseconds_since_epoch": start},
                       "duration": dict(duration), "message_count": count}],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": "jazzy",
        }

    def close(self) -> None:
        """Finish the MCAP file (its metadata record, summary, CRCs), then write ``metadata.yaml``;
        safe to call twice.
        """
        if self.closed:
            return
        self.closed = True
        info = self.metadata()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": _yaml(info).strip()})
        self._mcap.finish()
        self._file.close()
        meta = self.path / "metadata.yaml"
        tmp = meta.with_name("metadata.yaml.tmp")
        tmp.write_text(_yaml({"rosbag2_bagfile_information": info}))
        os.replace(tmp, meta)

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

