"""Two sand grains joined by a water bridge, in LAMMPS, with the water computed by lbm-server.

    python3 scripts/capillary_pair_lammps.py [--out DIR] [--iterations N] [--substeps M] [--every K]

The same pair as scripts/capillary_pair.py does with YADE (scripts/pair_setup.py: radius
60 um, gap 40 um, contact angle 25 deg, the same material, contact stiffness and time step),
with LAMMPS owning the grains: `gran/hooke/history` with YADE's normal and tangential
stiffness and no damping, `fix nve/sphere`. `lbmdem.lammps.couple` starts lbm-server
itself, sends it the grains every M timesteps and adds the capillary force and torque to
each. LAMMPS's velocity Verlet is started as YADE's leapfrog starts (see below), so the
two integrate the same trajectory. Writes DIR/pair.csv with capillary_pair.py's rows (every K timesteps: the last exchange's
state and the loads it gave), so the two compare row by row, and the server's history.csv, grains.csv and server.log in DIR
(default out/capillary_pair_lammps). Runs with Debian's python3 (python3-lammps).
"""

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from lbmdem.lammps import couple, granular_box, open_lammps
from pair_setup import BOX, DENSITY, DT, FRICTION, KN, KS, SCENE, R, centres, record

p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--out", default="out/capillary_pair_lammps")
p.add_argument("--iterations", type=int, default=400, help="LAMMPS timesteps")
p.add_argument("--substeps", type=int, default=1, help="timesteps per exchange")
p.add_argument("--every", type=int, default=10, help="timesteps between pair.csv rows")
args = p.parse_args()

lmp = open_lammps(["-log", "none", "-screen", "none"])
(x0, y0, z0), (x1, y1, z1) = centres()
granular_box(lmp, BOX)
lmp.commands_string(f"""
create_atoms 1 single {x0!r} {y0!r} {z0!r}
create_atoms 1 single {x1!r} {y1!r} {z1!r}
set type 1 diameter {2 * R!r}
set type 1 density {DENSITY!r}
pair_style gran/hooke/history {KN!r} {KS!r} 0 0 {math.tan(FRICTION)!r} 0
pair_coeff * *
neighbor {0.1 * R!r} bin
fix integrate all nve/sphere
timestep {DT!r}
""")
os.makedirs(args.out, exist_ok=True)
coupling = couple(lmp, SCENE, substeps=args.substeps, out_dir=args.out, diagnostics_every=10)
print(f"coupled: {coupling.bridge}", flush=True)
# Start velocity Verlet as YADE's leapfrog starts: YADE takes the initial velocity (zero) as
# that of half a step before, so its first kick is a whole dt F0/m where Verlet's is half.
# With v(0) = dt F0 / (2 m) (the first exchange, at step 0, sends v = 0 as YADE does) the two
# integrate the same trajectory and pair.csv compares row by row.
coupling.run(0)
v, mass, order = lmp.numpy.extract_atom("v"), lmp.numpy.extract_atom("rmass"), coupling.order()
for j, k in enumerate(order):
    v[k] = [0.5 * DT * f / mass[k] for f in coupling.forces[3 * j:3 * j + 3]]
record(coupling, coupling.run, args.out, args.iterations, args.every)
coupling.close()
lmp.close()
