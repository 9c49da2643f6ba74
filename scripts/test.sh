#!/usr/bin/env bash
# The test command of README.md (and all that .ci/run does): installs what the tests need,
# builds the release profile once, runs every test of the workspace with it (physics is many
# times slower unoptimised), then a 60 s soak with the Rust controller and random faults that
# fails on any threshold, and the same through the Modbus gateway.
set -euo pipefail
cd "$(dirname "$0")/.."

# The dashboard test drives the real terminal UI through tmux.
if ! command -v tmux >/dev/null 2>&1; then
    echo "test.sh: installing tmux for the dashboard test" >&2
    if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq tmux; else sudo apt-get install -y -qq tmux; fi
fi
# The Modbus gateway's tests use mbpoll (Debian) as an independent client.
if ! command -v mbpoll >/dev/null 2>&1; then
    echo "test.sh: installing mbpoll for the Modbus gateway tests" >&2
    if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq mbpoll; else sudo apt-get install -y -qq mbpoll; fi
fi
# The tunnel tests make two network namespaces joined by a veth pair (iproute2's `ip`) and a
# throwaway CA for the TLS test (openssl); the OPC UA tests a
# throwaway server certificate (openssl).
for tool in ip:iproute2 openssl:openssl; do
    if ! command -v "${tool%%:*}" >/dev/null 2>&1; then
        echo "test.sh: installing ${tool#*:} for the tunnel tests" >&2
        if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq "${tool#*:}"; else sudo apt-get install -y -qq "${tool#*:}"; fi
    fi
done
# The Python controller's tests run in .venv with the official iceoryx2 package (PyPI).
scripts/setup-python.sh

# The Python package's crate is left to maturin (its wheel, above, is what pytest tests below): a
# workspace build of it would compile PyO3 once more, for a library nothing else loads.
cargo build --release --workspace --exclude scraper-sim-python --all-targets
cargo test --release --workspace --exclude scraper-sim-python

# The Python package scraper_sim (python/, installed into .venv by setup-python.sh above): pytest
# against the CLI just built, Dask on a LocalCluster included.
.venv/bin/python -m pytest -q tests/python

# The soak: node, scraper-ctl and a fault injector for 60 s; report in target/soak.
target/release/scraper-sim soak --duration 60s --controller rust --fault-rate 4/min --seed 1 --report target/soak

# The same through the Modbus TCP gateway, with the example PLC program (pymodbus) in the loop.
target/release/scraper-sim soak --duration 60s --controller modbus --fault-rate 4/min --seed 1 --report target/soak-modbus
