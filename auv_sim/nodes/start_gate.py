"""When a lockstep simulator may take step 0: the start-up handshake (docs/runtime.md).

The data topics are volatile, so a subscriber that matched after step 0 would miss the start
of the run. Step 0 waits until every subscriber the graph shows on the simulator's outputs has
matched, the graph has not changed for START_SETTLE wall s (the other nodes have matched each
other too), and every recorder has reported on MATCHED_TOPIC that it matched every publisher
of the topics it records; after MATCH_TIMEOUT wall s the run starts anyway, with a warning.
"""
from __future__ import annotations

import json
import time
from typing import Sequence

from rclpy.node import Node
from rclpy.publisher import Publisher
from std_msgs.msg import String

from auv_control.bag_format import MATCHED_TOPIC
from auv_control.nodes.common import QOS_LATCHED

MATCH_TIMEOUT = 30.0  # wall s the start waits for subscribers seen in the graph to match
# wall s the graph must stay unchanged before step 0: the other nodes match each other in that
# time (on localhost, tens of ms). A pair that has not matched yet only costs a re-send of the
# step (the handshake answers it again): the run is the same.
START_SETTLE = 0.3


class StartGate:
    """The start condition of one node whose outputs are `pubs` (see the module docstring)."""

    def __init__(self, node: Node, pubs: Sequence[Publisher]) -> None:
        self.node, self.pubs = node, tuple(pubs)
        self.match_since: float | None = None
        self.graph_seen: tuple = ()
        self.graph_since = 0.0
        self.recorder_reports: dict[str, dict[str, int]] = {}  # node -> topic -> matched publishers
        self.sub_recorders = node.create_subscription(String, MATCHED_TOPIC, self._on_report, QOS_LATCHED)

    def ready(self) -> bool:
        """True once the outputs have matched, the graph has settled and the recorders have
        caught up, or MATCH_TIMEOUT wall s after the first call."""
        node, now = self.node, time.monotonic()
        if self.match_since is None:
            self.match_since = now
        graph = tuple(sorted((t, node.count_publishers(t), node.count_subscribers(t))
                             for t, _ in node.get_topic_names_and_types()))
        if graph != self.graph_seen:
            self.graph_seen, self.graph_since = graph, now
        matched = all(p.get_subscription_count() >= node.count_subscribers(p.topic_name) for p in self.pubs)
        if matched and now - self.graph_since >= START_SETTLE and self._recorders_matched():
            return True
        if now - self.match_since > MATCH_TIMEOUT:
            node.get_logger().warn(f'starting although the graph did not settle within {MATCH_TIMEOUT} s')
            return True
        return False

    def _on_report(self, msg: String) -> None:
        try:
            report = json.loads(msg.data)
            self.recorder_reports[str(report['node'])] = {str(t): int(n) for t, n in report['matched'].items()}
        except (ValueError, KeyError, TypeError, AttributeError):
            self.node.get_logger().warn(f'ignoring a malformed {self.sub_recorders.topic_name} message')

    def _recorders_matched(self) -> bool:
        """Every recorder in the graph has reported, and has matched every publisher the graph
        shows on each data topic it records."""
        if self.node.count_publishers(self.sub_recorders.topic_name) > len(self.recorder_reports):
            return False
        return all(n >= self.node.count_publishers(t) for rep in self.recorder_reports.values()
                   for t, n in rep.items())
