#!/usr/bin/env python3
"""Plots of `graindrop analyze` (one per paper figure the data allows), from the CSV files of RUN/analysis:

    fig2_droplets.png             droplet height against width, and the aspect-ratio histogram (paper Fig. 2)
    fig5_velocity_deviation.png   <(dv)^2>, its radial and axial parts, and the free-fall fit (paper Fig. 5)
    fig6_contacts_networks.png    <C(z)>/<C_0> and <N(z)> below the aperture (paper Fig. 6)
    fig3_separations.png          dz(t) and dv(t) of adjacent droplets (paper Fig. 3), when there are any

    plot_analysis.py RUN/analysis
"""
import csv, json, math, os, sys

try:
    import matplotlib
except ImportError:
    print("plot_analysis.py: python3-matplotlib is not installed (Debian package python3-matplotlib)", file=sys.stderr)
    sys.exit(3)  # graindrop analyze names the package

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def shown(value, spec, scale=1.0):
    """A value of analysis.json in a title: formatted, or "n/a" where the run could not give it (null)."""
    return "n/a" if value is None else format(value * scale, spec)


def read(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def main(directory):
    meta = json.load(open(os.path.join(directory, "analysis.json")))
    # Fig. 6: contact number and network size.
    c, n = read(os.path.join(directory, "contact_profile.csv")), read(os.path.join(directory, "network_profile.csv"))
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    pts = [r for r in c if r["depth_m"] > 0 and r["samples"] >= 20]
    ax[0].plot([r["depth_m"] * 100 for r in pts], [r["normalised_by_C0"] for r in pts], "o-", ms=3)
    ax[0].set_xlabel("z (cm below the aperture)")
    ax[0].set_ylabel("<C(z)> / <C_0>")
    ax[0].set_title(f"contact number (C_0 = {shown(meta['contact_number_C0'], '.2f')}); regime: {meta['regime']}")
    pts = [r for r in n if r["depth_m"] > 0 and r["samples"] >= 20]
    ax[1].semilogy([r["depth_m"] * 100 for r in pts], [r["mean_network_size"] for r in pts], "s-", ms=3)
    ax[1].set_xlabel("z (cm below the aperture)")
    ax[1].set_ylabel("<N(z)>")
    ax[1].set_title("network size")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "fig6_contacts_networks.png"), dpi=110)
    plt.close(fig)
    # Fig. 5: velocity deviations.
    d = [r for r in read(os.path.join(directory, "deviation_profile.csv")) if r["samples"] >= 10]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    for a, key, label in zip(ax, ["dv2_total_m2_s2", "dv2_radial_m2_s2", "dv2_axial_m2_s2"],
                             ["<(dv)^2>", "<(dv_r)^2>", "<(dv_z)^2>"]):
        a.loglog([r["depth_m"] * 1e3 for r in d if r["depth_m"] > 0], [r[key] for r in d if r["depth_m"] > 0], ".", ms=3,
                 label="below the aperture")
        a.set_xlabel("z (mm below the aperture)")
        a.set_ylabel(label + " (m^2/s^2)")
        a.grid(True, which="both", alpha=0.3)
    fit = [r for r in d if r["depth_m"] > 0 and not math.isnan(r["axial_free_fall_fit_m2_s2"])]
    if fit:
        ax[2].loglog([r["depth_m"] * 1e3 for r in fit], [r["axial_free_fall_fit_m2_s2"] for r in fit], "k--",
                     label=f"free fall, dz = {shown(meta['axial_fit_neighbourhood_dz_m'], '.0f', 1e6)} um")
        ax[2].legend()
    fig.tight_layout()
    fig.savefig(os.path.join(directory, "fig5_velocity_deviation.png"), dpi=110)
    plt.close(fig)
    # Fig. 2: droplets.
    dr = read(os.path.join(directory, "droplets.csv"))
    if dr:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        ax[0].plot([r["width_m"] * 1e3 for r in dr], [r["height_m"] * 1e3 for r in dr], "o", ms=3)
        ax[0].set_xlabel("w_d (mm)")
        ax[0].set_ylabel("lambda_d (mm)")
        ax[0].grid(True, alpha=0.3)
        ax[1].hist([r["aspect_ratio"] for r in dr], bins=[0.5 * k for k in range(13)])
        ax[1].set_xlabel("lambda_d / w_d")
        ax[1].set_ylabel("droplets")
        fig.suptitle(f"{len(dr)} droplets of at least 30 grains")
        fig.tight_layout()
        fig.savefig(os.path.join(directory, "fig2_droplets.png"), dpi=110)
        plt.close(fig)
    # Fig. 3: separations.
    tr = read(os.path.join(directory, "separation_tracks.csv"))
    if tr:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
        for p in sorted({int(r["pair"]) for r in tr})[:8]:
            rows = [r for r in tr if int(r["pair"]) == p]
            ax[0].plot([r["t_s"] * 1e3 for r in rows], [r["dz_m"] * 1e3 for r in rows], "-")
            ax[1].plot([r["t_s"] * 1e3 for r in rows], [r["dv_m_per_s"] * 100 for r in rows], "-")
        ax[0].set_xlabel("t (ms; 0: the pair's centre at the aperture)")
        ax[0].set_ylabel("dz (mm)")
        ax[1].set_xlabel("t (ms)")
        ax[1].set_ylabel("dv (cm/s)")
        for a in ax:
            a.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(os.path.join(directory, "fig3_separations.png"), dpi=110)
        plt.close(fig)


if __name__ == "__main__":
    main(sys.argv[1])
