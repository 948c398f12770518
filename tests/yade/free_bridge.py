"""Two free spheres joined by a water bridge, and a third, dry one far from any water, all
coupled to lbm-server. The bridge pulls the pair together until they touch and come to
rest; the dry sphere must feel no capillary force. Writes the gap history, the final
contact and velocities, and the forces."""

import math
import os
import sys

# Under `yade -x`, __file__ is yade itself; argv[0] is this script.
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import common
from lbmdem.yade import couple
from yade import O, utils

SIZE = (480e-6, 400e-6, 240e-6)
R = 60e-6
GAP = 40e-6
A = (240e-6 - R - GAP / 2, 120e-6, 120e-6)
B = (240e-6 + R + GAP / 2, 120e-6, 120e-6)
DRY = (240e-6, 300e-6, 120e-6)
# The water books (water + covered - uncovered, what the drift guard checks) overcount for
# grains moving through an interface: the moving-wall flux of phi already pushes the
# covered water back into the fluid (docs/validation.md section 7). Here they drift by
# about +45 % while the water volume itself changes by a few per cent, so the guard is off
# in this test, which checks the DEM side; both numbers are in the result.
scene = common.fluid(SIZE, water=[((240e-6, 120e-6, 120e-6), 55e-6)], drift=float(os.environ.get("LBMDEM_DRIFT", "10")))
ids = common.dem([(A, R), (B, R), (DRY, R)], young=1e6, damping=0.0)
out = sys.argv[2] if len(sys.argv) > 2 else None
c = couple(scene, substeps=1, out_dir=out, diagnostics_every=10)
O.dt = 0.5 * utils.PWaveTimeStep()
O.run(1, True)
water0 = c.last["water_volume"]


def gap():
    a, b = O.bodies[ids[0]].state.pos, O.bodies[ids[1]].state.pos
    return (b - a).norm() - 2 * R


history = []
peak = 0.0
for _ in range(30):
    O.run(10, True)
    v = max(O.bodies[i].state.vel.norm() for i in ids[:2])
    peak = max(peak, v)
    history.append({
        "time": O.time, "gap": gap(), "speed": v, "fx0": c.force(ids[0])[0], "dry": c.force(ids[2]),
        "dry_wet": c.last["wetted_fraction"][2], "water": c.last["water_change_rel"],
    })
    print("progress", history[-1], file=sys.stderr)
inter = O.interactions[ids[0], ids[1]]
result = {
    "radius": R,
    "initial_gap": GAP,
    "final_gap": gap(),
    "in_contact": bool(inter is not None and inter.isReal),
    "peak_speed": peak,
    "final_speeds": [O.bodies[i].state.vel.norm() for i in ids],
    "forces": [c.force(i) for i in ids],
    "dry_force_max": max(math.sqrt(sum(x * x for x in h["dry"])) for h in history),
    "bridge_force_max": max(abs(h["fx0"]) for h in history),
    "dry_wetted_max": max(h["dry_wet"] for h in history),
    "water_books_change_rel": c.last["water_change_rel"],
    "water_volume_change_rel": c.last["water_volume"] / water0 - 1.0,
    "lbm_steps": c.last["lbm_steps_total"],
    "dem_dt": O.dt,
    "history": history,
}
c.close()
common.write(result)
