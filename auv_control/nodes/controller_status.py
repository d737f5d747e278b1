"""The controller node's diagnostic status (`diagnostics`, 1 Hz and at every failsafe change):
its level and message from the node's state, and its counters and sample ages as values."""
from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from auv_control.estimation.validation import REASONS, Supervisor

__all__ = ['controller_diagnostics']

COUNTED = ('duplicate', 'unpaired', 'wrench_guarded', 'stale_dropped', 'late_steps')


def controller_diagnostics(*, vehicle: str, sup: Supervisor, failsafe_mode: str, counts: dict[str, int], ended: bool,
                           stepped: bool, waiting_ref: bool, reported: tuple[int, int], now_ns: int, steady: float,
                           stamp: Any) -> tuple[DiagnosticArray, tuple[int, int]]:
    """The status message at ROS time ``stamp``, and the (rejected, late) counts it reports
    (``reported``: those of the message before; a rise is a warning once)."""
    rejected, late = sum(counts[r] for r in REASONS), counts['late_steps']
    if sup.active:
        level, text = DiagnosticStatus.ERROR, f'failsafe ({failsafe_mode}): stale {", ".join(sup.stale)}'
    elif ended:
        level, text = DiagnosticStatus.OK, 'run ended'
    elif not stepped and not waiting_ref:
        level, text = DiagnosticStatus.WARN, 'waiting for sensor data'
    elif waiting_ref:
        level, text = DiagnosticStatus.WARN, 'no reference: no window covers the newest sample'
    elif rejected > reported[0]:
        level, text = DiagnosticStatus.WARN, f'{rejected - reported[0]} samples rejected'
    elif late > reported[1]:
        level, text = DiagnosticStatus.WARN, f'{late - reported[1]} late samples: adaptation paused'
    else:
        level, text = DiagnosticStatus.OK, 'ok'
    kv = {'failsafe': str(sup.active).lower(), 'failsafe_mode': failsafe_mode, 'failsafe_entries': sup.entries,
          'rejected': rejected, **{f'rejected.{r}': counts[r] for r in REASONS},
          'waiting_reference': str(waiting_ref).lower(), **{k: counts[k] for k in COUNTED}}
    for k, (ros, wall) in sup.ages(now_ns, steady).items():
        kv[f'age.{k}'] = f'{ros:.3f}'
        kv[f'age_steady.{k}'] = f'{wall:.3f}'
    st = DiagnosticStatus(level=level, name='controller', message=text, hardware_id=vehicle,
                          values=[KeyValue(key=k, value=str(v)) for k, v in kv.items()])
    d = DiagnosticArray(status=[st])
    d.header.stamp = stamp
    return d, (rejected, late)
