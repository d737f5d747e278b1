"""The Ray backend of campaigns: connect (or start a local instance), ship the code, run tasks.

* Connecting: with an address (`--address`, or `RAY_ADDRESS`) Ray connects to the running
  cluster and starts nothing (no num_cpus: the cluster's size is the cluster's); `--workers`
  then caps the tasks in flight (default: the cluster's CPUs / --threads). Without one, a
  new local instance with `--workers` CPUs (default: all) is started, even when this
  machine runs a cluster started by `ray start`. A Ray already initialised by the caller is
  used as it is.
* Shipping the code: the runtime environment's `working_dir` is a staged copy of the
  project's code and config (`stage_code`: package.xml, config/, auv_control/, auv_sim/ with
  the numba kernel cache that `python -m auv_sim.warmup --batch` compiled in their
  __pycache__), so a node that has only the pinned wheels runs the cases with this code, and a
  node with the driver's CPU loads the compiled batch core instead of compiling it (minutes);
  another CPU compiles it once per node and code version. Ray uploads the copy once per
  content hash and puts it first on the workers' PYTHONPATH. In a Ray initialised by the
  caller, the copy is uploaded the way ray.init uploads a working_dir (Ray's own function) and
  goes with each task as a gcs:// URI.
* Tasks: one chunk of cases of one scenario per task (`campaign_task.run_task`), num_cpus =
  --threads, results as they finish.
"""
from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

from auv_sim.campaigns.campaign_task import run_task

NUMBA_CACHE_SUFFIXES = ('.nbi', '.nbc')  # numba's cache index and data files
# Ray leaves __pycache__ out of a working_dir by default (ray_constants); the staged copy holds
# nothing else of it than the numba cache
EXCLUDES_ENV = 'RAY_OVERRIDE_RUNTIME_ENV_DEFAULT_EXCLUDES'


def stage_code(dest: Path) -> Path:
    """Copy what a worker needs into dest: package.xml and config/ (where
    auv_control.config.paths.config_dir finds them) and the two packages' sources with their numba
    cache files; returns dest."""
    import auv_control
    import auv_sim
    from auv_control.config.paths import config_dir
    cfg = config_dir()
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copy2(cfg.parent / 'package.xml', dest / 'package.xml')
    shutil.copytree(cfg, dest / 'config')
    for pkg in (auv_control, auv_sim):
        src = Path(pkg.__file__).resolve().parent
        for f in src.rglob('*'):
            keep = f.suffix == '.py' or (f.parent.name == '__pycache__' and f.suffix in NUMBA_CACHE_SUFFIXES)
            if f.is_file() and keep:
                target = dest / src.name / f.relative_to(src)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(f, target)
    return dest


class RayBackend:
    """Context manager: Ray connected (or started), the code staged; `results` runs tasks."""

    def __init__(self, address: str | None = None, workers: int | None = None, threads: int = 1) -> None:
        self.address = address or os.environ.get('RAY_ADDRESS') or None
        self.workers = workers
        self.threads = threads
        self._started = False
        self._stage: str | None = None
        self._task_env: dict[str, Any] | None = None
        self._excludes: tuple[str | None] | None = None  # (the caller's value,) once overridden

    def __enter__(self) -> RayBackend:
        try:
            return self._enter()
        except BaseException:  # Ray did not start (or connect): no staged copy left behind
            self.__exit__(None, None, None)
            raise

    def _enter(self) -> RayBackend:
        import ray
        self._stage = tempfile.mkdtemp(prefix='campaign-code-')
        env = {'working_dir': str(stage_code(Path(self._stage) / 'code'))}
        self._excludes = (os.environ.get(EXCLUDES_ENV),)
        os.environ[EXCLUDES_ENV] = '.git,.venv,venv'  # while Ray packs the copy (init, or the first task)
        if ray.is_initialized():  # the caller's Ray: the code goes with each task, which takes URIs only
            # the upload that ray.init does for a job's working_dir (Ray 2.60, pinned)
            from ray._private.runtime_env.working_dir import (
                upload_working_dir_if_needed,
            )
            self._task_env = upload_working_dir_if_needed(env, include_gitignore=False, scratch_dir=self._stage)
        elif self.address:
            ray.init(address=self.address, runtime_env=env, log_to_driver=False)
            self._started = True
        else:
            # 'local': a new instance, never the latest `ray start` cluster of this machine
            ray.init(address='local', num_cpus=self.workers or os.cpu_count() or 1, runtime_env=env,
                     include_dashboard=False, log_to_driver=False)
            self._started = True
        return self

    def __exit__(self, *exc: Any) -> None:
        import ray
        if self._started:
            ray.shutdown()
        if self._excludes is not None:
            caller = self._excludes[0]
            if caller is None:
                os.environ.pop(EXCLUDES_ENV, None)
            else:
                os.environ[EXCLUDES_ENV] = caller
            self._excludes = None
        if self._stage:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None

    def concurrency(self) -> int:
        """Tasks in flight: --workers, else the cluster's CPUs / threads per task."""
        import ray
        if self.workers:
            return self.workers
        return max(1, int(ray.cluster_resources().get('CPU', 1)) // self.threads)

    def results(self, tasks: Sequence[list[dict[str, Any]]], duration: float | None,
                fn: Callable[..., Any] = run_task) -> Iterator[Any]:
        """fn(task, duration, threads) of each task (default: its rows) as it finishes, at most
        `concurrency()` tasks in flight."""
        import ray
        opts: dict[str, Any] = {'num_cpus': self.threads, 'max_retries': 3}  # retried if its worker dies
        if self._task_env is not None:
            opts['runtime_env'] = self._task_env
        remote = ray.remote(fn).options(**opts)
        todo = iter(tasks)
        pending: list[Any] = []
        limit = self.concurrency()
        while True:
            while len(pending) < limit:
                task = next(todo, None)
                if task is None:
                    break
                pending.append(remote.remote(task, duration, self.threads))
            if not pending:
                return
            ready, pending = ray.wait(pending, num_returns=1)
            yield ray.get(ready[0])
