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
pub fn min_image(dims: Dims, x: [f64; 3], c: [f64; 3]) -> [f64; 3] {
    let len = [dims.nx as f64, dims.ny as f64, dims.nz as f64];
    let mut d = [0.0; 3];
    for a in 0..3 {
        let v = x[a] - c[a];
        d[a] = v - len[a] * (v / len[a]).round();
    }
    d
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
    let stencil = crate::lattice::Lattice::new(setup.params.lattice_g).e;
    let (flags, owner) = (&setup.flags, &setup.owner);
    let sealed: Vec<(usize, u32)> = (0..dims.count())
        .filter(|&k| flags[k] == FLUID)
        .filter_map(|k| sealing_owner(dims, &stencil, owner, spheres, k, |m| flags[m] != FLUID).map(|o| (k, o)))
        .collect();
    for (k, o) in sealed {
        setup.flags[k] = spheres[o as usize - 1].material + 1;
        setup.owner[k] = o;
    }
}

/// Whether node `n`, outside every grain, is a sealed pocket: no neighbour in the
/// hydrodynamic stencil is fluid (`solid(m)` says which are solid, grains and walls alike)
/// and at least one is a grain's. Such a node, typically at the contact of two grains, has
/// no link to any fluid: a fluid there has no dynamics of its own, and a moving grain that
/// uncovered one refilled it with nothing to average (phi 0 beside wetted solids), which
/// blew up to 1e18 m/s within two steps (docs/validation.md). It is painted solid,
/// owned by the grain whose surface is nearest among its neighbours' owners (ties: lower
/// index). Returns that owner (grain index + 1), or None if `n` is not sealed.
pub fn sealing_owner(
    dims: Dims,
    stencil: &[[i32; 3]],
    owner: &[u32],
    grains: &[Sphere],
    n: usize,
    solid: impl Fn(usize) -> bool,
) -> Option<u32> {
    let c = dims.coords(n);
    let x = [c[0] as f64, c[1] as f64, c[2] as f64];
    let mut best: Option<(f64, u32)> = None;
    for &e in stencil.iter().filter(|e| **e != [0, 0, 0]) {
        let m = dims.neighbour(n, e);
        if !solid(m) {
            return None;
        }
        let o = owner[m];
        if o == 0 {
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
