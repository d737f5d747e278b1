"""The data of one recorded run, as `auv_control.analysis.bag.read_run` returns it (ROS-free,
no I/O): sampled series, reference windows, the `Run` record, and reference sampling."""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import NDArray

from auv_control.config.params import AXES
from auv_control.guidance.reference_window import ReferenceWindows

__all__ = ['MAX_TIMES', 'NS', 'Run', 'Series', 'Window', 'format_times', 'sample_reference']

Vec: TypeAlias = NDArray[np.float64]
Mat: TypeAlias = NDArray[np.float64]
Stamps: TypeAlias = NDArray[np.int64]

#: At most this many times are spelled out in one warning.
MAX_TIMES = 12
NS = 1_000_000_000


@dataclass(frozen=True, eq=False)
class Series:
    """One topic's samples, sorted by stamp, one row per distinct stamp.

    Attributes:
        stamp_ns: Message stamps, shape (N,), int ns (sim time).
        values: Samples, shape (N, k) (NaN where a named column was absent).
        names: Column names (thruster names ...), empty for fixed layouts.
    """

    stamp_ns: Stamps
    values: Mat
    names: tuple[str, ...] = ()

    @property
    def t(self) -> Vec:
        """Stamps in s, shape (N,)."""
        return self.stamp_ns.astype(np.float64) / NS

    def __len__(self) -> int:
        """Number of samples."""
        return int(self.stamp_ns.size)

    @classmethod
    def empty(cls, width: int, names: tuple[str, ...] = ()) -> Series:
        """A series without samples, shape (0, width)."""
        return cls(np.zeros(0, dtype=np.int64), np.zeros((0, width)), names)


@dataclass(frozen=True, eq=False)
class Window:
    """One reference window: grid times (N,) int ns and (N, 6) eta, eta_dot, eta_ddot."""

    times_ns: Stamps
    eta: Mat
    eta_dot: Mat
    eta_ddot: Mat


@dataclass(frozen=True, eq=False)
class Run:
    """Everything the analysis needs from one bag.

    Attributes:
        path: Bag directory.
        name: Bag directory name.
        scenario: Scenario name (provenance; fallback: ``name``).
        controller: Controller type (provenance; fallback: ``name``).
        t: Odometry stamps, shape (N,), s.
        t_ns: The same in int ns.
        eta: Pose [x y z phi theta psi] from ``odometry/ground_truth``, shape (N, 6), m and rad.
        nu: Body twist [u v w p q r], shape (N, 6).
        eta_d: Reference at the odometry stamps (exact grid lookup in the latest window
            covering the stamp), shape (N, 6), NaN where no window covers it.
        tau: ``controller/wrench`` (6 columns), N and N m.
        internals: quantity -> axis -> (t s, values) from ``controller/internals``.
        thrust: ``thrusters/command`` effort per thruster (N), names = thruster names.
        thrust_state: ``thrusters/state`` effort per thruster (N).
        unmet: ``allocator/unmet`` (6 columns).
        windows: Reference windows in arrival order.
        provenance: The recorder's provenance mapping ({} if none).
        counts: Messages read per topic.
        warnings: What was missing or damaged, one sentence each.
        truncated: True when the ``.mcap`` ended before its footer (recorder killed).
        run_status: The simulator's last status mapping (None when not recorded).
        lost: The recorder's lost count per topic (None when the bag does not say).
        answered_twice: Relative topic -> stamps (s) answered twice with different contents.
        failsafe: Relative topic -> stamps (s) of failsafe messages.
        controller_switches: (time s, old type, new type) of each run-time switch of
            ``controller_type`` found in ``/parameter_events``.
    """

    path: Path
    name: str
    scenario: str
    controller: str
    t: Vec
    t_ns: Stamps
    eta: Mat
    nu: Mat
    eta_d: Mat
    tau: Series
    internals: dict[str, dict[str, tuple[Vec, Vec]]]
    thrust: Series
    thrust_state: Series
    unmet: Series
    windows: tuple[Window, ...]
    provenance: dict[str, Any]
    counts: dict[str, int]
    warnings: list[str] = field(default_factory=list)
    truncated: bool = False
    run_status: dict[str, Any] | None = None
    lost: dict[str, int] | None = None
    answered_twice: dict[str, list[float]] = field(default_factory=dict)
    failsafe: dict[str, list[float]] = field(default_factory=dict)
    controller_switches: list[tuple[float, str, str]] = field(default_factory=list)

    @property
    def reproducible(self) -> bool | None:
        """The simulator's verdict (None when the bag has no run status)."""
        v = (self.run_status or {}).get('reproducible')
        return v if isinstance(v, bool) else None

    @property
    def axes(self) -> tuple[str, ...]:
        """Controlled axes found in the internals, in ``AXES`` order."""
        found = {a for q in self.internals.values() for a in q}
        return tuple(a for a in AXES if a in found)


def sample_reference(windows: Iterable[Window], t_ns: Stamps | Sequence[int]) -> tuple[Mat, int]:
    """The reference eta_d at stamps ``t_ns``, as the controller samples it.

    Each stamp takes the window with the latest start that covers it; a stamp on the
    window's grid is an exact lookup, one between grid points is Hermite-interpolated
    (``auv_control.guidance.reference_window``).

    Args:
        windows: Reference windows (any order).
        t_ns: Stamps, shape (N,), int ns.

    Returns:
        eta_d, shape (N, 6) (NaN where no window covers the stamp), and the number of
        stamps that fell between grid points.

    Examples:
        >>> w = Window(np.array([0, 10]), np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)))
        >>> eta_d, off = sample_reference([w], np.array([0, 10, 20]))
        >>> (eta_d[:, 0].tolist()[:2], bool(np.isnan(eta_d[2, 0])), off)
        ([0.0, 0.0], True, 0)
    """
    t = np.asarray(t_ns, dtype=np.int64)
    out = np.full((t.size, 6), np.nan)
    off_grid = np.zeros(t.size, dtype=bool)
    for w in sorted(windows, key=lambda w: int(w.times_ns[0]) if w.times_ns.size else 0):
        if w.times_ns.size == 0:
            continue
        inside = np.flatnonzero((t >= w.times_ns[0]) & (t <= w.times_ns[-1]))
        if inside.size == 0:
            continue
        j = np.clip(np.searchsorted(w.times_ns, t[inside]), 0, w.times_ns.size - 1)
        exact = w.times_ns[j] == t[inside]
        out[inside[exact]] = w.eta[j[exact]]
        off_grid[inside[exact]] = False
        between = inside[~exact]
        if between.size:
            rw = ReferenceWindows(keep=1)
            rw.add(w.times_ns, w.eta, w.eta_dot, w.eta_ddot)
            for k in between:
                ref = rw.sample(int(t[k]))
                if ref is not None:
                    out[k] = ref[0]
            off_grid[between] = True
    return out, int(np.count_nonzero(off_grid))


def format_times(times: Sequence[float]) -> str:
    """'1.230, 4.560 s' (at most MAX_TIMES, then '... (N in all)')."""
    shown = ', '.join(f'{t:.3f}' for t in times[:MAX_TIMES])
    more = f', ... ({len(times)} in all)' if len(times) > MAX_TIMES else ''
    return f'{shown}{more} s'
