//! What the fluid does to each grain: force and torque (paper eq. 7) with the parts that
//! make them up, so that users and tests can see where a force comes from.
//!
//! All values are lattice units (force in rho_w dx^4 / dt^2, torque about the grain's
//! centre in rho_w dx^5 / dt^2); `output::grains` converts them to N and N m.
//!
//! Discretisation (docs/model.md, "Force on a grain"): every boundary link from a fluid node
//! f to a solid node s of the grain carries the area vector dA = -(2 w_i / cs2) e_i,
//! pointing out of the grain (e_i runs from f into s). On a flat wall these sum to the
//! exact area; around any closed solid they sum to zero, so a uniform pressure exerts no
//! force to round-off whatever the staircase.
//! - pressure and viscous part: the momentum exchange on the links (Ladd 1994, in the
//!   Galilean-invariant form of Wen et al. 2014), the fluid stress -p I + tau at the wall;
//! - line part (eq. 7, second term) and the pressure jump, both read at the *sharp*
//!   interface, the phi = 1/2 surface (`particles::contact_line`): gamma times the sum of
//!   m = sin(theta) n_S + cos(theta) t along the line where it crosses the true sphere,
//!   and the pressure jump moved from the diffuse profile to the wet cap inside that line,
//!   a force dp (sum phi dA - A_wet), dp the mean pressure of the grain's water links less
//!   that of its air links. The diffuse forms (gamma |grad phi| (I - n n) . dA for the line, the
//!   link pressures as they fall through the profile) average over the interface band,
//!   which meets the sphere over W / sin(theta) along its surface: on the paper's grains of
//!   R = 8-11 lu that read the bridge force up to 14 % low, and a drop at rest pushed its
//!   grain with up to 12 % of its contact-line pull (docs/validation.md section 7.1). Read
//!   sharp, both terms belong to the same surface, the one the exact Young-Laplace bridge
//!   and the momentum balance of a drop at rest refer to; a grain with no pure water or no
//!   pure air at its wall (a lens thinner than the interface) reads both diffuse;
//! - Korteweg cross-check: (f_K I - kappa grad phi grad phi) . dA with the free energy
//!   density f_K = beta phi^2 (1 - phi)^2 + kappa |grad phi|^2 / 2, the capillary stress
//!   whose divergence is the surface-tension force mu grad phi.

/// Number of f32 words one grain's load takes in the GPU read-back.
pub const LOAD_WORDS: usize = 40;

/// A link whose fluid node has phi within this of 0 or 1 samples the pure air or water
/// next to the grain (the pressure jump of the sharp readout).
pub const PURE_PHASE: f64 = 0.1;

#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GrainLoad {
    /// Paper eq. 7: pressure and viscous stress plus the contact-line force, the pressure
    /// jump and the line read at the sharp interface.
    pub force: [f64; 3],
    pub torque: [f64; 3],
    /// First term of eq. 7 alone (momentum exchange: pressure and viscous stress).
    pub force_fluid: [f64; 3],
    pub torque_fluid: [f64; 3],
    /// Cross-check: momentum exchange plus the Korteweg stress at the wall instead of the
    /// contact-line term.
    pub force_korteweg: [f64; 3],
    pub torque_korteweg: [f64; 3],
    /// Area-weighted mean of phi over the grain's surface (1: fully wet).
    pub wetted_fraction: f64,
    /// Length of the contact line(s) on the grain (lu): the phi = 1/2 crossing on the sphere.
    pub contact_line_length: f64,
    /// Surface area the links represent (lu^2); 4 pi R^2 to a few per cent.
    pub area: f64,
}

impl GrainLoad {
    /// `(1 - w) self + w o`, part by part (`load_mean`'s running mean).
    pub fn blend(&self, o: &GrainLoad, w: f64) -> GrainLoad {
        let m = |a: [f64; 3], b: [f64; 3]| std::array::from_fn(|k| (1.0 - w) * a[k] + w * b[k]);
        let s = |a: f64, b: f64| (1.0 - w) * a + w * b;
        GrainLoad {
            force: m(self.force, o.force),
            torque: m(self.torque, o.torque),
            force_fluid: m(self.force_fluid, o.force_fluid),
            torque_fluid: m(self.torque_fluid, o.torque_fluid),
            force_korteweg: m(self.force_korteweg, o.force_korteweg),
            torque_korteweg: m(self.torque_korteweg, o.torque_korteweg),
            wetted_fraction: s(self.wetted_fraction, o.wetted_fraction),
            contact_line_length: s(self.contact_line_length, o.contact_line_length),
            area: s(self.area, o.area),
        }
    }

    /// Unpack one grain's words (layout of `forces.wgsl` and `cpu::CpuSolver::grain_loads`):
    /// 0-2 fluid force, 3-5 line force, 6-8 Korteweg force, 9-11 fluid torque, 12-14 line
    /// torque, 15-17 Korteweg torque, 18 sum phi dA, 19 sum dA, 20 contact line length,
    /// 21-23 wet cap area vector (sharp, on the mesh), 24-26 sum phi dA as a vector
    /// (diffuse, on the links), 27 and 28 pressure sum and count of the water links, 29 and
    /// 30 of the air links, 31-33 and 34-36 the diffuse line force and torque (links).
    pub fn from_words(w: &[f64]) -> GrainLoad {
        let v = |k: usize| [w[k], w[k + 1], w[k + 2]];
        let add = |a: [f64; 3], b: [f64; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        let area = w[19];
        // The pressure jump on the sharp wet cap instead of through the diffuse profile:
        // the links' pressure goes as p_air + dp phi across the interface (grad p = mu
        // grad phi at rest, mu nearly uniform there), whose force is -dp sum phi dA. (A fit
        // of the pressure against phi over all links, for lenses too thin to have pure
        // water, read a drop at rest worse: -0.087 for -0.055, docs/validation.md 7.1.)
        //
        // A grain whose water or air is all interface (a lens thinner than the interface
        // width, left on a grain past a bridge's rupture, or a grain wholly inside the band)
        // has no pure phase to read the jump from: both interface terms are then read
        // diffuse, the line on the links and the pressure as it falls through the profile,
        // so that they still belong to one surface. (The sharp line with the diffuse
        // pressure left a broken bridge's lens pulling with 27 % of the holding force.)
        let sharp = w[28] > 0.0 && w[30] > 0.0;
        let (line, line_torque, sharpen) = if sharp {
            let jump = w[27] / w[28] - w[29] / w[30];
            (v(3), v(12), std::array::from_fn(|a| -jump * (w[21 + a] - w[24 + a])))
        } else {
            (v(31), v(34), [0.0; 3])
        };
        GrainLoad {
            force: add(add(v(0), line), sharpen),
            torque: add(v(9), line_torque),
            force_fluid: v(0),
            torque_fluid: v(9),
            force_korteweg: add(v(0), v(6)),
            torque_korteweg: add(v(9), v(15)),
            wetted_fraction: if area > 0.0 { w[18] / area } else { 0.0 },
            contact_line_length: w[20],
            area,
        }
    }
}
