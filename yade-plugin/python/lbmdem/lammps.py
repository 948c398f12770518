"""LAMMPS side of the coupling: ``couple()`` puts a running lbm-server behind LAMMPS's
granular atoms, as ``lbmdem.yade`` does behind YADE's spheres.

    from lbmdem.lammps import couple, granular_box, open_lammps
    lmp = open_lammps()                          # or lammps.lammps() where liblammps.so exists
    granular_box(lmp, (sx, sy, sz))              # units si, atom_style sphere, periodic box
    lmp.commands_string(SETUP)                   # atoms, pair style, fix nve/sphere
    coupling = couple(lmp, "scene.toml", substeps=10)
    coupling.run(1000)                           # lmp.command("run 1000"), then raise a failed exchange
    coupling.close()

``couple`` takes the atoms (all of them, or the atom ids given), starts ``lbm-server serve``
with them (``lbmdem.Bridge``), and adds ``fix ID all external pf/callback 1 1`` with a
Python callback. Every ``substeps`` timesteps the callback sends the atoms' positions,
velocities and angular velocities at the current time, asks the fluid to advance
``substeps * dt`` seconds, and puts the returned forces in the fix's external-force array
(which LAMMPS adds every step, so they hold unchanged until the next exchange) and the
torques into the per-atom torque every step. These are the conventions of lbmdem.yade:
the same lag (loads of the interval just computed, applied over the next), the same fluid
clock check, the same request methods (``shift``, ``analyse``, ``frame``, ``checkpoint``)
and the same ``last``, ``analysis`` and ``timing`` (``lbmdem.coupling.Coupling``), and the
same refusal of an exchange interval at which a free atom would go unstable
(``allow_unstable=True`` runs it anyway; LAMMPS's spheres are taken solid, I = 2/5 m r^2).

What LAMMPS needs:
- ``units si`` (the protocol is SI; other unit styles are refused) and an atom style with
  radius, omega and torque (``atom_style sphere``), ``atom_modify map array`` or ``yes``;
- one MPI rank (the exchange reads all atoms on this rank; several ranks are refused);
- an integrator that turns force and torque into motion (``fix nve/sphere``).
The fix's callback runs in LAMMPS's post_force, where positions are those of the new step
and velocities half a step behind (velocity Verlet), as in YADE's leapfrog: the same state
is sent. LAMMPS re-runs post_force at the setup of every ``run``; a callback for a step
already exchanged applies the loads it has instead of exchanging again.

A failed exchange (the server refused a request, died or stalled, the fluid blew up) stops
the run at that step through ``fix ID_halt`` (LAMMPS drops exceptions raised in a callback
and allows no command during a run); ``coupling.run`` then raises it. LAMMPS from Debian
(python3-lammps 20220106) stops the whole process on an input error (it is built without
C++ exceptions), with the reason on its screen: keep the screen on while writing an input.
"""

import atexit
import contextlib
import time

import numpy as np

from . import coupling
from ._native import LbmdemError

__all__ = ["couple", "granular_box", "open_lammps", "Coupling"]


def open_lammps(cmdargs=None):
    """A ``lammps.lammps`` instance. Debian's python3-lammps loads ``liblammps.so``, which
    only the development package provides (liblammps0 ships ``liblammps.so.0``): when the
    plain load fails, the versioned library is loaded in its place."""
    import lammps
    import lammps.core

    try:
        return lammps.lammps(cmdargs=cmdargs)
    except OSError as e:
        if "liblammps.so" not in str(e):
            raise
    real = lammps.core.CDLL

    def versioned(name, *args, **kwargs):
        return real("liblammps.so.0" if name == "liblammps.so" else name, *args, **kwargs)

    lammps.core.CDLL = versioned
    try:
        return lammps.lammps(cmdargs=cmdargs)
    finally:
        lammps.core.CDLL = real


def granular_box(lmp, size):
    """Open an empty periodic box of ``size`` (m, 3 numbers, the fluid box's) as ``couple``
    needs it: ``units si``, ``atom_style sphere`` (radius, omega, torque), an atom map (the
    coupling finds atoms by tag), velocities on ghost atoms (the granular pair styles ask for
    them) and one atom type. Atoms, pair style and fixes follow as usual."""
    sx, sy, sz = size
    lmp.commands_string(f"""
units si
atom_style sphere
atom_modify map array
boundary p p p
comm_modify vel yes
region box block 0 {sx!r} 0 {sy!r} 0 {sz!r}
create_box 1 box
""")


def _lammps_version(lmp):
    try:
        return str(lmp.version())
    except Exception:
        return "unknown"


class Coupling(coupling.Coupling):
    """A LAMMPS run coupled to lbm-server (see the module docs); made by ``couple``."""

    def __init__(self, lmp, scene, *, atoms=None, substeps=None, lbm_steps=None, materials=None, out_dir=None,
                 origin=(0.0, 0.0, 0.0), session=None, server=None, backend=None, diagnostics_every=0, fix_id="lbmdem",
                 hello_timeout=300.0, step_timeout=None, resume=None, allow_unstable=False):
        coupling.check_interval(substeps, lbm_steps)
        self.lmp = lmp
        if lmp.extract_setting("world_size") != 1:
            raise LbmdemError("lbmdem.lammps couples a LAMMPS run on one MPI rank; this one has "
                              f"{lmp.extract_setting('world_size')}")
        units = lmp.extract_global("units")
        if units != "si":
            raise LbmdemError(f"lbmdem.lammps needs `units si` (the protocol is SI); this LAMMPS run has units {units!r}")
        for name in ("radius", "omega", "torque"):
            if not lmp.extract_setting(f"{name}_flag"):
                raise LbmdemError(f"the atom style has no per-atom {name}: use `atom_style sphere`")
        tags = self._tags()
        if atoms is None:
            ids = sorted(int(t) for t in tags)
        else:
            ids = [int(i) for i in atoms]
            missing = sorted(set(ids) - {int(t) for t in tags})
            if missing:
                raise LbmdemError(f"atoms {missing[:10]} do not exist in this LAMMPS run")
        if not ids:
            raise LbmdemError("no atoms to couple")
        self.ids = ids
        self._ids = np.asarray(ids, dtype=np.int64)
        self._perm = None
        self.fix_id = fix_id
        perm = self.order()
        radius = lmp.numpy.extract_atom("radius")[: len(tags)]
        pos, vel, ang = self._states(perm)
        t0 = self.dem_time()
        self.open(scene, ids, radius[perm].tolist(), pos, vel, ang, client=f"lbmdem.lammps (LAMMPS {_lammps_version(lmp)})",
                  start_time=t0, diagnostics_every=diagnostics_every, origin=origin, materials=materials, session=session,
                  server=server, out_dir=out_dir, backend=backend, hello_timeout=hello_timeout, step_timeout=step_timeout,
                  resume=resume)
        dt = lmp.extract_global("dt")
        self.substeps, cut = self.interval(substeps, lbm_steps, dt)
        if not allow_unstable:
            mass = lmp.numpy.extract_atom("rmass")[: len(tags)][perm]
            r = radius[perm]
            # atom_style sphere: solid spheres, I = 2/5 m r^2.
            self.check_stability(ids, mass.tolist(), (0.4 * mass * r * r).tolist(), r.tolist(), self.substeps * cut)
        if cut != dt:
            lmp.command(f"timestep {cut!r}")
        self._start_step = lmp.extract_global("ntimestep")
        self._last_step = None
        n = len(ids)
        self._f = np.zeros((n, 3))
        self._t = np.zeros((n, 3))
        # LAMMPS ignores an exception raised in the callback and allows no command during a
        # run; a string variable it may set, watched by fix halt, stops the run instead.
        self._error = None
        lmp.commands_string(f"""
variable {fix_id}_failed string 0
variable {fix_id}_halt equal v_{fix_id}_failed
fix {fix_id}_halt all halt 1 v_{fix_id}_halt > 0 error soft message yes
fix {fix_id} all external pf/callback 1 1
""")
        lmp.set_fix_external_callback(fix_id, self._callback, None)
        atexit.register(self.close)

    def _tags(self):
        nlocal = self.lmp.extract_global("nlocal")
        return self.lmp.numpy.extract_atom("id")[:nlocal]

    def order(self, tags=None):
        """Local atom index of each coupled id, in coupling order (LAMMPS reorders atoms)."""
        tags = self._tags() if tags is None else tags
        by_tag = np.argsort(tags)
        at = np.searchsorted(tags[by_tag], self._ids)
        at = np.minimum(at, len(tags) - 1)
        perm = by_tag[at]
        if not np.array_equal(tags[perm], self._ids):
            gone = self._ids[tags[perm] != self._ids]
            raise LbmdemError(f"coupled atoms {gone[:10].tolist()} are gone from this LAMMPS run (lost through a "
                              "non-periodic boundary, or deleted)")
        return perm

    def _states(self, perm):
        lmp = self.lmp
        x = lmp.numpy.extract_atom("x")
        v = lmp.numpy.extract_atom("v")
        w = lmp.numpy.extract_atom("omega")
        # Fresh contiguous float64 arrays: Bridge.exchange copies them as buffers.
        return x[perm].ravel(), v[perm].ravel(), w[perm].ravel()

    def dem_time(self):
        """The LAMMPS time (s) at the current timestep."""
        lmp = self.lmp
        return lmp.extract_global("atime") + (lmp.extract_global("ntimestep") - lmp.extract_global("atimestep")) * lmp.extract_global("dt")

    def _callback(self, caller, ntimestep, nlocal, tag, x, fext):
        if self._error is not None:
            return
        try:
            self._step(ntimestep, tag[:nlocal], fext)
        except BaseException as e:
            self._error = e
            self.lmp.set_variable(f"{self.fix_id}_failed", "1")
            raise

    def check(self):
        """Raise the error that stopped the last run, if one did (``run`` does this)."""
        if self._error is not None:
            raise self._error

    def run(self, steps):
        """``run steps`` in LAMMPS, then raise the error of a failed exchange: a plain
        ``lmp.command("run N")`` stops at the failing step too (fix halt), but only prints
        the error."""
        self.check()
        self.lmp.command(f"run {int(steps)}")
        self.check()

    def _step(self, ntimestep, tags, fext):
        t0 = time.perf_counter()
        tags = np.asarray(tags)
        # LAMMPS reorders its atoms only now and then (sorting, migration): keep the order
        # while it holds (one comparison) instead of sorting at every step.
        perm = self._perm
        if perm is None or int(perm.max()) >= len(tags) or not np.array_equal(tags[perm], self._ids):
            perm = self._perm = self.order(tags)
        if ntimestep != self._last_step and (ntimestep - self._start_step) % self.substeps == 0:
            pos, vel, ang = self._states(perm)
            dt = self.lmp.extract_global("dt")
            f, tq = self.exchange_states(self.dem_time(), self.substeps * dt, pos, vel, ang, ntimestep, t0)
            self._f = np.asarray(f).reshape(-1, 3)
            self._t = np.asarray(tq).reshape(-1, 3)
            self._last_step = ntimestep
            fext[:, :] = 0.0
            fext[perm] = self._f
            self.applied(time.perf_counter())
        elif ntimestep == self._last_step:
            # A second post_force for the same step (the setup of a new run): same forces.
            fext[:, :] = 0.0
            fext[perm] = self._f
        # The torque array is cleared and recomputed every step; fix external carries
        # forces only, so the torques are added here each step.
        torque = self.lmp.numpy.extract_atom("torque")
        torque[perm] += self._t

    def close(self):
        """End the session (the server exits) and remove the fix. Safe to call twice."""
        bridge = getattr(self, "bridge", None)
        if bridge is None:
            return
        self.bridge = None
        bridge.close()
        with contextlib.suppress(Exception):  # LAMMPS may be closed already
            self.lmp.commands_string(f"unfix {self.fix_id}\nunfix {self.fix_id}_halt")


def couple(lmp, scene, **kwargs):
    """Couple the granular atoms of a LAMMPS instance to lbm-server (see ``Coupling``)."""
    return Coupling(lmp, scene, **kwargs)

