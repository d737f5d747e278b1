"""Start-up figures: importing the launch file, the node modules' imports, warm
and cold start of the suite to the first control step, and the whole numba warm-up, in wall
seconds.

* launch file: a fresh interpreter loads launch/suite.launch.py and calls
  generate_launch_description() (launch and launch_ros stubbed: they are not on PyPI, and
  their own import time is not ours); the bare interpreter start is reported beside it.
* node imports: a fresh interpreter imports one node module (what a node process does
  before its main runs), wall and CPU seconds, median of --repeat; then the same plus one
  short headless closed loop (`closed_loop.simulate`, 0.05 s), which loads every node-path
  kernel from the cache (the kernel loads that a lazy import moves to the first call are
  counted there). With --baseline CHECKOUT the same figures of that checkout, measured
  alternately in the same run.
* warm start: `bringup` (every node a separate process, lockstep) with the kernel cache of
  this tree filled (`python -m auv_sim.warmup --suite` first), from the start of the
  bringup process to the first wrench that a control step produced (not a failsafe one),
  as seen by a probe node of this script that the simulator waits for; also the first plant
  step (the first sensors/imu sample stamped after t = 0: step 0 answered through the
  allocator and integrated), which on a cold start waits for every node's compile. Broken down per
  process and phase from a trace each process writes (bench/startup_trace: the bench puts it
  on PYTHONPATH; nothing else loads it): process start, interpreter ready, imports done
  (first rclpy.init), rclpy.init, node built (its executor made), first message out (the
  simulator's is a step's, after discovery and the start-up handshake), first control step;
  seconds after the bringup start, CPU seconds in each phase, and numba's compiler-lock
  seconds (cache loads on a warm start) by kernel group. With --baseline CHECKOUT the warm
  starts of both alternate in the same run, each from its cache filled by its own
  `warmup --suite` (not counted; the baseline's in a fresh NUMBA_CACHE_DIR, so nothing is
  written into that checkout), and the ratio is printed.
* cold start: the same with an empty numba cache (NUMBA_CACHE_DIR = a new directory), as
  after a fresh install; the nodes' "compiling ..." lines are shown. With --baseline the
  baseline's cold starts alternate with these.
* the machine's speed: beside every round of starts, a fresh interpreter starting one plain
  rclpy node (import, init, a node with a publisher, shutdown); each start figure is also
  given as a ratio to it (this machine is shared: compare ratios across runs, not seconds).
* warm-up: `python -m auv_sim.warmup --batch --suite --force`, each run into an empty cache,
  wall and CPU seconds, with the first run's per-group compile times; with --baseline that
  checkout's runs alternate with these and the ratio is printed.

Usage: .venv/bin/python bench/startup.py [--only launch imports warm cold warmup] [--repeat 3]
                                         [--domain 180] [--root CHECKOUT] [--baseline CHECKOUT]
                                         [--json out.json]
ROS processes run on --domain (default: $ROS_DOMAIN_ID or 0), localhost discovery only.
--root measures another checkout's code (e.g. main, for a baseline in the same run); the
cold figures use a fresh NUMBA_CACHE_DIR, so they never write into that checkout's cache.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report

from auv_control.nodes.common import DDS_PROFILE_ENV, dds_profile_path

ROOT = Path(__file__).resolve().parents[1]  # the code under test (--root)
RECORD = False  # --record: the starts include the recorder
PROBE = 'bench_startup_probe'
OBSERVER_PROFILE = dds_profile_path('early_observer')  # the probe's
TRACE_DIR = Path(__file__).resolve().parent / 'startup_trace'  # its sitecustomize.py
PHASES = ('process', 'interpreter', 'imports', 'rclpy_init', 'participant', 'node', 'first_publish', 'first_wrench')
TARGETS = {'launch': 1.0, 'warm': 3.0, 'cold': 20.0, 'warmup': 60.0}  # the project's targets (s), on an idle machine

LAUNCH_SNIPPET = r'''
import importlib.util, sys, time, types
from unittest import mock
for m in ('launch', 'launch.actions', 'launch.event_handlers', 'launch.events', 'launch.substitutions',
          'launch_ros', 'launch_ros.actions'):
    sys.modules[m] = mock.MagicMock()
spec = importlib.util.spec_from_file_location('suite_launch', sys.argv[1])
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
mod.generate_launch_description()
print('numba imported' if 'numba' in sys.modules else 'numba not imported')
'''


IMPORT_SNIPPET = r'''
import importlib, json, resource, sys, time
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
t0 = time.perf_counter()
importlib.import_module(sys.argv[1])
out = {'import_cpu_s': cpu(), 'import_s': time.perf_counter() - t0}
if sys.argv[2] == 'loop':
    from auv_sim.batch.loop import LoopConfig
    from auv_sim.batch.closed_loop import simulate
    from auv_control.config.params import params_from_flat
    from auv_sim.scenario import load_scenario
    from auv_control.model.vehicle import load_vehicle
    sc = load_scenario('nominal')
    simulate(load_vehicle(sc.vehicle), params_from_flat(sc.controller), sc.reference(), LoopConfig(duration=0.05),
             disturbance=sc.disturbance())
    out.update(loop_cpu_s=cpu(), loop_s=time.perf_counter() - t0)
print(json.dumps(out))
'''
# the machine's speed now, for ratios: a fresh interpreter starts one plain rclpy node
# (import, init, a node with a publisher, shutdown), measured beside every start run
RCLPY_NODE_SNIPPET = r'''
import rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('bench_startup_plain')
node.create_publisher(String, 'bench_startup_plain', 10).publish(String(data='x'))
node.destroy_node()
rclpy.shutdown()
'''
NODE_MODULES = ('auv_control.nodes.controller', 'auv_control.nodes.allocator', 'auv_sim.nodes.simulator',
                'auv_control.nodes.trajectory', 'auv_sim.nodes.disturbance')


def _env(domain: int, root: Path | None = None, **extra: str) -> dict[str, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=str(root or ROOT) + os.pathsep + os.environ.get('PYTHONPATH', ''),
               PYTHONDONTWRITEBYTECODE='1')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.update(extra)
    return env


def _wall(cmd: list[str], env: dict[str, str], cwd: Path | None = None) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.monotonic()
    res = subprocess.run(cmd, env=env, cwd=cwd or ROOT, capture_output=True, text=True, timeout=3600, check=False)
    return time.monotonic() - t0, res


def launch_import(repeat: int, domain: int) -> dict:
    """Fresh interpreter: load the launch file + generate_launch_description(), vs `pass`."""
    env = _env(domain)
    base = [_wall([sys.executable, '-c', 'pass'], env)[0] for _ in range(repeat)]
    runs = []
    for _ in range(repeat):
        wall, res = _wall([sys.executable, '-c', LAUNCH_SNIPPET, str(ROOT / 'launch' / 'suite.launch.py')], env)
        if res.returncode != 0:
            raise RuntimeError(f'launch file failed: {res.stderr.strip()[-400:]}')
        runs.append(wall)
    return {'median_s': float(np.median(runs)), 'interpreter_s': float(np.median(base)),
            'numba': res.stdout.strip(), 'target_s': TARGETS['launch']}


def node_imports(repeat: int, domain: int, baseline: Path | None) -> dict:
    """Per node module (and the closed loop after the controller's import): median wall and CPU
    seconds of a fresh interpreter, this checkout and the baseline alternately."""
    import json
    roots = [('', ROOT)] + ([('baseline ', baseline)] if baseline else [])
    runs: dict[str, list[dict]] = {}
    jobs = [(m, 'import') for m in NODE_MODULES] + [('auv_control.nodes.controller', 'loop')]
    with tempfile.TemporaryDirectory(prefix='auv_bench_imports_') as tmp:
        # each checkout's kernels in a cache of its own, filled by one uncounted closed loop
        caches = {root: str(Path(tmp) / str(i)) for i, (_tag, root) in enumerate(roots)}

        def one(root: Path, module: str, what: str) -> dict:
            t0 = time.monotonic()
            res = subprocess.run([sys.executable, '-c', IMPORT_SNIPPET, module, what],
                                 env=_env(domain, root, NUMBA_CACHE_DIR=caches[root], AUV_QUIET_COMPILE='1'),
                                 cwd=root, capture_output=True, text=True, timeout=1800, check=False)
            if res.returncode != 0:
                raise RuntimeError(f'{module} ({root}) failed: {res.stderr.strip()[-400:]}')
            fig = json.loads(res.stdout.strip().splitlines()[-1])
            fig['process_s'] = time.monotonic() - t0
            return fig

        for _tag, root in roots:
            one(root, jobs[-1][0], 'loop')
        for _ in range(repeat):
            for module, what in jobs:
                for tag, root in roots:
                    runs.setdefault(f'{tag}{what} {module.rsplit(".", 1)[-1]}', []).append(one(root, module, what))
    out = {}
    for key, figs in runs.items():
        what = key.split()[-2]
        out[key] = {k: float(np.median([f[k] for f in figs]))
                    for k in ('process_s', f'{what}_s', f'{what}_cpu_s')}
    return out


def first_control_step(domain: int, extra_env: dict[str, str], log_dir: Path,
                       timeout: float = 900.0) -> tuple[float, float]:
    """Seconds from starting `bringup` to the first non-failsafe wrench on controller/wrench,
    and to the first plant step (the first sensors/imu sample stamped after t = 0: step 0
    answered by the allocator's command and integrated)."""
    os.environ.update(_env(domain))  # this process's probe node, before rclpy.init
    # the probe exists before the suite: announced every 0.2 s, step 0 does not wait up to 3 s
    # for the simulator to discover it (docs/runtime.md, "Start-up"); the suite's nodes keep
    # Fast DDS's defaults
    os.environ[DDS_PROFILE_ENV] = str(OBSERVER_PROFILE)
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    rclpy.init()
    node = rclpy.create_node(PROBE)
    got: list[float] = []
    stepped: list[float] = []

    def on_wrench(msg) -> None:
        if msg.header.frame_id != 'failsafe' and not got:
            got.append(time.monotonic())

    def on_imu(msg) -> None:
        if (msg.header.stamp.sec or msg.header.stamp.nanosec) and not stepped:
            stepped.append(time.monotonic())

    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(WrenchStamped, 'controller/wrench', on_wrench, qos)
    node.create_subscription(Imu, 'sensors/imu', on_imu, qos)
    # 10 s: a probe whose participant the controller discovers late (Fast DDS announces every 3 s)
    # still sees a wrench; the figures are of the first ones it sees
    cmd = [sys.executable, '-m', 'auv_sim.cli.bringup', '--duration', '10', '--log-dir', str(log_dir),
           '--wait-for', PROBE, *(['--record', str(log_dir / 'bag')] if RECORD else [])]
    trace = log_dir / 'trace'
    trace.mkdir(parents=True, exist_ok=True)
    env = _env(domain, **extra_env, AUV_STARTUP_TRACE=str(trace))
    env.pop(DDS_PROFILE_ENV, None)
    env['PYTHONPATH'] = str(TRACE_DIR) + os.pathsep + env['PYTHONPATH']
    t0 = time.monotonic()
    wall0 = time.time()
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while not (got and stepped) and proc.poll() is None and time.monotonic() - t0 < timeout:
            rclpy.spin_once(node, timeout_sec=0.05)
        drain = time.monotonic() + 5.0  # a short run can end before its messages were taken
        while not (got and stepped) and time.monotonic() < drain:
            rclpy.spin_once(node, timeout_sec=0.05)
        _out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        node.destroy_node()
        rclpy.shutdown()
    if not (got and stepped):
        raise RuntimeError(f'no control step within {timeout} s (bringup exit {proc.returncode}): {err[-400:]}; '
                           f'logs in {log_dir}')
    (log_dir / 'bringup_start').write_text(repr(wall0))
    return got[0] - t0, stepped[0] - t0


def _compiling_lines(log_dir: Path) -> list[str]:
    lines = []
    for f in sorted(log_dir.glob('*.log')):
        lines += [f'{f.stem}: {ln.strip()}' for ln in f.read_text(errors='replace').splitlines() if 'compil' in ln]
    return lines


def start(kind: str, repeat: int, domain: int, cache_dir: str = '',
          roots: list[tuple[str, Path, str]] | None = None) -> dict:
    """Warm or cold start (median of `repeat` runs) to the first control step, with its
    per-process breakdown; a warm start with cache_dir uses that NUMBA_CACHE_DIR. ``roots``:
    (tag, checkout, its NUMBA_CACHE_DIR or '') measured alternately, run by run, in the
    order ABBA..."""
    roots = roots or [('', ROOT, cache_dir)]
    runs: dict[str, list[float]] = {tag: [] for tag, _r, _c in roots}
    steps: dict[str, list[float]] = {tag: [] for tag, _r, _c in roots}  # to the first plant step
    traces: dict[str, list[dict]] = {tag: [] for tag, _r, _c in roots}
    notes = []
    plain = []  # the plain rclpy node start, once per round
    for i in range(repeat):
        wall, res = _wall([sys.executable, '-c', RCLPY_NODE_SNIPPET], _env(domain))
        if res.returncode != 0:
            raise RuntimeError(f'plain rclpy node failed: {res.stderr.strip()[-400:]}')
        plain.append(wall)
        # ABBA: the first start after the plain node (and after the previous round) is slower
        # on this machine (seen: 0.91x one way round, 1.3x the other), so the order alternates
        for tag, root, cache in (roots if i % 2 == 0 else roots[::-1]):
            with tempfile.TemporaryDirectory(prefix=f'auv_bench_{kind}_') as tmp:
                extra = {'NUMBA_CACHE_DIR': str(Path(tmp) / 'numba_cache')} if kind == 'cold' else {}
                if kind == 'warm' and cache:
                    extra = {'NUMBA_CACHE_DIR': cache}
                log_dir = Path(tmp) / 'logs'
                wrench, step = _run_child(kind, domain, extra, log_dir, root)
                runs[tag].append(wrench)
                steps[tag].append(step)
                traces[tag].append(read_trace(log_dir))
                notes += [f'{tag}run {i + 1}, {ln}' for ln in _compiling_lines(log_dir)]
    for ln in notes:
        print(f'  {kind} start, {ln}')
    out = {}
    for tag, _root, _cache in roots:
        print(f'  {kind} start, {tag or "this checkout"}: per process, median of {repeat} run(s)')
        for line in breakdown(traces[tag]):
            print(f'    {line}')
        out[tag] = {'median_s': float(np.median(runs[tag])), 'max_s': float(np.max(runs[tag])),
                    'runs': len(runs[tag]), 'target_s': TARGETS[kind],
                    'first_plant_step_s': float(np.median(steps[tag])),
                    # the same moment from the controller's own trace (without the probe's delivery)
                    'controller_trace_first_wrench_s': float(np.median(
                        [tr['controller']['first_wrench']['t'] for tr in traces[tag]
                         if 'first_wrench' in tr.get('controller', {})] or [np.nan])),
                    'plain_rclpy_node_s': float(np.median(plain)),
                    'ratio_to_plain_rclpy_node': float(np.median(runs[tag]) / np.median(plain))}
    if len(roots) == 2:
        this, base = roots[0][0], roots[1][0]
        out[this][f'ratio_to_{base.strip()}'] = out[this]['median_s'] / out[base]['median_s']
    return out


def read_trace(log_dir: Path) -> dict[str, dict[str, dict]]:
    """process name -> phase -> {t: s after the bringup start, cpu: CPU s at the mark,
    numba: {group: compiler-lock s in the phase}} of one start (bench/startup_trace)."""
    import json
    t0 = float((log_dir / 'bringup_start').read_text())
    out: dict[str, dict[str, dict]] = {}
    for f in sorted((log_dir / 'trace').glob('*.jsonl')):
        rows = [json.loads(ln) for ln in f.read_text().splitlines() if ln.strip()]
        if not rows:
            continue
        name = rows[0]['process']
        out[name] = {r['phase']: {'t': r['wall'] - t0, 'cpu': r['cpu'], 'numba': r['numba_s']} for r in rows}
    return out


def breakdown(traces: list[dict[str, dict[str, dict]]]) -> list[str]:
    """One line per process: each phase's end (s after the bringup start) and [CPU s in it],
    medians over the runs; then the numba compiler-lock seconds by kernel group."""
    lines = []
    names = sorted({n for tr in traces for n in tr}, key=lambda n: (n != 'bringup', n))
    for name in names:
        per = [tr[name] for tr in traces if name in tr]
        cells, numba = [], {}
        for ph in PHASES + ('exit',):
            have = [p for p in per if ph in p]
            if not have:
                continue
            t = float(np.median([p[ph]['t'] for p in have]))
            prev = [max((q['cpu'] for k, q in p.items() if k in PHASES and k != ph and q['t'] <= p[ph]['t']),
                        default=0.0)
                    for p in have]
            cpu = float(np.median([p[ph]['cpu'] - c for p, c in zip(have, prev, strict=True)]))
            cells.append(f'{ph} {t:.2f} [{cpu:.2f}]')
            for p in have:
                for g, sec in p[ph]['numba'].items():
                    numba.setdefault(f'{g} ({ph})', []).append(sec)
        lines.append(f'{name:<11} ' + ' | '.join(cells))
        loads = {k: sum(v) / len(per) for k, v in numba.items() if sum(v) / len(per) >= 0.005}
        if loads:
            lines.append(f'{"":<11} numba: ' + ', '.join(f'{k} {v:.2f} s' for k, v in
                                                        sorted(loads.items(), key=lambda kv: -kv[1])))
    return lines


def _run_child(kind: str, domain: int, extra: dict[str, str], log_dir: Path,
               root: Path | None = None) -> tuple[float, float]:
    """One start in a child process (rclpy can be initialised once per process cleanly)."""
    import json
    cmd = [sys.executable, __file__, '--root', str(root or ROOT), *(['--record'] if RECORD else []), '--child',
           json.dumps({'domain': domain, 'env': extra, 'log_dir': str(log_dir)})]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1800, check=False)
    if res.returncode != 0:
        raise RuntimeError(f'{kind} start failed: {res.stderr.strip()[-600:]}')
    import json
    wrench, step = json.loads(res.stdout.strip().splitlines()[-1])
    return float(wrench), float(step)


def _fill_cache(root: Path, cache: str, domain: int) -> None:
    """`python -m auv_sim.warmup --suite` of checkout ``root``, into NUMBA_CACHE_DIR=cache
    (or its own cache when cache is '')."""
    extra = {'NUMBA_CACHE_DIR': cache} if cache else {}
    res = subprocess.run([sys.executable, '-m', 'auv_sim.warmup', '--suite'], cwd=root,
                         env=_env(domain, root, **extra), capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise RuntimeError(f'warmup of {root} failed: {res.stderr.strip()[-600:]}')


def warmup(domain: int, repeat: int, base: Path | None) -> dict[str, dict]:
    """The whole warm-up (``--batch --suite --force``), each run into an empty cache: wall and
    CPU seconds (its processes'), medians of `repeat`; with a baseline checkout, its runs
    alternate with these and the ratio of the medians is given. The first run's per-group
    compile lines are printed."""
    import resource
    roots = [('', ROOT)] + ([('baseline ', base)] if base is not None else [])
    runs: dict[str, list[tuple[float, float]]] = {tag: [] for tag, _ in roots}
    for i in range(repeat):
        for tag, root in roots:
            with tempfile.TemporaryDirectory(prefix='auv_bench_warmup_') as tmp:
                cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                wall, res = _wall([sys.executable, '-m', 'auv_sim.warmup', '--batch', '--suite', '--force'],
                                  _env(domain, root, NUMBA_CACHE_DIR=tmp), cwd=root)
                cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            if res.returncode != 0:
                raise RuntimeError(f'warmup of {root} failed: {res.stderr.strip()[-600:]}')
            cpu = cpu1.ru_utime - cpu0.ru_utime + cpu1.ru_stime - cpu0.ru_stime
            runs[tag].append((wall, cpu))
            print(f'  {tag or "this "}run {i + 1}: {wall:.1f} s wall, {cpu:.1f} CPU s', flush=True)
            if i == 0 and not tag:
                for ln in res.stderr.strip().splitlines():
                    print(f'    {ln}')
    figs = {}
    for tag, _root in roots:
        wall, cpu = (float(np.median([r[k] for r in runs[tag]])) for k in (0, 1))
        figs[f'{tag}warmup --batch --suite, empty cache'] = {'wall_s': wall, 'cpu_s': cpu,
                                                             'target_s': TARGETS['warmup']}
    if base is not None:
        this, other = figs['warmup --batch --suite, empty cache'], figs['baseline warmup --batch --suite, empty cache']
        this['ratio_to_baseline'] = this['wall_s'] / other['wall_s']
    return figs


def main() -> None:
    global ROOT, RECORD
    ap = parser(__doc__)
    ap.add_argument('--only', nargs='+', choices=('launch', 'imports', 'warm', 'cold', 'warmup'),
                    default=['launch', 'imports', 'warm', 'cold', 'warmup'])
    ap.add_argument('--baseline', default='', help='checkout measured alternately for the node imports, the '
                    'warm and cold starts and the warm-up (e.g. main)')
    ap.add_argument('--repeat', type=int, default=3, help='runs per start figure (median)')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    ap.add_argument('--root', default=str(ROOT), help='checkout whose code is measured (default: this one)')
    ap.add_argument('--cache-dir', default='', help='warm start from this NUMBA_CACHE_DIR (filled by one '
                    'uncounted start) instead of the checkout cache that the warm-up fills')
    ap.add_argument('--baseline-cache', default='', help="the baseline's warm NUMBA_CACHE_DIR (default: a new "
                    'one; a warm-up stamp in it skips the fill when it already holds that checkout\'s kernels)')
    ap.add_argument('--record', action='store_true', help='warm and cold starts with the recorder (bringup --record)')
    ap.add_argument('--child', default='', help=argparse_hidden())
    args = ap.parse_args()
    ROOT = Path(args.root).resolve()
    RECORD = args.record
    if args.child:
        import json
        c = json.loads(args.child)
        print(json.dumps(first_control_step(c['domain'], c['env'], Path(c['log_dir']))))
        return
    print(f'code under test: {ROOT}')
    print(f'load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}', flush=True)
    figs = {}
    if 'launch' in args.only:
        figs['import launch file + generate_launch_description'] = launch_import(args.repeat, args.domain)
    base = Path(args.baseline).resolve() if args.baseline else None
    if 'imports' in args.only:
        for key, fig in node_imports(args.repeat, args.domain, base).items():
            figs[f'node {key}'] = fig
    if 'warm' in args.only:
        if base is not None:  # each from its cache, filled by its warm-up: this checkout's own,
            # the baseline's a fresh NUMBA_CACHE_DIR (never written into the baseline checkout)
            tmp = args.baseline_cache or tempfile.mkdtemp(prefix='auv_bench_warm_cache_')
            print(f'baseline warm cache: {tmp}', flush=True)
            roots = [('', ROOT, ''), ('baseline ', base, tmp)]
            for _tag, root, cache in roots:
                _fill_cache(root, cache, args.domain)
            for tag, fig in start('warm', args.repeat, args.domain, roots=roots).items():
                figs[f'{tag}warm start to first control step'] = fig
        else:
            if args.cache_dir:  # fill it with what the nodes load: one start, not counted
                start('warm', 1, args.domain, args.cache_dir)
            else:
                _fill_cache(ROOT, '', args.domain)
            figs['warm start to first control step'] = start('warm', args.repeat, args.domain, args.cache_dir)['']
    if 'cold' in args.only:  # each checkout from an empty cache, alternately with --baseline
        roots = [('', ROOT, '')] + ([('baseline ', base, '')] if base is not None else [])
        for tag, fig in start('cold', max(1, args.repeat // 2), args.domain, roots=roots).items():
            figs[f'{tag}cold start (empty cache) to first control step'] = fig
    if 'warmup' in args.only:
        figs.update(warmup(args.domain, args.repeat, base))
    print(f'load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f}')
    report(figs, args.json)


def argparse_hidden() -> str:
    import argparse
    return argparse.SUPPRESS


if __name__ == '__main__':
    main()
