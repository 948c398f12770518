"""Drying and wetting of a confined granular sample: the soil-water hysteresis of the paper.

    yade scripts/hysteresis.py [options]          # small default sample, minutes on 2 cores
    yade scripts/hysteresis.py --medium           # the paper's resolution and path with a bulk: ~1 h on 2 cores
    yade scripts/hysteresis.py --paper            # the paper's setup (3,750 grains, 350^3-class grid)
    yade scripts/hysteresis.py --help             # every option, with its default

1. Prepare (YADE alone): a cloud of grains with diameters uniform in [d_min, d_max] inside six
   walls, compressed isotropically by a TriaxialStressController to the confinement (2 kPa),
   first without friction (dense), then with the friction angle, until the stress is within
   1 % of the goal and the unbalanced force below 1 %.
2. Couple (lbmdem.yade.couple): lbm-server computes the water and air in a periodic box that
   holds the walls' box plus an air margin all round (the walls are DEM-only: the fluid sees
   the grains). The pores start full of water (a water box filling the walls' box); the
   walls keep the confinement during the whole run.
3. Follow the saturation path: drying by evaporation shifts until Sr <= --sr-min, then wetting
   by condensation shifts until Sr >= --sr-max. Each shift (paper eqs. 8-9) is followed by a
   relaxation that runs until it has converged (suction changed by less than --suction-tol
   + --suction-rel-tol |s| since the previous check, interfaces slower than --motion-tol
   lu/step, no fluid faster than --speed-tol lu/step, unbalanced force of the grains below
   --unbalanced-tol, shift fully applied), not for a fixed count (--relax-max bounds it).
   Each relaxed state is one row of hysteresis.csv: Sr, suction (paper eq. 10), p_cap
   (eqs. 11-12, with the grain-force cross-check), water clusters, air bubbles, the largest
   cluster's share of the water; relax.csv keeps every check of every relaxation.
4. Plot the paper's Figures 3, 4 and 5 (fig3_suction.png, fig4_pcap.png, fig5_topology.png)
   and write VTK frames of the fields at the saturations of --vtk-at.

Sr is the water volume over the pore volume of the walls' box (box volume minus the grains'),
so the air margin does not count. The shift per path step is --dxi lattice units when given
(the paper: 1), else chosen so that Sr changes by about --dsr (interface area known from the
last analysis), within [0.1, 1] lu.
"""

import argparse
import json
import math
import os
import sys
import time

PAPER = {
    "grains": 3750, "dx": 5e-6, "relax_max": 20000, "start_relax_max": 40000, "dxi": 1.0, "dsr": None, "sr_min": 0.06, "sr_max": 0.99,
    "margin_lu": 35, "max_points": 200, "density_scale": 1.0, "inertia_scale": 1.0,
}

# The paper's DEM parameters (the defaults), resolution and path (Sr 0.96 -> 0.06 -> 0.99) with
# as many grains as a 2-core machine runs in about an hour on the CPU engine: a sample with a
# bulk, where air can be trapped (docs/hysteresis.md, "--medium"). Relaxations are capped
# shorter than the paper's; the rows say which did not converge.
MEDIUM = {
    "grains": 50, "dx": 5e-6, "relax_max": 2500, "start_relax_max": 4000, "dxi": None, "dsr": 0.15, "sr_min": 0.06,
    "sr_max": 0.99, "margin_lu": 8, "max_points": 30, "density_scale": 1.0, "inertia_scale": 1.0,
}


def options(argv):
    p = argparse.ArgumentParser(prog="yade scripts/hysteresis.py", description=__doc__.splitlines()[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    preset = p.add_mutually_exclusive_group()
    preset.add_argument("--paper", action="store_true", help="the paper's setup: " + json.dumps(PAPER))
    preset.add_argument("--medium", action="store_true",
                        help="the paper's resolution and path with a bulk (the loop: ~1 h on 2 cores, 61 min measured, 38 of them drying): "
                        + json.dumps(MEDIUM))
    g = p.add_argument_group("sample (paper Table 1)")
    g.add_argument("--grains", type=int, default=30, help="number of grains (paper: 3750)")
    g.add_argument("--d-min", type=float, default=80e-6, help="smallest diameter (m)")
    g.add_argument("--d-max", type=float, default=108e-6, help="largest diameter (m)")
    g.add_argument("--density", type=float, default=2600.0, help="grain density (kg/m^3)")
    g.add_argument("--density-scale", type=float, default=1.0,
                   help="DEM mass scaling, off (1) by default: a study option. It slows every transient by its square "
                        "root and leaves relaxed states (forces, stresses) as they are (docs/hysteresis.md)")
    g.add_argument("--young", type=float, default=110e6, help="contact stiffness E (Pa)")
    g.add_argument("--stiffness-ratio", type=float, default=0.3, help="tangential / normal stiffness")
    g.add_argument("--friction", type=float, default=30.0, help="inter-particle friction angle (deg)")
    g.add_argument("--confinement", type=float, default=2000.0, help="isotropic confining pressure (Pa)")
    g.add_argument("--inertia-scale", type=float, default=1.0,
                   help="extra scaling of the grains' rotational inertia (on top of --density-scale), off (1) by "
                        "default: a study option that slows the grains' rotation (docs/hysteresis.md)")
    g.add_argument("--damping", type=float, default=0.2, help="NewtonIntegrator damping")
    g.add_argument("--seed", type=int, default=1, help="seed of the grain cloud")
    g = p.add_argument_group("fluid")
    g.add_argument("--dx", type=float, default=10e-6, help="lattice spacing (m) (paper: 5e-6)")
    g.add_argument("--margin-lu", type=int, default=4, help="air margin around the walls' box (lattice units)")
    g.add_argument("--inset-lu", type=float, default=0.5,
                   help="the initial water fills the walls' box less this much on every side (lu): Sr starts at 0.95 in "
                        "the default sample, near the paper's 0.96; during the start its water retreats into the throats "
                        "of the sample's surface, which gives drying its air-entry stage (at 1 lu it starts at 0.81, "
                        "the shell next to the walls already dry, and drying has no such stage: docs/hysteresis.md)")
    g.add_argument("--theta", type=float, default=25.0, help="contact angle (deg)")
    g.add_argument("--surface-tension", type=float, default=0.072, help="N/m")
    g.add_argument("--water-viscosity", type=float, default=1.33333e-5,
                   help="kinematic viscosity of water (m^2/s), scaled up from 1e-6 so that, with --tau-water, the "
                        "lattice surface tension is ~0.005 (docs/hysteresis.md)")
    g.add_argument("--air-density", type=float, default=1.2, help="kg/m^3")
    g.add_argument("--air-viscosity", type=float, default=1.5e-5, help="m^2/s")
    g.add_argument("--tau-water", type=float, default=0.6,
                   help="relaxation time of water (with --water-viscosity it sets dt): 0.6 lets the water reach "
                        "capillary equilibrium in 1.7x fewer steps than 0.8 (docs/hysteresis.md)")
    g.add_argument("--width", type=float, default=4.0, help="interface width W (lattice units)")
    g.add_argument("--backend", choices=["auto", "gpu", "cpu", "reference"], default=None,
                   help="lbm-server backend (default auto: a hardware GPU if there is one, else the native CPU engine)")
    g.add_argument("--threads", type=int, default=None, help="threads of the CPU engine (default: every core)")
    g = p.add_argument_group("saturation path")
    g.add_argument("--sr-min", type=float, default=0.5, help="drying ends at this Sr (paper: 0.06)")
    g.add_argument("--sr-max", type=float, default=0.7, help="wetting ends once Sr reaches this (paper: ~1)")
    g.add_argument("--dxi", type=float, default=None, help="fixed shift per path step (lu; paper: 1)")
    g.add_argument("--dsr", type=float, default=0.2, help="target change of Sr per path step when --dxi is not given")
    g.add_argument("--max-points", type=int, default=30, help="most path steps in all")
    g = p.add_argument_group("relaxation after each shift")
    g.add_argument("--exchange-steps", type=int, default=2,
                   help="LBM steps per DEM-LBM exchange (the loads are held in between; the packing ran stable "
                        "with 1-1600 at the real grain density, and couple() refuses an interval at which a free "
                        "grain would not be, about 50 steps for the defaults' smallest grain: docs/model.md, "
                        "'Coupling stability')")
    g.add_argument("--relax-every", type=int, default=250, help="LBM steps between two convergence checks")
    g.add_argument("--relax-max", type=int, default=5000,
                   help="most LBM steps of one relaxation (a Haines jump of the default sample at the real grain "
                        "density relaxes in ~3,250: docs/hysteresis.md)")
    g.add_argument("--start-relax-max", type=int, default=4000,
                   help="most LBM steps of the first relaxation, from the water box (the default sample's water "
                        "retreats into the surface throats by 3,250 steps and converges at ~6,000; 4,000 keeps the "
                        "default run within 10 minutes: docs/hysteresis.md)")
    g.add_argument("--motion-tol", type=float, default=2e-4, help="interface speed at convergence (lu/step)")
    g.add_argument("--speed-tol", type=float, default=2e-2,
                   help="largest fluid speed at convergence (lu/step): a guard against violent flow; the spurious "
                        "currents of a wetted packing sit at 0.005-0.015")
    g.add_argument("--suction-tol", type=float, default=10.0,
                   help="change of the suction between two checks at convergence (Pa), plus --suction-rel-tol times "
                        "the suction: the suction settles after the interfaces have nearly stopped")
    g.add_argument("--suction-rel-tol", type=float, default=0.003, help="relative part of --suction-tol")
    g.add_argument("--unbalanced-tol", type=float, default=0.1, help="YADE unbalancedForce at convergence")
    g = p.add_argument_group("output")
    g.add_argument("--out", default="out/hysteresis", help="output folder")
    g.add_argument("--vtk-at", default="0.9,0.6,0.3", help="write a VTK frame when Sr first crosses these")
    g = p.add_argument_group("checkpoint and restart")
    g.add_argument("--checkpoint-every", type=int, default=1,
                   help="checkpoint (fluid + YADE + path) after every this many path points; 0: never")
    g.add_argument("--resume", metavar="DIR", default=None,
                   help="continue the run in DIR from its last checkpoint (its options.json holds the options)")
    g.add_argument("--stop-after", type=int, default=0, help="stop (resumable) after this many path points; 0: run to the end")
    a = p.parse_args(argv)
    if a.paper or a.medium:
        # A preset's values are defaults: options given with it still win (--medium --grains 20).
        p.set_defaults(**(PAPER if a.paper else MEDIUM))
        a = p.parse_args(argv)
    if a.resume:
        path = os.path.join(a.resume, "options.json")
        try:
            with open(path) as f:
                saved = json.load(f)
        except OSError as e:
            p.error(f"--resume {a.resume}: cannot read {path}: {e}")
        for k in ("checkpoint.json", "checkpoint.yade.gz", "checkpoint.lbm"):
            if not os.path.exists(os.path.join(a.resume, k)):
                p.error(f"--resume {a.resume}: {k} is missing: no checkpoint to resume from")
        stop, every, here = a.stop_after, a.checkpoint_every, a.resume
        for k, v in saved.items():
            setattr(a, k, v)
        # The run goes on in DIR, where its checkpoint is, even if DIR was moved or copied
        # since it was written (options.json still names the first run's folder).
        a.out = a.resume = here
        a.stop_after, a.checkpoint_every = stop, every
        return a
    if not (0 < a.d_min <= a.d_max):
        p.error(f"--d-min {a.d_min} and --d-max {a.d_max}: need 0 < d_min <= d_max")
    if not (0 < a.sr_min < a.sr_max <= 1):
        p.error(f"--sr-min {a.sr_min} and --sr-max {a.sr_max}: need 0 < sr_min < sr_max <= 1")
    if a.dxi is not None and not (0 < a.dxi <= 10):
        p.error(f"--dxi {a.dxi}: need 0 < dxi <= 10 lattice units")
    if not (a.suction_tol >= 0 and a.suction_rel_tol >= 0):
        p.error(f"--suction-tol {a.suction_tol} and --suction-rel-tol {a.suction_rel_tol}: need >= 0")
    if not a.density_scale > 0:
        p.error(f"--density-scale {a.density_scale}: need > 0")
    if not a.inertia_scale >= 1:
        p.error(f"--inertia-scale {a.inertia_scale}: need >= 1")
    if not a.air_density > 0:
        p.error(f"--air-density {a.air_density}: need > 0 kg/m^3")
    if a.threads is not None:
        if a.threads < 1:
            p.error(f"--threads {a.threads}: need at least 1")
        os.environ["RAYON_NUM_THREADS"] = str(a.threads)  # inherited by lbm-server
    if not (a.relax_max >= 1 and a.start_relax_max >= 1):
        p.error(f"--relax-max {a.relax_max} and --start-relax-max {a.start_relax_max}: need >= 1")
    if a.grains < 2:
        p.error("--grains: need at least 2")
    a.vtk_at = sorted((float(x) for x in a.vtk_at.split(",") if x.strip()), reverse=True)
    return a


def log(msg):
    print(f"[hysteresis {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def estimate(a):
    """Box, grid, memory and time of the run, before any work (printed; --paper needs it)."""
    rm = 0.25 * (a.d_min + a.d_max)
    vg = a.grains * 4.0 / 3.0 * math.pi * rm ** 3 * (1 + ((a.d_max - a.d_min) / (a.d_min + a.d_max)) ** 2)
    side = (vg / 0.6) ** (1 / 3)  # a confined packing of porosity ~0.4
    n = math.ceil(side / a.dx) + 2 * a.margin_lu
    nodes = n ** 3
    gib = nodes * 112 / 2 ** 30  # D3Q19 + D3Q7 in 4 bytes, phi, flags (docs/performance.md)
    return side, n, nodes, gib


def main(argv):
    a = options(argv)
    side, n, nodes, gib = estimate(a)
    log(f"{a.grains} grains, D {a.d_min * 1e6:.0f}-{a.d_max * 1e6:.0f} um; confined box ~{side * 1e3:.3f} mm; "
        f"fluid grid ~{n}^3 = {nodes / 1e6:.2f} M nodes of {a.dx * 1e6:g} um, ~{gib:.2f} GiB on the device")
    log(f"path Sr -> {a.sr_min} -> {a.sr_max}, up to {a.max_points} steps of at most {a.relax_max} LBM steps: "
        f"~{nodes * a.relax_max * a.max_points / 11e6 / 3600:.1f} h at 11 M node updates/s (the CPU engine on 2 cores, "
        "coupled, in a packed sample: the --medium loop, docs/hysteresis.md), "
        f"~{nodes * a.relax_max * a.max_points / 3e9 / 60:.1f} min at 3 GLUPS (a data-centre GPU), at most")
    if a.density_scale != 1 or a.inertia_scale != 1:
        log(f"warning: --density-scale {a.density_scale:g} and --inertia-scale {a.inertia_scale:g} make the grains "
            f"{a.density_scale:g}x heavier and their rotation {a.density_scale * a.inertia_scale:g}x more inert than the "
            "paper's (Table 1): transients run slower, relaxed states keep their forces and stresses")
    import hysteresis_run as hr
    from yade import O
    t0 = time.time()
    if a.resume:
        s, state = hr.resume_sample(O, a, log)
    else:
        os.makedirs(a.out, exist_ok=True)
        with open(os.path.join(a.out, "options.json"), "w") as f:
            json.dump({k: v for k, v in vars(a).items() if k not in ("resume", "stop_after")}, f, indent=1)
        s, state = hr.prepare(O, a, log), None
        log(f"prepared in {time.time() - t0:.0f} s: {len(s.spheres)} grains, box {s.size_mm()} mm, porosity "
            f"{s.porosity():.3f}, mean wall stress {-s.triax.meanStress:.0f} Pa")
    run = hr.Run(O, a, s, log, state)
    finished = run.path()
    run.close()
    if not finished:
        return
    import plot_hysteresis
    plot_hysteresis.plot(os.path.join(a.out, "hysteresis.csv"), a.out)
    log(f"done in {time.time() - t0:.0f} s: {a.out}/hysteresis.csv, fig3_suction.png, fig4_pcap.png, "
        f"fig5_topology.png")


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.abspath(sys.argv[0])))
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
