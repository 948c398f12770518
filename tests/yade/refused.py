"""Bad input reaches the Python user as a clear lbmdem.LbmdemError (plain /usr/bin/python3):
a scene the server refuses (with the server's reason), and a grain count that changes
without notice (caught before anything is sent). Writes a JSON result."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import common
import lbmdem

R = 60e-6
flat = [95e-6, 120e-6, 120e-6, 225e-6, 120e-6, 120e-6]
result = {}
bad = common.fluid((320e-6, 240e-6, 240e-6)).replace("contact_angle_deg = 25", "contact_angle_deg = 250")
try:
    lbmdem.Bridge(bad, [0, 1], [R, R], flat)
    result["refused"] = None
except lbmdem.LbmdemError as e:
    result["refused"] = str(e)
b = lbmdem.Bridge(common.fluid((320e-6, 240e-6, 240e-6)), [0, 1], [R, R], flat)
try:
    b.exchange(0.0, b.dt, flat[:3], [0.0] * 3, [0.0] * 3)
    result["count"] = None
except lbmdem.LbmdemError as e:
    result["count"] = str(e)
# The session survives a call refused before sending: the next exchange works.
f, t, info = b.exchange(0.0, b.dt, flat, [0.0] * 6, [0.0] * 6)
result["after"] = {"lbm_steps": info["lbm_steps"], "forces": len(f)}
b.close()
result["open_after_close"] = b.is_open
common.write(result)
