//! The fixed-layout types that cross shared memory every coupling step.
//!
//! All are `#[repr(C)]`, made of f64/u64/u32 and byte arrays only, in SI units (m, s, kg, N,
//! N m, rad/s). iceoryx2 compares each type's name, size and alignment when a port opens a
//! service, and the names carry the protocol version, so a peer built with another layout
//! cannot even connect (the handshake then says why, see `handshake::Layout`).
//!
//! A step is one request (a `StepHeader` + one `GrainState` per grain, in handshake order)
//! and one reply (a `ReplyHeader` + one `GrainLoad` per grain, same order).

use iceoryx2::prelude::ZeroCopySend;

/// One grain as the DEM sees it at the start of the exchange interval.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("lbmdem.GrainState.v3")]
pub struct GrainState {
    /// The DEM's body id; must match the handshake's id at this index.
    pub id: u64,
    /// Centre (m), in the DEM frame; the scene's `domain.origin_m` maps it to the fluid box.
    pub position: [f64; 3],
    /// Centre velocity (m/s).
    pub velocity: [f64; 3],
    /// Angular velocity (rad/s).
    pub angular_velocity: [f64; 3],
    /// Radius (m); must equal the handshake's radius (grains do not grow).
    pub radius: f64,
}

/// The fluid's load on one grain at the end of the exchange interval.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("lbmdem.GrainLoad.v3")]
pub struct GrainLoad {
    pub id: u64,
    /// Force (N): pressure, viscous stress and the contact-line pull (paper eq. 7).
    pub force: [f64; 3],
    /// Torque about the grain centre (N m).
    pub torque: [f64; 3],
    /// Share of the grain's surface wetted by water, in [0, 1].
    pub wetted_fraction: f64,
}

/// What the server should do to the water during the interval, besides flowing.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Only advance the fluid.
    None = 0,
    /// Shift every interface into the water by `command_amount` lattice units (paper eqs.
    /// 8-9), spread over the coming LBM steps in sub-shifts (`ReplyHeader::shift_pending_lu`).
    Evaporate = 1,
    /// Shift every interface into the air by `command_amount` lattice units.
    Condense = 2,
}

impl Command {
    pub fn from_code(code: u32) -> Option<Command> {
        match code {
            0 => Some(Command::None),
            1 => Some(Command::Evaporate),
            2 => Some(Command::Condense),
            _ => None,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Command::None => "none",
            Command::Evaporate => "evaporate",
            Command::Condense => "condense",
        }
    }
}

/// Request flag: compute the fluid diagnostics (a reduction over the whole grid) and run the
/// guards on them. Without it the reply's diagnostics are the last ones computed.
pub const FLAG_DIAGNOSTICS: u32 = 1;
/// Request flag: write a VTK frame of the fields after the interval (needs an output folder).
pub const FLAG_FRAME: u32 = 2;
/// Request flag: analyse the water after the interval (saturation, suction, clusters, air
/// bubbles, interface area and motion; the `analysis_*` and water-state fields of the
/// reply). It reads the fields back: ask at a low cadence.
pub const FLAG_ANALYSIS: u32 = 4;
/// Request flag: after the interval, write the whole fluid state to `checkpoint.lbm` in the
/// output folder (written to a temporary file, then renamed: a run killed while writing
/// keeps its previous checkpoint). `Hello::resume_from` continues from it.
pub const FLAG_CHECKPOINT: u32 = 8;
/// All request flags this version knows; any other bit is refused.
pub const KNOWN_FLAGS: u32 = FLAG_DIAGNOSTICS | FLAG_FRAME | FLAG_ANALYSIS | FLAG_CHECKPOINT;

/// Header of a step request.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, Default, PartialEq)]
#[type_name("lbmdem.StepHeader.v3")]
pub struct StepHeader {
    /// The session key from the handshake reply (catches a crossed session).
    pub session_key: u64,
    /// 1 for the first step, then +1 per request.
    pub sequence: u64,
    /// The DEM's iteration counter (informational, echoed in logs and errors).
    pub dem_iteration: u64,
    /// DEM time at the start of the interval (s).
    pub time_s: f64,
    /// Length of the interval (s): the server advances its clock to `time_s + advance_s`,
    /// to the nearest LBM step, so that its clock never drifts from the DEM's.
    pub advance_s: f64,
    /// A `Command` code.
    pub command: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// The command's argument (lattice units for the interface shift).
    pub command_amount: f64,
    /// Number of `GrainState`s that follow; must equal the handshake's count.
    pub grain_count: u64,
}

/// Reply status.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Loads follow.
    Ok = 0,
    /// The request was refused or the fluid failed; `message` says why. The server stops.
    Error = 1,
}

/// Bytes of the reply's message (UTF-8, zero-padded; longer messages are cut at a char
/// boundary and end in "...").
pub const MESSAGE_BYTES: usize = 512;

/// Header of a step reply.
#[repr(C)]
#[derive(ZeroCopySend, Clone, Copy, Debug, PartialEq)]
#[type_name("lbmdem.ReplyHeader.v3")]
pub struct ReplyHeader {
    pub session_key: u64,
    /// The request's sequence number.
    pub sequence: u64,
    /// A `Status` code.
    pub status: u32,
    /// 1 when the diagnostics below were computed for this reply, 0 when they are older.
    pub diagnostics_fresh: u32,
    /// LBM steps done since the handshake, in all.
    pub lbm_steps_total: u64,
    /// LBM steps done for this request.
    pub lbm_steps: u64,
    /// The fluid's clock after the interval (s); within half an LBM step of the DEM's
    /// `time_s + advance_s`.
    pub fluid_time_s: f64,
    /// Water volume (m^3, sum of phi over fluid nodes times dx^3).
    pub water_volume_m3: f64,
    /// Relative change of the conserved water since the handshake (water covered and
    /// uncovered by moving grains accounted).
    pub water_change_rel: f64,
    /// Largest Mach number in the fluid.
    pub max_mach: f64,
    /// Wall time the server spent advancing the fluid and integrating loads (s).
    pub server_wall_s: f64,
    /// Interface shift still to be applied after this interval (lattice units, positive
    /// for condensation), and the water the shifts of this interval added (m^3).
    pub shift_pending_lu: f64,
    pub water_shifted_m3: f64,
    /// 1 when the water analysis below was computed for this reply (FLAG_ANALYSIS), 0 when
    /// it is the last one (all zero before the first).
    pub analysis_fresh: u64,
    /// LBM step of the analysis.
    pub analysis_step: u64,
    /// Degree of saturation: sum of phi over pore (fluid) nodes / pore nodes.
    pub saturation: f64,
    /// Matric suction by paper eq. 10 (Pa): volume-weighted over the water clusters with
    /// bulk nodes; NaN without bulk air or without such a cluster.
    pub suction_pa: f64,
    /// Mean pressure over bulk air (Pa, the lattice's pressure scale; NaN without bulk air).
    pub air_pressure_pa: f64,
    /// Water clusters: face-connected components of phi > 1/2 of at least 8 nodes, periodic
    /// where the box is (lbm_server::analysis::water::MIN_COMPONENT_NODES).
    pub water_clusters: u64,
    /// Air bubbles: air components (phi <= 1/2) of at least 8 nodes other than the largest.
    pub air_bubbles: u64,
    /// Share of the water in the largest cluster, and in clusters without bulk nodes
    /// (left out of the suction).
    pub largest_cluster_share: f64,
    pub unresolved_share: f64,
    /// Interface area, sum of (4/W) phi (1 - phi) dx^2 (m^2).
    pub interface_area_m2: f64,
    /// Mean distance the interfaces moved since the previous analysis (m; NaN at the
    /// first), and the fluid time between the two (s): their ratio is the relaxation's
    /// interface speed (process::relax).
    pub interface_motion_m: f64,
    pub motion_interval_s: f64,
    /// Kinetic energy of the fluid (J) at the analysis.
    pub kinetic_energy_j: f64,
    /// Root mean square deviation of the bulk water pressures from their cluster's mean
    /// (Pa; NaN without a resolved cluster): zero at capillary equilibrium.
    pub pressure_spread_pa: f64,
    /// Water inside the phi = 1/2 surface (m^3): the volume the interfaces' shapes and the
    /// grains' forces follow. `water_volume_m3` (the sum of phi) also counts the diffuse
    /// profile's water in the wedges at contact lines, up to twice as much in small bridges
    /// on grains of R = 8-11 lattice units (docs/validation.md, section 7.1).
    pub water_volume_sharp_m3: f64,
    /// UTF-8 message, zero-padded: the error for `Status::Error`, else empty.
    pub message: [u8; MESSAGE_BYTES],
}

impl Default for ReplyHeader {
    fn default() -> Self {
        ReplyHeader {
            session_key: 0,
            sequence: 0,
            status: Status::Ok as u32,
            diagnostics_fresh: 0,
            lbm_steps_total: 0,
            lbm_steps: 0,
            fluid_time_s: 0.0,
            water_volume_m3: 0.0,
            water_change_rel: 0.0,
            max_mach: 0.0,
            server_wall_s: 0.0,
            shift_pending_lu: 0.0,
            water_shifted_m3: 0.0,
            analysis_fresh: 0,
            analysis_step: 0,
            saturation: 0.0,
            suction_pa: f64::NAN,
            air_pressure_pa: f64::NAN,
            water_clusters: 0,
            air_bubbles: 0,
            largest_cluster_share: 0.0,
            unresolved_share: 0.0,
            interface_area_m2: 0.0,
            interface_motion_m: f64::NAN,
            motion_interval_s: 0.0,
            kinetic_energy_j: 0.0,
            pressure_spread_pa: f64::NAN,
            water_volume_sharp_m3: 0.0,
            message: [0; MESSAGE_BYTES],
        }
    }
}

impl ReplyHeader {
    /// Store `text` in `message`, cut to fit at a char boundary.
    pub fn set_message(&mut self, text: &str) {
        self.message = [0; MESSAGE_BYTES];
        let bytes = if text.len() <= MESSAGE_BYTES {
            text.as_bytes()
        } else {
            let mut end = MESSAGE_BYTES - 3;
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            self.message[end..end + 3].copy_from_slice(b"...");
            &text.as_bytes()[..end]
        };
        self.message[..bytes.len()].copy_from_slice(bytes);
    }

    /// The message as text (invalid UTF-8 replaced).
    pub fn message_text(&self) -> String {
        let end = self.message.iter().position(|&b| b == 0).unwrap_or(MESSAGE_BYTES);
        String::from_utf8_lossy(&self.message[..end]).into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_what_docs_protocol_md_says() {
        // docs/protocol.md lists these offsets for implementers in other languages.
        assert_eq!(std::mem::size_of::<GrainState>(), 88);
        assert_eq!(std::mem::size_of::<GrainLoad>(), 64);
        assert_eq!(std::mem::size_of::<StepHeader>(), 64);
        assert_eq!(std::mem::size_of::<ReplyHeader>(), 216 + MESSAGE_BYTES);
        for a in [
            std::mem::align_of::<GrainState>(),
            std::mem::align_of::<GrainLoad>(),
            std::mem::align_of::<StepHeader>(),
            std::mem::align_of::<ReplyHeader>(),
        ] {
            assert_eq!(a, 8);
        }
    }

    #[test]
    fn message_is_cut_at_a_char_boundary() {
        let mut h = ReplyHeader::default();
        h.set_message("grain 3: NaN");
        assert_eq!(h.message_text(), "grain 3: NaN");
        let long = "é".repeat(MESSAGE_BYTES);
        h.set_message(&long);
        let t = h.message_text();
        assert!(t.ends_with("...") && t.len() <= MESSAGE_BYTES, "{}", t.len());
        assert!(t.trim_end_matches("...").chars().all(|c| c == 'é'));
    }

    #[test]
    fn command_codes_round_trip() {
        for c in [Command::None, Command::Evaporate, Command::Condense] {
            assert_eq!(Command::from_code(c as u32), Some(c));
        }
        assert_eq!(Command::from_code(7), None);
    }
}
