# Per-grain Python costs in YADE of what a coupling step does on the DEM side: gather id,
# position, velocity, angular velocity and radius of every sphere into flat lists, and apply a
# force and a torque to every sphere. Several ways of each are timed so that lbmdem.yade can
# use the fastest; the native variant (lbmdem._native._gather_bench) reads the same attributes
# through pyo3. Also checks that setPermF/setPermT persist across steps and addF lasts one
# (and only counts when called inside the step, after ForceResetter).
#
#   yade -n -x scripts/bench_yade_gather.py [out.json]
#
# Needs lbmdem installed (scripts/build_plugin.sh) for the native variant; without it that row
# is left out. Times are the minimum over repeats of the mean per call (timeit, GC off).
import json
import math
import platform
import sys
import timeit
from itertools import chain
from operator import attrgetter, itemgetter

import yade
from yade import pack, utils
from yade.wrapper import Box, Facet, ForceResetter, NewtonIntegrator, PyRunner, Sphere

try:
    from lbmdem import _native
except ImportError as e:  # the pure-Python rows are still worth having
    print(f"bench: lbmdem not importable ({e}); native row skipped")
    _native = None

SIZES = (100, 1000, 3750)
REPEAT = 7
MIN_SECONDS = 0.05  # per repeat


def build_scene(n):
    """n spheres on a cubic lattice (no contacts), with facets and boxes mixed in."""
    O.reset()
    side = math.ceil(n ** (1 / 3))
    others = 0
    O.bodies.append(utils.facet([(0, 0, -1), (1, 0, -1), (0, 1, -1)]))
    O.bodies.append(utils.box((0, 0, -3), (1, 1, 0.5)))
    others += 2
    for i in range(n):
        x, y, z = i % side, (i // side) % side, i // (side * side)
        b = utils.sphere((x * 1.0, y * 1.0, z * 1.0), 0.3 + 0.001 * (i % 7))
        b.state.vel = Vector3(0.1 * x, -0.2 * y, 0.3 * z)
        b.state.angVel = Vector3(-0.01 * z, 0.02 * x, 0.03 * y)
        O.bodies.append(b)
        if i in (n // 3, 2 * n // 3):  # non-spheres in the middle of the id range too
            O.bodies.append(utils.facet([(0, 0, -2), (1, 0, -2), (0, 1, -2)]))
            others += 1
    O.bodies.append(utils.box((5, 5, -3), (1, 1, 0.5)))
    others += 1
    return others


# --- gather variants: each returns (ids, pos, vel, angVel, radius), the vectors flat ----------

def gather_naive():
    """Every call: iterate O.bodies, test the shape, index the components."""
    ids, pos, vel, ang, rad = [], [], [], [], []
    for b in O.bodies:
        if isinstance(b.shape, Sphere):
            ids.append(b.id)
            p, v, w = b.state.pos, b.state.vel, b.state.angVel
            pos += (p[0], p[1], p[2])
            vel += (v[0], v[1], v[2])
            ang += (w[0], w[1], w[2])
            rad.append(b.shape.radius)
    return ids, pos, vel, ang, rad


def make_gather_index(ids):
    """Sphere ids found once; every call: O.bodies[id], components indexed."""
    def gather():
        bodies = O.bodies
        pos, vel, ang, rad = [], [], [], []
        for i in ids:
            b = bodies[i]
            s = b.state
            p, v, w = s.pos, s.vel, s.angVel
            pos += (p[0], p[1], p[2])
            vel += (v[0], v[1], v[2])
            ang += (w[0], w[1], w[2])
            rad.append(b.shape.radius)
        return list(ids), pos, vel, ang, rad
    return gather


def make_gather_bodies_index(spheres):
    """Sphere bodies kept in a list; every call: b.id, b.state once, components indexed,
    b.shape.radius (the same reads as the native variant)."""
    def gather():
        ids, pos, vel, ang, rad = [], [], [], [], []
        for b in spheres:
            s = b.state
            p, v, w = s.pos, s.vel, s.angVel
            ids.append(b.id)
            pos += (p[0], p[1], p[2])
            vel += (v[0], v[1], v[2])
            ang += (w[0], w[1], w[2])
            rad.append(b.shape.radius)
        return ids, pos, vel, ang, rad
    return gather


def make_gather_bodies_extend(spheres):
    """As bodies_index but list.extend(vector): iterating a minieigen Vector3 ends in an
    IndexError raised through Boost.Python, which costs about 3.5 us per vector."""
    def gather():
        ids, pos, vel, ang, rad = [], [], [], [], []
        for b in spheres:
            s = b.state
            ids.append(b.id)
            pos.extend(s.pos)
            vel.extend(s.vel)
            ang.extend(s.angVel)
            rad.append(b.shape.radius)
        return ids, pos, vel, ang, rad
    return gather


def kept(spheres):
    """What stays valid while the bodies exist: their states, ids and (if grains do not grow)
    radii. The state objects are live: reading s.pos later gives the current position."""
    return ([b.state for b in spheres], [b.id for b in spheres],
            [b.shape.radius for b in spheres])


def make_gather_states_loop(spheres):
    """States, ids and radii kept; every call: one loop, components indexed."""
    states, ids, rad = kept(spheres)
    def gather():
        pos, vel, ang = [], [], []
        for s in states:
            p, v, w = s.pos, s.vel, s.angVel
            pos += (p[0], p[1], p[2])
            vel += (v[0], v[1], v[2])
            ang += (w[0], w[1], w[2])
        return ids, pos, vel, ang, rad
    return gather


def make_gather_states_comp(spheres):
    """States, ids and radii kept; every call: comprehensions, components indexed."""
    states, ids, rad = kept(spheres)
    def flat(vs):
        return [c for p in vs for c in (p[0], p[1], p[2])]
    def gather():
        return (ids, flat([s.pos for s in states]), flat([s.vel for s in states]),
                flat([s.angVel for s in states]), rad)
    return gather


def make_gather_states_map(spheres):
    """States, ids and radii kept; every call: loops in C only,
    chain.from_iterable(map(itemgetter(0, 1, 2), map(attrgetter('pos'), states)))."""
    states, ids, rad = kept(spheres)
    xyz = itemgetter(0, 1, 2)
    gp, gv, gw = attrgetter("pos"), attrgetter("vel"), attrgetter("angVel")
    flat = chain.from_iterable
    def gather():
        return (ids, list(flat(map(xyz, map(gp, states)))), list(flat(map(xyz, map(gv, states)))),
                list(flat(map(xyz, map(gw, states)))), rad)
    return gather


def make_gather_native(spheres):
    """lbmdem._native._gather_bench: the same getattr reads from Rust through pyo3."""
    def gather():
        return _native._gather_bench(spheres)
    return gather


# --- bulk accessors that YADE has (partial: not all five quantities) --------------------------

def bulk_spherepack():
    """SpherePack.fromSimulation + toList: centres and radii of all spheres (no ids, vel)."""
    sp = pack.SpherePack()
    sp.fromSimulation()
    return sp.toList()


def bulk_coords():
    """yade._utils.coordsAndDisplacements(axis) x 3: position components of all bodies,
    facets and boxes included (no ids to tell them apart)."""
    return [utils.coordsAndDisplacements(a)[0] for a in range(3)]


# --- apply variants: forces and torques arrive as flat lists (as from the server) -------------

def make_apply(ids, flat_f, flat_t, how):
    rows = list(zip(ids, range(0, 3 * len(ids), 3)))
    if how == "setPermF/T Vector3, O.forces each call":
        def apply():
            for i, k in rows:
                O.forces.setPermF(i, Vector3(flat_f[k], flat_f[k + 1], flat_f[k + 2]))
                O.forces.setPermT(i, Vector3(flat_t[k], flat_t[k + 1], flat_t[k + 2]))
    elif how == "setPermF/T Vector3, bound methods":
        def apply():
            f = O.forces
            sf, st, V = f.setPermF, f.setPermT, Vector3
            for i, k in rows:
                sf(i, V(flat_f[k], flat_f[k + 1], flat_f[k + 2]))
                st(i, V(flat_t[k], flat_t[k + 1], flat_t[k + 2]))
    elif how == "setPermF/T tuple, bound methods":
        def apply():
            f = O.forces
            sf, st = f.setPermF, f.setPermT
            for i, k in rows:
                sf(i, (flat_f[k], flat_f[k + 1], flat_f[k + 2]))
                st(i, (flat_t[k], flat_t[k + 1], flat_t[k + 2]))
    elif how == "addF/T Vector3, bound methods":
        def apply():
            f = O.forces
            af, at, V = f.addF, f.addT, Vector3
            for i, k in rows:
                af(i, V(flat_f[k], flat_f[k + 1], flat_f[k + 2]))
                at(i, V(flat_t[k], flat_t[k + 1], flat_t[k + 2]))
    elif how == "setPermF/T Vector3 prebuilt, bound methods":
        fv = [Vector3(flat_f[k], flat_f[k + 1], flat_f[k + 2]) for _, k in rows]
        tv = [Vector3(flat_t[k], flat_t[k + 1], flat_t[k + 2]) for _, k in rows]
        tri = list(zip(ids, fv, tv))
        def apply():  # lower bound: the call cost alone, vectors already made
            f = O.forces
            sf, st = f.setPermF, f.setPermT
            for i, a, b in tri:
                sf(i, a)
                st(i, b)
    else:
        raise ValueError(how)
    return apply


APPLY_VARIANTS = (
    "setPermF/T Vector3, O.forces each call",
    "setPermF/T Vector3, bound methods",
    "setPermF/T tuple, bound methods",
    "addF/T Vector3, bound methods",
    "setPermF/T Vector3 prebuilt, bound methods",
)


def time_call(fn):
    t = timeit.Timer(fn)
    number, _ = t.autorange()
    number = max(1, int(number * MIN_SECONDS / 0.2))
    return min(t.repeat(repeat=REPEAT, number=number)) / number


def same(a, b):
    return all(list(x) == list(y) for x, y in zip(a, b))


def bench_size(n, rows):
    others = build_scene(n)
    spheres = [b for b in O.bodies if isinstance(b.shape, Sphere)]
    assert len(spheres) == n and len(O.bodies) == n + others
    ids = [b.id for b in spheres]
    reference = gather_naive()
    gathers = [
        ("gather: naive (O.bodies + isinstance each call)", gather_naive),
        ("gather: O.bodies[id] over kept ids", make_gather_index(ids)),
        ("gather: kept bodies, loop, index xyz", make_gather_bodies_index(spheres)),
        ("gather: kept bodies, loop, extend(Vector3)", make_gather_bodies_extend(spheres)),
        ("gather: kept states, loop, index xyz", make_gather_states_loop(spheres)),
        ("gather: kept states, comprehensions, index xyz", make_gather_states_comp(spheres)),
        ("gather: kept states, map(itemgetter) chain", make_gather_states_map(spheres)),
    ]
    if _native is not None:
        gathers.append(("gather: native pyo3 getattr (_gather_bench)", make_gather_native(spheres)))
    for name, fn in gathers:
        assert same(fn(), reference), name
        rows.append((n, name, time_call(fn)))
    sp = bulk_spherepack()
    assert len(sp) == n
    rows.append((n, "bulk: SpherePack.fromSimulation().toList() (pos, r)", time_call(bulk_spherepack)))
    assert len(bulk_coords()[0]) == n + others
    rows.append((n, "bulk: coordsAndDisplacements x3 (pos, all bodies)", time_call(bulk_coords)))
    flat_f = [0.001 * k for k in range(3 * n)]
    flat_t = [-0.002 * k for k in range(3 * n)]
    for how in APPLY_VARIANTS:
        fn = make_apply(ids, flat_f, flat_t, how)
        fn()
        if how == APPLY_VARIANTS[0]:  # before any addF: f() is the permanent force alone
            # (permF() reads back zero here, before a step: a YADE 2023.02a quirk)
            k = 3 * (n - 1)
            assert O.forces.f(ids[-1]) == Vector3(flat_f[k], flat_f[k + 1], flat_f[k + 2])
            assert O.forces.t(ids[-1]) == Vector3(flat_t[k], flat_t[k + 1], flat_t[k + 2])
        rows.append((n, "apply: " + how, time_call(fn)))


def check_force_persistence(m=100, F=2.0e-3, T=1.0e-5):
    """One free sphere, no gravity, no damping. Returns what m steps give for setPermF/T,
    addF/T called before O.run, and addF/T called inside the first step (a PyRunner between
    ForceResetter and NewtonIntegrator)."""
    out = {}
    for case in ("setPermF/T before run", "addF/T before run", "addF/T in first step only"):
        O.reset()
        O.dt = 1e-4
        b = utils.sphere((0, 0, 0), 0.01)
        i = O.bodies.append(b)
        engines = [ForceResetter()]
        if case == "addF/T in first step only":
            engines.append(PyRunner(iterPeriod=1, initRun=True, command=(
                f"if O.iter == 0: O.forces.addF({i}, Vector3({F}, 0, 0));"
                f" O.forces.addT({i}, Vector3(0, 0, {T}))")))
        engines.append(NewtonIntegrator(gravity=(0, 0, 0), damping=0.0))
        O.engines = engines
        if case == "setPermF/T before run":
            O.forces.setPermF(i, Vector3(F, 0, 0))
            O.forces.setPermT(i, Vector3(0, 0, T))
        elif case == "addF/T before run":
            O.forces.addF(i, Vector3(F, 0, 0))
            O.forces.addT(i, Vector3(0, 0, T))
        O.run(m, True)
        mass, inertia = b.state.mass, b.state.inertia[2]
        out[case] = {
            "steps": m, "dt": O.dt, "F": F, "T": T,
            "vel_x": b.state.vel[0], "angVel_z": b.state.angVel[2],
            "F_m_dt_over_mass": F * m * O.dt / mass, "F_dt_over_mass": F * O.dt / mass,
            "T_m_dt_over_I": T * m * O.dt / inertia, "T_dt_over_I": T * O.dt / inertia,
            # permF() segfaults in YADE 2023.02a while no permanent force was ever set
            "permF_after": list(O.forces.permF(i)) if O.forces.getPermForceUsed() else None,
        }
    return out


def main():
    out_path = sys.argv[1] if len(sys.argv) > 1 else None
    rows = []
    for n in SIZES:
        bench_size(n, rows)
    print(f"\nYADE {yade.config.version}, Python {platform.python_version()}; "
          f"min of {REPEAT} repeats, GC off")
    print(f"{'N':>5}  {'case':<56} {'us/call':>11} {'us/grain':>9}")
    for n, name, t in rows:
        print(f"{n:>5}  {name:<56} {t * 1e6:>11.1f} {t * 1e6 / n:>9.3f}")
    persistence = check_force_persistence()
    expect = {"setPermF/T before run": ("F_m_dt_over_mass", "T_m_dt_over_I"),
              "addF/T before run": (None, None),
              "addF/T in first step only": ("F_dt_over_mass", "T_dt_over_I")}
    for case, (kv, kw) in expect.items():
        r = persistence[case]
        for got, key in ((r["vel_x"], kv), (r["angVel_z"], kw)):
            want = r[key] if key else 0.0
            assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-300), (case, got, want)
    print("\nforce persistence (one free sphere, no gravity, damping 0; asserted to 1e-9):")
    for case, r in persistence.items():
        print(f"  {case:<28} vel_x {r['vel_x']:.6e} (F m dt/mass {r['F_m_dt_over_mass']:.6e},"
              f" F dt/mass {r['F_dt_over_mass']:.6e}); angVel_z {r['angVel_z']:.6e}"
              f" (T m dt/I {r['T_m_dt_over_I']:.6e})")
    if out_path:
        with open(out_path, "w") as f:
            json.dump({
                "yade": yade.config.version, "python": platform.python_version(),
                "repeat": REPEAT, "unit": "seconds per call (min over repeats)",
                "results": [{"n": n, "case": name, "s_per_call": t, "us_per_call": t * 1e6,
                             "us_per_grain": t * 1e6 / n} for n, name, t in rows],
                "force_persistence": persistence,
            }, f, indent=1)
        print(f"wrote {out_path}")


main()
