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

``couple`` refuses an exchange interval at which a free grain of the coupled ones would go
unstable under the explicit coupling (``lbmdem.coupling.check_stability``: the message names
the grain and the longest stable interval); ``allow_unstable=True`` runs it anyway, for
stability studies. Grains with all six degrees of freedom blocked are not checked.

Because the loads are permanent forces, ``utils.getStress()`` (contacts only) does not see
them.

Requests ride on the next exchange: ``coupling.shift(dxi)`` queues an interface shift of
``dxi`` lattice units (negative: evaporation, positive: condensation; paper eqs. 8-9),
``coupling.analyse()`` asks for the water analysis (``coupling.analysis``: saturation,
suction, clusters, bubbles, interface area and motion) and ``coupling.frame()`` for a VTK
frame of the fields in ``out_dir``.
"""

import atexit
import time

from . import coupling
from ._native import LbmdemError

__all__ = ["couple", "Coupling"]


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


class Coupling(coupling.Coupling):
    """A YADE scene coupled to lbm-server (see the module docs); made by ``couple``. The
    requests (``shift``, ``analyse``, ``frame``, ``checkpoint``), ``last``, ``analysis``,
    ``timing``, ``force`` and ``torque`` are those of ``lbmdem.coupling.Coupling``."""

    def __init__(self, scene, *, bodies=None, substeps=None, lbm_steps=None, materials=None, out_dir=None, origin=(0.0, 0.0, 0.0),
                 session=None, server=None, backend=None, diagnostics_every=0, label="lbmdem",
                 hello_timeout=300.0, step_timeout=None, resume=None, allow_unstable=False):
        from yade import O
        from yade.wrapper import NewtonIntegrator, PyRunner, Sphere

        coupling.check_interval(substeps, lbm_steps)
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
        radii = [b.shape.radius for b in self.bodies]
        pos, vel, ang = self.gather()
        self.open(scene, ids, radii, pos, vel, ang, client=f"lbmdem.yade (YADE {_yade_version()})", start_time=O.time,
                  diagnostics_every=diagnostics_every, origin=origin, materials=materials, session=session, server=server,
                  out_dir=out_dir, backend=backend, hello_timeout=hello_timeout, step_timeout=step_timeout, resume=resume)
        self.substeps, dt = self.interval(substeps, lbm_steps, O.dt)
        if not allow_unstable:
            # Grains with every degree of freedom blocked do not move under the loads.
            free = [b for b in self.bodies if b.state.blockedDOFs != "xyzXYZ"]
            self.check_stability([b.id for b in free], [b.state.mass for b in free], [min(b.state.inertia) for b in free],
                                 [b.shape.radius for b in free], self.substeps * dt)
        if dt != O.dt:
            O.dt = dt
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
        O = self.O
        t0 = time.perf_counter()
        pos, vel, ang = self.gather()
        f, tq = self.exchange_states(O.time, self.substeps * O.dt, pos, vel, ang, O.iter, t0)
        setF, setT = O.forces.setPermF, O.forces.setPermT
        for j, i in enumerate(self.ids):
            # Tuples convert to Vector3 in C++: 2x cheaper than building Vector3s here.
            setF(i, (f[3 * j], f[3 * j + 1], f[3 * j + 2]))
            setT(i, (tq[3 * j], tq[3 * j + 1], tq[3 * j + 2]))
        self.applied(time.perf_counter())

    def checkpoint(self):
        """Ask the server to write its whole state to ``out_dir/checkpoint.lbm`` after the next
        exchange. Save the DEM right after that exchange's interval (``O.save`` once the
        ``substeps`` iterations that follow it are done), and ``couple(..., resume=path)``
        on the loaded scene continues both (scripts/hysteresis.py does)."""
        super().checkpoint()

    def reattach(self):
        """Point the coupling at the bodies of a scene reloaded with ``O.load`` in this process
        (same ids; the loaded scene keeps this coupling's engine)."""
        self.bodies = [self.O.bodies[i] for i in self.ids]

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


def _yade_version():
    try:
        import yade.config
        return yade.config.version
    except Exception:
        return "unknown"


def couple(scene, **kwargs):
    """Couple the spheres of the current YADE scene to lbm-server (see ``Coupling``)."""
    return Coupling(scene, **kwargs)
