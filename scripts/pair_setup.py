"""The two-grain bridge of scripts/capillary_pair.py (YADE) and capillary_pair_lammps.py
(LAMMPS), in one place so that the two runs are the same problem and their pair.csv files
compare row by row: the fluid scene, the grains, their material and the DEM time step."""

import csv
import os

HERE = os.path.dirname(os.path.abspath(__file__))

#: Grain radius and initial gap (m); the grains sit on the x axis around CENTRE.
R, GAP = 60e-6, 40e-6
CENTRE = (240e-6, 120e-6, 120e-6)
#: Grain material: Young's modulus (Pa), Poisson's ratio (YADE: ks / kn), friction angle
#: (rad), density (kg/m^3).
YOUNG, POISSON, FRICTION, DENSITY = 1e6, 0.3, 0.5, 2600.0
#: Normal and tangential contact stiffness of YADE's Ip2_FrictMat_FrictMat_FrictPhys for
#: two equal spheres (N/m): kn = E R, ks = nu kn.
KN = YOUNG * R
KS = POISSON * KN
#: DEM time step: half YADE's PWaveTimeStep (R / sqrt(E / rho)).
DT = 0.5 * R / (YOUNG / DENSITY) ** 0.5

with open(os.path.join(HERE, "..", "scenes", "fragments", "water_air_10um.toml")) as f:
    WATER_AIR = f.read()  # the fluid block shared with the tests
#: The periodic fluid box (m): 48 x 40 x 24 nodes of 10 um.
BOX = (480e-6, 400e-6, 240e-6)
SCENE = WATER_AIR + f"""
[domain]
size_m = [{BOX[0]!r}, {BOX[1]!r}, {BOX[2]!r}]
dx_m = 10e-6
[[water]]
shape = "sphere"
centre_m = [240e-6, 120e-6, 120e-6]
radius_m = 55e-6
kind = "drop"
[[materials]]
contact_angle_deg = 25
[guards]
max_mass_drift = 10   # the water books overcount for moving wet grains (docs/validation.md section 7)
"""


def centres():
    """The two grain centres (m)."""
    x, y, z = CENTRE
    return [(x + s * (R + GAP / 2), y, z) for s in (-1, 1)]


#: The columns of pair.csv, one row per recorded exchange: DEM time of the state sent, gap,
#: the faster grain's speed, and the x force and torque norm it gave on grain 0.
PAIR_COLUMNS = ["time_s", "gap_m", "speed_m_s", "fx0_n", "torque0_n_m"]


def pair_row(coupling, first_id):
    """The pair.csv row of the last exchange (PAIR_COLUMNS): the state sent and the loads it
    gave, so that a row means the same in every DEM code whatever its integrator does
    between exchanges."""
    time_s, pos, vel, _ = coupling.state
    gap = ((pos[3] - pos[0]) ** 2 + (pos[4] - pos[1]) ** 2 + (pos[5] - pos[2]) ** 2) ** 0.5 - 2 * R
    speed = max(sum(v * v for v in vel[0:3]), sum(v * v for v in vel[3:6])) ** 0.5
    torque = sum(t * t for t in coupling.torque(first_id)) ** 0.5
    return [time_s, gap, speed, coupling.force(first_id)[0], torque]


def record(coupling, run, out, iterations, every):
    """Run ``iterations`` DEM steps, ``every`` at a time through ``run(k)``, writing a row of
    out/pair.csv (``pair_row`` of grain ``coupling.ids[0]``) and a progress line after each,
    then the coupling's split of the time."""
    with open(os.path.join(out, "pair.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(PAIR_COLUMNS)
        for _ in range(0, iterations, every):
            run(every)
            row = pair_row(coupling, coupling.ids[0])
            w.writerow(row)
            print(f"t = {row[0] * 1e6:7.1f} us  gap = {row[1] * 1e6:6.2f} um  speed = {row[2]:.3e} m/s  Fx = {row[3]:.3e} N",
                  flush=True)
    t = coupling.timing
    print(f"{coupling.exchanges} exchanges; gather {t['gather_s']:.3f} s, exchange {t['exchange_s']:.3f} s "
          f"(fluid {t['server_s']:.3f} s), apply {t['apply_s']:.3f} s; output in {out}")
