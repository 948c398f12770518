"""What every DEM module of lbmdem (``lbmdem.yade``, ``lbmdem.lammps``) does the same way:
open the ``Bridge``, choose the exchange interval, queue requests (interface shifts, the
water analysis, frames, checkpoints) for the next exchange, exchange, check the fluid's
clock, and keep the last loads, the last reply and the time spent.

A DEM module subclasses ``Coupling`` and adds only what its DEM code needs: reading the
grains' states and applying the loads, and the hook that calls ``exchange_states`` every
``substeps`` DEM steps.
"""

import math
import time
import warnings

from ._native import FLAG_ANALYSIS, FLAG_CHECKPOINT, FLAG_DIAGNOSTICS, FLAG_FRAME, Bridge, LbmdemError, scene_text

__all__ = ["Coupling", "check_interval"]


def check_interval(substeps, lbm_steps):
    """Refuse both or a bad value of substeps (DEM steps per exchange) and lbm_steps (LBM
    steps per exchange)."""
    if substeps is not None and lbm_steps is not None:
        raise LbmdemError("give substeps (DEM iterations per exchange) or lbm_steps (LBM steps per exchange), not both")
    for name, v in (("substeps", substeps), ("lbm_steps", lbm_steps)):
        if v is not None and not (isinstance(v, int) and v >= 1):
            raise LbmdemError(f"{name} must be an integer >= 1, got {v!r}")


class Coupling:
    """The DEM-independent half of a coupling (see the module docs)."""

    def open(self, scene, ids, radii, pos, vel, ang, *, client, start_time, diagnostics_every=0, origin=(0.0, 0.0, 0.0), **bridge):
        """Start the server with these grains (flat SI lists in the order of ``ids``);
        ``bridge`` are ``Bridge``'s keyword options (materials, session, server, out_dir,
        backend, hello_timeout, step_timeout, resume)."""
        text, scene_dir = scene_text(scene)
        self.ids = list(ids)
        self.diagnostics_every = diagnostics_every
        self.exchanges = 0
        #: The reply of the last exchange (a dict, see ``Bridge.exchange``), None before the first.
        self.last = None
        #: The last water analysis (a dict, see ``analyse``), None before the first.
        self.analysis = None
        self._flags = 0
        self._shift = 0.0
        #: Wall time (s) spent gathering states, in the exchange call, and applying loads.
        self.timing = {"gather_s": 0.0, "exchange_s": 0.0, "server_s": 0.0, "apply_s": 0.0}
        self.forces = self.torques = self.state = None
        self.bridge = Bridge(text, self.ids, radii, pos, velocities=vel, angular_velocities=ang, scene_dir=str(scene_dir),
                             start_time=start_time, origin=list(origin), client=client, **bridge)

    def interval(self, substeps, lbm_steps, dem_dt):
        """``(substeps, dem_dt)``: as given, or, for ``lbm_steps``, the fewest DEM steps of at
        most ``dem_dt`` that make up lbm_steps fluid steps, and the DEM step cut to fit (the
        tolerance keeps a step already cut this way, as in a reloaded scene, as it is)."""
        if lbm_steps is None:
            return substeps or 1, dem_dt
        span = lbm_steps * self.bridge.dt
        n = max(1, math.ceil(span / dem_dt - 1e-9))
        return n, span / n

    def exchange_states(self, time_s, advance, pos, vel, ang, iteration, gathered):
        """One exchange of the gathered states (flat SI lists) at DEM time ``time_s`` for
        ``advance`` seconds; ``gathered`` is the perf_counter reading before the gather.
        Returns the flat forces and torques; the caller applies them and calls
        ``applied(t)`` with the perf_counter reading after."""
        t1 = time.perf_counter()
        if self.exchanges == 0 and advance < 0.5 * self.bridge.dt:
            # Legal (the fluid clock catches up exchange by exchange), but most exchanges
            # then pay for the force integration without any fluid step.
            warnings.warn(f"lbmdem: an exchange covers {advance:.3e} s, less than half an LBM step "
                          f"({self.bridge.dt:.3e} s): most exchanges will do no fluid step; use "
                          f"substeps >= {math.ceil(self.bridge.dt / (advance / self.substeps))}", stacklevel=3)
        k = self.diagnostics_every
        flags = self._flags | (FLAG_DIAGNOSTICS if (k and self.exchanges % k == 0) else 0)
        shift, self._flags, self._shift = self._shift, 0, 0.0
        f, tq, info = self.bridge.exchange(time_s, advance, pos, vel, ang, flags=flags, dem_iteration=iteration, shift=shift)
        self._t2 = time.perf_counter()
        want = time_s + advance
        if abs(info["fluid_time"] - want) > 0.5 * self.bridge.dt * (1 + 1e-9) + 1e-15 * abs(want):
            raise LbmdemError(f"fluid clock {info['fluid_time']!r} s is off the DEM's {want!r} s by more than "
                              f"half an LBM step ({self.bridge.dt} s)")
        self.exchanges += 1
        #: The last exchange's states as sent: (DEM time, positions, velocities, angular
        #: velocities), flat SI lists; ``forces`` and ``torques`` are the loads they gave.
        self.state = (time_s, pos, vel, ang)
        self.last = info
        if "analysis" in info:
            self.analysis = info["analysis"]
        self.forces, self.torques = f, tq
        tm = self.timing
        tm["gather_s"] += t1 - gathered
        tm["exchange_s"] += self._t2 - t1
        tm["server_s"] += info["server_wall_s"]
        return f, tq

    def applied(self, t3):
        """Book the time spent applying the last loads (perf_counter reading after it)."""
        self.timing["apply_s"] += t3 - self._t2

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
        the bulk water pressures from their cluster's mean, zero at capillary equilibrium),
        water_volume_sharp (m^3 inside phi = 1/2; ``last['water_volume']`` is the sum of phi)
        and step. The same exchange computes fresh diagnostics (``last['max_mach']``)."""
        self._flags |= FLAG_ANALYSIS | FLAG_DIAGNOSTICS

    def checkpoint(self):
        """Ask the server to write its whole state to ``out_dir/checkpoint.lbm`` after the next
        exchange; ``resume=path`` on a new coupling of the DEM state saved right after that
        exchange's interval continues both."""
        self._flags |= FLAG_CHECKPOINT

    def frame(self):
        """Ask for a VTK frame of the fields (out_dir/frame_<step>.vti) with the next exchange."""
        self._flags |= FLAG_FRAME

    def force(self, grain_id):
        """The last force (N) received for a grain, as a tuple."""
        j = self.ids.index(grain_id)
        return tuple(self.forces[3 * j:3 * j + 3])

    def torque(self, grain_id):
        """The last torque (N m, about the centre) received for a grain, as a tuple."""
        j = self.ids.index(grain_id)
        return tuple(self.torques[3 * j:3 * j + 3])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
