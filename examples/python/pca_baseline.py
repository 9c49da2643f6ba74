#!/usr/bin/env python3
"""Baseline 2 of docs/benchmark.md: PCA with Hotelling's T² and the squared prediction error (SPE).

Learns on the healthy training runs of a benchmark directory (`scraper-sim benchmark make`), from
the earliest possible onset on (the manifest's sizes.onset_window_s[0]; no fault starts before
it), over the six measured channels, standardised. Keeps the principal components that explain
--variance of the variance; the limits of T² and SPE are their --quantile over the training rows.
A row alarms when either is over its limit; rows before the warm-up never alarm. Writes an
alarms CSV for `scraper-sim score`:

    .venv/bin/python examples/python/pca_baseline.py --data bench --out pca.csv
    scraper-sim score --data bench --split test --alarms pca.csv
"""

import argparse
import json
import os
import sys

import numpy as np
import pandas as pd

CHANNELS = ["v_n_meas_m_s", "m_gn_meas_nm", "m_gp_meas_nm", "i0_meas_a", "i1_meas_a", "i2_meas_a"]


def read(path):
    return pd.read_parquet(path) if path.endswith(".parquet") else pd.read_csv(path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--variance", type=float, default=0.9)
    ap.add_argument("--quantile", type=float, default=0.9995)
    a = ap.parse_args()
    with open(os.path.join(a.data, "manifest.json")) as f:
        m = json.load(f)
    warm_s = m["sizes"]["onset_window_s"][0]
    train = [r for r in m["runs"] if r["split"] == "train" and r["fault"] == "U0"]
    x = np.vstack([d[d.t_s >= warm_s][CHANNELS].to_numpy()
                   for d in (read(os.path.join(a.data, r["file"])) for r in train)])
    mean, sd = x.mean(axis=0), x.std(axis=0, ddof=1)
    z = (x - mean) / sd
    cov = np.cov(z, rowvar=False)
    w, v = np.linalg.eigh(cov)
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    # At least one component is left out, so that SPE watches something.
    k = min(int(np.searchsorted(np.cumsum(w) / w.sum(), a.variance) + 1), len(CHANNELS) - 1)
    p, lam = v[:, :k], w[:k]

    def stats(zz):
        t = zz @ p
        t2 = (t * t / lam).sum(axis=1)
        resid = zz - t @ p.T
        return t2, (resid * resid).sum(axis=1)

    t2, spe = stats(z)
    t2_lim, spe_lim = np.quantile(t2, a.quantile), np.quantile(spe, a.quantile)
    print(f"pca: {len(z)} training rows, {k} of {len(CHANNELS)} components, "
          f"T² limit {t2_lim:.3f}, SPE limit {spe_lim:.4f}", file=sys.stderr)
    with open(a.out, "w") as f:
        f.write("run,tick,alarm\n")
        for r in m["runs"]:
            if r["split"] != a.split:
                continue
            d = read(os.path.join(a.data, r["file"]))
            t2, spe = stats((d[CHANNELS].to_numpy() - mean) / sd)
            alarm = ((t2 > t2_lim) | (spe > spe_lim)) & (d.t_s.to_numpy() >= warm_s)
            for tick, al in zip(d.tick.to_numpy(), alarm):
                f.write(f"{r['run']},{tick},{int(al)}\n")


if __name__ == "__main__":
    main()
