#!/usr/bin/env python3
"""Plot the capillary-force error of the two-sphere bridge against the grain radius.

Input: docs/bridge_resolution.json, the output of
`lbm-server bench --backend cpu --bridge 8,10,12,16,24 --bridge-thetas 25,40
--bridge-gaps 0.05,0.125,0.25 --json`; output: docs/bridge_resolution.png. Run with
Debian's /usr/bin/python3 (matplotlib).

Solid lines: the error against the exact bridge of the water inside the phi = 1/2 surface,
one line per contact angle and gap. Dashed: the same runs against the exact bridge of the
sum of phi, the volume the table used before (docs/validation.md, section 7).
"""
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.ticker import NullFormatter

root = Path(__file__).resolve().parent.parent
src = Path(sys.argv[1]) if len(sys.argv) > 1 else root / "docs" / "bridge_resolution.json"
rows = json.loads(src.read_text())["bridge"]
series = {}
for row in rows:
    c = row["case"]
    series.setdefault((c["theta_deg"], c["gap"]), []).append(row)

fig, ax = plt.subplots(figsize=(7, 4.5))
for k, ((theta, gap), rs) in enumerate(sorted(series.items())):
    rs.sort(key=lambda x: x["case"]["radius"])
    r = [x["case"]["radius"] for x in rs]
    colour = f"C{k}"
    ax.plot(r, [100 * x["error"] if x["error"] is not None else float("nan") for x in rs], "o-", color=colour,
            label=f"theta {theta:g}, gap {gap:g} R")
    ax.plot(r, [100 * x["error_phi_volume"] if x["error_phi_volume"] is not None else float("nan") for x in rs],
            "x--", color=colour, lw=0.8)
for bound in (-5, -2, 2, 5):
    ax.axhline(bound, color="grey", lw=0.6, ls=":")
ax.axhline(0, color="black", lw=0.6)
ax.set_xscale("log")
radii = sorted({x["case"]["radius"] for x in rows})
ax.set_xticks(radii, [f"{v:g}" for v in radii])
ax.xaxis.set_minor_formatter(NullFormatter())
ax.set_xlabel("grain radius R (lattice units)")
ax.set_ylabel("force error vs exact Young-Laplace (%)")
ax.set_title("Bridge between two spheres, V 0.4 R^3, W 4\n"
             "solid: volume inside phi = 1/2; dashed: volume = sum of phi", fontsize=9)
ax.legend(fontsize=7, ncol=2, loc="lower right")
fig.tight_layout()
fig.savefig(root / "docs" / "bridge_resolution.png", dpi=120)
print("wrote", root / "docs" / "bridge_resolution.png")
