#!/usr/bin/env bash
# Cost of analysing one 50,000-grain snapshot (H5MD read + stream observables), 10 frames, 3 repetitions, one
# thread. Writes bench/analysis/results.md and results.json.
#   bench/analysis/run.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cmake --build "$root/build" --target graindrop_analysis_bench >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
runs=()
for k in 1 2 3; do runs+=("$("$root/build/graindrop_analysis_bench" 50000 10)"); done
machine="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
printf '%s\n' "${runs[@]}" >"$work/runs.jsonl"
python3 - "$machine" "$here" "$work/runs.jsonl" <<'PY'
import json, statistics, sys, datetime
runs = [json.loads(l) for l in open(sys.argv[3]) if l.strip()]
keys = ["read_ms", "analyse_ms", "total_ms", "slowest_ms"]
med = {k: statistics.median(r[k] for r in runs) for k in keys}
doc = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "machine": sys.argv[1],
       "command": "bench/analysis/run.sh", "runs": runs, "median": med}
json.dump(doc, open(sys.argv[2] + "/results.json", "w"), indent=2)
r = runs[0]
lines = ["# Snapshot analysis cost", "",
         f"Measured {doc['date']} on {doc['machine']} by `bench/analysis/run.sh` (3 runs of {r['frames']} "
         f"frames, medians, one thread): {r['grains']} grains in a stream-like column {r['stream_length_m']*100:.1f} cm "
         f"long (touching at the aperture, C_0 = {r['C0']:.2f}, stretching downstream).", "",
         "| stage | ms per snapshot |", "|---|---:|",
         f"| read the frame from snapshots.h5 (H5MD, deflate) | {med['read_ms']:.1f} |",
         f"| stream observables (grid neighbours, C, networks, deviations, droplets) | {med['analyse_ms']:.1f} |",
         f"| together | {med['total_ms']:.1f} |",
         f"| slowest single snapshot | {med['slowest_ms']:.1f} |", ""]
open(sys.argv[2] + "/results.md", "w").write("\n".join(lines))
print("\n".join(lines))
PY

