//! Force and torque on each grain (paper eq. 7, particles::loads), summed over the links
//! from fluid nodes into the grain's boundary solids and, for the sharp contact line and
//! wet cap, over the grain's geodesic mesh (particles::contact_line); forces.wgsl is the
//! GPU's twin.

use super::real::Real;
use super::stencil::{Stencil, QMAX};
use super::{neg, Engine};
use crate::grid::FLUID;
use crate::particles::contact_line::{cut, divisions, face_triangles, vertex, FACES};
use crate::particles::loads::{LOAD_WORDS, PURE_PHASE};
use crate::particles::{min_image, GrainLoad, Sphere};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use std::collections::{BTreeMap, BTreeSet};

/// What the loads need of the solid map, kept until the map changes (a repaint or a
/// restart) so that a load integration reads populations and phi, not the map.
#[derive(Clone, Debug, Default)]
pub(super) struct LoadCache {
    grains: Vec<GrainLinks>,
    /// Whether a node's phi is current: fluid nodes and boundary solids (ghost phi), the
    /// nodes the sharp contact line interpolates from.
    live: Vec<bool>,
    /// The unit geodesic meshes of the grains' division counts.
    meshes: BTreeMap<usize, UnitMesh>,
}

/// A geodesic mesh on the unit sphere (particles::contact_line): the vertices face after
/// face, each face's (n + 1)^2 slots indexed i (n + 1) + j (i + j <= n; the rest unused),
/// the triangles of a face as slot triples, and the area vector of each triangle of the
/// whole mesh when it is wholly wet (face after face) and of each face, so that the walk
/// cuts only the triangles the line crosses (a few per cent of them).
#[derive(Clone, Debug)]
struct UnitMesh {
    n: usize,
    vertices: Vec<[f64; 3]>,
    triangles: Vec<[usize; 3]>,
    wet_area: Vec<[f64; 3]>,
    /// The sum of `wet_area` over each face's triangles.
    face_area: Vec<[f64; 3]>,
}

/// The links of one grain from fluid nodes into its boundary solids, grouped by fluid node.
#[derive(Clone, Debug, Default)]
struct GrainLinks {
    /// Each fluid node next to the grain: its index, its coordinates, whether all its
    /// neighbours are reached without wrapping, and the end of its links in `links`.
    nodes: Vec<LinkNode>,
    /// (direction into the solid, slot of g_i at the node); the solids are the grain's own
    /// (its segment), so the grain's kinematics give their bounce-back terms.
    links: Vec<(u8, u32)>,
}

#[derive(Clone, Copy, Debug)]
struct LinkNode {
    f: u32,
    at: [u32; 3],
    inner: bool,
    end: u32,
}

impl<T: Real, G: Stencil, H: Stencil> Engine<T, G, H> {
    /// The loads of every grain, in the grains' order.
    pub(super) fn loads(&mut self) -> Vec<GrainLoad> {
        if self.load_cache.is_none() {
            let this = &*self;
            let grains = (0..this.map.grains.len()).into_par_iter().map(|h| this.grain_links(h)).collect();
            let mut live: Vec<bool> = self.flags.par_iter().map(|&f| f == FLUID).collect();
            for &s in &self.boundary {
                live[s as usize] = true;
            }
            let meshes = self.map.grains.iter().map(|g| divisions(g.radius)).collect::<BTreeSet<_>>();
            let meshes = meshes.into_iter().map(|n| (n, UnitMesh::new(n))).collect();
            self.load_cache = Some(LoadCache { grains, live, meshes });
        }
        let this = &*self;
        let cache = this.load_cache.as_ref().expect("built above");
        cache.grains.par_iter().enumerate().map(|(h, l)| GrainLoad::from_words(&this.load_words(h, l, cache))).collect()
    }

    /// The links of grain `h` in the order of the sorted (fluid node, direction, solid)
    /// triples, the order the load sums run in.
    fn grain_links(&self, h: usize) -> GrainLinks {
        let mut links: Vec<(usize, usize, usize)> = Vec::with_capacity(6 * self.map.segments[h].len());
        for &s in &self.map.segments[h] {
            let s = s as usize;
            let c = self.dims.coords(s);
            for i in 1..G::Q {
                let f = self.dims.neighbour_at(c, neg(G::E[i]));
                if self.is_fluid(f) {
                    links.push((f, i, s));
                }
            }
        }
        links.sort_unstable();
        let d = self.dims;
        let inner = |c: usize, len: usize| c >= 1 && c + 1 < len;
        let mut out = GrainLinks { nodes: Vec::new(), links: Vec::with_capacity(links.len()) };
        for &(f, i, _) in &links {
            if out.nodes.last().is_none_or(|n| n.f as usize != f) {
                let c = d.coords(f);
                let inner = inner(c[0], d.nx) && inner(c[1], d.ny) && inner(c[2], d.nz);
                out.nodes.push(LinkNode { f: f as u32, at: c.map(|v| v as u32), inner, end: 0 });
            }
            out.links.push((i as u8, self.slot(G::Q, i, f) as u32));
            out.nodes.last_mut().expect("pushed").end = out.links.len() as u32;
        }
        out
    }

    /// Isotropic gradient of phi at node f (the loads' interface normal); `off` holds the
    /// index offsets of the directions, used where no neighbour wraps.
    fn grad_phi(&self, node: &LinkNode, off: &[isize]) -> Vector3<f64> {
        let mut grad = Vector3::zeros();
        let c = node.at.map(|v| v as usize);
        for i in 1..G::Q {
            let k = if node.inner { (node.f as isize + off[i]) as usize } else { self.dims.neighbour_at(c, G::E[i]) };
            grad += lattice_vector(G::E[i]) * (G::W[i] * self.phi[k].f64());
        }
        grad / G::CS2
    }

    /// The words of particles::loads::GrainLoad::from_words for grain `h`, whose links are `l`.
    ///
    /// The links from fluid nodes into the grain's boundary solids are taken grouped by
    /// fluid node: a node's phase field, density and gradient (18 neighbour reads) serve all
    /// of its links, about four on a sphere, instead of being read again for each, and the
    /// terms linear in the area vectors are summed per node. The sums are forces.wgsl's link
    /// by link, in another order.
    fn load_words(&self, h: usize, l: &GrainLinks, cache: &LoadCache) -> [f64; LOAD_WORDS] {
        let p = &self.p;
        let sp = &self.map.grains[h];
        let centre = Vector3::from(sp.centre);
        let (beta, kappa, gamma) = (p.beta(), p.kappa(), p.sigma);
        let (nx, plane) = (self.dims.nx as isize, self.plane_len() as isize);
        let off: Vec<isize> = G::E.iter().map(|e| e[0] as isize + nx * e[1] as isize + plane * e[2] as isize).collect();
        let moving = sp.is_moving();
        // Per direction: 2 w_i / cs2 (Ladd's term per unit e_i . u_w, and minus the area
        // vector per unit e_i) and cs2 / (2 w_i) (a link's pressure per unit population), so
        // that the links multiply instead of divide.
        let ladd_w: [f64; QMAX] = std::array::from_fn(|i| if i < G::Q { 2.0 * G::W[i] / G::CS2 } else { 0.0 });
        let press_w: [f64; QMAX] = std::array::from_fn(|i| if i < G::Q { G::CS2 / (2.0 * G::W[i]) } else { 0.0 });
        // Kinematics set since the last collision (remap.rs, `defer_kinematics`): the
        // next pulls still bounce with the links' present ones.
        let pull = self.kin.get(h).filter(|k| *k != sp);
        // The links' populations read in one pass first: scattered over the planes, they
        // miss the cache, and independent loads wait for memory together rather than one by
        // one between the links' arithmetic.
        let g: Vec<T> = l.links.iter().map(|&(_, slot)| self.g[slot as usize]).collect();
        let mut w = [0.0; LOAD_WORDS];
        let mut first = 0;
        for node in &l.nodes {
            let f = node.f as usize;
            let phi = self.phi[f].f64();
            let rho = p.density(phi);
            let grad = self.grad_phi(node, &off);
            let gn = grad.norm();
            let nh = if gn > 1e-9 { grad / gn } else { Vector3::zeros() };
            let fk = beta * phi * phi * (1.0 - phi) * (1.0 - phi) + 0.5 * kappa * gn * gn;
            // The node's offset from the periodic image of the centre nearest it; each link's
            // lever is half a link further, with the same image on any grain smaller than
            // half the box.
            let r0 = Vector3::from(min_image(self.dims, node.at.map(|v| v as f64), sp.centre));
            // The Korteweg stress and the diffuse line are linear in the links' area
            // vectors dA_i: summed over the node's links they need only D = sum dA_i and,
            // for their torques, P = sum (-2 w_i / cs2) e_i e_i^T.
            let (mut dsum, mut psum) = (Vector3::zeros(), Matrix3::zeros());
            for (&(i, _), &g) in l.links[first..node.end as usize].iter().zip(&g[first..node.end as usize]) {
                let i = i as usize;
                let e = lattice_vector(G::E[i]);
                // The link's midpoint, relative to the centre: the momentum exchange's lever.
                let r = r0 + 0.5 * e;
                let uw = Vector3::from(sp.surface_velocity(r.into()));
                // Ladd's term 2 w_i (e_i . u_w) / cs2 of the link (wall_g): pull_g(f, OPP[i]),
                // whose source is a solid of this grain, is the bounced-back population less
                // it, and the outgoing one plus it.
                let ladd = ladd_w[i] * e.dot(&uw);
                let bounced = match pull {
                    Some(k) if k.is_moving() => {
                        let u = Vector3::from(k.surface_velocity((r + centre - Vector3::from(k.centre)).into()));
                        -ladd_w[i] * e.dot(&u)
                    }
                    Some(_) => 0.0,
                    None if moving => -ladd,
                    None => 0.0,
                };
                let gin = (g + T::of(bounced)).f64();
                let gout = gin + ladd;
                let da = e * -ladd_w[i];
                dsum += da;
                psum += da * e.transpose();
                // Words 0-2 / 9-11 (the momentum exchange).
                let exchange = rho * ((gout + gin) * e - (gout - gin) * uw);
                let t = r.cross(&exchange);
                for a in 0..3 {
                    w[a] += exchange[a];
                    w[9 + a] += t[a];
                }
                let area = da.dot(&r) / r.norm().max(1e-9);
                w[18] += phi * area;
                w[19] += area;
                // The link's pressure, from the populations it exchanges (at rest g = w_i p*).
                let pressure = rho * press_w[i] * (gin + gout);
                if phi > 1.0 - PURE_PHASE {
                    w[27] += pressure;
                    w[28] += 1.0;
                } else if phi < PURE_PHASE {
                    w[29] += pressure;
                    w[30] += 1.0;
                }
            }
            // Words 6-8 / 15-17 (Korteweg) and 31-33 / 34-36 (the diffuse line): with
            // r_i = r0 + e_i / 2 and e_i x dA_i = 0, sum r_i x (a dA_i + b (v . dA_i)) =
            // r0 x (a D + b (v . D)) + (P v) x b / 2 for a vector b. The sharp line's 3-5 /
            // 12-14 come from the mesh.
            let korteweg = fk * dsum - kappa * grad * grad.dot(&dsum);
            let tk = r0.cross(&korteweg) - 0.5 * kappa * (psum * grad).cross(&grad);
            let line = gamma * gn * (dsum - nh * nh.dot(&dsum));
            let tl = r0.cross(&line) - 0.5 * gamma * gn * (psum * nh).cross(&nh);
            for a in 0..3 {
                w[6 + a] += korteweg[a];
                w[15 + a] += tk[a];
                w[31 + a] += line[a];
                w[34 + a] += tl[a];
                w[24 + a] += phi * dsum[a];
            }
            first = node.end as usize;
        }
        self.contact_line(sp, cache, &mut w);
        w
    }

    /// Walk the grain's geodesic mesh (particles::contact_line): the sharp line's force,
    /// torque and length (words 3-5, 12-14, 20) and the wet cap's area vector (21-23).
    fn contact_line(&self, sp: &Sphere, cache: &LoadCache, w: &mut [f64; LOAD_WORDS]) {
        let theta = self.p.contact_angle(sp.material as usize);
        let gamma = self.p.sigma;
        let mesh = &cache.meshes[&divisions(sp.radius)];
        let n = mesh.n;
        // The mesh hangs from the centre on a 2^-32 lu grid: the same grain reached through
        // different unit round trips (a DEM frame's origin, metres and back) differs by an
        // ulp, and its loads must not.
        let anchor = sp.centre.map(|v| (v * 4_294_967_296.0).round() / 4_294_967_296.0);
        let side = (n + 1) * (n + 1);
        // Vertex values of one face, indexed i (n + 1) + j.
        let mut values = vec![0.0; side];
        let mut points = vec![[0.0; 3]; side];
        let mut wet = [0.0; 3];
        for face in 0..FACES.len() {
            let unit = &mesh.vertices[face * side..(face + 1) * side];
            let mut wet_vertices = 0;
            for i in 0..=n {
                for j in 0..=n - i {
                    let k = i * (n + 1) + j;
                    let x = unit[k].map(|c| c * sp.radius);
                    points[k] = x;
                    values[k] = self.phi_on_sphere(std::array::from_fn(|a| anchor[a] + x[a]), &cache.live) - 0.5;
                    wet_vertices += usize::from(values[k] > 0.0);
                }
            }
            // A face wholly dry or wholly wet (most of them) has no line and adds all or
            // none of its area.
            if wet_vertices == 0 {
                continue;
            }
            if wet_vertices == (n + 1) * (n + 2) / 2 {
                for a in 0..3 {
                    wet[a] += mesh.face_area[face][a];
                }
                continue;
            }
            let areas = &mesh.wet_area[face * mesh.triangles.len()..(face + 1) * mesh.triangles.len()];
            for (k, area) in mesh.triangles.iter().zip(areas) {
                let v = k.map(|k| values[k]);
                let wet_corners = v.iter().filter(|&&x| x > 0.0).count();
                if wet_corners == 3 {
                    for a in 0..3 {
                        wet[a] += area[a];
                    }
                }
                if wet_corners == 0 || wet_corners == 3 {
                    continue;
                }
                let c = cut(k.map(|k| points[k]), v, sp.radius, theta);
                for a in 0..3 {
                    w[3 + a] += gamma * c.line[a];
                    w[12 + a] += gamma * c.torque[a];
                    w[21 + a] += c.wet_area[a];
                }
                w[20] += c.length;
            }
        }
        for a in 0..3 {
            w[21 + a] += sp.radius * sp.radius * wet[a];
        }
    }

    /// phi at the point `at` (lattice coordinates) of a grain's surface: trilinear over the
    /// corners of its cell that are `live` (fluid or boundary solids, whose ghost phi
    /// continues the profile; deeper solids keep stale values), weights renormalised.
    fn phi_on_sphere(&self, at: [f64; 3], live: &[bool]) -> f64 {
        interpolate_live(self.dims.cell_weights(at), &self.phi, live)
    }
}

/// The weighted mean of phi over the corners that are `live`, weights renormalised; 0 if
/// none is.
fn interpolate_live<T: Real>(corners: [(usize, f64); 8], phi: &[T], live: &[bool]) -> f64 {
    let (mut acc, mut wsum) = (0.0, 0.0);
    for (k, wt) in corners {
        if live[k] {
            acc += wt * phi[k].f64();
            wsum += wt;
        }
    }
    if wsum > 0.0 {
        acc / wsum
    } else {
        0.0
    }
}

impl UnitMesh {
    fn new(n: usize) -> UnitMesh {
        let side = (n + 1) * (n + 1);
        let mut vertices = vec![[0.0; 3]; FACES.len() * side];
        for face in 0..FACES.len() {
            for i in 0..=n {
                for j in 0..=n - i {
                    vertices[face * side + i * (n + 1) + j] = vertex(face, i, j, n);
                }
            }
        }
        let triangles: Vec<[usize; 3]> = face_triangles(n).map(|t| t.map(|(i, j)| i * (n + 1) + j)).collect();
        let wet_area: Vec<[f64; 3]> = (0..FACES.len())
            .flat_map(|face| triangles.iter().map(move |k| (face, k)))
            .map(|(face, k)| cut(k.map(|k| vertices[face * side + k]), [1.0; 3], 1.0, 0.0).wet_area)
            .collect();
        let face_area = wet_area
            .chunks(triangles.len())
            .map(|face: &[[f64; 3]]| face.iter().fold([0.0; 3], |s, a| std::array::from_fn(|k| s[k] + a[k])))
            .collect();
        UnitMesh { n, vertices, triangles, wet_area, face_area }
    }
}

fn lattice_vector(e: [i32; 3]) -> Vector3<f64> {
    Vector3::new(e[0] as f64, e[1] as f64, e[2] as f64)
}
