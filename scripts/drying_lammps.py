"""A LAMMPS granular packing dried by a few evaporation steps, the water computed by lbm-server.

    python3 scripts/drying_lammps.py [--out DIR] [--grains N] [--steps K] [--dxi LU] [--relax S]

N grains (default 27, D 80-108 um as the paper's Table 1, seeded) on a jittered cubic
lattice in a periodic box, held by LAMMPS (`gran/hooke/history`, `fix nve/sphere`), with
water filling the box below 75 % of its height and air above. `lbmdem.lammps.couple` starts
lbm-server; every exchange is 2 LBM steps. After S LBM steps of relaxation (default 300)
it runs K drying steps (default 3): an interface shift of --dxi lattice units into the water
(paper eqs. 8-9, default 1), S steps of relaxation, and the water analysis. Prints and
writes DIR/drying.csv (default out/drying_lammps): saturation, suction (eq. 10), clusters,
bubbles, water volume and the largest capillary force on a grain at each step.

The grains have the paper's density, 2,600 kg/m^3 (--density-scale, off by default as in
scripts/hysteresis.py: docs/model.md, "Coupling stability"). Runs with
Debian's python3 (python3-lammps); about 10 s for the default on 2 cores without a GPU.
"""

import argparse
import csv
import math
import os
import random
import sys

from lbmdem.lammps import couple, granular_box, open_lammps

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--out", default="out/drying_lammps")
p.add_argument("--grains", type=int, default=27, help="a cube number fills the lattice")
p.add_argument("--steps", type=int, default=3, help="drying steps")
p.add_argument("--dxi", type=float, default=1.0, help="interface shift per drying step (lattice units)")
p.add_argument("--relax", type=int, default=300, help="LBM steps of relaxation before each analysis")
p.add_argument("--density-scale", type=float, default=1.0,
               help="factor on the grain density 2600 kg/m^3 (a study option: transients run slower)")
p.add_argument("--seed", type=int, default=1)
args = p.parse_args()
if args.grains < 1 or args.steps < 0 or not 0 < args.dxi <= 10 or args.relax < 2:
    p.error("need --grains >= 1, --steps >= 0, 0 < --dxi <= 10 and --relax >= 2")

DX, D_MIN, D_MAX = 10e-6, 80e-6, 108e-6
YOUNG, DENSITY = 110e6, 2600.0 * args.density_scale
EXCHANGE_LBM_STEPS = 2
rng = random.Random(args.seed)
k = math.ceil(round(args.grains ** (1 / 3), 9))
side = math.ceil(k * 1.06 * D_MAX / DX) * DX  # whole nodes
spacing = side / k
grains = []
for i in range(args.grains):
    c = [spacing * (j + 0.5) + rng.uniform(-0.02, 0.02) * D_MAX for j in (i % k, (i // k) % k, i // (k * k))]
    grains.append((c, rng.uniform(D_MIN, D_MAX)))

here = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(here, "..", "scenes", "fragments", "water_air_10um.toml")) as f:
    water_air = f.read()
scene = water_air + f"""
[domain]
size_m = [{side!r}, {side!r}, {side!r}]
dx_m = {DX!r}
[[water]]
shape = "slab"
axis = "z"
min_m = 0.0
max_m = {0.75 * side!r}
kind = "drop"
[[materials]]
contact_angle_deg = 25
[guards]
max_mass_drift = 10   # the water books overcount for moving wet grains (docs/validation.md section 7)
"""

lmp = open_lammps(["-log", "none", "-screen", "none"])
granular_box(lmp, (side, side, side))
for (x, y, z), _ in grains:
    lmp.command(f"create_atoms 1 single {x!r} {y!r} {z!r}")
for i, (_, d) in enumerate(grains, start=1):
    lmp.command(f"set atom {i} diameter {d!r}")
r_min = D_MIN / 2
kn = YOUNG * r_min  # a linear spring as stiff as YADE's FrictPhys for the smallest grains
lmp.commands_string(f"""
set type 1 density {DENSITY!r}
pair_style gran/hooke/history {kn!r} {0.3 * kn!r} 0 0 {math.tan(math.radians(30))!r} 0
pair_coeff * *
neighbor {0.1 * D_MIN!r} bin
fix integrate all nve/sphere
timestep {0.5 * r_min / math.sqrt(YOUNG / DENSITY)!r}
""")
os.makedirs(args.out, exist_ok=True)
coupling = couple(lmp, scene, lbm_steps=EXCHANGE_LBM_STEPS, out_dir=args.out, diagnostics_every=50)
print(f"coupled: {coupling.bridge}; {args.grains} grains, box {side * 1e6:.0f} um, "
      f"{coupling.substeps} LAMMPS steps per exchange", flush=True)


def relax_and_analyse():
    n = max(1, args.relax // EXCHANGE_LBM_STEPS)
    coupling.run((n - 1) * coupling.substeps)
    coupling.analyse()
    coupling.run(coupling.substeps)
    return coupling.analysis, coupling.last


COLUMNS = ["step", "dxi_lu", "lbm_steps", "saturation", "suction_pa", "clusters", "bubbles", "water_volume_m3",
           "max_force_n"]
with open(os.path.join(args.out, "drying.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(COLUMNS)
    for step in range(args.steps + 1):
        if step > 0:
            coupling.shift(-args.dxi)
        a, info = relax_and_analyse()
        forces = coupling.forces
        fmax = max(math.sqrt(sum(c * c for c in forces[3 * j:3 * j + 3])) for j in range(len(coupling.ids)))
        row = [step, args.dxi if step else 0.0, info["lbm_steps_total"], a["saturation"], a["suction"], a["clusters"],
               a["bubbles"], info["water_volume"], fmax]
        w.writerow(row)
        f.flush()
        print(f"step {step}: Sr {a['saturation']:.3f}  suction {a['suction'] / 1000:.3f} kPa  clusters {a['clusters']}  "
              f"bubbles {a['bubbles']}  LBM step {info['lbm_steps_total']}  max grain force {fmax:.2e} N", flush=True)
t = coupling.timing
print(f"{coupling.exchanges} exchanges; exchange {t['exchange_s']:.1f} s (fluid {t['server_s']:.1f} s); output in {args.out}")
coupling.close()
lmp.close()
sys.exit(0)
