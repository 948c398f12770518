//! Validation: static contact angle on a flat wall, theta = 25, 45, 90, 135 degrees.
//!
//! Setup: quasi-2-D cylindrical cap (nx x 1 x nz, periodic in x and y) on a solid layer at
//! z = 0 (wall surface at z = 0.5), a second solid layer at z = nz - 1 (90 degrees, in the
//! air) closing the box. Density ratio 1 (the static angle is set by the phase-field wetting
//! condition alone; the hydrodynamics only has to come to rest), tau = 0.8, W = 4, M = 0.05,
//! gamma = 0.01, D3Q19 / D3Q7, BGK. The cap starts as a circular arc of the same area at
//! theta + 10 degrees (theta + 5 degrees and 16000 steps for 25 degrees, where the thin
//! cap spreads slowly), so the contact line has to move to reach the imposed angle; 8000
//! steps. A cylindrical cap is a circular arc in its cross-section, so the cap relation
//! below is the same as for a 3-D spherical cap, and ny = 1 makes the run cheap.
//!
//! Reference: circular-cap geometry, tan(theta / 2) = 2 H / L (theta measured in the water),
//! with the wetting condition n_w . grad phi = -(4/W) cos(theta) phi (1 - phi)
//! (Fakhari & Bolster, J. Comput. Phys. 334, 2017; Fakhari et al., AWR 2018).
//! H: height above the wall (z = 0.5) of the phi = 1/2 crossing on the vertical line through
//! the cap centre; L: base width, the distance between the two phi = 1/2 crossings along x
//! in the first fluid layer (z = 1) extrapolated linearly half a node down to the wall with
//! the second layer (z = 2). Crossings are interpolated linearly (common::crossings).
//!
//! Tolerance: |theta - theta_imposed| at most 3 degrees. Sizes are chosen so that the cap
//! is at least 8 lu high (2 W), which keeps the diffuse interface from flattening the apex.

mod common;
use common::*;
use lbm_server::grid::{profile, Dims, Setup};

/// Area of a circular segment of radius r cut at angle theta (cap area above the wall).
fn seg_area(r: f64, theta: f64) -> f64 {
    r * r * (theta - theta.sin() * theta.cos())
}

struct Case {
    deg: f64,
    /// Arc radius of the equilibrium cap.
    r: f64,
    nx: usize,
    nz: usize,
    /// Initial angle offset (degrees) and number of steps.
    offset: f64,
    steps: u64,
}

fn run(c: &Case) -> (f64, f64, f64, f64) {
    let theta = c.deg.to_radians();
    let mut p = params(1.0);
    p.contact_angles = vec![theta, std::f64::consts::FRAC_PI_2];
    let dims = Dims::new(c.nx, 1, c.nz);
    // Start at theta0 = theta + 10 deg with the equilibrium cap's area.
    let theta0 = theta + c.offset.to_radians();
    let r0 = c.r * (seg_area(1.0, theta) / seg_area(1.0, theta0)).sqrt();
    let (xc, zw) = (c.nx as f64 / 2.0, 0.5);
    let zc = zw - r0 * theta0.cos();
    let mut phi = vec![0.0; dims.count()];
    for k in 0..dims.count() {
        let [x, _, z] = dims.coords(k);
        let d = ((x as f64 - xc).powi(2) + (z as f64 - zc).powi(2)).sqrt();
        // Inside the circle and above the wall; below the wall the solid layer overrides.
        phi[k] = profile(r0 - d, p.width);
    }
    let mut setup = Setup::new(dims, p, phi);
    solid_layer(&mut setup, 0, 0);
    solid_layer(&mut setup, c.nz - 1, 1);
    let mut s = solver(&setup);
    s.advance(c.steps).expect("advance");
    let f = s.fields().expect("fields");
    // Height at the centre column (x = nx/2 is a node: nx is even).
    let col = line_z(&f, c.nx / 2, 0);
    let zs = crossings(&col[1..c.nz - 1], 0.5);
    assert_eq!(zs.len(), 1, "{} deg: vertical crossings {zs:?}", c.deg);
    let h = zs[0] + 1.0 - zw;
    let width = |z: usize| {
        let xs = crossings(&line_x(&f, 0, z), 0.5);
        assert_eq!(xs.len(), 2, "{} deg: crossings at z = {z}: {xs:?}", c.deg);
        xs[1] - xs[0]
    };
    let (l1, l2) = (width(1), width(2));
    let l = l1 - 0.5 * (l2 - l1);
    let measured = 2.0 * (2.0 * h / l).atan();
    (measured.to_degrees(), h, l, max_speed(&f))
}

#[test]
fn static_contact_angles() {
    let _t = Timer::start("static_contact_angles");
    let cases = [
        Case { deg: 25.0, r: 85.0, nx: 112, nz: 20, offset: 5.0, steps: 16000 },
        Case { deg: 45.0, r: 30.0, nx: 72, nz: 20, offset: 10.0, steps: 8000 },
        Case { deg: 90.0, r: 16.0, nx: 56, nz: 28, offset: 10.0, steps: 8000 },
        Case { deg: 135.0, r: 13.0, nx: 48, nz: 34, offset: 10.0, steps: 8000 },
    ];
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    // LBM_VALIDATION_CASE=<degrees> runs one case only (for tuning).
    let only: Option<f64> = std::env::var("LBM_VALIDATION_CASE").ok().and_then(|v| v.parse().ok());
    for c in cases.iter().filter(|c| only.is_none_or(|d| d == c.deg)) {
        let t = Timer::start("contact angle case");
        let (theta, h, l, umax) = run(c);
        let err = theta - c.deg;
        println!(
            "contact angle {:>5.1} deg: measured {theta:.2} deg (error {err:+.2} deg), H = {h:.3}, L = {l:.3}, max|u| = {umax:.2e} [{:.0} s]",
            c.deg,
            t.secs()
        );
        rows.push(vec![c.deg, theta, h, l, umax]);
        if err.abs() > 3.0 {
            failures.push(format!("{} deg: measured {theta:.2}", c.deg));
        }
    }
    write_csv("contact_angle.csv", "theta_imposed,theta_measured,h,l,umax", &rows);
    assert!(failures.is_empty(), "contact angles off by more than 3 degrees: {failures:?}");
}
