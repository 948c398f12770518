//! Grains in scene files: `[[grains]]` and `grains_csv` entries become lattice spheres at
//! the hand-computed node coordinates, radii, materials and speeds; the setup paints them
//! where the water shapes would put a sphere of the same size; periodic motion wraps.
//! No solver runs here.

use lbm_server::grid::FLUID;
use lbm_server::scene::shapes::signed_distance_m;
use lbm_server::scene::{schema::Shape, schema::ShapeKind, Scene};

/// Fluid 12 x 10 x 8 lu (dx = 1 um), walls on z (one layer below: grid z = fluid z + 1),
/// dt = (0.8 - 1/2) / 3 dx^2 / nu = 1e-8 s. Two wall materials (0: z_min, 1: z_max), then
/// the two grain materials as lattice materials 2 and 3.
const BASE: &str = r#"
[domain]
size_m = [12e-6, 10e-6, 8e-6]
dx_m = 1e-6
[fluid]
surface_tension_n_m = 0.01
[fluid.water]
density_kg_m3 = 1000.0
kinematic_viscosity_m2_s = 1e-5
[fluid.air]
density_kg_m3 = 100.0
kinematic_viscosity_m2_s = 1e-5
[numerics]
tau_water = 0.8
[boundary]
z_min = { wall = { contact_angle_deg = 45 } }
z_max = { wall = {} }
[[materials]]
contact_angle_deg = 25
[[materials]]
contact_angle_deg = 120
[output]
steps = 100
"#;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn toml_grains_convert_to_node_coordinates() {
    let text = format!(
        "{BASE}\n[[grains]]\ncentre_m = [4e-6, 3.25e-6, 4.5e-6]\nradius_m = 2.5e-6\nmaterial = 1\n\
         velocity_m_s = [1.0, 0, -0.5]\nangular_velocity_rad_s = [0, 2e5, 0]\n\
         [[grains]]\ncentre_m = [9e-6, 6e-6, 4e-6]\nradius_m = 2e-6\n"
    );
    let s = Scene::from_toml_str(&text).expect("scene");
    assert_eq!(s.grains.len(), 2);
    let g = s.grains[0];
    // x, y periodic: node = p / dx - 1/2. z has a wall layer below: node = p / dx - 1/2 + 1.
    assert!(close(g.centre[0], 3.5) && close(g.centre[1], 2.75) && close(g.centre[2], 5.0), "{:?}", g.centre);
    assert!(close(g.radius, 2.5));
    // Grain material 1 follows the two wall materials.
    assert_eq!(g.material, 3);
    // 1 m/s * dt / dx = 1e-8 / 1e-6 = 0.01 lu/step; 2e5 rad/s * 1e-8 s = 2e-3 rad/step.
    assert!(close(g.velocity[0], 0.01) && close(g.velocity[2], -0.005) && g.velocity[1] == 0.0);
    assert!(close(g.omega[1], 2e-3) && g.omega[0] == 0.0 && g.omega[2] == 0.0);
    let h = s.grains[1];
    assert!(close(h.centre[0], 8.5) && close(h.centre[1], 5.5) && close(h.centre[2], 4.5));
    assert_eq!((h.material, h.is_moving()), (2, false));
    // Contact angles per lattice material: walls, then [[materials]].
    let deg: Vec<f64> = s.params.contact_angles.iter().map(|t| t.to_degrees()).collect();
    assert_eq!(deg.len(), 4);
    for (a, b) in deg.iter().zip([45.0, 90.0, 25.0, 120.0]) {
        assert!((a - b).abs() < 1e-9, "{deg:?}");
    }
    assert_eq!((s.numbers.grains, s.numbers.moving_grains), (2, 1));
    assert!(s.grains_move());
}

#[test]
fn csv_grains_follow_toml_grains_and_convert_the_same_way() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("packs")).expect("mkdir");
    std::fs::write(
        dir.path().join("packs/p.csv"),
        "# id 1 and 2\nx_m,y_m,z_m,radius_m,material,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s\n\
         4e-6,3.25e-6,4.5e-6,2.5e-6,1,1.0,0,-0.5,0,2e5,0\n\
         10e-6, 7e-6, 3.5e-6, 2.25e-6, 0, 0, 0, 0, 0, 0, 1e5\n",
    )
    .expect("csv");
    let text = format!("grains_csv = \"packs/p.csv\"\n{BASE}\n[[grains]]\ncentre_m = [2e-6, 2e-6, 4e-6]\nradius_m = 2e-6\n");
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, text).expect("scene");
    let s = Scene::from_file(&path).expect("scene");
    assert_eq!(s.grains.len(), 3);
    // Id 0 is the [[grains]] entry; ids 1, 2 the CSV rows in order.
    assert!(close(s.grains[0].centre[0], 1.5) && close(s.grains[0].centre[2], 4.5));
    let g = s.grains[1];
    assert!(close(g.centre[0], 3.5) && close(g.centre[1], 2.75) && close(g.centre[2], 5.0), "{:?}", g.centre);
    assert!(close(g.radius, 2.5) && g.material == 3);
    assert!(close(g.velocity[0], 0.01) && close(g.velocity[2], -0.005) && close(g.omega[1], 2e-3));
    let h = s.grains[2];
    assert!(close(h.centre[0], 9.5) && close(h.centre[1], 6.5) && close(h.centre[2], 4.0), "{:?}", h.centre);
    assert!(close(h.radius, 2.25) && h.material == 2 && close(h.omega[2], 1e-3));
    assert!(h.velocity.iter().all(|&v| v == 0.0));
    // The inputs remember where each grain came from, for later messages.
    let place = s.grain_inputs[2].source.place(lbm_server::scene::grains::Field::Radius);
    assert_eq!(place, format!("{}, line 4, column radius_m", dir.path().join("packs/p.csv").display()));
}

#[test]
fn setup_paints_grains_where_a_water_sphere_of_the_same_size_lies() {
    // Reference: the water shapes' own signed distance (scene/shapes.rs) with node positions
    // from Geometry::position_m. A grain covers exactly the nodes a [[water]] sphere of the
    // same centre and radius has inside (distance > 0), walls excepted.
    let (c, r) = ([5.3e-6, 4.0e-6, 4.1e-6], 2.7e-6);
    let text = format!("{BASE}\n[[grains]]\ncentre_m = {c:?}\nradius_m = {r:e}\nmaterial = 1\n");
    let s = Scene::from_toml_str(&text).expect("scene");
    let setup = s.setup();
    let d = setup.dims;
    let sphere = Shape::Sphere { centre_m: c, radius_m: r, kind: ShapeKind::Drop };
    let period = [Some(12e-6), Some(10e-6), None];
    let mut inside = 0;
    for n in 0..d.count() {
        let node = d.coords(n);
        if node[2] == 0 || node[2] == d.nz - 1 {
            assert!(setup.flags[n] == 1 || setup.flags[n] == 2, "wall layer at {node:?}");
            continue;
        }
        let want = signed_distance_m(&sphere, s.geometry.position_m(node), period) > 0.0;
        inside += want as usize;
        assert_eq!(setup.flags[n] != FLUID, want, "node {node:?}");
        if want {
            assert_eq!((setup.flags[n], setup.owner[n]), (4, 1), "material 3 + 1, grain 0 + 1 at {node:?}");
            assert_eq!(setup.phi[n], 0.0);
        }
    }
    // 4/3 pi (2.7)^3 = 82.4 lu^3: the staircase holds about that many nodes.
    assert!((inside as f64 - 82.4).abs() < 12.0, "{inside} nodes inside");
    assert_eq!(setup.grains, s.grains);
}

#[test]
fn moving_grains_wrap_across_periodic_faces() {
    // 1 m/s along x = 0.01 lu/step from x = 11.9 um: at step 20 it has crossed x = 12 um and
    // is back at 0.1 um (fluid coordinate 0.1 lu, node coordinate -0.4). z is walled and
    // does not wrap; y does not move.
    let text = format!("{BASE}\n[[grains]]\ncentre_m = [11.9e-6, 5e-6, 4e-6]\nradius_m = 2e-6\nvelocity_m_s = [1.0, 0, 0.05]\n");
    let s = Scene::from_toml_str(&text).expect("scene");
    let at = |step| s.grains_at(step)[0].centre;
    assert!(close(at(0)[0], 11.4));
    assert!(close(at(5)[0], 11.45));
    assert!((at(20)[0] + 0.4).abs() < 1e-9, "{:?}", at(20));
    // 1200 steps = 12 lu = one period: back where it started.
    assert!((at(1200)[0] - 11.4).abs() < 1e-9, "{:?}", at(1200));
    assert!(close(at(20)[1], 4.5));
    // z: 0.05 m/s = 5e-4 lu/step, 100 steps = 0.05 lu, no wrapping on a walled axis.
    assert!(close(at(100)[2], 4.5 + 0.05));
    assert_eq!(s.grains_at(7)[0].velocity, s.grains[0].velocity);
}

#[test]
fn example_bridge_scene_loads() {
    // scenes/bridge.toml: two equal fixed grains of 12 lu at 25 degrees, mirror images of each
    // other about the middle of the gap (x = 31.5 in node coordinates).
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/bridge.toml");
    let s = Scene::from_file(&path).expect("scenes/bridge.toml");
    assert_eq!(s.grains.len(), 2);
    assert!(!s.grains_move());
    let (a, b) = (s.grains[0], s.grains[1]);
    assert!(close(a.radius, 12.0) && close(b.radius, 12.0));
    assert!(close(a.centre[0] + b.centre[0], 2.0 * 31.5) && a.centre[1..] == b.centre[1..]);
    assert_eq!(a.material, b.material);
    let theta = s.params.contact_angles[a.material as usize].to_degrees();
    assert!((theta - 25.0).abs() < 1e-9, "{theta}");
}
