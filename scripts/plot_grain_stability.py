#!/usr/bin/env python3
"""Plot the coupled grain stability map (scripts/grain_stability.py --json) as
docs/img/grain_stability.png: one panel per JSON file (e.g. before and after a change),
exchange interval against the sample (seed) or water viscosity, stable or not.

    python3 scripts/plot_grain_stability.py OUT.png LABEL=FILE.json [LABEL=FILE.json ...]

A FILE may list several JSON files joined by '+'.
"""
import json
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


def main():
    out, panels = sys.argv[1], [a.split("=", 1) for a in sys.argv[2:]]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 3.6), squeeze=False, sharex=True, sharey=True)
    labels = sorted({(r.get("water_viscosity", 1.33333e-5), r.get("seed", 1), r.get("density_scale", 1.0),
                      r.get("inertia_scale", 1.0)) for _, spec in panels for r in rows_of(spec)})
    ypos = {k: i for i, k in enumerate(labels)}
    for ax, (title, spec) in zip(axes[0], panels, strict=True):
        for r in rows_of(spec):
            k = (r.get("water_viscosity", 1.33333e-5), r.get("seed", 1), r.get("density_scale", 1.0), r.get("inertia_scale", 1.0))
            ok = r["stable"]
            ax.scatter(r["exchange_steps"], ypos[k], marker="o" if ok else "x", s=60,
                       color="tab:green" if ok else "tab:red", zorder=3)
        ax.set_xscale("log")
        ticks = [1, 2, 3, 5, 7, 10, 20, 50, 100]
        ax.set_xticks(ticks)
        ax.set_xticklabels([str(t) for t in ticks])
        ax.set_xlabel("LBM steps per exchange")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0][0].set_yticks(range(len(labels)))
    axes[0][0].set_yticklabels([f"nu {v:.2g}, seed {s}" + (f", rho x{d:g}, I x{d * j:g}" if d != 1 or j != 1 else "")
                                for v, s, d, j in labels], fontsize=8)
    fig.suptitle("30-grain default sample, start from the water box: stable (o) or blown up (x) within the run",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
