"""Is the coupled grain motion stable? The default sample of scripts/hysteresis.py, coupled
for a fixed number of LBM steps from its start (the pores full of water retreating into the
throats), per point of a map over grain density, rotational inertia, exchange interval and
water viscosity.

    yade -n -x scripts/grain_stability.py [--density-scale 1,10] [--inertia-scale 1,100]
        [--exchange-steps 2,10] [--water-viscosity 1.33333e-5] [--seed 1,2,3] [--steps 2000]
        [--json FILE]

Every exchange it records the fastest grain's speed and spin (its surface speed, omega R)
and the fluid load; a point is unstable when the run fails (a guard of the server, an
implausible load), when a grain's velocity or spin reverses at 12 exchanges in a row while
growing 2-fold past 0.02 m/s (the signature of an explicit coupling that overshoots), or when a grain's
speed or surface speed passes --runaway m/s (capillary forces
on grains of the paper's density drive them at up to ~0.25 m/s in this start). The report
names what went first: translation or rotation, which grain, at which exchange, and its
closest gap; --trace keeps every exchange.
"""

import argparse
import json
import math
import os
import sys
import time


def parse(argv):
    p = argparse.ArgumentParser(prog="yade -n -x scripts/grain_stability.py", description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    floats = lambda s: [float(x) for x in s.split(",") if x.strip()]  # noqa: E731
    ints = lambda s: [int(x) for x in s.split(",") if x.strip()]  # noqa: E731
    p.add_argument("--density-scale", type=floats, default=[1.0], help="factors on the grain density 2600 kg/m^3")
    p.add_argument("--inertia-scale", type=floats, default=[1.0], help="extra factors on the rotational inertia")
    p.add_argument("--exchange-steps", type=ints, default=[2], help="LBM steps per exchange")
    p.add_argument("--water-viscosity", type=floats, default=[1.33333e-5], help="m^2/s")
    p.add_argument("--steps", type=int, default=2000, help="LBM steps per point")
    p.add_argument("--runaway", type=float, default=0.5,
                   help="grain or surface speed that counts as a blow-up (m/s; stable runs of the default sample stay "
                        "below 0.25)")
    p.add_argument("--seed", type=ints, default=[1], help="seeds of the grain cloud (each a different packing)")
    p.add_argument("--grains", type=int, default=30)
    p.add_argument("--sample", choices=["packing", "free"], default="packing",
                   help="packing: the default sample of scripts/hysteresis.py, from its start; free: one grain of "
                        "radius 50 um set moving at --v0 through still water in a periodic box of 24^3 nodes of "
                        "10 um (no contact, no interface: only the fluid's drag and added mass act on it)")
    p.add_argument("--check", action="store_true",
                   help="apply lbmdem's stability check (lbmdem.coupling.check_stability): a point it refuses is "
                        "recorded as refused, with the message")
    p.add_argument("--v0", type=float, default=0.05, help="--sample free: the grain's start speed (m/s)")
    p.add_argument("--spin", action="store_true",
                   help="--sample free: start the grain spinning about z at a surface speed of --v0 instead")
    p.add_argument("--json", default=None, help="write the points here")
    p.add_argument("--trace", default=None,
                   help="write every exchange of every point here (CSV: the fastest and fastest-spinning grains)")
    p.add_argument("--out", default="out/grain_stability", help="server output folder")
    return p.parse_args(argv)


def closest_gap(O, i, spheres):
    b = O.bodies[i]
    best = math.inf
    for j in spheres:
        if j != i:
            o = O.bodies[j]
            best = min(best, (b.state.pos - o.state.pos).norm() - b.shape.radius - o.shape.radius)
    return best if math.isfinite(best) else None  # None: no other grain (JSON has no infinity)


# The signature of an unstable explicit coupling: a grain's velocity (or spin) reversing at
# every exchange while it grows, which no load of the fluid drives (the exchanges' loads
# overshoot). Counted per grain; the speed bound (--runaway) is the backstop.
OSCILLATION_REVERSALS = 12
OSCILLATION_GROWTH = 2.0
# Below this (m/s) a reversing grain is a contact rattling, not a blow-up in the making (the
# unstable pair of docs/model.md reversed from 0.08 to 0.23 m/s).
OSCILLATION_SPEED = 0.02


def held_travel(force, torque, mass, inertia, radius, interval):
    """How far one exchange's held load would move a grain from rest within the interval (s)
    were nothing else acting: ``(|F| T^2 / (2 m), R |tau| T^2 / (2 I))`` in m, the centre's
    travel and the surface's by rotation. Recorded per point: in the packing it passed 50
    lattice spacings at stable points (the contacts carry the load), so it is no criterion."""
    f = math.sqrt(sum(x * x for x in force))
    t = math.sqrt(sum(x * x for x in torque))
    return f * interval * interval / (2.0 * mass), radius * t * interval * interval / (2.0 * inertia)


class Oscillations:
    def __init__(self):
        self.last, self.streak = {}, {}

    def update(self, O, ids):
        """(grain, 'translation' or 'rotation', speed at the streak's start, now) of the first
        grain whose velocity or spin has reversed at OSCILLATION_REVERSALS exchanges in a row
        while growing OSCILLATION_GROWTH-fold, else None."""
        for i in ids:
            st = O.bodies[i].state
            r = O.bodies[i].shape.radius
            for kind, v in (("translation", st.vel), ("rotation", st.angVel * r)):
                key = (i, kind)
                prev = self.last.get(key)
                n, v0 = self.streak.get(key, (0, v.norm()))
                n, v0 = (n + 1, v0) if prev is not None and v.dot(prev) < 0 else (0, v.norm())
                self.last[key], self.streak[key] = v, (n, v0)
                if n >= OSCILLATION_REVERSALS and v.norm() > OSCILLATION_GROWTH * v0 and v.norm() > OSCILLATION_SPEED:
                    return i, kind, v0, v.norm()
        return None


def packing(O, hy, hr, ds, js, ex, nu, seed, a):
    """The default sample of scripts/hysteresis.py: (sphere ids, scene, origin, dx, runaway)."""
    opts = hy.options(["--density-scale", str(ds), "--inertia-scale", str(js), "--exchange-steps", str(ex),
                       "--water-viscosity", str(nu), "--grains", str(a.grains), "--seed", str(seed), "--out", a.out])
    s = hr.prepare(O, opts, lambda m: None)
    lo, hi, _ = s.box()
    margin = opts.margin_lu * opts.dx
    origin = [lo[k] - margin for k in range(3)]
    size = [math.ceil((hi[k] - lo[k] + 2 * margin) / opts.dx - 1e-9) * opts.dx for k in range(3)]
    inset = opts.inset_lu * opts.dx
    scene = hr.scene_toml(opts, size, [lo[k] - origin[k] + inset for k in range(3)],
                          [hi[k] - origin[k] - inset for k in range(3)])
    return s.spheres, scene, origin, opts.dx, a.runaway


# The free grain: radius, box (nodes) and node spacing.
FREE_RADIUS = 50e-6
FREE_BOX = 24
FREE_DX = 10e-6


def free_grain(O, hy, hr, ds, nu, a):
    """One grain at --v0 in still water (see --sample): (sphere ids, scene, origin, dx, runaway).
    A grain set moving through still water only slows down, so its start speed is the bound."""
    from yade import utils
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
    opts = hy.options(["--water-viscosity", str(nu)])
    O.reset()
    mat = O.materials.append(FrictMat(density=opts.density * ds, young=opts.young))
    half = 0.5 * FREE_BOX * FREE_DX
    b = O.bodies.append(utils.sphere((half, half, half), FREE_RADIUS, material=mat))
    if a.spin:
        O.bodies[b].state.angVel = (0, 0, a.v0 / FREE_RADIUS)
    else:
        O.bodies[b].state.vel = (a.v0, 0, 0)
    O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
                 InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                                 [Law2_ScGeom_FrictPhys_CundallStrack()]),
                 NewtonIntegrator(damping=0.0, gravity=(0, 0, 0))]
    O.dt = 1e-7
    size = [FREE_BOX * FREE_DX] * 3
    scene = f"""
[domain]
size_m = [{size[0]:.9e}, {size[1]:.9e}, {size[2]:.9e}]
dx_m = {FREE_DX:.9e}
{hr.fluid_toml(opts)}[[water]]
shape = "fill"
kind = "drop"
[[materials]]
contact_angle_deg = {opts.theta}
"""
    return [b], scene, [0.0, 0.0, 0.0], FREE_DX, a.v0


def point(O, hy, hr, ds, js, ex, nu, seed, a, trace):
    """One point of the map: a fresh sample, coupled for a.steps LBM steps."""
    from lbmdem import LbmdemError
    from lbmdem.yade import couple
    if a.sample == "free":
        spheres, scene, origin, dx, runaway = free_grain(O, hy, hr, ds, nu, a)
    else:
        spheres, scene, origin, dx, runaway = packing(O, hy, hr, ds, js, ex, nu, seed, a)
    for i in spheres:
        O.bodies[i].state.inertia = O.bodies[i].state.inertia * js
    # The map must run where lbmdem's stability check would refuse (unless --check).
    base = {"sample": a.sample, "spin": a.spin, "seed": seed, "density_scale": ds, "inertia_scale": js, "exchange_steps": ex,
            "water_viscosity": nu}
    try:
        c = couple(scene, bodies=spheres, lbm_steps=ex, out_dir=a.out, origin=origin, diagnostics_every=25,
                   allow_unstable=not a.check)
    except LbmdemError as e:
        return {**base, "stable": False, "refused": True, "what": f"refused: {e}"}
    row = {**base, "refused": False,
           "dem_dt_s": O.dt, "dem_steps_per_exchange": c.substeps, "stable": True, "what": None, "max_speed": 0.0,
           "max_surface_speed": 0.0, "max_travel_lu": 0.0, "max_surface_travel_lu": 0.0}
    interval = c.substeps * O.dt
    t0 = time.time()
    watch = Oscillations()
    try:
        for k in range(a.steps // ex):
            O.run(c.substeps, True)
            growing = watch.update(O, spheres)
            if growing:
                i, kind, v0, v1 = growing
                row.update(stable=False, what=f"oscillation ({kind}): reversed at {OSCILLATION_REVERSALS} exchanges in a row, "
                                              f"{v0:.3g} -> {v1:.3g} m/s", grain=i, exchange=k, lbm_step=(k + 1) * ex,
                           gap_m=closest_gap(O, i, spheres), force_n=list(c.force(i)), torque_nm=list(c.torque(i)))
                break
            v = [(O.bodies[i].state.vel.norm(), i) for i in spheres]
            w = [(O.bodies[i].state.angVel.norm() * O.bodies[i].shape.radius, i) for i in spheres]
            (vm, iv), (wm, iw) = max(v), max(w)
            if trace:
                b = O.bodies[iv]
                trace.writerow([seed, ds, js, ex, nu, k, (k + 1) * ex, iv, vm, *b.state.vel, *c.force(iv), iw, wm,
                                *O.bodies[iw].state.angVel, *c.torque(iw), closest_gap(O, iv, spheres)])
            # How far the held loads would move a grain from rest within one interval.
            for i in spheres:
                st = O.bodies[i].state
                t, ts = held_travel(c.force(i), c.torque(i), st.mass, min(st.inertia), O.bodies[i].shape.radius, interval)
                row["max_travel_lu"] = max(row["max_travel_lu"], t / dx)
                row["max_surface_travel_lu"] = max(row["max_surface_travel_lu"], ts / dx)
            row["max_speed"] = max(row["max_speed"], vm)
            row["max_surface_speed"] = max(row["max_surface_speed"], wm)
            if not (vm < runaway and wm < runaway):
                rot = not (wm < vm)
                i = iw if rot else iv
                row.update(stable=False, what=("rotation" if rot else "translation"), grain=i, exchange=k,
                           lbm_step=(k + 1) * ex, speed=vm, surface_speed=wm, gap_m=closest_gap(O, i, spheres),
                           force_n=list(c.force(i)), torque_nm=list(c.torque(i)))
                break
    except Exception as e:  # a guard of the server or of the coupling
        row.update(stable=False, what=f"error: {e}"[:400])
    row["wall_s"] = time.time() - t0
    c.close()
    return row


def main(argv):
    a = parse(argv)
    sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
    import hysteresis as hy
    import hysteresis_run as hr
    from yade import O
    rows = []
    trace = trace_file = None
    if a.trace:
        import csv
        trace_file = open(a.trace, "w", newline="")  # noqa: SIM115 (open for the whole run)
        trace = csv.writer(trace_file)
        trace.writerow(["seed", "density_scale", "inertia_scale", "exchange_steps", "water_viscosity", "exchange",
                        "lbm_step", "fastest", "speed", "vx", "vy", "vz", "fx", "fy", "fz", "spinning", "surface_speed",
                        "wx", "wy", "wz", "tx", "ty", "tz", "gap_m"])
    for ds in a.density_scale:
        for js in a.inertia_scale:
            for ex in a.exchange_steps:
                for nu in a.water_viscosity:
                    for seed in a.seed:
                        r = point(O, hy, hr, ds, js, ex, nu, seed, a, trace)
                        rows.append(r)
                        print(json.dumps(r), flush=True)
    if trace_file:
        trace_file.close()
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    try:
        main(sys.argv[1:])
    except SystemExit as e:
        sys.stdout.flush()
        os._exit(e.code if isinstance(e.code, int) else 1)
    except BaseException:
        import traceback
        traceback.print_exc()
        sys.stdout.flush()
        os._exit(1)
    sys.stdout.flush()
    os._exit(0)
