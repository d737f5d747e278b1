"""auv_control.analysis.sequence: lost messages from publication sequence numbers (no ROS)."""
from auv_control.analysis.sequence import SequenceTracker


def feed(tracker, seqs):
    return [tracker.add(s) for s in seqs]


def test_a_contiguous_stream_loses_nothing():
    t = SequenceTracker(lambda: 1)
    assert feed(t, range(1, 1001)) == [0] * 1000
    assert (t.lost, t.before_start, t.received, t.unnumbered) == (0, 0, 1000, 0)


def test_a_gap_is_counted_where_it_happens():
    t = SequenceTracker(lambda: 1)
    assert feed(t, [1, 2, 3, 7, 8, 20]) == [0, 0, 0, 3, 0, 11]
    assert t.lost == 14


def test_messages_published_before_the_subscription_matched_are_not_lost():
    t = SequenceTracker(lambda: 1)
    feed(t, [41, 42, 43])
    assert (t.lost, t.before_start) == (0, 40)


def test_interleaved_publishers_without_loss_count_zero():
    t = SequenceTracker(lambda: 3)
    a, b, c = iter(range(1, 101)), iter(range(10, 110)), iter(range(5, 105))  # b and c joined late
    seqs = [next(x) for _ in range(100) for x in (a, b, c)]
    assert sum(feed(t, seqs)) == 0
    assert t.before_start == 9 + 4 and len(t.last) == 3


def test_a_gap_on_one_of_several_publishers_is_counted():
    t = SequenceTracker(lambda: 2)
    feed(t, [1, 1, 2, 2, 3, 3])
    assert feed(t, [9]) == [5]  # one writer jumped from 3 to 9
    assert feed(t, [4, 10]) == [0, 0]
    assert t.lost == 5


def test_a_restarted_writer_starts_a_new_stream():
    t = SequenceTracker(lambda: 1)
    feed(t, range(1, 11))
    assert feed(t, [1, 2, 3]) == [0, 0, 0]
    assert t.lost == 0


def test_without_a_publisher_count_a_single_stream_jump_is_a_loss():
    t = SequenceTracker(None)
    assert feed(t, [3, 4, 6]) == [0, 0, 1]
    assert (t.lost, t.before_start) == (1, 2)


def test_arrivals_without_sequence_numbers_are_counted_as_unnumbered():
    t = SequenceTracker(lambda: 1)
    feed(t, [None, 0, None])
    assert (t.received, t.unnumbered, t.lost) == (3, 3, 0)


def test_a_failing_publisher_count_does_not_stop_the_bookkeeping():
    def broken():
        raise RuntimeError('graph gone')
    t = SequenceTracker(broken)
    assert feed(t, [1, 2, 5]) == [0, 0, 2]
