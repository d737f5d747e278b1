"""CDR messages of one topic decoded as columns (ROS-free): numpy arrays over the messages.

A recorded topic holds thousands of messages of one type and one layout: the same byte
length, and the same bytes wherever the layout is decided (encapsulation, string lengths
and contents, sequence counts, padding). rosbags' deserializer builds Python objects per
message (about 30 us each); here the first message of a layout is decoded with rosbags, its
numeric fields are located by walking the type's CDR layout over its bytes, and every
message with those same structural bytes is read at once: each numeric field is a strided
view of the messages' concatenated bytes. The result is a *columnar message*: the attributes
of the rosbags message, where each number becomes an array over the messages (shape (n,)),
each numeric array or sequence an (n, k) array, and strings stay the template's (they are
identical in the group by construction).

The walk is checked, not trusted: the first and the last message of a group are decoded with
rosbags too and must equal the columns' first and last rows bit for bit; otherwise, and for
any message whose structural bytes differ, the message is decoded with rosbags alone (a
group of one). So `columns` returns exactly what rosbags decodes, in columns.
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import Any, cast

import numpy as np
from rosbags.typesys import Stores, get_typestore

__all__ = ['as_columns', 'columns']

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_CDR_LE = b'\x00\x01'  # encapsulation: plain CDR, little endian
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4  # rosbags Nodetype
_DTYPES = {'bool': '?', 'byte': 'u1', 'char': 'u1', 'uint8': 'u1', 'int8': 'i1', 'int16': '<i2',
           'uint16': '<u2', 'int32': '<i4', 'uint32': '<u4', 'int64': '<i8', 'uint64': '<u8',
           'float32': '<f4', 'float64': '<f8'}
#: Layouts tried per topic; the messages left after that are decoded one by one.
MAX_TEMPLATES = 8

Group = tuple[np.ndarray, Any]  # row indices into the topic, columnar message over those rows


def _fields(typename: str) -> list[tuple[str, tuple[int, Any]]]:
    """(name, (rosbags Nodetype, detail)) of a message type's fields."""
    return cast(Any, _TYPESTORE.fielddefs)[typename][1]


class _Layout:
    """The walk of one message: numeric fields (offset, dtype, count or None for a scalar)
    in a tree mirroring the message, and the structural byte mask."""

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 4
        self.structural = np.ones(len(data), dtype=bool)

    def align(self, size: int) -> None:
        self.pos += (-(self.pos - 4)) % size  # CDR aligns relative to the payload start

    def take(self, size: int) -> int:
        if self.pos + size > len(self.data):
            raise ValueError('short message')
        at = self.pos
        self.pos += size
        return at

    def count(self) -> int:
        self.align(4)
        at = self.take(4)
        return int.from_bytes(self.data[at:at + 4], 'little')

    def numeric(self, dtype: str, k: int | None) -> tuple[int, str, int | None]:
        size = np.dtype(dtype).itemsize
        if k != 0:
            self.align(size)
        at = self.take(size * (1 if k is None else k))
        if dtype != '?':  # a bool byte other than 0/1 must not pass as the template's bool
            self.structural[at:self.pos] = False
        return at, dtype, k

    def string(self) -> None:
        n = self.count()
        self.take(n)


def _walk(lay: _Layout, typename: str, obj: Any) -> dict[str, Any]:
    """The layout tree of message ``obj`` of type ``typename``; raises ValueError on a type
    this walk does not handle (wstring)."""
    out: dict[str, Any] = {}
    for name, (kind, detail) in _fields(typename):
        value = getattr(obj, name)
        if kind == _NAME:
            out[name] = _walk(lay, detail, value)
        elif kind == _BASE:
            out[name] = _element(lay, detail, value)
        else:
            (sub_kind, sub), bound = detail
            k = bound if kind == _ARRAY else lay.count()
            if sub_kind == _BASE and sub[0] in _DTYPES:
                out[name] = lay.numeric(_DTYPES[sub[0]], k)
            elif sub_kind == _BASE:
                out[name] = [_element(lay, sub, v) for v in value[:k]]
            else:
                out[name] = [_walk(lay, sub, v) for v in value[:k]]
    return out


def _element(lay: _Layout, detail: tuple[str, int], value: Any) -> Any:
    if detail[0] in _DTYPES:
        return lay.numeric(_DTYPES[detail[0]], None)
    if detail[0] == 'string':
        lay.string()
        return ('str', value)
    msg = f'no columnar decode for {detail[0]}'
    raise ValueError(msg)


def _view(tree: Any, rows: np.ndarray) -> Any:
    """The columnar message of a layout tree over the (n, L) uint8 bytes of its messages."""
    if isinstance(tree, dict):
        return SimpleNamespace(**{k: _view(v, rows) for k, v in tree.items()})
    if isinstance(tree, list):
        return [_view(v, rows) for v in tree]
    if tree[0] == 'str':
        return tree[1]
    at, dtype, k = tree
    size = np.dtype(dtype).itemsize * (1 if k is None else k)
    col = rows[:, at:at + size].view(dtype) if size else np.zeros((rows.shape[0], 0), dtype=dtype)
    return col[:, 0] if k is None else col


def as_columns(obj: Any, typename: str) -> Any:
    """One rosbags message as a columnar message of one row."""
    out = {}
    for name, (kind, detail) in _fields(typename):
        value = getattr(obj, name)
        if kind == _NAME:
            out[name] = as_columns(value, detail)
        elif kind == _BASE:
            out[name] = np.array([value], dtype=_DTYPES[detail[0]]) if detail[0] in _DTYPES else value
        else:
            (sub_kind, sub), _ = detail
            if sub_kind == _BASE and sub[0] in _DTYPES:
                out[name] = np.asarray(value, dtype=_DTYPES[sub[0]]).reshape(1, -1)
            elif sub_kind == _BASE:
                out[name] = list(value)
            else:
                out[name] = [as_columns(v, sub) for v in value]
    return SimpleNamespace(**out)


def _same_row(col: Any, one: Any, row: int) -> bool:
    """Row ``row`` of columnar message ``col`` equals the one-row ``one``, bit for bit."""
    if isinstance(col, SimpleNamespace):
        a, b = vars(col), vars(one)
        return a.keys() == b.keys() and all(_same_row(a[k], b[k], row) for k in a)
    if isinstance(col, list):
        return len(col) == len(one) and all(_same_row(c, o, row) for c, o in zip(col, one, strict=True))
    if isinstance(col, np.ndarray):
        return (isinstance(one, np.ndarray) and col.dtype == one.dtype and col.shape[1:] == one.shape[1:]
                and col[row].tobytes() == one[0].tobytes())
    return bool(col == one)


def _decode(data: bytes, msgtype: str) -> Any:
    return _TYPESTORE.deserialize_cdr(data, msgtype)


def columns(rows: list[tuple[int, str, bytes]]) -> list[Group]:
    """The messages of (time, msgtype, CDR bytes) rows as groups (row indices, columnar
    message), every row in exactly one group; groups in order of their first row."""
    n = len(rows)
    lengths = np.fromiter((len(r[2]) for r in rows), dtype=np.int64, count=n)
    todo = np.ones(n, dtype=bool)
    groups: list[Group] = []
    templates = 0
    for first in range(n):
        if not todo[first]:
            continue
        _, msgtype, data = rows[first]
        obj = _decode(data, msgtype)
        group = None
        if templates < MAX_TEMPLATES and data[:2] == _CDR_LE:
            templates += 1
            group = _group(rows, first, obj, lengths, todo)
        if group is None:
            group = (np.array([first]), as_columns(obj, msgtype))
        todo[group[0]] = False
        groups.append(group)
    return groups


def _group(rows: list[tuple[int, str, bytes]], first: int, obj: Any, lengths: np.ndarray,
           todo: np.ndarray) -> Group | None:
    """The group of the not yet decoded rows that share row ``first``'s layout, or None."""
    _, msgtype, data = rows[first]
    lay = _Layout(data)
    try:
        tree = _walk(lay, msgtype, obj)
    except (ValueError, KeyError):
        return None
    cand = np.flatnonzero(todo & (lengths == len(data)))
    cand = np.array([i for i in cand if rows[i][1] == msgtype], dtype=np.int64)
    raw = np.frombuffer(b''.join(rows[i][2] for i in cand), dtype=np.uint8).reshape(cand.size, len(data))
    mask = lay.structural
    ok = (raw[:, mask] == raw[0, mask]).all(axis=1)  # cand[0] == first
    members = cand[ok]
    col = _view(tree, raw[ok])
    last = int(members[-1])
    if not (_same_row(col, as_columns(obj, msgtype), 0)
            and _same_row(col, as_columns(_decode(rows[last][2], msgtype), msgtype), members.size - 1)):
        return None
    return members, col
