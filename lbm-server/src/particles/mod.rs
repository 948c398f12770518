//! Spherical grains in the lattice: the solid map, and the geometry the wetting rule needs.
//!
//! Positions are node coordinates (lattice units, node i at x = i), index space is periodic
//! on every axis, so a grain near a face has its periodic image painted on the other side
//! (on an axis closed by walls, grains must keep clear of the wall layers: scenes check it).

use crate::grid::{Dims, Setup, FLUID};

pub mod contact_line;
pub mod load_mean;
pub mod loads;
pub mod solid_map;
pub mod sphere;

pub use loads::GrainLoad;
pub use solid_map::{Remap, SolidMap};
pub use sphere::Sphere;

/// Minimum-image offset from `c` to node coordinates `x` in a periodic box.
#[inline]
pub fn min_image(dims: Dims, x: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let len = [dims.nx as f64, dims.ny as f64, dims.nz as f64];
    std::array::from_fn(|a| {
        let v = x[a] - c[a];
        // Within a quarter box (a grain's own nodes, nearly every call) the image is v itself
        // and the division is skipped; the round below would give the same.
        if v.abs() < 0.25 * len[a] {
            v
        } else {
            v - len[a] * (v / len[a]).round()
        }
    })
}

/// Mark the nodes whose centre lies inside a sphere as solid of its material and record
/// the owner (grain index + 1) of each painted node in `setup.owner`.
pub fn paint(setup: &mut Setup, spheres: &[Sphere]) {
    let dims = setup.dims;
    let n = [dims.nx as i64, dims.ny as i64, dims.nz as i64];
    for (g, s) in spheres.iter().enumerate() {
        let lo: Vec<i64> = (0..3).map(|a| (s.centre[a] - s.radius).floor() as i64).collect();
        let hi: Vec<i64> = (0..3).map(|a| (s.centre[a] + s.radius).ceil() as i64).collect();
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let d = [x as f64 - s.centre[0], y as f64 - s.centre[1], z as f64 - s.centre[2]];
                    if d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < s.radius * s.radius {
                        let k = dims.index(x.rem_euclid(n[0]) as usize, y.rem_euclid(n[1]) as usize, z.rem_euclid(n[2]) as usize);
                        setup.flags[k] = s.material + 1;
                        setup.owner[k] = g as u32 + 1;
                    }
                }
            }
        }
    }
    setup.grains = spheres.to_vec();
    let stencils = SealingStencils::new(&setup.params);
    let (flags, owner) = (&setup.flags, &setup.owner);
    let sealed: Vec<(usize, u32)> = (0..dims.count())
        .filter(|&k| flags[k] == FLUID)
        .filter_map(|k| sealing_owner(dims, &stencils, owner, spheres, k, |m| flags[m] != FLUID).map(|o| (k, o)))
        .collect();
    for (k, o) in sealed {
        setup.flags[k] = spheres[o as usize - 1].material + 1;
        setup.owner[k] = o;
    }
}

/// The neighbourhoods the sealing rule looks at: the hydrodynamic stencil and the phase
/// field's (their union is where a sealed node's owner is looked for).
#[derive(Clone, Debug)]
pub struct SealingStencils {
    pub hydro: Vec<[i32; 3]>,
    pub phase: Vec<[i32; 3]>,
}

impl SealingStencils {
    pub fn new(p: &crate::physics::params::LatticeParams) -> Self {
        let moving = |k| crate::lattice::Lattice::new(k).e.into_iter().filter(|e| *e != [0, 0, 0]).collect();
        SealingStencils { hydro: moving(p.lattice_g), phase: moving(p.lattice_h) }
    }

    /// Every offset of either stencil, each once.
    pub fn union(&self) -> Vec<[i32; 3]> {
        let mut u = self.hydro.clone();
        u.extend(self.phase.iter().filter(|e| !self.hydro.contains(e)));
        u
    }
}

/// Whether node `n`, outside every grain, is a sealed pocket: in the hydrodynamic stencil
/// or in the phase field's, no neighbour is fluid (`solid(m)` says which are solid, grains
/// and walls alike), and at least one neighbour is a grain's. Such a node, typically at the
/// contact of two grains, has no link to any fluid in one of the two lattices, so that
/// field has no dynamics there. With no hydrodynamic link, a moving grain that uncovered
/// one refilled it with nothing to average (phi 0 beside wetted solids), which blew up to
/// 1e18 m/s within two steps (docs/validation.md). With hydrodynamic links but no
/// phase-field link (a node deep in a contact's wedge, whose D3Q19 neighbours are fluid only
/// along a diagonal), phi there is frozen while the surface-tension force on it is not: the
/// 50-grain --medium run blew up from such a node 130 steps after an interface shift
/// (docs/hysteresis.md). It is painted solid, owned by the grain whose surface is nearest
/// among its neighbours' owners (ties: lower index). Returns that owner (grain index + 1),
/// or None if `n` is not sealed.
pub fn sealing_owner(
    dims: Dims,
    stencils: &SealingStencils,
    owner: &[u32],
    grains: &[Sphere],
    n: usize,
    solid: impl Fn(usize) -> bool,
) -> Option<u32> {
    let open = |st: &[[i32; 3]]| st.iter().any(|&e| !solid(dims.neighbour(n, e)));
    if open(&stencils.hydro) && open(&stencils.phase) {
        return None;
    }
    let c = dims.coords(n);
    let x = [c[0] as f64, c[1] as f64, c[2] as f64];
    let mut best: Option<(f64, u32)> = None;
    for e in stencils.union() {
        let m = dims.neighbour(n, e);
        let o = owner[m];
        if o == 0 || !solid(m) {
            continue;
        }
        let g = &grains[o as usize - 1];
        let d = min_image(dims, x, g.centre);
        let gap = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - g.radius;
        if best.is_none_or(|(b, bo)| gap < b || (gap == b && o < bo)) {
            best = Some((gap, o));
        }
    }
    best.map(|(_, o)| o)
}

/// Least distance (lu) of the wetting probe outside the grain surface.
pub const PROBE_MIN: f64 = 1.0;

/// Where the wetting rule of a grain's boundary solid at node `s` samples the fluid: the
/// point along the true outward normal as far outside the surface as the node is inside it
/// (at least 0.5 lu), so the half-way point of the pair lies on the sphere. Returns the
/// sample point (node coordinates) and the solid-to-sample distance.
pub fn wetting_probe(dims: Dims, s: usize, sphere: &Sphere) -> ([f64; 3], f64) {
    let c = dims.coords(s);
    let x = [c[0] as f64, c[1] as f64, c[2] as f64];
    let d = min_image(dims, x, sphere.centre);
    let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-9);
    let inside = (sphere.radius - r).max(0.0);
    let dist = inside + inside.max(PROBE_MIN);
    ([x[0] + d[0] / r * dist, x[1] + d[1] / r * dist, x[2] + d[2] / r * dist], dist)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::drop_setup;
    use crate::lattice::LatticeKind;

    #[test]
    fn painted_volume_matches_the_sphere_and_wraps() {
        // Reference: 4/3 pi R^3. A ball of R = 8 holds that many lattice points to ~2 % (the
        // points exactly on |x| = R, many for an integer centre, are outside: strict <).
        for centre in [[16.0, 16.0, 16.0], [0.3, 31.6, 15.2]] {
            let mut s = drop_setup(32, LatticeKind::D3Q19, LatticeKind::D3Q7);
            paint(&mut s, &[Sphere::new(centre, 8.0, 0)]);
            let n = s.flags.iter().filter(|&&f| f != 0).count() as f64;
            let v = 4.0 / 3.0 * std::f64::consts::PI * 512.0;
            assert!((n / v - 1.0).abs() < 0.03, "centre {centre:?}: {n} nodes vs {v}");
            assert_eq!(s.owner.iter().filter(|&&o| o == 1).count() as f64, n);
        }
    }

    #[test]
    fn min_image_is_the_nearest_periodic_image_on_both_sides_of_its_shortcut() {
        // Reference: the image of x - c nearest zero, by enumerating images; offsets across
        // the quarter box where the shortcut ends, the half box, and beyond the box.
        let dims = Dims::new(32, 32, 32);
        for k in -400..=400 {
            let v = k as f64 * 0.1 + 0.013;
            let d = min_image(dims, [v, 0.0, 0.0], [0.0; 3])[0];
            let best = (-3..=3).map(|m| v - 32.0 * m as f64).fold(f64::INFINITY, |b, w| if w.abs() < b.abs() { w } else { b });
            assert!((d - best).abs() < 1e-12, "offset {v}: {d} vs {best}");
        }
    }

    #[test]
    fn a_wedge_node_with_no_phase_field_link_is_sealed() {
        // The pair of the --medium run's blow-up (docs/hysteresis.md), its painted centres
        // moved by whole nodes: node (24, 24, 21) lies outside both grains, 0.07 and 0.05 lu
        // from their surfaces, its six face neighbours inside them and one diagonal neighbour
        // outside. With D3Q7 for phi it has no phase-field link (phi frozen there), so it
        // is painted solid; with D3Q19 for phi as well it has a link in both and stays fluid.
        let pair = [Sphere::new([31.73521, 28.72979, 23.12529], 9.235294, 0), Sphere::new([16.50940, 20.38935, 17.49635], 8.960784, 0)];
        let node = [24usize, 24, 21];
        let faces = [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]];
        let inside = |dims: Dims, k: usize| {
            let c = dims.coords(k).map(|v| v as f64);
            pair.iter().any(|g| {
                let d = min_image(dims, c, g.centre);
                d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < g.radius * g.radius
            })
        };
        for (lh, sealed) in [(LatticeKind::D3Q7, true), (LatticeKind::D3Q19, false)] {
            let mut s = drop_setup(48, LatticeKind::D3Q19, lh);
            let dims = s.dims;
            let n = dims.index(node[0], node[1], node[2]);
            // The geometry must make the wedge, or the test checks nothing.
            assert!(!inside(dims, n));
            assert!(faces.iter().all(|&e| inside(dims, dims.neighbour(n, e))));
            let e19 = crate::lattice::Lattice::new(LatticeKind::D3Q19).e;
            assert_eq!(e19.iter().filter(|&&e| e != [0, 0, 0] && !inside(dims, dims.neighbour(n, e))).count(), 1);
            paint(&mut s, &pair);
            assert_eq!(s.flags[n] != FLUID, sealed, "phi on {lh:?}");
            if sealed {
                assert!(s.owner[n] == 1 || s.owner[n] == 2);
            }
            // No fluid node is left without a fluid neighbour in either stencil.
            let st = SealingStencils::new(&s.params);
            for k in (0..dims.count()).filter(|&k| s.flags[k] == FLUID) {
                for e in [&st.hydro, &st.phase] {
                    assert!(e.iter().any(|&d| s.flags[dims.neighbour(k, d)] == FLUID), "fluid node {:?} has no link", dims.coords(k));
                }
            }
        }
    }

    #[test]
    fn probe_lies_on_the_outward_normal_in_the_fluid() {
        let s = drop_setup(32, LatticeKind::D3Q19, LatticeKind::D3Q7);
        let sp = Sphere::new([15.5, 16.2, 15.9], 6.3, 0);
        for k in [s.dims.index(21, 16, 16), s.dims.index(12, 12, 14)] {
            let (p, dist) = wetting_probe(s.dims, k, &sp);
            let d = min_image(s.dims, p, sp.centre);
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!(r > sp.radius && dist >= 0.5, "probe at r = {r}, dist {dist}");
        }
    }
}
