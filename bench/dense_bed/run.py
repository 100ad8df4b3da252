#!/usr/bin/env python3
"""Dense-bed benchmark: graindrop against LAMMPS (pair gran/hooke/history) on the same system.

    bench/dense_bed/run.py [--repeat 5] [--steps 3000]

Runs, interleaved and repeated (medians, best runs and per-repetition ratios reported): graindrop on 1 and 2 threads with the full model of the
scene (friction, no cohesion), the same with cohesion (100 nN), the frictionless and cohesionless variant,
graindrop with the LAMMPS time-integration scheme (verlet_halfstep) for the physics cross-check, and LAMMPS
on one thread with the same constants, skin and time step. Writes results.json and results.md here.
Needs build/graindrop (scripts/setup) and LAMMPS (Debian package `lammps`, installed if missing).
"""
import argparse, datetime, json, math, os, platform, re, shutil, statistics, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import provenance  # noqa: E402
SCENE = os.path.join(HERE, "dense_bed.toml")
BINARY = os.path.join(ROOT, "build", "graindrop")

def sh(cmd, **kw):
    return subprocess.run(cmd, check=True, capture_output=True, text=True, **kw)

def ensure_lammps():
    if shutil.which("lmp"):
        return
    print("LAMMPS not found: installing the Debian package 'lammps'", file=sys.stderr)
    sudo = [] if os.geteuid() == 0 else ["sudo"]
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    subprocess.run(sudo + ["apt-get", "install", "-y", "-qq", "--no-install-recommends", "lammps"], check=True, env=env)

def machine():
    return f"{provenance.cpu_model()}, {os.cpu_count()} hardware threads, {platform.system()} {platform.release()}"

def constants():
    # The scene's constants, and the LAMMPS damping rates that give the same restitution: gamma in 1/s,
    # grain-grain for m_eff = m/2, grain-wall for m_eff = m (graindrop keeps e, not gamma, against walls).
    e, k, d, rho, mu = 0.61, 500.0, 200e-6, 2500.0, 0.5
    m = rho * math.pi / 6 * d ** 3
    z = -math.log(e) / math.sqrt(math.pi ** 2 + math.log(e) ** 2)
    return dict(kn=k, kt=k, gn=2 * z * math.sqrt(k / (m / 2)), gnw=2 * z * math.sqrt(k / m), mu=mu)

def ours(threads, sets, steps, dt):
    out = tempfile.mkdtemp(prefix="graindrop_bench_")
    cmd = [BINARY, "run", SCENE, "--quiet", "--threads", str(threads), "--out", out,
           "--set", f"simulation.duration={steps * dt}"] + sum((["--set", s] for s in sets), [])
    sh(cmd)
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    shutil.rmtree(out)
    step_time = s["profile"]["pairs_s"] + s["profile"]["forces_s"] + s["profile"]["integration_s"]
    return dict(seconds=step_time, psps=s["grains"] * s["steps"] / step_time, grains=s["grains"], steps=s["steps"],
                mean_height=s["final"]["mean_height_m"], kinetic=s["final"]["kinetic_energy_J"],
                profile=s["profile"], command=" ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd))

def lammps(steps, dt, skin, c, mu=None):
    with tempfile.TemporaryDirectory() as work:
        args = ["lmp", "-in", os.path.join(HERE, "in.dense_bed"), "-log", "none", "-screen", "log.txt"]
        for k, v in dict(kn=c["kn"], kt=c["kt"], gn=c["gn"], gt=c["gn"], gnw=c["gnw"], gtw=c["gnw"],
                         mu=c["mu"] if mu is None else mu, skin=skin, dt=dt, steps=steps).items():
            args += ["-var", k, repr(v)]
        sh(args, cwd=work, env=dict(os.environ, OMP_NUM_THREADS="1"))
        text = open(os.path.join(work, "log.txt")).read()
    loop = float(re.search(r"Loop time of ([0-9.eE+-]+) on 1 procs for (\d+) steps with (\d+) atoms", text).group(1))
    r = re.search(r"RESULT atoms (\d+) zmean (\S+) ke (\S+) erot (\S+)", text)
    atoms = int(r.group(1))
    return dict(seconds=loop, psps=atoms * steps / loop, grains=atoms, mean_height=float(r.group(2)),
                kinetic=float(r.group(3)) + float(r.group(4)), command=" ".join(os.path.relpath(a, ROOT) if a.startswith(ROOT) else a for a in args))

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--steps", type=int, default=3000)
    a = ap.parse_args()
    if not os.path.exists(BINARY):
        sys.exit("build/graindrop is missing: run scripts/setup first")
    ensure_lammps()
    dt, skin = 2.06e-7, 40e-6
    c = constants()
    runs = {
        "graindrop, full model of the scene (friction), 1 thread": lambda: ours(1, [], a.steps, dt),
        "graindrop, full model of the scene (friction), 2 threads": lambda: ours(2, [], a.steps, dt),
        "graindrop, friction + cohesion 100 nN, 1 thread": lambda: ours(1, ["material.cohesion_force=100e-9"], a.steps, dt),
        "graindrop, no friction, no cohesion, 1 thread": lambda: ours(1, ["material.friction=0", "wall_material.friction=0"], a.steps, dt),
        "graindrop, integrator verlet_halfstep (LAMMPS's scheme), 1 thread": lambda: ours(1, ["simulation.integrator=verlet_halfstep"], a.steps, dt),
        "LAMMPS gran/hooke/history, 1 thread": lambda: lammps(a.steps, dt, skin, c),
    }
    samples = {k: [] for k in runs}
    for rep in range(a.repeat):
        for name, run in runs.items():
            t0 = time.time()
            samples[name].append(run())
            print(f"[{rep + 1}/{a.repeat}] {name}: {samples[name][-1]['psps'] / 1e6:.2f} M particle-steps/s "
                  f"({time.time() - t0:.1f} s)", file=sys.stderr)
    result = {}
    for name, s in samples.items():
        med = statistics.median(x["psps"] for x in s)
        result[name] = dict(particle_steps_per_s=med, all=[x["psps"] for x in s], seconds=[x["seconds"] for x in s],
                            mean_height_m=s[0]["mean_height"], kinetic_energy_J=s[0]["kinetic"],
                            grains=s[0]["grains"], command=s[0]["command"],
                            profile=s[0].get("profile"))
    L = result["LAMMPS gran/hooke/history, 1 thread"]
    one = result["graindrop, full model of the scene (friction), 1 thread"]
    two = result["graindrop, full model of the scene (friction), 2 threads"]
    bare = result["graindrop, no friction, no cohesion, 1 thread"]
    full = result["graindrop, friction + cohesion 100 nN, 1 thread"]
    half = result["graindrop, integrator verlet_halfstep (LAMMPS's scheme), 1 thread"]
    # Each ratio three ways: of the medians; of the best runs (this VM's speed swings by tens of per cent
    # between minutes, and the fastest run of each is the least disturbed); and the median over the
    # repetitions of the ratio within one repetition (runs a minute apart).
    pairs = {
        "graindrop 1 thread / LAMMPS 1 thread": (one, L),
        "graindrop verlet_halfstep (LAMMPS's own scheme) 1 thread / LAMMPS 1 thread": (half, L),
        "graindrop 2 threads / graindrop 1 thread": (two, one),
        "no friction, no cohesion / friction + cohesion (1 thread)": (bare, full),
        "no friction, no cohesion / friction (1 thread)": (bare, one),
    }
    ratios = {k: a_["particle_steps_per_s"] / b_["particle_steps_per_s"] for k, (a_, b_) in pairs.items()}
    best_ratios = {k: max(a_["all"]) / max(b_["all"]) for k, (a_, b_) in pairs.items()}
    paired_ratios = {k: statistics.median(x / y for x, y in zip(a_["all"], b_["all"])) for k, (a_, b_) in pairs.items()}
    check = {
        "mean height, graindrop verlet_halfstep vs LAMMPS (relative)": half["mean_height_m"] / L["mean_height_m"] - 1,
        "kinetic energy, graindrop verlet_halfstep vs LAMMPS (relative)": half["kinetic_energy_J"] / L["kinetic_energy_J"] - 1,
        "mean height, graindrop verlet vs LAMMPS (relative)": one["mean_height_m"] / L["mean_height_m"] - 1,
        "kinetic energy, graindrop verlet vs LAMMPS (relative)": one["kinetic_energy_J"] / L["kinetic_energy_J"] - 1,
    }
    commit = provenance.commit()
    doc = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), machine=machine(), commit=commit,
               command=" ".join(["bench/dense_bed/run.py"] + sys.argv[1:]), steps=a.steps, dt=dt, skin=skin,
               grains=one["grains"], repeat=a.repeat, runs=result, ratios=ratios, best_ratios=best_ratios,
               paired_ratios=paired_ratios, physics_check=check,
               lammps_version=sh(["lmp", "-h"]).stdout.splitlines()[1].strip() if shutil.which("lmp") else None)
    with open(os.path.join(HERE, "results.json"), "w") as f:
        json.dump(doc, f, indent=2)
    lines = [f"# Dense-bed benchmark results", "",
             f"Measured {doc['date']} on {doc['machine']} at commit {doc['commit']}, by `{doc['command']}` "
             f"({a.repeat} interleaved repetitions, medians; {one['grains']} grains, {a.steps} steps of {dt} s, skin {skin} m).", "",
             "| run | particle-steps/s (median) | range over the repetitions | wall time of the steps (s, median) |",
             "|---|---:|---:|---:|"]
    for name, r in result.items():
        lines.append(f"| {name} | {r['particle_steps_per_s'] / 1e6:.2f} M | {min(r['all']) / 1e6:.2f} - "
                     f"{max(r['all']) / 1e6:.2f} M | {statistics.median(r['seconds']):.2f} |")
    lines += ["", "| ratio | of the medians | of the best runs | median of the repetitions' ratios |", "|---|---:|---:|---:|"]
    lines += [f"| {k} | {v:.2f} | {best_ratios[k]:.2f} | {paired_ratios[k]:.2f} |" for k, v in ratios.items()]
    lines += ["", "Physics cross-check after the last step (graindrop against LAMMPS):", "", "| quantity | difference |", "|---|---:|"]
    lines += [f"| {k} | {v:+.2e} |" for k, v in check.items()]
    lines += ["", f"LAMMPS: {doc['lammps_version']}; commands: see results.json.", ""]
    with open(os.path.join(HERE, "results.md"), "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))

if __name__ == "__main__":
    main()
