"""Facts of a recorded run beyond its signals (ROS-free): stamps answered twice with different
contents, failsafe messages, and the controller types in effect (from /parameter_events).
`auv_control.analysis.bag.read_run` puts them in a `Run`."""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from auv_control.analysis.run import NS, Stamps

__all__ = ['FAILSAFE_FRAME', 'answered_twice', 'controller_events', 'controller_label', 'failsafe_stamps', 'stamp_ns']

FAILSAFE_FRAME = 'failsafe'  # header.frame_id of a command a timer or fault path produced


def stamp_ns(msg: Any) -> int:
    """A message's header stamp in integer ns."""
    return int(msg.header.stamp.sec) * NS + int(msg.header.stamp.nanosec)


def answered_twice(stamps: Stamps, rows: Sequence[tuple[int, str, bytes]]) -> Stamps:
    """Stamps (sorted, int ns) that occur in several messages with different serialized contents.

    Args:
        stamps: The messages' header stamps (int ns).
        rows: Their (publish_time, msgtype, CDR bytes), in the same order.
    """
    payloads: dict[int, set[bytes]] = {}
    for s, row in zip(stamps.tolist(), rows, strict=True):
        payloads.setdefault(s, set()).add(row[2])
    return np.array(sorted(k for k, v in payloads.items() if len(v) > 1), dtype=np.int64)


def failsafe_stamps(stamps: Stamps, frame_ids: Sequence[str]) -> Stamps:
    """Sorted distinct stamps (int ns) of the messages whose ``header.frame_id`` is 'failsafe'."""
    return np.array(sorted({s for s, f in zip(stamps.tolist(), frame_ids, strict=True) if f == FAILSAFE_FRAME}),
                    dtype=np.int64)


def controller_events(msgs: Sequence[Any], rows: Sequence[tuple[int, str, bytes]]) -> list[tuple[int, str]]:
    """(time ns, value) of every ``controller_type`` declared or set in ParameterEvents, in
    time order; the time is the event's stamp (the node clock: sim time in the suite), else
    its publish time (the recorder's log time)."""
    out = []
    for m, row in zip(msgs, rows, strict=True):
        t = int(m.stamp.sec) * NS + int(m.stamp.nanosec) or row[0]
        for p in list(m.new_parameters) + list(m.changed_parameters):
            if p.name == 'controller_type' and p.value.type == 4:  # PARAMETER_STRING
                out.append((t, str(p.value.string_value)))
    out.sort(key=lambda e: e[0])
    return out


def controller_label(initial: str | None, events: Sequence[tuple[int, str]], t0_ns: int | None,
                     t1_ns: int | None) -> tuple[str | None, list[tuple[float, str, str]]]:
    """The controller types in effect over the control samples [t0, t1] and the switches.

    Args:
        initial: The type before any event (provenance), or None.
        events: From :func:`controller_events`.
        t0_ns: First control sample stamp (None: no samples, then every event counts).
        t1_ns: Last control sample stamp.

    Returns:
        (label, switches): types joined by '+' in the order they ran (None when nothing is
        known), and (time s, old, new) per change of value.

    Examples:
        >>> controller_label('iagsta', [(5 * NS, 'agsta')], 0, 10 * NS)
        ('iagsta+agsta', [(5.0, 'iagsta', 'agsta')])
        >>> controller_label('iagsta', [(0, 'iagsta'), (5 * NS, 'agsta')], 6 * NS, 10 * NS)[0]
        'agsta'
    """
    current = initial
    ran: list[str] = []
    switches: list[tuple[float, str, str]] = []
    for t, value in events:
        if current is not None and value != current:
            switches.append((t / NS, current, value))
        if t0_ns is not None and t > t0_ns and current is not None and current not in ran:
            ran.append(current)
        if t1_ns is None or t <= t1_ns:
            current = value
    if current is not None and current not in ran:
        ran.append(current)
    return ('+'.join(ran) if ran else None), switches
