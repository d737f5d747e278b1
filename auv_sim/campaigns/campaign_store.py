"""The output CSV of a campaign, written as chunks finish, and resumed after a kill.

DIR/cases.csv gets the rows of each finished chunk appended and flushed (completion order);
DIR/campaign.json holds the campaign's fingerprint (auv_sim.campaigns.campaign_file.fingerprint)
and case count. Opening DIR again for the same campaign keeps the complete rows found there
(a row torn by a kill mid-write is dropped) and reports which cases are done; `finish` rewrites
the file in case order (via a temporary file and a rename), so a resumed campaign's file is
byte for byte that of an uninterrupted run. A DIR written by another campaign is refused.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path
from typing import Any, Iterable

from auv_control.errors import ConfigError
from auv_sim.campaigns.campaign_task import COLUMNS

INT_COLUMNS = {'case', 'seed'}
STR_COLUMNS = {'scenario', 'controller', 'plant_profile', 'gains', 'status', 'reason'}


def format_rows(rows: Iterable[dict[str, Any]]) -> str:
    """CSV lines of rows (COLUMNS order; floats as repr, which reads back to the same float)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator='\n')
    for r in rows:
        w.writerow([repr(float(r[k])) if k not in INT_COLUMNS | STR_COLUMNS else r[k] for k in COLUMNS])
    return buf.getvalue()


def parse_row(fields: list[str]) -> dict[str, Any]:
    """A CSV row (strings, COLUMNS order) as typed values."""
    out: dict[str, Any] = {}
    for k, v in zip(COLUMNS, fields, strict=True):
        out[k] = int(v) if k in INT_COLUMNS else v if k in STR_COLUMNS else float(v)
    return out


class CaseStore:
    """DIR/cases.csv of one campaign (fingerprint, total cases); `done` holds the finished case
    indices found on opening, `restart` discards what DIR holds."""

    def __init__(self, out: Path, fingerprint: str, total: int, restart: bool = False) -> None:
        self.out = Path(out)
        self.csv = self.out / 'cases.csv'
        self.meta = self.out / 'campaign.json'
        self.total = total
        self.out.mkdir(parents=True, exist_ok=True)
        if restart:
            for p in (self.csv, self.meta):
                p.unlink(missing_ok=True)
        self.done: set[int] = set()
        if self.meta.is_file():
            self._check_meta(fingerprint)
            self._reopen()
        elif self.csv.is_file():
            raise ConfigError(f'{self.csv}: exists without {self.meta.name}: not a campaign output to resume '
                              '(use a new --out, or --restart to overwrite)')
        else:
            self.meta.write_text(json.dumps({'fingerprint': fingerprint, 'cases': total, 'columns': COLUMNS}))
            self._rewrite([])
        self._fh = open(self.csv, 'a', newline='')

    def _check_meta(self, fingerprint: str) -> None:
        try:
            meta = json.loads(self.meta.read_text())
            same = meta['fingerprint'] == fingerprint and meta['cases'] == self.total
        except (ValueError, KeyError, TypeError):
            raise ConfigError(f'{self.meta}: not a campaign record (use --restart to overwrite)') from None
        if not same:
            raise ConfigError(f'{self.out}: holds the rows of another campaign file (use a new --out, or --restart '
                              'to overwrite)')

    def _read(self) -> list[list[str]]:
        """The complete rows of the file (a torn last line dropped); ConfigError if it is not ours."""
        text = self.csv.read_text() if self.csv.is_file() else ''
        if text and not text.endswith('\n'):  # killed mid-write: the last line is incomplete
            text = text[:text.rfind('\n') + 1]
        lines = list(csv.reader(io.StringIO(text)))
        if lines and lines[0] != list(COLUMNS):
            raise ConfigError(f'{self.csv}: header is not {",".join(COLUMNS)} (use --restart to overwrite)')
        rows = lines[1:]
        for n, fields in enumerate(rows, start=2):
            ok = len(fields) == len(COLUMNS) and fields[0].isdigit() and int(fields[0]) < self.total
            if not ok:
                raise ConfigError(f'{self.csv}: line {n} is not a row of this campaign (use --restart to overwrite)')
        return rows

    def _reopen(self) -> None:
        rows = self._read()
        unique = {int(f[0]): f for f in reversed(rows)}  # a case twice: the first row
        self.done = set(unique)
        self._rewrite(unique[k] for k in sorted(unique))

    def _rewrite(self, rows: Iterable[list[str]]) -> None:
        tmp = self.csv.with_suffix('.csv.tmp')
        with open(tmp, 'w', newline='') as fh:
            w = csv.writer(fh, lineterminator='\n')
            w.writerow(COLUMNS)
            w.writerows(rows)
        os.replace(tmp, self.csv)

    def append(self, rows: list[dict[str, Any]]) -> None:
        """Append the rows of a finished chunk and flush them to the file."""
        self._fh.write(format_rows(rows))
        self._fh.flush()
        self.done.update(r['case'] for r in rows)

    def finish(self) -> list[dict[str, Any]]:
        """Close; rewrite the file in case order; all rows, typed, in case order."""
        self._fh.close()
        rows = self._read()
        unique = {int(f[0]): f for f in reversed(rows)}
        ordered = [unique[k] for k in sorted(unique)]
        self._rewrite(ordered)
        return [parse_row(f) for f in ordered]

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def same_rows(a: list[dict[str, Any]], b: list[dict[str, Any]]) -> bool:
    """Rows equal, NaN equal to NaN (failed rows have NaN metrics)."""
    def key(r):
        return [('nan' if isinstance(v, float) and math.isnan(v) else v) for v in r.values()]
    return len(a) == len(b) and all(key(x) == key(y) for x, y in zip(a, b, strict=True))
