#!/usr/bin/env bash
# Renderer frame cost: 50,000 grains at 1024 x 1024 (drawing, PNG, and a sequence with the PNG on the
# background thread), 3 repetitions, llvmpipe on all cores. Writes bench/render/results.md and results.json.
#   bench/render/run.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cmake --build "$root/build" --target graindrop_render_bench >/dev/null
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
runs=()
for k in 1 2 3; do runs+=("$("$root/build/graindrop_render_bench" 50000 1024 10)"); done
machine="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(nproc) cores"
printf '%s\n' "${runs[@]}" >"$work/runs.jsonl"
python3 - "$machine" "$here" "$work/runs.jsonl" <<'PY'
import json, statistics, sys, datetime
runs = [json.loads(l) for l in open(sys.argv[3]) if l.strip()]
keys = ["draw_ms", "png_ms", "draw_plus_png_ms", "sequence_ms_per_frame"]
med = {k: statistics.median(r[k] for r in runs) for k in keys}
doc = {"date": datetime.datetime.now().isoformat(timespec="seconds"), "machine": sys.argv[1],
       "command": "bench/render/run.sh", "runs": runs, "median": med}
json.dump(doc, open(sys.argv[2] + "/results.json", "w"), indent=2)
lines = ["# Renderer frame cost", "",
         f"Measured {doc['date']} on {doc['machine']} by `bench/render/run.sh` (3 runs of 10 frames, medians): "
         f"{runs[0]['grains']} grains (a dense column seen from the side) at {runs[0]['size']}x{runs[0]['size']}, "
         f"coloured by velocity deviation; {runs[0]['drawn_after_culling']} grains drawn after occlusion culling.", "",
         "| stage | ms per frame |", "|---|---:|",
         f"| drawing (observables, colours, culling, OSMesa draw and read-back, overlays) | {med['draw_ms']:.1f} |",
         f"| PNG (zlib level 1, no filter) | {med['png_ms']:.1f} |",
         f"| drawing and PNG together | {med['draw_plus_png_ms']:.1f} |",
         f"| a frame of a sequence, PNG on the background thread | {med['sequence_ms_per_frame']:.1f} |", ""]
open(sys.argv[2] + "/results.md", "w").write("\n".join(lines))
print("\n".join(lines))
PY

