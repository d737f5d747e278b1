"""harness.domain: a test's ROS domains are its own, whichever worker or checkout runs beside it."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import harness
from harness import domain, release_domains

HERE = Path(__file__).resolve().parent
CLAIM = ('import sys; sys.path.insert(0, sys.argv[1]); from harness import domain; '
         'print(domain(1), domain(2), domain(1))')


def _other_process() -> list[int]:
    out = subprocess.run([sys.executable, '-c', CLAIM, str(HERE)], capture_output=True, text=True, check=True)
    return [int(w) for w in out.stdout.split()]


def test_a_nominal_id_keeps_its_domain_and_no_other_process_gets_it():
    mine = domain(1), domain(2)
    assert domain(1) == mine[0] and mine[0] != mine[1]
    a, b, a_again = _other_process()  # the same nominal ids, in another process
    assert a == a_again and a != b
    assert not {a, b} & set(mine)


def test_a_released_domain_rests_before_another_process_takes_it(monkeypatch):
    release_domains()
    first = domain(7)
    release_domains()
    taken = _other_process()
    assert first not in taken  # released under DOMAIN_REST s ago
    monkeypatch.setattr(harness, 'DOMAIN_REST', 0.0)
    assert domain(7) == first or domain(7) < first  # the lowest free one again, once rested


def test_a_span_is_consecutive_free_domains_and_overlaps_no_other_claim():
    single = domain(20)
    first = domain(21, span=7)
    assert not set(range(first, first + 7)) & {single}
    others = _other_process()
    assert not set(others) & set(range(first, first + 7))
