"""read_mcap's own chunk reading against mcap's StreamReader: a small chunked file, cut at
every byte and with the records inside its chunks damaged, reads to the same messages, the
same truncation and the same error text as the stock record iteration."""
from __future__ import annotations

import struct
from pathlib import Path

import pytest
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from auv_control.analysis.mcap_io import read_mcap
from auv_control.errors import BagError


def _stock(path: Path) -> tuple:
    """What read_mcap gives, read with mcap's StreamReader as it comes (no fast path)."""
    schemas, channels, messages, order, metadata = {}, {}, {}, [], {}
    complete, n, error = False, 0, ''
    with path.open('rb') as f:
        try:
            for rec in StreamReader(f).records:
                n += 1
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ''))
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    topic, msgtype = channels[rec.channel_id]
                    messages.setdefault(topic, []).append((rec.publish_time, msgtype, bytes(rec.data)))
                    order.append((rec.log_time, topic, msgtype, bytes(rec.data), rec.publish_time))
                elif isinstance(rec, Metadata):
                    metadata[rec.name] = dict(rec.metadata)
                elif isinstance(rec, Footer):
                    complete = True
        except Exception as err:  # noqa: BLE001 - as read_mcap
            error = f'{type(err).__name__}: {err}' if str(err) else type(err).__name__
    if n == 0:
        return ('BagError', error or 'no records')
    return messages, order, not complete, error, metadata


def _ours(path: Path) -> tuple:
    try:
        raw = read_mcap(path)
    except BagError as err:
        return ('BagError', str(err).split('(', 1)[1][:-1]) if '(' in str(err) else ('BagError', str(err))
    return raw.messages, raw.order, raw.truncated, raw.error, raw.metadata


def _write(path: Path, compression: CompressionType) -> bytes:
    with path.open('wb') as f:
        w = Writer(f, chunk_size=300, compression=compression)
        w.start('ros2', 'test')
        s = w.register_schema('pkg/msg/A', 'ros2msg', b'float64 x')
        a = w.register_channel('/a', 'cdr', s)
        b = w.register_channel('/b', 'cdr', s, metadata={'k': 'v'})
        for i in range(40):
            w.add_message(a if i % 3 else b, log_time=10 * i, publish_time=10 * i + 1, data=bytes(range(i % 17)) * 3,
                          sequence=i)
        w.add_metadata('rosbag2', {'serialized_metadata': 'x: 1'})
        w.finish()
    return path.read_bytes()


@pytest.fixture(scope='module')
def small(tmp_path_factory) -> bytes:
    return _write(tmp_path_factory.mktemp('mcap') / 'small.mcap', CompressionType.NONE)


def _same(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / 'case.mcap'
    path.write_bytes(data)
    assert _ours(path) == _stock(path)


def test_the_whole_file_and_every_cut(small, tmp_path):
    assert _ours_complete(small, tmp_path)
    for cut in range(1, len(small)):
        _same(tmp_path, small[:cut])


@pytest.mark.parametrize('compression', [CompressionType.ZSTD, CompressionType.LZ4])
def test_compressed_chunks_and_their_cuts(tmp_path, compression):
    data = _write(tmp_path / 'c.mcap', compression)
    assert _ours_complete(data, tmp_path)
    for cut in range(1, len(data), 7):
        _same(tmp_path, data[:cut])


def _ours_complete(data: bytes, tmp_path: Path) -> bool:
    path = tmp_path / 'whole.mcap'
    path.write_bytes(data)
    messages, order, truncated, error, metadata = _ours(path)
    return len(order) == 40 and not truncated and not error and metadata == {'rosbag2': {'serialized_metadata': 'x: 1'}}


def _chunk_records(data: bytes) -> list[int]:
    """Offsets of the records inside the file's chunks."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, n = struct.unpack_from('<BQ', data, pos)
        if op == 0x06:
            comp = struct.unpack_from('<I', data, pos + 9 + 28)[0]
            start = pos + 9 + 32 + comp + 8
            end = start + struct.unpack_from('<Q', data, start - 8)[0]
            q = start
            while q < end:
                out.append(q)
                q += 9 + struct.unpack_from('<Q', data, q + 1)[0]
        pos += 9 + n
    return out


def test_damaged_records_inside_chunks(small, tmp_path):
    offsets = _chunk_records(small)
    assert len(offsets) > 40
    for at in offsets[:: 3]:
        length = struct.unpack_from('<Q', small, at + 1)[0]
        for new in (0, 5, 21, 22, length - 1, length + 1, length + 8, 10 ** 6):
            b = bytearray(small)
            struct.pack_into('<Q', b, at + 1, new)
            _same(tmp_path, bytes(b))
        for op in (0x03, 0x04, 0x05, 0x7F):
            b = bytearray(small)
            b[at] = op
            _same(tmp_path, bytes(b))
