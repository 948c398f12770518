//! Connected components of a node mask (water clusters, air bubbles), periodic where the
//! domain is.
//!
//! Union-find over the grid: each node of the mask is joined to its already-visited
//! neighbours (the half of the stencil with a smaller index in scan order, plus the wrapped
//! neighbours across periodic faces, which are joined when the scan reaches them), with
//! path halving and union by size. Labels are then numbered in order of each component's
//! first node in scan order, so the same mask always gives the same labels. O(N alpha(N))
//! time, one u32 per node.
//!
//! Connectivity is a choice stated by the caller: `Face` (6 neighbours) is the usual one
//! for a phase (two water nodes touching only along an edge are not one cluster);
//! `Full` (26 neighbours) is the dual one, used for the complement of a 6-connected phase
//! when the two must not cross each other.

use crate::grid::Dims;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Connectivity {
    /// 6 face neighbours.
    Face,
    /// 26 neighbours (faces, edges, corners).
    Full,
}

/// Components of a mask.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Components {
    /// Label of each node: 0 outside the mask, 1..=count inside (first-occurrence order).
    pub label: Vec<u32>,
    /// Number of nodes of component k at index k - 1.
    pub sizes: Vec<usize>,
}

impl Components {
    pub fn count(&self) -> usize {
        self.sizes.len()
    }

    /// Nodes of the largest component (0 when there is none).
    pub fn largest(&self) -> usize {
        self.sizes.iter().copied().max().unwrap_or(0)
    }
}

fn find(parent: &mut [u32], mut a: u32) -> u32 {
    while parent[a as usize] != a {
        let up = parent[parent[a as usize] as usize];
        parent[a as usize] = up;
        a = up;
    }
    a
}

fn union(parent: &mut [u32], size: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra == rb {
        return;
    }
    let (big, small) = if size[ra as usize] >= size[rb as usize] { (ra, rb) } else { (rb, ra) };
    parent[small as usize] = big;
    size[big as usize] += size[small as usize];
}

/// Offsets of the neighbours to join with, for each connectivity: the 3 (or 13) that come
/// before a node in scan order (x fastest); together with their mirror images, which the
/// scan visits from the other node, they cover the whole stencil.
fn half_stencil(c: Connectivity) -> Vec<[i64; 3]> {
    let mut out = Vec::new();
    for dz in -1i64..=1 {
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let nonzero = (dx != 0) as u8 + (dy != 0) as u8 + (dz != 0) as u8;
                let keep = match c {
                    Connectivity::Face => nonzero == 1,
                    Connectivity::Full => nonzero >= 1,
                };
                // "Before" in scan order: the first nonzero of (dz, dy, dx) is negative.
                let before = if dz != 0 {
                    dz < 0
                } else if dy != 0 {
                    dy < 0
                } else {
                    dx < 0
                };
                if keep && before {
                    out.push([dx, dy, dz]);
                }
            }
        }
    }
    out
}

/// Label the connected components of `mask` (one bool per node of `dims`), wrapping on
/// the axes where `periodic` is true.
pub fn components(dims: Dims, mask: &[bool], periodic: [bool; 3], connectivity: Connectivity) -> Components {
    assert_eq!(mask.len(), dims.count(), "mask of {} nodes for a {}x{}x{} grid", mask.len(), dims.nx, dims.ny, dims.nz);
    assert!(dims.count() < u32::MAX as usize, "grid too large for u32 labels");
    let n = [dims.nx as i64, dims.ny as i64, dims.nz as i64];
    let mut parent: Vec<u32> = (0..dims.count() as u32).collect();
    let mut size = vec![1u32; dims.count()];
    let stencil = half_stencil(connectivity);
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                let here = dims.index(x as usize, y as usize, z as usize);
                if !mask[here] {
                    continue;
                }
                'links: for d in &stencil {
                    let mut q = [x + d[0], y + d[1], z + d[2]];
                    for a in 0..3 {
                        if q[a] < 0 || q[a] >= n[a] {
                            if !periodic[a] || n[a] < 2 {
                                continue 'links;
                            }
                            q[a] = q[a].rem_euclid(n[a]);
                        }
                    }
                    let there = dims.index(q[0] as usize, q[1] as usize, q[2] as usize);
                    if there != here && mask[there] {
                        union(&mut parent, &mut size, here as u32, there as u32);
                    }
                }
            }
        }
    }
    // Number the roots in order of first occurrence.
    let mut label = vec![0u32; dims.count()];
    let mut root_label = vec![0u32; dims.count()];
    let mut sizes = Vec::new();
    for k in 0..dims.count() {
        if !mask[k] {
            continue;
        }
        let r = find(&mut parent, k as u32) as usize;
        if root_label[r] == 0 {
            sizes.push(0);
            root_label[r] = sizes.len() as u32;
        }
        label[k] = root_label[r];
        sizes[root_label[r] as usize - 1] += 1;
    }
    Components { label, sizes }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An independent labelling: breadth-first flood fill from each unlabelled node, with
    /// the full neighbour stencil (no half-stencil, no union-find).
    fn flood(dims: Dims, mask: &[bool], periodic: [bool; 3], c: Connectivity) -> Components {
        let n = [dims.nx as i64, dims.ny as i64, dims.nz as i64];
        let mut label = vec![0u32; dims.count()];
        let mut sizes = Vec::new();
        for start in 0..dims.count() {
            if !mask[start] || label[start] != 0 {
                continue;
            }
            sizes.push(0);
            let id = sizes.len() as u32;
            let mut queue = std::collections::VecDeque::from([start]);
            label[start] = id;
            while let Some(k) = queue.pop_front() {
                sizes[id as usize - 1] += 1;
                let p = dims.coords(k).map(|v| v as i64);
                for dz in -1i64..=1 {
                    for dy in -1i64..=1 {
                        for dx in -1i64..=1 {
                            let nz = (dx != 0) as u8 + (dy != 0) as u8 + (dz != 0) as u8;
                            if nz == 0 || (c == Connectivity::Face && nz != 1) {
                                continue;
                            }
                            let mut q = [p[0] + dx, p[1] + dy, p[2] + dz];
                            let mut inside = true;
                            for a in 0..3 {
                                if q[a] < 0 || q[a] >= n[a] {
                                    if periodic[a] {
                                        q[a] = q[a].rem_euclid(n[a]);
                                    } else {
                                        inside = false;
                                    }
                                }
                            }
                            if !inside {
                                continue;
                            }
                            let m = dims.index(q[0] as usize, q[1] as usize, q[2] as usize);
                            if mask[m] && label[m] == 0 {
                                label[m] = id;
                                queue.push_back(m);
                            }
                        }
                    }
                }
            }
        }
        Components { label, sizes }
    }

    fn mask_of(dims: Dims, f: impl Fn(usize, usize, usize) -> bool) -> Vec<bool> {
        (0..dims.count())
            .map(|k| {
                let [x, y, z] = dims.coords(k);
                f(x, y, z)
            })
            .collect()
    }

    #[test]
    fn random_masks_match_an_independent_flood_fill() {
        // Deterministic LCG; fill fractions around the percolation threshold, where
        // components are largest and most tangled.
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (dims, periodic) in [
            (Dims::new(9, 7, 5), [true, true, true]),
            (Dims::new(8, 8, 8), [true, false, true]),
            (Dims::new(12, 5, 1), [false, true, false]),
            (Dims::new(2, 6, 7), [true, true, true]),
        ] {
            for fill in [0.1, 0.25, 0.31, 0.5, 0.7] {
                let mask: Vec<bool> = (0..dims.count()).map(|_| rnd() < fill).collect();
                for c in [Connectivity::Face, Connectivity::Full] {
                    let got = components(dims, &mask, periodic, c);
                    let want = flood(dims, &mask, periodic, c);
                    // Both number components by their first node in scan order: equal.
                    assert_eq!(got, want, "{dims:?} periodic {periodic:?} fill {fill} {c:?}");
                }
            }
        }
    }

    #[test]
    fn a_cluster_across_a_periodic_face_is_one_and_two_without_wrap() {
        let dims = Dims::new(10, 6, 6);
        // A slab of x in {0, 1} and {8, 9}: one slab through the periodic x face.
        let mask = mask_of(dims, |x, _, _| x <= 1 || x >= 8);
        assert_eq!(components(dims, &mask, [true; 3], Connectivity::Face).sizes, vec![4 * 36]);
        assert_eq!(components(dims, &mask, [false, true, true], Connectivity::Face).sizes, vec![72, 72]);
    }

    #[test]
    fn touching_by_a_face_joins_touching_by_an_edge_only_with_full_connectivity() {
        let dims = Dims::new(8, 8, 8);
        let cube = |x0: usize, y0: usize, z0: usize| {
            move |x: usize, y: usize, z: usize| (x0..x0 + 2).contains(&x) && (y0..y0 + 2).contains(&y) && (z0..z0 + 2).contains(&z)
        };
        let (a, b, e) = (cube(1, 1, 1), cube(3, 1, 1), cube(3, 3, 1));
        let faces = mask_of(dims, |x, y, z| a(x, y, z) || b(x, y, z));
        assert_eq!(components(dims, &faces, [false; 3], Connectivity::Face).count(), 1);
        // a and e share only the edge x = 2|3, y = 2|3.
        let edge = mask_of(dims, |x, y, z| a(x, y, z) || e(x, y, z));
        assert_eq!(components(dims, &edge, [false; 3], Connectivity::Face).count(), 2);
        assert_eq!(components(dims, &edge, [false; 3], Connectivity::Full).count(), 1);
    }

    #[test]
    fn single_voxels_empty_and_full_masks() {
        let dims = Dims::new(5, 5, 5);
        // Isolated voxels on a checkerboard of period 2 in every axis (corners apart by 2).
        let sparse = mask_of(dims, |x, y, z| x % 2 == 0 && y % 2 == 0 && z % 2 == 0);
        let c = components(dims, &sparse, [false; 3], Connectivity::Full);
        assert_eq!((c.count(), c.largest()), (27, 1));
        // With wrap on an odd length, x = 0 and x = 4 are neighbours: pairs join.
        let w = components(dims, &sparse, [true, false, false], Connectivity::Face);
        assert_eq!(w.count(), 18);
        assert_eq!(w.largest(), 2);
        let none = components(dims, &vec![false; dims.count()], [true; 3], Connectivity::Face);
        assert_eq!((none.count(), none.largest()), (0, 0));
        let all = components(dims, &vec![true; dims.count()], [true; 3], Connectivity::Full);
        assert_eq!(all.sizes, vec![125]);
        assert!(all.label.iter().all(|&l| l == 1));
    }
}
