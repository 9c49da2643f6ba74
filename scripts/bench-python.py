"""Benchmarks of the Python package against the CLI, medians of alternated repeats (no test
asserts a time; these figures go into docs/performance.md):

1. `scraper_sim.run` against `scraper-sim batch` for one 40 s run (S8, U1@12s, every 10);
2. `scraper_sim.dask.batch` on a LocalCluster of 2 workers against `batch --jobs 2` for the
   S1–S8 × U0–U6 matrix (40 s, every 10, Parquet).

    .venv/bin/python scripts/bench-python.py [--repeats 7] [--json]
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import scraper_sim
import scraper_sim.dask

ROOT = pathlib.Path(__file__).resolve().parents[1]
CLI = str(ROOT / "target" / "release" / "scraper-sim")
ONE = dict(scenario="S8", faults=["U1@12s"], seed=1, duration_s=40, every=10, noise=True)


def timed(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def cli_one(out):
    subprocess.run([CLI, "batch", "--scenarios", "S8", "--faults", "U1@12s", "--seeds", "1",
                    "--duration", "40s", "--every", "10", "--noise", "on", "--jobs", "1",
                    "--format", "csv", "--out", out], check=True, capture_output=True, cwd=ROOT)


def cli_matrix(out):
    subprocess.run([CLI, "batch", "--duration", "40s", "--every", "10", "--noise", "on",
                    "--jobs", "2", "--format", "parquet", "--out", out], check=True,
                   capture_output=True, cwd=ROOT)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--matrix-repeats", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="bench-python-")
    py, cli = [], []
    scraper_sim.run(**ONE)  # warm: import-time costs are not the run's
    for i in range(a.repeats):
        cli.append(timed(lambda: cli_one(f"{tmp}/cli{i}")))
        py.append(timed(lambda: scraper_sim.run(**ONE)))
    result = {"run_40s": {"python_s": statistics.median(py), "cli_s": statistics.median(cli),
                          "overhead": statistics.median(py) / statistics.median(cli) - 1,
                          "repeats": a.repeats}}

    from dask.distributed import Client, LocalCluster
    started = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None)
    client = Client(cluster)
    startup = time.perf_counter() - started
    dask_t, batch_t = [], []
    for i in range(a.matrix_repeats):
        batch_t.append(timed(lambda: cli_matrix(f"{tmp}/m-cli{i}")))
        dask_t.append(timed(lambda: scraper_sim.dask.batch(
            client, "all", "all", [1], f"{tmp}/m-dask{i}", duration_s=40, every=10)))
    client.close()
    cluster.close()
    result["matrix_56_runs"] = {"dask_2_workers_s": statistics.median(dask_t),
                                "batch_jobs_2_s": statistics.median(batch_t),
                                "ratio": statistics.median(dask_t) / statistics.median(batch_t),
                                "cluster_startup_s": startup, "repeats": a.matrix_repeats,
                                "all_dask_s": dask_t, "all_batch_s": batch_t}
    result["run_40s"]["all_python_s"], result["run_40s"]["all_cli_s"] = py, cli
    if a.json:
        print(json.dumps(result, indent=2))
    else:
        r, m = result["run_40s"], result["matrix_56_runs"]
        print(f"40 s run: python {r['python_s']*1e3:.1f} ms, CLI {r['cli_s']*1e3:.1f} ms, "
              f"overhead {100*r['overhead']:+.1f} % (median of {a.repeats})")
        print(f"56-run matrix: dask 2 workers {m['dask_2_workers_s']:.2f} s, batch --jobs 2 "
              f"{m['batch_jobs_2_s']:.2f} s, ratio {m['ratio']:.2f} (cluster start "
              f"{m['cluster_startup_s']:.1f} s, not counted)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
