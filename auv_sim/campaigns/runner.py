"""The campaign runner: a campaign's cases in tasks on the batch core, on a local process pool,
in this process or on a Ray cluster, streamed into DIR/cases.csv and resumed from it; the rows'
summaries (best gain point, distribution figures). `campaign` (auv_sim.cli.campaign) is its
command line; the Monte Carlo, the tuner and the screening run their cases through it."""
from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence, TextIO

import numpy as np

from auv_control.errors import ConfigError
from auv_sim.campaigns.campaign_file import expand, fingerprint, objective_value
from auv_sim.campaigns.campaign_store import CaseStore
from auv_sim.campaigns.campaign_task import METRIC_COLUMNS, run_task


@dataclass
class CampaignRun:
    """All rows (case order, typed), how many were found done in DIR and how many this run
    evaluated, and its wall seconds."""

    rows: list[dict[str, Any]]
    resumed: int
    ran: int
    seconds: float


class Progress:
    """`campaign [####......] 120/400 cases  3.2 cases/s  ETA 0:01:27` on one line of stream;
    the rate counts the cases of this run only (not those resumed from DIR)."""

    def __init__(self, total: int, done: int = 0, stream: TextIO | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.total, self.done, self.start_done = total, done, done
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.t0 = clock()

    def line(self) -> str:
        w = 30
        f = int(w * self.done / max(self.total, 1))
        ran, dt = self.done - self.start_done, self.clock() - self.t0
        rate = ran / dt if ran and dt > 0 else 0.0
        left = self.total - self.done
        eta = _hms(left / rate) if rate > 0 else ('0:00:00' if left == 0 else '-')
        speed = f'{rate:.3g} cases/s' if rate > 0 else '- cases/s'
        return f'campaign [{"#" * f}{"." * (w - f)}] {self.done}/{self.total} cases  {speed}  ETA {eta}'

    def update(self, n: int = 0) -> None:
        self.done += n
        self.stream.write('\r' + self.line())
        if self.done >= self.total:
            self.stream.write('\n')
        self.stream.flush()


def _hms(s: float) -> str:
    s = int(round(s))
    return f'{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}'


def tasks_of(cases: Sequence[dict[str, Any]], size: int) -> list[list[dict[str, Any]]]:
    """Chunks of up to `size` cases of one scenario and one plant profile each (the batch core
    runs one profile per call: a campaign's variants may name their own)."""
    groups: dict[tuple[str, str], list] = {}
    for c in cases:
        key = (c['scenario'], json.dumps(c.get('profile_spec'), sort_keys=True, default=str))
        groups.setdefault(key, []).append(c)
    return [group[i:i + size] for group in groups.values() for i in range(0, len(group), size)]


def _local_results(tasks, duration, workers: int, threads: int) -> Iterator[list[dict[str, Any]]]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context('spawn')) as pool:
        for fut in as_completed([pool.submit(run_task, t, duration, threads) for t in tasks]):
            yield fut.result()


def run(cfg: Mapping[str, Any], out: str | Path, backend: str = 'local', workers: int | None = None,
        batch: int = 64, address: str | None = None, threads: int = 1, restart: bool = False,
        progress: bool = True) -> CampaignRun:
    """Run the cases of a campaign that DIR `out` does not hold yet, streaming rows into
    out/cases.csv; returns all rows in case order.

    backend 'local': a process pool of `workers` (default: CPU count); 'inline': this process,
    task after task (no pool to start: tests, small tunes); 'ray': see
    auv_sim.campaigns.campaign_ray (address, or RAY_ADDRESS: an existing cluster, `workers`
    then caps the tasks in flight). `threads`: numba threads (and Ray CPUs) per task.
    """
    if backend not in ('local', 'inline', 'ray'):
        raise ConfigError(f'backend must be local, inline or ray, got {backend!r}')
    if batch < 1 or threads < 1 or (workers is not None and workers < 1):
        raise ConfigError(f'--batch, --threads and --workers must be >= 1, got {batch}, {threads}, {workers}')
    t0 = time.monotonic()
    cases = expand(cfg)
    store = CaseStore(Path(out), fingerprint(cfg), len(cases), restart=restart)
    resumed = len(store.done)
    todo = [c for c in cases if c['case'] not in store.done]
    tasks = tasks_of(todo, batch)
    duration = cfg.get('duration')
    bar = Progress(len(cases), resumed) if progress else None
    if bar:
        bar.update()
    try:
        if backend == 'ray':
            from auv_sim.campaigns.campaign_ray import RayBackend
            with RayBackend(address, workers, threads) as ray_backend:
                for rows in ray_backend.results(tasks, duration):
                    store.append(rows)
                    if bar:
                        bar.update(len(rows))
        elif backend == 'inline':  # this process, one task after another (tests, a caller inside a worker)
            for task in tasks:
                rows = run_task(task, duration, threads)
                store.append(rows)
                if bar:
                    bar.update(len(rows))
        elif tasks:
            for rows in _local_results(tasks, duration, workers or os.cpu_count() or 1, threads):
                store.append(rows)
                if bar:
                    bar.update(len(rows))
    finally:
        store.close()
    rows = store.finish()
    return CampaignRun(rows=rows, resumed=resumed, ran=len(todo), seconds=time.monotonic() - t0)


def best_gains(rows, objective: Mapping[str, Any]) -> dict[str, Any]:
    """Per controller, the gain point with the best mean objective over its cases that ran
    (status ok); a gain point with failed cases ranks after every point without. The objective
    is one metric or a weighted sum of metrics (campaign_file.objective_value)."""
    mode = objective.get('mode', 'min')
    metric = 'weighted_sum' if 'weights' in objective else objective.get('metric', 'rmse_z')
    groups: dict[tuple[str, str], list[float]] = {}
    failed: dict[tuple[str, str], int] = {}
    for r in rows:
        key = (r['controller'], r['gains'])
        groups.setdefault(key, [])
        failed[key] = failed.get(key, 0) + (r['status'] != 'ok')
        if r['status'] == 'ok':
            groups[key].append(objective_value(r, objective))
    out: dict[str, Any] = {}
    sign = 1.0 if mode == 'min' else -1.0
    for (ctrl, gains), vals in groups.items():
        if not vals:
            continue
        m = float(np.mean(vals))
        rank = (failed[(ctrl, gains)], sign * m)
        cur = out.get(ctrl)
        if cur is None or rank < cur['_rank']:
            out[ctrl] = {'gains': json.loads(gains), 'mean': m, 'cases': len(vals), 'failed': failed[(ctrl, gains)],
                         'metric': metric, '_rank': rank}
    for v in out.values():
        del v['_rank']
    return out


def write(rows, out: Path, objective) -> None:
    """cases.parquet (with pyarrow), best.json and a box plot per metric (cases that ran);
    cases.csv is the run's own (auv_sim.campaigns.campaign_store)."""
    out.mkdir(parents=True, exist_ok=True)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
        pq.write_table(pa.Table.from_pylist(rows), out / 'cases.parquet')
    except ImportError:
        pass
    (out / 'best.json').write_text(json.dumps(best_gains(rows, objective), indent=2))
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    ok = [r for r in rows if r['status'] == 'ok']
    ctrls = sorted({r['controller'] for r in ok})
    if not ctrls:
        return
    for metric in [m for m in METRIC_COLUMNS if m.split('_')[0] in ('rmse', 'iae', 'int', 'chatter')]:
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.boxplot([[r[metric] for r in ok if r['controller'] == c] for c in ctrls])
        ax.set_xticks(range(1, len(ctrls) + 1), ctrls)
        ax.set_ylabel(metric)
        ax.set_title(f'{metric} per controller ({len(ok)} of {len(rows)} cases ran)')
        fig.tight_layout()
        fig.savefig(out / f'{metric}.png', dpi=100)
        plt.close(fig)
