"""Reading the files of a recorded bag (ROS-free): MCAP records with mcap's stream reader,
stopping at the first broken record (a recorder killed mid-chunk), CDR decoding with the ROS 2
Jazzy type store, and the bag's custom data (``metadata.yaml`` or the MCAP ``rosbag2``
metadata record). `auv_control.analysis.bag` builds a `Run` from these.

Times: a recorder bag holds two per message (docs/recording.md, Times): ``log_time``, the
receive time, and ``publish_time``, the header stamp (else the log time). The analysis rows
(`RawFile.messages`) carry ``publish_time``, sim time in the suite, which is what the
signals' semantics need; `BagMessage` carries both (file order sorted by log time)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.records import Channel, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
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
        reader = StreamReader(f)
        try:
            for rec in reader.records:
                n_records += 1
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec.name
                elif isinstance(rec, Channel):
                    channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ''))
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    topic, msgtype = channels[rec.channel_id]
                    data = bytes(rec.data)
                    raw.messages.setdefault(topic, []).append((rec.publish_time, msgtype, data))
                    raw.order.append((rec.log_time, topic, msgtype, data, rec.publish_time))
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
