#!/usr/bin/python3
"""Reference values for lbm-server/src/reference/bridge.rs from YADE's own exact solver.

Runs YADE's examples/capillaryLaplaceYoung/solveLiqBridge.py (Debian package yade, needs
numpy and scipy) for equal spheres and prints gap/R, volume/R^3 and force/(2 pi gamma R)
for (theta deg, u* = suction R / gamma, filling angle deg).
"""
from math import *  # noqa: F403  (the YADE script expects radians, sin, ... in its namespace)

import numpy  # noqa: F401

with open('/usr/share/doc/yade/examples/capillaryLaplaceYoung/solveLiqBridge.py') as f:
    exec(f.read())
for (th, u, d) in [(25.0, 8.0, 18.0), (25.0, 5.0, 20.0), (0.0, 2.0, 30.0), (40.0, 20.0, 10.0)]:
    r = solveLiqBridge(1.0, th, u, d, 1e-5, 0, 0, 0)  # noqa: F405  (defined by the exec above)
    print(f"theta {th} u* {u} delta {d}: gap {r[0]:.6f} volume {r[1]:.6f} force {r[2]:.6f} ok {r[8]}")
