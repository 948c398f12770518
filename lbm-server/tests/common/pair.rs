//! The fixed two-grain bridge that the coupling tests share (serve.rs through the Rust
//! client, c_api.rs through the C interface, lammps.rs through LAMMPS): two grains of
//! radius 60 um, 10 um apart on the x axis through the centre of a periodic 320 x 240 x 240
//! um box of 10 um nodes, and a water drop between them that becomes the bridge. The C
//! example protocol/capi/examples/pair.c places its grains the same way by default.

pub const SCENE: &str = concat!(
    r#"
[domain]
size_m = [320e-6, 240e-6, 240e-6]
dx_m = 10e-6
[[water]]
shape = "sphere"
centre_m = [160e-6, 120e-6, 120e-6]
radius_m = 50e-6
kind = "drop"
[[materials]]
contact_angle_deg = 25
"#,
    include_str!("../../../scenes/fragments/water_air_10um.toml")
);

pub const CENTRES: [[f64; 3]; 2] = [[95e-6, 120e-6, 120e-6], [225e-6, 120e-6, 120e-6]];
pub const RADIUS: f64 = 60e-6;
