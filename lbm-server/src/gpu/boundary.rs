//! The boundary list and grain table as the device holds them: one block of slots per
//! segment (the walls, then each grain), with room to grow so that a repaint rewrites only
//! its own block.

use super::layout::{MAX_REDUCE_GROUPS, PARTIAL_WORDS};
use super::prelude;
use crate::particles::{SolidMap, Sphere};

/// Boundary-list slots of one segment (walls, or one grain): first slot and capacity.
/// Each segment has room to grow, so a repaint rewrites only its own slots.
#[derive(Clone, Copy, Debug)]
pub struct Slots {
    pub start: usize,
    pub cap: usize,
}

fn slot_capacity(len: usize) -> usize {
    len + len / 2 + 32
}

/// The device boundary list: the wall segment, then each grain's, each in its own block of
/// slots (unused slots EMPTY_SLOT); returns the blocks and the list.
pub fn boundary_slots(map: &SolidMap) -> (Vec<Slots>, Vec<[u32; 2]>) {
    let mut slots = Vec::with_capacity(map.segments.len() + 1);
    let mut blist: Vec<[u32; 2]> = Vec::new();
    for (o, seg) in std::iter::once(&map.walls).chain(map.segments.iter()).enumerate() {
        let sl = Slots { start: blist.len(), cap: slot_capacity(seg.len()) };
        blist.extend(seg.iter().map(|&n| [n, o as u32]));
        blist.resize(sl.start + sl.cap, [prelude::EMPTY_SLOT, 0]);
        slots.push(sl);
    }
    (slots, blist)
}

/// Remap entries per batch: (node, value) pairs in the partials buffer.
pub const REMAP_BATCH: usize = MAX_REDUCE_GROUPS * PARTIAL_WORDS / 2;

/// One grain on the device (prelude `Grain`): centre and radius, velocity, angular
/// velocity, boundary segment (first slot, slot count; unused slots are EMPTY_SLOT), the
/// divisions of its geodesic mesh and its material.
pub fn grain_words(g: &Sphere, slots: Slots) -> [u32; 16] {
    let f = |v: f64| (v as f32).to_bits();
    [
        f(g.centre[0]),
        f(g.centre[1]),
        f(g.centre[2]),
        f(g.radius),
        f(g.velocity[0]),
        f(g.velocity[1]),
        f(g.velocity[2]),
        0,
        f(g.omega[0]),
        f(g.omega[1]),
        f(g.omega[2]),
        0,
        slots.start as u32,
        slots.cap as u32,
        crate::particles::contact_line::divisions(g.radius) as u32,
        g.material,
    ]
}
