//! This machine's own ceilings for the CPU engine's roofline: memory copy bandwidth and
//! peak f32 flops, measured with the threads rayon uses.

use rayon::prelude::*;
use std::time::Instant;

/// Host copy bandwidth in GB/s (bytes read + written per second), each thread copying its
/// share of a 256 MiB buffer (well beyond the caches).
pub fn copy_bandwidth_gbs() -> f64 {
    let n = 64 << 20; // f32s
    let a = vec![1.0f32; n];
    let mut b = vec![0.0f32; n];
    let chunk = n / rayon::current_num_threads().max(1) / 8;
    let run = |b: &mut [f32]| b.par_chunks_mut(chunk).zip(a.par_chunks(chunk)).for_each(|(d, s)| d.copy_from_slice(s));
    run(&mut b);
    let reps = 5;
    let t = Instant::now();
    for _ in 0..reps {
        run(&mut b);
    }
    std::hint::black_box(&b);
    2.0 * 4.0 * n as f64 * reps as f64 / t.elapsed().as_secs_f64() / 1e9
}

/// Peak f32 GFLOP/s: 64 independent multiply-add chains per thread (an FMA counts 2), which
/// the compiler keeps in eight vector registers.
pub fn peak_gflops() -> f64 {
    let iters = 20_000_000u64;
    let threads = rayon::current_num_threads();
    let t = Instant::now();
    let sink: f32 = (0..threads).into_par_iter().map(|k| chains(k as f32 * 1e-3, iters)).sum();
    std::hint::black_box(sink);
    (threads as u64 * iters * 64 * 2) as f64 / t.elapsed().as_secs_f64() / 1e9
}

#[inline(never)]
fn chains(start: f32, iters: u64) -> f32 {
    let mut acc = [start; 64];
    let (m, c) = (std::hint::black_box(0.999_999f32), std::hint::black_box(1e-7f32));
    for _ in 0..iters {
        for v in acc.iter_mut() {
            *v = v.mul_add(m, c);
        }
    }
    acc.iter().sum()
}
