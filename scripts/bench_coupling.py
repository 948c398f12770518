# Per-exchange overhead of the YADE <-> lbm-server coupling (lbmdem.yade.couple), with a
# fluid that does no LBM steps, so that what is timed is the coupling and not the fluid:
#
#   yade -n -x scripts/bench_coupling.py [--grains 100,1000,3750] [--exchanges 50] [--json OUT]
#
# Scene per grain count n: fixed dry spheres of radius 2 lu (20 um at dx = 10 um) on a cubic
# lattice, k = ceil(n^(1/3)) per side, in a periodic box of ceil(4.25 k) nodes per side (68^3
# for 3,750), spacing ~4.25 lu (no contacts, no water). couple(substeps=1) with O.dt so small
# that the whole run stays under a quarter of an LBM step: every exchange does 0 LBM steps
# (checked; exchanges that did one are left out). Each exchange is split into
#   gather  Coupling.gather: the YADE attribute reads into flat lists (Python)
#   IPC     Python time around Bridge.exchange minus server_wall_s: argument and result
#           conversion between Python lists and Vec<f64> (pyo3), shared-memory send,
#           wake-ups; "conv" is the part outside the Rust-timed exchange_wall_s
#   server  server_wall_s: request checks, grain update (set_grains), force integration
#           (grain_loads; on lavapipe most of it, a real GPU makes it much smaller)
#   apply   O.forces.setPermF/setPermT with a new Vector3 each (Python)
# Medians over the exchanges after WARMUP; means are in the JSON as well.
#
# It also times three ways to write the gather (same output checked) on the scene's bodies.
import argparse
import json
import os
import platform
import statistics
import sys
import time
import timeit

# Under `yade -x`, __file__ is yade itself; argv[0] is this script.
HERE = os.path.dirname(os.path.abspath(sys.argv[0]))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "yade"))
import common  # noqa: E402  (fluid scene text and the DEM scene of the e2e scripts)
from lbmdem.yade import couple, gather as lbmdem_gather  # noqa: E402
from yade import O  # noqa: E402

DX = common.DX
WARMUP = 5


# --- gather variants (each: flat pos, vel, angVel lists of the bodies) ------------------------

def gather_extend(bodies):
    """The original Coupling.gather: list.extend(Vector3) per vector."""
    pos, vel, ang = [], [], []
    for b in bodies:
        s = b.state
        pos.extend(s.pos)
        vel.extend(s.vel)
        ang.extend(s.angVel)
    return pos, vel, ang


def gather_comprehension(bodies):
    """One comprehension per quantity: [c for b in bodies for c in b.state.pos]."""
    return ([c for b in bodies for c in b.state.pos], [c for b in bodies for c in b.state.vel],
            [c for b in bodies for c in b.state.angVel])


VARIANTS = [
    ("extend: pos.extend(s.pos)", gather_extend),
    ("comprehension: [c for b .. for c in b.state.pos]", gather_comprehension),
    ("index: pos += (p[0], p[1], p[2]) (lbmdem.yade.gather, as installed)", lbmdem_gather),
]


def time_call(f, min_s=0.05, repeat=5):
    """Minimum over `repeat` of the mean wall time (s) of f() (timeit, GC off)."""
    t = timeit.Timer(f)
    number, took = t.autorange()
    number = max(1, int(number * min_s / max(took, 1e-9)) or 1)
    return min(t.repeat(repeat=repeat, number=number)) / number


def bench(n, exchanges):
    side, a, spheres = common.bench_lattice(n)
    scene = common.fluid((side * DX,) * 3)
    ids = common.dem(spheres, fixed=True)
    t = time.perf_counter()
    c = couple(scene, substeps=1)
    startup = time.perf_counter() - t
    # The whole run within a quarter of an LBM step: the fluid target rounds to step 0.
    O.dt = c.bridge.dt / (4.0 * (WARMUP + exchanges))
    rows = []
    tm = c.timing
    for _ in range(WARMUP + exchanges):
        before = dict(tm)
        O.run(1, True)
        info = c.last
        rows.append({
            "lbm_steps": info["lbm_steps"],
            "gather": tm["gather_s"] - before["gather_s"],
            "py_exchange": tm["exchange_s"] - before["exchange_s"],
            "exchange_wall": info["exchange_wall_s"],
            "server": info["server_wall_s"],
            "apply": tm["apply_s"] - before["apply_s"],
        })
    runs = rows[WARMUP:]
    kept = [r for r in runs if r["lbm_steps"] == 0]
    for r in kept:
        r["ipc"] = r["py_exchange"] - r["server"]
        r["conv"] = r["py_exchange"] - r["exchange_wall"]
    keys = ("gather", "ipc", "conv", "server", "apply")
    med = {key: statistics.median(r[key] for r in kept) for key in keys}
    mean = {key: statistics.fmean(r[key] for r in kept) for key in keys}
    total = med["gather"] + med["ipc"] + med["server"] + med["apply"]
    # Gather variants on the same (coupled) bodies.
    ref = gather_extend(c.bodies)
    variants = []
    for name, f in VARIANTS:
        assert f(c.bodies) == ref, name
        variants.append({"variant": name, "ms": 1e3 * time_call(lambda f=f: f(c.bodies))})
    c.close()
    return {
        "grains": n, "box_nodes": side, "spacing_lu": a, "radius_lu": common.BENCH_R_LU, "grain_ids": len(ids),
        "startup_s": startup, "exchanges": len(runs), "zero_step_exchanges": len(kept),
        "median_ms": {k: 1e3 * v for k, v in med.items()}, "mean_ms": {k: 1e3 * v for k, v in mean.items()},
        "total_ms": 1e3 * total, "per_grain_us": 1e6 * total / n,
        "gather_variants": variants,
    }


def main():
    ap = argparse.ArgumentParser(prog="bench_coupling.py")
    ap.add_argument("--grains", default="100,1000,3750")
    ap.add_argument("--exchanges", type=int, default=50)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(sys.argv[1:])
    sizes = [int(s) for s in args.grains.split(",") if s.strip()]
    started = time.perf_counter()
    results = []
    for n in sizes:
        r = bench(n, args.exchanges)
        results.append(r)
        print(f"bench_coupling: {n} grains, box {r['box_nodes']}^3, {r['zero_step_exchanges']}/{r['exchanges']} "
              f"exchanges with 0 LBM steps, server start {r['startup_s']:.1f} s", flush=True)
    print()
    print("| grains | gather ms | IPC ms (conv) | server ms | apply ms | total ms | per grain us |")
    print("|---|---|---|---|---|---|---|")
    for r in results:
        m = r["median_ms"]
        print(f"| {r['grains']:,} | {m['gather']:.3f} | {m['ipc']:.3f} ({m['conv']:.3f}) | {m['server']:.3f} | "
              f"{m['apply']:.3f} | {r['total_ms']:.3f} | {r['per_grain_us']:.2f} |")
    print()
    print("Gather variants (ms per gather, min of 5 means):")
    names = [v["variant"] for v in results[0]["gather_variants"]]
    print("| grains | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for r in results:
        print(f"| {r['grains']:,} | " + " | ".join(f"{v['ms']:.3f}" for v in r["gather_variants"]) + " |")
    for r in results:
        vs = r["gather_variants"]
        best = min(vs, key=lambda v: v["ms"])
        print(f"  {r['grains']} grains: fastest {best['variant']!r}, "
              f"{100 * (1 - best['ms'] / vs[0]['ms']):.0f} % below extend")
    wall = time.perf_counter() - started
    print(f"\nbench_coupling: {wall:.1f} s in all")
    if args.json:
        out = {"machine": f"{platform.node()} {platform.platform()}, {os.cpu_count()} CPUs",
               "python": platform.python_version(), "warmup": WARMUP, "wall_s": wall, "results": results}
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
        print(f"bench_coupling: wrote {args.json}")


main()
