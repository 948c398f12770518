//! The water state of a sample from its fields: degree of saturation, water clusters and
//! air components, and the matric suction of paper eq. 10,
//!
//!   s = (1 / V_w) sum_i (u_a - u_w^i) V_w^i,
//!
//! the volume-weighted mean over water clusters i of the local suction, with u_w^i the mean
//! pressure over the bulk nodes of cluster i (phi > 1 - BULK) and u_a the mean pressure over
//! all bulk air nodes (phi < BULK): inside the diffuse interface the pressure carries the
//! Laplace jump and means nothing. A cluster without bulk nodes (a film or a tiny bridge
//! thinner than the interface) has no pressure of its own and is left out of the sum, its
//! volume too, and so is a pocket of fewer than `MIN_COMPONENT_NODES` nodes;
//! `unresolved_volume` says how much water that was.
//!
//! Clusters are the face-connected (6-neighbour) components of the fluid nodes with
//! phi > 1/2, periodic where the domain is; air components the same for phi <= 1/2. All in
//! lattice units (volumes in nodes weighted by phi, pressures in lattice units).
//!
//! A static liquid has one pressure per cluster (no gravity here), so the spread of the bulk
//! pressures about their cluster's mean, `pressure_spread`, says how far a state is from
//! capillary equilibrium: the interfaces may have stopped moving while the water still
//! creeps through narrow throats from high to low pressure (process::relax).

use super::clusters::{components, Components, Connectivity};
use crate::grid::{sharp_fraction, FLUID};
use crate::solver::{Fields, BULK};

/// Components smaller than this many nodes are not counted as water clusters or air
/// bubbles (their water and air still count everywhere else). A liquid bridge or a bubble
/// needs at least two nodes across in every direction to exist on the lattice; the
/// one- and two-node pockets that the voxelised grains enclose near their contacts (one
/// sealed fluid node keeps its phi forever) are lattice artefacts, not clusters: in the
/// default hysteresis sample they were 20 of 28 "clusters" of a saturated sample.
pub const MIN_COMPONENT_NODES: usize = 8;

/// One water cluster.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Cluster {
    /// Fluid nodes with phi > 1/2.
    pub nodes: usize,
    /// Water volume, sum of phi over its nodes.
    pub volume: f64,
    /// Mean pressure over its bulk nodes (None without any).
    pub pressure: Option<f64>,
    /// Root mean square deviation of its bulk pressures from that mean (None without any).
    pub pressure_rms: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WaterState {
    /// Sum of phi over fluid nodes.
    pub water_volume: f64,
    /// Water inside the phi = 1/2 surface (`grid::sharp_fraction` summed over fluid nodes):
    /// the volume the interfaces' shapes and the grains' forces follow; the sum of phi also
    /// counts the diffuse profile's water in the wedges at contact lines (docs/validation.md,
    /// section 7.1).
    pub water_volume_sharp: f64,
    /// Fluid (pore) nodes.
    pub pore_volume: f64,
    /// water_volume / pore_volume.
    pub saturation: f64,
    pub clusters: Vec<Cluster>,
    /// Air components (face-connected), by size in nodes.
    pub air_sizes: Vec<usize>,
    /// Mean pressure over bulk air (None without any).
    pub air_pressure: Option<f64>,
    /// Paper eq. 10 over the clusters with bulk nodes (None without bulk air or such
    /// clusters).
    pub suction: Option<f64>,
    /// Water in clusters without bulk nodes, left out of the suction.
    pub unresolved_volume: f64,
    /// Root mean square deviation of the bulk water pressures from their cluster's mean,
    /// over the clusters that enter the suction (None without any): zero at equilibrium.
    pub pressure_spread: Option<f64>,
}

impl WaterState {
    /// Water clusters of at least `MIN_COMPONENT_NODES` nodes.
    pub fn cluster_count(&self) -> usize {
        self.clusters.iter().filter(|c| c.nodes >= MIN_COMPONENT_NODES).count()
    }

    /// Air bubbles: the air components of at least `MIN_COMPONENT_NODES` nodes other than
    /// the largest, the main air body (PHYSICS.md; in a periodic sample no air touches a
    /// reservoir, so the largest stands for it).
    pub fn bubbles(&self) -> usize {
        self.air_sizes.iter().filter(|&&n| n >= MIN_COMPONENT_NODES).count().saturating_sub(1)
    }

    /// Share of the water in the largest cluster.
    pub fn largest_cluster_share(&self) -> f64 {
        let max = self.clusters.iter().map(|c| c.volume).fold(0.0, f64::max);
        if self.water_volume > 0.0 {
            max / self.water_volume
        } else {
            0.0
        }
    }
}

/// Analyse the fields (`periodic`: the domain's periodic axes; `width`: the interface width W).
pub fn water_state(f: &Fields, periodic: [bool; 3], width: f64) -> WaterState {
    let n = f.dims.count();
    let fluid = |k: usize| f.flags[k] == FLUID;
    let water_mask: Vec<bool> = (0..n).map(|k| fluid(k) && f.phi[k] > 0.5).collect();
    let air_mask: Vec<bool> = (0..n).map(|k| fluid(k) && f.phi[k] <= 0.5).collect();
    let water: Components = components(f.dims, &water_mask, periodic, Connectivity::Face);
    let air = components(f.dims, &air_mask, periodic, Connectivity::Face);

    let mut volume = vec![0.0; water.count()];
    let mut p_sum = vec![0.0; water.count()];
    let mut p2_sum = vec![0.0; water.count()];
    let mut p_n = vec![0usize; water.count()];
    let (mut water_volume, mut water_volume_sharp, mut pores, mut pa_sum, mut pa_n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    for k in (0..n).filter(|&k| fluid(k)) {
        let phi = f.phi[k];
        water_volume += phi;
        water_volume_sharp += sharp_fraction(phi, width);
        pores += 1.0;
        if phi < BULK {
            pa_sum += f.pressure[k];
            pa_n += 1;
        }
        let l = water.label[k] as usize;
        if l > 0 {
            volume[l - 1] += phi;
            if phi > 1.0 - BULK {
                p_sum[l - 1] += f.pressure[k];
                p2_sum[l - 1] += f.pressure[k] * f.pressure[k];
                p_n[l - 1] += 1;
            }
        }
    }
    // Water in the interface shell of a cluster lies on air-side nodes (phi <= 1/2) that
    // belong to no cluster: the cluster volumes use the phi > 1/2 nodes only, and the
    // shell's share is spread over the clusters in proportion, so they sum to the water.
    let in_clusters: f64 = volume.iter().sum();
    let scale = if in_clusters > 0.0 { water_volume / in_clusters } else { 0.0 };
    let clusters: Vec<Cluster> = (0..water.count())
        .map(|i| {
            let n = p_n[i] as f64;
            let mean = p_sum[i] / n;
            Cluster {
                nodes: water.sizes[i],
                volume: volume[i] * scale,
                pressure: (p_n[i] > 0).then_some(mean),
                // E[p^2] - E[p]^2, clamped against round-off.
                pressure_rms: (p_n[i] > 0).then(|| (p2_sum[i] / n - mean * mean).max(0.0).sqrt()),
            }
        })
        .collect();
    let air_pressure = (pa_n > 0).then(|| pa_sum / pa_n as f64);
    let (mut weighted, mut resolved, mut unresolved) = (0.0, 0.0, 0.0);
    let (mut sq, mut bulk) = (0.0, 0.0);
    for (c, &n) in clusters.iter().zip(&p_n) {
        // Pockets below MIN_COMPONENT_NODES carry no meniscus of their own (a sealed node's
        // pressure is whatever it was sealed with): they go with the unresolved water.
        match (c.pressure.filter(|_| c.nodes >= MIN_COMPONENT_NODES), air_pressure) {
            (Some(pw), Some(pa)) => {
                weighted += (pa - pw) * c.volume;
                resolved += c.volume;
                sq += c.pressure_rms.unwrap_or(0.0).powi(2) * n as f64;
                bulk += n as f64;
            }
            _ => unresolved += c.volume,
        }
    }
    WaterState {
        water_volume,
        water_volume_sharp,
        pore_volume: pores,
        saturation: if pores > 0.0 { water_volume / pores } else { 0.0 },
        clusters,
        air_sizes: air.sizes,
        air_pressure,
        suction: (resolved > 0.0).then(|| weighted / resolved),
        unresolved_volume: unresolved,
        pressure_spread: (bulk > 0.0).then(|| (sq / bulk).sqrt()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Dims;

    /// Air at pressure 0.01 with two cubic water clusters at pressures -0.02 and 0.005
    /// (sharp: phi 0 or 1) and one solid node; periodic.
    fn two_clusters() -> Fields {
        let dims = Dims::new(12, 8, 8);
        let mut f = Fields::zeroed(dims, vec![FLUID; dims.count()]);
        for k in 0..dims.count() {
            let [x, y, z] = dims.coords(k);
            let inside = |x0: usize, w: usize| (x0..x0 + w).contains(&x) && (2..2 + w).contains(&y) && (2..2 + w).contains(&z);
            let (phi, p) = if inside(1, 4) {
                (1.0, -0.02)
            } else if inside(7, 3) {
                (1.0, 0.005)
            } else {
                (0.0, 0.01)
            };
            f.phi[k] = phi;
            f.pressure[k] = p;
        }
        f.flags[dims.index(11, 7, 7)] = 1;
        f.phi[dims.index(11, 7, 7)] = 0.0;
        f
    }

    #[test]
    fn suction_is_the_volume_weighted_mean_of_eq_10() {
        let w = water_state(&two_clusters(), [true; 3], 4.0);
        assert_eq!(w.clusters.len(), 2);
        let (v1, v2) = (64.0, 27.0);
        assert_eq!(w.water_volume, v1 + v2);
        // Sharp fields (phi 0 or 1): the water inside phi = 1/2 is the sum of phi.
        assert_eq!(w.water_volume_sharp, w.water_volume);
        assert_eq!(w.pore_volume, 12.0 * 64.0 - 1.0);
        assert!((w.saturation - (v1 + v2) / 767.0).abs() < 1e-15);
        // s = [(0.01 + 0.02) 64 + (0.01 - 0.005) 27] / 91
        let want = (0.03 * v1 + 0.005 * v2) / (v1 + v2);
        assert!((w.suction.expect("suction") - want).abs() < 1e-15, "{:?}", w.suction);
        assert!((w.largest_cluster_share() - v1 / (v1 + v2)).abs() < 1e-15);
        assert_eq!(w.air_sizes, vec![767 - 91]);
        assert_eq!(w.unresolved_volume, 0.0);
        assert_eq!((w.cluster_count(), w.bubbles()), (2, 0));
        // uniform pressure in each cluster: at equilibrium
        assert!(w.pressure_spread.expect("spread") < 1e-12, "{:?}", w.pressure_spread);
    }

    /// The spread is the RMS deviation from each cluster's own mean: a pressure gradient
    /// across cluster 1 (x = 1..4: p = -0.02 + g (x - 2.5)) gives g sqrt(5/4) there, and the
    /// uniform cluster 2 dilutes it by its share of the bulk nodes (64 of 91).
    #[test]
    fn pressure_spread_measures_the_distance_from_equilibrium() {
        let mut f = two_clusters();
        let dims = f.dims;
        let g = 0.004;
        for k in 0..dims.count() {
            let [x, y, z] = dims.coords(k);
            if (1..5).contains(&x) && (2..6).contains(&y) && (2..6).contains(&z) {
                f.pressure[k] = -0.02 + g * (x as f64 - 2.5);
            }
        }
        let w = water_state(&f, [true; 3], 4.0);
        // x - 2.5 in {-1.5, -0.5, 0.5, 1.5}: mean square 5/4
        let rms1 = g * 1.25f64.sqrt();
        assert!((w.clusters[0].pressure_rms.expect("rms") - rms1).abs() < 1e-12);
        assert!((w.clusters[0].pressure.expect("mean") + 0.02).abs() < 1e-12);
        let want = (rms1 * rms1 * 64.0 / 91.0).sqrt();
        assert!((w.pressure_spread.expect("spread") - want).abs() < 1e-12, "{:?} vs {want}", w.pressure_spread);
        // the mean, hence the suction, is that of the uniform field
        let s = (0.03 * 64.0 + 0.005 * 27.0) / 91.0;
        assert!((w.suction.expect("suction") - s).abs() < 1e-12);
    }

    /// Pockets below MIN_COMPONENT_NODES are left out of the counts, not out of the water.
    #[test]
    fn pockets_are_not_counted() {
        let mut f = two_clusters();
        let dims = f.dims;
        // a lone water node and a lone air node sealed in water
        f.phi[dims.index(10, 6, 6)] = 1.0;
        f.phi[dims.index(3, 3, 3)] = 0.0;
        let w = water_state(&f, [true; 3], 4.0);
        assert_eq!((w.clusters.len(), w.cluster_count()), (3, 2));
        assert_eq!((w.air_sizes.len(), w.bubbles()), (2, 0));
        assert!((w.water_volume - 91.0).abs() < 1e-12);
    }

    #[test]
    fn interface_nodes_neither_set_pressures_nor_lose_water() {
        let mut f = two_clusters();
        // A diffuse shell: air nodes next to cluster 1 get phi 0.3 and a wild pressure.
        let dims = f.dims;
        for k in 0..dims.count() {
            let [x, y, z] = dims.coords(k);
            if x == 5 && (2..6).contains(&y) && (2..6).contains(&z) {
                f.phi[k] = 0.3;
                f.pressure[k] = 7.0;
            }
        }
        let w = water_state(&f, [true; 3], 4.0);
        let want = (0.03 * 64.0 + 0.005 * 27.0) / 91.0;
        // Cluster volumes include the shell's water (spread in proportion)...
        let total: f64 = w.clusters.iter().map(|c| c.volume).sum();
        assert!((total - w.water_volume).abs() < 1e-12 && (w.water_volume - (91.0 + 0.3 * 16.0)).abs() < 1e-12);
        // ...and the suction, a volume-weighted mean of bulk pressures, is unchanged.
        assert!((w.suction.expect("suction") - want).abs() < 1e-12, "{:?}", w.suction);
    }

    #[test]
    fn a_film_without_bulk_nodes_is_reported_not_averaged() {
        let dims = Dims::new(6, 6, 6);
        let mut f = Fields::zeroed(dims, vec![FLUID; dims.count()]);
        // One node at phi 0.8: water, but no bulk.
        f.phi[dims.index(3, 3, 3)] = 0.8;
        f.pressure.iter_mut().for_each(|p| *p = 0.01);
        let w = water_state(&f, [true; 3], 4.0);
        assert_eq!(w.clusters.len(), 1);
        assert_eq!(w.clusters[0].pressure, None);
        assert_eq!(w.suction, None);
        assert_eq!(w.pressure_spread, None);
        assert!((w.unresolved_volume - 0.8).abs() < 1e-15);
    }
}
