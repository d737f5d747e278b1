"""Read a recorded run (an MCAP rosbag2 directory) into a named :class:`Run` (ROS-free).

The ``.mcap`` is read record by record with mcap's stream reader and decoded with
``get_typestore(Stores.ROS2_JAZZY)``; this copes with a bag whose recorder was killed
(``metadata.yaml`` missing, the file cut after its last flushed chunk): reading stops at the
first broken record, keeps what came before and says so in ``Run.warnings`` and
``Run.truncated``.

All times come from message stamps (sim time; the rows carry each message's MCAP
``publish_time``, its header stamp, not the receive time ``log_time``): ``Series.stamp_ns`` in integer ns,
``Series.t`` in s. Samples of a topic are sorted by stamp and de-duplicated (the
controller answers the lockstep handshake again with the same wrench: one control sample
per stamp; the last copy wins). A stamp of ``controller/wrench`` or ``thrusters/command``
answered twice with *different* contents (e.g. a failsafe's zeros after a timeout, then the
real command) is not silent: ``Run.answered_twice`` lists those stamps and a warning gives their
times. Failsafe messages (``header.frame_id == 'failsafe'``) are listed in ``Run.failsafe``.

Run facts beyond the signals:

* ``Run.run_status``: the simulator's last ``simulator/status`` JSON (the topic in the bag,
  else the ``auv_control.run_status`` custom data); ``reproducible: false`` is a warning.
* ``Run.lost``: the recorder's per-topic lost counts (``auv_control.counts`` custom data of
  ``metadata.yaml`` or of the MCAP ``rosbag2`` metadata record, else ``counts.json``); a
  non-zero count is a warning.
* ``Run.controller`` follows the recorded ``/parameter_events``: the ``controller_type``
  values in effect over the control samples, joined by ``+`` when it was switched during
  the run; ``Run.controller_switches`` gives the switch times (provenance: the initial value).

Provenance is taken from the ``/auv_control/provenance`` topic, else ``provenance.json`` in
the bag directory, else ``metadata.yaml``'s custom_data. Keys read here: ``scenario`` (the
scenario mapping with a ``name``, or a name), ``controller_type`` (or ``controller``),
``vehicle_preset`` (or ``vehicle``: the preset mapping, or a preset name) for thrust limits.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from auv_control.analysis.bag_format import COUNTS_KEY, PROVENANCE_TOPIC, RUN_STATUS_KEY, STATUS_TOPIC
from auv_control.analysis.cdr_columns import Group, columns
from auv_control.analysis.mcap_io import BagMessage, custom_data, decode, mcap_files, read_mcap, read_messages
from auv_control.analysis.provenance import provenance, provenance_of
from auv_control.analysis.run import NS, Mat, Run, Series, Stamps, Vec, Window, format_times, sample_reference
from auv_control.analysis.run_facts import (
    FAILSAFE_FRAME,
    answered_twice,
    controller_events,
    controller_label,
    failsafe_stamps,
)
from auv_control.errors import BagError
from auv_control.model.kinematics import euler_from_quat

# the data types (analysis.run) and the file reading (analysis.mcap_io) are re-exported here
__all__ = ['TOPICS', 'BagMessage', 'Run', 'Series', 'Window', 'format_times', 'provenance_of', 'read_messages',
           'read_run', 'sample_reference']

#: Topics read (relative names of docs/interfaces.md; matched in any namespace).
TOPICS = {
    'odometry': 'odometry/ground_truth',
    'reference': 'reference',
    'wrench': 'controller/wrench',
    'internals': 'controller/internals',
    'thrust': 'thrusters/command',
    'thrust_state': 'thrusters/state',
    'unmet': 'allocator/unmet',
}
#: Topics the metrics need: their absence is a warning.
REQUIRED = ('odometry', 'reference', 'wrench', 'internals', 'thrust')
PARAMETER_EVENTS = 'parameter_events'
#: Topics whose stamps answer a sensor sample: a stamp answered twice differently is a warning.
ANSWERS = ('wrench', 'thrust')


def _find_topic(present: Iterable[str], rel: str, warnings: list[str]) -> str | None:
    cands = sorted(t for t in present if t == '/' + rel or t.endswith('/' + rel))
    if len(cands) > 1:
        warnings.append(f'several {rel!r} topics {cands}: using {cands[0]}')
    return cands[0] if cands else None


def _sorted_unique(stamps: Stamps) -> tuple[Stamps, np.ndarray]:
    """Sort by stamp (stable) and keep the last sample of each stamp: (stamps, row indices)."""
    order = np.argsort(stamps, kind='stable')
    s = stamps[order]
    keep = np.ones(s.size, dtype=bool)
    keep[:-1] = s[1:] != s[:-1]
    return s[keep], order[keep]


def _ns(sec: np.ndarray, nanosec: np.ndarray) -> Stamps:
    return sec.astype(np.int64) * NS + nanosec.astype(np.int64)


def _stamps(groups: list[Group], n: int) -> Stamps:
    """Header stamps (int ns) of a topic's rows, in row order."""
    s = np.empty(n, dtype=np.int64)
    for idx, m in groups:
        s[idx] = _ns(m.header.stamp.sec, m.header.stamp.nanosec)
    return s


def _gather(groups: list[Group], n: int, width: int, get: Any) -> Mat:
    """(n, width) rows of ``get(columnar message)`` in row order."""
    out = np.empty((n, width))
    for idx, m in groups:
        out[idx] = get(m)
    return out


def _xyz(v: Any) -> Mat:
    return np.column_stack([v.x, v.y, v.z])


def _six(a: Any, b: Any) -> Mat:
    return np.column_stack([a.x, a.y, a.z, b.x, b.y, b.z])


def _wxyz(q: Any) -> Mat:
    return np.column_stack([q.w, q.x, q.y, q.z])


def _euler_rows(q: Any) -> Mat:
    """Euler angles (k, 3) of columnar quaternions (the scalar kernel per row)."""
    return np.array([euler_from_quat(r) for r in _wxyz(q)]).reshape(-1, 3)


def _vec6_series(groups: list[Group], n: int, get: Any) -> Series:
    if not n:
        return Series.empty(6)
    s, idx = _sorted_unique(_stamps(groups, n))
    return Series(s, _gather(groups, n, 6, get)[idx])


def _named_series(groups: list[Group], n: int, attr: str) -> Series:
    """JointState -> Series of ``attr`` (effort/position) aligned by name (NaN if absent)."""
    if not n:
        return Series.empty(0)
    s, idx = _sorted_unique(_stamps(groups, n))
    owner, at = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    for g, (rows, _) in enumerate(groups):
        owner[rows], at[rows] = g, np.arange(rows.size)
    kept = owner[idx]
    _, first = np.unique(kept, return_index=True)
    names: list[str] = []
    for g in kept[np.sort(first)]:
        names.extend(n for n in groups[g][1].name if n not in names)
    col = {n: i for i, n in enumerate(names)}
    values = np.full((idx.size, len(names)), np.nan)
    for g, (_, m) in enumerate(groups):
        r = np.flatnonzero(kept == g)
        vals = np.asarray(getattr(m, attr), dtype=np.float64)[at[idx[r]]]
        for j, name in enumerate(m.name[:vals.shape[1]]):
            values[r, col[name]] = vals[:, j]
    return Series(s, values, tuple(names))


def _internals(groups: list[Group], n: int, warnings: list[str]) -> dict[str, dict[str, tuple[Vec, Vec]]]:
    series = _named_series(groups, n, 'position')
    out: dict[str, dict[str, tuple[Vec, Vec]]] = {}
    for i, name in enumerate(series.names):
        quantity, _, axis = name.partition('.')
        if not axis:
            warnings.append(f'controller/internals: name {name!r} is not <quantity>.<axis>: ignored')
            continue
        ok = np.isfinite(series.values[:, i])
        out.setdefault(quantity, {})[axis] = (series.t[ok], series.values[ok, i].copy())
    return out


def _windows(groups: list[Group], n: int) -> tuple[Window, ...]:
    """The reference windows with points, in row order."""
    rows: list[Window | None] = [None] * n
    for idx, m in groups:
        if not m.points:
            continue
        t0 = _ns(m.header.stamp.sec, m.header.stamp.nanosec)
        times = np.stack([t0 + _ns(p.time_from_start.sec, p.time_from_start.nanosec) for p in m.points], axis=1)
        eta = np.stack([np.hstack([_xyz(p.transforms[0].translation), _euler_rows(p.transforms[0].rotation)])
                        for p in m.points], axis=1)
        eta_dot = np.stack([_six(p.velocities[0].linear, p.velocities[0].angular) for p in m.points], axis=1)
        eta_ddot = np.stack([_six(p.accelerations[0].linear, p.accelerations[0].angular) for p in m.points], axis=1)
        for j, row in enumerate(idx):
            rows[row] = Window(times[j].copy(), eta[j].copy(), eta_dot[j].copy(), eta_ddot[j].copy())
    return tuple(w for w in rows if w is not None)


def _name(prov: Mapping[str, Any], keys: tuple[str, ...]) -> str | None:
    for key in keys:
        v = prov.get(key)
        if isinstance(v, str) and v:
            return v
        if isinstance(v, Mapping):
            for sub in ('name', 'type', 'controller_type'):
                if isinstance(v.get(sub), str) and v[sub]:
                    return str(v[sub])
    return None


def _json_object(text: str | None, what: str, warnings: list[str]) -> dict[str, Any] | None:
    if text is None:
        return None
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        warnings.append(f'{what} is not JSON: ignored')
        return None
    if not isinstance(value, dict):
        warnings.append(f'{what} is not a JSON object: ignored')
        return None
    return value


def _lost_counts(bag: Path, custom: Mapping[str, str], warnings: list[str]) -> dict[str, int] | None:
    """The recorder's per-topic lost counts (custom data, else counts.json)."""
    tally = _json_object(custom.get(COUNTS_KEY), f'custom data {COUNTS_KEY}', warnings)
    counts_json = (bag if bag.is_dir() else bag.parent) / 'counts.json'
    if tally is None and counts_json.is_file():
        tally = _json_object(counts_json.read_text(encoding='utf-8'), 'counts.json', warnings)
    if tally is None or not isinstance(tally.get('lost'), dict):
        return None
    return {str(t): int(n) for t, n in tally['lost'].items()}


def _run_status(rows: list[tuple[int, str, bytes]] | None, custom: Mapping[str, str],
                warnings: list[str]) -> dict[str, Any] | None:
    """The last simulator/status message of the bag, else the run_status custom data."""
    if rows:
        last = max(rows, key=lambda r: r[0])
        status = _json_object(str(decode([last])[0].data), STATUS_TOPIC, warnings)
        if status is not None:
            return status
    return _json_object(custom.get(RUN_STATUS_KEY), f'custom data {RUN_STATUS_KEY}', warnings)


def read_run(bag_dir: str | Path) -> Run:
    """Read one recorded run.

    Args:
        bag_dir: A rosbag2 directory written by the recorder (or a ``.mcap`` file in it).

    Returns:
        A :class:`Run`. Damage that still leaves data (no metadata.yaml, a truncated
        ``.mcap``, missing topics) is described in ``Run.warnings``.

    Raises:
        BagError: The path does not exist, holds no ``.mcap``, the file is empty or not
            MCAP, or it holds no messages.
    """
    bag = Path(bag_dir)
    warnings: list[str] = []
    files = mcap_files(bag, warnings)
    messages: dict[str, list[tuple[int, str, bytes]]] = {}
    mcap_metadata: dict[str, dict[str, str]] = {}
    truncated = False
    for path in files:
        raw = read_mcap(path)
        mcap_metadata.update(raw.metadata)
        for topic, rows in raw.messages.items():
            messages.setdefault(topic, []).extend(rows)
        if raw.truncated:
            truncated = True
            n = sum(len(r) for r in raw.messages.values())
            last = max((row[0] for r in raw.messages.values() for row in r), default=0) / NS
            warnings.append(f'{path.name} is truncated ({raw.size} bytes, no footer; '
                            f'{raw.error or "ends early"}): {n} messages readable, up to time '
                            f'{last:.3f} s; analysing those')
    if not any(messages.values()):
        msg = f'{bag}: the bag holds no messages'
        raise BagError(msg)

    counts = {topic: len(rows) for topic, rows in sorted(messages.items())}
    custom = custom_data(bag, mcap_metadata)
    try:
        decoded: dict[str, list[Group]] = {}  # columnar messages (analysis.cdr_columns)
        sizes: dict[str, int] = {}
        found: dict[str, str] = {}
        for key, rel in TOPICS.items():
            topic = _find_topic(messages, rel, warnings)
            decoded[key] = columns(messages[topic]) if topic else []
            sizes[key] = len(messages[topic]) if topic else 0
            if topic:
                found[key] = topic
            if not topic and key in REQUIRED:
                warnings.append(f'no {rel!r} messages in the bag')
        prov = provenance(bag, messages.get(PROVENANCE_TOPIC), warnings)
        status_topic = _find_topic(messages, STATUS_TOPIC, warnings)
        run_status = _run_status(messages.get(status_topic) if status_topic else None, custom, warnings)
        events_topic = _find_topic(messages, PARAMETER_EVENTS, warnings)
        event_rows = messages[events_topic] if events_topic else []
        ctrl_events = controller_events(decode(event_rows), event_rows)
    except (KeyError, ValueError, IndexError, AttributeError, TypeError, struct.error) as err:
        msg = f'{bag}: cannot decode the messages ({type(err).__name__}: {err})'
        raise BagError(msg) from None

    twice: dict[str, list[float]] = {}
    failsafe: dict[str, list[float]] = {}
    for key in ANSWERS:
        if key not in found:
            continue
        rel = TOPICS[key]
        stamps = _stamps(decoded[key], sizes[key])
        dup = answered_twice(stamps, messages[found[key]])
        if dup.size:
            twice[rel] = (dup / NS).tolist()
            warnings.append(f'{rel}: {dup.size} stamps answered twice with different contents (the '
                            f'last copy is analysed) at {format_times(twice[rel])}')
        frames = [''] * sizes[key]
        for idx, m in decoded[key]:
            for i in idx:
                frames[i] = m.header.frame_id
        fs = failsafe_stamps(stamps, frames)
        if fs.size:
            failsafe[rel] = (fs / NS).tolist()
            warnings.append(f'{rel}: {fs.size} failsafe messages (frame_id {FAILSAFE_FRAME!r}) at '
                            f'{format_times(failsafe[rel])}')
    lost = _lost_counts(bag, custom, warnings)
    if lost and any(lost.values()):
        nonzero = {t: n for t, n in sorted(lost.items()) if n}
        warnings.append(f'the recorder lost {sum(nonzero.values())} messages before writing them: {nonzero}')
    if run_status is not None and run_status.get('reproducible') is False:
        warnings.append('the run is NOT reproducible (simulator/status: reproducible=false; '
                        f'faults {run_status.get("faults")}, failsafe commands '
                        f'{run_status.get("failsafe_commands")}, watchdog steps {run_status.get("watchdog_steps")})')

    odom, n_odom = decoded['odometry'], sizes['odometry']
    if n_odom:
        t_ns, keep = _sorted_unique(_stamps(odom, n_odom))
        pos = _gather(odom, n_odom, 3, lambda m: _xyz(m.pose.pose.position))[keep]
        quat = _gather(odom, n_odom, 4, lambda m: _wxyz(m.pose.pose.orientation))
        eta = np.hstack([pos, np.array([euler_from_quat(q) for q in quat[keep]]).reshape(-1, 3)])
        nu = _gather(odom, n_odom, 6, lambda m: _six(m.twist.twist.linear, m.twist.twist.angular))[keep]
    else:
        t_ns, eta, nu = np.zeros(0, dtype=np.int64), np.zeros((0, 6)), np.zeros((0, 6))
    windows = _windows(decoded['reference'], sizes['reference'])
    eta_d, off_grid = sample_reference(windows, t_ns)
    if off_grid:
        warnings.append(f'{off_grid} odometry stamps fall between reference grid points '
                        '(Hermite-interpolated)')
    uncovered = int(np.count_nonzero(np.isnan(eta_d[:, 0]))) if windows else 0
    if uncovered:
        warnings.append(f'{uncovered} odometry stamps are not covered by a reference window (eta_d NaN)')

    def _wrench(m: Any) -> Mat:
        return _six(m.wrench.force, m.wrench.torque)

    name = bag.name if bag.is_dir() else bag.stem
    wrench_ns = _stamps(decoded['wrench'], sizes['wrench'])
    label, switches = controller_label(_name(prov, ('controller_type', 'controller')), ctrl_events,
                                       int(wrench_ns.min()) if wrench_ns.size else None,
                                       int(wrench_ns.max()) if wrench_ns.size else None)
    for t, old, new in switches:
        warnings.append(f'controller_type switched from {old} to {new} at {t:.3f} s (/parameter_events)')
    return Run(
        path=bag,
        name=name,
        scenario=_name(prov, ('scenario', 'scenario_name')) or name,
        controller=label or name,
        t=t_ns.astype(np.float64) / NS,
        t_ns=t_ns,
        eta=eta,
        nu=nu,
        eta_d=eta_d,
        tau=_vec6_series(decoded['wrench'], sizes['wrench'], _wrench),
        internals=_internals(decoded['internals'], sizes['internals'], warnings),
        thrust=_named_series(decoded['thrust'], sizes['thrust'], 'effort'),
        thrust_state=_named_series(decoded['thrust_state'], sizes['thrust_state'], 'effort'),
        unmet=_vec6_series(decoded['unmet'], sizes['unmet'], _wrench),
        windows=windows,
        provenance=prov,
        counts=counts,
        warnings=warnings,
        truncated=truncated,
        run_status=run_status,
        lost=lost,
        answered_twice=twice,
        failsafe=failsafe,
        controller_switches=switches,
    )
