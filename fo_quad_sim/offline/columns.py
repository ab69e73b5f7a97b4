"""Numbers at fixed paths of many serialized messages of one type, read as numpy columns.

A bag's per-step streams repeat one layout: the same frame ids, the same sequence lengths,
so every number sits at the same byte offset in every message.  :func:`read_columns` learns
those offsets once per layout from the type's own serializer: it decodes one message, writes
a distinct sentinel into every number of it, serializes it again and finds each sentinel's
bytes.  A message of the same size whose other bytes (the encapsulation, string and sequence
lengths, characters, padding) equal the learning message's has that layout, so its numbers
are read from their offsets, all such messages at once.  Any other message is decoded in full
and read field by field: the result is what a full decode gives, for any input.

Decoding the 100 000 odometry, reference and command messages of a 25 s bag one by one was
most of ``fo-quad analyze``'s time.  No ROS runtime is needed (rosbags' type store).
"""

from __future__ import annotations

import struct
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

__all__ = ["read_columns", "get_path", "set_path", "base_type"]

#: How many layouts a stream may teach before the rest of it is decoded message by message.
MAX_LAYOUTS = 4
#: Messages compared at once (the temporaries are a few times this many messages' bytes).
BLOCK = 1 << 16

#: base type -> (struct code, numpy kind and size); other types are read by a full decode.
_BASE = {"float64": ("d", "f8"), "float32": ("f", "f4"), "int32": ("i", "i4"), "uint32": ("I", "u4"),
         "int64": ("q", "i8"), "uint64": ("Q", "u8")}
#: The numeric base types a column can hold (the narrower integers by a full decode only).
_NUMERIC = frozenset(_BASE) | {"int8", "uint8", "int16", "uint16"}


def _split(path: str) -> List[Any]:
    return [int(p) if p.isdigit() else p for p in path.split(".")]


def _walk(msg: Any, parts: Sequence[Any]) -> Any:
    for p in parts:
        msg = msg[p] if isinstance(p, int) else getattr(msg, p)
    return msg


def get_path(msg: Any, path: str) -> Any:
    """The value at the dotted ``path`` of ``msg`` (an integer part indexes a sequence)."""
    return _walk(msg, _split(path))


def set_path(msg: Any, path: str, value: Any) -> None:
    """Set the field at the dotted ``path`` of ``msg`` (as :func:`get_path` reads it) to ``value``."""
    parts = _split(path)
    parent = _walk(msg, parts[:-1])
    if isinstance(parts[-1], int):
        parent[parts[-1]] = value
    else:
        setattr(parent, parts[-1], value)


def base_type(typestore, msgtype: str, path: str) -> Optional[str]:
    """The ROS base type (``float64``, ``uint32``, ...) of the field at ``path`` of ``msgtype``,
    from the type store's definitions; None when the path does not end at a base type.
    """
    node: Any = (2, msgtype)   # (node type, what)
    for part in _split(path):
        kind, what = int(node[0]), node[1]
        if isinstance(part, int):
            if kind not in (3, 4):   # ARRAY, SEQUENCE
                return None
            node = what[0]
            continue
        if kind != 2:                # NAME: a message
            return None
        fields = dict(typestore.get_msgdef(what).fields)
        if part not in fields:
            return None
        node = fields[part]
    return node[1][0] if int(node[0]) == 1 else None


def _sentinel(i: int, base: str):
    """A value for number ``i`` of a message whose bytes occur nowhere else in it."""
    if base == "float64":
        return float.fromhex(f"0x1.5a5a{i:08x}p+300")
    if base == "float32":
        return float.fromhex(f"0x1.5a{i % 4096:03x}p+{20 + i // 4096}")
    if base in ("int32", "uint32"):
        return 0x3C5A0000 + i
    return 0x3C5A5A5A00000000 + i


def _numbers(typestore, node, value, prefix: str, out: list) -> None:
    """Append ``(path, base type)`` of every number of ``value`` (of type ``node``) that
    :data:`_BASE` covers, in the order of the message.
    """
    kind, what = int(node[0]), node[1]
    if kind == 1:
        if what[0] in _BASE:
            out.append((prefix, what[0]))
    elif kind == 2:
        for name, sub in typestore.get_msgdef(what).fields:
            _numbers(typestore, sub, getattr(value, name), f"{prefix}.{name}" if prefix else name, out)
    elif kind in (3, 4):
        for j in range(len(value)):
            _numbers(typestore, what[0], value[j], f"{prefix}.{j}", out)


def _writable(typestore, node, value):
    """``value`` (of type ``node``) with each numeric array a writable copy (a decoded
    message's arrays are read-only views of its bytes).
    """
    kind, what = int(node[0]), node[1]
    if kind == 2:
        for name, sub in typestore.get_msgdef(what).fields:
            setattr(value, name, _writable(typestore, sub, getattr(value, name)))
    elif kind in (3, 4):
        if isinstance(value, np.ndarray):
            return value.copy()
        return [_writable(typestore, what[0], v) for v in value]
    return value


class _Layout:
    """Where the wanted numbers sit in messages laid out like ``sample``.

    ``keep`` are the bytes that are no number at all (the encapsulation, string and sequence
    lengths, characters, padding): a message of the same size that has the sample's bytes
    there has the sample's layout.
    """

    def __init__(self, sample: bytes, keep: np.ndarray, offsets: Sequence[int], dtypes: Sequence[np.dtype]):
        self.size = len(sample)
        self.offsets, self.dtypes = list(offsets), list(dtypes)
        self.keep = np.flatnonzero(keep)
        self.sample = np.frombuffer(sample, dtype=np.uint8)[self.keep]

    def matches(self, rows: np.ndarray) -> np.ndarray:
        """Which rows (``(n, size)`` bytes) have this layout."""
        return (rows[:, self.keep] == self.sample).all(axis=1)

    def values(self, rows: np.ndarray) -> List[np.ndarray]:
        """Each wanted field of ``rows`` (of this layout), as a column."""
        return [np.ascontiguousarray(rows[:, off:off + dt.itemsize]).view(dt)[:, 0]
                for off, dt in zip(self.offsets, self.dtypes)]


def _learn(raw: bytes, msgtype: str, paths: Sequence[str], typestore) -> Optional[_Layout]:
    """The layout of ``raw`` for ``paths``, or None when its numbers cannot be located."""
    if len(raw) < 4 or raw[0] != 0 or raw[1] not in (0, 1):
        return None
    order = "<" if raw[1] == 1 else ">"
    msg = _writable(typestore, (2, msgtype), typestore.deserialize_cdr(raw, msgtype))
    numbers: list = []
    _numbers(typestore, (2, msgtype), msg, "", numbers)
    at_path = {}
    packed = []
    for i, (path, base) in enumerate(numbers):
        value = _sentinel(i, base)
        set_path(msg, path, value)
        packed.append(struct.pack(order + _BASE[base][0], value))
        at_path[path] = i
    if any(p not in at_path for p in paths):
        return None
    out = bytes(typestore.serialize_cdr(msg, msgtype, little_endian=raw[1] == 1))
    if len(out) != len(raw):
        return None
    keep = np.ones(len(raw), dtype=bool)
    offsets = []
    for p in packed:
        at = out.find(p)
        if at < 0 or out.find(p, at + 1) >= 0 or not keep[at:at + len(p)].all():
            return None
        keep[at:at + len(p)] = False
        offsets.append(at)
    want = [at_path[p] for p in paths]
    return _Layout(raw, keep, [offsets[i] for i in want],
                   [np.dtype(order + _BASE[numbers[i][1]][1]) for i in want])


def read_columns(raws: Sequence[bytes], msgtype: str, paths: Sequence[str], typestore) -> Dict[str, np.ndarray]:
    """``{path: column}`` of the messages ``raws`` (serialized ``msgtype``), in their order.

    Each column holds the field's value in every message, exactly as rosbags'
    ``typestore.deserialize_cdr`` gives it: float64 for floating-point fields, int64 for
    integer ones (a stamp's ``sec`` and ``nanosec``; uint64 for uint64 fields).  A path
    that is not a number of the type raises ValueError; one a message lacks (a second
    point) raises what the full decode's access raises (IndexError).
    """
    n = len(raws)
    bases = [base_type(typestore, msgtype, p) for p in paths]
    unknown = [p for p, b in zip(paths, bases) if b not in _NUMERIC]
    if unknown:
        raise ValueError(f"{msgtype} has no numeric field {unknown[0]!r}")
    cols = [np.zeros(n, dtype=np.float64 if b.startswith("float") else np.uint64 if b == "uint64" else np.int64)
            for b in bases]
    filled = np.zeros(n, dtype=bool)
    fast = all(b in _BASE for b in bases)
    by_size: Dict[int, List[int]] = {}
    for i, r in enumerate(raws):
        by_size.setdefault(len(r), []).append(i)
    tries = 0
    for size, idx in by_size.items():
        known: List[_Layout] = []   # the layouts of this size learned so far
        for b0 in range(0, len(idx) if fast else 0, BLOCK):   # bounded temporaries for long bags
            left = np.asarray(idx[b0:b0 + BLOCK])
            rows = np.frombuffer(b"".join(raws[i] for i in left), dtype=np.uint8).reshape(left.size, size)
            j = 0
            while left.size:
                if j == len(known):
                    if tries == MAX_LAYOUTS:
                        break
                    tries += 1
                    lay = _learn(raws[left[0]], msgtype, paths, typestore)
                    if lay is None:
                        break
                    known.append(lay)
                ok = known[j].matches(rows)
                for col, v in zip(cols, known[j].values(rows[ok])):
                    col[left[ok]] = v
                filled[left[ok]] = True
                left, rows = left[~ok], rows[~ok]
                j += 1
    for i in np.flatnonzero(~filled):
        msg = typestore.deserialize_cdr(raws[i], msgtype)
        for col, p in zip(cols, paths):
            col[i] = get_path(msg, p)
    return dict(zip(paths, cols))
