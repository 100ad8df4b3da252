#!/usr/bin/env python3
"""Speed against error (issue "Speed against error, and numerical stability on hard cases").

    bench/speed_vs_error/run.py [--pairs 2000] [--quick] [--skip-scenes]

Binary collisions: batches of head-on pairs (the phase of the contact onset within a step spread uniformly over
the pairs), for each integrator (graindrop verlet and verlet_halfstep, and LAMMPS pair gran/hooke/history with
fix nve/sphere on identical collisions) and dt/t_c from 1/5 to 1/200, at e = 0.04, 0.61 and 1: the error of the
restitution against the analytic e, of the contact duration against t_c, of the peak overlap against the analytic
damped oscillator, and the energy drift per collision at e = 1, against the wall time per simulated contact and
per particle-step, measured in the same run.

Scene level: a settling dense bed and the small hopper stream at dt/t_c = 1/20, 1/50, 1/100: how far the final
bed height, the discharge rate and <C> in the stream move from the finest dt, against wall time.

Hard cases: the stability ctests, each criterion with its worst measured value, its limit and the margin.

Writes results.json, results.md and the plots (with Debian's python3-matplotlib) here.
"""
import argparse, csv, datetime, json, math, os, platform, re, shutil, subprocess, sys, tempfile, time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import provenance  # noqa: E402
BIN = os.path.join(ROOT, "build", "graindrop")
D, RHO, K = 200e-6, 2500.0, 500.0
M = RHO * math.pi / 6 * D ** 3
MEFF = M / 2
SPEED = 0.1  # m/s, approach speed


def zeta(e):
    if e >= 1.0:
        return 0.0
    l = math.log(e)
    return -l / math.sqrt(math.pi ** 2 + l * l)


def contact_time(e):
    w0 = math.sqrt(K / MEFF)
    return math.pi / (w0 * math.sqrt(1 - zeta(e) ** 2))


def peak_overlap(e, v=SPEED):
    w0 = math.sqrt(K / MEFF)
    g = 2 * zeta(e) * w0
    wd = math.sqrt(w0 * w0 - g * g / 4)
    t = math.atan2(2 * wd, g) / wd if g > 0 else math.pi / (2 * wd)
    return v / wd * math.exp(-g * t / 2) * math.sin(wd * t)


def pairs_layout(n, dt):
    """Pair k: grains at x0 and x0 + d + gap_k along x, gap so that contact begins a fraction (k+0.5)/n into a step."""
    side = int(math.ceil(math.sqrt(n)))
    out = []
    for k in range(n):
        x0, y0 = (k % side) * 1e-3, (k // side) * 1e-3
        gap = SPEED * dt * (10 + (k + 0.5) / n)
        out.append(((x0, y0, 0.0), (x0 + D + gap, y0, 0.0)))
    return out


def write_scene(path, e, dt, integrator, layout, duration, every):
    lines = ["[simulation]", f"duration = {duration!r}", f"dt = {dt!r}", "gravity = [0.0, 0.0, 0.0]",
             f'integrator = "{integrator}"', "max_dt_over_tc = 0.5", "skin = 20e-6",
             "[material]", f"density = {RHO}", f"diameter = {D}", f"kn = {K}", f"kt = {K}", f"restitution = {e}",
             "friction = 0.0", "cohesion_force = 0.0"]
    for a, b in layout:
        lines += ["[[grains]]", f"position = [{a[0]!r}, {a[1]!r}, {a[2]!r}]", f"velocity = [{SPEED / 2!r}, 0.0, 0.0]",
                  "[[grains]]", f"position = [{b[0]!r}, {b[1]!r}, {b[2]!r}]", f"velocity = [{-SPEED / 2!r}, 0.0, 0.0]"]
    lines += ["[output]", f"every = {every!r}", "trajectory = true", ""]
    open(path, "w").write("\n".join(lines))


def read_frames(path):
    frames = {}
    with open(path) as f:
        for r in csv.DictReader(f):
            frames.setdefault(int(r["step"]), {})[int(r["id"])] = (float(r["t"]), float(r["x"]), float(r["vx"]))
    return frames


def measure(frames, npairs, e):
    """Restitution per pair from the last frame; contact time and peak overlap when every step was written."""
    steps = sorted(frames)
    last = frames[steps[-1]]
    rest = []
    for k in range(npairs):
        a, b = last[2 * k], last[2 * k + 1]
        rest.append((b[2] - a[2]) / SPEED)
    tcs, peaks = [], []
    if len(steps) > 5:
        for k in range(npairs):
            prev, t_in, t_out, peak = None, None, None, 0.0
            for s in steps:
                fa, fb = frames[s][2 * k], frames[s][2 * k + 1]
                gap = fb[1] - fa[1] - D
                peak = max(peak, -gap)
                if prev is not None:
                    if prev[1] > 0 >= gap and t_in is None:
                        t_in = fa[0] - (fa[0] - prev[0]) * gap / (gap - prev[1])
                    if prev[1] < 0 <= gap and t_in is not None and t_out is None:
                        t_out = fa[0] - (fa[0] - prev[0]) * gap / (gap - prev[1])
                prev = (fa[0], gap)
            if t_in is not None and t_out is not None:
                tcs.append(t_out - t_in)
            peaks.append(peak)
    return rest, tcs, peaks


def graindrop_point(e, ratio, integrator, npairs, work):
    tc = contact_time(e)
    dt = tc * ratio
    duration = dt * 24 + 1.3 * tc
    # Timing and restitution: many pairs, first and last frames only.
    scene = os.path.join(work, "batch.toml")
    write_scene(scene, e, dt, integrator, pairs_layout(npairs, dt), duration, 0.0)
    out = os.path.join(work, "batch")
    subprocess.run([BIN, "run", scene, "--quiet", "--threads", "1", "--out", out], check=True)
    s = json.load(open(os.path.join(out, "summary.json")))
    seconds = s["profile"]["pairs_s"] + s["profile"]["forces_s"] + s["profile"]["integration_s"]
    rest, _, _ = measure(read_frames(os.path.join(out, "trajectory.csv")), npairs, e)
    # Contact time and peak overlap: 32 pairs, every step.
    write_scene(scene, e, dt, integrator, pairs_layout(32, dt), duration, dt)
    subprocess.run([BIN, "run", scene, "--quiet", "--threads", "1", "--out", out], check=True)
    _, tcs, peaks = measure(read_frames(os.path.join(out, "trajectory.csv")), 32, e)
    return summarise(e, rest, tcs, peaks, seconds, s["steps"], 2 * npairs, npairs)


def lammps_point(e, ratio, npairs, work):
    tc = contact_time(e)
    dt = tc * ratio
    steps = int(math.ceil((dt * 24 + 1.3 * tc) / dt))
    layout = pairs_layout(npairs, dt)
    side = int(math.ceil(math.sqrt(npairs)))
    with open(os.path.join(work, "collisions.data"), "w") as f:
        f.write("graindrop collision batch\n\n%d atoms\n1 atom types\n\n" % (2 * npairs))
        f.write("-0.001 %r xlo xhi\n-0.001 %r ylo yhi\n-0.001 0.001 zlo zhi\n\nAtoms # sphere\n\n" %
                ((side + 1) * 1e-3, (side + 1) * 1e-3))
        for k, (a, b) in enumerate(layout):
            f.write("%d 1 %r %r %r %r %r\n" % (2 * k + 1, D, RHO, *a))
            f.write("%d 1 %r %r %r %r %r\n" % (2 * k + 2, D, RHO, *b))
        f.write("\nVelocities\n\n")
        for k in range(npairs):
            f.write("%d %r 0 0 0 0 0\n%d %r 0 0 0 0 0\n" % (2 * k + 1, SPEED / 2, 2 * k + 2, -SPEED / 2))
    gn = 2 * zeta(e) * math.sqrt(K / MEFF)
    args = ["lmp", "-in", os.path.join(HERE, "in.collisions"), "-log", "none", "-screen", "log.txt",
            "-var", "kn", repr(K), "-var", "gn", repr(gn), "-var", "dt", repr(dt), "-var", "steps", str(steps),
            "-var", "skin", "20e-6"]
    subprocess.run(args, cwd=work, check=True, env=dict(os.environ, OMP_NUM_THREADS="1"))
    loop = float(re.search(r"Loop time of ([0-9.eE+-]+)", open(os.path.join(work, "log.txt")).read()).group(1))
    final = {}
    for line in open(os.path.join(work, "final.txt")).read().split("ITEM: ATOMS")[1].splitlines()[1:]:
        f = line.split()
        final[int(f[0]) - 1] = (0.0, float(f[1]), float(f[4]))
    rest = [(final[2 * k + 1][2] - final[2 * k][2]) / SPEED for k in range(npairs)]
    # Traced atoms 1..40: pairs 0..19, every step.
    frames, step = {}, -1
    blocks = open(os.path.join(work, "trace.txt")).read().split("ITEM: TIMESTEP")[1:]
    for blk in blocks:
        lines = blk.strip().splitlines()
        step = int(lines[0])
        rows = lines[lines.index(next(l for l in lines if l.startswith("ITEM: ATOMS"))) + 1:]
        frames[step] = {int(r.split()[0]) - 1: (step * dt, float(r.split()[1]), float(r.split()[4])) for r in rows}
    _, tcs, peaks = measure(frames, 20, e)
    return summarise(e, rest, tcs, peaks, loop, steps, 2 * npairs, npairs)


def summarise(e, rest, tcs, peaks, seconds, steps, grains, contacts):
    tc, peak = contact_time(e), peak_overlap(e)
    err = [abs(r / e - 1) for r in rest]
    out = dict(restitution_error_max=max(err), restitution_error_mean=sum(err) / len(err),
               contact_time_error_max=max(abs(t / tc - 1) for t in tcs) if tcs else None,
               peak_overlap_error_max=max(abs(p / peak - 1) for p in peaks) if peaks else None,
               seconds=seconds, seconds_per_contact=seconds / contacts, seconds_per_particle_step=seconds / (steps * grains))
    if e >= 1.0:
        out["energy_drift_per_collision"] = sum(r * r - 1 for r in rest) / len(rest)  # relative KE of the pair
    return out


# ---- Scene level ------------------------------------------------------------------------------------------

def contact_number_profile(trajectory, lc=100e-9, depth=(0.005, 0.010)):
    """Mean contact number of stream grains between two depths below the aperture, last frame (grid search)."""
    last, pts = None, []
    with open(trajectory) as f:
        rows = list(csv.DictReader(f))
    last = max(int(r["step"]) for r in rows)
    pts = [(float(r["x"]), float(r["y"]), float(r["z"])) for r in rows if int(r["step"]) == last]
    cell, grid = D + lc, {}
    for i, p in enumerate(pts):
        grid.setdefault(tuple(int(math.floor(c / cell)) for c in p), []).append(i)
    c = [0] * len(pts)
    for (cx, cy, cz), members in grid.items():
        for i in members:
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    for dz in (-1, 0, 1):
                        for j in grid.get((cx + dx, cy + dy, cz + dz), []):
                            if j > i and math.dist(pts[i], pts[j]) < D + lc:
                                c[i] += 1
                                c[j] += 1
    sel = [c[i] for i, p in enumerate(pts) if depth[0] < -p[2] < depth[1]]
    return sum(sel) / len(sel) if sel else float("nan"), len(sel)


def scene_level(work, quick):
    ratios = [1 / 20, 1 / 50, 1 / 100]
    results = {"settling_bed": [], "hopper_stream": []}
    bed = os.path.join(HERE, "settling_bed.toml")
    for r in ratios:
        out = os.path.join(work, f"bed_{round(1 / r)}")
        subprocess.run([BIN, "run", bed, "--quiet", "--threads", "1", "--out", out, "--set", f"simulation.dt_over_tc={r}"],
                       check=True)
        s = json.load(open(os.path.join(out, "summary.json")))
        results["settling_bed"].append(dict(dt_over_tc=r, mean_height_m=s["final"]["mean_height_m"],
                                            kinetic_energy_J=s["final"]["kinetic_energy_J"],
                                            seconds=s["profile"]["pairs_s"] + s["profile"]["forces_s"] + s["profile"]["integration_s"]))
    # The small hopper: settle once at t_c/50, then flow from that bed at each dt.
    scene = os.path.join(ROOT, "scenes", "stream_small.toml")
    settled = os.path.join(work, "hopper_settled")
    if not os.path.exists(os.path.join(settled, "checkpoint.bin")):
        subprocess.run([BIN, "run", scene, "--quiet", "--threads", "1", "--out", settled, "--set", "hopper.open_at=1.0",
                        "--set", "simulation.duration=0.04", "--set", "output.checkpoint_every=0.04"], check=True)
    flow = 0.02 if quick else 0.04
    for r in ratios:
        out = os.path.join(work, f"hopper_{round(1 / r)}")
        subprocess.run([BIN, "run", scene, "--quiet", "--threads", "1", "--out", out, "--set", f"simulation.dt_over_tc={r}",
                        "--set", f"simulation.duration={flow}", "--set", "hopper.open_at=0.0", "--set", "hopper.transient=0.01",
                        "--set", f"simulation.start_from=\"{os.path.join(settled, 'checkpoint.bin')}\"",
                        "--set", "output.checkpoint_every=0.0", "--set", "output.trajectory=true", "--set", f"output.every={flow}"],
                       check=True)
        s = json.load(open(os.path.join(out, "summary.json")))
        c, n = contact_number_profile(os.path.join(out, "trajectory.csv"))
        results["hopper_stream"].append(dict(dt_over_tc=r, flow_rate_kg_per_s=s["hopper"]["mass_flow_rate_kg_per_s"],
                                             vz0_m_per_s=s["hopper"]["aperture_velocity_vz0_m_per_s"],
                                             mean_contact_number_5_10mm=c, grains_5_10mm=n,
                                             seconds=s["profile"]["pairs_s"] + s["profile"]["forces_s"] + s["profile"]["integration_s"]))
    return results


def hard_cases(work):
    """The hard-case ctests, run with GRAINDROP_MARGINS: each criterion's worst measured value against its limit."""
    tests = os.path.join(ROOT, "build", "tests", "graindrop_tests")
    margins = os.path.join(work, "margins.jsonl")
    env = dict(os.environ, GRAINDROP_MARGINS=margins)
    spec = "[hard],[stability],[errors],[collision][analytic],[energy]"
    done = subprocess.run([tests, spec], cwd=work, env=env, capture_output=True, text=True)
    worst = {}
    for line in open(margins):
        r = json.loads(line)
        key = (r["case"], r["criterion"])
        if key not in worst or r["measured"] > worst[key]["measured"]:
            worst[key] = r
    return dict(passed=done.returncode == 0, command=f"GRAINDROP_MARGINS=FILE build/tests/graindrop_tests \"{spec}\"",
                rows=list(worst.values()))


# ---- Report -----------------------------------------------------------------------------------------------

def plot(results):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not found (Debian: python3-matplotlib): no plots", file=sys.stderr)
        return []
    files = []
    metrics = [("restitution_error_max", "restitution error (max over onset phases)"),
               ("contact_time_error_max", "contact time error"), ("peak_overlap_error_max", "peak overlap error")]
    for e in results["e"]:
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        for ax, (key, label) in zip(axes, metrics):
            for scheme, style in [("verlet", "o-"), ("verlet_halfstep", "s-"), ("lammps", "^--")]:
                pts = [p for p in results["points"] if p["e"] == e and p["scheme"] == scheme and p.get(key)]
                ax.loglog([p["seconds_per_contact"] * 1e6 for p in pts], [p[key] for p in pts], style, label=scheme)
            ax.set_xlabel("wall time per simulated contact (us)")
            ax.set_ylabel(label)
            ax.grid(True, which="both", alpha=0.3)
        axes[0].legend()
        fig.suptitle(f"work-precision, head-on collisions, e = {e} (dt/t_c from 1/5 to 1/200)")
        fig.tight_layout()
        name = f"work_precision_e{e}.png"
        fig.savefig(os.path.join(HERE, name), dpi=110)
        plt.close(fig)
        files.append(name)
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for scheme, style in [("verlet", "o-"), ("verlet_halfstep", "s-"), ("lammps", "^--")]:
        pts = [p for p in results["points"] if p["e"] == 1.0 and p["scheme"] == scheme]
        ax.loglog([p["seconds_per_particle_step"] * 1e9 for p in pts], [abs(p["energy_drift_per_collision"]) for p in pts],
                  style, label=scheme)
    ax.set_xlabel("wall time per particle-step (ns)")
    ax.set_ylabel("|energy drift| per collision (relative), e = 1")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "energy_drift.png"), dpi=110)
    plt.close(fig)
    files.append("energy_drift.png")
    return files


def recommend(results):
    """Largest dt/t_c (of those measured) where verlet's restitution error stays below 0.5 %."""
    rec = []
    for e in results["e"]:
        pts = sorted((p for p in results["points"] if p["e"] == e and p["scheme"] == "verlet"), key=lambda p: -p["dt_over_tc"])
        ok = [p for p in pts if p["restitution_error_max"] < 0.005 and (p["contact_time_error_max"] or 0) < 0.005]
        best = ok[0] if ok else pts[-1]
        rec.append(dict(e=e, dt_over_tc=best["dt_over_tc"], restitution_error=best["restitution_error_max"],
                        contact_time_error=best["contact_time_error_max"], peak_overlap_error=best["peak_overlap_error_max"]))
    return rec


def markdown(results, plots):
    L = ["# Speed against error", "",
         f"Measured {results['date']} on {results['machine']} at commit {results['commit']} by `{results['command']}`. Head-on collisions of "
         f"200 um glass grains (k_n = 500 N/m, approach speed {SPEED} m/s), {results['pairs']} pairs per batch with the "
         "onset spread over the step; errors are the largest over the pairs. Wall time per contact: the batch's "
         "step time divided by its contacts, graindrop and LAMMPS on one thread, in the same run.", ""]
    for e in results["e"]:
        L += [f"## e = {e}", "", "| dt/t_c | scheme | restitution error | contact time error | peak overlap error |"
              + (" energy drift / collision |" if e >= 1 else "") + " us per contact | ns per particle-step |",
              "|---:|---|---:|---:|---:|" + ("---:|" if e >= 1 else "") + "---:|---:|"]
        for p in sorted((p for p in results["points"] if p["e"] == e), key=lambda p: (-p["dt_over_tc"], p["scheme"])):
            fmt = lambda v: "—" if v is None else f"{v:.2e}"
            L.append(f"| 1/{round(1 / p['dt_over_tc'])} | {p['scheme']} | {fmt(p['restitution_error_max'])} | "
                     f"{fmt(p['contact_time_error_max'])} | {fmt(p['peak_overlap_error_max'])} |"
                     + (f" {p['energy_drift_per_collision']:+.2e} |" if e >= 1 else "")
                     + f" {p['seconds_per_contact'] * 1e6:.2f} | {p['seconds_per_particle_step'] * 1e9:.1f} |")
        L.append("")
    if "scene_level" in results:
        sl = results["scene_level"]
        L += ["## Scene level", "", "Settling dense bed (bench/speed_vs_error/settling_bed.toml): final mean height against the finest dt.", "",
              "| dt/t_c | mean height (m) | difference from t_c/100 | wall time (s) |", "|---:|---:|---:|---:|"]
        ref = sl["settling_bed"][-1]["mean_height_m"]
        for p in sl["settling_bed"]:
            L.append(f"| 1/{round(1 / p['dt_over_tc'])} | {p['mean_height_m']:.6e} | {p['mean_height_m'] / ref - 1:+.2e} | {p['seconds']:.1f} |")
        L += ["", "Small hopper stream (scenes/stream_small.toml, from one settled bed): discharge and <C> 5-10 mm below the aperture.", "",
              "| dt/t_c | W (g/s) | difference | v_z,0 (m/s) | <C> 5-10 mm | wall time (s) |", "|---:|---:|---:|---:|---:|---:|"]
        ref = sl["hopper_stream"][-1]["flow_rate_kg_per_s"]
        for p in sl["hopper_stream"]:
            L.append(f"| 1/{round(1 / p['dt_over_tc'])} | {p['flow_rate_kg_per_s'] * 1e3:.4f} | {p['flow_rate_kg_per_s'] / ref - 1:+.2e} | "
                     f"{-p['vz0_m_per_s']:.4f} | {p['mean_contact_number_5_10mm']:.3f} | {p['seconds']:.1f} |")
        L.append("")
    if "hard_cases" in results:
        h = results["hard_cases"]
        L += ["## Hard cases", "", f"Each row is a ctest's pass criterion (`{h['command']}`; all passed: "
              f"{'yes' if h['passed'] else 'NO'}), with the worst value measured over its repetitions and the margin "
              "(limit / measured; for counts that must be 0, 'holds').", "",
              "| case | criterion | measured | limit | margin |", "|---|---|---:|---:|---:|"]
        for r in sorted(h["rows"], key=lambda r: (r["case"], r["criterion"])):
            m, lim = r["measured"], r["limit"]
            margin = ("holds" if m <= lim else "FAILS") if lim == 0 else (f"{lim / m:.3g}x" if m > 0 else "exact")
            L.append(f"| {r['case']} | {r['criterion']} | {m:.3g} | {lim:.3g} | {margin} |")
        L.append("")
    L += ["## Recommended time step", "", "Largest dt/t_c measured at which `verlet` keeps the restitution and contact-time "
          "errors below 0.5 %:", "", "| e | dt/t_c | restitution error | contact time error | peak overlap error |", "|---:|---:|---:|---:|---:|"]
    for r in results["recommended"]:
        fmt = lambda v: "—" if v is None else f"{v:.1e}"
        L.append(f"| {r['e']} | 1/{round(1 / r['dt_over_tc'])} | {fmt(r['restitution_error'])} | {fmt(r['contact_time_error'])} | {fmt(r['peak_overlap_error'])} |")
    L += [""] + [f"![{p}]({p})" for p in plots] + [""]
    open(os.path.join(HERE, "results.md"), "w").write("\n".join(L))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=2000)
    ap.add_argument("--quick", action="store_true", help="fewer dt values and a shorter stream")
    ap.add_argument("--skip-scenes", action="store_true")
    a = ap.parse_args()
    if not os.path.exists(BIN):
        sys.exit("build/graindrop is missing: run scripts/setup")
    have_lammps = shutil.which("lmp") is not None
    ratios = [1 / 5, 1 / 7, 1 / 10, 1 / 14, 1 / 20, 1 / 30, 1 / 50, 1 / 70, 1 / 100, 1 / 140, 1 / 200]
    if a.quick:
        ratios = [1 / 5, 1 / 10, 1 / 20, 1 / 50, 1 / 100, 1 / 200]
    es = [0.04, 0.61, 1.0]
    model = provenance.cpu_model()
    commit = provenance.commit()
    results = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), commit=commit,
                   machine=f"{model}, {os.cpu_count()} cores",
                   command="bench/speed_vs_error/run.py " + " ".join(sys.argv[1:]), pairs=a.pairs, e=es, points=[],
                   lammps=have_lammps)
    work = tempfile.mkdtemp(prefix="graindrop_speed_error_")
    for e in es:
        for r in ratios:
            for scheme in ["verlet", "verlet_halfstep"] + (["lammps"] if have_lammps else []):
                t0 = time.time()
                p = lammps_point(e, r, a.pairs, work) if scheme == "lammps" else graindrop_point(e, r, scheme, a.pairs, work)
                p.update(e=e, dt_over_tc=r, scheme=scheme)
                results["points"].append(p)
                print(f"e = {e}, dt = t_c/{round(1 / r)}, {scheme}: restitution error {p['restitution_error_max']:.2e} "
                      f"({time.time() - t0:.1f} s)", file=sys.stderr)
    if not a.skip_scenes:
        results["scene_level"] = scene_level(work, a.quick)
    results["hard_cases"] = hard_cases(work)
    results["recommended"] = recommend(results)
    json.dump(results, open(os.path.join(HERE, "results.json"), "w"), indent=2)
    markdown(results, plot(results))
    shutil.rmtree(work)
    print(open(os.path.join(HERE, "results.md")).read())


if __name__ == "__main__":
    main()
