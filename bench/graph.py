"""Graph benchmarks: the full node suite.

Figures (each run `--repeat` times, median reported with every run's value):
* lockstep real-time factor at 100 Hz, every node a separate process (from the simulator's
  "finished: ... real-time factor X, watchdog fired N times" line), with the suite's
  executor (rclpy's EventsExecutor) and, as the baseline in the same run, with
  SingleThreadedExecutor (AUV_EXECUTOR=single);
* CPU ms per step of each node (separate processes): the difference of each process's CPU
  time (os.wait4) between a run of `--duration` and one of a fifth of it, over the difference
  in steps, so start-up does not count; the same for its voluntary context switches (each a
  wait: an executor wake-up or a middleware thread's), the wake-ups per step;
* the same with `--compose` (all nodes in one process; the line is on its stdout/stderr);
* the viewer's cost: the separate-process lockstep run with the Foxglove viewer
  (`auv_control/nodes/viewer.py`, bringup's `--viewer`, no client connected) as one more
  process, as a ratio to the separate-process runs without it of the same invocation
  (interleaved: the ratio of the medians, and the median of each viewer run over the run
  just before it), and the viewer process's CPU s per simulated s (start-up included);
* the middleware's ceiling, as the baseline of the lockstep figures: a bare ring of 3
  processes (as many as the lockstep loop has hops: simulator -> controller -> allocator ->
  simulator) that pass one sensor_msgs/Imu round and round with the suite's QoS and executor
  and do nothing else; its round trips per second over 100 Hz is the real-time factor no
  3-process lockstep graph can exceed here (each real step sends 9 messages, not 3);
* sensor-to-thrust latency p50/p99 in real-time mode: a listener node here records the wall
  receive time of each sensors/imu sample and of the thrusters/command with the same header
  stamp (both carry the sensor time); latency = command receive - sample receive. With the
  chain on SCHED_FIFO (bringup's `--rt-priority`, `--rt-priority` here, default 50; the
  listener's threads at the same priority, so that the probe is not the slowest link) and, as
  the baseline in the same run, on the normal scheduler (`--rt-priority 0`), interleaved.

* the composed ring (`ring_compose`), the baseline of the composed figure: the same bare ring
  of 3 nodes, but composed in one process on one executor, as `bringup --compose` runs the
  suite; the ratios separate/ring and composed/composed ring, run by run and of the medians.
* the same two rings passing the Imu's CDR bytes (`ring_bytes`, `ring_compose_bytes`):
  published as bytes and taken by raw subscriptions, as the suite's loop passes its messages
  (auv_control.nodes.cdr), so the middleware alone without rclpy's message objects; the
  ratios over these too.

Runs on its own ROS domain (100-119) with localhost discovery. `--cases` runs a subset (the
viewer ratio needs `separate` too; default: all); `--burners N` runs N CPU busy loops beside
the whole measurement (a loaded machine).
Usage: .venv/bin/python bench/graph.py [--duration 20] [--repeat 3] [--domain 107] [--json out.json]
       [--cases ring ring_compose ring_bytes ring_compose_bytes separate single compose viewer latency cpu]
       [--burners 2]
"""
from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import parser, report, ros_env  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
FINISHED = re.compile(r'finished: (\d+) steps.*real-time factor ([0-9.]+)\), watchdog fired (\d+) times')
LISTENER = 'bench_latency'
RING_WARM = 50  # round trips before the ring's clock starts
CASES = ('ring', 'ring_compose', 'ring_bytes', 'ring_compose_bytes', 'separate', 'single', 'compose', 'viewer',
         'latency', 'cpu')


def free_port() -> int:
    """A free TCP port on localhost (for the viewer's WebSocket server)."""
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def bringup_cmd(duration: str, *extra: str, log_dir: Path, compose: bool) -> list[str]:
    return [sys.executable, '-m', 'auv_sim.cli.bringup', '--scenario', 'nominal', '--duration', duration,
            '--log-dir', str(log_dir), *extra, *(['--compose'] if compose else [])]


def _bringup(args: list[str], domain: int, compose: bool = False) -> dict:
    """Run the bringup; the simulator's 'finished' figures (its log, or stdout when composed).

    A run whose simulator finished counts even if bringup then had to kill a slow node
    (reported as `unclean_exits`); a run without the 'finished' line raises."""
    with tempfile.TemporaryDirectory(prefix='bench_graph_') as tmp:
        log_dir = Path(tmp)
        t0 = time.perf_counter()
        res = subprocess.run(bringup_cmd(*args, log_dir=log_dir, compose=compose), env=ros_env(domain), cwd=ROOT,
                             capture_output=True, text=True, timeout=600)
        wall = time.perf_counter() - t0
        text = res.stdout + res.stderr
        if (log_dir / 'simulator.log').exists():
            text += (log_dir / 'simulator.log').read_text()
    m = FINISHED.search(text)
    if m is None:
        raise RuntimeError(f'bringup failed (exit {res.returncode}):\n{text[-3000:]}')
    return {'rtf': float(m.group(2)), 'steps': int(m.group(1)), 'watchdog_fired': int(m.group(3)),
            'process_wall_s': wall, 'unclean_exit': int(res.returncode != 0)}


def separate_run(duration: float, domain: int, executor: str = 'events', viewer: bool = False) -> dict:
    """One lockstep run with every node a process started here (bringup's plan, as launch
    starts them; with ``viewer`` the Foxglove viewer too, which the simulator awaits); the
    simulator's figures and each process's CPU seconds."""
    from auv_sim.cli.bringup import parser as bringup_parser
    from auv_sim.cli.bringup import plan
    argv = ['--scenario', 'nominal', '--duration', str(duration), *(['--viewer', str(free_port())] if viewer else [])]
    ros_args = plan(bringup_parser().parse_args(argv)).ros_args
    env = ros_env(domain)
    if executor == 'single':
        env['AUV_EXECUTOR'] = 'single'
    with tempfile.TemporaryDirectory(prefix='bench_graph_') as tmp:
        procs = {}
        for exe in ('viewer', 'trajectory', 'disturbance', 'controller', 'allocator', 'simulator'):
            if exe in ros_args:
                out = open(Path(tmp) / f'{exe}.log', 'w')
                procs[exe] = subprocess.Popen([sys.executable, '-m', 'auv_sim.entry', exe, '--ros-args',
                                               *ros_args[exe]], env=env, cwd=ROOT, stdout=out,
                                              stderr=subprocess.STDOUT)
                out.close()
        cpu, waits = {}, {}
        try:
            _, status, ru = os.wait4(procs['simulator'].pid, 0)
            procs['simulator'].returncode = os.waitstatus_to_exitcode(status)
            cpu['simulator'], waits['simulator'] = ru.ru_utime + ru.ru_stime, ru.ru_nvcsw
            for exe, p in procs.items():
                if exe != 'simulator':
                    p.send_signal(signal.SIGINT)
                    _, status, ru = os.wait4(p.pid, 0)
                    p.returncode = os.waitstatus_to_exitcode(status)
                    cpu[exe], waits[exe] = ru.ru_utime + ru.ru_stime, ru.ru_nvcsw
        finally:
            for p in procs.values():
                if p.returncode is None:
                    p.kill()
                    p.wait()
        text = (Path(tmp) / 'simulator.log').read_text()
    m = FINISHED.search(text)
    if m is None:
        raise RuntimeError(f'simulator failed:\n{text[-3000:]}')
    return {'rtf': float(m.group(2)), 'steps': int(m.group(1)), 'watchdog_fired': int(m.group(3)), 'cpu_s': cpu,
            'waits': waits}


def _first(raw: int):
    """The message a ring passes round: an Imu, or its CDR bytes (``raw``: published as
    bytes, taken by raw subscriptions, as the suite's loop passes its messages)."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu
    return bytes(serialize_message(Imu())) if raw else Imu()


def ring_node(index: int, n: int, rounds: int, raw: int) -> None:
    """One process of the bare ring (`--ring-node`); node 0 prints `ring: <round trips/s>`."""
    import rclpy
    from sensor_msgs.msg import Imu

    from auv_control.nodes.common import QOS_DATA, make_executor

    rclpy.init()
    node = rclpy.create_node(f'bench_ring{index}')
    pub = node.create_publisher(Imu, f'bench_ring{(index + 1) % n}', QOS_DATA)
    state, lap = _laps(rounds)

    def relay(msg) -> None:
        if index == 0 and lap():
            return
        pub.publish(msg)

    sub = node.create_subscription(Imu, f'bench_ring{index}', relay, QOS_DATA, raw=bool(raw))
    ex = make_executor()
    ex.add_node(node)
    if index == 0:  # the first message once both neighbours are matched (volatile: else it is lost)
        wait = time.monotonic() + 60.0
        while (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0) and time.monotonic() < wait:
            ex.spin_once(timeout_sec=0.05)
        time.sleep(0.5)  # the rest of the ring's discovery
        pub.publish(_first(raw))
    deadline = time.monotonic() + 120.0
    while not state['done'] and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.2)
    node.destroy_node()
    rclpy.try_shutdown()


def _laps(rounds: int):
    """A ring's lap counter at its first node: (state, lap); ``lap()`` counts one round trip,
    starts the clock after RING_WARM, prints `ring: <round trips/s>` after ``rounds`` more and
    then returns True (state['done'])."""
    state = {'k': 0, 't0': 0.0, 'done': False}

    def lap() -> bool:
        state['k'] += 1
        if state['k'] == RING_WARM:
            state['t0'] = time.perf_counter()
        elif state['k'] == RING_WARM + rounds:
            print(f'ring: {rounds / (time.perf_counter() - state["t0"]):.1f}', flush=True)
            state['done'] = True
        return bool(state['done'])
    return state, lap


def ring_composed(n: int, rounds: int, raw: int) -> None:
    """The bare ring composed (`--ring-composed`): its n nodes in this one process on one
    executor, as `bringup --compose` runs the suite; prints `ring: <round trips/s>`."""
    import rclpy
    from sensor_msgs.msg import Imu

    from auv_control.nodes.common import QOS_DATA, make_executor

    rclpy.init()
    nodes = [rclpy.create_node(f'bench_cring{i}') for i in range(n)]
    pubs = [node.create_publisher(Imu, f'bench_cring{(i + 1) % n}', QOS_DATA) for i, node in enumerate(nodes)]
    state, lap = _laps(rounds)

    def relay(i: int, msg) -> None:
        if i == 0 and lap():
            return
        pubs[i].publish(msg)

    for i, node in enumerate(nodes):
        node.create_subscription(Imu, f'bench_cring{i}', lambda m, i=i: relay(i, m), QOS_DATA, raw=bool(raw))
    ex = make_executor()
    for node in nodes:
        ex.add_node(node)
    deadline = time.monotonic() + 120.0
    while any(p.get_subscription_count() == 0 for p in pubs) and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)  # discovery within the process
    pubs[0].publish(_first(raw))
    while not state['done'] and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.2)
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown()


def ring_composed_ceiling(domain: int, n: int = 3, rounds: int = 5000, raw: bool = False) -> float:
    """Round trips per second of the bare n-node ring composed in one process."""
    res = subprocess.run([sys.executable, str(Path(__file__).resolve()), '--ring-composed', str(n), str(rounds),
                          str(int(raw))],
                         env=ros_env(domain), capture_output=True, text=True, timeout=150)
    m = re.search(r'ring: ([0-9.]+)', res.stdout)
    if m is None:
        raise RuntimeError(f'the composed ring did not finish:\n{res.stdout[-2000:]}{res.stderr[-2000:]}')
    return float(m.group(1))


def ring_ceiling(domain: int, n: int = 3, rounds: int = 2000, raw: bool = False) -> float:
    """Round trips per second of the bare n-process ring (see the module docstring)."""
    cmd = [sys.executable, str(Path(__file__).resolve()), '--ring-node']
    env = ros_env(domain)
    others = [subprocess.Popen([*cmd, str(i), str(n), str(rounds), str(int(raw))], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL) for i in range(1, n)]
    try:
        res = subprocess.run([*cmd, '0', str(n), str(rounds), str(int(raw))], env=env, capture_output=True, text=True,
                             timeout=150)
    finally:
        for p in others:
            p.kill()
            p.wait()
    m = re.search(r'ring: ([0-9.]+)', res.stdout)
    if m is None:
        raise RuntimeError(f'the ring did not finish:\n{res.stdout[-2000:]}{res.stderr[-2000:]}')
    return float(m.group(1))


def cpu_per_sim_second(duration: float, domain: int) -> dict[str, dict[str, float]]:
    """Per node: CPU ms per step and voluntary context switches (the process waited: the
    executor's wake-ups, the middleware's threads) per step, start-up removed (see the module
    docstring)."""
    short, long = separate_run(duration / 5, domain), separate_run(duration, domain)
    steps = long['steps'] - short['steps']
    return {'cpu_ms_per_step': {exe: 1e3 * (long['cpu_s'][exe] - short['cpu_s'][exe]) / steps for exe in long['cpu_s']},
            'waits_per_step': {exe: (long['waits'][exe] - short['waits'][exe]) / steps for exe in long['waits']}}


def lockstep_rtf(duration: float, domain: int, compose: bool) -> dict:
    """One lockstep run; the simulator's own figures."""
    return _bringup([str(duration)], domain, compose)


def realtime_latency(duration: float, domain: int, priority: int) -> dict:
    """One real-time run with a listener node in this process, the chain and the listener on
    SCHED_FIFO at `priority` (0: the normal scheduler); latencies in ms."""
    os.environ.update(ros_env(domain))
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import Imu, JointState

    from auv_control.nodes.common import QOS_DATA_IN, make_executor, stamp_to_ns

    rclpy.init()
    node = Node(LISTENER)
    sample_t: dict[int, float] = {}
    cmd_t: dict[int, float] = {}
    node.create_subscription(Imu, 'sensors/imu', lambda m: sample_t.setdefault(stamp_to_ns(m.header.stamp),
                                                                              time.perf_counter()), QOS_DATA_IN)
    node.create_subscription(JointState, 'thrusters/command',
                             lambda m: cmd_t.setdefault(stamp_to_ns(m.header.stamp), time.perf_counter()), QOS_DATA_IN)
    ex = make_executor()
    ex.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    th = threading.Thread(target=spin, daemon=True)
    th.start()
    listener = 'normal'
    if priority > 0:  # the listener's threads, not this one: bringup and its other nodes keep the normal scheduler
        from auv_control.nodes.priority import process_threads, set_fifo
        why = set_fifo(priority, [t for t in process_threads() if t != threading.get_native_id()])
        listener = why or 'SCHED_FIFO'
    try:
        run = _bringup([str(duration), '--mode', 'realtime', '--wait-for', LISTENER, '--rt-priority', str(priority)],
                       domain)
        time.sleep(0.3)
    finally:
        stop.set()
        th.join()
        node.destroy_node()
        rclpy.try_shutdown()
    lat = np.array([cmd_t[s] - sample_t[s] for s in cmd_t if s in sample_t]) * 1e3
    if lat.size == 0:
        raise RuntimeError('no sensor sample/command pair with the same stamp was received')
    return {'p50_ms': float(np.percentile(lat, 50)), 'p99_ms': float(np.percentile(lat, 99)),
            'max_ms': float(lat.max()), 'pairs': int(lat.size), 'samples': len(sample_t),
            'achieved_rtf': run['rtf'], 'unclean_exit': run['unclean_exit'], 'listener': listener}


def main() -> None:
    if len(sys.argv) == 6 and sys.argv[1] == '--ring-node':
        ring_node(*(int(a) for a in sys.argv[2:]))
        return
    if len(sys.argv) == 5 and sys.argv[1] == '--ring-composed':
        ring_composed(*(int(a) for a in sys.argv[2:]))
        return
    ap = parser(__doc__)
    ap.add_argument('--duration', type=float, default=20.0, help='simulated seconds per run')
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--domain', type=int, default=100 + os.getpid() % 20, help='ROS_DOMAIN_ID (100-119)')
    ap.add_argument('--rt-priority', type=int, default=50, help='latency: SCHED_FIFO priority of the chain (1-99)')
    ap.add_argument('--cases', nargs='+', choices=CASES, default=list(CASES), help='what to measure (default: all)')
    ap.add_argument('--burners', type=int, default=0, help='CPU burners (python busy loops) running beside it all')
    args = ap.parse_args()
    burners = [subprocess.Popen([sys.executable, '-c', 'while 1: pass']) for _ in range(args.burners)]
    try:
        measure(args)
    finally:
        for b in burners:
            b.kill()
            b.wait()


def measure(args) -> None:
    cases = set(args.cases) | ({'separate'} if 'viewer' in args.cases else set())
    runs: dict[str, list[dict]] = {k: [] for k in ('separate', 'single', 'compose', 'viewer', 'latency',
                                                   'latency_normal')}
    cpu: list[dict[str, dict[str, float]]] = []
    ring: list[float] = []
    ring_c: list[float] = []
    ring_b: list[float] = []
    ring_cb: list[float] = []
    for _ in range(args.repeat):  # interleaved, so machine load hits the figures alike
        if 'ring' in cases:
            ring.append(ring_ceiling(args.domain))
        if 'ring_compose' in cases:
            ring_c.append(ring_composed_ceiling(args.domain))
        if 'ring_bytes' in cases:
            ring_b.append(ring_ceiling(args.domain, raw=True))
        if 'ring_compose_bytes' in cases:
            ring_cb.append(ring_composed_ceiling(args.domain, raw=True))
        if 'separate' in cases:
            runs['separate'].append(separate_run(args.duration, args.domain))
        if 'viewer' in cases:
            runs['viewer'].append(separate_run(args.duration, args.domain, viewer=True))
        if 'single' in cases:
            runs['single'].append(separate_run(args.duration, args.domain, executor='single'))
        if 'compose' in cases:
            runs['compose'].append(lockstep_rtf(args.duration, args.domain, compose=True))
        if 'latency' in cases:
            runs['latency'].append(realtime_latency(args.duration, args.domain, args.rt_priority))
            runs['latency_normal'].append(realtime_latency(args.duration, args.domain, 0))
        if 'cpu' in cases:
            cpu.append(cpu_per_sim_second(args.duration, args.domain))
    figs: dict[str, dict] = {}
    if ring:
        figs['baseline: bare 3-process ring, one Imu per hop (the ceiling)'] = {
            'median_round_trips_per_s': float(np.median(ring)), 'runs': [round(r, 1) for r in ring],
            'rtf_ceiling_at_100_Hz': float(np.median(ring)) / 100.0}
    for base, name in ((ring_c, 'baseline: bare 3-node ring composed in one process (its ceiling)'),
                       (ring_b, 'baseline: bare 3-process ring passing the Imu\'s CDR bytes'),
                       (ring_cb, 'baseline: bare 3-node ring composed, passing the Imu\'s CDR bytes')):
        if base:
            figs[name] = {'median_round_trips_per_s': float(np.median(base)), 'runs': [round(r, 1) for r in base],
                          'rtf_ceiling_at_100_Hz': float(np.median(base)) / 100.0}
    for key, base, name in (('separate', ring, 'ratio: separate-process RTF over the 3-process ring'),
                            ('compose', ring_c, 'ratio: composed RTF over the composed ring'),
                            ('separate', ring_b, 'ratio: separate-process RTF over the 3-process bytes ring'),
                            ('compose', ring_cb, 'ratio: composed RTF over the composed bytes ring')):
        if runs[key] and base:  # run i over ring i (the same window), and the ratio of the medians
            pairs = [r['rtf'] / (b / 100.0) for r, b in zip(runs[key], base, strict=True)]
            of_medians = float(np.median([r['rtf'] for r in runs[key]])) / (float(np.median(base)) / 100.0)
            figs[name] = {'of_medians': of_medians,
                          'pairs': [round(x, 3) for x in pairs], 'median_pair': float(np.median(pairs))}
    for key, name in (('separate', 'lockstep RTF 100 Hz, nodes as separate processes'),
                      ('single', 'baseline: the same with SingleThreadedExecutor'),
                      ('viewer', 'lockstep RTF 100 Hz, separate processes + viewer (no client)'),
                      ('compose', 'lockstep RTF 100 Hz, composed in one process')):
        if not runs[key]:
            continue
        rtf = [r['rtf'] for r in runs[key]]
        figs[name] = {'median_rtf': float(np.median(rtf)), 'runs': rtf,
                      'watchdog_fired': sum(r['watchdog_fired'] for r in runs[key]),
                      'unclean_exits': sum(r.get('unclean_exit', 0) for r in runs[key]), 'sim_s': args.duration}
        if key == 'viewer':
            without = float(np.median([r['rtf'] for r in runs['separate']]))
            figs[name]['vs_without_viewer'] = float(np.median(rtf)) / without
            # each viewer run against the run without it just before (the same load, roughly)
            pairs = [v / w['rtf'] for v, w in zip(rtf, runs['separate'], strict=True)]
            figs[name]['pair_ratios'] = [round(r, 3) for r in pairs]
            figs[name]['median_pair_ratio'] = float(np.median(pairs))
            figs[name]['viewer_cpu_s_per_sim_s'] = float(np.median([r['cpu_s']['viewer'] for r in runs[key]])
                                                         / args.duration)
    for what in ('cpu_ms_per_step', 'waits_per_step') if cpu else ():
        figs[f'{what}, separate processes (median)'] = {
            exe: float(np.median([c[what][exe] for c in cpu])) for exe in cpu[0][what]}
    for key, name in (('latency', f'sensor-to-thrust latency, realtime mode, SCHED_FIFO {args.rt_priority}'),
                      ('latency_normal', 'baseline: the same on the normal scheduler')):
        lat = runs[key]
        if lat:
            figs[name] = {
                'median_p50_ms': float(np.median([r['p50_ms'] for r in lat])),
                'median_p99_ms': float(np.median([r['p99_ms'] for r in lat])),
                'p50_runs': [round(r['p50_ms'], 3) for r in lat], 'p99_runs': [round(r['p99_ms'], 3) for r in lat],
                'pairs': sum(r['pairs'] for r in lat), 'samples': sum(r['samples'] for r in lat),
                'achieved_rtf_runs': [r['achieved_rtf'] for r in lat],
                'unclean_exits': sum(r['unclean_exit'] for r in lat), 'listener': lat[0]['listener']}
    report(figs, args.json)


if __name__ == '__main__':
    main()
