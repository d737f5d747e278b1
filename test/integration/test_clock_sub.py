"""`auv_control.nodes.clock_sub.subscribe_clock`: one /clock subscription per node, which
also sets the node's ROS clock (use_sim_time), in this process over real DDS (domain 98)."""
from __future__ import annotations

import time

import pytest
from harness import use_domain
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from auv_control.nodes.clock_sub import subscribe_clock
from auv_control.nodes.common import QOS_CLOCK, make_executor, ns_to_stamp


@pytest.fixture
def ctx():
    import rclpy
    use_domain(98)
    c = rclpy.Context()
    rclpy.init(context=c)
    yield c
    rclpy.try_shutdown(context=c)


def _clock_subs(node) -> int:
    return sum(1 for s in node.subscriptions if s.topic_name == '/clock')


def _publish_until(ctx, node, t_ns: int, done) -> None:
    """Publish /clock = t_ns and spin ``node`` until ``done()`` (20 s at most)."""
    from rclpy.node import Node
    pub_node = Node('clock_source', context=ctx)
    pub = pub_node.create_publisher(Clock, '/clock', QOS_CLOCK)
    ex = make_executor(context=ctx)
    ex.add_node(node)
    deadline = time.monotonic() + 20.0
    try:
        while not done() and time.monotonic() < deadline:
            pub.publish(Clock(clock=ns_to_stamp(t_ns)))
            ex.spin_once(timeout_sec=0.05)
    finally:
        ex.shutdown()
        pub_node.destroy_node()


@pytest.mark.parametrize('sim_time', [True, False], ids=['use_sim_time', 'system_time'])
def test_one_clock_subscription_runs_the_callback_and_sets_the_node_clock(ctx, sim_time):
    from rclpy.node import Node
    node = Node('clock_user', context=ctx, parameter_overrides=[Parameter('use_sim_time', value=sim_time)])
    assert node._time_source._clock_sub is not None or not sim_time  # rclpy's, which it replaces
    seen: list[int] = []
    subscribe_clock(node, seen.append, QOS_CLOCK)
    assert _clock_subs(node) == 1
    t_ns = 1_234_560_000_000
    _publish_until(ctx, node, t_ns, lambda: t_ns in seen)
    assert t_ns in seen
    now = node.get_clock().now().nanoseconds
    if sim_time:
        assert now == t_ns  # set by the same message, before the node's callback ran
    else:
        assert abs(now - time.time_ns()) < 60e9  # the system clock, untouched
    node.destroy_node()


def test_use_sim_time_switched_on_later_drives_the_clock_through_rclpy_again(ctx):
    from rclpy.node import Node
    node = Node('clock_user', context=ctx)
    seen: list[int] = []
    subscribe_clock(node, seen.append, QOS_CLOCK)
    node.set_parameters([Parameter('use_sim_time', value=True)])
    assert _clock_subs(node) == 2  # rclpy subscribes its own again; the node's callback stays
    t_ns = 7_000_000_000
    _publish_until(ctx, node, t_ns, lambda: t_ns in seen and node.get_clock().now().nanoseconds == t_ns)
    assert node.get_clock().now().nanoseconds == t_ns
    node.destroy_node()
