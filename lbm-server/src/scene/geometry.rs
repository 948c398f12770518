//! Where nodes sit in space: the fluid extent, the wall layers around it and the solid map.
//!
//! Nodes are cell centres: fluid node i along an axis sits at (i + 1/2) dx from the fluid
//! origin, so a wall layer just outside the fluid puts the half-way bounce-back wall exactly
//! on the fluid boundary (0 or L). Each wall face is its own material, numbered in the order
//! x_min, x_max, y_min, y_max, z_min, z_max over the faces that are walls.

use super::schema::{Boundary, Face};
use crate::grid::{Dims, Flag, FLUID};
use serde::Serialize;

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Geometry {
    /// Grid size, walls included.
    pub dims: [usize; 3],
    /// Fluid nodes per axis (size_m / dx_m).
    pub fluid_nodes: [usize; 3],
    /// Wall layers below the fluid on each axis (0 or 1): grid index = fluid index + offset.
    pub offset: [usize; 3],
    /// Material of each wall face [axis][min, max] (None = periodic).
    pub materials: [[Option<u32>; 2]; 3],
    /// Contact angle (radians) per material.
    pub contact_angles: Vec<f64>,
    pub dx_m: f64,
}

impl Geometry {
    pub fn new(fluid_nodes: [usize; 3], boundary: &Boundary, dx_m: f64) -> Self {
        let mut dims = fluid_nodes;
        let mut offset = [0; 3];
        let mut materials = [[None; 2]; 3];
        let mut contact_angles = Vec::new();
        for (a, (lo, hi)) in boundary.axes().into_iter().enumerate() {
            for (side, face) in [lo, hi].into_iter().enumerate() {
                if let Face::Wall(w) = face {
                    materials[a][side] = Some(contact_angles.len() as u32);
                    contact_angles.push(w.contact_angle_deg.to_radians());
                    dims[a] += 1;
                    if side == 0 {
                        offset[a] = 1;
                    }
                }
            }
        }
        Geometry { dims, fluid_nodes, offset, materials, contact_angles, dx_m }
    }

    pub fn grid_dims(&self) -> Dims {
        Dims::new(self.dims[0], self.dims[1], self.dims[2])
    }

    pub fn node_count(&self) -> usize {
        self.dims.iter().product()
    }

    /// Position (m, from the fluid origin) of grid node (x, y, z).
    pub fn position_m(&self, node: [usize; 3]) -> [f64; 3] {
        std::array::from_fn(|a| (node[a] as f64 - self.offset[a] as f64 + 0.5) * self.dx_m)
    }

    /// Position of grid node 0 (the VTK origin).
    pub fn origin_m(&self) -> [f64; 3] {
        self.position_m([0, 0, 0])
    }

    pub fn periodic(&self, axis: usize) -> bool {
        self.materials[axis][0].is_none()
    }

    /// Solid map: wall layers get their face's material + 1. Edge and corner nodes shared by
    /// two faces take the first face in material order (they only touch fluid diagonally).
    pub fn flags(&self) -> Vec<Flag> {
        let d = self.grid_dims();
        let mut flags = vec![FLUID; d.count()];
        for (n, flag) in flags.iter_mut().enumerate() {
            let c = d.coords(n);
            'axes: for (a, (&ca, mats)) in c.iter().zip(&self.materials).enumerate() {
                for (side, layer) in [0, self.dims[a] - 1].into_iter().enumerate() {
                    if let Some(m) = mats[side] {
                        if ca == layer {
                            *flag = m + 1;
                            break 'axes;
                        }
                    }
                }
            }
        }
        flags
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::schema::Wall;

    #[test]
    fn walls_add_layers_outside_the_fluid() {
        let b = Boundary {
            z_min: Face::Wall(Wall { contact_angle_deg: 45.0 }),
            z_max: Face::Wall(Wall { contact_angle_deg: 90.0 }),
            ..Default::default()
        };
        let g = Geometry::new([4, 5, 6], &b, 1e-3);
        assert_eq!(g.dims, [4, 5, 8]);
        assert_eq!(g.offset, [0, 0, 1]);
        assert_eq!(g.materials[2], [Some(0), Some(1)]);
        let flags = g.flags();
        let d = g.grid_dims();
        assert_eq!(flags[d.index(0, 0, 0)], 1);
        assert_eq!(flags[d.index(3, 4, 7)], 2);
        assert_eq!(flags[d.index(2, 2, 1)], FLUID);
        assert_eq!(flags.iter().filter(|&&f| f == FLUID).count(), 4 * 5 * 6);
        // The first fluid node is half a spacing above the wall surface at z = 0.
        let p = g.position_m([0, 0, 1]);
        assert!((p[2] - 0.5e-3).abs() < 1e-15);
        assert!((g.origin_m()[2] + 0.5e-3).abs() < 1e-15);
    }
}
