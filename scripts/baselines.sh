#!/usr/bin/env bash
# Reproduces the baselines' table of docs/benchmark.md: makes benchmark v1 (or reuses DIR if its
# manifest is there), runs the three baselines on its test split, and scores each.
#
#   scripts/baselines.sh [DIR]        # default target/bench-v1; needs .venv (scripts/setup-python.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
DIR="${1:-target/bench-v1}"
BIN=target/release/scraper-sim
[[ -x "$BIN" ]] || cargo build --release -p scraper-sim
[[ -f "$DIR/manifest.json" ]] || "$BIN" benchmark make --version 1 --out "$DIR"
scripts/setup-python.sh
echo "benchmark: $(.venv/bin/python -c 'import json,sys; print(json.load(open(sys.argv[1]))["hash"])' "$DIR/manifest.json")"
"$BIN" benchmark thresholds --data "$DIR" --out "$DIR/alarms-thresholds.csv" >/dev/null
.venv/bin/python examples/python/pca_baseline.py --data "$DIR" --out "$DIR/alarms-pca.csv" 2>/dev/null
"$BIN" benchmark residual --data "$DIR" --out "$DIR/alarms-residual.csv" >/dev/null
for b in thresholds pca residual; do
    echo
    echo "### $b"
    echo
    "$BIN" score --data "$DIR" --split test --alarms "$DIR/alarms-$b.csv"
done
