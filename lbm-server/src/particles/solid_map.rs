//! The host's copy of the solid map, and its update when grains move.
//!
//! Both solvers keep one. A grain is repainted only when its centre has moved more than a
//! tolerance since it was last painted; only the nodes around it are visited. A repaint
//! returns the nodes that changed between fluid and solid, so the solver can take the
//! water of covered nodes out of the books and refill uncovered ones. The boundary solids
//! (solid nodes with a fluid neighbour: the nodes the wetting rule and the force
//! integration visit) are kept per grain, so the GPU rewrites only the segments of grains
//! that changed.

use super::{min_image, sealing_owner, SealingStencils, Sphere};
use crate::grid::{Dims, Flag, Setup, FLUID};
use crate::lattice::Lattice;

/// Default repaint tolerance (lu): a grain is repainted once its centre has moved this far
/// since the last repaint. Its wall velocity and wetting normal always use the current
/// position; only the staircase lags, by less than this.
pub const REPAINT_TOLERANCE: f64 = 0.05;

/// Largest displacement (lu) between two repaints: beyond one node spacing an uncovered
/// node might have no fluid neighbour to be refilled from.
pub const MAX_REPAINT_STEP: f64 = 1.0;

#[derive(Clone, Debug)]
pub struct SolidMap {
    pub dims: Dims,
    stencil: Vec<[i32; 3]>,
    sealing: SealingStencils,
    pub flags: Vec<Flag>,
    /// Owning grain index + 1 per node (0: fluid, wall or mask).
    pub owner: Vec<u32>,
    /// Current kinematics of every grain.
    pub grains: Vec<Sphere>,
    /// Centres as last painted.
    painted: Vec<[f64; 3]>,
    /// Boundary solids that belong to no grain (walls, masks), ascending.
    pub walls: Vec<u32>,
    /// Boundary solids of each grain, ascending.
    pub segments: Vec<Vec<u32>>,
}

/// What a repaint changed.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Remap {
    /// Fluid nodes now inside a grain (their water leaves the books).
    pub covered: Vec<u32>,
    /// Solid nodes now fluid, with the index of the grain that left them (to be refilled
    /// at that grain's surface velocity).
    pub uncovered: Vec<(u32, u32)>,
    /// Solid nodes that passed from one grain to another (in an overlap).
    pub reowned: Vec<u32>,
    /// Grains whose boundary segment was rebuilt.
    pub grains: Vec<usize>,
    /// Whether the wall segment changed.
    pub walls: bool,
}

impl Remap {
    pub fn is_empty(&self) -> bool {
        self.covered.is_empty() && self.uncovered.is_empty() && self.reowned.is_empty() && self.grains.is_empty() && !self.walls
    }
}

#[derive(Debug, thiserror::Error)]
pub enum MoveError {
    #[error("{got} grain states given, the solid map holds {want} grains")]
    Count { got: usize, want: usize },
    #[error("grain {index}: {what} is not finite")]
    NotFinite { index: usize, what: &'static str },
    #[error("grain {index} moved {moved:.3} lu since its last repaint, more than {max} lu; exchange states more often")]
    TooFar { index: usize, moved: f64, max: f64 },
    #[error("grain {index}: radius changed from {from} to {to} lu; grains keep their size")]
    Radius { index: usize, from: f64, to: f64 },
}

fn dist(d: [f64; 3]) -> f64 {
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

impl SolidMap {
    /// The centres as last painted (the staircase in `flags` is theirs).
    pub fn painted(&self) -> &[[f64; 3]] {
        &self.painted
    }

    pub fn new(setup: &Setup) -> Self {
        let stencil = Lattice::new(setup.params.lattice_g).e;
        let mut m = SolidMap {
            dims: setup.dims,
            stencil,
            sealing: SealingStencils::new(&setup.params),
            flags: setup.flags.clone(),
            owner: setup.owner.clone(),
            grains: setup.grains.clone(),
            painted: setup.grains.iter().map(|g| g.centre).collect(),
            walls: Vec::new(),
            segments: vec![Vec::new(); setup.grains.len()],
        };
        for n in 0..m.dims.count() {
            if m.is_boundary(n) {
                match m.owner[n] {
                    0 => m.walls.push(n as u32),
                    o => m.segments[o as usize - 1].push(n as u32),
                }
            }
        }
        m
    }

    /// A solid node with a fluid neighbour in the hydrodynamic stencil.
    pub fn is_boundary(&self, n: usize) -> bool {
        if self.flags[n] == FLUID {
            return false;
        }
        let c = self.dims.coords(n);
        self.stencil.iter().any(|&e| self.flags[self.dims.neighbour_at(c, e)] == FLUID)
    }

    /// All boundary solids: walls first, then each grain's segment.
    pub fn boundary(&self) -> Vec<u32> {
        let mut b = self.walls.clone();
        for s in &self.segments {
            b.extend_from_slice(s);
        }
        b
    }

    fn inside(&self, g: &Sphere, n: usize) -> bool {
        let c = self.dims.coords(n);
        let d = min_image(self.dims, [c[0] as f64, c[1] as f64, c[2] as f64], g.centre);
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < g.radius * g.radius
    }

    /// Whether node `n` is solid without the sealing rule: a wall or mask, or inside the
    /// grain that owns it (as painted).
    fn painted_solid(&self, n: usize) -> bool {
        self.flags[n] != FLUID && (self.owner[n] == 0 || self.inside_painted(self.owner[n] as usize - 1, n))
    }

    fn inside_painted(&self, g: usize, n: usize) -> bool {
        self.inside(&Sphere { centre: self.painted[g], ..self.grains[g] }, n)
    }

    /// Bring the sealed pockets up to date after a repaint, as a fresh paint would have them
    /// (particles::paint): a fluid node that is now sealed is covered (or, if this update
    /// had just uncovered it, stays solid), and a sealed node that now has a fluid
    /// neighbour is uncovered. A sealed node's owner may differ from a fresh paint's (the
    /// nearest grain changes as grains move); it has no fluid neighbour, so no link and no
    /// wetting rule use it.
    fn seal(&mut self, remap: &mut Remap, touched: &mut [bool]) {
        // Whether a node is sealed depends only on the node and its neighbours: only the
        // nodes that changed between fluid and solid, and their neighbours, can change.
        let mut candidates: Vec<usize> = Vec::new();
        let near = self.sealing.union();
        for n in remap.covered.iter().copied().chain(remap.uncovered.iter().map(|&(n, _)| n)) {
            let n = n as usize;
            candidates.push(n);
            candidates.extend(near.iter().map(|&e| self.dims.neighbour(n, e)));
        }
        if candidates.is_empty() {
            return;
        }
        candidates.sort_unstable();
        candidates.dedup();
        let painted: Vec<Sphere> = self.grains.iter().zip(&self.painted).map(|(g, &c)| Sphere { centre: c, ..*g }).collect();
        let mut changes = Vec::new();
        for n in candidates {
            // Walls and nodes inside their grain are solid whatever their neighbours.
            if self.painted_solid(n) {
                continue;
            }
            let was_solid = self.flags[n] != FLUID;
            let o = sealing_owner(self.dims, &self.sealing, &self.owner, &painted, n, |m| self.painted_solid(m));
            if o != if was_solid { Some(self.owner[n]) } else { None } {
                changes.push((n, was_solid, o));
            }
        }
        for (n, was_solid, o) in changes {
            let before = self.owner[n];
            if before > 0 {
                touched[before as usize - 1] = true;
            }
            match o {
                Some(o) => {
                    touched[o as usize - 1] = true;
                    self.owner[n] = o;
                    self.flags[n] = self.grains[o as usize - 1].material + 1;
                    let k = n as u32;
                    if was_solid {
                        remap.reowned.push(k);
                    } else if let Some(i) = remap.uncovered.iter().position(|&(m, _)| m == k) {
                        // Uncovered by this update and sealed: it never becomes fluid (its
                        // owner before the update was the grain that left it).
                        let (_, g) = remap.uncovered.remove(i);
                        if o != g + 1 {
                            remap.reowned.push(k);
                        }
                    } else {
                        remap.covered.push(k);
                    }
                }
                None => {
                    self.owner[n] = 0;
                    self.flags[n] = FLUID;
                    remap.uncovered.push((n as u32, before - 1));
                }
            }
        }
    }

    /// Node indices of the box around centres `a` and `b` of radius r, grown by `pad` (each
    /// node once, wrapped periodically).
    fn region(&self, a: [f64; 3], b: [f64; 3], r: f64, pad: f64) -> Vec<usize> {
        let len = self.dims.as_array();
        let d = min_image(self.dims, b, a);
        let mut ranges = [(0i64, 0i64); 3];
        for ax in 0..3 {
            let (lo, hi) = (a[ax].min(a[ax] + d[ax]), a[ax].max(a[ax] + d[ax]));
            let (mut l, mut h) = ((lo - r - pad).floor() as i64, (hi + r + pad).ceil() as i64);
            if h - l + 1 >= len[ax] as i64 {
                (l, h) = (0, len[ax] as i64 - 1);
            }
            ranges[ax] = (l, h);
        }
        let w = |v: i64, l: usize| v.rem_euclid(l as i64) as usize;
        let mut out = Vec::new();
        for z in ranges[2].0..=ranges[2].1 {
            for y in ranges[1].0..=ranges[1].1 {
                for x in ranges[0].0..=ranges[0].1 {
                    out.push(self.dims.index(w(x, len[0]), w(y, len[1]), w(z, len[2])));
                }
            }
        }
        out
    }

    /// Take new grain states (same grains, same order). Grains that moved more than `tol`
    /// since their last repaint are repainted; the rest only update their kinematics.
    pub fn update(&mut self, grains: &[Sphere], tol: f64) -> Result<Remap, MoveError> {
        if grains.len() != self.grains.len() {
            return Err(MoveError::Count { got: grains.len(), want: self.grains.len() });
        }
        let mut moved = Vec::new();
        for (i, g) in grains.iter().enumerate() {
            for (what, v) in [("centre", g.centre), ("velocity", g.velocity), ("angular velocity", g.omega)] {
                if v.iter().any(|c| !c.is_finite()) {
                    return Err(MoveError::NotFinite { index: i, what });
                }
            }
            if g.radius != self.grains[i].radius {
                return Err(MoveError::Radius { index: i, from: self.grains[i].radius, to: g.radius });
            }
            let m = dist(min_image(self.dims, g.centre, self.painted[i]));
            if m > MAX_REPAINT_STEP {
                return Err(MoveError::TooFar { index: i, moved: m, max: MAX_REPAINT_STEP });
            }
            if m > tol {
                moved.push(i);
            }
        }
        self.grains.copy_from_slice(grains);
        let mut remap = Remap::default();
        if moved.is_empty() {
            return Ok(remap);
        }
        let reach = |a: &Sphere, b: &Sphere, pad: f64| {
            let d = min_image(self.dims, a.centre, b.centre);
            d.iter().all(|c| c.abs() < a.radius + b.radius + pad)
        };
        let mut touched = vec![false; self.grains.len()];
        let mut wall_nodes = Vec::new();
        for &g in &moved {
            let sp = self.grains[g];
            // Grains that could own a node of this region (including g itself).
            let near: Vec<usize> = (0..self.grains.len()).filter(|&h| reach(&sp, &self.grains[h], 3.0)).collect();
            for &h in &near {
                touched[h] = true;
            }
            for n in self.region(self.painted[g], sp.centre, sp.radius, 1.0) {
                let inside = self.inside(&sp, n);
                if self.owner[n] == g as u32 + 1 && !inside {
                    match near.iter().copied().find(|&h| h != g && self.inside_painted(h, n)) {
                        Some(h) => {
                            self.owner[n] = h as u32 + 1;
                            self.flags[n] = self.grains[h].material + 1;
                            remap.reowned.push(n as u32);
                        }
                        None => {
                            self.owner[n] = 0;
                            self.flags[n] = FLUID;
                            remap.uncovered.push((n as u32, g as u32));
                        }
                    }
                } else if inside && self.flags[n] == FLUID {
                    self.owner[n] = g as u32 + 1;
                    self.flags[n] = sp.material + 1;
                    remap.covered.push(n as u32);
                } else if inside
                    && self.owner[n] > 0
                    && self.owner[n] != g as u32 + 1
                    && !self.inside_painted(self.owner[n] as usize - 1, n)
                {
                    // Another grain's sealed pocket (particles::sealing_owner), now inside g.
                    touched[self.owner[n] as usize - 1] = true;
                    self.owner[n] = g as u32 + 1;
                    self.flags[n] = sp.material + 1;
                    remap.reowned.push(n as u32);
                }
            }
            self.painted[g] = sp.centre;
            // Wall and mask solids next to the region may gain or lose fluid neighbours.
            for n in self.region(sp.centre, sp.centre, sp.radius, 3.0) {
                if self.flags[n] != FLUID && self.owner[n] == 0 {
                    wall_nodes.push(n as u32);
                }
            }
        }
        // A node covered and then uncovered in the same update (two grains) stays fluid:
        // count neither. One uncovered and then covered by a grain repainted later in the
        // loop stays solid and only changes owner.
        remap.covered.retain(|&n| self.flags[n as usize] != FLUID);
        let recovered: Vec<u32> = remap.uncovered.iter().map(|&(n, _)| n).filter(|&n| self.flags[n as usize] != FLUID).collect();
        if !recovered.is_empty() {
            remap.uncovered.retain(|&(n, _)| self.flags[n as usize] == FLUID);
            remap.covered.retain(|n| !recovered.contains(n));
            remap.reowned.extend(recovered);
        }
        self.seal(&mut remap, &mut touched);
        for h in 0..self.grains.len() {
            if touched[h] {
                let sp = self.grains[h];
                let seg: Vec<u32> = {
                    let mut v: Vec<u32> = self
                        .region(self.painted[h], self.painted[h], sp.radius, 1.0)
                        .into_iter()
                        .filter(|&n| self.owner[n] == h as u32 + 1 && self.is_boundary(n))
                        .map(|n| n as u32)
                        .collect();
                    v.sort_unstable();
                    v.dedup();
                    v
                };
                if seg != self.segments[h] {
                    self.segments[h] = seg;
                    remap.grains.push(h);
                }
            }
        }
        if !wall_nodes.is_empty() {
            wall_nodes.sort_unstable();
            wall_nodes.dedup();
            let before = self.walls.clone();
            self.walls.retain(|n| wall_nodes.binary_search(n).is_err());
            for &n in &wall_nodes {
                if self.is_boundary(n as usize) {
                    self.walls.push(n);
                }
            }
            self.walls.sort_unstable();
            remap.walls = self.walls != before;
        }
        Ok(remap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::drop_setup;
    use crate::lattice::LatticeKind;
    use crate::particles::paint;

    fn fresh(grains: &[Sphere]) -> SolidMap {
        fresh_in(32, grains)
    }

    fn fresh_in(n: usize, grains: &[Sphere]) -> SolidMap {
        let mut s = drop_setup(n, LatticeKind::D3Q19, LatticeKind::D3Q7);
        paint(&mut s, grains);
        SolidMap::new(&s)
    }

    #[test]
    fn moving_a_grain_matches_painting_it_there() {
        // Reference: painting from scratch at the final positions. Two grains in contact
        // (overlapping by 1 lu) move through several small steps, across the periodic face.
        let a0 = Sphere::new([3.0, 16.2, 15.7], 5.5, 0);
        let b0 = Sphere::new([13.0, 16.0, 16.1], 5.5, 1);
        let mut map = fresh(&[a0, b0]);
        let (mut a, mut b) = (a0, b0);
        for _ in 0..12 {
            a.centre[0] -= 0.37;
            a.centre[1] += 0.11;
            b.centre[2] += 0.23;
            map.update(&[a, b], REPAINT_TOLERANCE).expect("update");
        }
        let want = fresh(&[a, b]);
        let solid = |m: &SolidMap| m.flags.iter().map(|&f| f != FLUID).collect::<Vec<_>>();
        assert_eq!(solid(&map), solid(&want));
        // Ownership may differ only in the overlap, where either grain may keep a node.
        for n in 0..map.flags.len() {
            if map.owner[n] != want.owner[n] {
                assert!(map.inside(&a, n) && map.inside(&b, n), "node {n} owner {} vs {}", map.owner[n], want.owner[n]);
            }
        }
        assert_eq!(map.boundary().len(), want.boundary().len());
        assert_eq!(map.walls, want.walls);
    }

    /// Solid nodes outside every grain: the sealed pockets of particles::sealing_owner.
    fn sealed(m: &SolidMap, grains: &[Sphere]) -> usize {
        (0..m.flags.len()).filter(|&n| m.flags[n] != FLUID && !grains.iter().any(|g| m.inside(g, n))).count()
    }

    /// Move the pair (a0, b0) in a box of n^3 along its line of centres to each separation
    /// offset in `path` (lu from the start, negative towards overlap; the first is painted
    /// fresh) and check that every repainted map has the solids and boundary of a fresh
    /// paint at the same centres and that no fluid node lacks a fluid neighbour in either
    /// stencil; `check` then sees each repaint (its number, the offset, the map, the grains).
    fn follow(n: usize, a0: Sphere, b0: Sphere, path: &[f64], mut check: impl FnMut(usize, f64, &SolidMap, &[Sphere; 2])) {
        let len = dist(std::array::from_fn(|k| a0.centre[k] - b0.centre[k]));
        let unit: Vec<f64> = (0..3).map(|k| (a0.centre[k] - b0.centre[k]) / len).collect();
        let place = |apart: f64| {
            let (mut a, mut b) = (a0, b0);
            for k in 0..3 {
                a.centre[k] += 0.5 * apart * unit[k];
                b.centre[k] -= 0.5 * apart * unit[k];
            }
            [a, b]
        };
        let mut map = fresh_in(n, &place(path[0]));
        for (k, &apart) in path.iter().enumerate().skip(1) {
            let grains = place(apart);
            map.update(&grains, REPAINT_TOLERANCE).expect("update");
            assert_eq!(map.painted(), grains.iter().map(|g| g.centre).collect::<Vec<_>>(), "repaint {k}: not repainted");
            let want = fresh_in(n, &grains);
            let differ: Vec<usize> = (0..map.flags.len()).filter(|&n| (map.flags[n] == FLUID) != (want.flags[n] == FLUID)).collect();
            assert!(
                differ.is_empty(),
                "repaint {k}: {} nodes differ from the fresh paint, first at {:?}",
                differ.len(),
                map.dims.coords(differ[0])
            );
            assert_eq!(map.boundary().len(), want.boundary().len(), "repaint {k}");
            for n in 0..map.flags.len() {
                if map.flags[n] == FLUID {
                    for st in [&map.sealing.hydro, &map.sealing.phase] {
                        let open = st.iter().any(|&e| map.flags[map.dims.neighbour(n, e)] == FLUID);
                        assert!(open, "repaint {k}: fluid node {:?} has no fluid neighbour", map.dims.coords(n));
                    }
                }
            }
            check(k, apart, &map, &grains);
        }
    }

    #[test]
    fn sealed_pockets_follow_moving_grains_as_a_fresh_paint() {
        // Reference: painting from scratch at the painted centres, where a fluid node with
        // no fluid neighbour in the hydrodynamic or the phase-field stencil is solid. The
        // pair is the one that blew up the deep-drying run (docs/validation.md): grains of
        // 4.34 and 4.25 lu whose contact falls within 0.003 lu of node (16, 16, 16), on a
        // line of centres that no lattice direction is normal to, so that all 18 neighbours
        // of that node are solid (only within +-0.005 lu of that separation). They approach
        // along the line in repaints of 0.12 lu from 0.36 lu apart to 0.36 lu of overlap
        // and part again: the node is sealed on the way in (a fluid node covered), on the
        // way out (a node a grain leaves stays solid) and opened after (uncovered).
        let a0 = Sphere::new([19.5816, 16.5582, 13.6097], 4.3387, 0);
        let b0 = Sphere::new([12.4125, 15.2419, 18.1488], 4.2484, 1);
        let path = [0.36, 0.24, 0.12, 0.0, -0.12, -0.24, -0.36, -0.24, -0.12, 0.0, 0.12, 0.24, 0.36];
        follow(32, a0, b0, &path, |k, apart, map, grains| {
            // The path must make the pocket, or the test checks nothing.
            let node = map.dims.index(16, 16, 16);
            let sealed_here = map.flags[node] != FLUID && !grains.iter().any(|g| map.inside(g, node));
            assert_eq!(sealed_here, apart == 0.0, "repaint {k} (apart {apart}): node (16, 16, 16) sealed {sealed_here}");
            assert_eq!(sealed(map, grains), usize::from(apart == 0.0), "repaint {k}");
        });
    }

    #[test]
    fn wedge_nodes_with_no_phase_field_link_follow_moving_grains_as_a_fresh_paint() {
        // The pair of the --medium blow-up (particles::tests), 0.044 lu apart at the start,
        // approaching in repaints of 0.12 lu to 0.56 lu of overlap and parting again. Its
        // contact wedge holds nodes with D3Q19 links but no D3Q7 link: they are sealed and
        // opened as the wedge moves, and every repaint must agree with a fresh paint.
        let a0 = Sphere::new([31.73521, 28.72979, 23.12529], 9.235294, 0);
        let b0 = Sphere::new([16.50940, 20.38935, 17.49635], 8.960784, 1);
        let path: Vec<f64> = (0..=5).chain((0..5).rev()).map(|k| 0.044 - 0.12 * k as f64).collect();
        let mut counts = Vec::new();
        follow(48, a0, b0, &path, |_, _, map, grains| counts.push(sealed(map, grains)));
        // The path must seal wedge nodes and change them, or the test checks nothing.
        assert!(counts.iter().any(|&c| c > 0), "no sealed node on the path: {counts:?}");
        assert!(counts.windows(2).any(|w| w[0] != w[1]), "the sealed nodes never change: {counts:?}");
    }

    #[test]
    fn covered_and_uncovered_nodes_balance_for_a_translation() {
        // A sphere of fixed size keeps its node count to within the staircase change:
        // covered - uncovered equals the change in painted volume exactly.
        let g0 = Sphere::new([16.0, 16.0, 16.0], 6.0, 0);
        let mut map = fresh(&[g0]);
        let before = map.owner.iter().filter(|&&o| o == 1).count() as i64;
        let mut g = g0;
        g.centre = [16.4, 15.8, 16.3];
        let r = map.update(&[g], REPAINT_TOLERANCE).expect("update");
        let after = map.owner.iter().filter(|&&o| o == 1).count() as i64;
        assert!(!r.covered.is_empty() && !r.uncovered.is_empty());
        assert_eq!(r.covered.len() as i64 - r.uncovered.len() as i64, after - before);
        // Small moves below the tolerance repaint nothing.
        g.centre[0] += 0.01;
        assert!(map.update(&[g], REPAINT_TOLERANCE).expect("update").is_empty());
    }

    #[test]
    fn bad_moves_are_refused() {
        let g0 = Sphere::new([16.0, 16.0, 16.0], 6.0, 0);
        let mut map = fresh(&[g0]);
        let mut g = g0;
        g.centre[0] += 1.5;
        assert!(matches!(map.update(&[g], 0.05), Err(MoveError::TooFar { index: 0, .. })));
        g.centre[0] = f64::NAN;
        assert!(matches!(map.update(&[g], 0.05), Err(MoveError::NotFinite { index: 0, .. })));
        assert!(matches!(map.update(&[g0, g0], 0.05), Err(MoveError::Count { got: 2, want: 1 })));
    }
}
