"""The scenario × fault × seed matrix on a Dask cluster: one file a run and the manifest, the
bytes `scraper-sim batch` writes with the same arguments.

    scripts/setup-python.sh                                   # once: .venv with the wheel and dask
    .venv/bin/python examples/python/dask_batch.py --out data --seeds 1,2 --workers 2
    .venv/bin/python examples/python/dask_batch.py --scheduler tcp://HOST:8786 --out /shared/data

Without --scheduler it starts a LocalCluster of --workers processes (one thread each); with one
it joins a running cluster, whose workers must see --out at the same path (docs/python.md).
"""

import argparse
import sys
import time

from dask.distributed import Client, LocalCluster

import scraper_sim.dask


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="data", help="output directory (shared by every worker)")
    ap.add_argument("--scenarios", default="all", help="all or a list, e.g. S1,S4")
    ap.add_argument("--faults", default="all", help="all or a list, e.g. U0,U2@12.5s,U2+U6")
    ap.add_argument("--seeds", default="1", help="1..3 or 1,5,9")
    ap.add_argument("--duration-s", type=float, default=40.0, help="sim time per run (s)")
    ap.add_argument("--every", type=int, default=1, help="keep every Nth 1 ms tick")
    ap.add_argument("--format", choices=["parquet", "csv"], default="parquet")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--scheduler", help="address of a running scheduler, e.g. tcp://HOST:8786")
    a = ap.parse_args()

    cluster = None if a.scheduler else LocalCluster(n_workers=a.workers, threads_per_worker=1,
                                                    dashboard_address=None)
    with Client(a.scheduler or cluster) as client:
        started = time.monotonic()
        try:
            manifest = scraper_sim.dask.batch(client, a.scenarios, a.faults, a.seeds, a.out,
                                              duration_s=a.duration_s, every=a.every,
                                              format=a.format)
        except ValueError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(f"{manifest} in {time.monotonic() - started:.2f} s")
    if cluster is not None:
        cluster.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
