#!/usr/bin/env python3
"""Hopper discharge validation (issue "The hopper stream").

    validation/hopper/run.py [--threads 1] [--flow 0.1] [--seeds 11,12,13,14,15]

1. Fills and settles the plugged hopper of beverloo.toml once per seed (checkpoint), into
   renders/validation_hopper/seed_<seed>/settled.
2. Opens apertures D_0 = 1.2 ... 2.4 mm from each settled bed and measures the mass flow rate W and the
   mean axial velocity v_z,0 of the grains crossing the aperture: the run's own means (summary.json) after a
   transient (--transient, 30 ms, the scene's hopper.transient: the flow through the widest aperture ramps up
   for about that long).
3. Fits the Beverloo law W = C rho_b sqrt(g) (D_0 - k d)^(5/2) (rho_b: the settled bed's bulk density, measured),
   reporting C and k (literature: C ~ 0.58, k ~ 1.5), for each fill and for the fills' mean rates, whose
   fill-to-fill scatter gives W's error (one fill's spells see only that bed's packing at the aperture).
4. If a long stream_200um run exists (--stream DIR, with trajectory.csv), compares its mean
   axial velocity below the aperture with free fall v_z(z) = v_z0 sqrt(1 + 2 g z / v_z0^2) (paper eq. 1).
   Such a run (bench/stream's develop run of 0.3 s took 2,972 s on 2 cores at 76b6bdb):
       build/graindrop run scenes/stream_200um.toml --threads 2 --set simulation.duration=0.3 \
           --set output.trajectory=true --set output.every=0.01 --out renders/stream_200um_flow
   or, from a developed stream's checkpoint (bench/stream's develop run), its last 20 ms alone:
       build/graindrop run scenes/stream_200um.toml --threads 2 --set simulation.duration=0.02 \
           --set simulation.start_from='"bench/stream/work/develop/checkpoint.bin"' \
           --set output.trajectory=true --set output.every=0.01 --set output.checkpoint_every=0.0 \
           --out renders/stream_200um_flow
   The aperture's statistics (v_z,0) then come from the checkpoint's whole history (from the opening plus
   the transient on).
Writes results.json and results.md here, and beverloo.png and free_fall.png with Debian's python3-matplotlib.
"""
import argparse, csv, datetime, json, math, os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import provenance  # noqa: E402
BIN = os.path.join(ROOT, "build", "graindrop")
SCENE = os.path.join(HERE, "beverloo.toml")
WORK = os.path.join(ROOT, "renders", "validation_hopper")
APERTURES = [1.2e-3, 1.5e-3, 1.8e-3, 2.1e-3, 2.4e-3]
D, RHO, G = 200e-6, 2500.0, 9.81
M = RHO * math.pi / 6 * D ** 3  # kg, a grain

def beverloo(C, k, rho_b, d0):
    """W = C rho_b sqrt(g) (D_0 - k d)^(5/2), kg/s."""
    return C * rho_b * math.sqrt(G) * (d0 - k * D) ** 2.5

def free_fall_speed(v0, z):
    """Paper eq. 1: v_z(z) = v_z,0 sqrt(1 + 2 g z / v_z,0^2), m/s, at depth z below the aperture."""
    return v0 * math.sqrt(1 + 2 * G * z / v0 ** 2)

def run(args, out):
    cmd = [BIN, "run", SCENE, "--quiet", "--out", out] + args
    print(" ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
    subprocess.run(cmd, check=True)

def bulk_density(trajectory):
    # Grains of the settled bed (z > 0, inside the hopper), over the bed's volume up to its mean top layer.
    with open(trajectory) as f:
        rows = list(csv.DictReader(f))
    last = max(int(r["step"]) for r in rows)
    zs = sorted(float(r["z"]) for r in rows if int(r["step"]) == last and float(r["z"]) > 0)
    top = sum(zs[-200:]) / 200 + D / 2  # the mean height of the top grains
    radius = 3.0e-3
    return len(zs) * M / (math.pi * radius ** 2 * top), len(zs), top

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", default="1")
    ap.add_argument("--flow", type=float, default=0.1, help="s of flow per aperture")
    ap.add_argument("--transient", type=float, default=0.03, help="s after the opening left out of the means")
    ap.add_argument("--seeds", default="11,12,13,14,15",
                    help="comma-separated simulation.seed of the fills: one settled bed per seed, every aperture "
                         "opened from each")
    ap.add_argument("--stream", default=os.path.join(ROOT, "renders", "stream_200um_flow"),
                    help="output directory of a long stream_200um run with trajectory.csv (free-fall check)")
    a = ap.parse_args()
    fills = [discharge(a, int(seed)) for seed in a.seeds.split(",")]
    result = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), command="validation/hopper/run.py",
                  commit=provenance.commit(), machine=provenance.machine() + f", --threads {a.threads}",
                  scene="validation/hopper/beverloo.toml", flow_s=a.flow, transient_s=a.transient, fills=fills,
                  ensemble=ensemble(fills))
    # Free fall below the aperture, from the long stream_200um run if present.
    fall = os.path.join(a.stream, "trajectory.csv")
    if os.path.exists(fall):
        result["free_fall"] = free_fall(fall, os.path.join(a.stream, "summary.json"))
        result["free_fall"]["run"] = os.path.relpath(a.stream, ROOT)
    result["plots"] = plot(result)
    json.dump(result, open(os.path.join(HERE, "results.json"), "w"), indent=2)
    write_markdown(result)

def discharge(a, seed):
    """One fill (simulation.seed = seed), settled once, then every aperture opened from its checkpoint: the
    bed's bulk density, each aperture's W (with its standard error) and v_z,0, and the Beverloo fit."""
    work = os.path.join(WORK, f"seed_{seed}")
    settled = os.path.join(work, "settled")
    if not os.path.exists(os.path.join(settled, "checkpoint.bin")):
        run(["--threads", a.threads, "--set", f"simulation.seed={seed}", "--set", "output.trajectory=true",
             "--set", "output.every=0.05"], settled)
    rho_b, n_bed, height = bulk_density(os.path.join(settled, "trajectory.csv"))
    rows = []
    for d0 in APERTURES:
        out = os.path.join(work, f"aperture_{d0 * 1e3:.1f}mm")
        if not os.path.exists(os.path.join(out, "summary.json")):
            run(["--threads", a.threads, "--set", f"simulation.duration={a.flow}",
                 "--set", f"simulation.start_from=\"{os.path.join(settled, 'checkpoint.bin')}\"",
                 "--set", f"hopper.aperture={d0}", "--set", "hopper.open_at=0.0", "--set", f"hopper.transient={a.transient}",
                 "--set", "output.checkpoint_every=0.0"], out)
        s = json.load(open(os.path.join(out, "summary.json")))
        h = s["hopper"]
        rows.append(dict(aperture_m=d0, flow_rate_kg_per_s=h["mass_flow_rate_kg_per_s"],
                         flow_rate_error_kg_per_s=flow_rate_error(os.path.join(out, "stream.csv"), h),
                         vz0_m_per_s=h["aperture_velocity_vz0_m_per_s"], crossings=h["aperture_crossings"],
                         wall_time_s=s["wall_time_s"]))
    fit = beverloo_fit(rows, rho_b, [r["flow_rate_error_kg_per_s"] for r in rows])
    with_curves(rows, rho_b, fit)
    return dict(seed=seed, bulk_density_kg_m3=rho_b, settled_grains=n_bed, bed_height_m=height, apertures=rows,
                **fit)

def ensemble(fills):
    """The fills together: per aperture the mean W over the fills and its standard error from their scatter
    (fill to fill: the bed's packing near the aperture, which one fill's spells do not sample), the Beverloo
    fit of those means, and the spread of the fills' own C and k."""
    n = len(fills)
    sd = lambda xs: spread(xs) if n > 1 else None  # noqa: E731 (no spread from one fill)
    rho_b = sum(f["bulk_density_kg_m3"] for f in fills) / n
    rows = []
    for i, d0 in enumerate(APERTURES):
        W = [f["apertures"][i]["flow_rate_kg_per_s"] for f in fills]
        v = [f["apertures"][i]["vz0_m_per_s"] for f in fills]
        mW = sum(W) / n
        rows.append(dict(aperture_m=d0, flow_rate_kg_per_s=mW, vz0_m_per_s=sum(v) / n,
                         flow_rate_error_kg_per_s=sd(W) / math.sqrt(n) if n > 1 else None,
                         fill_scatter=sd(W) / mW if n > 1 else None,
                         crossings=sum(f["apertures"][i]["crossings"] for f in fills)))
    errors = [r["flow_rate_error_kg_per_s"] for r in rows] if n > 1 else None
    fit = beverloo_fit(rows, rho_b, errors)
    with_curves(rows, rho_b, fit)
    Cs, ks = [f["beverloo_C"] for f in fills], [f["beverloo_k"] for f in fills]
    return dict(fills=n, bulk_density_kg_m3=rho_b, bulk_density_spread_kg_m3=sd([f["bulk_density_kg_m3"] for f in fills]),
                apertures=rows, fills_C_spread=sd(Cs), fills_k_spread=sd(ks), **fit)

def spread(xs):
    """Sample standard deviation."""
    m = sum(xs) / len(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))

def with_curves(rows, rho_b, fit):
    for r in rows:
        r["beverloo_fit_kg_per_s"] = beverloo(fit["beverloo_C"], fit["beverloo_k"], rho_b, r["aperture_m"])
        r["beverloo_literature_kg_per_s"] = beverloo(0.58, 1.5, rho_b, r["aperture_m"])

BLOCKS = 6  # the averaged flow split into this many equal spells for the flow rate's standard error

def flow_rate_error(series, hopper):
    """Standard error (kg/s) of a run's mean mass flow rate (summary.json's hopper, averaged from
    averaged_after_s on): the scatter of the rates of BLOCKS equal spells of stream.csv's cumulative crossings
    over that span, over sqrt(BLOCKS)."""
    with open(series) as f:
        rows = [(float(r["t_s"]), int(r["crossed"])) for r in csv.DictReader(f)
                if float(r["t_s"]) >= hopper["averaged_after_s"]]
    edges = [rows[round(i * (len(rows) - 1) / BLOCKS)] for i in range(BLOCKS + 1)]
    rates = [(b[1] - a[1]) * M / (b[0] - a[0]) for a, b in zip(edges, edges[1:])]
    W = hopper["mass_flow_rate_kg_per_s"]
    return math.sqrt(sum((r - W) ** 2 for r in rates) / (BLOCKS - 1) / BLOCKS)

def beverloo_fit(rows, rho_b, errors):
    """C, k and their standard errors for W = C rho_b sqrt(g) (D0 - k d)^(5/2), as the least-squares straight
    line W^(2/5) = a (D0 - k d), a = (C rho_b sqrt g)^(2/5), unweighted: the errors come from the points' scatter
    about the line (residual variance over n - 2 degrees of freedom), which the few spells or fills behind each
    W's own error estimate too roughly to weight by. Also chi^2 per degree of freedom with `errors` (each W's
    standard error; sigma of W^(2/5) = 0.4 W^(2/5) sigma_W / W; None: not computed): above 1, the points
    scatter about the Beverloo form more than their errors say."""
    xs = [r["aperture_m"] for r in rows]
    ys = [r["flow_rate_kg_per_s"] ** 0.4 for r in rows]
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
    intercept = my - slope * mx
    res = [y - intercept - slope * x for x, y in zip(xs, ys)]
    var = sum(e * e for e in res) / (n - 2)
    var_s, var_b, cov = var / sxx, var * (1 / n + mx * mx / sxx), -mx * var / sxx
    k = -intercept / (slope * D)
    C = slope ** 2.5 / (rho_b * math.sqrt(G))
    dk_db, dk_ds = -1 / (slope * D), intercept / (slope ** 2 * D)
    k_err = math.sqrt(dk_db ** 2 * var_b + dk_ds ** 2 * var_s + 2 * dk_db * dk_ds * cov)
    chi2 = None
    if errors:
        sig = [0.4 * y * e / r["flow_rate_kg_per_s"] for y, e, r in zip(ys, errors, rows)]
        chi2 = sum((e / s) ** 2 for e, s in zip(res, sig)) / (n - 2)
    return dict(beverloo_C=C, beverloo_k=k, beverloo_C_error=2.5 * C * math.sqrt(var_s) / slope,
                beverloo_k_error=k_err, beverloo_chi2_per_dof=chi2)

def free_fall(trajectory, summary):
    run = json.load(open(summary))
    hop = run["hopper"]
    vz0 = -hop["aperture_velocity_vz0_m_per_s"]  # flux-weighted
    slab = -hop["aperture_slab_velocity_m_per_s"] if hop.get("aperture_slab_velocity_m_per_s") else None
    with open(trajectory) as f:
        rows = list(csv.DictReader(f))
    last = max(int(r["step"]) for r in rows)
    bins = {}
    for r in rows:
        if int(r["step"]) != last: continue
        z = -float(r["z"])
        if z <= 0: continue
        b = int(z / 5e-3)
        bins.setdefault(b, []).append(-float(r["vz"]))
    out = []
    for b in sorted(bins):
        if len(bins[b]) < 20: continue
        z = (b + 0.5) * 5e-3
        out.append(dict(depth_m=z, grains=len(bins[b]), mean_vz_m_per_s=sum(bins[b]) / len(bins[b]),
                        free_fall_m_per_s=free_fall_speed(vz0, z),
                        free_fall_slab_m_per_s=free_fall_speed(slab, z) if slab else None))
    # A run resumed from a checkpoint (fewer steps than its step index) ran only its last steps * dt itself.
    return dict(vz0_m_per_s=vz0, slab_velocity_m_per_s=slab, bins=out, simulated_s=run["simulated_time"],
                opened_at_s=hop["opened_at_s"], this_run_s=run["steps"] * run["dt"],
                resumed=run["steps"] < run["step_index"])

def plot(r):
    """beverloo.png: W against D_0, each fill's rates, their mean with its error, the fit and the literature's
    constants; free_fall.png (with a stream run): the mean v_z below the aperture against eq. 1. Returns the
    files written (none without Debian's python3-matplotlib)."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not found (Debian: python3-matplotlib): no plots", file=sys.stderr)
        return []
    e = r["ensemble"]
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for f in r["fills"]:
        ax.plot([a["aperture_m"] / D for a in f["apertures"]], [a["flow_rate_kg_per_s"] * 1e3 for a in f["apertures"]],
                ".", alpha=0.6, label=f"fill, seed {f['seed']}")
    ax.errorbar([a["aperture_m"] / D for a in e["apertures"]], [a["flow_rate_kg_per_s"] * 1e3 for a in e["apertures"]],
                yerr=[(a["flow_rate_error_kg_per_s"] or 0.0) * 1e3 for a in e["apertures"]], fmt="ko", capsize=3,
                label="mean of the fills")
    xs = [APERTURES[0] + (APERTURES[-1] - APERTURES[0]) * i / 100 for i in range(101)]
    for C, k, style, label in [(e["beverloo_C"], e["beverloo_k"], "k-", f"fit: C = {e['beverloo_C']:.3f}, k = {e['beverloo_k']:.2f}"),
                               (0.58, 1.5, "k--", "C = 0.58, k = 1.5")]:
        ax.plot([x / D for x in xs], [beverloo(C, k, e["bulk_density_kg_m3"], x) * 1e3 for x in xs], style, lw=1,
                label=label)
    files = []

    def finish(fig, ax, xlabel, ylabel, title, name):
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(HERE, name), dpi=110)
        plt.close(fig)
        files.append(name)
    finish(fig, ax, "D_0 / d", "mass flow rate W (g/s)", "Beverloo: W = C rho_b sqrt(g) (D_0 - k d)^(5/2)",
           "beverloo.png")
    if "free_fall" in r:
        f = r["free_fall"]
        fig, ax = plt.subplots(figsize=(6, 4.2))
        ax.plot([b["depth_m"] * 1e2 for b in f["bins"]], [b["mean_vz_m_per_s"] for b in f["bins"]], "ko", ms=3,
                label="mean v_z in 5 mm bins")
        zs = [i * 2e-3 for i in range(101)]
        v0 = f["vz0_m_per_s"]
        ax.plot([z * 1e2 for z in zs], [free_fall_speed(v0, z) for z in zs], "k-", lw=1,
                label=f"eq. 1, v_z,0 = {v0:.3f} m/s")
        finish(fig, ax, "depth below the aperture z (cm)", "v_z (m/s)", "free fall below the aperture (stream_200um)",
               "free_fall.png")
    return files

def write_markdown(r):
    e = r["ensemble"]
    L = ["# Hopper discharge validation", "",
         f"Measured {r['date']} on {r['machine']} by `{r['command']}` at commit {r['commit']} (it reuses finished runs "
         f"in renders/validation_hopper/; {r['scene']}: 200 um grains, e = 0.61, "
         f"mu = 0.5, no cohesion, D_H = 6 mm, N_hop = 12,000; {e['fills']} fills (simulation.seed "
         + ", ".join(str(f["seed"]) for f in r["fills"]) + "), each settled plugged, and every aperture opened "
         f"from each settled bed: {r['flow_s'] * 1e3:.0f} ms of flow, the first {r['transient_s'] * 1e3:.0f} ms "
         "left out of W and v_z,0).", ""]
    L += ["## The fills together", "",
          f"Bulk density of the settled beds rho_b = {e['bulk_density_kg_m3']:.0f} kg/m^3"
          + (f" (fill to fill ± {e['bulk_density_spread_kg_m3']:.0f})" if e["bulk_density_spread_kg_m3"] else "")
          + ". W: the mean over the fills and its standard error from their scatter; the fill-to-fill scatter "
          "(standard deviation over the mean) beside it.", "",
          "| D_0 (mm) | D_0/d | W (g/s) | fill-to-fill scatter | Beverloo fit (g/s) | C = 0.58, k = 1.5 (g/s) "
          "| v_z,0 (m/s) | crossings |",
          "|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for a in e["apertures"]:
        err = f" ± {a['flow_rate_error_kg_per_s'] * 1e3:.3f}" if a["flow_rate_error_kg_per_s"] else ""
        sc = f"{a['fill_scatter'] * 100:.1f} %" if a["fill_scatter"] is not None else "—"
        L.append(f"| {a['aperture_m'] * 1e3:.1f} | {a['aperture_m'] / D:.1f} | {a['flow_rate_kg_per_s'] * 1e3:.3f}{err} "
                 f"| {sc} | {a['beverloo_fit_kg_per_s'] * 1e3:.3f} | {a['beverloo_literature_kg_per_s'] * 1e3:.3f} | "
                 f"{-a['vz0_m_per_s']:.3f} | {a['crossings']} |")
    L += ["", f"Beverloo fit of the mean rates, W = C rho_b sqrt(g) (D_0 - k d)^(5/2), least squares on W^(2/5): "
          f"**C = {e['beverloo_C']:.3f} ± {e['beverloo_C_error']:.3f}, k = {e['beverloo_k']:.2f} ± "
          f"{e['beverloo_k_error']:.2f}** (standard errors from the points' scatter about the fit"
          + (f"; with the fill-to-fill errors of W, chi^2 per degree of freedom {e['beverloo_chi2_per_dof']:.1f}"
             if e["beverloo_chi2_per_dof"] is not None else "")
          + (f"; the fills' own fits scatter by ± {e['fills_C_spread']:.3f} in C and ± {e['fills_k_spread']:.2f} in k"
             if e["fills_C_spread"] is not None else "")
          + "; literature: C ~ 0.58, k ~ 1.5).", ""]
    L += ["## Each fill", "",
          "W ± its standard error from the scatter of "
          f"{BLOCKS} equal spells of that run's averaged flow.", "",
          "| seed | rho_b (kg/m^3) | " + " | ".join(f"W at {d * 1e3:.1f} mm (g/s)" for d in APERTURES)
          + " | C | k | chi^2/dof (spells' errors) |",
          "|---:|---:|" + "---:|" * len(APERTURES) + "---:|---:|---:|"]
    for f in r["fills"]:
        L.append(f"| {f['seed']} | {f['bulk_density_kg_m3']:.0f} | "
                 + " | ".join(f"{a['flow_rate_kg_per_s'] * 1e3:.3f} ± {a['flow_rate_error_kg_per_s'] * 1e3:.3f}"
                              for a in f["apertures"])
                 + f" | {f['beverloo_C']:.3f} ± {f['beverloo_C_error']:.3f} | {f['beverloo_k']:.2f} ± "
                 f"{f['beverloo_k_error']:.2f} | {f['beverloo_chi2_per_dof']:.1f} |")
    L.append("")
    if "free_fall" in r:
        f = r["free_fall"]
        L += ["## Free fall below the aperture (stream_200um)", "",
              f"A stream_200um run of {f['simulated_s']:.2f} s (aperture open since {f['opened_at_s'] * 1e3:.0f} ms"
              + (f"; its last {f['this_run_s'] * 1e3:.0f} ms resumed from a checkpoint, in `{f['run']}`"
                 if f.get("resumed") else "")
              + "; its summary.json and the last frame of its trajectory.csv): v_z,0 = "
              f"{f['vz0_m_per_s']:.3f} m/s over the grains as they cross the aperture (flux-weighted)"
              + (f", {f['slab_velocity_m_per_s']:.3f} m/s over the grains in the aperture's slab (number-weighted)"
                 if f["slab_velocity_m_per_s"] else "")
              + "; paper: ~0.10 m/s for d = 200 um, D_0 = 3 mm. Mean v_z of the grains in 5 mm bins against paper "
              "eq. 1, v_z(z) = v_z,0 sqrt(1 + 2 g z / v_z,0^2):", ""]
        slab = bool(f["slab_velocity_m_per_s"])
        L += ["| depth (mm) | grains | mean v_z (m/s) | eq. 1, flux-weighted v_z,0 (m/s) | ratio |"
              + (" eq. 1, slab v_z,0 (m/s) | ratio |" if slab else ""),
              "|---:|---:|---:|---:|---:|" + ("---:|---:|" if slab else "")]
        for b in f["bins"]:
            row = (f"| {b['depth_m'] * 1e3:.1f} | {b['grains']} | {b['mean_vz_m_per_s']:.3f} | "
                   f"{b['free_fall_m_per_s']:.3f} | {b['mean_vz_m_per_s'] / b['free_fall_m_per_s']:.3f} |")
            if slab:
                row += (f" {b['free_fall_slab_m_per_s']:.3f} | "
                        f"{b['mean_vz_m_per_s'] / b['free_fall_slab_m_per_s']:.3f} |")
            L.append(row)
        L.append("")
    for name in r.get("plots", []):
        L += [f"![{name}]({name})", ""]
    open(os.path.join(HERE, "results.md"), "w").write("\n".join(L))
    print("\n".join(L))

if __name__ == "__main__":
    main()
