//! The number types of the CPU engine: f64 (the oracle) and f32 (the fast engine).
//!
//! One engine, generic over `Real`, so the model is written once for both precisions. The
//! f32 instance stores the phase-field populations in the GPU's fixed point
//! (`physics::params::H_SCALE`): streaming moves integers and the rest population takes the
//! integer remainder, so sum(phi) is conserved bit for bit as on the GPU. The f64 instance
//! stores them as f64 (its round-off is below any tolerance we test).

use crate::physics::params::{H_CLAMP, H_SCALE};
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

pub trait Real:
    Copy
    + Default
    + Send
    + Sync
    + PartialOrd
    + std::fmt::Debug
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Storage of a phase-field population.
    type Pop: Copy + Default + Send + Sync + PartialEq + std::fmt::Debug + 'static;
    /// "f64" or "f32", for logs and checkpoints.
    const NAME: &'static str;
    /// Bytes of one `Pop` and of one `Self` (checkpoint layout).
    const POP_BYTES: usize;
    const BYTES: usize;

    fn of(x: f64) -> Self;
    fn f64(self) -> f64;
    fn sqrt(self) -> Self;
    fn maxv(self, o: Self) -> Self;
    fn minv(self, o: Self) -> Self;

    /// A population value into storage (f32: rounded to fixed point, clamped to +-1.9).
    fn pop(x: Self) -> Self::Pop;
    /// A stored population as a number.
    fn unpop(p: Self::Pop) -> Self;
    fn pop_add(a: Self::Pop, b: Self::Pop) -> Self::Pop;
    fn pop_sub(a: Self::Pop, b: Self::Pop) -> Self::Pop;
    /// The bounced phase population times `ratio` (moving grains), in storage.
    fn pop_scale(p: Self::Pop, ratio: Self) -> Self::Pop;

    fn pop_bytes(v: &[Self::Pop], out: &mut Vec<u8>);
    fn pop_from(b: &[u8]) -> Self::Pop;
    fn bytes(v: &[Self], out: &mut Vec<u8>);
    fn from_bytes(b: &[u8]) -> Self;
}

impl Real for f64 {
    type Pop = f64;
    const NAME: &'static str = "f64";
    const POP_BYTES: usize = 8;
    const BYTES: usize = 8;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn maxv(self, o: Self) -> Self {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn minv(self, o: Self) -> Self {
        if self < o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn pop(x: Self) -> f64 {
        x
    }
    #[inline(always)]
    fn unpop(p: f64) -> Self {
        p
    }
    #[inline(always)]
    fn pop_add(a: f64, b: f64) -> f64 {
        a + b
    }
    #[inline(always)]
    fn pop_sub(a: f64, b: f64) -> f64 {
        a - b
    }
    #[inline(always)]
    fn pop_scale(p: f64, ratio: f64) -> f64 {
        p * ratio
    }
    fn pop_bytes(v: &[f64], out: &mut Vec<u8>) {
        Self::bytes(v, out)
    }
    fn pop_from(b: &[u8]) -> f64 {
        Self::from_bytes(b)
    }
    fn bytes(v: &[f64], out: &mut Vec<u8>) {
        out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    fn from_bytes(b: &[u8]) -> f64 {
        f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]])
    }
}

impl Real for f32 {
    type Pop = i32;
    const NAME: &'static str = "f32";
    const POP_BYTES: usize = 4;
    const BYTES: usize = 4;
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f32::sqrt(self)
    }
    #[inline(always)]
    fn maxv(self, o: Self) -> Self {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline(always)]
    fn minv(self, o: Self) -> Self {
        if self < o {
            self
        } else {
            o
        }
    }
    /// round(x 2^30), ties to even as WGSL's round() on the GPU, bit for bit. Written with
    /// the magic-number rounding (v + 1.5 2^23 puts round(v) in the low mantissa bits, for
    /// |v| < 2^22) in two parts, x 2^30 = hi 2^9 + rem with hi = round(x 2^21), both exact
    /// in f32: a saturating `as i32` on a range the compiler cannot see is scalar, this is
    /// eight lanes at a time.
    #[inline(always)]
    fn pop(x: Self) -> i32 {
        const MAGIC: f32 = 12_582_912.0; // 1.5 * 2^23
        const BITS: i32 = 0x4B40_0000; // MAGIC.to_bits()
        let c = H_CLAMP as f32;
        let x = x.maxv(-c).minv(c);
        let f = x * (1u32 << 21) as f32 + MAGIC;
        let hi = f.to_bits() as i32 - BITS;
        let rem = x * H_SCALE as f32 - (f - MAGIC) * 512.0;
        let lo = (rem + MAGIC).to_bits() as i32 - BITS;
        hi.wrapping_mul(512).wrapping_add(lo)
    }
    #[inline(always)]
    fn unpop(p: i32) -> Self {
        p as f32 * (1.0 / H_SCALE) as f32
    }
    #[inline(always)]
    fn pop_add(a: i32, b: i32) -> i32 {
        a.wrapping_add(b)
    }
    #[inline(always)]
    fn pop_sub(a: i32, b: i32) -> i32 {
        a.wrapping_sub(b)
    }
    #[inline(always)]
    fn pop_scale(p: i32, ratio: f32) -> i32 {
        (p as f32 * ratio).round_ties_even() as i32
    }
    fn pop_bytes(v: &[i32], out: &mut Vec<u8>) {
        out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    fn pop_from(b: &[u8]) -> i32 {
        i32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
    fn bytes(v: &[f32], out: &mut Vec<u8>) {
        out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
    }
    fn from_bytes(b: &[u8]) -> f32 {
        f32::from_le_bytes([b[0], b[1], b[2], b[3]])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_point_round_trip_and_exact_sums() {
        // Reference: value = raw / 2^30, resolution 9.3e-10 (docs/model.md).
        for x in [0.0f32, 1.0 / 3.0, -0.25, 1.5] {
            assert!((f32::unpop(f32::pop(x)) - x).abs() < 1e-7, "{x}");
        }
        assert_eq!(f32::pop(5.0), f32::pop(1.9), "clamped to the range");
        // The two-part rounding equals the direct one (ties to even) over the range.
        let mut x = -1.9f32;
        while x < 1.9 {
            for v in [x, x + 0.5 / H_SCALE as f32, -x] {
                assert_eq!(f32::pop(v), ((v as f64) * H_SCALE).round_ties_even() as i32, "{v}");
            }
            x += 0.000_123_7;
        }
        let a = f32::pop(0.3);
        assert_eq!(f32::pop_sub(f32::pop_add(a, a), a), a);
    }
}
