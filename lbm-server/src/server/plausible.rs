//! The last guard before a load goes to the DEM: a load no stable fluid can exert means the
//! fluid near that grain has blown up since the last guard check.

use crate::output::grains::GrainTable;

/// The first load in `table` that no stable fluid can exert (None if all are plausible): a
/// non-finite force or torque, or a force above the lattice's reference pressure
/// `p_ref_pa` = rho_w c_s^2 (a density change of 100 %) over the grain's whole surface, or
/// a torque above that force times the radius. Real loads stay many orders below (1e-5 N
/// against a bound of 2e-2 N for the default sample's grains): the fluid around the grain
/// has blown up between two guard checks, and the load sent to the DEM would fling the
/// grain (a deep-drying run once sent 3.6e5 N, docs/validation.md 6.6).
pub fn implausible_load(table: &GrainTable, ids: &[u64], p_ref_pa: f64) -> Option<String> {
    let norm = |v: &[f64; 3]| nalgebra::Vector3::from(*v).norm();
    (0..table.len()).find_map(|i| {
        let r = table.radius_m[i];
        let f_max = p_ref_pa * 4.0 * std::f64::consts::PI * r * r;
        let (f, t) = (norm(&table.force_n[i]), norm(&table.torque_nm[i]));
        (!(f <= f_max && t <= f_max * r)).then(|| {
            format!(
                "the fluid load on grain {} (index {i}) is {f:.4e} N and {t:.4e} N m, above what a stable fluid can exert \
                 ({f_max:.4e} N: the reference pressure {p_ref_pa:.4e} Pa over its surface, and that times its radius): the \
                 fluid near it has blown up",
                ids[i]
            )
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn implausible_loads_are_named() {
        // The default sample's scale: R = 50 um, p_ref = 1000 kg/m^3 (23.1 m/s)^2 = 5.3e5 Pa,
        // so the bound is 1.7e-2 N. A capillary load of 4e-5 N passes; the 3.6e5 N that
        // the deep-drying run once sent, a NaN, and a torque of the bound force at twice
        // the radius do not, and the first of them is named by its id.
        let p_ref = 1000.0 * 23.094f64.powi(2);
        let table = |f: [f64; 3], t: [f64; 3]| GrainTable {
            radius_m: vec![5e-5, 5e-5],
            force_n: vec![[2e-5, -3.7e-5, 1e-6], f],
            torque_nm: vec![[1e-10, 0.0, 0.0], t],
            ..Default::default()
        };
        let ids = [7, 29];
        let ok = table([1e-5, 0.0, 0.0], [0.0, 0.0, 1e-10]);
        assert_eq!(implausible_load(&ok, &ids, p_ref), None);
        let bound = p_ref * 4.0 * std::f64::consts::PI * 2.5e-9;
        for (f, t) in [([7.1e4, 2.2e5, -2.7e5], [0.0; 3]), ([f64::NAN, 0.0, 0.0], [0.0; 3]), ([0.0; 3], [0.0, 2.0 * bound * 5e-5, 0.0])] {
            let m = implausible_load(&table(f, t), &ids, p_ref).expect("an implausible load passed");
            assert!(m.contains("grain 29 (index 1)"), "{m}");
        }
        // Just below the bound passes: the check does not cut into real loads.
        assert_eq!(implausible_load(&table([0.99 * bound, 0.0, 0.0], [0.0; 3]), &ids, p_ref), None);
    }
}
