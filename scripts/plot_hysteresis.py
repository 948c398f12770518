"""Plots of a hysteresis run: the paper's Figures 3, 4 and 5 from hysteresis.csv.

    python3 scripts/plot_hysteresis.py out/hysteresis/hysteresis.csv [OUT_DIR]

fig3_suction.png   suction s (kPa) against Sr, drying and wetting (paper Fig. 3)
fig4_pcap.png      mean capillary stress p_cap (kPa) against Sr, eq. 11 and the grain-force form (Fig. 4)
fig5_topology.png  (a) water clusters and (b) air bubbles against Sr (Fig. 5)
fig6_sizes.png     (a) each water cluster's share of the water and (b) the bubbles' share of
                   the air against Sr, from the server's components.csv beside the CSV
Arrows show the direction of each branch. The starting point belongs to both branches.
"""

import csv
import math
import os
import sys


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    out = {"drying": [], "wetting": []}
    for r in rows:
        phase = r["phase"]
        if phase == "start":
            out["drying"].append(r)
        else:
            if phase == "wetting" and not out["wetting"] and out["drying"]:
                out["wetting"].append(out["drying"][-1])  # the branch starts where drying ended
            out[phase].append(r)
    return out


def _series(rows, key):
    xs, ys = [], []
    for r in rows:
        if not r.get(key):
            continue  # a column older runs did not write
        x, y = float(r["saturation"]), float(r[key])
        if math.isfinite(x) and math.isfinite(y):
            xs.append(100 * x)
            ys.append(y)
    return xs, ys


def _branch(ax, rows, key, colour, label, style="-o"):
    xs, ys = _series(rows, key)
    if not xs:
        return
    ax.plot(xs, ys, style, color=colour, label=label, markersize=4)
    if len(xs) >= 2:
        k = len(xs) // 2
        ax.annotate("", xy=(xs[k], ys[k]), xytext=(xs[k - 1], ys[k - 1]),
                    arrowprops=dict(arrowstyle="->", color=colour, lw=2))


def plot(csv_path, out_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    b = read(csv_path)
    colours = {"drying": "tab:red", "wetting": "tab:blue"}
    names = {"drying": "drying (evaporation)", "wetting": "wetting (condensation)"}

    fig, ax = plt.subplots(figsize=(5, 4))
    for ph in ("drying", "wetting"):
        _branch(ax, b[ph], "suction_kpa", colours[ph], names[ph])
    ax.set_xlabel("degree of saturation $S_r$ [%]")
    ax.set_ylabel("suction $s$ [kPa]")
    ax.set_title("Fig. 3: suction (paper eq. 10)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig3_suction.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5, 4))
    for ph in ("drying", "wetting"):
        _branch(ax, b[ph], "p_cap_kpa", colours[ph], names[ph] + ", eq. 11")
        _branch(ax, b[ph], "p_cap_grain_kpa", colours[ph], "grain-force form", style="--x")
    ax.set_xlabel("degree of saturation $S_r$ [%]")
    ax.set_ylabel("mean capillary stress $p^{cap}$ [kPa]")
    ax.set_title("Fig. 4: mean capillary stress (eqs. 11-12)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig4_pcap.png"), dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ax, key, title in ((axes[0], "clusters", "(a) water clusters"), (axes[1], "bubbles", "(b) air bubbles")):
        for ph in ("drying", "wetting"):
            _branch(ax, b[ph], key, colours[ph], names[ph])
        ax.set_xlabel("degree of saturation $S_r$ [%]")
        ax.set_ylabel("number")
        ax.set_title(title)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 5: topology of the water and the air")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig5_topology.png"), dpi=120)
    plt.close(fig)

    components = os.path.join(os.path.dirname(os.path.abspath(csv_path)), "components.csv")
    if os.path.exists(components):
        plot_sizes(b, components, out_dir, plt, colours, names)


def cluster_shares(components_path, rows):
    """(Sr %, share of the water) for every counted water cluster of each row's analysis:
    the last analysis in components.csv at or before the row's LBM step."""
    by_step = {}
    with open(components_path, newline="") as f:
        for r in csv.DictReader(f):
            if r["kind"] == "water" and r["counted"] == "1":
                by_step.setdefault(int(r["step"]), []).append(float(r["volume_m3"]))
    steps = sorted(by_step)
    xs, ys = [], []
    for r in rows:
        at = [s for s in steps if s <= int(r["lbm_steps"])]
        if not at:
            continue
        vols = by_step[at[-1]]
        total = sum(vols)
        for v in vols:
            xs.append(100 * float(r["saturation"]))
            ys.append(v / total)
    return xs, ys


def plot_sizes(b, components_path, out_dir, plt, colours, names):
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for ph in ("drying", "wetting"):
        xs, ys = cluster_shares(components_path, b[ph])
        axes[0].plot(xs, ys, "o" if ph == "drying" else "x", color=colours[ph], label=names[ph], markersize=4, alpha=0.7)
        _branch(axes[1], b[ph], "bubble_air_share", colours[ph], names[ph])
    axes[0].set_yscale("log")
    axes[0].set_ylabel("share of the water in one cluster")
    axes[0].set_title("(a) water cluster sizes")
    axes[1].set_ylabel("bubbles' share of the air volume")
    axes[1].set_title("(b) air trapped in bubbles")
    for ax in axes:
        ax.set_xlabel("degree of saturation $S_r$ [%]")
        ax.legend(fontsize=8)
    fig.suptitle("Sizes of the water clusters and of the trapped air")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "fig6_sizes.png"), dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    plot(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else os.path.dirname(os.path.abspath(sys.argv[1])))
