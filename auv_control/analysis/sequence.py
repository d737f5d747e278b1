"""Lost messages from DDS publication sequence numbers (ROS-free).

Every DDS writer numbers its samples 1, 2, 3, ... and the middleware hands that number to
the reader (rclpy's ``MessageInfo['publication_sequence_number']``; FastDDS and Cyclone fill
it). rclpy does not say which publisher a message came from, so :class:`SequenceTracker`
keeps one *stream* (the last number seen) per publisher and attributes each arrival:

* ``s`` continues a stream (``last + 1``): no loss;
* ``s`` starts a stream: ``s == 1`` (a new writer), or fewer streams than the topic has
  publishers (a writer that published before the reader matched it: its first ``s - 1``
  samples predate the recording and count as ``before_start``, not as lost);
* otherwise ``s`` jumps ahead in the stream with the largest last number below ``s``:
  ``s - last - 1`` messages were lost (a publisher's KEEP_LAST history overran, or the
  middleware dropped them), counted in ``lost``; ``s`` at or below every stream's last
  number is a restarted writer (a new stream).

With one publisher per topic (every data topic of the suite) this is exact. With several,
the attribution of a gap to a stream is a best guess, but the no-loss case always counts 0.
"""
from __future__ import annotations

from collections.abc import Callable

__all__ = ['SequenceTracker']


class SequenceTracker:
    """Per-topic bookkeeping of publication sequence numbers.

    Args:
        publishers: Called (rarely: only on an arrival that continues no stream) for the
            topic's current number of publishers; None when unknown (then every such
            arrival of a topic with a single stream is a gap, with several a new stream
            only for ``s == 1``).

    Examples:
        >>> t = SequenceTracker(lambda: 1)
        >>> [t.add(s) for s in (5, 6, 7, 10, 11)]
        [0, 0, 0, 2, 0]
        >>> (t.lost, t.before_start, t.received)
        (2, 4, 5)
    """

    __slots__ = ('_publishers', 'before_start', 'last', 'lost', 'received', 'unnumbered')

    def __init__(self, publishers: Callable[[], int] | None = None) -> None:
        self._publishers = publishers
        self.last: list[int] = []  # the last number of each stream
        self.lost = 0
        self.before_start = 0
        self.received = 0
        self.unnumbered = 0  # arrivals without a sequence number (the RMW does not give one)

    def add(self, seq: int | None) -> int:
        """Account one arrival; returns the number of messages lost just before it."""
        self.received += 1
        if not seq or seq < 0:
            self.unnumbered += 1
            return 0
        last = self.last
        for i, x in enumerate(last):
            if x + 1 == seq:
                last[i] = seq
                return 0
        if seq == 1 or not last or (len(last) > 1 or self._publishers is not None) and self._new_stream():
            last.append(seq)
            self.before_start += seq - 1
            return 0
        below = [i for i, x in enumerate(last) if x < seq]
        if not below:  # a restarted writer: its numbers start again
            last.append(seq)
            return 0
        i = max(below, key=lambda k: last[k])
        gap = seq - last[i] - 1
        last[i] = seq
        self.lost += gap
        return gap

    def _new_stream(self) -> bool:
        if self._publishers is None:
            return False
        try:
            return self._publishers() > len(self.last)
        except Exception:  # noqa: BLE001 - the graph query failing must not stop the recording
            return False
