//! The sharp contact line on a grain and the wet cap it bounds: the phi = 1/2 crossing on
//! the true sphere, found on a geodesic mesh of the sphere (`particles::loads` uses it for
//! both terms of eq. 7; cpu/loads.rs and forces.wgsl walk the same mesh).
//!
//! Why a mesh: the diffuse forms integrate over the interface band, which meets the sphere
//! over W / sin(theta) along its surface (9.5 lu at W = 4, 25 deg): on the paper's grains
//! of R = 8-11 lu that band spans a large arc and averages the line's length and direction
//! over it, and local gradient-based estimates of the line's length near the wall read
//! 7-13 % short (the level sets fan out to meet the wall at theta). The mesh instead finds
//! the line itself: phi at each vertex (trilinear over the cell's fluid nodes and boundary
//! solids, whose ghost phi continues the profile), the crossing by
//! linear interpolation along each triangle's edges, the line's length and the wet area
//! exactly for that piecewise-linear field.
//!
//! The mesh is the class-I geodesic grid: each face of the icosahedron divided into n^2
//! triangles by a barycentric grid, vertices pushed out onto the sphere. Its triangle
//! edges are at most `MESH_EDGE` long.

/// Longest mesh edge (lu): well under the lattice spacing, so that the piecewise-linear
/// phi on the mesh follows the trilinear field it samples.
pub const MESH_EDGE: f64 = 0.6;

/// The icosahedron's vertices (unnormalised: (0, +-1, +-t) and its cyclic permutations).
const T: f64 = 1.618_033_988_749_895;
pub const ICO: [[f64; 3]; 12] = [
    [-1.0, T, 0.0],
    [1.0, T, 0.0],
    [-1.0, -T, 0.0],
    [1.0, -T, 0.0],
    [0.0, -1.0, T],
    [0.0, 1.0, T],
    [0.0, -1.0, -T],
    [0.0, 1.0, -T],
    [T, 0.0, -1.0],
    [T, 0.0, 1.0],
    [-T, 0.0, -1.0],
    [-T, 0.0, 1.0],
];

/// Its 20 faces, counter-clockwise seen from outside.
pub const FACES: [[usize; 3]; 20] = [
    [0, 11, 5],
    [0, 5, 1],
    [0, 1, 7],
    [0, 7, 10],
    [0, 10, 11],
    [1, 5, 9],
    [5, 11, 4],
    [11, 10, 2],
    [10, 7, 6],
    [7, 1, 8],
    [3, 9, 4],
    [3, 4, 2],
    [3, 2, 6],
    [3, 6, 8],
    [3, 8, 9],
    [4, 9, 5],
    [2, 4, 11],
    [6, 2, 10],
    [8, 6, 7],
    [9, 8, 1],
];

/// Divisions of each icosahedron edge for a sphere of `radius` lu (the icosahedron's edge
/// is 1.0515 R; the grid's longest edge is about that / n).
pub fn divisions(radius: f64) -> usize {
    ((1.0515 * radius / MESH_EDGE).ceil() as usize).max(1)
}

/// Unit vector of grid point (i, j) of face `face` with `n` divisions: the barycentric
/// point A + (B - A) i / n + (C - A) j / n pushed out onto the unit sphere (i + j <= n).
pub fn vertex(face: usize, i: usize, j: usize, n: usize) -> [f64; 3] {
    let [a, b, c] = FACES[face].map(|k| ICO[k]);
    let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
    let p: [f64; 3] = std::array::from_fn(|d| a[d] + (b[d] - a[d]) * u + (c[d] - a[d]) * v);
    let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    p.map(|x| x / len)
}

/// The grid triangles of one face as (i, j) corner triples: n^2 of them, "up" ones
/// (i, j) (i + 1, j) (i, j + 1) and "down" ones (i + 1, j) (i + 1, j + 1) (i, j + 1).
pub fn face_triangles(n: usize) -> impl Iterator<Item = [(usize, usize); 3]> {
    (0..n).flat_map(move |i| {
        (0..n - i).flat_map(move |j| {
            let up = [(i, j), (i + 1, j), (i, j + 1)];
            let down = (i + j + 1 < n).then_some([(i + 1, j), (i + 1, j + 1), (i, j + 1)]);
            std::iter::once(up).chain(down)
        })
    })
}

/// What one mesh triangle contributes (lengths in lu, relative to the grain's centre).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cut {
    /// Contact-line force / gamma: the sum over the line's pieces of length times
    /// m = sin(theta) n_S + cos(theta) t, t the surface normal of the piece pointing to
    /// the water (the interface leaves the wall at the contact angle theta, as the wetting
    /// condition imposes there).
    pub line: [f64; 3],
    /// Its torque about the centre / gamma.
    pub torque: [f64; 3],
    pub length: f64,
    /// Area vector of the triangle's part on the water side (the wet cap inside the line).
    pub wet_area: [f64; 3],
}

/// The cut of the triangle with corners `p` (on the sphere of radius `radius`, relative to
/// the centre) and phi - 1/2 at its corners `v`, for contact angle `theta` (radians).
pub fn cut(p: [[f64; 3]; 3], v: [f64; 3], radius: f64, theta: f64) -> Cut {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |a: [f64; 3], b: [f64; 3]| [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let norm = |a: [f64; 3]| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    let lerp = |a: [f64; 3], b: [f64; 3], s: f64| [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), a[2] + s * (b[2] - a[2])];
    let wet = v.map(|x| x > 0.0);
    let nwet = wet.iter().filter(|&&w| w).count();
    // The flat triangle and its pieces lie inside the sphere: their areas and lengths are
    // pushed out onto it (by (R / |x|)^2 and R / |x| at the centroid and the midpoint).
    let centroid: [f64; 3] = std::array::from_fn(|d| (p[0][d] + p[1][d] + p[2][d]) / 3.0);
    let nc = norm(centroid);
    let area = 0.5 * norm(cross(sub(p[1], p[0]), sub(p[2], p[0]))) * (radius / nc).powi(2);
    let outward = centroid.map(|x| x / nc);
    let mut out = Cut::default();
    if nwet == 0 || nwet == 3 {
        if nwet == 3 {
            out.wet_area = outward.map(|x| x * area);
        }
        return out;
    }
    // The corner alone on its side, and where the line crosses its two edges.
    let lone = (0..3).find(|&k| wet[k] == (nwet == 1)).expect("one corner is alone");
    let (j, k) = ((lone + 1) % 3, (lone + 2) % 3);
    let (sj, sk) = (v[lone] / (v[lone] - v[j]), v[lone] / (v[lone] - v[k]));
    let corner = sj * sk;
    let fraction = if nwet == 1 { corner } else { 1.0 - corner };
    out.wet_area = outward.map(|x| x * fraction * area);
    let (a, b) = (lerp(p[lone], p[j], sj), lerp(p[lone], p[k], sk));
    let seg = sub(b, a);
    let chord = norm(seg);
    if chord < 1e-12 {
        return out;
    }
    let mid: [f64; 3] = std::array::from_fn(|d| 0.5 * (a[d] + b[d]));
    let nm = norm(mid);
    let ns = mid.map(|x| x / nm);
    let length = chord * radius / nm;
    let mut t = cross(ns, seg.map(|x| x / chord));
    // Orient t towards the water: towards the lone corner if it is the wet one.
    let to_lone = sub(p[lone], mid);
    let towards_lone = t[0] * to_lone[0] + t[1] * to_lone[1] + t[2] * to_lone[2] > 0.0;
    if towards_lone != wet[lone] {
        t = t.map(|x| -x);
    }
    let (s, c) = theta.sin_cos();
    let m: [f64; 3] = std::array::from_fn(|d| length * (s * ns[d] + c * t[d]));
    out.line = m;
    out.torque = cross(ns.map(|x| x * radius), m);
    out.length = length;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Sum of the cuts of the whole mesh for phi - 1/2 = `field(unit vector)`.
    fn walk(radius: f64, theta: f64, field: impl Fn([f64; 3]) -> f64) -> Cut {
        let n = divisions(radius);
        let mut sum = Cut::default();
        for face in 0..20 {
            for tri in face_triangles(n) {
                let u = tri.map(|(i, j)| vertex(face, i, j, n));
                let c = cut(u.map(|x| x.map(|y| y * radius)), u.map(&field), radius, theta);
                for d in 0..3 {
                    sum.line[d] += c.line[d];
                    sum.torque[d] += c.torque[d];
                    sum.wet_area[d] += c.wet_area[d];
                }
                sum.length += c.length;
            }
        }
        sum
    }

    #[test]
    fn the_mesh_covers_the_sphere() {
        // Reference: 20 n^2 triangles; their flat area falls short of 4 pi R^2 by O(edge^2 / R^2).
        let r = 8.0;
        let n = divisions(r);
        assert_eq!(face_triangles(n).count(), n * n);
        let all = walk(r, 0.5, |_| 1.0);
        let area: f64 = (0..20)
            .flat_map(|f| face_triangles(n).map(move |t| (f, t)))
            .map(|(f, t)| {
                let p = t.map(|(i, j)| vertex(f, i, j, n).map(|x| x * r));
                let (a, b) =
                    ([p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]], [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]]);
                0.5 * ((a[1] * b[2] - a[2] * b[1]).powi(2) + (a[2] * b[0] - a[0] * b[2]).powi(2) + (a[0] * b[1] - a[1] * b[0]).powi(2))
                    .sqrt()
            })
            .sum();
        assert!((area / (4.0 * PI * r * r) - 1.0).abs() < 3e-3, "mesh area {area}");
        // A closed wet surface: no line, and its area vectors cancel.
        assert!(all.length == 0.0 && all.wet_area.iter().all(|x| x.abs() < 1e-9), "{all:?}");
    }

    #[test]
    fn a_cap_has_its_circle_and_young_force() {
        // Reference: the cap z > R cos(alpha) of a sphere: line 2 pi R sin(alpha), wet area
        // vector pi (R sin(alpha))^2 along z, and the line force of a meniscus leaving at
        // theta: 2 pi R sin(alpha) (sin(theta) cos(alpha) + cos(theta) sin(alpha)) along z,
        // i.e. 2 pi R sin(alpha) sin(alpha + theta); no torque by symmetry.
        let (r, alpha, theta) = (8.0_f64, 0.7_f64, 0.6_f64);
        let c = walk(r, theta, |u| u[2] - alpha.cos());
        let rc = r * alpha.sin();
        assert!((c.length / (2.0 * PI * rc) - 1.0).abs() < 2e-3, "length {} vs {}", c.length, 2.0 * PI * rc);
        assert!((c.wet_area[2] / (PI * rc * rc) - 1.0).abs() < 3e-3, "wet area {:?}", c.wet_area);
        let f = 2.0 * PI * rc * (alpha + theta).sin();
        assert!((c.line[2] / f - 1.0).abs() < 3e-3, "line force {:?} vs {f}", c.line);
        assert!(c.line[0].abs() < 1e-3 * f && c.line[1].abs() < 1e-3 * f && c.torque.iter().all(|t| t.abs() < 1e-3 * f * r), "{c:?}");
    }
}
