#!/usr/bin/env python3
"""Time random fills: `graindrop run bench/fill/random_fill.toml --set fill.0.count=N` for each count.

    bench/fill/run.py [--ref OLD_BINARY] [--new build/graindrop] [--repeat 3] [--counts 50000,72000,78000]

Prints the median and range of each binary's wall time (the whole process: parsing, the fill, its overlap
check, one step), runs interleaved, and new/ref of the medians. A count that cannot be placed is timed to
its refusal (exit code 2).
"""
import argparse, os, statistics, subprocess, tempfile, time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENE = os.path.join(ROOT, "bench", "fill", "random_fill.toml")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ref")
    ap.add_argument("--new", default=os.path.join(ROOT, "build", "graindrop"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--counts", default="50000,72000,78000")
    a = ap.parse_args()
    binaries = {"new": a.new} if not a.ref else {"ref": a.ref, "new": a.new}
    with tempfile.TemporaryDirectory() as work:
        for count in [int(c) for c in a.counts.split(",")]:
            times = {k: [] for k in binaries}
            codes = {}
            for _ in range(a.repeat):
                for k, binary in binaries.items():
                    start = time.perf_counter()
                    r = subprocess.run([binary, "run", SCENE, "--quiet", "--threads", "1", "--out",
                                        os.path.join(work, k), "--set", f"fill.0.count={count}"],
                                       stderr=subprocess.DEVNULL)
                    times[k].append(time.perf_counter() - start)
                    codes[k] = r.returncode
            cells = [f"{k} {statistics.median(t):.2f} s ({min(t):.2f} - {max(t):.2f}, exit {codes[k]})"
                     for k, t in times.items()]
            ratio = (f" | new/ref {statistics.median(times['new']) / statistics.median(times['ref']):.3f}"
                     if a.ref else "")
            print(f"count {count}: " + " | ".join(cells) + ratio, flush=True)


if __name__ == "__main__":
    main()
