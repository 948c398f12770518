//! Validation: apparent contact angle of a drop resting on a spherical grain.
//!
//! Setup: a fixed grain of radius Rs at the centre of a periodic box, a water drop of radius R0
//! placed on it along a diagonal as the cap of the imposed angle (so the contact line crosses
//! the staircase at every orientation and the run only relaxes), density ratio 1, W = 4,
//! gamma = 0.01, tau = 0.8, D3Q19/D3Q7 TRT. After 4000 steps the phi = 1/2 surface of the drop,
//! away from the grain (> 2 lu), is fitted with a sphere (algebraic least squares) giving the
//! drop radius Rd and the centre distance d.
//!
//! Reference: two intersecting spheres meet at the angle given by the law of cosines,
//! cos(theta) = (Rs^2 + Rd^2 - d^2) / (2 Rs Rd) (theta through the water), PHYSICS.md.
//! Measured (lavapipe, docs/validation.md section 5): 90 deg -> 94.2 deg (Rs = 8); 45 deg ->
//! 47.3 deg (Rs = 8, R0 = 7) and 45.7 deg (Rs = 12, R0 = 10). Wetting is imposed along the
//! true sphere normal and integrated exactly along it over the distance to where the fluid
//! interpolation samples (docs/model.md, "Grains"); before that the 45 deg drop read 55.0
//! and 51.7 deg. The 90 deg case reads 4 deg high, which the fit would put right with an
//! effective grain radius of about Rs + 0.5 lu (the cap geometry uses the nominal Rs). The
//! test holds: 90 deg within 5 deg; the 45 deg bias below 4 deg at Rs = 8 and below 2.5 deg
//! at Rs = 12, and shrinking with resolution.

mod common;
use common::*;
use lbm_server::grid::Dims;
use lbm_server::particles::min_image;

/// Algebraic sphere fit: |x|^2 = 2 c.x + k, radius^2 = k + |c|^2.
fn fit_sphere(pts: &[[f64; 3]]) -> ([f64; 3], f64) {
    let mut m = [[0.0f64; 5]; 4];
    for p in pts {
        let row = [2.0 * p[0], 2.0 * p[1], 2.0 * p[2], 1.0];
        let rhs = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
        for i in 0..4 {
            for j in 0..4 {
                m[i][j] += row[i] * row[j];
            }
            m[i][4] += row[i] * rhs;
        }
    }
    for i in 0..4 {
        let piv = (i..4).max_by(|&a, &b| m[a][i].abs().total_cmp(&m[b][i].abs())).unwrap_or(i);
        m.swap(i, piv);
        for r in 0..4 {
            if r != i {
                let f = m[r][i] / m[i][i];
                for c in i..5 {
                    m[r][c] -= f * m[i][c];
                }
            }
        }
    }
    let s: Vec<f64> = (0..4).map(|i| m[i][4] / m[i][i]).collect();
    let c = [s[0], s[1], s[2]];
    (c, (s[3] + c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt())
}

fn apparent_angle(theta_deg: f64, n: usize, rs: f64, r0: f64) -> f64 {
    let dims = Dims::new(n, n, n);
    let mut p = params(1.0);
    p.collision = lbm_server::physics::params::Collision::Trt;
    p.contact_angles = vec![theta_deg.to_radians()];
    let cs = [n as f64 / 2.0 - 0.5; 3];
    let (setup, _) = sessile_drop(dims, p, cs, rs, r0, theta_deg, [1.0 / 3f64.sqrt(); 3]);
    let mut s = solver(&setup);
    s.advance(4000).expect("advance");
    let f = s.fields().expect("fields");
    assert!(max_speed(&f) < 1e-3, "not at rest: max |u| = {}", max_speed(&f));
    // Interface points of the drop away from the grain, moved onto phi = 1/2 along grad phi.
    let mut pts = Vec::new();
    for k in 0..dims.count() {
        if !is_fluid(&f, k) || (f.phi[k] - 0.5).abs() > 0.25 {
            continue;
        }
        let c = dims.coords(k);
        let x = [c[0] as f64, c[1] as f64, c[2] as f64];
        let dg = min_image(dims, x, cs);
        if (dg[0] * dg[0] + dg[1] * dg[1] + dg[2] * dg[2]).sqrt() < rs + 2.0 {
            continue;
        }
        let mut g = [0.0; 3];
        for a in 0..3 {
            let mut e = [0i32; 3];
            e[a] = 1;
            let up = dims.neighbour(k, e);
            e[a] = -1;
            let dn = dims.neighbour(k, e);
            g[a] = 0.5 * (f.phi[up] - f.phi[dn]);
        }
        let g2 = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
        if g2 < 1e-6 {
            continue;
        }
        let t = (0.5 - f.phi[k]) / g2;
        pts.push([x[0] + t * g[0], x[1] + t * g[1], x[2] + t * g[2]]);
    }
    let (cd, rd) = fit_sphere(&pts);
    let dd = min_image(dims, cd, cs);
    let d = (dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2]).sqrt();
    let cos = (rs * rs + rd * rd - d * d) / (2.0 * rs * rd);
    let theta = cos.clamp(-1.0, 1.0).acos().to_degrees();
    println!("drop on sphere {theta_deg} deg: Rd = {rd:.3}, d = {d:.3}, {} points, apparent {theta:.2} deg", pts.len());
    theta
}

#[test]
fn drop_on_sphere_apparent_angle() {
    let _t = Timer::start("drop_on_sphere_apparent_angle");
    let right = apparent_angle(90.0, 36, 8.0, 7.0);
    let coarse = apparent_angle(45.0, 36, 8.0, 7.0) - 45.0;
    let fine = apparent_angle(45.0, 44, 12.0, 10.0) - 45.0;
    write_csv(
        "drop_on_sphere.csv",
        "theta,rs,apparent",
        &[vec![90.0, 8.0, right], vec![45.0, 8.0, 45.0 + coarse], vec![45.0, 12.0, 45.0 + fine]],
    );
    assert!((right - 90.0).abs() < 5.0, "90 deg imposed, {right:.2} apparent");
    assert!(coarse.abs() < 4.0 && fine.abs() < 2.5, "45 deg bias {coarse:.2} (Rs 8), {fine:.2} (Rs 12)");
    assert!(fine.abs() < coarse.abs(), "the bias must fall with resolution: {coarse:.2} -> {fine:.2}");
}
