"""``scraper_sim.dask.batch``: the scenario × fault × seed matrix of ``scraper-sim batch``,
mapped over a ``dask.distributed`` cluster, one task a run.

Every task writes its run's file into ``out`` (a directory all workers share) under a temporary
name and renames it into place, and returns its row count and sha256; the client then writes
``manifest.json``. The files and the manifest are byte for byte what ``scraper-sim batch`` writes
with the same arguments. A task lost with its worker is run again by Dask: the run is
deterministic, so the retry writes the same bytes, and the rename leaves one complete file.
"""

import glob
import os

from dask.base import tokenize

from . import _integer, _config
from . import _native

__all__ = ["batch"]


def _text(values, name):
    """``"all"``, a string as the CLI takes it, or a list joined with commas."""
    if isinstance(values, str):
        return values
    items = [str(v) for v in values]
    if not items:
        raise ValueError(f"--{name}: an empty list")
    return ",".join(items)


def _write_one(job, index):
    return _native.batch_write(**job, index=index)


def batch(client, scenarios="all", faults="all", seeds=(1,), out="out", duration_s=40, every=1,
          noise=True, format="parquet", config=None, overrides=None, retries=3):
    """Runs the matrix on ``client``'s cluster into ``out``; returns the manifest's path.

    ``scenarios``/``faults``: ``"all"`` or lists (``["S1", "S4"]``, ``["U0", "U2@12.5s",
    "U2+U6"]``); ``seeds``: a list of ints or the CLI's text (``"1..3"``); ``format``:
    ``"parquet"`` or ``"csv"``; ``retries``: how often a task that raised is tried again.
    """
    job = dict(
        scenarios=_text(scenarios, "scenarios"),
        faults=_text(faults, "faults"),
        seeds=_text([seeds] if isinstance(seeds, int) else seeds, "seeds"),
        duration_s=float(duration_s),
        noise=bool(noise),
        every=_integer("every", every),
        format=str(format),
        config=_config(config),
        overrides=dict(overrides or {}),
        out=os.fspath(out),
    )
    files = _native.batch_plan(**job)
    # Keys from the job's content: the same batch twice reuses nothing stale of another.
    token = tokenize(job)
    futures = client.map(_write_one, [job] * len(files), range(len(files)), retries=retries,
                         key=[f"scraper-sim-run-{f}-{token}" for f in files])
    results = client.gather(futures)
    for (file, _, _), want in zip(results, files):
        if file != want:
            raise RuntimeError(f"task wrote {file}, planned {want}")
    _remove_leftovers(job["out"], files)
    return _native.batch_manifest(**job, results=[(rows, sha) for _, rows, sha in results])


def _remove_leftovers(out, files):
    """Temporary files of tasks that died with their worker before the rename."""
    for f in files:
        for tmp in glob.glob(os.path.join(glob.escape(out), f".{glob.escape(f)}.*.tmp")):
            try:
                os.remove(tmp)
            except FileNotFoundError:
                pass
