"""The two halves of scripts/hysteresis.py: the YADE sample (``prepare``) and the coupled
saturation path (``Run``). See scripts/hysteresis.py for what the run does and
docs/hysteresis.md for the results."""

import csv
import math
import os
import time

from lbmdem.stress import box_of, stresses


class Sample:
    """A confined packing: sphere ids, wall ids (utils.aabbWalls order) and the controller."""

    def __init__(self, O, spheres, walls, triax):
        self.O, self.spheres, self.walls, self.triax = O, spheres, walls, triax

    def box(self):
        return box_of(self.O, self.walls)

    def solid_volume(self):
        return sum(4.0 / 3.0 * math.pi * self.O.bodies[i].shape.radius ** 3 for i in self.spheres)

    def pore_volume(self):
        return self.box()[2] - self.solid_volume()

    def porosity(self):
        return self.pore_volume() / self.box()[2]

    def size_mm(self):
        lo, hi, _ = self.box()
        return "x".join(f"{(hi[k] - lo[k]) * 1e3:.3f}" for k in range(3))


def settle(O, triax, goal, log, what, max_iter=400000, chunk=1000):
    """Run until the mean wall stress is within 1 % of ``goal`` (Pa, compression positive) and
    the unbalanced force below 1 %; error if ``max_iter`` iterations do not get there."""
    from yade import utils
    done = 0
    while done < max_iter:
        O.run(chunk, True)
        done += chunk
        p, unbalanced = -triax.meanStress, utils.unbalancedForce()
        if abs(p - goal) <= 0.01 * goal and unbalanced <= 0.01:
            log(f"{what}: {done} iterations, wall stress {p:.0f} Pa, unbalanced force {unbalanced:.4f}")
            return
    raise RuntimeError(f"{what}: not settled after {max_iter} iterations (wall stress {p:.0f} Pa for a goal of "
                       f"{goal:.0f} Pa, unbalanced force {unbalanced:.3f})")


def load_scene(O, path):
    """``O.load(path)``; returns the loaded scene's triaxial controller (O.load makes new
    engine objects, so references to the old ones go stale)."""
    from yade.wrapper import TriaxialStressController
    O.load(path)
    return next(e for e in O.engines if isinstance(e, TriaxialStressController))


def resume_sample(O, opts, log):
    """The sample and path state saved by ``Run.checkpoint`` in ``opts.out``."""
    import json

    with open(os.path.join(opts.out, "checkpoint.json")) as f:
        state = json.load(f)
    triax = load_scene(O, os.path.join(opts.out, "checkpoint.yade.gz"))
    if O.iter != state["iter"]:
        raise RuntimeError(f"checkpoint.yade.gz is at DEM iteration {O.iter}, checkpoint.json at {state['iter']}: "
                           "they are not from the same checkpoint")
    log(f"resuming {opts.out} at point {state['points']} ({state['phase']}, Sr {state['sr']:.3f}), DEM iteration {O.iter}")
    return Sample(O, state["spheres"], state["walls"], triax), state


def prepare(O, opts, log):
    """A cloud of ``opts.grains`` spheres, diameters uniform in [d_min, d_max], compressed by six
    walls to ``opts.confinement``: frictionless first (a dense packing), then with the friction."""
    from yade import pack, utils
    from yade.wrapper import (
        Bo1_Box_Aabb,
        Bo1_Sphere_Aabb,
        ForceResetter,
        FrictMat,
        Ig2_Box_Sphere_ScGeom,
        Ig2_Sphere_Sphere_ScGeom,
        InsertionSortCollider,
        InteractionLoop,
        Ip2_FrictMat_FrictMat_FrictPhys,
        Law2_ScGeom_FrictPhys_CundallStrack,
        NewtonIntegrator,
        TriaxialStressController,
    )
    O.reset()
    rm = 0.25 * (opts.d_min + opts.d_max)
    fuzz = (opts.d_max - opts.d_min) / (opts.d_max + opts.d_min)
    solids = opts.grains * 4.0 / 3.0 * math.pi * rm ** 3
    side = (solids / 0.15) ** (1 / 3)  # a loose cloud (porosity 0.85: makeCloud fills ~0.3 at most)
    gmat = O.materials.append(FrictMat(young=opts.young, poisson=opts.stiffness_ratio, frictionAngle=0.0,
                                       density=opts.density * opts.density_scale, label="grains"))
    wmat = O.materials.append(FrictMat(young=opts.young, poisson=opts.stiffness_ratio, frictionAngle=0.0, density=0,
                                       label="walls"))
    walls = [O.bodies.append(w) for w in utils.aabbWalls([(0, 0, 0), (side, side, side)], thickness=0, material=wmat)]
    sp = pack.SpherePack()
    sp.makeCloud((0, 0, 0), (side, side, side), rMean=rm, rRelFuzz=fuzz, num=opts.grains, seed=opts.seed)
    if len(sp) != opts.grains:
        raise RuntimeError(f"the cloud holds {len(sp)} grains, {opts.grains} were asked for")
    spheres = list(sp.toSimulation(material=gmat))
    # stiffnessUpdateInterval=1: the controller's wall stiffness is not saved by O.save; updated
    # every iteration, a scene loaded from a checkpoint moves its walls as the original would.
    triax = TriaxialStressController(thickness=0, stressMask=7, internalCompaction=False, goal1=-opts.confinement,
                                     goal2=-opts.confinement, goal3=-opts.confinement, max_vel=0.05,
                                     stiffnessUpdateInterval=1, label="triax")
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        triax,
        NewtonIntegrator(damping=opts.damping, gravity=(0, 0, 0)),
    ]
    O.dt = 0.5 * utils.PWaveTimeStep()
    settle(O, triax, opts.confinement, log, "frictionless compaction")
    # Friction on (grain-grain only: the walls stay frictionless, min rule of Ip2_FrictMat).
    O.materials[gmat].frictionAngle = math.radians(opts.friction)
    tan = math.tan(math.radians(opts.friction))
    for i in O.interactions:
        if i.isReal and i.id1 not in walls and i.id2 not in walls:
            i.phys.tangensOfFrictionAngle = tan
    settle(O, triax, opts.confinement, log, f"friction {opts.friction:g} deg")
    return Sample(O, spheres, walls, triax)


def fluid_toml(opts):
    """The [fluid] and [numerics] tables of the options' water and air."""
    return f"""[fluid]
surface_tension_n_m = {opts.surface_tension}
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = {opts.water_viscosity}
[fluid.air]
density_kg_m3 = {opts.air_density}
kinematic_viscosity_m2_s = {opts.air_viscosity}
[numerics]
tau_water = {opts.tau_water}
interface_width_lu = {opts.width}
"""


def scene_toml(opts, size, water_lo, water_hi):
    """The fluid scene: a periodic box of air with the walls' box full of water."""
    v = lambda x: "[" + ", ".join(f"{c:.9e}" for c in x) + "]"  # noqa: E731
    return f"""
# scripts/hysteresis.py: periodic box = walls' box + {opts.margin_lu} lu of air all round
[domain]
size_m = {v(size)}
dx_m = {opts.dx:.9e}
{fluid_toml(opts)}[[water]]
shape = "box"
min_m = {v(water_lo)}
max_m = {v(water_hi)}
kind = "drop"
[[materials]]
contact_angle_deg = {opts.theta}
[guards]
check_every_steps = 250
# The water books overcount for moving wet grains (docs/validation.md section 7); the
# water change is recorded in hysteresis.csv instead of stopping the run.
max_mass_drift = 10
"""


COLUMNS = ["point", "phase", "saturation", "saturation_domain", "suction_kpa", "p_cap_kpa", "p_cap_grain_kpa",
           "p_total_kpa", "p_cont_kpa", "porosity", "clusters", "bubbles", "largest_cluster_share", "unresolved_share",
           "dxi_lu", "relax_steps", "converged", "interface_speed_lu", "max_speed_lu", "unbalanced",
           "water_change_rel", "lbm_steps", "dem_iterations", "wall_s", "suction_drift_kpa", "suction_lag_kpa",
           "pressure_spread_kpa", "saturation_sharp", "bubble_volume_m3", "bubble_air_share", "cluster_median_share"]


TRACE_COLUMNS = ["point", "phase", "lbm_step", "relax_steps", "saturation", "suction_kpa", "pressure_spread_kpa",
                 "interface_speed_lu", "max_speed_lu", "unbalanced"]


def remaining_change(values):
    """What a relaxing quantity still has to go, from its last three looks (Aitken): a change
    d2 after d1 that shrinks by q = d2 / d1 each look leaves d2 q / (1 - q). NaN when the
    last changes do not shrink steadily in one direction (noise, or too few looks)."""
    if len(values) < 3 or not all(math.isfinite(v) for v in values[-3:]):
        return math.nan
    d1, d2 = values[-2] - values[-3], values[-1] - values[-2]
    if d1 == 0 or not 0 < d2 / d1 < 0.95:
        return math.nan
    q = d2 / d1
    return d2 * q / (1 - q)


def components(path, step):
    """The water clusters and air components of the analysis at LBM ``step`` from the
    server's components.csv (docs/hysteresis.md): counted cluster volumes (m^3, largest
    first), the bubbles' total volume (counted air components after the main air body, m^3),
    and the air's total volume. Empty lists and NaN when the file has no such rows."""
    water, air = [], []
    if os.path.exists(path):
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                if int(r["step"]) == step and r["counted"] == "1":
                    (water if r["kind"] == "water" else air).append((int(r["rank"]), float(r["volume_m3"])))
    water = [v for _, v in sorted(water)]
    air = [v for _, v in sorted(air)]
    return {"clusters": water, "bubble_volume": sum(air[1:]) if air else math.nan, "air_volume": sum(air) if air else math.nan}


def set_aside(path):
    """Keep a file that a resumed run rewrites as NAME.interrupted-<time>.csv: what the
    interrupted run wrote after its checkpoint is not lost."""
    root, ext = os.path.splitext(path)
    os.replace(path, f"{root}.interrupted-{time.strftime('%Y%m%d-%H%M%S')}{ext}")


class Run:
    """The coupled saturation path of a prepared sample, or of one resumed from a checkpoint
    (``state``: what ``checkpoint`` saved)."""

    def __init__(self, O, opts, sample, log, state=None):
        from lbmdem.yade import couple
        self.O, self.opts, self.sample, self.log = O, opts, sample, log
        if state is None:
            lo, hi, _ = sample.box()
            margin = opts.margin_lu * opts.dx
            self.origin = [lo[k] - margin for k in range(3)]
            size = [math.ceil((hi[k] - lo[k] + 2 * margin) / opts.dx - 1e-9) * opts.dx for k in range(3)]
            inset = opts.inset_lu * opts.dx
            water_lo = [lo[k] - self.origin[k] + inset for k in range(3)]
            water_hi = [hi[k] - self.origin[k] - inset for k in range(3)]
            self.scene = scene_toml(opts, size, water_lo, water_hi)
            self.points, self.phase, self.sr, self.wall0 = 0, "start", None, 0.0
            for i in sample.spheres:
                st = O.bodies[i].state
                st.inertia = st.inertia * opts.inertia_scale
            self.vtk_left = {"drying": list(opts.vtk_at), "wetting": sorted(opts.vtk_at)}
            self.rows = []
            self.resumed_at, self.resumed_analysis = None, None
            resume = None
        else:
            self.origin, self.scene = state["origin"], state["scene"]
            self.points, self.phase, self.sr, self.wall0 = state["points"], state["phase"], state["sr"], state["wall_s"]
            self.vtk_left, self.rows = state["vtk_left"], state["rows"]
            # What the uninterrupted run would know at this point: the fluid step of the
            # checkpoint (relaxations count from it) and the last analysis (the next shift's
            # size comes from its interface area).
            self.resumed_at, self.resumed_analysis = state["lbm_steps"], state["analysis"]
            resume = os.path.join(opts.out, "checkpoint.lbm")
        # Each exchange is exactly `exchange_steps` LBM steps; couple() cuts O.dt to fit.
        self.coupling = couple(self.scene, bodies=sample.spheres, lbm_steps=opts.exchange_steps, out_dir=opts.out,
                               origin=self.origin, backend=opts.backend, diagnostics_every=25, resume=resume)
        self.dt, self.dem_steps = self.coupling.bridge.dt, self.coupling.substeps
        if self.resumed_analysis is not None:
            self.coupling.analysis = self.resumed_analysis
        if state is not None:
            # The diagnostics cadence counts exchanges (diagnostics_every): go on counting.
            self.coupling.exchanges = state["exchanges"]
        grid = "x".join(str(x) for x in self.coupling.bridge.lattice)
        log(f"{'resumed' if state else 'coupled'}: {grid} nodes, LBM dt {self.dt:.3e} s, DEM dt {O.dt:.3e} s, "
            f"{self.dem_steps} DEM steps per exchange of {opts.exchange_steps} LBM steps")
        self.csv_path = os.path.join(opts.out, "hysteresis.csv")
        if state is not None and os.path.exists(self.csv_path):
            set_aside(self.csv_path)  # its rows past the checkpoint are the interrupted run's
        self.csv_file = open(self.csv_path, "w", newline="")  # noqa: SIM115 (open for the whole run, closed in close())
        self.csv = csv.writer(self.csv_file)
        self.csv.writerow(COLUMNS)
        self.csv.writerows(self.rows)
        self.csv_file.flush()
        frames = os.path.join(opts.out, "frames.csv")
        new = state is None or not os.path.exists(frames)
        self.frames_file = open(frames, "w" if new else "a", newline="")  # noqa: SIM115 (open for the whole run, closed in close())
        self.frames = csv.writer(self.frames_file)
        if new:
            self.frames.writerow(["phase", "saturation", "lbm_step", "file"])
        # Every convergence check of every relaxation: how each state was reached. A resumed
        # run keeps the checks up to its checkpoint and redoes the rest.
        trace = os.path.join(opts.out, "relax.csv")
        kept = []
        if state is not None and os.path.exists(trace):
            with open(trace, newline="") as f:
                old = list(csv.reader(f))[1:]
            kept = [r for r in old if int(r[2]) <= self.resumed_at]
            if len(kept) < len(old):
                set_aside(trace)
        self.trace_file = open(trace, "w", newline="")  # noqa: SIM115 (open for the whole run, closed in close())
        self.trace = csv.writer(self.trace_file)
        self.trace.writerow(TRACE_COLUMNS)
        self.trace.writerows(kept)
        self.started = time.time() - self.wall0

    def exchanges(self, k):
        if k > 0:
            self.O.run(k * self.dem_steps, True)

    def look(self, k):
        """Run k exchanges, the last with the water analysis."""
        self.exchanges(k - 1)
        self.coupling.analyse()
        self.exchanges(1)
        return self.coupling.analysis, self.coupling.last

    def saturation(self, water_volume):
        """Sr of a water volume (m^3) in the walls' box."""
        return water_volume / self.sample.pore_volume()

    def relax(self):
        """Run until converged (see scripts/hysteresis.py), at most --relax-max LBM steps
        (--start-relax-max for the start)."""
        from yade import utils
        opts = self.opts
        cap = opts.start_relax_max if self.phase == "start" else opts.relax_max
        # Before the first exchange: step 0, or the checkpoint's step for a resumed run.
        start = self.coupling.last["lbm_steps_total"] if self.coupling.last else (self.resumed_at or 0)
        k = max(1, opts.relax_every // opts.exchange_steps)
        seen = []  # the suction at every look of this relaxation
        while True:
            analysis, info = self.look(k)
            steps = info["lbm_steps_total"] - start
            interval = analysis["motion_interval"] / self.dt
            interface_speed = analysis["interface_motion"] / opts.dx / interval if interval > 0 else math.inf
            flow_speed = info["max_mach"] / math.sqrt(3.0)
            unbalanced = utils.unbalancedForce()
            pending = info["shift_pending"]
            self.trace.writerow([self.points, self.phase, info["lbm_steps_total"], steps, self.saturation(info["water_volume"]),
                                 analysis["suction"] / 1000.0, analysis["pressure_spread"] / 1000.0, interface_speed,
                                 flow_speed, unbalanced])
            self.trace_file.flush()
            # The suction settles more slowly than the interfaces stop: water still creeps
            # through the throats after the menisci look still (docs/hysteresis.md).
            suction = analysis["suction"]
            drift = abs(suction - seen[-1]) if seen and math.isfinite(suction) else math.inf
            # No cluster with bulk water at two looks in a row (the driest states): eq. 10
            # has nothing to settle, and the other conditions decide.
            unresolved = bool(seen) and not math.isfinite(suction) and not math.isfinite(seen[-1])
            seen.append(suction)
            suction_ok = unresolved or drift <= opts.suction_tol + opts.suction_rel_tol * abs(suction)
            converged = (pending == 0 and interface_speed <= opts.motion_tol and flow_speed <= opts.speed_tol
                         and unbalanced <= opts.unbalanced_tol and suction_ok)
            if converged or steps >= cap:
                return {"steps": steps, "converged": converged, "interface_speed": interface_speed,
                        "flow_speed": flow_speed, "unbalanced": unbalanced, "drift": drift, "lag": remaining_change(seen),
                        "analysis": analysis, "info": info}

    def record(self, dxi, r):
        analysis, info = r["analysis"], r["info"]
        st = stresses(self.O, self.sample.walls, self.sample.spheres, self.coupling.forces)
        sr = self.saturation(info["water_volume"])
        self.sr = sr
        kpa = lambda x: x / 1000.0  # noqa: E731
        phase = self.phase
        parts = components(os.path.join(self.opts.out, "components.csv"), analysis["step"])
        cl = parts["clusters"]
        median = sorted(cl)[len(cl) // 2] / sum(cl) if cl else math.nan
        bubble_share = parts["bubble_volume"] / parts["air_volume"] if parts["air_volume"] > 0 else math.nan
        row = [self.points, phase, sr, analysis["saturation"], kpa(analysis["suction"]), kpa(st["p_cap"]),
               kpa(st["p_cap_grain"]), kpa(-st["p"]), kpa(-st["p_cont"]), self.sample.porosity(), analysis["clusters"], analysis["bubbles"],
               analysis["largest_cluster_share"], analysis["unresolved_share"], dxi, r["steps"], int(r["converged"]),
               r["interface_speed"], r["flow_speed"], r["unbalanced"], info["water_change_rel"], info["lbm_steps_total"], self.O.iter,
               time.time() - self.started, kpa(r["drift"]), kpa(r["lag"]), kpa(analysis["pressure_spread"]),
               self.saturation(analysis["water_volume_sharp"]), parts["bubble_volume"], bubble_share, median]
        self.rows.append(row)
        self.csv.writerow(row)
        self.csv_file.flush()
        self.points += 1
        el = time.time() - self.started
        opts = self.opts
        todo = (sr - opts.sr_min + opts.sr_max - opts.sr_min) if phase != "wetting" else (opts.sr_max - sr)
        eta = el / self.points * max(0.0, todo) / (opts.dsr or 0.05)
        self.log(f"{phase:8s} Sr {sr:.3f}  s {kpa(analysis['suction']):7.3f} kPa  p_cap {kpa(st['p_cap']):7.3f} kPa "
                 f"(grain form {kpa(st['p_cap_grain']):7.3f})  clusters {analysis['clusters']:3d}  bubbles {analysis['bubbles']:3d}  "
                 f"relaxed {r['steps']} steps{'' if r['converged'] else ' (not converged)'}  "
                 f"LBM step {info['lbm_steps_total']}  elapsed {el / 60:.1f} min  ETA ~{eta / 60:.1f} min")
        for t in list(self.vtk_left.get(phase, [])):
            if (phase == "drying" and sr <= t) or (phase == "wetting" and sr >= t):
                self.vtk_left[phase].remove(t)
                self.coupling.frame()
                self.exchanges(1)
                step = self.coupling.last["lbm_steps_total"]
                self.frames.writerow([phase, sr, step, f"frame_{step:08d}.vti"])
                self.frames_file.flush()

    def checkpoint(self):
        """Fluid (checkpoint.lbm), DEM (checkpoint.yade.gz) and path (checkpoint.json) at one
        exchange boundary: the server saves the state at the end of the exchange's interval,
        YADE once it has run that interval."""
        import json
        self.coupling.checkpoint()
        self.exchanges(1)
        out = self.opts.out
        path = os.path.join(out, "checkpoint.yade.gz")
        self.O.save(path)
        # Go on from the saved scene itself, as a resumed run does: O.save leaves out part of
        # the engines' state (the triaxial controller's memory of its wall moves), so without
        # this the run that goes through and the one resumed here would part.
        self.sample.triax = load_scene(self.O, path)
        self.coupling.reattach()
        state = {"origin": self.origin, "scene": self.scene, "points": self.points,
                 "phase": self.phase, "sr": self.sr, "wall_s": time.time() - self.started, "vtk_left": self.vtk_left,
                 "rows": self.rows, "spheres": self.sample.spheres, "walls": self.sample.walls, "iter": self.O.iter,
                 "time": self.O.time, "lbm_steps": self.coupling.last["lbm_steps_total"],
                 "exchanges": self.coupling.exchanges,
                 "analysis": self.coupling.analysis}
        tmp = os.path.join(out, "checkpoint.json.tmp")
        with open(tmp, "w") as f:
            json.dump(state, f)
        os.replace(tmp, os.path.join(out, "checkpoint.json"))
        self.log(f"checkpoint at point {self.points} (DEM iteration {self.O.iter}) in {out}")

    def next_dxi(self):
        opts = self.opts
        if opts.dxi is not None:
            return opts.dxi
        area = self.coupling.analysis["interface_area"] if self.coupling.analysis else 0.0
        if area <= 0:
            return 1.0
        return min(1.0, max(0.1, opts.dsr * self.sample.pore_volume() / area / opts.dx))

    def path(self):
        opts = self.opts
        if self.points == 0:
            self.record(0.0, self.relax())
            self.phase = "drying"
            self.maybe_checkpoint()
        while self.points < opts.max_points:
            if opts.stop_after and self.points >= opts.stop_after:
                self.log(f"stopping after {self.points} points (--stop-after); resume with --resume {opts.out}")
                return False
            if self.phase in ("start", "drying") and self.sr <= opts.sr_min:
                self.phase = "wetting"
            if self.phase == "wetting" and self.sr >= opts.sr_max:
                break
            if self.phase == "start":
                self.phase = "drying"
            dxi = self.next_dxi()
            before = self.sr
            self.coupling.shift(-dxi if self.phase == "drying" else dxi)
            self.record(dxi, self.relax())
            self.maybe_checkpoint()
            if self.phase == "wetting" and self.sr <= before:
                self.log(f"wetting stalled at Sr {self.sr:.3f} (no interface left to move): stopping")
                break
        return True

    def maybe_checkpoint(self):
        k = self.opts.checkpoint_every
        if k and self.points % k == 0:
            self.checkpoint()

    def close(self):
        self.coupling.close()
        self.csv_file.close()
        self.frames_file.close()
        self.trace_file.close()
