"""The provenance of a recorded run (the recorder's JSON mapping: scenario, controller,
vehicle, versions ...), from the first usable of its sources: the provenance topic,
``provenance.json`` in the bag directory, the custom data of ``metadata.yaml``."""
from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

from auv_control.analysis.bag_format import PROVENANCE_KEY, PROVENANCE_TOPIC
from auv_control.analysis.mcap_io import BagMessage, decode

__all__ = ['provenance', 'provenance_of']


def _custom_data_provenance(meta: Path) -> str | None:
    if not meta.is_file():
        return None
    try:
        info = yaml.safe_load(meta.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
        custom = info.get('custom_data') or {}
    except (yaml.YAMLError, KeyError, TypeError, AttributeError):
        return None
    return str(custom[PROVENANCE_KEY]) if PROVENANCE_KEY in custom else None


def provenance(bag: Path, raw_topic: list[tuple[int, str, bytes]] | None,
                warnings: list[str]) -> dict[str, Any]:
    """The first usable of: the provenance topic, provenance.json, metadata.yaml custom_data."""
    root = bag if bag.is_dir() else bag.parent
    prov_json = root / 'provenance.json'
    sources: list[tuple[str, Callable[[], str | None]]] = [
        (PROVENANCE_TOPIC, lambda: str(decode(raw_topic[:1])[0].data) if raw_topic else None),
        ('provenance.json', lambda: prov_json.read_text(encoding='utf-8') if prov_json.is_file() else None),
        ('metadata.yaml', lambda: _custom_data_provenance(root / 'metadata.yaml')),
    ]
    for source, get in sources:
        text = get()
        if text is None:
            continue
        try:
            prov = json.loads(text)
        except json.JSONDecodeError:
            warnings.append(f'provenance in {source} is not JSON: ignored')
            continue
        if isinstance(prov, dict):
            return prov
        warnings.append(f'provenance in {source} is not a JSON object: ignored')
    warnings.append('no provenance in the bag: scenario and controller named after the bag')
    return {}


def provenance_of(bag_dir: str | Path, messages: list[BagMessage], warnings: list[str]) -> dict[str, Any]:
    """The provenance of a bag read with :func:`read_messages` (same sources as read_run)."""
    rows = [(m.log_time, m.msgtype, m.data) for m in messages if m.topic == PROVENANCE_TOPIC]
    return provenance(Path(bag_dir), rows or None, warnings)
