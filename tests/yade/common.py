"""Shared bits of the YADE end-to-end scripts (run by lbm-server/tests/yade_e2e.rs through
`yade -n -x SCRIPT OUT.json [args]`): the fluid scene, a small DEM scene, and the JSON result."""

import json
import math
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

# Water and air at 10 um (scenes/fragments/water_air_10um.toml) in a periodic box; water is added per
# script.
#: The node spacing of `fluid` (m).
DX = 10e-6
FLUID = """
[domain]
size_m = [{sx:e}, {sy:e}, {sz:e}]
dx_m = {dx:e}
[[materials]]
contact_angle_deg = 25
[guards]
check_every_steps = 100
max_mass_drift = {drift:e}
"""


def water_air_10um():
    """The fluid block shared with the Rust tests and scripts/capillary_pair.py."""
    with open(os.path.join(HERE, "..", "..", "scenes", "fragments", "water_air_10um.toml")) as f:
        return f.read()


def fluid(size, water=(), drift=1e-3):
    """Scene TOML for a periodic box of `size` (m) with water spheres [(centre, radius)];
    `drift` is the water-drift guard (moving wet grains lose water: docs/validation.md)."""
    text = FLUID.format(sx=size[0], sy=size[1], sz=size[2], dx=DX, drift=drift) + water_air_10um()
    for c, r in water:
        text += f'[[water]]\nshape = "sphere"\ncentre_m = [{c[0]:e}, {c[1]:e}, {c[2]:e}]\nradius_m = {r:e}\nkind = "drop"\n'
    return text


#: The grains of scripts/bench_coupling.py (YADE) and bench_coupling_lammps.py (LAMMPS, C):
#: fixed dry spheres of this radius (lu) on a cubic lattice of about this spacing (lu).
BENCH_R_LU, BENCH_SPACING_LU = 2.0, 4.25


def bench_lattice(n):
    """(box side in nodes, lattice spacing in lu, [(centre m, radius m)]) for n bench grains,
    k = ceil(n^(1/3)) per side, in a periodic box of ceil(4.25 k) nodes per side."""
    k = math.ceil(round(n ** (1 / 3), 9))
    side = math.ceil(BENCH_SPACING_LU * k)
    a = side / k  # the spacing that tiles the periodic box exactly
    spheres = []
    for i in range(n):
        x, y, z = i % k, (i // k) % k, i // (k * k)
        spheres.append(((DX * a * (x + 0.5), DX * a * (y + 0.5), DX * a * (z + 0.5)), BENCH_R_LU * DX))
    return side, a, spheres


def dem(spheres, young=1e6, damping=0.0, fixed=False):
    """A YADE scene of spheres [(centre, radius)] with a plain frictional contact law."""
    from yade import O, utils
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
    O.reset()
    mat = O.materials.append(FrictMat(young=young, poisson=0.3, frictionAngle=0.5, density=2600))
    ids = []
    for c, r in spheres:
        b = utils.sphere(c, r, material=mat, fixed=fixed)
        ids.append(O.bodies.append(b))
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(damping=damping, gravity=(0, 0, 0)),
    ]
    return ids


def write(result):
    """Write the result dict as JSON to the path in argv[1] (or print it)."""
    text = json.dumps(result, indent=1)
    if len(sys.argv) > 1:
        with open(sys.argv[1], "w") as f:
            f.write(text)
    print(text)
