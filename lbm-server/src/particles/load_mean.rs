//! The load an exchange sends: the mean of the grains' loads over the steps of its interval.
//!
//! The DEM holds that load for the whole interval, so the momentum it gives a grain is the
//! sent load times the interval. The mean over the steps is the momentum the fluid gave the
//! grain's wall in them, divided by the interval: what the grain must receive. A load read
//! at one instant instead samples whatever the fluid does at that step: the lattice's
//! period-2 (odd-even) ripple, and the acoustic ringing of a grain that changed speed at the
//! exchange, which at intervals of 50-200 steps set a free grain of the paper's density
//! oscillating with growing speed (docs/model.md, "Coupling stability").
//!
//! The window is the interval's last even number of steps (all of an even interval, all but
//! the first of an odd one): an even count sums the period-2 ripple to zero. An interval of
//! one step takes the loads before and after it.

use super::GrainLoad;

/// Steps at the end of an interval of `n` steps whose loads the mean takes (the loads after
/// each of them; for `n` = 1 also the loads before it, see `samples_before`).
pub fn window(n: u64) -> u64 {
    if n <= 1 {
        n
    } else {
        n - n % 2
    }
}

/// Whether an interval of `n` steps also samples the loads before its first step.
pub fn samples_before(n: u64) -> bool {
    n == 1
}

/// A running mean of the grains' loads, sample by sample.
#[derive(Clone, Debug, Default)]
pub struct LoadMean {
    /// Lattice step of the last sample.
    pub step: u64,
    pub samples: u32,
    pub mean: Vec<GrainLoad>,
}

impl LoadMean {
    /// Add the loads of `step`.
    pub fn add(&mut self, step: u64, loads: Vec<GrainLoad>) {
        if self.samples == 0 || self.mean.len() != loads.len() {
            self.mean = loads;
            self.samples = 1;
        } else {
            self.samples += 1;
            let w = 1.0 / self.samples as f64;
            for (m, l) in self.mean.iter_mut().zip(&loads) {
                *m = m.blend(l, w);
            }
        }
        self.step = step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(f: f64) -> GrainLoad {
        GrainLoad { force: [f, -f, 2.0 * f], area: f, ..Default::default() }
    }

    /// The running mean equals the arithmetic mean of the samples (to rounding), and an even
    /// window sums a period-2 ripple to zero.
    #[test]
    fn running_mean_is_the_mean_and_an_even_window_cancels_the_ripple() {
        let mut m = LoadMean::default();
        let samples = [1.0, 4.0, -2.0, 7.0];
        for (k, &f) in samples.iter().enumerate() {
            m.add(k as u64, vec![load(f)]);
        }
        let want = samples.iter().sum::<f64>() / 4.0;
        assert!((m.mean[0].force[0] - want).abs() < 1e-12 && (m.mean[0].force[2] - 2.0 * want).abs() < 1e-12);
        assert_eq!((m.step, m.samples), (3, 4));
        for n in 1..40 {
            let w = window(n);
            assert!(w <= n && (n == 1 || w.is_multiple_of(2)) && n - w <= 1, "n {n}: window {w}");
            // A ripple (-1)^k on a load of 3 over the window's steps.
            let mut r = LoadMean::default();
            for k in (n - w)..n {
                r.add(k, vec![load(3.0 + if k.is_multiple_of(2) { 1.0 } else { -1.0 })]);
            }
            if samples_before(n) {
                r.add(n, vec![load(3.0 + if n.is_multiple_of(2) { 1.0 } else { -1.0 })]);
            }
            assert!((r.mean[0].force[0] - 3.0).abs() < 1e-12, "n {n}: {}", r.mean[0].force[0]);
        }
    }
}
