"""Start the whole suite for one scenario and controller, run it to the scenario's end in
lockstep, shut every process down cleanly, exit with the simulator's code.

    bringup --scenario nominal --controller iagsta [--record BAG_DIR] [--compose] [--plant-profile pool]

One process per node, or with ``--compose`` every node in this process on one executor
(`run_composed`).
"""
from __future__ import annotations

import argparse
import ctypes
import importlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from auv_control.config.params import CONTROLLER_TYPES
from auv_control.config.paths import config_dir
from auv_control.errors import ConfigError
from auv_control.model.vehicle import load_vehicle
from auv_control.runtime.stop import STOP
from auv_sim.scenario import load_scenario

NODES = {  # executable -> (module, node name, node class)
    'simulator': ('auv_sim.nodes.simulator', 'simulator', 'SimulatorNode'),
    'trajectory': ('auv_control.nodes.trajectory', 'trajectory_generator', 'TrajectoryGenerator'),
    'disturbance': ('auv_sim.nodes.disturbance', 'disturbance_injector', 'DisturbanceInjector'),
    'controller': ('auv_control.nodes.controller', 'controller', 'ControllerNode'),
    'allocator': ('auv_control.nodes.allocator', 'thrust_allocator', 'AllocatorNode'),
    'recorder': ('auv_control.nodes.recorder', 'recorder', 'Recorder'),
    'viewer': ('auv_control.nodes.viewer', 'viewer', 'Viewer'),
}


#: Real time: the nodes of the control loop get ``--rt-priority`` as their ``thread_priority``
#: (SCHED_FIFO where permitted, auv_control.nodes.priority), so that other load on the machine
#: does not delay the loop.
LOOP_NODES = ('simulator', 'controller', 'allocator')


@dataclass
class Plan:
    """What to start: per executable its ROS arguments."""

    ros_args: dict[str, list[str]]
    scenario_path: Path


def _p(name: str, value) -> list[str]:
    if isinstance(value, (list, tuple)):
        value = '[' + ','.join(str(v) for v in value) + ']'
    elif isinstance(value, bool):
        value = 'true' if value else 'false'
    return ['-p', f'{name}:={value}']


def plan(args: argparse.Namespace) -> Plan:
    """ROS arguments for every node of the run (no processes started)."""
    sc = load_scenario(args.scenario)
    vehicle = args.vehicle or sc.vehicle
    n = load_vehicle(vehicle).thrusters.n  # a bad preset fails here, in one line, not in node logs
    if any(i >= n for i in sc.failed_thrusters):
        raise ConfigError(f'{sc.path}: failed_thrusters {list(sc.failed_thrusters)} outside 0..{n - 1} '
                          f'of vehicle {vehicle}')
    profile = getattr(args, 'plant_profile', '')
    if profile.endswith(('.yaml', '.yml')):
        profile = str(Path(profile).resolve())  # the nodes may run elsewhere
    sc.plant_profile(profile)  # a bad profile fails here, in one line
    if args.params_file:  # rclpy (imported with the node shells) only then: the node processes start sooner
        from auv_control.config.params_file import check_params_file
        for f in args.params_file:
            check_params_file(f)
    scenario_path = sc.path
    params_dir = config_dir() / 'params'
    common = _p('use_sim_time', True)
    ros: dict[str, list[str]] = {}
    for exe in ('simulator', 'trajectory', 'controller', 'allocator'):
        ros[exe] = []
        f = params_dir / f'{exe}.yaml'
        if f.is_file():
            ros[exe] += ['--params-file', str(f)]
    for f in args.params_file:
        for exe in ros:
            ros[exe] += ['--params-file', str(f)]
    has_disturbance = bool(sc.disturbance_cfg)
    waited = ['controller', 'thrust_allocator', 'trajectory_generator', *args.wait_for]
    if has_disturbance:
        ros['disturbance'] = _p('scenario', scenario_path) + common
        waited.append('disturbance_injector')
    if args.record:
        waited.append('recorder')
    viewer_port = getattr(args, 'viewer', None)
    if viewer_port is not None:  # awaited, so that the view starts at t = 0
        ros['viewer'] = _p('port', viewer_port) + _p('host', getattr(args, 'viewer_host', '127.0.0.1')) + common
        waited.append('viewer')
    ros['simulator'] += (_p('scenario', scenario_path) + _p('vehicle', vehicle) + _p('mode', args.mode)
                         + _p('wait_for', waited) + _p('lockstep_disturbance', has_disturbance))
    if profile:
        ros['simulator'] += _p('plant_profile', profile)
    run_length = _p('duration', float(sc.duration if args.duration is None else args.duration))
    for exe in ros:  # one run length for every node (0: forever), after the params files
        ros[exe] += run_length
    ros['trajectory'] += _p('scenario', scenario_path) + common
    ros['controller'] += (_p('vehicle', vehicle) + _p('controller_type', args.controller) + common)
    for k, v in sc.controller.items():
        ros['controller'] += _p(k, v)
    ros['allocator'] += _p('vehicle', vehicle) + common
    if args.mode == 'realtime' and args.rt_priority > 0:
        for exe in LOOP_NODES:
            ros[exe] += _p('thread_priority', args.rt_priority)
    if sc.failed_thrusters:
        ros['allocator'] += _p('failed_thrusters', list(sc.failed_thrusters))
    if args.namespace:
        for exe in ros:
            ros[exe] += ['-r', f'__ns:={args.namespace}']
    if args.record:  # last: the provenance holds every other node's final arguments
        prov = {'scenario': sc.name, 'scenario_file': str(scenario_path), 'scenario_yaml': scenario_path.read_text(),
                'vehicle': vehicle, 'controller_type': args.controller, 'ros_args': ros}
        # a YAML double-quoted string keeps the JSON a string parameter
        ros['recorder'] = _p('output', args.record) + common + ['-p', 'provenance:=' + json.dumps(json.dumps(prov))]
        if args.namespace:
            ros['recorder'] += ['-r', f'__ns:={args.namespace}']
    return Plan(ros, scenario_path)


def _stop(procs: dict[str, subprocess.Popen], names: list[str], timeout: float = 10.0) -> list[str]:
    """SIGINT to the running ones, SIGKILL to those still running after timeout; returns these."""
    for n in names:
        if n in procs and procs[n].poll() is None:
            procs[n].send_signal(signal.SIGINT)
    deadline = time.monotonic() + timeout
    killed = []
    for n in names:
        if n not in procs:
            continue
        try:
            procs[n].wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            procs[n].kill()
            procs[n].wait()
            killed.append(n)
    return killed


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


PR_SET_PDEATHSIG = 1  # prctl(2): the signal a process gets when its parent dies


def die_with_this_process():
    """A ``preexec_fn`` for a child that must not outlive this process (Linux, else None): the
    kernel sends it SIGTERM when this process dies, however it dies (SIGKILL included), so a
    node never runs on as an orphan on its domain, where the next run would meet it. A node
    takes SIGTERM as a clean stop (the recorder closes its bag)."""
    if not sys.platform.startswith('linux'):
        return None
    libc = ctypes.CDLL(None, use_errno=True)  # loaded here, not between fork and exec
    parent = os.getpid()

    def child() -> None:
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:  # died before the prctl: nobody is left to stop this one
            os._exit(1)

    return child


def run(args: argparse.Namespace) -> int:
    """Start the processes, wait for the simulator, stop the others (recorder last).

    SIGTERM is handled as SIGINT: the children are stopped, not orphaned; a bringup that is
    killed takes them with it (`die_with_this_process`)."""
    p = plan(args)
    order: list[str] = [e for e in ('recorder', 'viewer', 'trajectory', 'disturbance', 'controller', 'allocator',
                                    'simulator') if e in p.ros_args]
    if args.compose:
        return run_composed(p.ros_args, order)
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix='auv_bringup_'))
    log_dir.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    procs: dict[str, subprocess.Popen] = {}
    with_bringup = die_with_this_process()
    previous = {signal.SIGINT: signal.getsignal(signal.SIGINT),
                signal.SIGTERM: signal.signal(signal.SIGTERM, _interrupt)}
    try:
        for exe in order:  # the entry points: signals handled from the first instruction, no finalisation
            cmd = [sys.executable, '-m', 'auv_sim.entry', exe, '--ros-args', *p.ros_args[exe]]
            out = open(log_dir / f'{exe}.log', 'w')
            # signals blocked for the child until its entry point handles them (auv_control.runtime.stop)
            held = signal.pthread_sigmask(signal.SIG_BLOCK, (signal.SIGINT, signal.SIGTERM))
            try:
                procs[exe] = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                              preexec_fn=with_bringup)
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, held)
        code = procs['simulator'].wait(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        print(f'bringup: simulator did not finish within {args.timeout} s; stopping', file=sys.stderr)
        code = 3
    except KeyboardInterrupt:
        code = 130
    finally:
        for sig in previous:  # a second signal must not cut the stop short (it ends in SIGKILL anyway)
            signal.signal(sig, signal.SIG_IGN)
        slow = _stop(procs, [e for e in order if e not in ('recorder',)])
        _stop(procs, ['recorder'], timeout=20.0)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    if slow:  # the run itself is complete: the recorder (stopped after them) has all of it
        print(f'bringup: {", ".join(slow)} did not exit within 10 s of SIGINT and were killed; '
              f'logs in {log_dir}', file=sys.stderr)
    failed = {e: pr.returncode for e, pr in procs.items() if pr.returncode not in (0, None) and e not in slow}
    if code != 0 or failed:
        print(f'bringup: exit codes {failed or {"simulator": code}}; logs in {log_dir}', file=sys.stderr)
    return code if code != 0 else (1 if failed else 0)


def run_composed(ros_args: dict[str, list[str]], order: list[str]) -> int:
    """Create every node with cli_args and spin them until the simulator is done; SIGINT or
    SIGTERM end the run cleanly (exit 130), the recorder (first created) closes last. A signal
    while the nodes are built lets the build finish (`auv_control.nodes.common.run_node`); the
    process leaves without the interpreter's finalisation (`auv_control.runtime.stop`)."""
    STOP.install()
    from auv_control.runtime.entry import hide_unused_coverage
    hide_unused_coverage()
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from auv_control.nodes import priority
    from auv_control.nodes.common import close_nodes, make_executor, spin
    nodes: list = []
    executor = None
    code = 0
    try:
        with STOP.hold():
            rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
            for exe in order:
                module, _, cls = NODES[exe]
                node_cls = getattr(importlib.import_module(module), cls)
                nodes.append(node_cls(cli_args=['--ros-args', *ros_args[exe]]))
            sim = nodes[order.index('simulator')]
            priority.apply(*nodes)  # realtime: the chain's thread_priority for the whole process
            executor = make_executor()
        spin(executor, nodes, lambda: sim.done)
        code = 130 if STOP.requested else sim.exit_code
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except SystemExit:  # the signal's, at the end of the hold
        if not STOP.requested:
            raise
        code = 130
    except ConfigError as err:
        print(f'bringup --compose: {err}', file=sys.stderr)
        code = 2
    finally:
        STOP.spinning = STOP.requested = True
        close_nodes(list(reversed(nodes)))
        STOP.teardown()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown()
        STOP.closing()
    return STOP.finish(code)


def _priority(text: str) -> int:
    from auv_control.config.node_params import PRIORITY_RANGE  # the nodes' thread_priority bounds
    value, (lo, hi) = int(text), PRIORITY_RANGE
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f'{value} is outside {lo}-{hi}')
    return value


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description='Run the auv_control suite for one scenario.')
    ap.add_argument('--scenario', default='nominal', help='name in config/scenarios or a path')
    ap.add_argument('--controller', default='iagsta', choices=CONTROLLER_TYPES)
    ap.add_argument('--vehicle', default='', help='override the scenario\'s vehicle preset')
    ap.add_argument('--plant-profile', default='', help="override the scenario's plant profile: ideal, pool "
                    "(Leonard's, config/profiles) or a path (docs/realism.md)")
    ap.add_argument('--duration', type=float, default=None, help='override the scenario duration (s)')
    ap.add_argument('--mode', default='lockstep', choices=('lockstep', 'realtime'))
    ap.add_argument('--rt-priority', type=_priority, default=50, metavar='0-99',
                    help='realtime mode: SCHED_FIFO priority of the simulator, controller and allocator '
                         '(0: the normal scheduler; default 50)')
    ap.add_argument('--record', default='', help='record an MCAP bag into this (new) directory')
    ap.add_argument('--params-file', action='append', default=[], help='extra ROS params file(s)')
    ap.add_argument('--namespace', default='', help='e.g. /leonard')
    ap.add_argument('--wait-for', action='append', default=[], metavar='NODE',
                    help='also wait for this node (e.g. a monitor) before the first step; a monitor started '
                         'before the suite is seen at once with config/dds/early_observer.xml (docs/runtime.md)')
    ap.add_argument('--viewer', type=int, nargs='?', const=8765, default=None, metavar='PORT',
                    help='serve the run to Foxglove on ws://HOST:PORT (default port 8765; docs/visualisation.md)')
    ap.add_argument('--viewer-host', default='127.0.0.1', help='address the viewer binds (default: localhost)')
    ap.add_argument('--compose', action='store_true', help='run all nodes in this one process')
    ap.add_argument('--log-dir', default='', help='where node logs go (default: a temp dir)')
    ap.add_argument('--timeout', type=float, default=1800.0, help='wall-clock limit (s)')
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return run(args)
    except ConfigError as err:
        print(f'bringup: {err}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
