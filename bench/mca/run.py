#!/usr/bin/env python3
"""Static cost of the contact kernels' vectorised loops, by llvm-mca (no timing, hence no VM noise).

    bench/mca/run.py [--binary build/graindrop] [--function SUBSTRING]... [--mcpu native] [--write]

Disassembles the functions of BINARY whose demangled name contains a SUBSTRING (default: the pair kernels of
the dense bed and of the cohesive stream, both with friction, event correction and alike grains), finds in
each the innermost loops that take a vector square root (the laws' passes and the light pass: the distance
|d|), and runs llvm-mca on each loop's body (its branches left out) for the CPU --mcpu (`native`: this
machine's, as llvm-mca names it). For each loop it prints the instructions and the cycles per iteration that
llvm-mca simulates, its reciprocal throughput bound, the vector square roots and divisions, the stores and
loads of ymm/zmm registers relative to rbp (spills, and constants GCC keeps on the stack), and the three busiest
execution resources (their busy cycles per iteration over the simulated cycles). The table does not give the
contacts per iteration: that is the vector length the vectoriser reports for the loop (`-fopt-info-vec`,
build/vectorisation/world.cpp.txt) times the vectors per variable. --write puts the table in
bench/mca/results.md with the machine and the commit. Needs llvm-mca (Debian `llvm`) and
objdump (`binutils`).

llvm-mca models neither cache misses nor branch mispredictions: compare variants of one loop by it, and time
what it favours with bench/ab/run.py.
"""
import argparse, datetime, os, re, subprocess, sys, tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import provenance  # noqa: E402
DEFAULT = ["pairForces<gd::ContactLaw<gd::TangentialSpringCoulomb, gd::NoCohesion>, true, true>",
           "pairForces<gd::ContactLaw<gd::TangentialSpringCoulomb, gd::HystereticCohesion>, true, true>"]
INSN = re.compile(r"\s*([0-9a-f]+):\s+(.*)")
JUMP = re.compile(r"(j[a-z]+)\s+([0-9a-f]+)")
SPILL_STORE = re.compile(r"vmov[au]p[ds]\s+%[yz]mm\d+,-?0x[0-9a-f]+\(%rbp\)")
SPILL_LOAD = re.compile(r"-?0x[0-9a-f]+\(%rbp\),%[yz]mm")


def functions(binary, needles):
    """{demangled name: [(address, instruction text)]} of the functions whose name contains one of needles."""
    text = subprocess.run(["objdump", "-d", "--no-show-raw-insn", "-C", binary], capture_output=True,
                          text=True, check=True).stdout
    out, name = {}, None
    for line in text.splitlines():
        head = re.match(r"^[0-9a-f]+ <(.*)>:$", line)
        if head:
            name = head.group(1) if any(n in head.group(1) for n in needles) else None
            if name: out[name] = []
        elif name and (m := INSN.match(line)):
            out[name].append((int(m.group(1), 16), m.group(2).split("#")[0].strip()))
    return out


def sqrt_loops(code):
    """The innermost loops (first, last address) that hold a ymm or zmm square root."""
    loops = []
    for a, t in code:
        m = JUMP.match(t)
        if m and int(m.group(2), 16) < a:
            loops.append((int(m.group(2), 16), a))
    found = []
    for a, t in code:
        if "vsqrtpd" in t and ("%ymm" in t or "%zmm" in t):
            inside = [l for l in loops if l[0] <= a <= l[1]]
            if inside:
                best = min(inside, key=lambda l: l[1] - l[0])
                if best not in found: found.append(best)
    return found


def mca(body, mcpu):
    """llvm-mca on the loop body: simulated cycles per iteration, the reciprocal-throughput bound, and the
    three busiest resources (busy cycles per iteration over the simulated cycles, %; per unit where a
    resource has several)."""
    with tempfile.NamedTemporaryFile("w", suffix=".s") as f:
        f.write("\n".join(re.sub(r"<[^>]*>", "", t) for t in body if not JUMP.match(t)) + "\n")
        f.flush()
        r = subprocess.run(["llvm-mca", f"-mcpu={mcpu}", "-iterations=200", f.name],
                           capture_output=True, text=True, check=True).stdout
    cycles = int(re.search(r"Total Cycles:\s+(\d+)", r).group(1)) / 200
    bound = float(re.search(r"Block RThroughput:\s+([\d.]+)", r).group(1))
    names = dict(re.findall(r"^\[([\d.]+)\]\s+-\s+(\S+)", r, re.M))
    table = r.split("Resource pressure per iteration:")[1].splitlines()
    busy = {}
    for key, value in zip(re.findall(r"\[([\d.]+)\]", table[1]), table[2].split()):
        busy.setdefault(names[key], []).append(0.0 if value == "-" else float(value))
    pressure = sorted(((n, 100 * sum(v) / len(v) / cycles) for n, v in busy.items()), key=lambda x: -x[1])
    return cycles, bound, pressure[:3]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default=os.path.join(ROOT, "build", "graindrop"))
    ap.add_argument("--function", action="append", help="substring of the demangled function name (repeatable)")
    ap.add_argument("--mcpu", default="native")
    ap.add_argument("--write", action="store_true", help="write bench/mca/results.md")
    a = ap.parse_args()
    needles = a.function or DEFAULT
    found = functions(a.binary, needles)
    for needle in needles:
        if not any(needle in name for name in found):
            sys.exit(f"bench/mca/run.py: no function of {a.binary} contains '{needle}'")
    rows = []
    for name, code in sorted(found.items(), key=lambda f: next(i for i, n in enumerate(needles) if n in f[0])):
        for first, last in sqrt_loops(code):
            body = [t for x, t in code if first <= x <= last]
            cycles, bound, pressure = mca(body, a.mcpu)
            count = lambda op: sum(1 for t in body if t.startswith(op) and ("%ymm" in t or "%zmm" in t))
            rows.append((name.split("(")[0].replace("void gd::", ""), f"{first:#x}-{last:#x}", len(body),
                         cycles, bound, count("vsqrtpd"), count("vdivpd"),
                         sum(1 for t in body if SPILL_STORE.search(t)),
                         sum(1 for t in body if SPILL_LOAD.search(t)),
                         ", ".join(f"{r} {p:.0f} %" for r, p in pressure)))
    if not rows:
        sys.exit(f"bench/mca/run.py: no loop with a vector square root in {a.binary}'s functions {needles}")
    cpu = a.mcpu
    if cpu == "native":  # the name llvm-mca gives this machine's CPU
        host = re.search(r"Host CPU: (\S+)", subprocess.run(["llvm-mca", "--version"], capture_output=True,
                                                           text=True).stdout)
        cpu = host.group(1) if host else cpu
    L = [f"llvm-mca CPU model: {cpu}", "",
         "| function | loop | instructions | cycles per iteration | bound | vsqrtpd | vdivpd | spill stores | "
         "spill reloads | busiest resources |", "|---|---|---:|---:|---:|---:|---:|---:|---:|---|"]
    L += [f"| `{r[0]}` | {r[1]} | {r[2]} | {r[3]:.1f} | {r[4]:.1f} | {r[5]} | {r[6]} | {r[7]} | {r[8]} | {r[9]} |"
          for r in rows]
    print("\n".join(L))
    if a.write:
        head = ["# Static cost of the kernels' vectorised loops (llvm-mca)", "",
                f"Made {datetime.datetime.now().isoformat(timespec='seconds')} on {provenance.machine()} at "
                f"commit {provenance.commit()} by `bench/mca/run.py --write` from "
                f"`{os.path.relpath(a.binary, ROOT)}`. Cycles per iteration: llvm-mca's simulation of 200 "
                "iterations of the loop's body (no cache misses, no branches); bound: its reciprocal throughput "
                "from the execution ports alone. See the script's docstring for how to read a row.", ""]
        open(os.path.join(HERE, "results.md"), "w").write("\n".join(head + L) + "\n")


if __name__ == "__main__":
    main()
