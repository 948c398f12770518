"""Two sand grains joined by a water bridge, in YADE, with the water computed by lbm-server.

    yade scripts/capillary_pair.py [--out DIR] [--iterations N] [--substeps M]

YADE owns the grains (contact law, integration); `lbmdem.yade.couple` starts lbm-server
itself, sends it the grains every M DEM steps, and sets the capillary force and torque it
returns on each grain. The bridge pulls the grains (radius 60 um, gap 40 um, contact angle
25 deg) together until they touch and rest. Writes DIR/pair.csv (time, gap, speed, force on
grain 0) and the server's history.csv, grains.csv and server.log in DIR (default
out/capillary_pair). About 2 minutes on a 2-core machine without a GPU.
"""

import argparse
import csv
import os
import sys

from lbmdem.yade import couple
from yade import O, utils
from yade.wrapper import (
    Bo1_Sphere_Aabb,
    ForceResetter,
    FrictMat,
    Ig2_Sphere_Sphere_ScGeom,
    InsertionSortCollider,
    InteractionLoop,
    Ip2_FrictMat_FrictMat_FrictPhys,
    Law2_ScGeom_FrictPhys_CundallStrack,
    NewtonIntegrator,
)

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--out", default="out/capillary_pair")
p.add_argument("--iterations", type=int, default=400, help="DEM iterations")
p.add_argument("--substeps", type=int, default=1, help="DEM iterations per exchange")
args = p.parse_args(sys.argv[1:])

R, GAP = 60e-6, 40e-6
HERE = os.path.dirname(os.path.abspath(sys.argv[0]))
with open(os.path.join(HERE, "..", "scenes", "fragments", "water_air_10um.toml")) as f:
    WATER_AIR = f.read()  # the fluid block shared with the tests
SCENE = WATER_AIR + """
# 48 x 40 x 24 periodic nodes of 10 um.
[domain]
size_m = [480e-6, 400e-6, 240e-6]
dx_m = 10e-6
[[water]]
shape = "sphere"
centre_m = [240e-6, 120e-6, 120e-6]
radius_m = 55e-6
kind = "drop"
[[materials]]
contact_angle_deg = 25
[guards]
max_mass_drift = 10   # the water books overcount for moving wet grains (docs/validation.md section 7)
"""

O.reset()
mat = O.materials.append(FrictMat(young=1e6, poisson=0.3, frictionAngle=0.5, density=2600))
ids = [O.bodies.append(utils.sphere((240e-6 + s * (R + GAP / 2), 120e-6, 120e-6), R, material=mat)) for s in (-1, 1)]
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
]
os.makedirs(args.out, exist_ok=True)
coupling = couple(SCENE, substeps=args.substeps, out_dir=args.out, diagnostics_every=10)
O.dt = 0.5 * utils.PWaveTimeStep()
print(f"coupled: {coupling.bridge}", flush=True)
with open(os.path.join(args.out, "pair.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["time_s", "gap_m", "speed_m_s", "fx0_n"])
    for _ in range(0, args.iterations, 10):
        O.run(10, True)
        a, b = (O.bodies[i].state for i in ids)
        gap = (b.pos - a.pos).norm() - 2 * R
        speed = max(a.vel.norm(), b.vel.norm())
        fx = coupling.force(ids[0])[0]
        w.writerow([O.time, gap, speed, fx])
        print(f"t = {O.time * 1e6:7.1f} us  gap = {gap * 1e6:6.2f} um  speed = {speed:.3e} m/s  Fx = {fx:.3e} N", flush=True)
t = coupling.timing
print(f"{coupling.exchanges} exchanges; gather {t['gather_s']:.3f} s, exchange {t['exchange_s']:.3f} s "
      f"(fluid {t['server_s']:.3f} s), apply {t['apply_s']:.3f} s; output in {args.out}")
coupling.close()
