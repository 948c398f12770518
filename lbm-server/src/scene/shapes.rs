//! Initial phase field from the `[[water]]` shapes.
//!
//! Each shape gives a signed distance xi (lattice units, positive inside); its phase field
//! is the equilibrium tanh profile of width W (`grid::profile`), so the run starts close to
//! a relaxed interface. Shapes apply in file order starting from all air: a drop takes
//! max(phi, shape), a bubble min(phi, 1 - shape).

use super::geometry::Geometry;
use super::schema::{Shape, ShapeKind};
use crate::grid::{profile, FLUID};

/// Signed distance (m) from `p` to the shape surface, positive inside. `period` holds the
/// fluid length of periodic axes, where spheres wrap (minimum image).
pub fn signed_distance_m(shape: &Shape, p: [f64; 3], period: [Option<f64>; 3]) -> f64 {
    match shape {
        Shape::Sphere { centre_m, radius_m, .. } => {
            let d2: f64 = (0..3)
                .map(|a| {
                    let mut d = p[a] - centre_m[a];
                    if let Some(l) = period[a] {
                        d -= l * (d / l).round();
                    }
                    d * d
                })
                .sum();
            radius_m - d2.sqrt()
        }
        Shape::Box { min_m, max_m, .. } => {
            let q: [f64; 3] = std::array::from_fn(|a| {
                let x = nearest_image(p[a], 0.5 * (min_m[a] + max_m[a]), period[a]);
                (min_m[a] - x).max(x - max_m[a])
            });
            if q.iter().all(|&v| v <= 0.0) {
                -q.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            } else {
                -q.iter().map(|v| v.max(0.0).powi(2)).sum::<f64>().sqrt()
            }
        }
        Shape::Slab { axis, min_m, max_m, .. } => {
            let a = axis.index();
            let x = nearest_image(p[a], 0.5 * (min_m + max_m), period[a]);
            -(min_m - x).max(x - max_m)
        }
        Shape::Fill { .. } => f64::INFINITY,
    }
}

/// The periodic image of coordinate `x` nearest to `centre` (x itself on a bounded axis),
/// so that a slab or box reaching across a periodic face has a smooth profile on both
/// sides of it (without this the profile jumped there and the run blew up).
fn nearest_image(x: f64, centre: f64, period: Option<f64>) -> f64 {
    match period {
        Some(l) => x - l * ((x - centre) / l).round(),
        None => x,
    }
}

/// Phase field at every grid node (0 in solid nodes).
pub fn initial_phi(shapes: &[Shape], geo: &Geometry, width_lu: f64, flags: &[u32]) -> Vec<f64> {
    let dims = geo.grid_dims();
    let period: [Option<f64>; 3] = std::array::from_fn(|a| geo.periodic(a).then(|| geo.fluid_nodes[a] as f64 * geo.dx_m));
    let mut phi = vec![0.0f64; dims.count()];
    for (n, value) in phi.iter_mut().enumerate() {
        if flags[n] != FLUID {
            continue;
        }
        let p = geo.position_m(dims.coords(n));
        for s in shapes {
            let xi_lu = signed_distance_m(s, p, period) / geo.dx_m;
            let inside = if xi_lu.is_infinite() { 1.0 } else { profile(xi_lu, width_lu) };
            *value = match s.kind() {
                ShapeKind::Drop => (*value).max(inside),
                ShapeKind::Bubble => (*value).min(1.0 - inside),
            };
        }
    }
    phi
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::schema::Axis;

    #[test]
    fn distances() {
        let none = [None; 3];
        let s = Shape::Sphere { centre_m: [0.0; 3], radius_m: 1.0, kind: ShapeKind::Drop };
        assert!((signed_distance_m(&s, [0.5, 0.0, 0.0], none) - 0.5).abs() < 1e-12);
        // Periodic image: a point near the far end of a length-10 axis is close to 0.
        assert!((signed_distance_m(&s, [9.5, 0.0, 0.0], [Some(10.0), None, None]) - 0.5).abs() < 1e-12);
        let b = Shape::Box { min_m: [0.0; 3], max_m: [2.0, 4.0, 4.0], kind: ShapeKind::Drop };
        assert!((signed_distance_m(&b, [1.5, 2.0, 2.0], none) - 0.5).abs() < 1e-12);
        assert!((signed_distance_m(&b, [3.0, 2.0, 2.0], none) + 1.0).abs() < 1e-12);
        let sl = Shape::Slab { axis: Axis::Z, min_m: 1.0, max_m: 3.0, kind: ShapeKind::Bubble };
        assert!((signed_distance_m(&sl, [0.0, 0.0, 1.25], none) - 0.25).abs() < 1e-12);
        // Periodic axis of length 4: the nearer face counts, through the wrap or not.
        // z = 0.25 is 0.75 from the face at 1 (1.25 from the one at 3 through the wrap)...
        let wrap = [None, None, Some(4.0)];
        assert!((signed_distance_m(&sl, [0.0, 0.0, 0.25], wrap) + 0.75).abs() < 1e-12);
        // ...and 0.75 from the face at 3.5 of this slab, through the wrap (1.75 directly).
        let far = Shape::Slab { axis: Axis::Z, min_m: 2.0, max_m: 3.5, kind: ShapeKind::Drop };
        assert!((signed_distance_m(&far, [0.0, 0.0, 0.25], wrap) + 0.75).abs() < 1e-12);
        let bx = Shape::Box { min_m: [0.0, 0.0, 2.0], max_m: [1.0, 1.0, 3.5], kind: ShapeKind::Drop };
        assert!((signed_distance_m(&bx, [0.5, 0.5, 0.25], wrap) + 0.75).abs() < 1e-12);
    }
}
