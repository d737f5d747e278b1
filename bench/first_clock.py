"""A warm start as a timeline: from the launch command to the simulator's first `/clock`.

The command timed is the README's, as a user types it, with no observer of the bench's in the
graph (nothing the simulator waits for, nothing that changes discovery):

    python -m auv_sim.cli.bringup --scenario nominal --duration 1 [--compose]

Every process of it writes a trace (bench/startup_trace/sitecustomize.py, on PYTHONPATH only
here and in bench/startup.py), and the timeline is read from the traces: seconds after the
launch command of each process's spawn, interpreter ready, imports done (its first
rclpy.init), rclpy.init returned, its DDS participant, its kernels loaded from the numba cache
(`load_kernels` begins and ends), its executor, its first start-up report out; the
simulator's view of the handshake (every awaited node in its graph, the last report
received, the gate open) and the first `/clock`, the figure. CPU seconds per process before
its executor and numba's compiler-lock seconds (cache loads) per kernel group beside.

``--cases separate compose``: one process per node (bringup's default), or every node in the
bringup process. With ``--baseline CHECKOUT`` the runs of that checkout alternate with these
(ABBA), each from its own warm kernel cache (the baseline's filled by its
``python -m auv_sim.warmup --suite`` first, into its own tree), and the medians of both are
printed with their ratio. ``--importtime`` also prints, per node process, where its imports
go (``python -X importtime``: self seconds by top-level package, the five costliest).

Usage: .venv/bin/python bench/first_clock.py [--repeat 3] [--cases separate compose]
                                             [--baseline CHECKOUT] [--importtime] [--json out.json]
ROS processes run on a ROS domain claimed as the integration tests claim theirs
(/tmp/auv-test-ros-domains), localhost discovery only.
"""
from __future__ import annotations

import fcntl
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report

ROOT = Path(__file__).resolve().parents[1]
TRACE_DIR = Path(__file__).resolve().parent / 'startup_trace'
DOMAIN_LOCKS = Path(tempfile.gettempdir()) / 'auv-test-ros-domains'  # test/integration/harness.py's
TARGET = 3.0  # s from the launch command to the first /clock, warm (the project's target)
NODE_PHASES = ('process', 'interpreter', 'imports', 'rclpy_init', 'participant', 'kernels', 'kernels done',
               'node', 'report')
SIM_PHASES = ('graph', 'last report', 'gate', 'clock')
NODE_MODULES = ('auv_sim.nodes.simulator', 'auv_control.nodes.controller', 'auv_control.nodes.allocator',
                'auv_control.nodes.trajectory', 'auv_sim.nodes.disturbance')
_HELD: list = []


def claim_domain() -> int:
    """A ROS domain no test or bench of any checkout holds (held until this process ends)."""
    DOMAIN_LOCKS.mkdir(exist_ok=True)
    for d in range(101, 0, -1):  # from the top: the tests take theirs from the bottom
        f = open(DOMAIN_LOCKS / f'domain-{d}.lock', 'a+')  # noqa: SIM115 (held)
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        _HELD.append(f)
        return d
    raise RuntimeError('no free ROS domain')


def _env(root: Path, domain: int, trace: Path | None = None) -> dict[str, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONPATH=os.pathsep.join([*([str(TRACE_DIR)] if trace else []), str(root)]),
               PYTHONDONTWRITEBYTECODE='1')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)  # the suite's own profiles, as a user's shell has
    env.pop('NUMBA_CACHE_DIR', None)  # each checkout's own (in-tree) cache
    if trace:
        env['AUV_STARTUP_TRACE'] = str(trace)
    return env


def one_start(root: Path, case: str, domain: int) -> dict[str, dict[str, dict]]:
    """One bringup; process name -> mark -> {t: s after the launch command, cpu, numba}."""
    with tempfile.TemporaryDirectory(prefix='auv_first_clock_') as tmp:
        trace, logs = Path(tmp) / 'trace', Path(tmp) / 'logs'
        trace.mkdir()
        cmd = [sys.executable, '-m', 'auv_sim.cli.bringup', '--scenario', 'nominal', '--duration', '1',
               '--log-dir', str(logs), *(['--compose'] if case == 'compose' else [])]
        t0 = time.time()
        res = subprocess.run(cmd, cwd=root, env=_env(root, domain, trace), capture_output=True, text=True,
                             timeout=600, check=False)
        if res.returncode != 0:
            raise RuntimeError(f'bringup ({root}, {case}) exit {res.returncode}: {res.stderr[-600:]}')
        out: dict[str, dict[str, dict]] = {}
        for f in sorted(trace.glob('*.jsonl')):
            rows = [json.loads(ln) for ln in f.read_text().splitlines() if ln.strip()]
            if rows:
                out[rows[0]['process']] = {r['phase']: {'t': r['wall'] - t0, 'cpu': r['cpu'], 'numba': r['numba_s']}
                                           for r in rows}
        return out


def timeline(tr: dict[str, dict[str, dict]]) -> dict[str, dict[str, float]]:
    """Per process the marks of NODE_PHASES (and the simulator's SIM_PHASES), in s after the
    launch command; 'cpu' the CPU s at its executor; 'numba GROUP' the compiler-lock s."""
    out: dict[str, dict[str, float]] = {}
    sim_name = 'simulator' if 'simulator' in tr else 'bringup'  # composed: the bringup process
    for name, marks in tr.items():
        row: dict[str, float] = {}
        for ph in ('process', 'interpreter', 'imports', 'rclpy_init', 'participant', 'node'):
            if ph in marks:
                row[ph] = marks[ph]['t']
        kernels = [m for m in marks if m.startswith('kernels ')]
        starts = [marks[m]['t'] for m in kernels if not m.endswith(' done')]
        ends = [marks[m]['t'] for m in kernels if m.endswith(' done')]
        if starts:
            row['kernels'], row['kernels done'] = min(starts), max(ends or [np.nan])
        if 'pub /handshake/matched' in marks:
            row['report'] = marks['pub /handshake/matched']['t']
        if 'node' in marks:
            row['cpu'] = marks['node']['cpu']
        for m in marks.values():
            for g, sec in m['numba'].items():
                row[f'numba {g}'] = row.get(f'numba {g}', 0.0) + sec
        if name == sim_name:
            reports = [marks[m]['t'] for m in marks if m.startswith('report ') and not m.endswith(' loading')]
            for ph, key in (('graph', 'graph'), ('gate', 'gate'), ('clock', 'pub /clock')):
                if key in marks:
                    row[ph] = marks[key]['t']
            if reports:
                row['last report'] = max(reports)
        out[name] = row
    return out


def _median_rows(rows: list[dict[str, dict[str, float]]]) -> dict[str, dict[str, float]]:
    names = sorted({n for r in rows for n in r}, key=lambda n: (n != 'bringup', n != 'simulator', n))
    return {n: {k: float(np.median([r[n][k] for r in rows if n in r and k in r[n]]))
                for k in sorted({k for r in rows if n in r for k in r[n]})} for n in names}


def print_timeline(title: str, rows: list[dict[str, dict[str, float]]]) -> None:
    med = _median_rows(rows)
    print(f'  {title}: medians of {len(rows)} run(s), s after the launch command')
    for name, row in med.items():
        cells = [f'{ph} {row[ph]:.2f}' for ph in (*NODE_PHASES, *SIM_PHASES) if ph in row]
        if 'cpu' in row:
            cells.append(f'[{row["cpu"]:.2f} CPU s to executor]')
        print(f'    {name:<11} ' + ' | '.join(cells))
        numba = {k[6:]: v for k, v in row.items() if k.startswith('numba ') and v >= 0.01}
        if numba:
            print(f'    {"":<11} numba lock: ' + ', '.join(f'{g} {s:.2f}' for g, s in
                                                           sorted(numba.items(), key=lambda kv: -kv[1])))


def importtime(root: Path, domain: int) -> None:
    """Per node module: `python -X importtime` of its entry point's imports, self seconds by
    top-level package (the five costliest) and the total."""
    for module in NODE_MODULES:
        res = subprocess.run([sys.executable, '-X', 'importtime', '-c', f'import auv_control.runtime.stop, {module}'],
                             cwd=root, env=_env(root, domain), capture_output=True, text=True, check=False)
        per: dict[str, float] = {}
        total = 0.0
        for ln in res.stderr.splitlines():
            if not ln.startswith('import time:') or 'self [us]' in ln:
                continue
            self_us, _cum, name = (p.strip() for p in ln[len('import time:'):].split('|'))
            top = name.split('.')[0]
            per[top] = per.get(top, 0.0) + int(self_us) / 1e6
            total += int(self_us) / 1e6
        top5 = sorted(per.items(), key=lambda kv: -kv[1])[:5]
        print(f'  imports of {module}: {total:.2f} s: ' + ', '.join(f'{k} {v:.2f}' for k, v in top5))


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument('--repeat', type=int, default=3, help='starts per checkout and case')
    ap.add_argument('--cases', nargs='+', choices=('separate', 'compose'), default=['separate', 'compose'])
    ap.add_argument('--baseline', default='', help='checkout whose starts alternate with these (e.g. main)')
    ap.add_argument('--importtime', action='store_true', help='also print where each node process imports go')
    args = ap.parse_args()
    domain = claim_domain()
    roots = [('', ROOT)] + ([('baseline ', Path(args.baseline).resolve())] if args.baseline else [])
    print(f'code under test: {ROOT}' + (f', baseline {roots[1][1]}' if args.baseline else '') + f', domain {domain}')
    for _tag, root in roots:  # each checkout's kernels in its cache (not counted)
        subprocess.run([sys.executable, '-m', 'auv_sim.warmup', '--suite'], cwd=root, env=_env(root, domain),
                       capture_output=True, check=True)
    if args.importtime:
        for tag, root in roots:
            print(f'{tag or "this checkout"}:')
            importtime(root, domain)
    load0 = os.getloadavg()
    print(f'load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}', flush=True)
    runs: dict[tuple[str, str], list[dict]] = {}
    for i in range(args.repeat):
        for case in args.cases:
            for tag, root in (roots if i % 2 == 0 else roots[::-1]):  # ABBA
                tl = timeline(one_start(root, case, domain))
                runs.setdefault((tag, case), []).append(tl)
                sim = tl.get('simulator', tl.get('bringup', {}))
                print(f'  run {i + 1} {case:<8} {tag or "this":<9} first /clock {sim.get("clock", np.nan):.2f} s, '
                      f'load {os.getloadavg()[0]:.2f}', flush=True)
    load1 = os.getloadavg()
    figs = {}
    for (tag, case), rows in runs.items():
        print_timeline(f'{tag or "this checkout"}, {case}', rows)
        clocks = [r.get('simulator', r.get('bringup', {})).get('clock', np.nan) for r in rows]
        figs[f'{tag}first /clock, {case}'] = {'median_s': float(np.median(clocks)), 'max_s': float(np.max(clocks)),
                                             'min_s': float(np.min(clocks)), 'runs': len(clocks), 'target_s': TARGET}
    if args.baseline:
        for case in args.cases:
            figs[f'first /clock, {case}']['ratio_to_baseline'] = (figs[f'first /clock, {case}']['median_s']
                                                                   / figs[f'baseline first /clock, {case}']['median_s'])
    print(f'load average {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}')
    report(figs, args.json)


if __name__ == '__main__':
    main()
