#!/usr/bin/env python3
"""Plot the coupled grain stability map (scripts/grain_stability.py --json) as
docs/img/grain_stability.png: one panel per JSON file (e.g. before and after a change),
exchange interval against the sample (seed), water viscosity or grain density, stable or
not (the packing of --sample packing, or the free grain of --sample free, moving or spinning).

    python3 scripts/plot_grain_stability.py OUT.png LABEL=FILE.json [LABEL=FILE.json ...]

A FILE may list several JSON files joined by '+'.
"""
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def rows_of(spec):
    rows = []
    for path in spec.split("+"):
        with open(path) as f:
            rows += json.load(f)
    return rows


def limits(rows, key):
    """The longest interval (LBM steps) lbmdem's check allows for each free-grain row (the
    grain of grain_stability.py --sample free: R = 50 um, water 1000 kg/m^3)."""
    try:
        from lbmdem.coupling import largest_stable_interval
    except ImportError:  # lbmdem not installed: no limits drawn
        return {}
    out = {}
    for r in rows:
        if r.get("sample") != "free" or "dem_steps_per_exchange" not in r:
            continue
        dt = r["dem_dt_s"] * r["dem_steps_per_exchange"] / r["exchange_steps"]
        radius = 50e-6
        m = 2600.0 * r["density_scale"] * 4.0 / 3.0 * math.pi * radius ** 3
        inertia = 0.4 * m * radius ** 2 * r["inertia_scale"]
        out[key(r)] = max(largest_stable_interval(m, inertia, radius, 1000.0, r["water_viscosity"]) / dt, 0.7)
    return out


def main():
    out, panels = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:]]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 3.6), squeeze=False, sharex=True, sharey=True)
    def key(r):
        return (r.get("sample", "packing"), r.get("spin", False), r.get("water_viscosity", 1.33333e-5), r.get("seed", 1),
                r.get("density_scale", 1.0), r.get("inertia_scale", 1.0))
    labels = sorted({key(r) for _, spec in panels for r in rows_of(spec)})
    ypos = {k: i for i, k in enumerate(labels)}
    for ax, (title, spec) in zip(axes[0], panels, strict=True):
        for r in rows_of(spec):
            k = key(r)
            ok = r["stable"]
            ax.scatter(r["exchange_steps"], ypos[k], marker="o" if ok else "x", s=60,
                       color="tab:green" if ok else "tab:red", zorder=3)
        for k, steps in limits(rows_of(spec), key).items():
            ax.plot([steps, steps], [ypos[k] - 0.3, ypos[k] + 0.3], color="k", lw=1.5, zorder=2)
        ax.set_xscale("log")
        ticks = [1, 2, 5, 10, 20, 50, 100, 200, 400, 1600]
        ax.set_xticks(ticks)
        ax.set_xticklabels([str(t) for t in ticks])
        ax.set_xlabel("LBM steps per exchange")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].set_yticks(range(len(labels)))
    def name(sample, spin, v, s, d, j):
        head = f"free grain{' spinning' if spin else ''}, nu {v:.2g}" if sample == "free" else f"packing, nu {v:.2g}, seed {s}"
        return head + (f", rho x{d:g}, I x{d * j:g}" if d != 1 or j != 1 else "")
    axes[0][0].set_yticklabels([name(*k) for k in labels], fontsize=8)
    fig.suptitle("packing: the 30-grain default sample from the water box; free: one grain set moving in still water; "
                 "stable (o) or not (x) within the run;\n|: the longest interval lbmdem's check allows (gain 1.3; "
                 "at the left edge: none)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
