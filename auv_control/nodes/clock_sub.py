"""One /clock subscription per node: the node's own, which also drives its ROS clock.

With ``use_sim_time`` rclpy's TimeSource subscribes to /clock for the node's clock, and a node
that reads /clock itself (the controller: how late a sample is; the trajectory generator:
when to publish the next window) had a second subscription: two deliveries of every /clock
message, each an executor wake-up, at every step. `subscribe_clock` replaces the TimeSource's
subscription with the node's own, whose callback sets the node's clock first (as the
TimeSource's does) and then runs the node's. The TimeSource keeps its role otherwise: a
``use_sim_time`` switched on later subscribes it again, and the node's clock stays right.
The subscription takes the message's bytes (`auv_control.nodes.cdr.clock_from`: 9 us less
than rclpy's deserialization, at every step in every node that keeps time); the callback gets
the sim time in ns. A node that only needs its ROS clock passes `keep_time`.

rclpy has no public API for this: the TimeSource is ``Node._time_source`` and its subscription
``_clock_sub`` (rclpy is pinned, requirements.txt; test_clock_sub checks both). Without them
the node keeps two subscriptions, as before.
"""
from __future__ import annotations

from typing import Any, Callable

from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock

from auv_control.nodes.cdr import clock_from
from auv_control.nodes.common import NS

__all__ = ['keep_time', 'subscribe_clock']


def keep_time(_t_ns: int) -> None:
    """The callback of a node whose /clock subscription only drives its ROS clock."""


def subscribe_clock(node: Node, callback: Callable[[int], None], qos: QoSProfile | int) -> Subscription:
    """Subscribe ``callback`` (sim time, ns) to /clock; the same messages set the node's ROS
    clock (when ``use_sim_time`` is on), and the TimeSource's own subscription is removed.
    Bytes that are not a Clock are ignored."""
    source: Any = getattr(node, '_time_source', None)
    if not (hasattr(source, '_clock_sub') and hasattr(source, 'clock_callback')):
        def only(data: bytes) -> None:  # another rclpy: two subscriptions
            t_ns = clock_from(data)
            if t_ns is not None:
                callback(t_ns)
        return node.create_subscription(Clock, '/clock', only, qos, raw=True)
    if source._clock_sub is not None:
        node.destroy_subscription(source._clock_sub)
        source._clock_sub = None

    def both(data: bytes) -> None:
        t_ns = clock_from(data)
        if t_ns is None:
            return
        if source.ros_time_is_active and source._clock_sub is None:  # else its own subscription does it
            source.clock_callback(Clock(clock=Time(sec=t_ns // NS, nanosec=t_ns % NS)))
        callback(t_ns)

    return node.create_subscription(Clock, '/clock', both, qos, raw=True)
