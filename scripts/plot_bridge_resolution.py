#!/usr/bin/env python3
"""Plot the capillary-force error of the two-sphere bridge against the grain radius.

Input: docs/bridge_resolution.csv (the numbers of `lbm-server bench --bridge 8,12,16,24`);
output: docs/bridge_resolution.png. Run with Debian's /usr/bin/python3 (matplotlib).
"""
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

root = Path(__file__).resolve().parent.parent
src = Path(sys.argv[1]) if len(sys.argv) > 1 else root / "docs" / "bridge_resolution.csv"
rows = list(csv.DictReader(src.open()))
r = [float(x["radius_lu"]) for x in rows]
err = [100 * abs(float(x["error"])) for x in rows]
kort = [100 * abs(float(x["korteweg"]) / float(x["exact"]) - 1) for x in rows]
wall = [float(x["wall_s"]) for x in rows]

fig, ax = plt.subplots(figsize=(6, 4))
ax.loglog(r, err, "o-", label="eq. 7 (contact line + momentum exchange)")
ax.loglog(r, kort, "s--", label="Korteweg cross-check")
ax.axhline(5, color="grey", lw=0.8, ls=":")
ax.set_xlabel("grain radius R (lattice units)")
ax.set_ylabel("|force error| vs exact Young-Laplace (%)")
ax.set_xticks(r, [f"{v:g}" for v in r])
ax2 = ax.twinx()
ax2.loglog(r, wall, "^:", color="tab:green", label="wall time (lavapipe, s)")
ax2.set_ylabel("wall time to relax (s, 2-core lavapipe)")
lines = ax.get_legend_handles_labels()
lines2 = ax2.get_legend_handles_labels()
ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=8, loc="lower left")
ax.set_title("Bridge between two spheres: theta 25 deg, gap 0.25 R, V 0.4 R^3, W 4")
fig.tight_layout()
fig.savefig(root / "docs" / "bridge_resolution.png", dpi=120)
print("wrote", root / "docs" / "bridge_resolution.png")
