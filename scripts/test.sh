#!/usr/bin/env bash
# The test command of README.md (and all that .ci/run does): builds the release profile once and
# runs every test of the workspace with it (physics is many times slower unoptimised).
set -euo pipefail
cd "$(dirname "$0")/.."

cargo build --release --workspace --all-targets
cargo test --release --workspace
