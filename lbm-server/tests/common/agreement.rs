//! Two solvers on one setup: the cases and the measures of `gpu_vs_cpu.rs` (WGSL kernels
//! against the f64 oracle) and `cpu_engine.rs` (the f32 CPU engine against it).

use lbm_server::grid::{profile, Dims, Setup};
use lbm_server::lattice::LatticeKind;
use lbm_server::particles::{paint, Sphere};
use lbm_server::physics::params::{Collision, LatticeParams, ViscosityBlend};
use lbm_server::solver::{Fields, Solver};

/// A drop in a box with walls at z = 0 and nz - 1 (60 deg), an inner solid block (120 deg),
/// gravity, a body force, density ratio 100: a flow that moves and touches every rule.
pub fn setup(lg: LatticeKind, lh: LatticeKind, collision: Collision, blend: ViscosityBlend) -> Setup {
    let dims = Dims::new(18, 14, 12);
    let params = LatticeParams {
        lattice_g: lg,
        lattice_h: lh,
        collision,
        blend,
        rho_g: 0.01,
        tau_l: 0.7,
        tau_g: 0.9,
        accel: [0.0, 0.0, -2e-6],
        force_density: [1e-6, 0.0, 0.0],
        contact_angles: vec![(60f64).to_radians(), (120f64).to_radians()],
        ..LatticeParams::reference()
    };
    let mut phi = vec![0.0; dims.count()];
    let mut flags = vec![0u32; dims.count()];
    for k in 0..dims.count() {
        let [x, y, z] = dims.coords(k);
        let (xf, yf, zf) = (x as f64, y as f64, z as f64);
        let d = ((xf - 7.0).powi(2) + (yf - 6.5).powi(2) + (zf - 3.0).powi(2)).sqrt();
        phi[k] = profile(4.5 - d, 4.0);
        if z == 0 || z == dims.nz - 1 {
            flags[k] = 1;
        }
        if (13..=15).contains(&x) && (4..=8).contains(&y) && (3..=5).contains(&z) {
            flags[k] = 2;
        }
    }
    let mut s = Setup::new(dims, params, phi);
    s.flags = flags;
    s
}

/// The default setup with a spherical grain (30 deg) dipping into the top of the drop:
/// the true-normal probe and the fluid-only trilinear interpolation.
pub fn grain_setup() -> Setup {
    let mut s = setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::InverseTau);
    s.params.contact_angles.push(30f64.to_radians());
    paint(&mut s, &[Sphere::new([7.3, 6.4, 8.1], 2.6, 2)]);
    assert!(s.owner.contains(&1));
    s
}

/// Two grains in the drop's edge, one translating and spinning (repainted several times:
/// 1.3 lu in 64 steps, with covered and uncovered nodes), one fixed; returns the setup and
/// the grains' states for each of 32 exchanges of 2 steps.
pub fn moving_setup() -> (Setup, Vec<[Sphere; 2]>) {
    let mut s = setup(LatticeKind::D3Q19, LatticeKind::D3Q7, Collision::Trt, ViscosityBlend::InverseTau);
    s.params.contact_angles.push(30f64.to_radians());
    let mut a = Sphere::new([6.3, 6.4, 7.4], 2.6, 2);
    a.velocity = [0.02, 0.006, 0.0];
    a.omega = [0.0, 0.004, 0.01];
    let b = Sphere::new([3.5, 9.0, 4.5], 2.0, 0);
    paint(&mut s, &[a, b]);
    let states = (0..32)
        .map(|_| {
            for c in 0..3 {
                a.centre[c] += 2.0 * a.velocity[c];
            }
            [a, b]
        })
        .collect();
    (s, states)
}

pub fn max_diff(a: &Fields, b: &Fields) -> (f64, f64, f64) {
    let (mut dphi, mut dp, mut du) = (0f64, 0f64, 0f64);
    for k in 0..a.dims.count() {
        dphi = dphi.max((a.phi[k] - b.phi[k]).abs());
        dp = dp.max((a.pressure[k] - b.pressure[k]).abs());
        for c in 0..3 {
            du = du.max((a.velocity[k][c] - b.velocity[k][c]).abs());
        }
    }
    (dphi, dp, du)
}

pub fn scale(f: &Fields) -> (f64, f64) {
    let p = f.pressure.iter().fold(0f64, |m, v| m.max(v.abs()));
    let u = f.velocity.iter().fold(0f64, |m, v| m.max(v[0].abs()).max(v[1].abs()).max(v[2].abs()));
    (p, u)
}

/// Fields and diagnostics of `a` (under test) against `b` (reference) after both ran the
/// same steps: |dphi|, |dp|/p and |du|/u below `tol`.
pub fn assert_agree(what: &str, a: &mut dyn Solver, b: &mut dyn Solver, tol: f64) {
    let (fa, fb) = (a.fields().expect("fields"), b.fields().expect("reference fields"));
    assert_eq!(fa.flags, fb.flags, "{what}: solid maps differ");
    let (dphi, dp, du) = max_diff(&fa, &fb);
    let (ps, us) = scale(&fb);
    println!("{what}: |dphi| {dphi:.2e}, |dp|/p {:.2e}, |du|/u {:.2e} (u scale {us:.2e})", dp / ps, du / us);
    assert!(us > 1e-6, "{what}: the test flow must move (u scale {us})");
    assert!(dphi < tol, "{what}: phi differs by {dphi}");
    assert!(dp / ps < tol, "{what}: pressure differs by {dp} (scale {ps})");
    assert!(du / us < tol, "{what}: velocity differs by {du} (scale {us})");
    let (da, db) = (a.diagnostics().expect("diag"), b.diagnostics().expect("reference diag"));
    assert_eq!(da.fluid_nodes, db.fluid_nodes);
    assert_eq!(da.nonfinite, 0);
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-300);
    assert!(rel(da.water_volume, db.water_volume) < tol.min(1e-5), "{what}: water {} vs {}", da.water_volume, db.water_volume);
    assert!(rel(da.max_speed, db.max_speed) < 1e-3);
    assert!(rel(da.kinetic_energy, db.kinetic_energy) < 1e-3);
}

/// Run the moving-grain exchanges on both, then compare fields, books and per-grain loads
/// (`tol` relative; loads to tol / 2 of the capillary scale 2 pi gamma R).
pub fn assert_moving_agree(what: &str, a: &mut dyn Solver, b: &mut dyn Solver, tol: f64) {
    let (s, states) = moving_setup();
    for st in &states {
        a.set_grains(st).expect("grains");
        b.set_grains(st).expect("reference grains");
        a.advance(2).expect("advance");
        b.advance(2).expect("reference advance");
        // Loads taken after every move on one side only: a backend that keeps anything of
        // the solid map for its loads must drop it at each repaint, or the final loads differ.
        a.grain_loads().expect("loads");
    }
    assert_agree(what, a, b, tol);
    let (da, db) = (a.diagnostics().expect("diag"), b.diagnostics().expect("reference diag"));
    println!("books: covered {} / {}, uncovered {} / {}", da.water_covered, db.water_covered, da.water_uncovered, db.water_uncovered);
    assert!(db.water_covered > 0.0 && db.water_uncovered > 0.0, "the moving grain must cover and uncover water");
    let tb = tol.min(1e-5);
    assert!((da.water_covered - db.water_covered).abs() < tb * db.water_covered);
    assert!((da.water_uncovered - db.water_uncovered).abs() < tb * db.water_uncovered);
    assert!((da.conserved_water() - db.conserved_water()).abs() / db.conserved_water() < tb);
    let (la, lb) = (a.grain_loads().expect("loads"), b.grain_loads().expect("reference loads"));
    for (g, (x, y)) in la.iter().zip(&lb).enumerate() {
        let scale = 2.0 * std::f64::consts::PI * s.params.sigma * s.grains[g].radius;
        for (name, u, v) in [
            ("force", x.force, y.force),
            ("fluid force", x.force_fluid, y.force_fluid),
            ("korteweg force", x.force_korteweg, y.force_korteweg),
            ("torque", x.torque, y.torque),
        ] {
            let d = (0..3).map(|c| (u[c] - v[c]).abs()).fold(0.0, f64::max);
            println!("grain {g} {name}: {u:?} reference {v:?}");
            assert!(d < 0.5 * tol * scale, "{what}: grain {g} {name}: {u:?} vs {v:?}");
        }
        assert!((x.wetted_fraction - y.wetted_fraction).abs() < 1e-4);
        assert!((x.contact_line_length - y.contact_line_length).abs() < 1e-3 * y.contact_line_length.max(1.0));
        assert!((x.area - y.area).abs() < 1e-4 * y.area);
    }
}
