"""A node's report for the lockstep simulator's start-up handshake (docs/interfaces.md, QoS).

Discovery is not symmetric: a recorder may have matched the controller's wrench publisher
while that publisher has not matched the recorder yet, and a volatile answer to step 0 is
then lost to the bag. So every node whose volatile outputs the simulator waits on reports
both sides on MATCHED_TOPIC (latched JSON, republished on change): `matched`, publishers its
subscriptions have matched (the recorder); `subscribers`, subscriptions its publishers have
matched (the controller, the allocator, the disturbance node). The simulator takes step 0
once every count reaches the graph's (auv_sim/nodes/start_gate.py).

A report is first published when the node is created, with ``"loading": true`` and no counts:
the node is still being built (its numba kernels load, or compile, at the end of its
constructor: kernel_load). The simulator waits for such a node however long it takes
(a compile takes minutes on a loaded machine), and the counts follow once it spins.
"""
from __future__ import annotations

import json
from typing import Callable, Iterable

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.publisher import Publisher
from std_msgs.msg import String

from auv_control.analysis.bag_format import MATCHED_TOPIC
from auv_control.nodes.common import QOS_LATCHED

__all__ = ['MATCHED_PERIOD', 'MatchReport', 'subscribers_matched']

MATCHED_PERIOD = 0.05  # s of wall time between checks of the matched counts

Counts = dict[str, dict[str, int]]


def subscribers_matched(pubs: Iterable[Publisher]) -> Callable[[], Counts]:
    """The `subscribers` side of a report: matched subscriptions per publisher's topic."""
    pubs = tuple(pubs)
    return lambda: {'subscribers': {p.topic_name: p.get_subscription_count() for p in pubs}}


class MatchReport:
    """Publishes `counts()` with the node's name on MATCHED_TOPIC every time it changes,
    checked every MATCHED_PERIOD wall s until `stop()` (a node's first step: step 0 is out)."""

    def __init__(self, node: Node, counts: Callable[[], Counts]) -> None:
        self.node, self.counts = node, counts
        self.topic = node.resolve_topic_name(MATCHED_TOPIC)
        self._pub = node.create_publisher(String, MATCHED_TOPIC, QOS_LATCHED)
        self._seen: Counts | None = None
        self._timer = node.create_timer(MATCHED_PERIOD, self.check, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._publish({'loading': True})  # until the first check (the node spins: it is built)

    def _publish(self, body: dict) -> None:
        self._pub.publish(String(data=json.dumps({'node': self.node.get_fully_qualified_name(), **body})))

    def check(self) -> None:
        counts = self.counts()
        if counts != self._seen:
            self._seen = counts
            self._publish(counts)

    def stop(self) -> None:
        """No more checks (the last report stays latched)."""
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
            self._timer = None
