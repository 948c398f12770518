//! Control messages: the handshake that opens a session and the goodbye that ends it.
//!
//! They travel as bytes (see `codec`), because they are variable in size (scene text, the
//! grain list) and rare; the per-step data use the fixed types of `wire`.

use crate::wire::{GrainLoad, GrainState, ReplyHeader, StepHeader};
use crate::PROTOCOL_VERSION;
use serde::{Deserialize, Serialize};

/// The only unit system the protocol speaks.
pub const UNITS_SI: &str = "SI: m, s, kg, N, N m, rad/s";

/// Size and alignment of one wire type, as the sender was compiled.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TypeLayout {
    pub name: String,
    pub size: u64,
    pub align: u64,
}

/// The layout of every wire type; both sides must agree exactly.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    pub types: Vec<TypeLayout>,
}

impl Layout {
    /// The layout this build uses.
    pub fn current() -> Layout {
        fn of<T>(name: &str) -> TypeLayout {
            TypeLayout { name: name.into(), size: std::mem::size_of::<T>() as u64, align: std::mem::align_of::<T>() as u64 }
        }
        Layout {
            types: vec![
                of::<GrainState>("GrainState"),
                of::<GrainLoad>("GrainLoad"),
                of::<StepHeader>("StepHeader"),
                of::<ReplyHeader>("ReplyHeader"),
            ],
        }
    }

    /// Where `self` (the peer's) differs from ours, in words.
    pub fn mismatch(&self) -> Option<String> {
        let ours = Layout::current();
        if *self == ours {
            return None;
        }
        let show = |l: &Layout| l.types.iter().map(|t| format!("{} {} B align {}", t.name, t.size, t.align)).collect::<Vec<_>>().join(", ");
        Some(format!("peer has [{}], this side has [{}]", show(self), show(&ours)))
    }
}

/// A grain as the DEM declares it when the session opens. The order of the list is the
/// order of every later `GrainState` and `GrainLoad` slice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GrainSpec {
    pub id: u64,
    pub radius_m: f64,
    /// Index into the scene's `[[materials]]`.
    pub material: u32,
    pub position_m: [f64; 3],
    pub velocity_m_s: [f64; 3],
    pub angular_velocity_rad_s: [f64; 3],
}

/// First message of a session, client -> server.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    pub protocol_version: u32,
    pub layout: Layout,
    /// Must be `UNITS_SI`.
    pub units: String,
    /// Who is calling, for logs ("lbmdem 0.1.0, YADE 2023.02a").
    pub client: String,
    /// The session id the client used for the service names (checked by the server).
    pub session: String,
    /// The fluid scene as TOML (the same schema as `lbm-server run`, without grains: the
    /// grains are `grains` below).
    pub scene_toml: String,
    /// Folder that relative paths in the scene are taken from.
    pub scene_dir: Option<String>,
    /// Folder for the server's history.csv, grains.csv, frames and summary.json; none: no
    /// files are written.
    pub out_dir: Option<String>,
    /// DEM time at which the fluid starts (s).
    pub start_time_s: f64,
    /// Where the lower corner of the scene's fluid box sits in the DEM frame (m): a DEM
    /// position p is p - origin_m in the scene.
    pub origin_m: [f64; 3],
    pub grains: Vec<GrainSpec>,
    /// A checkpoint the server wrote (FLAG_CHECKPOINT) to continue from: the fluid state
    /// comes from it instead of the scene's initial water, and `start_time_s` must be the
    /// DEM time of the checkpoint.
    pub resume_from: Option<String>,
}

impl Hello {
    /// A hello of this build, with the version and layout filled in.
    pub fn new(session: &str, client: &str, scene_toml: String, grains: Vec<GrainSpec>) -> Hello {
        Hello {
            protocol_version: PROTOCOL_VERSION,
            layout: Layout::current(),
            units: UNITS_SI.into(),
            client: client.into(),
            session: session.into(),
            scene_toml,
            scene_dir: None,
            out_dir: None,
            start_time_s: 0.0,
            origin_m: [0.0; 3],
            grains,
            resume_from: None,
        }
    }
}

/// What the server tells the client when it accepts a session.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Accepted {
    pub protocol_version: u32,
    /// "lbm-server 0.1.0 on <adapter> (<backend>)".
    pub server: String,
    /// Echoed in every header of the session.
    pub session_key: u64,
    /// Lattice spacing (m) and LBM time step (s).
    pub dx_m: f64,
    pub dt_s: f64,
    /// Grid nodes along x, y, z (wall layers included).
    pub lattice: [u64; 3],
    /// Fluid box: the DEM position of its lower corner (m) and its size (m).
    pub origin_m: [f64; 3],
    pub size_m: [f64; 3],
    pub periodic: [bool; 3],
    pub grains: u64,
    /// Device memory the fields take (bytes).
    pub memory_bytes: u64,
    /// The water the grains move in: density (kg/m^3) and kinematic viscosity (m^2/s), what
    /// a DEM code needs to judge whether its exchange interval is stable for its grains
    /// (lbmdem.coupling.check_stability).
    pub water_density_kg_m3: f64,
    pub water_viscosity_m2_s: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ControlRequest {
    Hello(Box<Hello>),
    /// The client ends the session; the server replies `Bye` and exits.
    Goodbye {
        reason: String,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum ControlReply {
    Accepted(Box<Accepted>),
    /// The handshake was refused; the server exits.
    Refused {
        reason: String,
    },
    Bye,
}
