"""Two fixed spheres joined by a water bridge, coupled to lbm-server; writes the force YADE
received and set on each sphere after the last exchange, the LBM step it belongs to, and
the scene, so that yade_e2e.rs can run the same scene standalone and compare."""

import os
import sys

# Under `yade -x`, __file__ is yade itself; argv[0] is this script.
sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import common
from lbmdem.yade import couple
from yade import O

SIZE = (320e-6, 240e-6, 240e-6)
R = 60e-6
CENTRES = [(95e-6, 120e-6, 120e-6), (225e-6, 120e-6, 120e-6)]
scene = common.fluid(SIZE, water=[((160e-6, 120e-6, 120e-6), 50e-6)])
ids = common.dem([(c, R) for c in CENTRES], fixed=True)
out = sys.argv[2] if len(sys.argv) > 2 else None
c = couple(scene, substeps=20, out_dir=out)
O.dt = 0.37 * c.bridge.dt
O.run(600, True)
result = {
    "scene": scene,
    "centres": CENTRES,
    "radius": R,
    "lbm_steps": c.last["lbm_steps_total"],
    "last_interval": c.last["lbm_steps"],
    "fluid_time": c.last["fluid_time"],
    "dem_time": O.time,
    "dt_lbm": c.bridge.dt,
    "received": [c.force(i) for i in ids],
    "applied": [tuple(O.forces.permF(i)) for i in ids],
    "exchanges": c.exchanges,
}
c.close()
common.write(result)
