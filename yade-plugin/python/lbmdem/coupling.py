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

__all__ = ["Coupling", "STABLE_GAIN", "check_interval", "exchange_gain", "largest_stable_interval"]

#: The largest exchange gain (``exchange_gain``) a coupling may run at. The explicit coupling
#: holds the fluid's load of one exchange over the next interval; a free grain set moving in
#: still water went unstable (its speed reversing and growing) above a gain of 1.47 in
#: translation and 1.68 in rotation and stayed stable up to 1.21 and 1.56, at grain densities
#: of 0.03-1 times 2600 kg/m^3 and intervals of 1-200 LBM steps (docs/model.md, "Coupling
#: stability"; ``scripts/grain_stability.py --sample free``).
STABLE_GAIN = 1.3


def check_interval(substeps, lbm_steps):
    """Refuse both or a bad value of substeps (DEM steps per exchange) and lbm_steps (LBM
    steps per exchange)."""
    if substeps is not None and lbm_steps is not None:
        raise LbmdemError("give substeps (DEM iterations per exchange) or lbm_steps (LBM steps per exchange), not both")
    for name, v in (("substeps", substeps), ("lbm_steps", lbm_steps)):
        if v is not None and not (isinstance(v, int) and v >= 1):
            raise LbmdemError(f"{name} must be an integer >= 1, got {v!r}")


def exchange_gain(mass, inertia, radius, interval, water_density, water_viscosity):
    """``(translation, rotation)``: the share of a free grain's velocity (spin) that the water
    takes away within one exchange interval (s) when the grain starts moving, from the
    impulse of an impulsively started sphere: Stokes drag, its unsteady (Basset) part and
    the added mass, ``6 pi mu R (T + 2 R sqrt(T / (pi nu))) + rho V / 2`` over m, and in
    rotation ``8 pi mu R^3 (T + 2/3 R sqrt(T / (pi nu)))`` over I. Within 12 % of what the
    lattice gives from 10 LBM steps on, and above it for shorter intervals, where the
    lattice's response is still building up at the speed of sound (docs/model.md)."""
    mu = water_density * water_viscosity
    t, r = interval, radius
    memory = r * math.sqrt(t / (math.pi * water_viscosity))
    added = 0.5 * water_density * 4.0 / 3.0 * math.pi * r ** 3
    translation = (6.0 * math.pi * mu * r * (t + 2.0 * memory) + added) / mass
    rotation = 8.0 * math.pi * mu * r ** 3 * (t + 2.0 / 3.0 * memory) / inertia
    return translation, rotation


def largest_stable_interval(mass, inertia, radius, water_density, water_viscosity):
    """The longest interval (s) whose ``exchange_gain`` stays at ``STABLE_GAIN``; 0 when the
    added mass alone passes it (the gain grows with the interval)."""
    def gain(t):
        return max(exchange_gain(mass, inertia, radius, t, water_density, water_viscosity))
    if gain(0.0) >= STABLE_GAIN:
        return 0.0
    lo, hi = 0.0, 1e-12
    while gain(hi) < STABLE_GAIN:
        lo, hi = hi, 2.0 * hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gain(mid) < STABLE_GAIN else (lo, mid)
    return lo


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

    def check_stability(self, ids, masses, inertias, radii, interval):
        """Refuse an exchange interval (s) at which a grain, were it free, would go unstable:
        ``exchange_gain`` above ``STABLE_GAIN`` (translation or rotation). Names the grain,
        the gain, the limit and the longest stable interval. A grain held by its contacts
        can stay stable beyond it (docs/model.md), but any grain may come free."""
        rho, nu = self.bridge.water_density, self.bridge.water_viscosity
        worst = None
        for i, m, inertia, r in zip(ids, masses, inertias, radii, strict=True):
            if not (m > 0 and inertia > 0):
                continue
            gains = exchange_gain(m, inertia, r, interval, rho, nu)
            g = max(gains)
            if g > STABLE_GAIN and (worst is None or g > worst[0]):
                worst = (g, i, m, inertia, r, "translation" if gains[0] >= gains[1] else "rotation")
        if worst is None:
            return
        g, i, m, inertia, r, kind = worst
        t_max = largest_stable_interval(m, inertia, r, rho, nu)
        steps = t_max / self.bridge.dt
        if t_max == 0.0:
            fix = (f"no interval is stable for it (the water's added mass alone passes the limit): give it a density "
                   f"above {rho / (2.0 * STABLE_GAIN):.0f} kg/m^3")
        elif steps < 1:
            fix = f"even one LBM step ({self.bridge.dt:.3e} s) is too long for it: make it heavier or the water less viscous"
        else:
            fix = f"exchange at most every {t_max:.3e} s ({math.floor(steps)} LBM steps: lbm_steps <= {math.floor(steps)})"
        message = (f"grain {i} (mass {m:.3e} kg, radius {r:.3e} m): an exchange interval of {interval:.3e} s "
                   f"({interval / self.bridge.dt:.3g} LBM steps) has a {kind} gain of {g:.2f}, above the stable limit "
                   f"{STABLE_GAIN} of the explicit coupling (a free grain would oscillate and grow: docs/model.md, "
                   f"'Coupling stability'); {fix}, or pass allow_unstable=True to run it anyway")
        self.bridge.close()
        raise LbmdemError(message)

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
