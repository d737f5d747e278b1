"""The repository's text speaks of the product, not of how it was made: no file (code, tests,
docs, README, config comments) refers to a work session, a conversation turn, a tracker's
issue number or a numbered stop of the project's history. A reader of the repository does not
know what those numbers are; a comment says what the thing is and why, and a figure carries
its date (docs/performance.md).

The scan covers every tracked file (``git ls-files``; without git, the tree minus .git, .venv,
out and caches) whose first 8 kB hold no NUL byte, and names each finding as path:line.
Identifiers that only look alike (pytest's ``session`` fixtures and ``pytest_sessionstart``,
``issue`` as a verb, SIGSTOP, ``in turn``) do not match the patterns: each needs the word
followed by a number, so the verb followed by a count is flagged too (write "send" there)."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SKIP_DIRS = {'.git', '.venv', 'out', '__pycache__', '.mypy_cache', '.ruff_cache', '.pytest_cache', '.hypothesis'}

#: a history word (session, issue, stop, turn; singular or plural, a hyphen or "#" allowed)
#: followed by its number, and "stop" after this, last, previous or next; examples in the tests below
PATTERNS = tuple(re.compile(p, re.IGNORECASE) for p in (
    r'\bsessions?[- ]\d',
    r'\bissues?[- ]#?\d',
    r'\bstop \d+\b',
    r'\bturn \d',
    r'\b(?:this|last|previous|next) stop\b',
))


def tracked_files(root: Path = ROOT) -> list[Path]:
    """The repository's files: git's list where the tree is a work tree, else a walk."""
    try:
        out = subprocess.run(['git', 'ls-files', '-z'], cwd=root, capture_output=True, check=True).stdout
        names = [n for n in out.decode().split('\0') if n]
    except (OSError, subprocess.CalledProcessError):
        names = []
    if names:
        return [root / n for n in names if (root / n).is_file()]
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.endswith('.egg-info')]
        found.extend(Path(dirpath) / f for f in filenames)
    return found


def findings_in(text: str) -> list[tuple[int, str]]:
    """(line number, line) of every line of ``text`` that matches a pattern."""
    return [(i, line.strip()) for i, line in enumerate(text.splitlines(), 1)
            if any(p.search(line) for p in PATTERNS)]


def _text(path: Path) -> str | None:
    data = path.read_bytes()
    if b'\0' in data[:8192]:
        return None  # binary
    return data.decode('utf-8', errors='replace')


# made up from their parts so that this file does not contain what it looks for
_N = {'session': '12', 'issue': '14.3', 'stop': '9', 'turn': '3'}


@pytest.mark.parametrize('text', [
    *(f'as measured in {w} {n} (load 1)' for w, n in _N.items()),
    f'{"Session"} {_N["session"]}: the warm-up',
    f'the {"session"}-13 warm-up took 72 s',
    f'a docstring ({"issues"} 12 and 18):',
    f'see {"issue"} #4',
    f'after {"this"} {"stop"}\'s merges',
])
def test_the_patterns_find_history_references(text):
    assert findings_in(text) == [(1, text)]


@pytest.mark.parametrize('text', [
    'def pytest_sessionstart(session):',
    "the session's warm-up; session.config; scope='session'",
    'issue a command to the allocator; commands issued at 100 Hz',
    'frozen with SIGSTOP for 2.5 s; stop_event.set(); the replay stopped 3 s mid-run',
    'each piece removed in turn, 322 ns in all; return 0',
])
def test_the_patterns_leave_identifiers_and_plain_words_alone(text):
    assert findings_in(text) == []


def test_the_file_list_is_the_repository():
    files = {p.relative_to(ROOT).as_posix() for p in tracked_files()}
    assert {'README.md', 'docs/performance.md', 'test/test_product_text.py'} <= files
    assert not any(part in SKIP_DIRS for f in files for part in Path(f).parts)


def test_no_file_refers_to_sessions_issues_turns_or_stops():
    bad = []
    for path in sorted(tracked_files()):
        text = _text(path)
        if text is None:
            continue
        rel = path.relative_to(ROOT).as_posix()
        bad.extend(f'{rel}:{i}: {line[:160]}' for i, line in findings_in(text))
    assert not bad, (f'{len(bad)} line(s) refer to the project\'s history instead of saying what a thing is '
                     '(rewrite each: what it is and why; a figure gets its date):\n' + '\n'.join(bad))
