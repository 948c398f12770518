//! Validation: water mass conservation and the stability of a static drop at density
//! ratio 1000.
//!
//! 1. `water_mass_conserved_10000_steps`: 16 x 16 x 16 nodes, solid layers at z = 0 and
//!    z = 15 (contact angle 45 degrees below, 90 above), periodic in x and y, a water
//!    half-drop of radius 5 on the bottom wall, density ratio 1000, tau = 0.8, W = 4,
//!    M = 0.05, gamma = 0.01. The conservative Allen-Cahn update conserves sum phi exactly in
//!    exact arithmetic (the sharpening term has zero sum over the stencil, half-way
//!    bounce-back returns every h population, the wetting ghost only enters gradients), so
//!    any drift is round-off. Reference: Fakhari et al., PRE 96, 053301 (2017), sec. II.
//!    Tolerance: |sum phi(t) - sum phi(0)| / sum phi(0) at most 1e-6 over 10,000 steps, with
//!    the sum taken in f64 on the host from `fields()`. The GPU keeps phi in f32 (relative
//!    round-off 6e-8 per operation): 1e-6 allows a random-walk accumulation over 1e4 steps
//!    but catches any systematic leak (a leak of one population per step at one wall node
//!    would be ~1e-3).
//! 2. `static_drop_density_ratio_1000_stable`: 24^3 periodic box, drop of radius 7 at density
//!    ratio 1000, 4000 steps: no non-finite value, max |u| below 2e-3 lu/step at every check
//!    (spurious currents are ~5e-4 at this size; a blow-up grows far past that), and the
//!    phi = 1/2 radius within 0.25 lu of the initial radius.
//! 3. `stability_map_holds_on_both_sides`: one point of the stability map that `check` uses
//!    (scene::stability::SIGMA_MAP, `lbm-server bench --stability`): at tau 0.55 in both
//!    phases the static drop of the map (R = 8, 32^3, 2000 steps) stays finite and below Mach
//!    0.3 at 80 % of the tabled sigma_lu and does not at 125 % of it. The map's own bisection
//!    is to 5 %; the margins leave room for the f32 engines and the GPU.

mod common;
use common::*;
use lbm_server::grid::{profile, Dims, Setup};

#[test]
fn water_mass_conserved_10000_steps() {
    let _t = Timer::start("water_mass_conserved_10000_steps");
    let mut p = params(1000.0);
    p.contact_angles = vec![45f64.to_radians(), std::f64::consts::FRAC_PI_2];
    let n = 16;
    let dims = Dims::new(n, n, n);
    let c = [n as f64 / 2.0, n as f64 / 2.0, 0.5];
    let phi: Vec<f64> = (0..dims.count())
        .map(|k| {
            let x = dims.coords(k);
            let d = (0..3).map(|a| (x[a] as f64 - c[a]).powi(2)).sum::<f64>().sqrt();
            profile(5.0 - d, p.width)
        })
        .collect();
    let mut setup = Setup::new(dims, p, phi);
    solid_layer(&mut setup, 0, 0);
    solid_layer(&mut setup, n - 1, 1);
    let mut s = solver(&setup);
    let m0 = water_sum(&s.fields().expect("fields"));
    let mut rows = Vec::new();
    let mut worst: f64 = 0.0;
    for _ in 0..10 {
        s.advance(1000).expect("advance");
        let f = s.fields().expect("fields");
        let d = s.diagnostics().expect("diagnostics");
        assert_eq!(d.nonfinite, 0, "non-finite values at step {}", d.step);
        let m = water_sum(&f);
        let rel = (m - m0) / m0;
        worst = worst.max(rel.abs());
        println!(
            "mass step {}: sum phi = {m:.10} (diagnostics {:.10}), relative drift {rel:+.3e}, max|u| = {:.2e}",
            d.step, d.water_volume, d.max_speed
        );
        rows.push(vec![d.step as f64, m, d.water_volume, rel, d.max_speed]);
    }
    write_csv("mass.csv", "step,sum_phi,diag_water_volume,rel_drift,umax", &rows);
    println!("mass: worst relative drift {worst:.3e} over 10000 steps (tolerance 1e-6)");
    assert!(worst <= 1e-6, "water mass drifted by {worst:.3e} (relative)");
}

#[test]
fn static_drop_density_ratio_1000_stable() {
    let _t = Timer::start("static_drop_density_ratio_1000_stable");
    let p = params(1000.0);
    let n = 24;
    let r = 7.0;
    let setup = sphere_setup(Dims::new(n, n, n), p, [(n / 2) as f64; 3], r, true);
    let mut s = solver(&setup);
    let mut worst: f64 = 0.0;
    for _ in 0..8 {
        s.advance(500).expect("advance");
        let d = s.diagnostics().expect("diagnostics");
        assert_eq!(d.nonfinite, 0, "non-finite values at step {} (first at node {:?})", d.step, d.first_nonfinite);
        worst = worst.max(d.max_speed);
        println!("stable drop step {}: max|u| = {:.3e}, dp = {:.4e}", d.step, d.max_speed, d.pressure_water - d.pressure_air);
        assert!(d.max_speed < 2e-3, "max |u| = {:.2e} at step {}", d.max_speed, d.step);
    }
    let f = s.fields().expect("fields");
    let r_half = sphere_radius_half(&f, [n / 2; 3]);
    println!("stable drop: worst max|u| {worst:.3e} over 4000 steps, R_half {r_half:.3} (initial {r})");
    assert!((r_half - r).abs() < 0.25, "drop radius moved from {r} to {r_half:.3}");
}

#[test]
fn stability_map_holds_on_both_sides() {
    let _t = Timer::start("stability_map_holds_on_both_sides");
    use lbm_server::bench::stability::stays_stable;
    use lbm_server::scene::stability::sigma_limit;
    let (tw, ta) = (0.55, 0.55);
    let limit = sigma_limit(tw, ta).expect("the map covers tau 0.55 at equal viscosities");
    assert!(limit < 0.1, "the map has no limit below the hard bound here: {limit}");
    assert!(stays_stable(tw, ta, 0.8 * limit, 2000, backend()).expect("run"), "80 % of the tabled sigma_lu {limit:.3e} blew up");
    assert!(!stays_stable(tw, ta, 1.25 * limit, 2000, backend()).expect("run"), "125 % of the tabled sigma_lu {limit:.3e} stayed stable");
}
