"""replay: publish a recorded bag back onto the graph, or re-run its data through a controller.

    replay BAG [--rate R] [--time-base log|header] [--topics T ...] [--exclude T ...]
           [--remap FROM:=TO ...] [--prefix NS]
    replay BAG --through-controller --out NEW_BAG [--controller TYPE] [-p NAME:=VALUE ...]
           [--params-file F ...]

Plain replay (no rosbag2 needed) publishes every selected message, undecoded (raw CDR
bytes, unchanged), at its original timing: message i goes out at wall time
``start + (t_i - t_0) / rate``; ``--rate 0`` publishes as fast as possible. ``--time-base``
picks t: ``log`` (default, as ``ros2 bag play``) the MCAP log time, when the recorder received
the message, in receive order; ``header`` the publish time, the header stamp (else the log
time), in stamp order (stable). A bag recorded with use_sim_time (the suite's) has sim time
in both; without it, log times are the system clock and the header base replays sim time.
The bag's ``/clock`` goes out with the rest, so nodes with ``use_sim_time`` follow the bag's
sim time. ``/rosout`` and ``/parameter_events`` are left out unless named in ``--topics``.
``reference`` and the provenance topic are published as latched (depth 1), the rest with the
suite's data QoS (reliable, transient-local, 1000 deep).

``--through-controller`` is an open-loop re-evaluation: the recorded sensors, reference
windows, ground truth and clock are fed, one control step at a time, into a controller (the
source run's parameters, then ``--params-file`` and ``-p`` overrides) and an allocator
running in this process in their own namespace (``--namespace``, default ``/replay``, with
``/clock`` remapped into it, so a live suite on the same domain is not disturbed); a
recorder in the same process writes what they would have commanded, with the recorded
ground truth, to ``--out``. ``analyze SOURCE NEW_BAG`` then compares the two wrenches and
gains on the same data (tracking errors are the recorded ones: the plant does not respond).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from auv_control.analysis.bag import BagMessage, provenance_of, read_messages
from auv_control.analysis.bag_format import PROVENANCE_TOPIC
from auv_control.config.params import CONTROLLER_TYPES
from auv_control.errors import BagError, ConfigError
from auv_control.nodes.bag_io import message_class
from auv_control.nodes.common import QOS_DATA, QOS_DATA_IN, QOS_LATCHED, exit_node, stamp_to_ns

PROG = 'replay'
SKIPPED_BY_DEFAULT = ('/rosout', '/parameter_events')
LATCHED_NAMES = ('reference', PROVENANCE_TOPIC.rsplit('/', 1)[-1])
#: What the controller sees, plus what the analysis needs from the source run.
CONTROLLER_INPUTS = ('sensors/pressure', 'sensors/imu', 'reference', 'odometry/ground_truth')


def _matches(topic: str, names: list[str]) -> bool:
    """``topic`` is one of ``names``: exact, or a relative name matched in any namespace."""
    return any(topic == n or (not n.startswith('/') and topic.endswith('/' + n)) for n in names)


def select(messages: list[BagMessage], topics: list[str], exclude: list[str]) -> list[BagMessage]:
    """The messages to replay: ``topics`` (all when empty, less /rosout and /parameter_events)
    minus ``exclude``."""
    keep = [m for m in messages if (_matches(m.topic, topics) if topics else m.topic not in SKIPPED_BY_DEFAULT)]
    return [m for m in keep if not _matches(m.topic, exclude)]


def parse_remaps(items: list[str]) -> dict[str, str]:
    """``FROM:=TO`` strings -> mapping (topic names in the bag -> published names)."""
    out = {}
    for item in items:
        src, sep, dst = item.partition(':=')
        if not sep or not src or not dst:
            raise ConfigError(f'--remap {item!r}: expected FROM:=TO')
        out[src] = dst
    return out


def output_name(topic: str, remaps: dict[str, str], prefix: str) -> str:
    """Published name of a recorded topic: a remap wins, else ``prefix`` + topic (not /clock)."""
    if topic in remaps:
        return remaps[topic]
    if prefix and topic != '/clock':
        return prefix.rstrip('/') + topic
    return topic


def _qos(topic: str):
    return QOS_LATCHED if topic.rsplit('/', 1)[-1] in LATCHED_NAMES else QOS_DATA  # as the suite offers


class Player(Node):
    """Raw publishers for the replayed topics (one per recorded topic)."""

    def __init__(self, messages: list[BagMessage], remaps: dict[str, str], prefix: str, **kwargs: Any) -> None:
        super().__init__('replay', **kwargs)
        self.pubs: dict[str, Any] = {}
        for topic, msgtype in sorted({(m.topic, m.msgtype) for m in messages}):
            if topic in self.pubs:
                continue
            try:
                cls = message_class(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.get_logger().warning(f'not replaying {topic}: cannot import {msgtype}')
                continue
            self.pubs[topic] = self.create_publisher(cls, output_name(topic, remaps, prefix), _qos(topic))
        self.sent = {t: 0 for t in self.pubs}

    def publish(self, m: BagMessage) -> None:
        pub = self.pubs.get(m.topic)
        if pub is not None:
            pub.publish(m.data)
            self.sent[m.topic] += 1

    def matched(self) -> bool:
        """Every publisher whose topic has subscribers in the graph has matched them all."""
        return all(p.get_subscription_count() >= self.count_subscribers(p.topic_name) for p in self.pubs.values())


def wait_for_graph(executor: SingleThreadedExecutor, node: Player, wait_for: list[str], timeout: float) -> None:
    """Wait until the named nodes exist and every replay publisher has matched its subscribers."""
    deadline = time.monotonic() + timeout
    while True:
        present = {n for n, _ in node.get_node_names_and_namespaces()}
        missing = [n for n in wait_for if n not in present]
        if not missing and node.matched():
            return
        if time.monotonic() > deadline:
            raise ConfigError(f'waited {timeout:.0f} s for {missing or "subscriptions to match"}')
        executor.spin_once(timeout_sec=0.05)


TIME_BASES = ('log', 'header')


def bag_time(m: BagMessage, base: str) -> int:
    """The time of ``m`` in the time base: 'log' (receive time) or 'header' (publish time)."""
    return m.log_time if base == 'log' else m.publish_time


def in_time_base(messages: list[BagMessage], base: str) -> list[BagMessage]:
    """``messages`` (receive order) in the order of ``base``: sorted by its time, stable."""
    if base not in TIME_BASES:
        raise ConfigError(f'time base {base!r}: expected one of {TIME_BASES}')
    return sorted(messages, key=lambda m: bag_time(m, base))


def play(executor: SingleThreadedExecutor, node: Player, messages: list[BagMessage], rate: float,
         base: str = 'log') -> float:
    """Publish ``messages`` (in ``base`` order) at their spacing in ``base`` divided by
    ``rate``; wall seconds taken."""
    start = time.monotonic()
    t0 = bag_time(messages[0], base) if messages else 0
    for m in messages:
        if rate > 0:
            due = start + (bag_time(m, base) - t0) * 1e-9 / rate
            while (left := due - time.monotonic()) > 0:
                executor.spin_once(timeout_sec=min(left, 0.005))
        node.publish(m)
    # let reliable writers hand their last samples over before the process ends
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    return time.monotonic() - start


# --------------------------------------------------------------------------- through a controller


@dataclass
class StepStats:
    steps: int = 0
    missed: int = 0
    wall: float = 0.0


def _source_args(prov: dict[str, Any], exe: str) -> tuple[list[str], list[str]]:
    """The source run's ROS arguments of one node (from the bag's provenance) as (params
    files, -p overrides), less the ones replay sets itself and files that no longer exist."""
    args = list((prov.get('ros_args') or {}).get(exe, []))
    files: list[str] = []
    params: list[str] = []
    own = ('__ns:=', 'use_sim_time:=', 'output:=', 'provenance:=')
    for a, nxt in zip(args, [*args[1:], ''], strict=True):
        if a == '--params-file' and Path(nxt).is_file():
            files += [a, nxt]
        elif a == '-p' and not nxt.startswith(own):
            params += [a, nxt]
    return files, params


def _controller_inputs(messages: list[BagMessage]) -> list[list[BagMessage]]:
    """Steps of the re-evaluation: for each stamp with both sensors, the messages to publish
    (clock first, then reference windows due, ground truth, sensors; one copy per topic and
    stamp; by publish time, the header stamp). Messages after the last sensor pair form a last step."""
    by_stamp: dict[int, dict[str, BagMessage]] = {}
    windows: list[BagMessage] = []
    for m in messages:
        if _matches(m.topic, ['reference']):
            windows.append(m)
        elif m.topic == '/clock' or _matches(m.topic, list(CONTROLLER_INPUTS)):
            by_stamp.setdefault(m.publish_time, {})[m.topic] = m  # the last copy of a stamp wins
    steps: list[list[BagMessage]] = []
    pending: list[BagMessage] = []
    w = 0
    for t_ns in sorted(by_stamp):
        while w < len(windows) and windows[w].publish_time <= t_ns:
            pending.append(windows[w])
            w += 1
        group = by_stamp[t_ns]
        pending += sorted(group.values(), key=lambda m: (m.topic != '/clock', 'sensors/' in m.topic))
        if any(_matches(t, ['sensors/imu']) for t in group) and any(_matches(t, ['sensors/pressure']) for t in group):
            steps.append(pending)
            pending = []
    pending += windows[w:]
    if pending and steps:
        steps[-1] += pending
    return steps


def through_controller(args: argparse.Namespace, messages: list[BagMessage], source_prov: dict[str, Any]) -> int:
    from auv_control.nodes.allocator import AllocatorNode
    from auv_control.nodes.bag_io import provenance_arg
    from auv_control.nodes.controller import ControllerNode
    from auv_control.nodes.recorder import Recorder

    ns = args.namespace.rstrip('/') or '/replay'
    out = Path(args.out)
    if out.exists():
        raise ConfigError(f'--out {out}: exists already; pass a new bag directory')
    vehicle = source_prov.get('vehicle') or 'leonard'
    ctype = args.controller or source_prov.get('controller_type') or 'iagsta'
    # rcl quirk: a params file given after any -p overrides every -p, so files come first
    remap = ['-r', f'__ns:={ns}', '-r', f'/clock:={ns}/clock']
    base = ['--ros-args', *remap, '-p', 'use_sim_time:=true']
    files, params = _source_args(source_prov, 'controller')
    files += [a for f in args.params_file for a in ('--params-file', f)]
    params += ['-p', f'vehicle:={vehicle}', '-p', f'controller_type:={ctype}']
    params += [a for item in args.param for a in ('-p', item)]
    ctrl_args = ['--ros-args', *remap, *files, '-p', 'use_sim_time:=true', *params]
    a_files, a_params = _source_args(source_prov, 'allocator')
    alloc_args = ['--ros-args', *remap, *a_files, '-p', 'use_sim_time:=true', *a_params, '-p', f'vehicle:={vehicle}']
    prov = {'scenario': source_prov.get('scenario', ''), 'vehicle': vehicle, 'controller_type': ctype,
            'replay_of': str(Path(args.bag).resolve()), 'source_provenance': source_prov,
            'ros_args': {'controller': ctrl_args[1:], 'allocator': alloc_args[1:]}}
    steps = _controller_inputs(messages)
    if not steps:
        raise BagError(f'{args.bag}: no sensors/pressure + sensors/imu pairs to feed a controller')

    rclpy.init(args=[])
    nodes: list[Node] = []
    stats = StepStats()
    try:
        recorder = Recorder(cli_args=base + ['-p', f'output:={out}', '-p', provenance_arg(prov),
                                             '-p', 'discover:=false'])
        nodes.append(recorder)
        controller = ControllerNode(cli_args=ctrl_args)
        allocator = AllocatorNode(cli_args=alloc_args)
        player = Player([m for s in steps for m in s], {'/clock': f'{ns}/clock'}, ns)
        nodes += [controller, allocator, player]
        answered: dict[str, set[int]] = {'wrench': set(), 'thrust': set()}
        from geometry_msgs.msg import WrenchStamped
        from sensor_msgs.msg import JointState
        def answer(kind: str) -> Callable[[Any], None]:
            return lambda m: answered[kind].add(stamp_to_ns(m.header.stamp))
        player.create_subscription(WrenchStamped, f'{ns}/controller/wrench', answer('wrench'), QOS_DATA_IN)
        player.create_subscription(JointState, f'{ns}/thrusters/command', answer('thrust'), QOS_DATA_IN)
        executor = SingleThreadedExecutor()
        for n in nodes:
            executor.add_node(n)
        wait_for_graph(executor, player, [], args.wait_timeout)
        start = time.monotonic()
        for i, step in enumerate(steps):
            t_ns = max(m.publish_time for m in step if _matches(m.topic, ['sensors/imu']))
            for m in step:
                player.publish(m)
            deadline = time.monotonic() + args.step_timeout
            while not (t_ns in answered['wrench'] and t_ns in answered['thrust']):
                if time.monotonic() > deadline:
                    stats.missed += 1
                    break
                executor.spin_once(timeout_sec=0.01)
            stats.steps += 1
            if args.progress and (i + 1) % 500 == 0:
                print(f'{PROG}: {i + 1}/{len(steps)} steps', file=sys.stderr)
        stats.wall = time.monotonic() - start
        end = time.monotonic() + 0.3
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        for n in reversed(nodes):  # the recorder (created first) closes last
            n.destroy_node()
        rclpy.try_shutdown()
    print(f'{PROG}: {stats.steps} control steps through {ctype} in {stats.wall:.1f} s wall '
          f'({stats.missed} without an answer within {args.step_timeout} s); wrote {out}', file=sys.stderr)
    return 0 if stats.missed == 0 else 1


# --------------------------------------------------------------------------- entry point


def _rate(text: str) -> float:
    v = float(text)
    if not math.isfinite(v) or v < 0:
        raise argparse.ArgumentTypeError(f'must be a finite factor >= 0 (0: as fast as possible), got {text!r}')
    return v


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    ap.add_argument('bag', metavar='BAG', help='bag directory (or .mcap) written by the recorder')
    ap.add_argument('--rate', type=_rate, default=1.0, help='time factor (2: twice as fast; 0: no waiting)')
    ap.add_argument('--time-base', choices=TIME_BASES, default='log',
                    help='log: receive time, receive order (as ros2 bag play); header: header stamps, stamp order')
    ap.add_argument('--topics', nargs='+', default=[], metavar='T',
                    help='replay only these (absolute, or relative names matched in any namespace)')
    ap.add_argument('--exclude', nargs='+', default=[], metavar='T', help='leave these out')
    ap.add_argument('--remap', action='append', default=[], metavar='FROM:=TO', help='publish FROM as TO')
    ap.add_argument('--prefix', default='', help='namespace prepended to every topic but /clock')
    ap.add_argument('--wait-for', action='append', default=[], metavar='NODE',
                    help='start once this node is in the graph and every subscriber has matched')
    ap.add_argument('--wait-timeout', type=float, default=30.0, help='wall seconds to wait for --wait-for')
    ap.add_argument('--through-controller', action='store_true',
                    help='feed the recorded sensors/reference into a controller; record its commands')
    ap.add_argument('--out', default='', help='(--through-controller) bag directory to write')
    ap.add_argument('--controller', default='', choices=('', *CONTROLLER_TYPES),
                    help="(--through-controller) controller type (default: the source run's)")
    ap.add_argument('-p', '--param', action='append', default=[], metavar='NAME:=VALUE',
                    help='(--through-controller) controller parameter override, e.g. psi.mu:=0.05')
    ap.add_argument('--params-file', action='append', default=[], help='(--through-controller) ROS params file')
    ap.add_argument('--namespace', default='/replay', help='(--through-controller) namespace of its nodes')
    ap.add_argument('--step-timeout', type=float, default=10.0,
                    help='(--through-controller) wall seconds to wait for each answer (longer than any '
                         'scheduling hiccup: an unanswered step changes the result)')
    ap.add_argument('--progress', action='store_true', help='print progress every 500 steps')
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point ``replay``; exit 0 on success, 1 when steps went unanswered, 2 on bad input."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if '--ros-args' in argv:  # launch may append ROS arguments: replay takes its own options only
        argv = argv[:argv.index('--ros-args')]
    args = parser().parse_args(argv)
    try:
        messages, warnings = read_messages(args.bag)
        for w in warnings:
            print(f'{PROG}: warning: {args.bag}: {w}', file=sys.stderr)
        if args.through_controller:
            if not args.out:
                raise ConfigError('--through-controller needs --out NEW_BAG')
            return through_controller(args, messages, provenance_of(args.bag, messages, []))
        chosen = in_time_base(select(messages, args.topics, args.exclude), args.time_base)
        if not chosen:
            raise ConfigError(f'no messages of {args.topics or "any topic"} in {args.bag}')
        return _play_main(args, chosen)
    except (BagError, ConfigError) as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2


def _play_main(args: argparse.Namespace, chosen: list[BagMessage]) -> int:
    rclpy.init(args=[])
    node = None
    try:
        node = Player(chosen, parse_remaps(args.remap), args.prefix)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        wait_for_graph(executor, node, args.wait_for, args.wait_timeout)
        wall = play(executor, node, chosen, args.rate, args.time_base)
        span = (bag_time(chosen[-1], args.time_base) - bag_time(chosen[0], args.time_base)) * 1e-9
        print(f'{PROG}: {sum(node.sent.values())} messages on {len(node.pubs)} topics, '
              f'{span:.2f} s of bag time ({args.time_base} time) in {wall:.2f} s wall', file=sys.stderr)
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 130
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    exit_node(main())
