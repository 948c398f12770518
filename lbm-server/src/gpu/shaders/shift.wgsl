// Interface shift, paper eqs. 8-9 (process::shift; the twin of CpuSolver::shift_interface):
// phi <- phi + (4/W) phi (1 - phi) dxi at every fluid node, dxi > 0 condensing (the
// interface moves into the air), dxi < 0 evaporating.
//
// The phi change goes to the rest population h_0, which sits in the node's own slot in
// both AA parities (phase.wgsl reads slot 0 at n either way) and carries no momentum; the
// collision spreads it over the directions within a few steps. The pressure p = p* rho cs2
// is kept: p* is rescaled by rho_old / rho_new, added to every g_i in proportion to its
// weight (an equilibrium increment, written where g_read finds that population in the
// current parity). Keeping p* instead would change the pressure of a shifted node with its
// density, and at a density ratio of 1000 the unbalanced -p* cs2 grad(rho) term accelerates
// the air next to the interface to Mach ~1 in one step.

// Add d to the population i that node n reads in the current parity (the slot g_read uses).
fn g_add(i: u32, n: u32, nbr: ptr<function, array<u32, QG>>, d: f32) {
    var slot = i;
    var node = n;
    if (prm.parity == 1u) {
        let src = (*nbr)[OPPG[i]];
        if (is_fluid(src)) {
            slot = OPPG[i];
            node = src;
        }
    }
    g_st(slot, node, g_ld(slot, node) + d);
}

@compute @workgroup_size(WG)
fn shift(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let n = linear_id(gid, nwg);
    if (n >= NN || !is_fluid(n)) {
        return;
    }
    let dxi = bitcast<f32>(prm.amount);
    let old = phi[n];
    let ph = clamp(old, 0.0, 1.0);
    let dphi = 4.0 / WIDTH * ph * (1.0 - ph) * dxi;
    let raw = i32(round(dphi * H_SCALE));
    if (raw == 0) {
        return;
    }
    h_st(0u, n, h_ld(0u, n) + raw);
    var nbr = neighbours(n);
    var pstar = 0.0;
    for (var i = 0u; i < QG; i++) {
        pstar += g_read(i, n, &nbr);
    }
    let ratio = density(old) / density(old + f32(raw) * H_INV);
    let dp = pstar * (ratio - 1.0);
    for (var i = 0u; i < QG; i++) {
        g_add(i, n, &nbr, WTG[i] * dp);
    }
}
