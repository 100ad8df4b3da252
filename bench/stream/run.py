#!/usr/bin/env python3
"""Cost of the paper's stream_200um run (issue "The hopper stream": performance).

    bench/stream/run.py [--checkpoint FILE] [--fill-summary FILE] [--window 0.002] [--repeat 3]

From a checkpoint of a developed stream (the stream reaching the sink 20 cm below the aperture), runs the same
window of simulated time two ways, each on one thread and on two, repeated and interleaved (medians reported:
timings on a shared VM swing by more than the differences measured here):
  full      the hopper and the whole stream;
  hopper    the same state with the sink raised to 1 mm below the aperture: the stream is deleted at once
            and only the dense hopper (and a 1 mm stub of stream) remains;
and derives the cost of a grain-step in the dense hopper and, from the difference, in the stream, per stage
(pair finding, forces, integration). The same with F_coh = 0 from the same checkpoint, on one thread and on two:
without cohesion the stream's clusters come apart within the window, so this is the cost of a dilute spray (on
one thread no split of the grains between the threads enters the difference).
Then projects the wall time of the paper's full run on 2 cores: filling and settling (from the fill run's
summary, when given), the 0.2 s the first grains need to fall 20 cm, and each further second of stream.
Last, a sweep of the skin references (one skin for all, speed-dependent skins, free-fall paths of several
windows) on the full stream.

Without --checkpoint it makes one (about two hours on one core):
    build/graindrop run scenes/stream_200um.toml --threads 2 --set simulation.duration=0.3 \
        --out bench/stream/work/develop
and uses bench/stream/work/develop/checkpoint.bin.

Writes results.json and results.md here.
"""
import argparse, datetime, json, os, statistics, subprocess, sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import provenance  # noqa: E402
BIN = os.path.join(ROOT, "build", "graindrop")
SCENE = os.path.join(ROOT, "scenes", "stream_200um.toml")
WORK = os.path.join(HERE, "work")


D = 200e-6  # m, the scene's grain diameter
SKIN = 0.2 * D  # the engine's default skin; given explicitly, as a checkpoint carries the skin it was made with
STAGES = ("pairs_s", "forces_s", "integration_s")
# (label, settings beyond the default: [simulation] key -> value, lengths in d, times in t_c)
SWEEP = (("one skin 0.2 d, no flight", dict(skin_max=0.0, flight_time=0.0)),
         ("speed skins 0.2 d to 1 d (10 t_c), no flight", dict(flight_time=0.0)),
         ("default: speed skins and flight 100 t_c", dict()),
         ("flight 50 t_c", dict(flight_time=50.0)),
         ("flight 200 t_c", dict(flight_time=200.0)),
         ("flight 100 t_c, one skin 0.2 d", dict(skin_max=0.0)))


def run(out, checkpoint, window, threads, extra=(), skin=SKIN):
    cmd = [BIN, "run", SCENE, "--quiet", "--out", out, "--threads", str(threads), "--set", f"simulation.skin={skin!r}",
           "--set", f"simulation.duration={window}", "--set", f"simulation.start_from=\"{checkpoint}\"",
           "--set", "output.checkpoint_every=0.0", "--set", "output.every=0.0", "--set", "hopper.transient=0.0"]
    cmd += list(extra)
    print(" ".join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd), file=sys.stderr)
    subprocess.run(cmd, check=True)
    return json.load(open(os.path.join(out, "summary.json")))


def row(case, threads, s):
    h, p, f = s["hopper"], s["profile"], s["final"]
    return dict(case=case, threads=threads, steps=s["steps"], wall_s=s["wall_time_s"],
                stage_s={k: p[k] for k in STAGES}, grains_end=s["grains"], grains_in_hopper=h["grains_in_hopper"],
                grains_in_stream=h["grains_in_stream"], particle_steps_per_s=s["particle_steps_per_s"],
                pair_updates=p["pair_updates"], active_contacts=f["active_contacts"],
                candidate_pairs=f["candidate_pairs"], flow_rate_kg_per_s=h["mass_flow_rate_kg_per_s"],
                vz0_m_per_s=h["aperture_velocity_vz0_m_per_s"],
                slab_velocity_m_per_s=h.get("aperture_slab_velocity_m_per_s"),
                force_cost=h.get("force_cost_ns_per_grain_step"))


def median_row(rows):
    """The repetitions of one run: medians of the times, the rest from the first (the physics is deterministic)."""
    m = dict(rows[0])
    m["wall_s"] = statistics.median(r["wall_s"] for r in rows)
    m["wall_s_range"] = [min(r["wall_s"] for r in rows), max(r["wall_s"] for r in rows)]
    m["stage_s"] = {k: statistics.median(r["stage_s"][k] for r in rows) for k in STAGES}
    m["particle_steps_per_s"] = statistics.median(r["particle_steps_per_s"] for r in rows)
    return m


def per_grain_step(full, hopper):
    """ns per grain-step: the hopper's from the hopper-only run, the stream's from the difference."""
    n_h, n_s, steps = hopper["grains_end"], full["grains_end"] - hopper["grains_end"], full["steps"]
    hop = {k: hopper["stage_s"][k] / (n_h * steps) * 1e9 for k in STAGES}
    stream = {k: (full["stage_s"][k] - hopper["stage_s"][k]) / (n_s * steps) * 1e9 for k in STAGES}
    hop["total"], stream["total"] = sum(hop.values()), sum(stream.values())
    contacts = dict(hopper_active=hopper["active_contacts"] / n_h, hopper_candidates=hopper["candidate_pairs"] / n_h,
                    stream_active=(full["active_contacts"] - hopper["active_contacts"]) / n_s,
                    stream_candidates=(full["candidate_pairs"] - hopper["candidate_pairs"]) / n_s)
    return dict(hopper_ns=hop, stream_ns=stream, stream_over_hopper=stream["total"] / hop["total"], hopper_grains=n_h,
                stream_grains=n_s, per_grain=contacts,
                # the steps' time (the three stages), without loading the checkpoint
                wall_s_per_simulated_s=sum(full["stage_s"].values()) / (steps * full["dt"]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", default=os.path.join(WORK, "develop", "checkpoint.bin"))
    ap.add_argument("--fill-summary", default=None, help="summary.json of the fill-and-settle run, for the projection")
    ap.add_argument("--window", type=float, default=0.002, help="s of simulated time per measurement")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved repetitions of the cost runs")
    ap.add_argument("--sweep-window", type=float, default=0.002, help="s of simulated time per skin of the sweep")
    a = ap.parse_args()
    os.makedirs(WORK, exist_ok=True)
    if not os.path.exists(a.checkpoint):
        out = os.path.dirname(a.checkpoint)
        subprocess.run([BIN, "run", SCENE, "--threads", "2", "--set", "simulation.duration=0.3", "--out", out], check=True)
        a.fill_summary = a.fill_summary or os.path.join(out, "summary.json")
    sink = ("--set", "hopper.sink_depth=0.001")
    dry = ("--set", "material.cohesion_force=0.0")
    # Each variant (threads, cohesion) as a full run and its hopper-only run, back to back in this order.
    pairs, cases = {}, {}
    for threads, cohesion in ((1, True), (2, True), (2, False), (1, False)):
        extra, key, label = ((), "", "") if cohesion else (dry, "dry_", ", F_coh = 0")
        full, hopper = f"{key}full_{threads}", f"{key}hopper_{threads}"
        cases[full], cases[hopper] = ("full" + label, threads, extra), ("hopper" + label, threads, extra + sink)
        pairs[f"{threads}{label}"] = (full, hopper)
    reps = {k: [] for k in cases}
    dt = tc = None
    for _ in range(a.repeat):
        for k, (case, threads, extra) in cases.items():
            s = run(os.path.join(WORK, k), a.checkpoint, a.window, threads, extra)
            reps[k].append(row(case, threads, s))
            dt, tc = s["dt"], s["contact_time_s"]
    rows = {k: dict(median_row(v), dt=dt) for k, v in reps.items()}
    costs = {t: per_grain_step(rows[f], rows[h]) for t, (f, h) in pairs.items()}
    # The same ratio within each repetition (a full run and its hopper-only run, back to back): the VM's speed
    # swings between minutes, and the medians of the two runs may come from different swings.
    for t, (f, h) in pairs.items():
        own = [per_grain_step(dict(x, dt=dt), dict(y, dt=dt))["stream_over_hopper"] for x, y in zip(reps[f], reps[h])]
        costs[t]["stream_over_hopper_by_repetition"] = own
    # Within one run (summary.json -> hopper.force_cost_ns_per_grain_step): each block's force-pass time shared
    # among its grains above and below the aperture; no difference of two runs, so no swing between them.
    within = {}
    for t, (f, _) in pairs.items():
        c = [x["force_cost"] for x in reps[f] if x.get("force_cost")]
        if c:
            within[t] = {k: [x[k] for x in c] for k in ("hopper", "stream", "stream_over_hopper")}
            # By depth below the aperture (stream_by_depth): each bin's cost over the same run's hopper grain.
            bins = [b for b in c[0].get("stream_by_depth", {})]
            within[t]["by_depth"] = {b: [x["stream_by_depth"][b]["ns"] / x["hopper"] for x in c] for b in bins}
    sweep = []
    for label, sets in SWEEP:
        extra = []
        for key, value in sets.items():
            extra += ["--set", f"simulation.{key}={value * (D if key.startswith('skin') else tc)!r}"]
        s0 = run(os.path.join(WORK, "sweep"), a.checkpoint, a.sweep_window, 2, extra)
        p, m = s0["profile"], s0["model"]
        sweep.append(dict(label=label, skin_max_m=m["skin_max_m"], skin_time_s=m["skin_time_s"],
                          flight_time_s=m.get("flight_time_s"), wall_s=s0["wall_time_s"], steps=s0["steps"],
                          pairs_s=p["pairs_s"], forces_s=p["forces_s"], integration_s=p["integration_s"],
                          pair_updates=p["pair_updates"], aabb_updates=p["aabb_updates"],
                          candidate_pairs=s0["final"]["candidate_pairs"],
                          grains_in_flight=s0["final"].get("grains_in_flight")))
    fill = json.load(open(a.fill_summary)) if a.fill_summary and os.path.exists(a.fill_summary) else None
    two = costs["2"]
    projection = dict(develop_s=0.2 * two["wall_s_per_simulated_s"], per_stream_second_s=two["wall_s_per_simulated_s"])
    if fill:
        # The fill ran at its own thread count; scale it to 2 threads by the full stream's own 1 -> 2 speed-up.
        # Its wall time to the opening as it measured it (opened_at_wall_s), else (older summaries) the run's
        # mean wall time per simulated second, which misses how differently filling and streaming cost.
        speedup = costs["1"]["wall_s_per_simulated_s"] / two["wall_s_per_simulated_s"]
        h = fill["hopper"]
        measured = h.get("opened_at_wall_s") is not None
        wall = h["opened_at_wall_s"] if measured else fill["wall_time_s"] * h["opened_at_s"] / fill["simulated_time"]
        projection.update(fill_simulated_s=h["opened_at_s"], fill_threads=fill["threads"], fill_measured=measured,
                          fill_wall_s=wall / (speedup if fill["threads"] == 1 else 1.0))
    doc = dict(date=datetime.datetime.now().isoformat(timespec="seconds"), machine=provenance.machine(),
               commit=provenance.commit(), command=" ".join(["bench/stream/run.py"] + sys.argv[1:]),
               checkpoint=os.path.relpath(a.checkpoint, ROOT), window_s=a.window, repeat=a.repeat, skin_m=SKIN,
               runs=rows, cost=costs, within_run_force_cost=within, projection=projection, skin_sweep=sweep,
               sweep_window_s=a.sweep_window)
    json.dump(doc, open(os.path.join(HERE, "results.json"), "w"), indent=2)
    f1 = rows["full_1"]
    L = ["# Cost of the stream_200um run", "",
         f"Measured {doc['date']} on {doc['machine']} at commit {doc['commit']} by `{doc['command']}`: "
         f"{a.window * 1e3:g} ms of simulated time (dt = t_c/50, {f1['steps']} steps) from a developed stream "
         f"(`{doc['checkpoint']}`), e = 0.61, F_coh = 300 nN, the default skin references (0.2 d at rest, up to 1 d "
         f"for fast grains, free-fall paths of 100 t_c for falling ones); medians of {a.repeat} interleaved "
         f"repetitions.",
         "", "| run | threads | grains (hopper + stream) | particle-steps/s | wall time (s), median (range) |",
         "|---|---:|---:|---:|---:|"]
    for r in rows.values():
        L.append(f"| {r['case']} | {r['threads']} | {r['grains_in_hopper']} + {r['grains_in_stream']} | "
                 f"{r['particle_steps_per_s'] / 1e6:.2f} M | {r['wall_s']:.1f} ({r['wall_s_range'][0]:.1f} - "
                 f"{r['wall_s_range'][1]:.1f}) |")
    L += ["", "Cost per grain-step in ns, by stage (the stream's from the difference of the full and hopper-only "
          "runs), and contacts per grain at the end of the window (active: in touch or inside the cohesive shell):", "",
          "| threads | hopper: pairs + forces + integration | stream: pairs + forces + integration | stream / hopper "
          "| stream / hopper within each repetition: median (range) "
          "| active contacts per grain, hopper / stream | candidates per grain, hopper / stream |",
          "|---|---:|---:|---:|---:|---:|---:|"]
    for t, c in costs.items():
        h, s_ = c["hopper_ns"], c["stream_ns"]
        g, own = c["per_grain"], c["stream_over_hopper_by_repetition"]
        L.append(f"| {t} | {h['pairs_s']:.1f} + {h['forces_s']:.1f} + {h['integration_s']:.1f} = {h['total']:.1f} | "
                 f"{s_['pairs_s']:.1f} + {s_['forces_s']:.1f} + {s_['integration_s']:.1f} = {s_['total']:.1f} | "
                 f"{c['stream_over_hopper']:.2f} | {statistics.median(own):.2f} ({min(own):.2f} - {max(own):.2f}) | "
                 f"{g['hopper_active']:.2f} / {g['stream_active']:.2f} | "
                 f"{g['hopper_candidates']:.2f} / {g['stream_candidates']:.2f} |")
    if within:
        L += ["", "The force pass within each full run (`summary.json` -> `hopper.force_cost_ns_per_grain_step`): each "
              "block's time (one thread's) shared among its grains above and below the aperture plane, every "
              "8th step, so that no difference of two runs enters; ns per grain-step, medians (range) over the "
              "repetitions:", "",
              "| threads | hopper | stream | stream / hopper |", "|---|---:|---:|---:|"]
        cell = lambda v, fmt: f"{statistics.median(v):{fmt}} ({min(v):{fmt}} - {max(v):{fmt}})"
        for t, w in within.items():
            L.append(f"| {t} | {cell(w['hopper'], '.1f')} | {cell(w['stream'], '.1f')} | "
                     f"{cell(w['stream_over_hopper'], '.2f')} |")
        bins = next((list(w["by_depth"]) for w in within.values() if w.get("by_depth")), [])
        if bins:
            L += ["", "The stream's by depth below the aperture plane (`stream_by_depth`; each grain takes its block's "
                  "mean, and the first bin shares the block across the plane with hopper grains), over the same "
                  "run's hopper grain, medians (range):", "",
                  "| threads | " + " | ".join(b.replace("_to_", " to ").replace("_mm", " mm").replace("_", " ")
                                           for b in bins) + " |",
                  "|---|" + "---:|" * len(bins)]
            for t, w in within.items():
                if w.get("by_depth"):
                    L.append(f"| {t} | " + " | ".join(cell(w["by_depth"][b], ".2f") for b in bins) + " |")
    L += ["", f"At the aperture: v_z,0 = {-f1['vz0_m_per_s']:.3f} m/s over the grains as they cross (flux-weighted), "
          + (f"{-f1['slab_velocity_m_per_s']:.3f} m/s over the grains in the aperture's slab (number-weighted); "
             if f1.get("slab_velocity_m_per_s") is not None else "")
          + f"the paper: v_z,0 ~ 0.10 m/s. Mass flow rate {f1['flow_rate_kg_per_s'] * 1e3:.3f} g/s.", "",
          "## Projected wall time of the paper's full run, on 2 cores", "",
          "From the full stream's time per step on 2 threads (its three stages; output adds little at the paper's "
          "0.2 ms sampling).", "",
          "| part | simulated (s) | wall time |", "|---|---:|---:|"]
    p = projection
    if "fill_wall_s" in p:
        how = "its wall time to the opening" if p.get("fill_measured") else "its mean rate, not measured to the opening"
        L.append(f"| fill and settle (from the fill run, {how}, {p['fill_threads']} thread(s), scaled to 2) | "
                 f"{p['fill_simulated_s']:.3f} | {p['fill_wall_s'] / 60:.0f} min |")
    L += [f"| first grains fall to 20 cm | 0.2 | {p['develop_s'] / 60:.0f} min |",
          f"| each further second of steady stream | 1.0 | {p['per_stream_second_s'] / 3600:.1f} h |", "",
          "## Skins", "", f"The full stream on 2 threads, {a.sweep_window * 1e3:g} ms of simulated time each, one run "
          "per setting (single runs: differences below ~10 % are within this VM's noise):", "",
          "| skin references | pair updates | AABBs set | candidate pairs | grains in flight | pairs (s) | forces (s) "
          "| integration (s) | wall time (s) |",
          "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in sweep:
        L.append(f"| {r['label']} | {r['pair_updates']} | {r['aabb_updates']} | {r['candidate_pairs']} | "
                 f"{r['grains_in_flight']} | {r['pairs_s']:.1f} | {r['forces_s']:.1f} | {r['integration_s']:.1f} | "
                 f"{r['wall_s']:.1f} |")
    L.append("")
    open(os.path.join(HERE, "results.md"), "w").write("\n".join(L))
    print("\n".join(L))


if __name__ == "__main__":
    main()
