"""Campaign throughput: cases/s on the local process pool (1 and 2 workers) and on a Ray
cluster of 1 and 2 nodes on this machine (ray.cluster_utils, 1 CPU per node), the overhead per
task of each backend, and what that means for chunk sizes and a 10^6-case campaign.

Each task runs `campaign_task.run_task` and also returns its own CPU and wall seconds, timed in
the worker, so that:
* cases/s per core = cases / CPU seconds of the workers (the figure a cluster's size
  multiplies; on this shared machine it moves much less with the others' load than wall time);
* cases/s = cases / wall seconds of the whole run (after one warm-up task per worker: the
  first task of a worker process loads the numba kernels, seconds, once per process);
* overhead per task = the driver's round trip of a task minus its wall time in the worker
  (submission, scheduling, argument and result transfer), median over tasks of one case of two
  control steps sent one at a time;
* the chunk that keeps the overhead under 5 %: overhead / (0.05 x wall s per case in a worker).

The machine is shared: the load average is printed before and after; wall figures move with
it. Usage: .venv/bin/python bench/campaign.py [--cases 256] [--batch 32] [--duration 10]
                                             [--overhead-tasks 30] [--skip-ray] [--json out.json]
"""
from __future__ import annotations

import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report  # noqa: E402

NODE = {'num_cpus': 1, 'object_store_memory': 80 * 2**20}
DT_TINY = 0.02  # two control steps (the metrics need two samples): a task that costs ~nothing


def timed_task(cases, duration, threads=1):
    """(cases, CPU s, wall s) of run_task on one chunk, timed in the worker."""
    from auv_sim.campaigns.campaign_task import run_task
    c0, t0 = time.process_time(), time.perf_counter()
    run_task(cases, duration, threads)
    return len(cases), time.process_time() - c0, time.perf_counter() - t0


def campaign_cfg(cases: int, duration: float) -> dict:
    """`cases` cases of the nominal scenario: one controller, `cases` seeds, one plant draw each."""
    return {'duration': duration, 'scenarios': ['nominal'], 'seeds': list(range(1, cases + 1)),
            'controllers': {'iagsta': {}}, 'plant_profile': {'added_mass_band': 0.2, 'linear_damping_band': 0.2,
                                                             'quadratic_damping_band': 0.2}}


def measure(results, serial, tasks, warm, tiny, duration) -> dict:
    """Throughput of tasks (after warm), then the per-task overhead of tiny tasks one at a time."""
    for _ in results(warm, duration):
        pass
    t0 = time.perf_counter()
    done = list(results(tasks, duration))
    wall = time.perf_counter() - t0
    n, cpu, worker_wall = (sum(d[i] for d in done) for i in range(3))
    trips = []
    for t in tiny:
        t1 = time.perf_counter()
        _, _, w = next(iter(serial([t], DT_TINY)))
        trips.append(time.perf_counter() - t1 - w)
    return {'cases_per_s': n / wall, 'cases_per_s_per_core': n / cpu, 'worker_wall_s_per_case': worker_wall / n,
            'overhead_s_per_task': statistics.median(trips), 'tasks': len(tasks)}


class LocalPool:
    """A spawn process pool kept across calls (the campaign's local backend, warm)."""

    def __init__(self, workers: int) -> None:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context('spawn'))

    def results(self, tasks, duration):
        from concurrent.futures import as_completed
        for fut in as_completed([self.pool.submit(timed_task, t, duration) for t in tasks]):
            yield fut.result()

    def close(self) -> None:
        self.pool.shutdown()


def ray_figures(tasks, warm, tiny, duration) -> dict[str, dict]:
    """The same on a Ray cluster of this machine: 1 node, then 2 (1 CPU each)."""
    import ray
    from ray.cluster_utils import Cluster

    from auv_sim.campaigns.campaign_ray import RayBackend
    out = {}
    cluster = Cluster(initialize_head=True, head_node_args=dict(NODE, include_dashboard=False))
    try:
        for nodes in (1, 2):
            if nodes == 2:
                cluster.add_node(**NODE)
                cluster.wait_for_nodes()
            with RayBackend(address=cluster.address) as backend:
                one = RayBackend(address=cluster.address, workers=1)
                one._task_env = backend._task_env

                def serial(ts, d, one=one):
                    return one.results(ts, d, fn=timed_task)

                out[f'ray, {nodes} node(s) x 1 CPU'] = fig = measure(
                    lambda ts, d, b=backend: b.results(ts, d, fn=timed_task), serial, tasks, warm * nodes, tiny,
                    duration)
            print(f'ray {nodes}: {fig}', flush=True)
    finally:
        if ray.is_initialized():
            ray.shutdown()
        cluster.shutdown()
    return out


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument('--cases', type=int, default=256)
    ap.add_argument('--batch', type=int, default=32)
    ap.add_argument('--duration', type=float, default=10.0, help='simulated s per case')
    ap.add_argument('--overhead-tasks', type=int, default=30)
    ap.add_argument('--skip-ray', action='store_true')
    args = ap.parse_args()
    from auv_sim.campaigns.campaign_file import expand
    from auv_sim.campaigns.runner import tasks_of
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}', flush=True)
    cases = expand(campaign_cfg(args.cases, args.duration))
    tasks = tasks_of(cases, args.batch)
    warm = tasks_of(cases[:2], 1)
    tiny = [[c] for c in cases[:args.overhead_tasks]]
    figs: dict[str, dict] = {}
    for workers in (1, 2):
        pool = LocalPool(workers)
        try:
            figs[f'local pool, {workers} worker(s)'] = fig = measure(
                pool.results, pool.results, tasks, warm * workers, tiny, args.duration)
        finally:
            pool.close()
        print(f'local {workers}: {fig}', flush=True)
    if not args.skip_ray:
        figs.update(ray_figures(tasks, warm, tiny, args.duration))
    per_case = statistics.median(f['worker_wall_s_per_case'] for f in figs.values())
    per_core = statistics.median(f['cases_per_s_per_core'] for f in figs.values())
    worst = max(f['overhead_s_per_task'] for f in figs.values())
    plan = {'cases_per_s_per_core': per_core, 'worker_wall_s_per_case': per_case, 'worst_overhead_s_per_task': worst,
            'min_chunk_for_5pct_overhead': worst / (0.05 * per_case)}
    for cores in (2, 16, 128, 1024):  # 10^6 cases at the CPU rate, chunks of --batch
        plan[f'hours_1e6_cases_{cores}_cores'] = 1e6 / per_core / cores / 3600 * (1 + worst / (args.batch * per_case))
    figs['plan'] = plan
    print(f'load average {" ".join(f"{x:.2f}" for x in os.getloadavg())}')
    report(figs, args.json)


if __name__ == '__main__':
    main()
