#!/usr/bin/env python3
"""Interleaved A/B timing of two graindrop binaries on one scene.

    bench/ab/run.py --ref OLD_BINARY [--new build/graindrop] [--repeat 5] [--pause 2] SCENE [run options...]

Runs `BINARY run SCENE --quiet --out DIR [run options...]` for the reference and the new binary in turn,
--repeat times, with --pause seconds before each run, and prints the minimum and the median of each stage of
summary.json's profile (pairs, forces, integration, output) and of the wall time, then the new/ref ratios: of the
minima, of the medians, and the median of each repetition's own ratio. The final kinetic energy of both is
printed too: a change meant to be bit-identical must show the same digits.

On this project's VM the speed swings by tens of per cent between minutes, so compare only binaries timed in
the same invocation. To keep a reference binary: `cp build/graindrop /tmp/graindrop_ref` before rebuilding.
"""
import argparse, json, os, statistics, subprocess, tempfile, time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
STAGES = ("pairs_s", "forces_s", "integration_s", "output_s")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ref", required=True, help="reference binary")
    ap.add_argument("--new", default=os.path.join(ROOT, "build", "graindrop"), help="binary under test")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--pause", type=float, default=2.0, help="s of idle before each run")
    ap.add_argument("scene")
    ap.add_argument("options", nargs=argparse.REMAINDER, help="further `graindrop run` options (--set, --threads)")
    a = ap.parse_args()
    binaries = {"ref": a.ref, "new": a.new}
    samples = {k: [] for k in binaries}
    with tempfile.TemporaryDirectory() as work:
        for _ in range(a.repeat):
            for k, binary in binaries.items():
                time.sleep(a.pause)
                out = os.path.join(work, k)
                subprocess.run([binary, "run", a.scene, "--quiet", "--out", out] + a.options, check=True)
                samples[k].append(json.load(open(os.path.join(out, "summary.json"))))
    def column(k, key):
        return [s["wall_time_s"] if key == "wall" else s["profile"][key] for s in samples[k]]
    for k in binaries:
        cells = [f"{key} min {min(column(k, key)):.3f} med {statistics.median(column(k, key)):.3f}"
                 for key in ("wall",) + STAGES]
        print(f"{k}: " + " | ".join(cells) + f" | final KE {samples[k][0]['final']['kinetic_energy_J']!r} J")
    for key in ("wall",) + STAGES:
        lo = min(column("new", key)) / min(column("ref", key))
        med = statistics.median(column("new", key)) / statistics.median(column("ref", key))
        # Each repetition's own ratio (its two runs a few seconds apart): a drift of the VM's speed over the
        # repetitions cancels in it.
        paired = statistics.median(n / r for n, r in zip(column("new", key), column("ref", key)))
        print(f"new/ref {key}: {lo:.3f} (minima), {med:.3f} (medians), {paired:.3f} (median of the pairs)")


if __name__ == "__main__":
    main()
