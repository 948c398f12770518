"""Two sand grains joined by a water bridge, in YADE, with the water computed by lbm-server.

    yade scripts/capillary_pair.py [--out DIR] [--iterations N] [--substeps M] [--every K]

YADE owns the grains (contact law, integration); `lbmdem.yade.couple` starts lbm-server
itself, sends it the grains every M DEM steps, and sets the capillary force and torque it
returns on each grain. The bridge pulls the grains (radius 60 um, gap 40 um, contact angle
25 deg; scripts/pair_setup.py) together until they touch and rest. Writes DIR/pair.csv
every K iterations (the last exchange's time, gap, speed, and the force and torque it gave
on grain 0; the rows of capillary_pair_lammps.py, which runs the same pair in LAMMPS) and
the server's history.csv, grains.csv and server.log in DIR (default out/capillary_pair). About 2 minutes on a 2-core machine without a GPU.
"""

import argparse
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
p.add_argument("--every", type=int, default=10, help="DEM iterations between pair.csv rows")
args = p.parse_args(sys.argv[1:])

# Under `yade -x`, __file__ is yade itself; argv[0] is this script.
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
from pair_setup import DENSITY, DT, FRICTION, POISSON, SCENE, YOUNG, R, centres, record  # noqa: E402

O.reset()
mat = O.materials.append(FrictMat(young=YOUNG, poisson=POISSON, frictionAngle=FRICTION, density=DENSITY))
for c in centres():
    O.bodies.append(utils.sphere(c, R, material=mat))
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()]),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
]
os.makedirs(args.out, exist_ok=True)
coupling = couple(SCENE, substeps=args.substeps, out_dir=args.out, diagnostics_every=10)
O.dt = DT  # 0.5 * utils.PWaveTimeStep()
print(f"coupled: {coupling.bridge}", flush=True)
record(coupling, lambda k: O.run(k, True), args.out, args.iterations, args.every)
coupling.close()
