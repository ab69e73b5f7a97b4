"""Per-step messages published as bytes from a template serialized once.

Handing rclpy a Python message costs a conversion of every field to C and then the CDR
serialization, every step: for an Odometry (two 36-double covariances, nested messages) that
was the largest share of the plant's time.  The messages a node sends each step keep their
shape for the whole run (same frame ids, same one-point trajectory), and only a few numbers
change.  :class:`RawTemplate` serializes the message once, finds where each of those numbers
sits in the bytes, and from then on writes the numbers into a copy of the template; the node
publishes the bytes (rclpy's raw publish).  Subscribers and bags get the same message.
The graph's own messages on these: :mod:`fo_quad_msgs.ros.codecs`.

The receiving side is the mirror image: turning a message's bytes into a Python message
builds every nested object and both covariance arrays, for the dozen numbers a node uses.
:class:`RawReader` reads those numbers straight out of the bytes whenever the bytes have the
shape of its template (same strings, same sequence lengths), and deserializes otherwise, so a
message from any other publisher (other frame ids, say) reads the same, only slower.
"""

from __future__ import annotations

import math
import re
import struct
from typing import Any, List, Sequence, Tuple

from rclpy.serialization import deserialize_message, serialize_message

__all__ = ["RawTemplate", "RawReader"]

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?")


def _resolve(msg: Any, path: str) -> Tuple[Any, str]:
    """The object holding the last attribute of ``path`` (``a.b[0].c``), and that attribute."""
    parts = path.split(".")
    obj = msg
    for part in parts[:-1]:
        m = _TOKEN.fullmatch(part)
        if m is None:
            raise ValueError(f"bad field path {path!r}")
        obj = getattr(obj, m.group(1))
        if m.group(2) is not None:
            obj = obj[int(m.group(2))]
    if _TOKEN.fullmatch(parts[-1]) is None or "[" in parts[-1]:
        raise ValueError(f"bad field path {path!r}")
    return obj, parts[-1]


def _get(msg: Any, path: str) -> Any:
    obj, name = _resolve(msg, path)
    return getattr(obj, name)


def _set(msg: Any, path: str, value: Any) -> None:
    obj, name = _resolve(msg, path)
    setattr(obj, name, value)


class RawTemplate:
    """The serialized ``msg`` with the fields named by ``paths`` rewritable in place.

    ``msg`` is a filled message (its shape: strings, sequence lengths; the fields not in
    ``paths`` keep its values in every message) of the type the publisher has; each path
    names a float64, int32 or uint32 field (``header.stamp.sec``,
    ``points[0].transforms[0].translation.x``).  :meth:`pack` takes one value per path, in
    order, and returns the message's bytes.
    """

    def __init__(self, msg: Any, paths: Sequence[str]):
        self.msg_type = type(msg)
        msg = deserialize_message(serialize_message(msg), self.msg_type)   # a copy: the caller's stays as is
        self.paths = tuple(paths)
        kinds = []
        for p in self.paths:
            v = _get(msg, p)
            if isinstance(v, float):
                kinds.append("d")
            elif isinstance(v, int) and p.endswith("nanosec"):
                kinds.append("I")
            elif isinstance(v, int):
                kinds.append("i")
            else:
                raise TypeError(f"{p}: only float64, int32 and uint32 fields can be templated")
        self._kinds = kinds
        for attempt in range(20):
            sentinels = self._sentinels(attempt)
            for p, s in zip(self.paths, sentinels):
                _set(msg, p, s)
            raw = bytes(serialize_message(msg))
            if raw[:2] != b"\x00\x01":
                raise RuntimeError("RawTemplate expects little-endian CDR")
            offsets = []
            for k, s in zip(kinds, sentinels):
                pat = struct.pack("<" + k, s)
                if raw.count(pat) != 1:
                    break
                offsets.append(raw.index(pat))
            else:
                break
        else:  # pragma: no cover - 20 random draws all colliding
            raise RuntimeError(f"RawTemplate: could not locate the fields of {self.msg_type.__name__}")
        self._raw = raw
        self._slots: List[Tuple[int, struct.Struct]] = [(o, struct.Struct("<" + k)) for o, k in zip(offsets, kinds)]
        # the check: every field reads back from the bytes where it was written
        back = deserialize_message(self.pack(sentinels), self.msg_type)
        for p, s in zip(self.paths, sentinels):
            if _get(back, p) != s:
                raise RuntimeError(f"RawTemplate: {p} does not read back")

    def _sentinels(self, attempt: int) -> list:
        import random

        rng = random.Random(7919 * (attempt + 1))
        out = []
        for k in self._kinds:
            if k == "d":
                while True:
                    v = struct.unpack("<d", rng.getrandbits(64).to_bytes(8, "little"))[0]
                    if math.isfinite(v) and v not in out:
                        break
            elif k == "I":
                v = rng.randrange(1 << 20, 999_999_999)
            else:
                v = rng.randrange(1 << 20, (1 << 31) - 1)
            out.append(v)
        return out

    def pack(self, values: Sequence[Any]) -> bytes:
        """The message's bytes with ``values`` (one per path) written in."""
        buf = bytearray(self._raw)
        for (off, st), v in zip(self._slots, values):
            st.pack_into(buf, off, v)
        return bytes(buf)


#: Sizes (= CDR alignments) of the primitive field types.
_PRIMITIVE = {"double": 8, "float": 4, "int64": 8, "uint64": 8, "int32": 4, "uint32": 4, "int16": 2,
              "uint16": 2, "int8": 1, "uint8": 1, "octet": 1, "byte": 1, "char": 1, "boolean": 1}


def _shape(msg: Any, pos: int, spans: List[Tuple[int, int, int]]) -> int:
    """Walk ``msg`` as plain CDR lays it out from body offset ``pos`` and note the bytes that
    make its shape: each string (length and characters) and each sequence length, as
    ``(start, end, count)``.  Returns the offset after the message.  Padding is left out: its
    bytes are whatever the serializing buffer held.
    """
    for name, typ in msg.get_fields_and_field_types().items():
        value = getattr(msg, name)
        seq = typ.startswith("sequence<")
        base = typ[len("sequence<"):].split(",", 1)[0].rstrip(">") if seq else typ.split("[", 1)[0]
        many = seq or base != typ
        if seq:
            pos += -pos % 4
            spans.append((pos, pos + 4, len(value)))
            pos += 4
        for v in (value if many else [value]):
            if base in _PRIMITIVE:
                size = _PRIMITIVE[base]
                pos += -pos % size + size
            elif base.startswith("string") and not base.startswith("wstring"):
                pos += -pos % 4
                n = len(v.encode()) + 1
                spans.append((pos, pos + 4 + n, n))
                pos += 4 + n
            elif "/" in base:
                pos = _shape(v, pos, spans)
            else:
                raise TypeError(f"RawReader: field type {typ!r} is not supported")
    return pos


class RawReader:
    """Read the fields named by ``paths`` out of the serialized bytes of a message.

    ``msg`` is a filled message whose shape (strings, sequence lengths) the expected messages
    share, ``paths`` as for :class:`RawTemplate`.  A message has that shape when it has the
    same size, encoding and strings and sequence lengths as ``msg``: then every field sits
    where it does in ``msg``.  :meth:`read` unpacks the fields with one
    :class:`struct.Struct` from such a message and deserializes any other, with the same
    result either way.
    """

    def __init__(self, msg: Any, paths: Sequence[str]):
        tpl = RawTemplate(msg, paths)
        self.msg_type, self.paths = tpl.msg_type, tpl.paths
        order = sorted(range(len(tpl._slots)), key=lambda i: tpl._slots[i][0])
        start = pos = tpl._slots[order[0]][0]
        fmt = "<"
        for i in order:
            off, st = tpl._slots[i]
            if off < pos:  # pragma: no cover - fields are disjoint in CDR
                raise RuntimeError("RawReader: overlapping fields")
            fmt += (f"{off - pos}x" if off > pos else "") + st.format.lstrip("<")
            pos = off + st.size
        self._start, self._struct = start, struct.Struct(fmt)
        rank = {i: r for r, i in enumerate(order)}
        self._perm = None if order == sorted(order) else tuple(rank[i] for i in range(len(order)))
        raw = tpl._raw
        marks: List[Tuple[int, int, int]] = []
        end = _shape(deserialize_message(raw, self.msg_type), 0, marks)
        # the walk must land where the serializer did, each length where it wrote one
        if end + 4 != len(raw) or any(struct.unpack_from("<I", raw, a + 4)[0] != n for a, _, n in marks):
            raise RuntimeError(f"RawReader: the CDR layout of {self.msg_type.__name__} is not the one expected")
        spans = [(0, 2)]   # the encapsulation: little-endian plain CDR
        for a, b, _ in marks:
            if a + 4 == spans[-1][1]:
                spans[-1] = (spans[-1][0], b + 4)
            else:
                spans.append((a + 4, b + 4))
        self._size, self._spans = len(raw), tuple((a, b, raw[a:b]) for a, b in spans)

    def has_shape(self, raw: bytes) -> bool:
        """Whether ``raw`` has the template's shape (so :meth:`read` unpacks it directly)."""
        return len(raw) == self._size and all(raw[a:b] == s for a, b, s in self._spans)

    def read(self, raw: bytes) -> tuple:
        """The values of the paths, in order, in the message ``raw``."""
        if self.has_shape(raw):
            vals = self._struct.unpack_from(raw, self._start)
            return vals if self._perm is None else tuple(vals[r] for r in self._perm)
        msg = deserialize_message(raw, self.msg_type)
        return tuple(_get(msg, p) for p in self.paths)
