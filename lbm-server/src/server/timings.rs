//! Where a coupled session's wall time went, part by part: printed when the session ends,
//! so that a user (and a benchmark) sees in one run whether the fluid, the coupling or the
//! DEM holds it up, without comparing runs on a machine whose speed drifts.

use std::fmt;
use std::time::{Duration, Instant};

#[derive(Clone, Debug, Default)]
pub struct Timings {
    /// Collision, streaming, phi and wetting ghosts (the solver's steps).
    pub fluid: Duration,
    /// New kinematics and repaints of the grains (`Solver::set_grains`).
    pub moves: Duration,
    /// The grains' loads (eq. 7), sampled over each interval's window.
    pub loads: Duration,
    /// Interface shifts (eqs. 8-9).
    pub shifts: Duration,
    /// Diagnostics, guards and the CSV rows.
    pub diagnostics: Duration,
    /// Water analyses (saturation, clusters, bubbles, suction).
    pub analyses: Duration,
    /// Frames and checkpoints.
    pub output: Duration,
    /// From a reply to the next request: the DEM's work and the transport.
    pub dem: Duration,
}

impl Timings {
    /// Add the time since `t` to `part`, and return now (the next part's start).
    pub fn add(part: &mut Duration, t: Instant) -> Instant {
        let now = Instant::now();
        *part += now - t;
        now
    }
}

impl fmt::Display for Timings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = |d: Duration| d.as_secs_f64();
        write!(
            f,
            "fluid {:.1} s, grain moves {:.1} s, loads {:.1} s, shifts {:.1} s, diagnostics {:.1} s, analyses {:.1} s, \
             frames and checkpoints {:.1} s, waiting for the DEM {:.1} s",
            s(self.fluid),
            s(self.moves),
            s(self.loads),
            s(self.shifts),
            s(self.diagnostics),
            s(self.analyses),
            s(self.output),
            s(self.dem)
        )
    }
}
