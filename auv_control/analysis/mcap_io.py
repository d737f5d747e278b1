"""Reading the files of a recorded bag (ROS-free): MCAP records with mcap's stream reader,
stopping at the first broken record (a recorder killed mid-chunk), CDR decoding with the ROS 2
Jazzy type store, and the bag's custom data (``metadata.yaml`` or the MCAP ``rosbag2``
metadata record). `auv_control.analysis.bag` builds a `Run` from these.

Times: a recorder bag holds two per message (docs/recording.md, Times): ``log_time``, the
receive time, and ``publish_time``, the header stamp (else the log time). The analysis rows
(`RawFile.messages`) carry ``publish_time``, sim time in the suite, which is what the
signals' semantics need; `BagMessage` carries both (file order sorted by log time)."""
from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Message, MessageIndex, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk, get_chunk_data_stream
from rosbags.typesys import Stores, get_typestore

from auv_control.errors import BagError

__all__ = ['BagMessage', 'RawFile', 'custom_data', 'decode', 'mcap_files', 'read_mcap', 'read_messages']

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@dataclass
class RawFile:
    """Messages of one file: topic -> list of (publish_time, msgtype, data), and every
    message in file order as (log_time, topic, msgtype, data, publish_time)."""

    messages: dict[str, list[tuple[int, str, bytes]]] = field(default_factory=dict)
    order: list[tuple[int, str, str, bytes, int]] = field(default_factory=list)
    truncated: bool = False
    error: str = ''
    size: int = 0
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)  # MCAP metadata records


class _Message(NamedTuple):
    """The fields of an MCAP Message record that the readers use."""

    channel_id: int
    log_time: int
    publish_time: int
    data: bytes


_RECORD = struct.Struct('<BQ')  # opcode, length
_MESSAGE = struct.Struct('<HIQQ')  # channel_id, sequence, log_time, publish_time


def _chunk_records(chunk: Chunk) -> list[Any]:
    """The records of a chunk, as mcap's ``breakup_chunk`` gives them (a Message as a
    `_Message`), read with one ``struct`` call per record instead of mcap's stream objects.
    A chunk whose records are not exactly laid out (a short or overlong record, a Channel or
    Schema not filling its length) is left to ``breakup_chunk``, which then says what is wrong."""
    stream, size = get_chunk_data_stream(chunk)
    data = stream.read(size)
    out: list[Any] = []
    pos = 0
    while pos < size:
        if pos + _RECORD.size > size:
            return breakup_chunk(chunk)
        opcode, length = _RECORD.unpack_from(data, pos)
        body, pos = pos + _RECORD.size, pos + _RECORD.size + length
        if pos > size or (opcode == Opcode.MESSAGE and length < _MESSAGE.size):
            return breakup_chunk(chunk)
        if opcode == Opcode.MESSAGE:
            channel_id, _, log_time, publish_time = _MESSAGE.unpack_from(data, body)
            out.append(_Message(channel_id, log_time, publish_time, data[body + _MESSAGE.size:pos]))
        elif opcode in (Opcode.CHANNEL, Opcode.SCHEMA):
            sub = ReadDataStream(BytesIO(data[body:]))  # a string may run past the record, as in mcap's reading
            try:
                out.append(Channel.read(sub) if opcode == Opcode.CHANNEL else Schema.read(sub))
            except Exception:  # noqa: BLE001 - breakup_chunk raises what mcap says of it
                return breakup_chunk(chunk)
            if sub.count != length:
                return breakup_chunk(chunk)
    return out


class _Reader(StreamReader):
    """mcap's StreamReader that reads a MessageIndex record's entries (which read_mcap does not
    use) as one block instead of two ``read8`` calls per message: the same bytes consumed and,
    on a short file, the same error as ``MessageIndex.read`` (struct.error for a partial 8-byte
    read, EndOfFile for none); the record it yields has no entries. Overrides mcap's
    ``_read_record`` (mcap 1.6): should mcap stop calling it, the stock reading applies."""

    def _read_record(self, opcode: int, length: int) -> Any:
        if opcode != Opcode.MESSAGE_INDEX:
            return super()._read_record(opcode, length)
        stream = self._stream
        channel_id = stream.read2()
        records_length = stream.read4()
        wanted = 16 * -(-records_length // 16)  # MessageIndex.read reads (timestamp, offset) pairs up to the length
        got = len(stream.read(wanted)) if wanted else 0
        if got < wanted:
            if got % 8:
                struct.unpack('<Q', bytes(got % 8))  # the struct.error of the partial read8
            raise EndOfFile
        return MessageIndex(channel_id, [])


def _records(reader: StreamReader) -> Any:
    """The records of ``reader`` (made with ``emit_chunks=True``) with chunks broken up."""
    for rec in reader.records:
        if isinstance(rec, Chunk):
            yield from _chunk_records(rec)
        else:
            yield rec


def read_mcap(path: Path) -> RawFile:
    """Iterate the records of ``path``, stopping at the first broken one."""
    raw = RawFile(size=path.stat().st_size)
    if raw.size == 0:
        msg = f'{path}: the .mcap file is empty (0 bytes)'
        raise BagError(msg)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    complete = False
    n_records = 0
    with path.open('rb') as f:
        reader = _Reader(f, emit_chunks=True)
        try:
            for rec in _records(reader):
                n_records += 1
                if type(rec) is _Message or isinstance(rec, Message):  # the most frequent first
                    if rec.channel_id in channels:
                        topic, msgtype = channels[rec.channel_id]
                        data = bytes(rec.data)
                        raw.messages.setdefault(topic, []).append((rec.publish_time, msgtype, data))
                        raw.order.append((rec.log_time, topic, msgtype, data, rec.publish_time))
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ''))
                elif isinstance(rec, Metadata):
                    raw.metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Footer):
                    complete = True
        except Exception as err:  # noqa: BLE001 - any broken record ends the readable part
            raw.error = f'{type(err).__name__}: {err}' if str(err) else type(err).__name__
    if n_records == 0:
        msg = f'{path}: not a readable MCAP file ({raw.error or "no records"})'
        raise BagError(msg)
    raw.truncated = not complete
    return raw


def mcap_files(bag: Path, warnings: list[str]) -> list[Path]:
    """The .mcap files of a bag (directory or file): those metadata.yaml lists, else those present."""
    if not bag.exists():
        msg = f'{bag}: no such bag (directory or .mcap file)'
        raise BagError(msg)
    if bag.is_file():
        if bag.suffix != '.mcap':
            msg = f'{bag}: expected a bag directory or a .mcap file'
            raise BagError(msg)
        return [bag]
    meta = bag / 'metadata.yaml'
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
            files = [bag / p for p in info['relative_file_paths']]
            if all(p.is_file() for p in files) and files:
                return files
            warnings.append('metadata.yaml lists files that are missing: reading the .mcap files present')
        except (yaml.YAMLError, KeyError, TypeError):
            warnings.append('metadata.yaml is unreadable: reading the .mcap files present')
    else:
        warnings.append('no metadata.yaml (the recorder did not close the bag cleanly)')
    files = sorted(bag.glob('*.mcap'))
    if not files:
        msg = f'{bag}: no .mcap file in the bag directory'
        raise BagError(msg)
    return files


@dataclass(frozen=True)
class BagMessage:
    """One recorded message, undecoded: log time (ns, receive time), topic, 'pkg/msg/Type',
    CDR bytes, publish time (ns: the header stamp, else the log time)."""

    log_time: int
    topic: str
    msgtype: str
    data: bytes
    publish_time: int


def read_messages(bag_dir: str | Path) -> tuple[list[BagMessage], list[str]]:
    """Every readable message of a bag, sorted by log time (stable: ties keep file order),
    and the warnings (missing metadata.yaml, a truncated file). Raises BagError like read_run."""
    bag = Path(bag_dir)
    warnings: list[str] = []
    rows: list[BagMessage] = []
    for path in mcap_files(bag, warnings):
        raw = read_mcap(path)
        rows += [BagMessage(*r) for r in raw.order]
        if raw.truncated:
            warnings.append(f'{path.name} is truncated ({raw.error or "no footer"}): '
                            f'{len(raw.order)} messages readable')
    if not rows:
        raise BagError(f'{bag}: the bag holds no messages')
    rows.sort(key=lambda m: m.log_time)
    return rows, warnings


def decode(rows: list[tuple[int, str, bytes]]) -> list[Any]:
    """The messages of (time, msgtype, CDR bytes) rows, decoded."""
    return [_TYPESTORE.deserialize_cdr(data, msgtype) for _, msgtype, data in rows]


def custom_data(bag: Path, metadata: Mapping[str, Mapping[str, str]]) -> dict[str, str]:
    """custom_data of metadata.yaml, else of the MCAP ``rosbag2`` metadata record."""
    root = bag if bag.is_dir() else bag.parent
    texts = []
    meta = root / 'metadata.yaml'
    if meta.is_file():
        texts.append(meta.read_text(encoding='utf-8'))
    if 'serialized_metadata' in metadata.get('rosbag2', {}):
        texts.append(metadata['rosbag2']['serialized_metadata'])
    for text in texts:
        try:
            info = yaml.safe_load(text)
            info = info.get('rosbag2_bagfile_information', info)  # the MCAP record holds the inner mapping
            custom = info.get('custom_data') or {}
        except (yaml.YAMLError, KeyError, TypeError, AttributeError):
            continue
        if isinstance(custom, dict):
            return {str(k): str(v) for k, v in custom.items()}
    return {}
