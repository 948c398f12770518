//! Validation: Laplace law for a 3-D water drop and a 3-D air bubble, density ratio 1000.
//!
//! Setup: a sphere of radius R = 8, 12, 16 lu centred on a node of a periodic box of
//! (2R + 12)^3 nodes (12 lu of the other phase between periodic images, i.e. > 2 W of bulk),
//! rho_water / rho_air = 1000, tau = 0.8 in both phases, W = 4, M = 0.05, gamma = 0.01,
//! D3Q19 / D3Q7, BGK. The tanh profile and the Laplace pressure are set at the start
//! (common::sphere_setup), so the run needs no acoustic build-up; 900 steps, dp averaged over
//! the samples at steps 600, 750 and 900 (the residual pressure oscillation is ~0.1 %).
//!
//! Reference: Young-Laplace, dp = p_water - p_air = +2 gamma / R (drop), -2 gamma / R
//! (bubble). p_water, p_air: mean pressure over bulk nodes (phi > 0.99, phi < 0.01,
//! solver::Diagnostics). R: radius of the phi = 1/2 surface, mean of the six interpolated
//! axis crossings through the centre (common::sphere_radius_half); the radius from the
//! volume, R_vol = (3 V / 4 pi)^(1/3) with V = sum phi, is printed too (it is biased by
//! + (pi^2/4)(W/2)^2 / R^2 ~ 4 % of the volume at R = 16 for the tanh profile).
//!
//! Which radius: for a diffuse interface the Laplace law holds at the surface of tension;
//! for this symmetric free energy that is the equimolar (Gibbs) surface, R_e = (3 V / 4 pi)^(1/3)
//! with V = sum phi (drop) or sum (1 - phi) (bubble). The phi = 1/2 radius lies W^2/R-close
//! to it and is reported too.
//!
//! Tolerances (measured on the GPU path, docs/validation.md): at W = 5, |dp R_e / 2 gamma - 1|
//! at most 2 % at R = 16 (the target; measured -0.7 % drop, -1.3 % bubble), 4 % at
//! R = 12 (+1.4 %, +1.0 %), 10 % at R = 8 (+7.6 %, +8.2 %: R_e - R_1/2 ~ W^2/R is large there).
//! At W = 4 the surface tension of a 4-node interface is under-resolved (drop -2.5 %, bubble
//! -5.0 % vs R_e at R = 16); that case is kept with a 6 % bound against regressions.
//! Spurious currents: max |u| below 2e-3 lu/step (measured 2e-4 .. 1.2e-3 at gamma = 0.01;
//! capillary velocity gamma / mu = 0.033, so u / u_cap < 4 %).

mod common;
use common::*;
use lbm_server::grid::Dims;
use lbm_server::solver::Diagnostics;

fn tolerance(r: f64, width: f64) -> f64 {
    if width < 5.0 {
        0.06
    } else if r >= 16.0 {
        0.02
    } else if r >= 12.0 {
        0.04
    } else {
        0.10
    }
}

fn run(water_inside: bool, name: &str) {
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for (r, width) in [(8.0, 5.0), (12.0, 5.0), (16.0, 5.0), (16.0, 4.0)] {
        let mut p = params(1000.0);
        p.width = width;
        let t = Timer::start("laplace case");
        let n = 2 * r as usize + 12;
        let c = n / 2;
        let setup = sphere_setup(Dims::new(n, n, n), p.clone(), [c as f64; 3], r, water_inside);
        let mut s = solver(&setup);
        s.advance(600).expect("advance");
        let mut dps = Vec::new();
        let mut last = None;
        for k in 0..3 {
            if k > 0 {
                s.advance(150).expect("advance");
            }
            let f = s.fields().expect("fields");
            let d = Diagnostics::from_fields(&f, p.rho_l, p.rho_g, s.step_count());
            assert_eq!(d.nonfinite, 0, "non-finite values at R = {r}");
            dps.push(d.pressure_water - d.pressure_air);
            last = Some((f, d));
        }
        let (f, d) = last.expect("samples");
        let dp = dps.iter().sum::<f64>() / dps.len() as f64;
        let r_half = sphere_radius_half(&f, [c; 3]);
        let v = if water_inside { d.water_volume } else { d.fluid_nodes as f64 - d.water_volume };
        let r_vol = (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt();
        let sign = if water_inside { 1.0 } else { -1.0 };
        let want = sign * 2.0 * p.sigma / r_half;
        let err = dp / want - 1.0;
        let err_vol = dp / (sign * 2.0 * p.sigma / r_vol) - 1.0;
        let umax = max_speed(&f);
        println!(
            "laplace {name} W={width} R0={r}: R_half={r_half:.3} R_vol={r_vol:.3} dp={dp:.5e} 2gamma/R={:.5e} err(R_vol)={:+.2} % (vs R_half {:+.2} %) max|u|={umax:.2e} [{:.0} s]",
            want.abs(),
            100.0 * err_vol,
            100.0 * err,
            t.secs()
        );
        rows.push(vec![if water_inside { 1.0 } else { 0.0 }, width, r, r_half, r_vol, dp, want, err, err_vol, umax]);
        if err_vol.abs() > tolerance(r, width) {
            failures.push(format!("W = {width}, R = {r}: error {:+.2} % beyond {:.1} %", 100.0 * err_vol, 100.0 * tolerance(r, width)));
        }
        if umax > 2e-3 {
            failures.push(format!("W = {width}, R = {r}: spurious max |u| = {umax:.2e} above 2e-3"));
        }
    }
    write_csv(&format!("laplace_{name}.csv"), "drop,width,r0,r_half,r_vol,dp,dp_laplace,err,err_vol,umax", &rows);
    assert!(failures.is_empty(), "{name}: {failures:?}");
}

#[test]
fn laplace_drop_density_ratio_1000() {
    let _t = Timer::start("laplace_drop_density_ratio_1000");
    run(true, "drop");
}

#[test]
fn laplace_bubble_density_ratio_1000() {
    let _t = Timer::start("laplace_bubble_density_ratio_1000");
    run(false, "bubble");
}
