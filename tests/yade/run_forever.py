"""A coupled run that never ends on its own: prints the session and the server's pid, then
runs. yade_e2e.rs kills either this YADE or the server and checks what the survivor does."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import common
from lbmdem.yade import couple
from yade import O

SIZE = (320e-6, 240e-6, 240e-6)
R = 60e-6
scene = common.fluid(SIZE, water=[((160e-6, 120e-6, 120e-6), 50e-6)])
common.dem([((95e-6, 120e-6, 120e-6), R), ((225e-6, 120e-6, 120e-6), R)], fixed=True)
c = couple(scene, substeps=1)
O.dt = 20 * c.bridge.dt
print(f"session {c.bridge.session} server {c.bridge.server_pid}", flush=True)
try:
    O.run(10**9, True)
    outcome = {"raised": False}
except Exception as e:  # YADE wraps the PyRunner's LbmdemError in a RuntimeError
    outcome = {"raised": True, "type": type(e).__name__, "message": str(e)}
common.write(outcome)
