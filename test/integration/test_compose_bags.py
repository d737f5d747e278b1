"""A recorded lockstep run is the same bag composed in one process and as separate processes:
the paper job may run its node-suite runs either way (docs/performance.md, the lockstep graph).

Every message of the run's data topics, by topic and header stamp, decoded and written again
by rosbags (the CDR padding bytes rclpy writes are uninitialised, so raw bytes can differ
where the messages do not): the same stamps, the same contents. The receive times (log_time) are not compared: they are
the recorder's clock at receipt, which depends on the order of delivery (docs/recording.md).
"""
from __future__ import annotations

from harness import bringup
from rosbags.typesys import Stores, get_typestore

from auv_control.analysis.bag_format import CONTRACT_TOPICS
from auv_control.analysis.mcap_io import read_messages

#: wall-clock or process dependent: status figures, diagnostics, logs, parameter events
NOT_COMPARED = {'simulator/status', 'diagnostics', '/parameter_events', '/rosout'}
TOPICS = {t.lstrip('/') for t in CONTRACT_TOPICS if t not in NOT_COMPARED}
DURATION = 3.0
#: the answers to the samples of t = DURATION come after the run's end: recorded or not, as
#: the processes happen to stop (the simulator's outputs of that step are always recorded)
ANSWERS = {'controller/wrench', 'controller/internals', 'thrusters/command', 'allocator/unmet',
           'disturbance/wrench', 'disturbance/current'}
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def _by_stamp(bag) -> dict[str, dict[int, bytes]]:
    """topic -> publish time (the header stamp) -> message; repeats of a stamp (the start-up
    handshake sends step 0 again until it is answered) must be the same message."""
    rows, warnings = read_messages(bag)
    assert not warnings
    out: dict[str, dict[int, bytes]] = {}
    for m in rows:
        topic = m.topic.lstrip('/')
        if topic not in TOPICS or (topic in ANSWERS and m.publish_time >= round(DURATION * 1e9)):
            continue
        msg = TYPESTORE.deserialize_cdr(m.data, m.msgtype)
        if getattr(getattr(msg, 'header', None), 'frame_id', '') == 'failsafe':
            continue  # never applied in a reproducible lockstep run (the simulator counts them)
        data = bytes(TYPESTORE.serialize_cdr(msg, m.msgtype))  # padding zeroed
        seen = out.setdefault(topic, {}).setdefault(m.publish_time, data)
        assert seen == data, f'{topic} at {m.publish_time}: two different messages'
    return out


def test_a_recorded_run_is_the_same_bag_composed_and_as_separate_processes(tmp_path):
    bags = []
    for name, extra in (('separate', []), ('composed', ['--compose'])):
        bag = tmp_path / name
        res = bringup('--scenario', 'pushes', '--duration', str(DURATION), '--record', str(bag), *extra,
                      domain_id=57, log_dir=tmp_path / f'{name}_logs', wait=())
        assert res.returncode == 0, res.stderr
        bags.append(_by_stamp(bag))
    separate, composed = bags
    assert separate.keys() == composed.keys()
    steps = round(DURATION / 0.01)
    for topic in ('/clock', 'sensors/imu', 'thrusters/state', 'controller/wrench', 'thrusters/command',
                  'disturbance/wrench'):
        for bag in bags:  # every step, and none after the run's end
            assert len(bag[topic.lstrip('/')]) == steps + (topic not in ANSWERS), topic
    for topic in separate:
        assert separate[topic].keys() == composed[topic].keys(), topic
        assert separate[topic] == composed[topic], topic
