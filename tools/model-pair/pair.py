"""Times several builds of sim-core in one process, in turn (see scripts/model-pair.sh).

pair.py ROUNDS [NAME=]LIB.so [[NAME=]LIB.so ...] [--json] [--phases]: checks that every build
gives the same row hash, then runs the 40 s S8 run of each build once per round, rotating the
order each round, and prints each build's median thread CPU time and its ratio to the first
build's (of the medians, and the median of the per-round ratios). With --phases, each round also
times every simulated second, and the medians of those are summed over S8's phases.
"""
import ctypes
import json
import statistics
import sys
import time

# S8's phases by simulated second: at rest until the start at 1 s; the start's transient; running
# (the load ramps up to 9 s and down from 22 s); the light load, from 28 s, where the gear
# efficiency leaves its saturated range, to the stop at 34 s; the run-down.
PHASES = [("rest", 0, 1), ("start", 1, 4), ("running", 4, 28), ("unloading", 28, 35), ("run-down", 35, 40)]


def main():
    flags = {a for a in sys.argv[1:] if a.startswith("--")}
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    as_json, phases = "--json" in flags, "--phases" in flags
    if flags - {"--json", "--phases"} or len(args) < 2 or not args[0].isdigit() or int(args[0]) < 1:
        print("pair.py: usage: pair.py ROUNDS [NAME=]LIB.so ... [--json] [--phases]", file=sys.stderr)
        sys.exit(2)
    rounds = int(args[0])
    names = [a.split("=", 1)[0] if "=" in a else a for a in args[1:]]
    paths = [a.split("=", 1)[1] if "=" in a else a for a in args[1:]]
    try:
        libs = [ctypes.CDLL(p) for p in paths]
    except OSError as e:
        print(f"pair.py: {e}", file=sys.stderr)
        sys.exit(2)
    for lib in libs:
        lib.run_s8.restype, lib.run_s8.argtypes = ctypes.c_uint64, [ctypes.c_bool]
        if phases:
            lib.run_s8_seconds.restype = None
            lib.run_s8_seconds.argtypes = [ctypes.POINTER(ctypes.c_double)]
    hashes = [f"{lib.run_s8(True):016x}" for lib in libs]
    times = [[] for _ in libs]
    seconds = [[] for _ in libs]
    for r in range(rounds):
        order = list(range(len(libs)))
        for i in order[r % len(libs):] + order[: r % len(libs)]:
            t0 = time.thread_time()
            libs[i].run_s8(False)
            times[i].append((time.thread_time() - t0) * 1e3)
            if phases:
                out = (ctypes.c_double * 40)()
                libs[i].run_s8_seconds(out)
                seconds[i].append([x * 1e3 for x in out])
    base = times[0]
    rows = []
    for name, h, t in zip(names, hashes, times):
        rows.append({
            "build": name,
            "hash": h,
            "median_cpu_ms": round(statistics.median(t), 2),
            "first_over_this": round(statistics.median(base) / statistics.median(t), 3),
            "median_paired_ratio": round(statistics.median(a / b for a, b in zip(base, t)), 3),
        })
    if phases:
        for row, secs in zip(rows, seconds):
            median = [statistics.median(s[k] for s in secs) for k in range(40)]
            row["phases_wall_ms"] = {name: round(sum(median[a:b]), 2) for name, a, b in PHASES}
    if as_json:
        print(json.dumps({"rounds": rounds, "same_outputs": len(set(hashes)) == 1, "builds": rows}))
    else:
        for row in rows:
            print(f"{row['build']}: hash {row['hash']}, median {row['median_cpu_ms']:.2f} ms, "
                  f"first/this {row['first_over_this']:.3f} (paired {row['median_paired_ratio']:.3f})")
        if phases:
            first = rows[0]["phases_wall_ms"]
            print("phase (simulated s)  " + "  ".join(f"{row['build']:>18}" for row in rows))
            for name, a, b in PHASES:
                cells = [f"{row['phases_wall_ms'][name]:8.2f} ms ({first[name] / row['phases_wall_ms'][name]:.2f})"
                         for row in rows]
                print(f"{name + f' ({a}-{b})':<20} " + "  ".join(f"{c:>18}" for c in cells))
    if len(set(hashes)) > 1:
        print("the builds' outputs differ", file=sys.stderr)
        sys.exit(1)


main()
