//! One test per class of bad scene input: each error must name the key path to change and
//! the allowed range (or the allowed keys), and nothing may be allocated before it.

use lbm_server::scene::{Scene, SceneError};

/// A valid scene; tests replace one line (or append one) to break it.
const BASE: &str = r#"
[domain]
size_m = [12e-6, 12e-6, 10e-6]
dx_m = 1e-6

[fluid]
surface_tension_n_m = 0.072
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = 1e-5
[fluid.air]
density_kg_m3 = 10.0
kinematic_viscosity_m2_s = 1.5e-5

[numerics]
interface_width_lu = 4
mobility_lu = 0.05
tau_water = 0.8

[boundary]
z_min = { wall = { contact_angle_deg = 45 } }
z_max = { wall = { contact_angle_deg = 90 } }

[[water]]
shape = "sphere"
centre_m = [6e-6, 6e-6, 2e-6]
radius_m = 4e-6
kind = "drop"

[output]
steps = 20
every_steps = 10
"#;

fn with(old: &str, new: &str) -> String {
    assert!(BASE.contains(old), "base scene lacks {old:?}");
    BASE.replacen(old, new, 1)
}

fn err_of(text: &str) -> String {
    match Scene::from_toml_str(text) {
        Ok(_) => panic!("scene was accepted:\n{text}"),
        Err(e) => {
            eprintln!("{e}");
            e.to_string()
        }
    }
}

fn assert_names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message lacks {p:?}:\n{msg}");
    }
}

#[test]
fn base_scene_is_valid() {
    let s = Scene::from_toml_str(BASE).expect("base scene");
    assert_eq!(s.numbers.dims, [12, 12, 12]);
    assert_eq!(s.params.contact_angles.len(), 2);
    assert!(s.numbers.sigma_lu < 0.1);
}

#[test]
fn unknown_key_names_table_and_key() {
    let msg = err_of(&with("dx_m = 1e-6", "dx_m = 1e-6\ndxx_m = 2"));
    assert_names(&msg, &["domain.dxx_m", "size_m", "dx_m"]);
    let msg = err_of(&with("mobility_lu = 0.05", "mobility = 0.05"));
    assert_names(&msg, &["numerics.mobility", "mobility_lu"]);
    let msg = err_of(&with("radius_m = 4e-6", "radius = 4e-6"));
    assert_names(&msg, &["water[0].radius", "radius_m"]);
    let msg = err_of(&with("contact_angle_deg = 45", "angle = 45"));
    assert_names(&msg, &["boundary.z_min.wall.angle", "contact_angle_deg"]);
    let msg = err_of(&format!("{BASE}\n[extra]\na = 1\n"));
    assert_names(&msg, &["key `extra`", "domain", "guards"]);
}

#[test]
fn relaxation_times() {
    let msg = err_of(&with("tau_water = 0.8", "tau_water = 0.5"));
    assert_names(&msg, &["numerics.tau_water", "0.5", "(0.5, 10]"]);
    let msg = err_of(&with("tau_water = 0.8", "tau_water = 12"));
    assert_names(&msg, &["numerics.tau_water", "12", "(0.5, 10]"]);
    // Air far too viscous for this dt: tau_air > 10, the message says which inputs to change.
    let msg = err_of(&with("kinematic_viscosity_m2_s = 1.5e-5", "kinematic_viscosity_m2_s = 1e-3"));
    assert_names(&msg, &["fluid.air.kinematic_viscosity_m2_s", "tau_air", "(0.5, 10]", "lower"]);
    let msg = err_of(&with("tau_water = 0.8", "tau_water = 0.8\ndt_s = 1e-9"));
    assert_names(&msg, &["numerics.tau_water", "numerics.dt_s", "exclusive"]);
    let msg = err_of(&with("tau_water = 0.8", "dt_s = 1e-3"));
    assert_names(&msg, &["numerics.dt_s", "tau_water", "(0.5, 10]"]);
}

#[test]
fn interface_width_and_mobility() {
    let msg = err_of(&with("interface_width_lu = 4", "interface_width_lu = 1.5"));
    assert_names(&msg, &["numerics.interface_width_lu", "1.5", "[2, inf)"]);
    let msg = err_of(&with("mobility_lu = 0.05", "mobility_lu = 0"));
    assert_names(&msg, &["numerics.mobility_lu", "(0, inf)"]);
    let msg = err_of(&with("mobility_lu = 0.05", "mobility_lu = 5"));
    assert_names(&msg, &["numerics.mobility_lu", "tau_phi", "(0.5, 10]"]);
}

#[test]
fn contact_angle() {
    for bad in ["0", "180", "-10", "200"] {
        let msg = err_of(&with("contact_angle_deg = 45", &format!("contact_angle_deg = {bad}")));
        assert_names(&msg, &["boundary.z_min.wall.contact_angle_deg", bad, "(0, 180)"]);
    }
}

#[test]
fn size_not_multiple_of_dx() {
    let msg = err_of(&with("size_m = [12e-6, 12e-6, 10e-6]", "size_m = [12.5e-6, 12e-6, 10e-6]"));
    assert_names(&msg, &["domain.size_m[0]", "12.5", "whole number", "domain.dx_m"]);
    let msg = err_of(&with("dx_m = 1e-6", "dx_m = -1e-6"));
    assert_names(&msg, &["domain.dx_m", "(0, inf)"]);
}

#[test]
fn unstable_surface_tension_and_density_ratio() {
    let msg = err_of(&with("surface_tension_n_m = 0.072", "surface_tension_n_m = 1000.0"));
    assert_names(&msg, &["fluid.surface_tension_n_m", "sigma_lu", "[0, 0.1]", "reduce domain.dx_m", "viscosity"]);
    let msg = err_of(&with("density_kg_m3 = 10.0", "density_kg_m3 = 0.5"));
    assert_names(&msg, &["fluid.air.density_kg_m3", "2000", "[1, 1000]"]);
}

#[test]
fn mixed_boundary_on_one_axis() {
    let msg = err_of(&with("z_max = { wall = { contact_angle_deg = 90 } }", "z_max = \"periodic\""));
    assert_names(&msg, &["boundary.z_min", "boundary.z_max", "periodic", "wall"]);
    let msg = err_of(&with("z_max = { wall = { contact_angle_deg = 90 } }", "z_max = \"open\""));
    assert_names(&msg, &["boundary.z_max", "periodic", "wall"]);
}

#[test]
fn shapes_outside_the_domain() {
    let msg = err_of(&with("centre_m = [6e-6, 6e-6, 2e-6]", "centre_m = [6e-6, 6e-6, 20e-6]"));
    assert_names(&msg, &["water[0].centre_m", "outside", "[0, 0.00001]"]);
    let msg = err_of(&with("radius_m = 4e-6", "radius_m = 0"));
    assert_names(&msg, &["water[0].radius_m", "(0, inf)"]);
    let boxed = format!("{BASE}\n[[water]]\nshape = \"box\"\nmin_m = [0, 0, 20e-6]\nmax_m = [1e-6, 1e-6, 30e-6]\nkind = \"bubble\"\n");
    let msg = err_of(&boxed);
    assert_names(&msg, &["water[1]", "does not overlap"]);
    let shape = with("shape = \"sphere\"", "shape = \"cone\"");
    assert_names(&err_of(&shape), &["cone", "sphere", "box", "slab", "fill"]);
}

#[test]
fn output_and_guards() {
    let msg = err_of(&with("steps = 20", "end_time_s = 1.0\nsteps = 20"));
    assert_names(&msg, &["output.end_time_s", "output.steps", "exclusive"]);
    let msg = err_of(&with("steps = 20\n", ""));
    assert_names(&msg, &["output.steps", "output.end_time_s"]);
    let msg = err_of(&format!("{BASE}\n[guards]\nmax_mach = 0\n"));
    assert_names(&msg, &["guards.max_mach", "(0, 1]"]);
    let msg = err_of(&format!("{BASE}\n[guards]\ncheck_every_steps = 0\n"));
    assert_names(&msg, &["guards.check_every_steps", "[1, inf)"]);
    let msg = err_of(&with("[numerics]", "[numerics]\nlattice_g = \"D3Q7\""));
    assert_names(&msg, &["numerics.lattice_g", "D3Q19"]);
}

#[test]
fn grid_too_large_and_memory_estimate() {
    let msg = err_of(&with("dx_m = 1e-6", "dx_m = 1e-9"));
    assert_names(&msg, &["domain.size_m", "domain.dx_m", "nodes", "4294967295"]);
    let s = Scene::from_toml_str(BASE).expect("base scene");
    // D3Q19 + D3Q7 + phi + flag = 28 words per node.
    assert_eq!(s.estimate_bytes(), 4 * 28 * 12 * 12 * 12);
    assert_eq!(s.node_count(), 12 * 12 * 12);
}

#[test]
fn grid_beyond_the_machine_is_refused_before_allocation() {
    // 12e-6 / 8e-9 = 1500 nodes a side: 3.4e9 nodes pass the index check but need ~160 GB of
    // host memory for the setup alone; the run must refuse before allocating it.
    let text = with("dx_m = 1e-6", "dx_m = 8e-9").replace("size_m = [12e-6, 12e-6, 10e-6]", "size_m = [12e-6, 12e-6, 12e-6]");
    let scene = Scene::from_toml_str(&text).expect("valid scene, only too large");
    let out = tempfile::tempdir().expect("tempdir");
    let err = lbm_server::run::run_scene(&scene, out.path(), lbm_server::backend::Backend::from_env(), &Default::default())
        .expect_err("must refuse");
    let msg = format!("{:#}", anyhow::Error::from(err));
    assert_names(&msg, &["checking memory", "nodes", "GiB of host memory", "larger dx"]);
}

#[test]
fn unreadable_and_non_utf8_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("nope.toml");
    let e = Scene::from_file(&missing).expect_err("missing file");
    assert!(matches!(e, SceneError::Read { .. }));
    assert_names(&e.to_string(), &["nope.toml"]);
    let bad = dir.path().join("latin1.toml");
    std::fs::write(&bad, b"[domain]\nsize_m = [1, 1, 1] # caf\xe9\n").expect("write");
    let e = Scene::from_file(&bad).expect_err("non-UTF-8");
    assert!(matches!(e, SceneError::NotUtf8 { .. }));
    assert_names(&e.to_string(), &["latin1.toml", "UTF-8"]);
    let syntax = dir.path().join("syntax.toml");
    std::fs::write(&syntax, "[domain\n").expect("write");
    assert_names(&Scene::from_file(&syntax).expect_err("syntax").to_string(), &["syntax.toml", "line 1"]);
}

// ---- Grains: `[[grains]]`, `[[materials]]` and `grains_csv` ----

/// BASE (fluid 12 x 12 x 10 lu, walls on z, dt = 1e-8 s, 20 steps) with one material and
/// one grain of R = 3 lu in the middle of the fluid; tests replace parts of this tail.
const GRAIN: &str = "\n[[materials]]\ncontact_angle_deg = 40\n\n[[grains]]\ncentre_m = [6e-6, 6e-6, 5e-6]\nradius_m = 3e-6\n";

fn grained(old: &str, new: &str) -> String {
    assert!(GRAIN.contains(old), "grain tail lacks {old:?}");
    format!("{BASE}{}", GRAIN.replacen(old, new, 1))
}

#[test]
fn grain_scene_is_valid_and_overlaps_are_allowed() {
    let s = Scene::from_toml_str(&format!("{BASE}{GRAIN}")).expect("grain scene");
    assert_eq!(s.grains.len(), 1);
    // Overlapping grains (centres 2 lu apart, radii 3 lu) are what DEM contacts look like.
    let two = format!("{BASE}{GRAIN}\n[[grains]]\ncentre_m = [8e-6, 6e-6, 5e-6]\nradius_m = 3e-6\n");
    assert_eq!(Scene::from_toml_str(&two).expect("overlap allowed").grains.len(), 2);
}

#[test]
fn grain_non_finite_numbers() {
    let msg = err_of(&grained("centre_m = [6e-6, 6e-6, 5e-6]", "centre_m = [6e-6, nan, 5e-6]"));
    assert_names(&msg, &["grains[0].centre_m[1]", "NaN", "finite"]);
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 3e-6\nvelocity_m_s = [0, inf, 0]"));
    assert_names(&msg, &["grains[0].velocity_m_s[1]", "inf", "finite"]);
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 3e-6\nangular_velocity_rad_s = [0, 0, -inf]"));
    assert_names(&msg, &["grains[0].angular_velocity_rad_s[2]", "finite"]);
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = nan"));
    assert_names(&msg, &["grains[0].radius_m", "(0, inf)"]);
}

#[test]
fn grain_radius_too_small_or_too_large() {
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 1.5e-6"));
    assert_names(&msg, &["grains[0].radius_m", "1.5", "[2, inf) lattice units", "domain.dx_m"]);
    // The fluid is 10 lu along z: 2 R + 2 lu = 11 lu does not fit between the walls.
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 4.5e-6"));
    assert_names(&msg, &["grains[0].radius_m", "too large", "along z", "10 lu"]);
}

#[test]
fn grain_reaching_into_a_wall() {
    // Surface 0.5 lu above the floor at z = 0: less than the 1 lu of fluid required.
    let msg = err_of(&grained("centre_m = [6e-6, 6e-6, 5e-6]", "centre_m = [6e-6, 6e-6, 3.5e-6]"));
    assert_names(&msg, &["grains[0]", "within 0.500 lu of the wall at z = 0 m", "at least 1 lu"]);
    let msg = err_of(&grained("centre_m = [6e-6, 6e-6, 5e-6]", "centre_m = [6e-6, 6e-6, 2e-6]"));
    assert_names(&msg, &["grains[0]", "reaches into the wall layer at z = 0 m"]);
    // Starts 2 lu below the lid, moves up 0.1 lu/step (10 m/s, dt = 1e-8 s, dx = 1e-6 m):
    // it loses the 1 lu clearance at step 10 of 20.
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 3e-6\nvelocity_m_s = [0, 0, 10]"));
    assert_names(&msg, &["grains[0]", "wall at z = 0.00001 m", "by step 20", "10 m/s along z", "from step 10"]);
    // The same speed along a periodic axis is fine (the grain wraps around).
    assert!(Scene::from_toml_str(&grained("radius_m = 3e-6", "radius_m = 3e-6\nvelocity_m_s = [10, 0, 0]")).is_ok());
    let msg = err_of(&grained("centre_m = [6e-6, 6e-6, 5e-6]", "centre_m = [13e-6, 6e-6, 5e-6]"));
    assert_names(&msg, &["grains[0].centre_m[0]", "outside the fluid domain"]);
}

#[test]
fn grain_too_fast() {
    // 30 m/s = 0.3 lu/step: Mach 0.52, above the default guards.max_mach 0.3.
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 3e-6\nvelocity_m_s = [30, 0, 0]"));
    assert_names(&msg, &["grains[0]", "Mach 0.5196", "guards.max_mach = 0.3"]);
}

#[test]
fn grain_unknown_material_and_bad_materials() {
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 3e-6\nmaterial = 1"));
    assert_names(&msg, &["grains[0].material", "unknown material 1", "1 [[materials]]", "0 to 0"]);
    let msg = err_of(&format!("{BASE}\n[[grains]]\ncentre_m = [6e-6, 6e-6, 5e-6]\nradius_m = 3e-6\n"));
    assert_names(&msg, &["grains[0].material", "unknown material 0", "no [[materials]]"]);
    let msg = err_of(&grained("contact_angle_deg = 40", "contact_angle_deg = 180"));
    assert_names(&msg, &["materials[0].contact_angle_deg", "(0, 180)"]);
    let msg = err_of(&grained("radius_m = 3e-6", "radius_m = 3e-6\nmaterial = -1"));
    assert_names(&msg, &["grains[0].material"]);
}

#[test]
fn grain_unknown_keys_and_misplaced_csv_key() {
    let msg = err_of(&grained("radius_m = 3e-6", "radius = 3e-6"));
    assert_names(&msg, &["grains[0].radius", "radius_m", "velocity_m_s"]);
    let msg = err_of(&grained("contact_angle_deg = 40", "angle = 40"));
    assert_names(&msg, &["materials[0].angle", "contact_angle_deg"]);
    // `grains_csv` below a table header belongs to that table: say where it must go.
    let msg = err_of(&format!("{BASE}grains_csv = \"pack.csv\"\n"));
    assert_names(&msg, &["output.grains_csv", "top-level key", "above the first [table]"]);
}

#[test]
fn grain_centres_coincide() {
    let dup = format!("{BASE}{GRAIN}\n[[grains]]\ncentre_m = [6e-6, 6e-6, 5e-6]\nradius_m = 2e-6\n");
    let msg = err_of(&dup);
    assert_names(&msg, &["grains[1]", "coincides with that of grains[0]"]);
    // x is periodic: x = 0 and x = 12 um are the same point.
    let wrap = format!(
        "{BASE}{}\n[[grains]]\ncentre_m = [12e-6, 6e-6, 5e-6]\nradius_m = 3e-6\n",
        GRAIN.replace("centre_m = [6e-6, 6e-6, 5e-6]", "centre_m = [0, 6e-6, 5e-6]")
    );
    assert_names(&err_of(&wrap), &["grains[1]", "coincides with that of grains[0]"]);
}

/// Write BASE with `grains_csv = "pack.csv"` and one material into a folder with `csv` as
/// pack.csv, and load it from the file (the CSV path is relative to the scene file).
fn csv_scene(csv: Option<&str>) -> (tempfile::TempDir, Result<Scene, SceneError>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = format!("grains_csv = \"pack.csv\"\n{BASE}\n[[materials]]\ncontact_angle_deg = 40\n");
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, text).expect("write scene");
    if let Some(c) = csv {
        std::fs::write(dir.path().join("pack.csv"), c).expect("write csv");
    }
    let r = Scene::from_file(&scene);
    (dir, r)
}

fn csv_err(csv: Option<&str>) -> String {
    match csv_scene(csv).1 {
        Ok(_) => panic!("grains file was accepted:\n{csv:?}"),
        Err(e) => {
            eprintln!("{e}");
            e.to_string()
        }
    }
}

#[test]
fn grains_csv_good_file_loads() {
    let (_d, r) = csv_scene(Some("# a comment\nx_m,y_m,z_m,radius_m\n6e-6,6e-6,5e-6,3e-6\n\n2e-6, 6e-6, 5e-6, 2e-6\n"));
    assert_eq!(r.expect("valid csv").grains.len(), 2);
}

#[test]
fn grains_csv_bad_header() {
    let msg = csv_err(Some("# pack\nx,y,z,r\n6e-6,6e-6,5e-6,3e-6\n"));
    assert_names(&msg, &["pack.csv, line 2", "header \"x,y,z,r\"", "x_m,y_m,z_m,radius_m[,material]"]);
    // Optional groups must be whole and in order.
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,vx_m_s,vy_m_s\n6e-6,6e-6,5e-6,3e-6,0,0\n"));
    assert_names(&msg, &["pack.csv, line 1", "header"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,wx_rad_s,wy_rad_s,wz_rad_s,material\n6e-6,6e-6,5e-6,3e-6,0,0,0,0\n"));
    assert_names(&msg, &["pack.csv, line 1", "header"]);
}

#[test]
fn grains_csv_wrong_column_count() {
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m\n6e-6,6e-6,5e-6,3e-6\n2e-6,6e-6,5e-6\n"));
    assert_names(&msg, &["pack.csv, line 3", "3 values", "4 columns"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,material\n6e-6,6e-6,5e-6,3e-6,0,\n"));
    assert_names(&msg, &["pack.csv, line 2", "6 values", "5 columns"]);
}

#[test]
fn grains_csv_unparsable_values() {
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m\n6e-6,6e-6,5e-6,abc\n"));
    assert_names(&msg, &["pack.csv, line 2, column radius_m", "\"abc\" is not a number"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,material\n6e-6,6e-6,5e-6,3e-6,1.5\n"));
    assert_names(&msg, &["pack.csv, line 2, column material", "\"1.5\" is not a material index"]);
    // Numbers that parse but are not finite are caught by the grain checks, same place.
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,vx_m_s,vy_m_s,vz_m_s\n6e-6,6e-6,5e-6,3e-6,0,NaN,0\n"));
    assert_names(&msg, &["pack.csv, line 2, column vy_m_s", "finite"]);
    // And every other grain check names the line and column too.
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,material\n6e-6,6e-6,5e-6,3e-6,0\n6e-6,6e-6,5e-6,1e-6,0\n"));
    assert_names(&msg, &["pack.csv, line 3, column radius_m", "[2, inf)"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m,material\n6e-6,6e-6,5e-6,3e-6,2\n"));
    assert_names(&msg, &["pack.csv, line 2, column material", "unknown material 2"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m\n6e-6,6e-6,1e-6,3e-6\n"));
    assert_names(&msg, &["pack.csv, line 2", "wall layer"]);
}

#[test]
fn grains_csv_empty_missing_and_coincident() {
    let msg = csv_err(Some(""));
    assert_names(&msg, &["pack.csv", "empty file", "x_m,y_m,z_m,radius_m"]);
    let msg = csv_err(Some("# only comments\n\n"));
    assert_names(&msg, &["pack.csv", "empty file"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m\n"));
    assert_names(&msg, &["pack.csv", "no grains", "line 1"]);
    let msg = csv_err(None);
    assert_names(&msg, &["grains_csv", "cannot read", "pack.csv"]);
    let msg = csv_err(Some("x_m,y_m,z_m,radius_m\n6e-6,6e-6,5e-6,3e-6\n6e-6,6e-6,5e-6,2.5e-6\n"));
    assert_names(&msg, &["pack.csv, line 3", "coincides with that of", "pack.csv, line 2"]);
}

/// Three scenes that every per-key range lets through but the scheme cannot carry (each
/// blows up within a few dozen steps): `check` refuses them naming the key, the value and
/// the limit (scene::stability).
#[test]
fn unstable_scenes_are_refused_with_the_limit() {
    // Surface tension too large for its tau: at tau_water 0.52 (nu_air / nu_water = 1.5) a
    // static drop carries sigma_lu up to ~0.04 (the stability map); 120 N/m is sigma_lu
    // ~0.053 here, inside the hard bound of 0.1.
    let text = with("tau_water = 0.8", "tau_water = 0.52").replacen("surface_tension_n_m = 0.072", "surface_tension_n_m = 120.0", 1);
    let msg = err_of(&text);
    assert_names(&msg, &["fluid.surface_tension_n_m", "sigma_lu", "tau_water 0.5200", "bench --stability"]);
    // Gravity too strong: 1e8 m/s^2 is 0.01 lu per step^2; between the z walls the water
    // would fall at up to sqrt(2 a H) = 0.45 lu/step, Mach 0.8.
    let msg = err_of(&format!("{BASE}\n[body_force]\nacceleration_m_s2 = [0, 0, -1e8]\n"));
    assert_names(&msg, &["body_force.acceleration_m_s2", "[0.000e0, 0.000e0, -1.000e8]", "times it for 20 steps", "guards.max_mach = 0.3"]);
    // A body force density too high: 1e12 N/m^3 along x drives the air (100x lighter) to
    // Mach > 1 within the run.
    let msg = err_of(&format!("{BASE}\n[body_force]\nforce_density_n_m3 = [1e12, 0, 0]\n"));
    assert_names(&msg, &["body_force.force_density_n_m3", "times it for 20 steps", "Mach"]);
    // Gravity at its real value is far inside the bound.
    Scene::from_toml_str(&format!("{BASE}\n[body_force]\nacceleration_m_s2 = [0, 0, -9.81]\n")).expect("real gravity");
}
