"""Stresses of a wall-confined, coupled YADE sample: total, contact (Love-Weber) and capillary.

Paper eqs. 11-12: sigma_cap = sigma - sigma_cont and p_cap = tr(sigma_cap) / 3, with YADE's
sign convention (tension positive), so that a cohesive capillary effect gives p_cap > 0.

- ``sigma`` (total) is what the boundary carries: the wall contact forces,
  (1/V) sum over sphere-wall contacts of (x_c - x0) (x) f, f the force on the sphere and x_c
  the contact point. Under a stress-controlled box (TriaxialStressController) it stays at the
  confinement.
- ``sigma_cont`` is the Love-Weber stress of the contacts, -(1/V) sum over spheres and their
  contacts of l (x) f, with f the force on the sphere and l the branch vector from the contact
  point to its centre (for a sphere pair the two terms add up to (x2 - x1) (x) f2).
- ``sigma_cap_grain`` is the grain-force form, -(1/V) sum over spheres of (x_p - x0) (x) F_p
  with F_p the capillary (fluid) force from lbm-server. For spheres in equilibrium (contact
  forces + F_p = 0 each) it equals sigma - sigma_cont exactly, so the two differ by the
  inertia left in the sample: the cross-check of eq. 11.

``utils.getStress()`` cannot be used: it takes the wall's centre as a branch end, and
forces set with setPermF (the coupling's loads) are no contacts, so it does not see them.
All tensors are 3x3 nested lists in Pa; V is the box volume between the walls.
"""

__all__ = ["box_of", "stresses"]


def box_of(O, wall_ids):
    """(lower corner, upper corner, volume) of the box whose six walls (thickness 0, the order
    of ``utils.aabbWalls``: x-, x+, y-, y+, z-, z+) are ``wall_ids``."""
    p = [O.bodies[i].state.pos for i in wall_ids]
    lo = (p[0][0], p[2][1], p[4][2])
    hi = (p[1][0], p[3][1], p[5][2])
    vol = (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2])
    return lo, hi, vol


def _zero():
    return [[0.0] * 3 for _ in range(3)]


def _add_outer(m, a, b, s):
    for r in range(3):
        for c in range(3):
            m[r][c] += s * a[r] * b[c]


def mean(m):
    """tr(m) / 3."""
    return (m[0][0] + m[1][1] + m[2][2]) / 3.0


def stresses(O, wall_ids, sphere_ids, fluid_forces):
    """Total, contact and capillary stress tensors (Pa, tension positive) of the box.

    ``fluid_forces``: flat [fx0, fy0, fz0, ...] (N) in the order of ``sphere_ids`` (what
    ``Coupling.forces`` holds). Returns a dict with ``sigma``, ``sigma_cont``, ``sigma_cap``
    (eq. 11), ``sigma_cap_grain`` and their means ``p``, ``p_cont``, ``p_cap`` (eq. 12),
    ``p_cap_grain``, plus ``volume`` (m^3)."""
    lo, hi, vol = box_of(O, wall_ids)
    x0 = [0.5 * (lo[a] + hi[a]) for a in range(3)]
    walls = set(wall_ids)
    total, cont, grain = _zero(), _zero(), _zero()
    for i in O.interactions:
        if not i.isReal:
            continue
        f2 = i.phys.normalForce + i.phys.shearForce  # the force on id2 (YADE's Law2 convention)
        b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
        cp = i.geom.contactPoint
        w1, w2 = i.id1 in walls, i.id2 in walls
        if w1 and w2:
            continue
        if w1 or w2:
            # sphere-wall: f the force on the sphere, l from the contact point to its centre
            s, f = (b2, f2) if w1 else (b1, -f2)
            xs = s.state.pos
            _add_outer(total, [cp[a] - x0[a] for a in range(3)], f, 1.0)
            _add_outer(cont, [xs[a] - cp[a] for a in range(3)], f, -1.0)
        else:
            x1, x2 = b1.state.pos, b2.state.pos
            _add_outer(cont, [x2[a] - x1[a] for a in range(3)], f2, -1.0)
    for j, sid in enumerate(sphere_ids):
        x = O.bodies[sid].state.pos
        F = fluid_forces[3 * j:3 * j + 3]
        _add_outer(grain, [x[a] - x0[a] for a in range(3)], F, -1.0)
    for m in (total, cont, grain):
        for r in range(3):
            for c in range(3):
                m[r][c] /= vol
    # All three are x (x) f sums, so sigma - sigma_cont = sigma_cap_grain holds term by term
    # for spheres in equilibrium; report symmetric parts (the antisymmetric ones are torques).
    for m in (total, cont, grain):
        for r in range(3):
            for c in range(r + 1, 3):
                m[r][c] = m[c][r] = 0.5 * (m[r][c] + m[c][r])
    cap = [[total[r][c] - cont[r][c] for c in range(3)] for r in range(3)]
    return {"sigma": total, "sigma_cont": cont, "sigma_cap": cap, "sigma_cap_grain": grain,
            "p": mean(total), "p_cont": mean(cont), "p_cap": mean(cap), "p_cap_grain": mean(grain),
            "volume": vol}
