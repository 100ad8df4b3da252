#!/usr/bin/env bash
# Accuracy of the tangential contact against dt (oblique impacts on a plane against the Runge-Kutta
# reference): builds and runs build/graindrop_oblique_bench, writes bench/oblique/results.md with the machine
# and the commit. A few seconds.
#   bench/oblique/run.sh
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cmake --build "$root/build" --target graindrop_oblique_bench >/dev/null
table=$("$root/build/graindrop_oblique_bench")
provenance=$(cd "$root/scripts" && python3 -c 'import provenance; print(provenance.machine() + " at commit " + provenance.commit())')
{
  printf '%s\n' "$table" | head -n 2
  printf 'Measured %s on %s, by `bench/oblique/run.sh`.\n\n' "$(date -u +%Y-%m-%dT%H:%M:%SZ)" "$provenance"
  printf '%s\n' "$table" | tail -n +3
} >"$here/results.md"
cat "$here/results.md"
