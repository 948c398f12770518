// Repaint of moved grains (particles/solid_map.rs; the twin of CpuSolver::apply_remap).
// Runs only on the natural (even-step) layout, where every node's populations sit in its
// own slots. The host puts the changed nodes in `partials` as (node, value) pairs: first
// prm.offset covered nodes (value: the new packed flag), then uncovered nodes (value: the
// index of the grain that left them), prm.count pairs in all. outbuf[k] returns the phi
// that entry k took out of (covered) or put into (uncovered) the water books.

const FRESH: u32 = 0xfffffffeu;

fn own_phi(n: u32) -> f32 {
    var s = 0i;
    for (var i = 0u; i < QH; i++) {
        s += h_ld(i, n);
    }
    return f32(s) * H_INV;
}

fn own_pstar(n: u32) -> f32 {
    var s = 0.0;
    for (var i = 0u; i < QG; i++) {
        s += g_ld(i, n);
    }
    return s;
}

// Covered nodes give up their water and take the grain's flag; uncovered nodes are marked
// so that `refill` does not average over them.
@compute @workgroup_size(WG)
fn cover(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = linear_id(gid, nwg);
    if (k >= prm.count) {
        return;
    }
    let n = partials[2u * k];
    if (k < prm.offset) {
        outbuf[k] = own_phi(n);
        flags[n] = partials[2u * k + 1u];
    } else {
        outbuf[k] = 0.0;
        flags[n] = FRESH;
    }
}

// Uncovered nodes: equilibrium at the grain's surface velocity with the weighted mean phi
// and pressure of their fluid neighbours (not those uncovered in the same repaint).
@compute @workgroup_size(WG)
fn refill(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = prm.offset + linear_id(gid, nwg);
    if (k >= prm.count) {
        return;
    }
    let n = partials[2u * k];
    let gr = grains[partials[2u * k + 1u]];
    let c = coords(n);
    var ph = 0.0;
    var p = 0.0;
    var w = 0.0;
    for (var i = 1u; i < QG; i++) {
        let m = neighbour(c, EG[i]);
        if (is_fluid(m)) {
            let pm = own_phi(m);
            ph += WTG[i] * pm;
            p += WTG[i] * own_pstar(m) * density(pm);
            w += WTG[i];
        }
    }
    if (w == 0.0) {
        // A pocket this repaint opened whose stencil neighbours are all new too: average
        // over the old fluid of the 5^3 box instead. Left at phi = 0 and p = 0 beside
        // wetted solids, such nodes reached 1e13 lu/step in one step (docs/validation.md
        // section 6.6).
        for (var dz = -2; dz <= 2; dz++) {
            for (var dy = -2; dy <= 2; dy++) {
                for (var dx = -2; dx <= 2; dx++) {
                    let m = neighbour(c, vec3<i32>(dx, dy, dz));
                    if (m != n && is_fluid(m)) {
                        let pm = own_phi(m);
                        ph += pm;
                        p += own_pstar(m) * density(pm);
                        w += 1.0;
                    }
                }
            }
        }
    }
    if (w > 0.0) {
        ph = ph / w;
        p = p / w;
    }
    let pstar = p / density(ph);
    let u = gr.vel.xyz + cross(gr.omega.xyz, min_image(vec3<f32>(c), gr.pos.xyz));
    // Fixed-point h with the rest population taking the remainder: the node holds exactly
    // the phi that is booked.
    let total = i32(round(ph * H_SCALE));
    var moved = 0i;
    for (var i = 1u; i < QH; i++) {
        let raw = i32(round(ph * gamma_h(i, u) * H_SCALE));
        h_st(i, n, raw);
        moved += raw;
    }
    h_st(0u, n, total - moved);
    for (var i = 0u; i < QG; i++) {
        g_st(i, n, WTG[i] * pstar + geq_shift(i, u));
    }
    outbuf[k] = f32(total) * H_INV;
}

@compute @workgroup_size(WG)
fn settle(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = prm.offset + linear_id(gid, nwg);
    if (k >= prm.count) {
        return;
    }
    flags[partials[2u * k]] = 0u;
}
