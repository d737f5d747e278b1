"""When a lockstep simulator may take step 0: the start-up handshake (docs/runtime.md).

The data topics are volatile, so a subscriber that matched after step 0 would miss the start
of the run. Step 0 waits until every subscriber the graph shows on the simulator's outputs has
matched, the graph has not changed for START_SETTLE wall s (the other nodes have matched each
other too), and every node reporting on MATCHED_TOPIC (auv_control/nodes/match_report.py) has
matched both ways what the graph shows: a recorder every publisher of the topics it records,
the controller, allocator and disturbance node every subscriber of their outputs (so that
their answers to step 0 reach the bag). After MATCH_TIMEOUT wall s the run starts anyway,
with a warning; that time counts from the moment no reporting node says it is still loading
its kernels (a compile holds step 0 as long as it takes).
"""
from __future__ import annotations

import json
import time
from typing import Sequence

from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from std_msgs.msg import String

from auv_control.analysis.bag_format import MATCHED_TOPIC
from auv_control.nodes.common import QOS_LATCHED

MATCH_TIMEOUT = 30.0  # wall s the start waits for subscribers seen in the graph to match
# wall s the graph must stay unchanged before step 0: the other nodes match each other in that
# time (on localhost, tens of ms). A pair that has not matched yet only costs a re-send of the
# step (the handshake answers it again): the run is the same.
START_SETTLE = 0.3
SAY_LOADING = 2.0  # wall s a node may load its kernels before the wait is logged (a compile)
SIDES = ('matched', 'subscribers')  # the two sides of a report
# latched, but deep: each reporter keeps its last report, and a depth-1 reader would keep only
# the last of several reports that arrive together (one reporter's would be lost)
QOS_REPORTS = QoSProfile(depth=100, reliability=QOS_LATCHED.reliability, durability=QOS_LATCHED.durability)


class StartGate:
    """The start condition of one node whose outputs are `pubs` (see the module docstring)."""

    def __init__(self, node: Node, pubs: Sequence[Publisher]) -> None:
        self.node, self.pubs = node, tuple(pubs)
        self.match_since: float | None = None
        self.graph_seen: tuple = ()
        self.graph_since = 0.0
        # node -> side ('matched': publishers, 'subscribers': subscriptions) -> topic -> count
        self.reports: dict[str, dict[str, dict[str, int]]] = {}
        self.loading: dict[str, float] = {}  # node whose last report says it is still being built -> since
        self.said_loading: set[str] = set()
        self.sub_reports = node.create_subscription(String, MATCHED_TOPIC, self._on_report, QOS_REPORTS)

    def ready(self, wait_for: Sequence[str] = ()) -> bool:
        """True once every node of ``wait_for`` is in the graph, the outputs have matched, the
        graph has settled and the recorders have caught up (every report), or MATCH_TIMEOUT
        wall s after the first call that found every node of ``wait_for``."""
        self.observe()  # while the names are awaited too: the settle runs meanwhile
        node = self.node
        names = {n for n, _ in node.get_node_names_and_namespaces()}
        if not all(n in names for n in wait_for):
            return False
        now = time.monotonic()
        if self.match_since is None or self.loading:
            self.match_since = now
        for name in sorted(n for n, since in self.loading.items() if now - since >= SAY_LOADING):
            if name not in self.said_loading:  # a compile, not a load from the cache
                self.said_loading.add(name)
                node.get_logger().info(f'step 0 waits for {name}: it is still loading its numba kernels')
        matched = all(p.get_subscription_count() >= node.count_subscribers(p.topic_name) for p in self.pubs)
        if matched and now - self.graph_since >= START_SETTLE and self._reports_matched():
            return True
        if now - self.match_since > MATCH_TIMEOUT:
            node.get_logger().warn(f'starting although the graph did not settle within {MATCH_TIMEOUT} s')
            return True
        return False

    def observe(self) -> None:
        """Look at the graph (topics, publisher and subscriber counts): START_SETTLE counts from
        its last change seen. Called by `ready` (every tick of the simulator's start-up, while
        it still awaits names too) and by the simulator once its own endpoints exist, before its
        kernels load, so that the settle runs while it loads and waits. The counts only grow at
        start-up: a graph seen the same twice did not change in between."""
        node = self.node
        graph = tuple(sorted((t, node.count_publishers(t), node.count_subscribers(t))
                             for t, _ in node.get_topic_names_and_types()))
        if graph != self.graph_seen:
            self.graph_seen, self.graph_since = graph, time.monotonic()

    def _on_report(self, msg: String) -> None:
        try:
            report = json.loads(msg.data)
            if report.get('loading'):
                self.loading.setdefault(str(report['node']), time.monotonic())
                return
            self.loading.pop(str(report['node']), None)
            self.reports[str(report['node'])] = {side: {str(t): int(n) for t, n in report.get(side, {}).items()}
                                                 for side in SIDES}
        except (ValueError, KeyError, TypeError, AttributeError):
            self.node.get_logger().warn(f'ignoring a malformed {self.sub_reports.topic_name} message')

    def _reports_matched(self) -> bool:
        """Every reporting node in the graph has reported, and has matched as many publishers
        (`matched`) and subscriptions (`subscribers`) on each topic as the graph shows."""
        node = self.node
        if self.loading or node.count_publishers(self.sub_reports.topic_name) > len(self.reports):
            return False
        graph = {'matched': node.count_publishers, 'subscribers': node.count_subscribers}
        return all(n >= graph[side](t) for rep in self.reports.values() for side, counts in rep.items()
                   for t, n in counts.items())
