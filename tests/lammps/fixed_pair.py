"""Two fixed atoms joined by a water bridge, coupled to lbm-server through lbmdem.lammps
(run by lbm-server/tests/lammps_e2e.rs with Debian's python3):

    python3 fixed_pair.py SCENE.toml OUT.json --radius R --centres X0 Y0 Z0 X1 Y1 Z1 [--steps N] [--units STYLE]

The atoms sit where the test says (lbm-server/tests/common/pair.rs) with no integrator, so they stay
put and the force the coupling receives is that of the standalone run of the same scene.
Writes the received and applied forces and torques, the fluid's step count and clock, and
the DEM time. --steps 0 runs until killed (the server-killed test); --units asks LAMMPS for
another unit style (the refusal test)."""

import argparse
import json
import sys

from lbmdem.lammps import couple, open_lammps

p = argparse.ArgumentParser()
p.add_argument("scene")
p.add_argument("out")
p.add_argument("--steps", type=int, default=400)
p.add_argument("--units", default="si")
p.add_argument("--radius", type=float, required=True)
p.add_argument("--centres", type=float, nargs=6, required=True)
args = p.parse_args()

R = args.radius
CENTRES = [args.centres[:3], args.centres[3:]]
lmp = open_lammps(["-log", "none", "-screen", "none"])
lmp.commands_string(f"""
units {args.units}
atom_style sphere
atom_modify map array
boundary p p p
comm_modify vel yes
region box block 0 320e-6 0 240e-6 0 240e-6
create_box 1 box
create_atoms 1 single {CENTRES[0][0]!r} {CENTRES[0][1]!r} {CENTRES[0][2]!r}
create_atoms 1 single {CENTRES[1][0]!r} {CENTRES[1][1]!r} {CENTRES[1][2]!r}
set type 1 diameter {2 * R!r}
set type 1 density 2600
pair_style gran/hooke/history 60 18 0 0 0.5 0
pair_coeff * *
neighbor 6e-6 bin
""")
c = couple(lmp, args.scene, substeps=20)
lmp.command(f"timestep {0.37 * c.bridge.dt!r}")
print(f"coupled: {c.bridge} server pid {c.bridge.server_pid}", flush=True)
if args.steps == 0:
    while True:
        c.run(1000)
c.run(args.steps)
order = c.order()
f = lmp.numpy.extract_atom("f")
t = lmp.numpy.extract_atom("torque")
result = {
    "lbm_steps": c.last["lbm_steps_total"],
    "last_interval": c.last["lbm_steps"],
    "fluid_time": c.last["fluid_time"],
    "dem_time": c.dem_time(),
    "exchange_time": c.state[0],
    "advance": 20 * 0.37 * c.bridge.dt,
    "dt_lbm": c.bridge.dt,
    "received": [c.force(i) for i in c.ids],
    "received_torque": [c.torque(i) for i in c.ids],
    "applied": [f[k].tolist() for k in order],
    "applied_torque": [t[k].tolist() for k in order],
    "exchanges": c.exchanges,
}
c.close()
with open(args.out, "w") as fh:
    json.dump(result, fh, indent=1)
sys.exit(0)
