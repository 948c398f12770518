"""YADE side of the coupling: ``couple()`` puts a running lbm-server behind YADE's spheres.

    from lbmdem.yade import couple
    coupling = couple("scene.toml", substeps=10)   # before O.run
    O.run(1000, True)
    coupling.close()                               # or let YADE exit: the server dies with it

``couple`` gathers the sphere bodies (all of them, or the ids given), starts ``lbm-server
serve`` with them (``lbmdem.Bridge``), and inserts a ``PyRunner`` named ``label`` into
``O.engines`` just before ``NewtonIntegrator``. Every ``substeps`` DEM iterations it sends the
spheres' positions, velocities and angular velocities at ``O.time``, asks the fluid to
advance ``substeps * O.dt`` seconds, and sets the returned force and torque on each sphere
with ``O.forces.setPermF/setPermT``: they hold, unchanged, for the ``substeps`` iterations
until the next exchange (``addF`` would last one iteration only). The fluid clock is checked
after every exchange to be within half an LBM step of ``O.time + substeps * O.dt``.

``couple(..., lbm_steps=N)`` instead fixes each exchange at exactly N LBM steps: it takes the
fluid's time step from the server's answer to the handshake, sets ``substeps`` to the fewest
DEM iterations of at most the current ``O.dt`` that span them, and cuts ``O.dt`` to fit
(``coupling.substeps`` says how many). Call it after ``O.dt`` is set (e.g. from
``PWaveTimeStep``).

Because the loads are permanent forces, ``utils.getStress()`` (contacts only) does not see
them.

Requests ride on the next exchange: ``coupling.shift(dxi)`` queues an interface shift of
``dxi`` lattice units (negative: evaporation, positive: condensation; paper eqs. 8-9),
``coupling.analyse()`` asks for the water analysis (``coupling.analysis``: saturation,
suction, clusters, bubbles, interface area and motion) and ``coupling.frame()`` for a VTK
frame of the fields in ``out_dir``.
"""

import atexit
import math
import os

from ._native import FLAG_ANALYSIS, FLAG_CHECKPOINT, FLAG_DIAGNOSTICS, FLAG_FRAME, Bridge, LbmdemError

__all__ = ["couple", "Coupling"]


def _scene_text(scene):
    """(TOML text, folder for relative paths) from a path or from TOML text."""
    if "\n" in scene or scene.lstrip().startswith("["):
        return scene, os.getcwd()
    try:
        with open(scene, encoding="utf-8") as f:
            return f.read(), os.path.dirname(os.path.abspath(scene))
    except OSError as e:
        raise LbmdemError(f"cannot read the scene {scene!r}: {e}") from None


def gather(bodies):
    """Flat position, velocity and angular-velocity lists [x0, y0, z0, x1, ...] of bodies.

    Components are indexed: ``list.extend(Vector3)`` ends each vector's iteration in an
    IndexError raised through Boost.Python and is ~9x slower (scripts/bench_coupling.py)."""
    pos, vel, ang = [], [], []
    for b in bodies:
        s = b.state
        p, v, w = s.pos, s.vel, s.angVel
        pos += (p[0], p[1], p[2])
        vel += (v[0], v[1], v[2])
        ang += (w[0], w[1], w[2])
    return pos, vel, ang


class Coupling:
    """A YADE scene coupled to lbm-server (see the module docs); made by ``couple``."""

    def __init__(self, scene, *, bodies=None, substeps=None, lbm_steps=None, materials=None, out_dir=None, origin=(0.0, 0.0, 0.0),
                 session=None, server=None, backend=None, diagnostics_every=0, label="lbmdem",
                 hello_timeout=300.0, step_timeout=None, resume=None):
        from yade import O
        from yade.wrapper import NewtonIntegrator, PyRunner, Sphere

        if substeps is not None and lbm_steps is not None:
            raise LbmdemError("give substeps (DEM iterations per exchange) or lbm_steps (LBM steps per exchange), not both")
        for name, v in (("substeps", substeps), ("lbm_steps", lbm_steps)):
            if v is not None and not (isinstance(v, int) and v >= 1):
                raise LbmdemError(f"{name} must be an integer >= 1, got {v!r}")
        text, scene_dir = _scene_text(scene)
        if bodies is None:
            ids = [b.id for b in O.bodies if b is not None and isinstance(b.shape, Sphere)]
        else:
            ids = list(bodies)
            for i in ids:
                b = O.bodies[i] if 0 <= i < len(O.bodies) else None
                if b is None or not isinstance(b.shape, Sphere):
                    raise LbmdemError(f"body {i} is not a sphere; only spheres can be coupled")
        if not ids:
            raise LbmdemError("no sphere bodies to couple")
        self.O = O
        self.ids = ids
        self.reattach()
        self.diagnostics_every = diagnostics_every
        self.exchanges = 0
        self.last = None
        #: The last water analysis (a dict, see ``analyse``), None before the first.
        self.analysis = None
        self._flags = 0
        self._shift = 0.0
        #: Wall time (s) spent gathering states, in the exchange call, and applying loads.
        self.timing = {"gather_s": 0.0, "exchange_s": 0.0, "server_s": 0.0, "apply_s": 0.0}
        radii = [b.shape.radius for b in self.bodies]
        pos, vel, ang = self.gather()
        self.bridge = Bridge(
            text, ids, radii, pos, materials=materials, velocities=vel, angular_velocities=ang,
            session=session, server=server, out_dir=out_dir, scene_dir=scene_dir, start_time=O.time,
            origin=list(origin), backend=backend, hello_timeout=hello_timeout, step_timeout=step_timeout,
            client=f"lbmdem.yade (YADE {_yade_version()})", resume=resume)
        if lbm_steps is None:
            self.substeps = substeps or 1
        else:
            # The fewest iterations of at most O.dt that make up lbm_steps fluid steps; the
            # tolerance keeps an O.dt already cut this way (a reloaded scene) as it is.
            span = lbm_steps * self.bridge.dt
            self.substeps = max(1, math.ceil(span / O.dt - 1e-9))
            O.dt = span / self.substeps
        self.name = f"_lbmdem_{self.bridge.session.replace('-', '_')}"
        self.label = label
        # A scene loaded with O.load still has the engine of the session it was saved from.
        O.engines = [e for e in O.engines if getattr(e, "label", None) != label]
        # PyRunner runs its command in __main__'s namespace.
        import __main__
        setattr(__main__, self.name, self)
        runner = PyRunner(command=f"{self.name}.exchange()", iterPeriod=self.substeps, initRun=True, label=label)
        engines = list(O.engines)
        at = next((k for k, e in enumerate(engines) if isinstance(e, NewtonIntegrator)), None)
        if at is None:
            self.bridge.close()
            raise LbmdemError("O.engines has no NewtonIntegrator: the coupling goes just before it")
        engines.insert(at, runner)
        O.engines = engines
        atexit.register(self.close)

    def gather(self):
        """Flat position, velocity and angular-velocity lists of the coupled spheres."""
        return gather(self.bodies)

    def exchange(self):
        """One coupling step (the PyRunner calls it every ``substeps`` iterations)."""
        import time

        O = self.O
        t0 = time.perf_counter()
        pos, vel, ang = self.gather()
        t1 = time.perf_counter()
        advance = self.substeps * O.dt
        if self.exchanges == 0 and advance < 0.5 * self.bridge.dt:
            # Legal (the fluid clock catches up exchange by exchange), but most exchanges
            # then pay for the force integration without any fluid step.
            import warnings
            warnings.warn(f"lbmdem: an exchange covers {advance:.3e} s, less than half an LBM step "
                          f"({self.bridge.dt:.3e} s): most exchanges will do no fluid step; use "
                          f"substeps >= {math.ceil(self.bridge.dt / O.dt)}", stacklevel=2)
        k = self.diagnostics_every
        flags = self._flags | (FLAG_DIAGNOSTICS if (k and self.exchanges % k == 0) else 0)
        shift, self._flags, self._shift = self._shift, 0, 0.0
        f, tq, info = self.bridge.exchange(O.time, advance, pos, vel, ang, flags=flags, dem_iteration=O.iter,
                                           shift=shift)
        t2 = time.perf_counter()
        want = O.time + advance
        if abs(info["fluid_time"] - want) > 0.5 * self.bridge.dt * (1 + 1e-9) + 1e-15 * abs(want):
            raise LbmdemError(f"fluid clock {info['fluid_time']!r} s is off the DEM's {want!r} s by more than "
                              f"half an LBM step ({self.bridge.dt} s)")
        setF, setT = O.forces.setPermF, O.forces.setPermT
        for j, i in enumerate(self.ids):
            # Tuples convert to Vector3 in C++: 2x cheaper than building Vector3s here.
            setF(i, (f[3 * j], f[3 * j + 1], f[3 * j + 2]))
            setT(i, (tq[3 * j], tq[3 * j + 1], tq[3 * j + 2]))
        t3 = time.perf_counter()
        self.exchanges += 1
        self.last = info
        if "analysis" in info:
            self.analysis = info["analysis"]
        self.forces, self.torques = f, tq
        tm = self.timing
        tm["gather_s"] += t1 - t0
        tm["exchange_s"] += t2 - t1
        tm["server_s"] += info["server_wall_s"]
        tm["apply_s"] += t3 - t2

    def shift(self, dxi):
        """Queue an interface shift of ``dxi`` lattice units for the next exchange (negative
        evaporates, positive condenses). The server applies it in sub-shifts of 0.1 lu every
        10 LBM steps; ``last['shift_pending']`` says how much is left."""
        self._shift += float(dxi)

    def analyse(self):
        """Ask for the water analysis with the next exchange (it reads the fields back:
        keep it to a low cadence). Afterwards ``analysis`` holds saturation, suction (Pa,
        paper eq. 10), clusters, bubbles, largest_cluster_share, unresolved_share,
        interface_area (m^2), interface_motion (m since the previous analysis, NaN at the
        first), motion_interval (s), kinetic_energy (J), pressure_spread (Pa: RMS deviation of
        the bulk water pressures from their cluster's mean, zero at capillary equilibrium)
        and step. The same exchange computes
        fresh diagnostics (``last['max_mach']``)."""
        self._flags |= FLAG_ANALYSIS | FLAG_DIAGNOSTICS

    def checkpoint(self):
        """Ask the server to write its whole state to ``out_dir/checkpoint.lbm`` after the next
        exchange. Save the DEM right after that exchange's interval (``O.save`` once the
        ``substeps`` iterations that follow it are done), and ``couple(..., resume=path)``
        on the loaded scene continues both (scripts/hysteresis.py does)."""
        self._flags |= FLAG_CHECKPOINT

    def reattach(self):
        """Point the coupling at the bodies of a scene reloaded with ``O.load`` in this process
        (same ids; the loaded scene keeps this coupling's engine)."""
        self.bodies = [self.O.bodies[i] for i in self.ids]

    def frame(self):
        """Ask for a VTK frame of the fields (out_dir/frame_<step>.vti) with the next exchange."""
        self._flags |= FLAG_FRAME

    def force(self, body_id):
        """The last force (N) received for a body, as a tuple."""
        j = self.ids.index(body_id)
        return tuple(self.forces[3 * j:3 * j + 3])

    def close(self):
        """End the session (the server exits), remove the engine, and zero the permanent
        forces it set. Safe to call twice."""
        bridge = getattr(self, "bridge", None)
        if bridge is None:
            return
        self.bridge = None
        bridge.close()
        O = self.O
        try:
            O.engines = [e for e in O.engines if getattr(e, "label", None) != self.label]
            from yade import Vector3
            for i in self.ids:
                O.forces.setPermF(i, Vector3(0, 0, 0))
                O.forces.setPermT(i, Vector3(0, 0, 0))
        except Exception:  # YADE may be shutting down
            pass
        import __main__
        if getattr(__main__, self.name, None) is self:
            delattr(__main__, self.name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _yade_version():
    try:
        import yade.config
        return yade.config.version
    except Exception:
        return "unknown"


def couple(scene, **kwargs):
    """Couple the spheres of the current YADE scene to lbm-server (see ``Coupling``)."""
    return Coupling(scene, **kwargs)
