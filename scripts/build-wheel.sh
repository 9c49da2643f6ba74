#!/usr/bin/env bash
# Builds the wheel of the Python package scraper_sim (python/) with maturin from .venv (made by
# scripts/setup-python.sh), in the release profile, in the workspace's target dir (sim-core is
# not built twice); prints the wheel's path. One abi3 wheel serves CPython 3.9 and later.
#
#   scripts/build-wheel.sh            # → target/wheels/scraper_sim-….whl
#   scripts/build-wheel.sh --stamp    # only print a hash of the wheel's sources (no build)
set -euo pipefail
cd "$(dirname "$0")/.."

# Everything the wheel is made from: its crate and Python code, the crates it links, the bundled
# configs, and the manifests and lock file that pick the dependencies.
sources() {
    find python dataset sim-core configs -type f \( -name '*.rs' -o -name '*.py' -o -name '*.toml' \) \
        -not -path '*/__pycache__/*' | LC_ALL=C sort
    echo Cargo.toml
    echo Cargo.lock
}

if [[ "${1:-}" == "--stamp" ]]; then
    sources | xargs sha256sum | sha256sum | cut -d' ' -f1
    exit 0
fi

rm -f target/wheels/scraper_sim-*.whl
.venv/bin/maturin build --release --quiet --manifest-path python/Cargo.toml \
    --interpreter .venv/bin/python --out target/wheels >&2
ls target/wheels/scraper_sim-*.whl
