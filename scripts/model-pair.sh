#!/usr/bin/env bash
# Times the model of several commits against each other in one process (tools/model-pair/):
#
#   scripts/model-pair.sh [--rounds N] [--json] [--phases] REV [REV ...]
#   scripts/model-pair.sh 5ac7f0b HEAD .     # wave 1, the last commit, the working tree
#
# Each REV is checked out in a worktree under target/model-pair/ ("." is the working tree as it
# is), and its sim-core is built into a shared library around tools/model-pair/run_s8.rs (no
# iceoryx2, about a minute each). pair.py then runs the 40 s S8 run of each build in turn, N
# rounds (21 by default), on the last cpu, and prints the medians and ratios to the first REV.
# It exits 1 if the builds' outputs differ. --phases also times each simulated second and sums
# their medians over S8's phases (rest, start, running, unloading, run-down). Run it on an
# otherwise idle machine. (After a `cargo clean`, `git worktree prune` forgets the removed
# worktrees.)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
rounds=21
flags=()
while [ $# -gt 0 ]; do
    case "$1" in
        --rounds) [ $# -ge 2 ] && [[ "$2" =~ ^[1-9][0-9]*$ ]] || { echo "model-pair: --rounds takes a whole number above 0" >&2; exit 2; }
                  rounds=$2; shift 2 ;;
        --json) flags+=(--json); shift ;;
        --phases) flags+=(--phases); shift ;;
        -h|--help) sed -n 2,14p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) echo "model-pair: unknown option $1 (see --help)" >&2; exit 2 ;;
        *) break ;;
    esac
done
[ $# -ge 1 ] || { echo "model-pair: name at least one commit, e.g. 5ac7f0b HEAD (see --help)" >&2; exit 2; }
libs=()
for rev in "$@"; do
    if [ "$rev" = . ]; then
        src=$root name=worktree
    else
        sha=$(git rev-parse --verify --quiet "$rev^{commit}") || { echo "model-pair: no commit $rev" >&2; exit 2; }
        name=${sha:0:12} src=$root/target/model-pair/src-${sha:0:12}
        [ -d "$src" ] || git worktree add --detach "$src" "$sha" >/dev/null 2>&1
    fi
    crate=$root/target/model-pair/lib-$name
    mkdir -p "$crate"
    # The workspace's release settings for sim-core (one codegen unit), as its builds use.
    cat > "$crate/Cargo.toml" <<EOF
[package]
name = "run_s8"
version = "0.0.0"
edition = "2024"
publish = false

[lib]
crate-type = ["cdylib"]
path = "$root/tools/model-pair/run_s8.rs"

[dependencies]
sim-core = { path = "$src/sim-core" }

[profile.release.package.sim-core]
codegen-units = 1

[workspace]
EOF
    echo "model-pair: building $rev" >&2
    cargo build --release --quiet --manifest-path "$crate/Cargo.toml"
    libs+=("$rev=$crate/target/release/librun_s8.so")
done
exec taskset -c "$(($(nproc) - 1))" python3 tools/model-pair/pair.py "$rounds" "${libs[@]}" "${flags[@]}"
