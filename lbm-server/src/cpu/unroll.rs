//! Written-out loops over the pairs of opposite lattice directions, shared by the kernels
//! (kernel.rs, collide.rs).

/// `$body` once for each pair (i, i + 1) of opposite directions of a lattice with `$q`
/// directions, i = 1, 3, ..: written out, not looped, so that the sums over directions in
/// the x loops stay in registers for every lattice (LLVM stops unrolling a loop of 13
/// pairs, and the loop then runs scalar).
macro_rules! each_pair {
    ($q:expr, |$i:ident| $body:block) => {
        each_pair!(@ $q, $i, $body, 0 1 2 3 4 5 6 7 8 9 10 11 12)
    };
    (@ $q:expr, $i:ident, $body:block, $($k:literal)*) => {
        $({
            const _: () = assert!($crate::cpu::stencil::QMAX <= 27, "each_pair! covers 13 pairs");
            let $i: usize = 1 + 2 * $k;
            if $i < $q $body
        })*
    };
}
