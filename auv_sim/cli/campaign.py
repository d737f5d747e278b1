"""Monte Carlo campaigns on the batch core: `campaign FILE.yaml --out DIR [--backend local|ray]`.

Expands the campaign file (config/campaigns/*.yaml, checked at once; format in
docs/campaigns.md) into cases, evaluates them with the batch core in tasks of up to --batch
cases of one scenario and plant profile (auv_sim.campaigns.campaign_task), on a local process pool or a Ray
cluster (auv_sim.campaigns.campaign_ray: `--address`/RAY_ADDRESS connects to a running one),
and streams one row per case to DIR/cases.csv as tasks finish (auv_sim.campaigns.campaign_store:
started again on the same DIR, a killed campaign runs only its missing cases). At the end:
DIR/cases.csv in case order, DIR/cases.parquet when pyarrow is installed, DIR/best.json (best
gain point for the objective) and DIR/<metric>.png (distributions per controller). Rows depend
only on the campaign file: same seeds, same rows, whatever the backend, chunking or resume.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from auv_control.errors import ConfigError
from auv_sim.campaigns.campaign_file import load_campaign
from auv_sim.campaigns.runner import best_gains, run, write


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('campaign', help='campaign YAML file')
    ap.add_argument('--out', required=True, help='output directory (started again on it: resumes)')
    ap.add_argument('--backend', default='local', choices=('local', 'inline', 'ray'))
    ap.add_argument('--address', default=None,
                    help='Ray cluster to connect to (default: RAY_ADDRESS; none: start a local instance)')
    ap.add_argument('--workers', type=int, default=None,
                    help='processes (local; default: CPU count), CPUs of a new local Ray instance, or the cap '
                         'on tasks in flight on a cluster (default: its CPUs / --threads)')
    ap.add_argument('--batch', type=int, default=64, help='cases per task')
    ap.add_argument('--threads', type=int, default=1, help='numba threads (and Ray CPUs) per task')
    ap.add_argument('--restart', action='store_true', help='discard the rows in --out instead of resuming')
    args = ap.parse_args(argv)
    try:
        cfg = load_campaign(args.campaign)
        res = run(cfg, args.out, args.backend, args.workers, args.batch, args.address, args.threads, args.restart)
    except ConfigError as err:
        sys.exit(f'campaign: error: {err}')
    write(res.rows, Path(args.out), cfg.get('objective') or {})
    failed = sum(r['status'] != 'ok' for r in res.rows)
    best = best_gains(res.rows, cfg.get('objective') or {})
    print(f'{len(res.rows)} cases ({res.resumed} found done in {args.out}, {res.ran} run, {failed} failed) -> '
          f'{args.out}/cases.csv in {res.seconds:.1f} s; best: {json.dumps(best)}')


if __name__ == '__main__':
    main()
