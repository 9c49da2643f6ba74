#!/usr/bin/env bash
# The test command of README.md (and all that .ci/run does): installs what the tests need,
# builds the release profile once and runs every test of the workspace with it (physics is
# many times slower unoptimised).
set -euo pipefail
cd "$(dirname "$0")/.."

# The dashboard test drives the real terminal UI through tmux.
if ! command -v tmux >/dev/null 2>&1; then
    echo "test.sh: installing tmux for the dashboard test" >&2
    if [ "$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq tmux; else sudo apt-get install -y -qq tmux; fi
fi

cargo build --release --workspace --all-targets
cargo test --release --workspace
