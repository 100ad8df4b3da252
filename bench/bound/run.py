#!/usr/bin/env python3
"""How far the dense bed's one-thread speed could go by the contact laws alone: bounds for bench/dense_bed.

    bench/bound/run.py [--repeat 5] [--steps 3000]

Builds, in bench/bound/work/, a copy of the working tree's tracked files with no_laws.patch applied: the pair kernel's laws'
pass (kernel_detail::lawLane) left out, so that no grain-grain contact gives a force or a torque, while the
pair finding, the gather of the pairs' kinematics, |d| and the overlap, the chunks' paths, the overlaps'
tally, the scatter, the wall contacts and the integration all run as in the engine (wrong physics: a bound,
never a candidate). Then runs, interleaved and repeated, graindrop (build/graindrop, the working tree), the
bound and LAMMPS on the dense bed of bench/dense_bed on one thread, and reports each one's time per
grain-step (pairs + forces + integration, or LAMMPS's loop time) and the ratios to LAMMPS. The bound's grains feel no force from each other, so none moves far enough
for a pair update: its time adds the engine's pair stage of the same repetition; and every one of its
contacts stays in touch and takes the full path, where the engine's run takes those that spring apart
through the light pass, so the bound overstates the rest of the engine's time.

Second, from the engine's own run: `perf record -e cpu-clock` of one more run of the engine, its samples in
the pair kernel's laws' loops (the two loops with vector square roots that bench/mca/run.py finds beside
the light pass's: the full chunks' and the compacted busy contacts' passes, the normal's |d| and 1/|d|
included) as ns per grain-step, and llvm-mca's cycles per iteration of those loops against the bound of
their execution ports. With the laws' loops at that bound and everything else as it is, the engine would
save the share (laws' loops) (1 - bound / cycles) / (the perf run's time) of its time: its ratio to LAMMPS
then is the most that faster laws' arithmetic could give on this CPU. The perf run also gives the time of
the functions and of the pair kernel's innermost loops that took the most samples. Writes results.json and results.md here. Needs
build/graindrop (scripts/setup), LAMMPS (as bench/dense_bed), perf (Debian `linux-perf`) and llvm-mca
(Debian `llvm`).
"""
import argparse, datetime, json, os, re, shutil, statistics, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
sys.path.insert(0, os.path.join(ROOT, "bench", "dense_bed"))
import provenance  # noqa: E402
import run as dense_bed  # noqa: E402  (bench/dense_bed/run.py: the scene, LAMMPS and its constants)
import importlib.util  # noqa: E402
_spec = importlib.util.spec_from_file_location("mca", os.path.join(ROOT, "bench", "mca", "run.py"))
mca = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mca)  # bench/mca/run.py: the kernels' loops and llvm-mca

WORK = os.path.join(HERE, "work")
PATCH = os.path.join(HERE, "no_laws.patch")


def build_bound():
    """The working tree's tracked files, their times kept (so that a second build is incremental), with
    the patch applied, built into work/build. Returns the binary's path."""
    src = os.path.join(WORK, "src")
    if os.path.isdir(src):
        shutil.rmtree(src)
    os.makedirs(src)
    files = subprocess.run(["git", "-C", ROOT, "ls-files", "-z"], capture_output=True, check=True).stdout
    names = [f for f in files.decode().split("\0") if f and os.path.isfile(os.path.join(ROOT, f))]
    subprocess.run(["cp", "-p", "--parents"] + names + [src], cwd=ROOT, check=True)
    subprocess.run(["patch", "-s", "-p1", "-d", src, "-i", PATCH], check=True)
    build = os.path.join(WORK, "build")
    dense_bed.sh(["cmake", "-S", src, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DGRAINDROP_WERROR=ON"])
    print("building the bound (the graindrop target) ...", file=sys.stderr)
    subprocess.run(["cmake", "--build", build, "-j", "2", "--target", "graindrop"], check=True,
                   stdout=subprocess.DEVNULL)
    return os.path.join(build, "graindrop")


KERNEL = "pairForces<gd::ContactLaw<gd::TangentialSpringCoulomb, gd::NoCohesion>, true, true>"
FREQUENCY = 4000  # perf samples per second of CPU time


def kernel_loops(binary):
    """The pair kernel's start address, its code, and its laws' loops: [(first, last, llvm-mca cycles,
    bound)]. Of its loops with a vector square root, the light pass's is the short one (|d| alone); the
    others hold the laws."""
    (name, code), = mca.functions(binary, [KERNEL]).items()
    loops = mca.sqrt_loops(code)
    size = {l: sum(1 for x, _ in code if l[0] <= x <= l[1]) for l in loops}
    laws = [l for l in loops if size[l] > 4 * min(size.values())]
    if len(laws) != 2:
        sys.exit(f"bench/bound/run.py: expected two laws' loops in {name}, found sizes {sorted(size.values())}")
    out = []
    for first, last in laws:
        cycles, bound, _ = mca.mca([t for x, t in code if first <= x <= last], "native")
        out.append((first, last, cycles, bound))
    return code[0][0], code, out


def innermost(code, a):
    """The innermost loop (first, last) of code that holds address a (a backward jump's span), or None."""
    spans = [(int(m.group(2), 16), x) for x, t in code if (m := mca.JUMP.match(t)) and int(m.group(2), 16) < x]
    inside = [l for l in spans if l[0] <= a <= l[1]]
    return min(inside, key=lambda l: l[1] - l[0]) if inside else None


def perf_laws(binary, steps, dt):
    """One engine run under perf: the laws' loops' time per grain-step (ns), each loop's llvm-mca cycles and
    bound; the time per grain-step of the functions and of the pair kernel's innermost loops that took the
    most samples; and the run's own stages (ns per grain-step)."""
    start, code, loops = kernel_loops(binary)
    with tempfile.TemporaryDirectory() as work:
        data, out = os.path.join(work, "perf.data"), os.path.join(work, "out")
        dense_bed.sh(["perf", "record", "-q", "-e", "cpu-clock", "-F", str(FREQUENCY), "-o", data, "--", binary,
                      "run", dense_bed.SCENE, "--quiet", "--threads", "1", "--out", out,
                      "--set", f"simulation.duration={steps * dt}"])
        summary = json.load(open(os.path.join(out, "summary.json")))
        text = dense_bed.sh(["perf", "script", "-i", data, "-F", "ip,sym,symoff"]).stdout
    grain_steps = summary["grains"] * summary["steps"]
    ns = 1e9 / FREQUENCY / grain_steps  # one sample's CPU time per grain-step
    hits = [0] * len(loops)
    functions, kernel = {}, {}
    for line in text.splitlines():
        m = re.match(r"\s*[0-9a-f]+\s+(.*)\+0x([0-9a-f]+)$", line)
        sym = m.group(1) if m else "[unknown]"
        short = re.sub(r"[<(].*", "", sym.replace("(anonymous namespace)", "{anon}"))
        functions[short] = functions.get(short, 0) + ns
        if m and sym.startswith("gd::" + KERNEL):
            a = start + int(m.group(2), 16)
            for k, (first, last, _, _) in enumerate(loops):
                hits[k] += first <= a <= last
            l = innermost(code, a)
            key = "outside its loops" if l is None else f"{l[0]:#x}-{l[1]:#x}"
            kernel[key] = kernel.get(key, 0) + ns
    stages = {s: summary["profile"][s] / grain_steps * 1e9 for s in ("pairs_s", "forces_s", "integration_s")}
    top = lambda d, n: dict(sorted(d.items(), key=lambda x: -x[1])[:n])
    return dict(loops=[dict(first=hex(f), last=hex(l), cycles_per_iteration=c, port_bound=b,
                            ns_per_grain_step=h * ns) for (f, l, c, b), h in zip(loops, hits)],
                functions_ns=top(functions, 8), kernel_loops_ns=top(kernel, 6),
                stages_ns=stages, engine_ns=sum(stages.values()))

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=3000)
    a = ap.parse_args()
    if not os.path.exists(dense_bed.BINARY):
        sys.exit("build/graindrop is missing: run scripts/setup first")
    dense_bed.ensure_lammps()
    bound = build_bound()
    dt, skin = 2.06e-7, 40e-6
    c = dense_bed.constants()

    def ours(binary):
        dense_bed.BINARY = binary
        return dense_bed.ours(1, [], a.steps, dt)

    engine = os.path.join(ROOT, "build", "graindrop")
    runs = {
        "graindrop, full model of the scene (friction), 1 thread": lambda: ours(engine),
        "bound: graindrop without its laws' pass, 1 thread": lambda: ours(bound),
        "graindrop under perf, 1 thread": lambda: perf_laws(engine, a.steps, dt),
        "LAMMPS gran/hooke/history, 1 thread": lambda: dense_bed.lammps(a.steps, dt, skin, c),
    }
    names = list(runs)
    samples = {k: [] for k in runs}
    for rep in range(a.repeat):
        for name, run in runs.items():
            t0 = time.time()
            samples[name].append(run())
            print(f"[{rep + 1}/{a.repeat}] {name} ({time.time() - t0:.1f} s)", file=sys.stderr)
    per_grain_step = lambda x, stages: sum(x["profile"][s] for s in stages) / (x["grains"] * x["steps"]) * 1e9
    eng = [1e9 / x["psps"] for x in samples[names[0]]]  # ns per grain-step: pairs + forces + integration
    # The bound's own pair stage has no update to make (its grains keep their places): the engine's, of
    # the same repetition, stands in for it.
    bnd = [per_grain_step(b, ("forces_s", "integration_s")) + per_grain_step(e, ("pairs_s",))
           for b, e in zip(samples[names[1]], samples[names[0]])]
    perf = samples[names[2]]
    lmp = [1e9 / x["psps"] for x in samples[names[3]]]
    laws = [sum(l["ns_per_grain_step"] for l in p["loops"]) for p in perf]
    # What the laws' loops at their port bound would save, as a share of the perf run's time, taken off the
    # engine's own run of the same repetition (perf's sampling slows a run by a little).
    saved = [sum(l["ns_per_grain_step"] * (1 - l["port_bound"] / l["cycles_per_iteration"]) for l in p["loops"])
             / p["engine_ns"] for p in perf]
    floor = [e * (1 - f) for e, f in zip(eng, saved)]
    rows = {
        "graindrop (pairs + forces + integration)": eng,
        "bound: graindrop without its laws' pass (its forces + integration, the engine's pairs)": bnd,
        "graindrop under perf (pairs + forces + integration)": [p["engine_ns"] for p in perf],
        "of which in the laws' loops (perf)": laws,
        "graindrop with its laws' loops at their port bound (the perf run's share saved)": floor,
        "LAMMPS gran/hooke/history (loop time)": lmp,
        "3x LAMMPS allows": [l / 3 for l in lmp],
    }
    ratios = {
        "LAMMPS / graindrop": [l / e for l, e in zip(lmp, eng)],
        "LAMMPS / bound without the laws": [l / b for l, b in zip(lmp, bnd)],
        "LAMMPS / graindrop with its laws' loops at their port bound": [l / f for l, f in zip(lmp, floor)],
    }
    loops = [dict(first=l["first"], last=l["last"], cycles_per_iteration=l["cycles_per_iteration"],
                  port_bound=l["port_bound"]) for l in perf[0]["loops"]]
    doc = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), machine=dense_bed.machine(),
               commit=provenance.commit(), command=" ".join(["bench/bound/run.py"] + sys.argv[1:]),
               steps=a.steps, dt=dt, repeat=a.repeat, grains=samples[names[0]][0]["grains"],
               ns_per_grain_step=rows, ratios=ratios, laws_loops=loops, perf_runs=perf,
               commands={k: samples[k][0]["command"] for k in (names[0], names[1], names[3])})
    with open(os.path.join(HERE, "results.json"), "w") as f:
        json.dump(doc, f, indent=2)
    rng = lambda v, f=".1f": f"{statistics.median(v):{f}} ({min(v):{f}} - {max(v):{f}})"
    lines = ["# How far faster contact laws could take the dense bed", "",
             f"Measured {doc['date']} on {doc['machine']} at commit {doc['commit']}, by `{doc['command']}` "
             f"({a.repeat} interleaved repetitions of each run; {doc['grains']} grains, {a.steps} steps of {dt} s, "
             "one thread). The bound is graindrop built with no_laws.patch (no grain-grain force or torque, "
             "everything around the laws kept); the port bound is llvm-mca's for the laws' loops (see run.py).", "",
             "| ns per grain-step | median (range) |", "|---|---:|"]
    lines += [f"| {k} | {rng(v)} |" for k, v in rows.items()]
    lines += ["", "| ratio | median of the repetitions' (range) |", "|---|---:|"]
    lines += [f"| {k} | {rng(v, '.2f')} |" for k, v in ratios.items()]
    lines += ["", "The laws' loops by llvm-mca (bench/mca/run.py's model of this CPU):", "",
              "| loop | cycles per iteration | port bound |", "|---|---:|---:|"]
    lines += [f"| {l['first']}-{l['last']} | {l['cycles_per_iteration']:.1f} | {l['port_bound']:.1f} |" for l in loops]
    lines += ["", "Where the perf runs' samples fall (ns per grain-step, medians over the repetitions; the whole "
              "run's samples, its set-up included, over its grain-steps):", "",
              "| function | ns per grain-step |", "|---|---:|"]
    names_f = perf[0]["functions_ns"]
    lines += [f"| `{k}` | {statistics.median(p['functions_ns'].get(k, 0.0) for p in perf):.1f} |" for k in names_f]
    lines += ["", f"The pair kernel's innermost loops that took the most samples (address ranges in "
              f"`objdump -d -C build/graindrop` of `{KERNEL}`):", "", "| loop | ns per grain-step |", "|---|---:|"]
    lines += [f"| {k} | {statistics.median(p['kernel_loops_ns'].get(k, 0.0) for p in perf):.1f} |"
              for k in perf[0]["kernel_loops_ns"]]
    lines.append("")
    with open(os.path.join(HERE, "results.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))

if __name__ == "__main__":
    main()
