"""scraper_sim.dask.batch on a LocalCluster of 2 worker processes: the files and the manifest of
`scraper-sim batch`, byte for byte, also when a worker is killed mid-run.

The matrix is the full S1–S8 × U0–U6 × 2 seeds (112 runs), each run short (DURATION_S of sim
time, every tick kept) so CI stays quick: what is compared is the bytes, and they do not depend
on the length."""

import hashlib
import json
import os
import signal
import threading
import time

import pytest

distributed = pytest.importorskip("distributed")

import scraper_sim.dask  # noqa: E402
from conftest import cli  # noqa: E402

DURATION_S = 0.5
SEEDS = [1, 2]


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def cli_batch(out, fmt="parquet", scenarios="all", faults="all"):
    cli("batch", "--scenarios", scenarios, "--faults", faults, "--seeds", "1,2",
        "--duration", f"{DURATION_S}s", "--every", "1", "--noise", "on", "--format", fmt,
        "--jobs", "2", "--out", str(out))
    return json.loads((out / "manifest.json").read_text())


def assert_same_dataset(got, want, runs):
    names = sorted(p.name for p in got.iterdir())
    assert names == sorted(p.name for p in want.iterdir()), "stray, missing or temporary files"
    assert len(names) == runs + 1
    manifest = json.loads((got / "manifest.json").read_text())
    for run in manifest["runs"]:
        assert sha256(got / run["file"]) == run["sha256"] == sha256(want / run["file"])
    assert (got / "manifest.json").read_bytes() == (want / "manifest.json").read_bytes()


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def cli_parquet(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli-parquet")
    cli_batch(out)
    return out


def test_dask_writes_the_matrix_as_batch_does(client, cli_parquet, tmp_path):
    out = tmp_path / "dask"
    manifest = scraper_sim.dask.batch(client, "all", "all", SEEDS, out, duration_s=DURATION_S,
                                      every=1, noise=True, format="parquet")
    assert manifest == str(out / "manifest.json")
    assert_same_dataset(out, cli_parquet, runs=8 * 7 * 2)


def test_dask_csv_is_batch_csv(client, tmp_path):
    want = tmp_path / "cli"
    cli_batch(want, fmt="csv", scenarios="S3,S8", faults="U0,U2@0.2s,U2+U6")
    got = tmp_path / "dask"
    scraper_sim.dask.batch(client, ["S3", "S8"], ["U0", "U2@0.2s", "U2+U6"], "1,2", got,
                           duration_s=DURATION_S, format="csv")
    assert_same_dataset(got, want, runs=2 * 3 * 2)


def test_a_killed_worker_still_completes_the_matrix_once(client, cli_parquet, tmp_path):
    out = tmp_path / "dask"
    pids = client.run(os.getpid)  # worker address → its process id
    killed = {}

    def kill_one_when_work_has_started():
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            done = [p for p in out.glob("*.parquet")] if out.exists() else []
            if len(done) >= 4:
                addr, pid = sorted(pids.items())[0]
                killed["pid"], killed["done_before"] = pid, len(done)
                os.kill(pid, signal.SIGKILL)
                return
            time.sleep(0.01)

    killer = threading.Thread(target=kill_one_when_work_has_started)
    killer.start()
    scraper_sim.dask.batch(client, "all", "all", SEEDS, out, duration_s=DURATION_S)
    killer.join()
    assert "pid" in killed, "the batch ended before a worker could be killed"
    assert killed["done_before"] < 112, "the worker was killed after the last run"
    # The nanny started a new worker in place of the killed one.
    assert killed["pid"] not in client.run(os.getpid).values()
    assert_same_dataset(out, cli_parquet, runs=112)
