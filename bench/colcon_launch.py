"""The colcon path as a user takes it: `colcon build` in a scratch workspace, then
`ros2 launch auv_control suite.launch.py scenario:=nominal` (the real ros2cli), timed.

Per checkout (this one, and with --baseline DIR another one's sources, built in a workspace
of their own): the wall seconds of `colcon build`, then --launches launches in a row (the
first after the build, the next ones warm). Per launch: the seconds from the launch command
to the first /clock (step 0) and to /clock >= 1 s (stepping), as seen by a probe process of
this script (early-observer DDS profile, started before the launch), then SIGINT to the
launch's process group (a Ctrl-C) and the seconds to its exit; the count of the log's
ERROR lines, failsafe lines, tracebacks and numba "compiling" lines. The checkouts' launches
alternate (A, B, A, B, ...), each on its own ROS domain, localhost discovery only.

ros2cli, launch and launch_ros are not on PyPI: --ros2 DIR is a directory that holds them
(a `pip install --target DIR` of the jazzy branches of ros2/launch (launch, launch_xml,
launch_yaml), ros2/launch_ros (launch_ros, ros2launch) and ros2/ros2cli (ros2cli, ros2pkg,
ros2run), with osrf-pycommon and psutil; launch_ros imports the interface package
composition_interfaces for composable nodes, which this launch file does not use, so DIR needs
an importable one); it is put on PYTHONPATH, and DIR/bin/ros2 runs.

--with-cache copies each checkout's own numba cache (`*/__pycache__/*.nbi`, `*.nbc`) into its
workspace beside the sources, as in a clone where `./dev` has compiled: the build then carries
it into the install (setup.py) instead of compiling. Without it, the sources only: a fresh
clone's build.

Usage: .venv/bin/python bench/colcon_launch.py --ros2 DIR [--baseline SRC] [--launches 2] [--with-cache]
                                               [--work DIR] [--domain 150] [--json out.json]
"""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, parser, report

from auv_control.runtime.kernel_cache import copy_kernel_cache

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)
PROBE = r'''
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
rclpy.init()
node = rclpy.create_node('launch_probe')
seen = []
def on_clock(msg):
    t = msg.clock.sec + msg.clock.nanosec * 1e-9
    if not seen:
        seen.append(t)
        print(f'first {time.monotonic():.6f}', flush=True)
    if t >= 1.0:
        print(f'stepping {time.monotonic():.6f}', flush=True)
        raise SystemExit
node.create_subscription(Clock, '/clock', on_clock, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
print('ready', flush=True)
try:
    rclpy.spin(node)
except SystemExit:
    pass
'''
WORDS = {'errors': '[ERROR]', 'failsafe': 'failsafe', 'tracebacks': 'Traceback', 'compiling': 'compiling numba'}


def copy_sources(src: Path, dst: Path, with_cache: bool = False) -> None:
    """The package sources of ``src`` (git's tracked and untracked non-ignored files when it is
    a checkout, else the whole tree) into ``dst``; with_cache: its numba cache files too."""
    if with_cache:
        copy_kernel_cache(src, dst)
    try:
        listed = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard', '-z'], cwd=src,
                                capture_output=True, check=True).stdout.decode().split('\0')
    except (OSError, subprocess.CalledProcessError):
        shutil.copytree(src, dst, ignore=shutil.ignore_patterns('.git', '.venv', '__pycache__', 'build',
                                                                'install', 'log'))
        return
    for rel in filter(None, listed):
        if (src / rel).is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src / rel, dst / rel)


def base_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if not k.startswith('COLCON_')
           and k not in ('PYTHONPATH', 'NUMBA_CACHE_DIR', 'FASTRTPS_DEFAULT_PROFILES_FILE')}
    env.update(AMENT_PREFIX_PATH=str(VENV), PATH=f'{VENV / "bin"}{os.pathsep}{env.get("PATH", "")}')
    return env


def build(src: Path, ws: Path, with_cache: bool = False) -> tuple[float, Path]:
    """colcon build of ``src`` in workspace ``ws`` (made anew); (wall s, install prefix)."""
    shutil.rmtree(ws, ignore_errors=True)
    copy_sources(src, ws / 'src' / 'auv_control', with_cache)
    env = dict(base_env(), COLCON_HOME=str(ws / 'colcon_home'))
    t0 = time.monotonic()
    res = subprocess.run([sys.executable, '-m', 'colcon', 'build', '--base-paths', 'src'], cwd=ws, env=env,
                         capture_output=True, text=True)
    took = time.monotonic() - t0
    if res.returncode != 0:
        raise SystemExit(f'colcon build of {src} failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}')
    return took, ws / 'install' / 'auv_control'


def launch_env(prefix: Path, ros2: Path, domain: int) -> dict[str, str]:
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = base_env()
    env.update(AMENT_PREFIX_PATH=f'{prefix}{os.pathsep}{VENV}', PYTHONPATH=f'{site}{os.pathsep}{ros2}',
               PATH=f'{ros2 / "bin"}{os.pathsep}{env["PATH"]}', ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    return env


def launch(prefix: Path, ros2: Path, domain: int, log: Path, limit: float) -> dict:
    """One timed launch (see the module docstring)."""
    env = launch_env(prefix, ros2, domain)
    probe = subprocess.Popen([sys.executable, '-c', PROBE], stdout=subprocess.PIPE, text=True,
                             env=dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(ROOT / 'config/dds/early_observer.xml')))
    assert probe.stdout is not None
    if probe.stdout.readline().strip() != 'ready':
        raise SystemExit('the /clock probe did not start')
    with log.open('w') as out:
        t0 = time.monotonic()
        proc = subprocess.Popen([sys.executable, str(ros2 / 'bin' / 'ros2'), 'launch', 'auv_control',
                                 'suite.launch.py', 'scenario:=nominal'], env=env, stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True, cwd=log.parent)
        marks: dict[str, float] = {}
        deadline = t0 + limit
        import selectors
        sel = selectors.DefaultSelector()
        sel.register(probe.stdout, selectors.EVENT_READ)
        while 'stepping' not in marks and time.monotonic() < deadline and probe.poll() is None:
            if sel.select(timeout=0.5):
                line = probe.stdout.readline().split()
                if len(line) == 2:
                    marks[line[0]] = float(line[1]) - t0
        probe.kill()
        probe.wait()
        t_sig = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        stop = time.monotonic() - t_sig
    text = log.read_text(errors='replace')
    counts = {k: sum(w in line for line in text.splitlines()) for k, w in WORDS.items()}
    return {'first_clock_s': marks.get('first', float('nan')), 'stepping_s': marks.get('stepping', float('nan')),
            'sigint_to_exit_s': stop, **counts}


def main() -> int:
    ap = parser(__doc__.split('\n\n')[0])
    ap.add_argument('--ros2', required=True, type=Path, help='directory holding ros2cli, launch and launch_ros')
    ap.add_argument('--baseline', type=Path, help='sources of another checkout, built and launched alternately')
    ap.add_argument('--launches', type=int, default=2, help='launches per checkout after its build (first cold)')
    ap.add_argument('--work', type=Path, default=Path('/tmp/auv_colcon_launch'), help='scratch directory')
    ap.add_argument('--domain', type=int, default=150)
    ap.add_argument('--limit', type=float, default=300.0, help='wall s a launch may take to step')
    ap.add_argument('--with-cache', action='store_true', help="each checkout's numba cache beside its sources")
    a = ap.parse_args()
    if not (a.ros2 / 'bin' / 'ros2').is_file():
        ap.error(f'--ros2 {a.ros2}: no bin/ros2 there (see the module docstring)')
    cases = {'this': ROOT, **({'baseline': a.baseline.resolve()} if a.baseline else {})}
    print(f'machine: {machine()}; load {os.getloadavg()[0]:.2f}', flush=True)
    prefixes, figures = {}, {}
    for name, src in cases.items():
        took, prefixes[name] = build(src, a.work / name / 'ws', a.with_cache)
        figures[f'{name}: colcon build'] = {'wall_s': took, 'load': os.getloadavg()[0]}
        print(f'{name}: colcon build {took:.1f} s (load {os.getloadavg()[0]:.2f})', flush=True)
    for i in range(a.launches):
        for k, name in enumerate(cases):
            load = os.getloadavg()[0]
            fig = launch(prefixes[name], a.ros2.resolve(), a.domain + k, a.work / name / f'launch{i}.log', a.limit)
            figures[f'{name}: launch {i} ({"first after the build" if i == 0 else "warm"})'] = {**fig, 'load': load}
            report({f'{name}: launch {i}': {**fig, 'load': load}}, '')
    print('--- summary ---')
    report(figures, a.json)
    return 0


if __name__ == '__main__':
    sys.exit(main())
