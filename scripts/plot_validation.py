#!/usr/bin/env python3
"""Plot the CSV files written by the validation tests (lbm-server/tests/validation_*.rs).

Usage: LBM_VALIDATION_OUT=target/validation cargo test -p lbm-server --release --test 'validation_*'
       python3 scripts/plot_validation.py target/validation docs/img
Needs matplotlib (e.g. python3 -m venv .venv && .venv/bin/pip install matplotlib).
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def read(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head = rows[0]
    return [dict(zip(head, map(float, r), strict=True)) for r in rows[1:]]


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "target/validation"
    dst = sys.argv[2] if len(sys.argv) > 2 else "docs/img"
    os.makedirs(dst, exist_ok=True)
    p = os.path.join(src, "poiseuille_profiles.csv")
    if os.path.exists(p):
        rows = read(p)
        names = {0: "LinearTau", 1: "InverseTau", 2: "LinearDynamic"}
        fig, ax = plt.subplots(figsize=(6, 4))
        first = [r for r in rows if r["blend"] == 1 and r["trt"] == 1]
        ax.plot([r["u_analytic"] for r in first], [r["z"] for r in first], "k-", lw=2, label="analytic")
        for code, style in [(0, "o"), (1, "s")]:
            sel = [r for r in rows if r["blend"] == code and r["trt"] == 1]
            ax.plot([r["u"] for r in sel], [r["z"] for r in sel], style, ms=3, mfc="none", label=names[code] + " (TRT)")
        ax.set_xlabel("u_x (lu/step)")
        ax.set_ylabel("z (lu)")
        ax.set_title("Layered Poiseuille, mu_w/mu_a = 10 (water below)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(dst, "poiseuille.png"), dpi=120)
        print("wrote", os.path.join(dst, "poiseuille.png"))
    fig, ax = plt.subplots(figsize=(5, 4))
    drew = False
    for name in ["drop", "bubble"]:
        p = os.path.join(src, f"laplace_{name}.csv")
        if os.path.exists(p):
            rows = read(p)
            ax.plot([1 / r["r_half"] for r in rows], [abs(r["dp"]) for r in rows], "o", label=name + " (LBM)")
            drew = True
    if drew:
        x = [0, 1 / 7.0]
        ax.plot(x, [2 * 0.01 * v for v in x], "k-", label="2 gamma / R")
        ax.set_xlabel("1 / R (1/lu)")
        ax.set_ylabel("|dp| (lattice units)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(os.path.join(dst, "laplace.png"), dpi=120)
        print("wrote", os.path.join(dst, "laplace.png"))


if __name__ == "__main__":
    main()
