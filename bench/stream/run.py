#!/usr/bin/env python3
"""Cost of the paper's stream_200um run (issue "The hopper stream": performance).

    bench/stream/run.py [--checkpoint FILE] [--window 0.005]

From a checkpoint of a developed stream (the stream reaching the sink 20 cm below the aperture), runs the same
window of simulated time three ways, each on one thread and on two:
  full      the hopper and the whole stream;
  hopper    the same state with the sink raised to 1 mm below the aperture: the stream is deleted at once
            and only the dense hopper (and a 1 mm stub of stream) remains;
and derives the cost of a grain-step in the dense hopper and, from the difference, in the dilute stream.
Then projects the wall time of the paper's full run on 2 cores: filling and settling (from the fill run's
summary, when given), the 0.2 s the first grains need to fall 20 cm, and each further second of stream.

Without --checkpoint it makes one (about two hours on one core):
    build/graindrop run scenes/stream_200um.toml --threads 2 --set simulation.duration=0.3 \
        --out bench/stream/work/develop
and uses bench/stream/work/develop/checkpoint.bin.

Writes results.json and results.md here.
"""
import argparse, datetime, json, os, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import provenance  # noqa: E402
BIN = os.path.join(ROOT, "build", "graindrop")
SCENE = os.path.join(ROOT, "scenes", "stream_200um.toml")
WORK = os.path.join(HERE, "work")


D = 200e-6  # m, the scene's grain diameter
SKIN = 0.2 * D  # the engine's default skin; given explicitly, as a checkpoint carries the skin it was made with


def run(out, checkpoint, window, threads, extra=(), skin=SKIN):
    cmd = [BIN, "run", SCENE, "--quiet", "--out", out, "--threads", str(threads), "--set", f"simulation.skin={skin!r}",
           "--set", f"simulation.duration={window}", "--set", f"simulation.start_from=\"{checkpoint}\"",
           "--set", "output.checkpoint_every=0.0", "--set", "output.every=0.0", "--set", "hopper.transient=0.0"]
    cmd += list(extra)
    print(" ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
    subprocess.run(cmd, check=True)
    return json.load(open(os.path.join(out, "summary.json")))


def stage_seconds(s):
    p = s["profile"]
    return p["pairs_s"] + p["forces_s"] + p["integration_s"]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", default=os.path.join(WORK, "develop", "checkpoint.bin"))
    ap.add_argument("--fill-summary", default=None, help="summary.json of the fill-and-settle run, for the projection")
    ap.add_argument("--window", type=float, default=0.005, help="s of simulated time per measurement")
    ap.add_argument("--sweep-window", type=float, default=0.002, help="s of simulated time per skin of the sweep")
    a = ap.parse_args()
    os.makedirs(WORK, exist_ok=True)
    if not os.path.exists(a.checkpoint):
        out = os.path.dirname(a.checkpoint)
        subprocess.run([BIN, "run", SCENE, "--threads", "2", "--set", "simulation.duration=0.3", "--out", out], check=True)
        a.fill_summary = a.fill_summary or os.path.join(out, "summary.json")
    rows = {}
    for threads in (1, 2):
        for case, extra in (("full", ()), ("hopper", ("--set", "hopper.sink_depth=0.001"))):
            s = run(os.path.join(WORK, f"{case}_{threads}"), a.checkpoint, a.window, threads, extra)
            h = s["hopper"]
            rows[f"{case}_{threads}"] = dict(
                case=case, threads=threads, steps=s["steps"], wall_s=s["wall_time_s"], stage_s=stage_seconds(s),
                grains_end=s["grains"], grains_in_hopper=h["grains_in_hopper"], grains_in_stream=h["grains_in_stream"],
                particle_steps_per_s=s["particle_steps_per_s"], profile=s["profile"],
                flow_rate_kg_per_s=h["mass_flow_rate_kg_per_s"], vz0_m_per_s=h["aperture_velocity_vz0_m_per_s"],
                slab_velocity_m_per_s=h.get("aperture_slab_velocity_m_per_s"))
    # The skin's trade-off on the full stream, 2 threads: fewer pair updates against more candidate pairs.
    sweep = []
    for f in (0.1, 0.2, 0.3, 0.5):
        s = run(os.path.join(WORK, f"skin_{f}"), a.checkpoint, a.sweep_window, 2, skin=f * D)
        p = s["profile"]
        sweep.append(dict(skin_over_d=f, wall_s=s["wall_time_s"], steps=s["steps"], pairs_s=p["pairs_s"],
                          forces_s=p["forces_s"], integration_s=p["integration_s"], pair_updates=p["pair_updates"]))
    # Per grain-step: the hopper's from the hopper-only run, the stream's from the difference.
    costs = {}
    for threads in (1, 2):
        f, hp = rows[f"full_{threads}"], rows[f"hopper_{threads}"]
        per_step_full, per_step_hopper = f["wall_s"] / f["steps"], hp["wall_s"] / hp["steps"]
        n_hopper = hp["grains_end"]
        n_stream = f["grains_end"] - hp["grains_end"]
        hopper_ns = per_step_hopper / n_hopper * 1e9
        stream_ns = (per_step_full - per_step_hopper) / n_stream * 1e9 if n_stream > 0 else float("nan")
        costs[threads] = dict(hopper_ns_per_grain_step=hopper_ns, stream_ns_per_grain_step=stream_ns,
                              stream_over_hopper=stream_ns / hopper_ns, stream_grains=n_stream, hopper_grains=n_hopper,
                              wall_s_per_simulated_s=f["wall_s"] / a.window)
    fill = json.load(open(a.fill_summary)) if a.fill_summary and os.path.exists(a.fill_summary) else None
    two = costs[2]
    projection = dict(develop_s=0.2 * two["wall_s_per_simulated_s"], per_stream_second_s=two["wall_s_per_simulated_s"])
    if fill:
        # The fill ran at its own thread count; scale it to 2 threads by the full stream's own 1 -> 2 speed-up.
        speedup = costs[1]["wall_s_per_simulated_s"] / two["wall_s_per_simulated_s"]
        projection.update(fill_simulated_s=fill["hopper"]["opened_at_s"], fill_threads=fill["threads"],
                          fill_wall_s=fill["wall_time_s"] * fill["hopper"]["opened_at_s"] / fill["simulated_time"]
                          / (speedup if fill["threads"] == 1 else 1.0))
    commit = provenance.commit()
    doc = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), machine=provenance.machine(), commit=commit,
               command="bench/stream/run.py " + " ".join(sys.argv[1:]), checkpoint=os.path.relpath(a.checkpoint, ROOT),
               window_s=a.window, skin_m=SKIN, runs=rows, cost=costs, projection=projection, skin_sweep=sweep,
               sweep_window_s=a.sweep_window)
    json.dump(doc, open(os.path.join(HERE, "results.json"), "w"), indent=2)
    f1, f2 = rows["full_1"], rows["full_2"]
    L = ["# Cost of the stream_200um run", "",
         f"Measured {doc['date']} on {doc['machine']} at commit {doc['commit']} by `{doc['command']}`: {a.window * 1e3:.0f} ms of simulated time "
         f"(dt = t_c/50, {f1['steps']} steps) from a developed stream (`{doc['checkpoint']}`), e = 0.61, F_coh = 300 nN, "
         f"skin {SKIN / D:.1f} d (the default).",
         "", "| run | threads | grains (hopper + stream) | particle-steps/s | wall time (s) |", "|---|---:|---:|---:|---:|"]
    for k in ("full_1", "hopper_1", "full_2", "hopper_2"):
        r = rows[k]
        L.append(f"| {r['case']} | {r['threads']} | {r['grains_in_hopper']} + {r['grains_in_stream']} | "
                 f"{r['particle_steps_per_s'] / 1e6:.2f} M | {r['wall_s']:.1f} |")
    L += ["", "Cost per grain-step (the stream's from the difference of the two runs):", "",
          "| threads | dense hopper (ns) | dilute stream (ns) | stream / hopper |", "|---:|---:|---:|---:|"]
    for t in (1, 2):
        c = costs[t]
        L.append(f"| {t} | {c['hopper_ns_per_grain_step']:.1f} | {c['stream_ns_per_grain_step']:.1f} | "
                 f"{c['stream_over_hopper']:.2f} |")
    L += ["", f"At the aperture: v_z,0 = {-f1['vz0_m_per_s']:.3f} m/s over the grains as they cross (flux-weighted), "
          + (f"{-f1['slab_velocity_m_per_s']:.3f} m/s over the grains in the aperture's slab (number-weighted); "
             if f1.get("slab_velocity_m_per_s") is not None else "")
          + f"the paper: v_z,0 ~ 0.10 m/s. Mass flow rate {f1['flow_rate_kg_per_s'] * 1e3:.3f} g/s.", "",
          "## Projected wall time of the paper's full run, on 2 cores", "",
          "| part | simulated (s) | wall time |", "|---|---:|---:|"]
    p = projection
    if "fill_wall_s" in p:
        L.append(f"| fill and settle (from the fill run, {p['fill_threads']} thread(s), scaled to 2) | "
                 f"{p['fill_simulated_s']:.3f} | {p['fill_wall_s'] / 60:.0f} min |")
    L += [f"| first grains fall to 20 cm | 0.2 | {p['develop_s'] / 60:.0f} min |",
          f"| each further second of steady stream | 1.0 | {p['per_stream_second_s'] / 3600:.1f} h |", "",
          "## Skin", "", f"The full stream on 2 threads, {a.sweep_window * 1e3:.0f} ms of simulated time per skin:", "",
          "| skin / d | pair updates | pairs (s) | forces (s) | integration (s) | wall time (s) |",
          "|---:|---:|---:|---:|---:|---:|"]
    for r in sweep:
        L.append(f"| {r['skin_over_d']:.1f} | {r['pair_updates']} | {r['pairs_s']:.1f} | {r['forces_s']:.1f} | "
                 f"{r['integration_s']:.1f} | {r['wall_s']:.1f} |")
    L.append("")
    open(os.path.join(HERE, "results.md"), "w").write("\n".join(L))
    print("\n".join(L))


if __name__ == "__main__":
    main()
