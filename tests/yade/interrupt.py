"""Ctrl-C during a long exchange (plain /usr/bin/python3, no YADE): lbmdem waits with the GIL
released but keeps Python's signal handling, so SIGINT raises KeyboardInterrupt in the
waiting call within a wait slice, and the server is stopped. Writes a JSON result."""

import os
import signal
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
import common
import lbmdem

# Python installs its KeyboardInterrupt handler only if SIGINT was not ignored when it
# started, and a shell ignores SIGINT in background jobs (as CI may run this): install it
# here, so the test is about lbmdem keeping Python's handler, not about how we were started.
signal.signal(signal.SIGINT, signal.default_int_handler)

R = 60e-6
centres = [(95e-6, 120e-6, 120e-6), (225e-6, 120e-6, 120e-6)]
scene = common.fluid((320e-6, 240e-6, 240e-6), water=[((160e-6, 120e-6, 120e-6), 50e-6)])
flat = [x for c in centres for x in c]
b = lbmdem.Bridge(scene, [0, 1], [R, R], flat)
# Another thread runs while the main one waits: the GIL is free.
ticks = []
stop = threading.Event()


def tick():
    while not stop.is_set():
        ticks.append(time.monotonic())
        time.sleep(0.01)


threading.Thread(target=tick, daemon=True).start()
threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t0 = time.monotonic()
result = {"raised": None}
try:
    # 1 s of fluid time: 4,000,000 LBM steps, hours on this machine.
    b.exchange(0.0, 1.0, flat, [0.0] * 6, [0.0] * 6)
except KeyboardInterrupt:
    result["raised"] = "KeyboardInterrupt"
except Exception as e:
    result["raised"] = f"{type(e).__name__}: {e}"
t1 = time.monotonic()
stop.set()
result["seconds_to_raise"] = t1 - 1.0 - t0
result["ticks_while_waiting"] = sum(1 for t in ticks if t0 < t < t1)
result["bridge_open"] = b.is_open
pid = b.server_pid
deadline = time.monotonic() + 10
while os.path.exists(f"/proc/{pid}") and time.monotonic() < deadline:
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        break
    time.sleep(0.02)
result["server_gone"] = not os.path.exists(f"/proc/{pid}")
common.write(result)
