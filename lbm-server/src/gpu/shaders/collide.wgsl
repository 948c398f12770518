// Step 3: collision and streaming of both distributions at each fluid node (AA pattern,
// in place). The f32 twin of CpuSolver::node with `post` set.

@compute @workgroup_size(WG)
fn collide(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let n = linear_id(gid, nwg);
    if (n >= NN || !is_fluid(n)) {
        return;
    }
    var nbr = neighbours(n);
    var g: array<f32, QG>;
    for (var i = 0u; i < QG; i++) {
        g[i] = g_read(i, n, &nbr);
    }
    var hraw: array<i32, QH>;
    var hsum = 0i;
    for (var i = 0u; i < QH; i++) {
        hraw[i] = h_read(i, n, &nbr);
        hsum += hraw[i];
    }
    let m = macros(n, &g, &nbr);

    // Hydrodynamics: g_eq = w p* + Gamma(u) - w, forcing w (e.F) / (rho cs2).
    var neq: array<f32, QG>;
    for (var i = 0u; i < QG; i++) {
        neq[i] = g[i] - WTG[i] * m.pstar - geq_shift(i, m.u);
    }
    let om_p = 1.0 / m.tau;
    var om_m = om_p;
    if (TRT) {
        om_m = 1.0 / trt_tau_minus(m.tau);
    }
    let fscale = 1.0 / (m.rho * CS2G);
    for (var i = 0u; i < QG; i++) {
        let fi = WTG[i] * dot(vec3<f32>(EG[i]), m.force) * fscale;
        var post: f32;
        if (TRT) {
            let no = neq[OPPG[i]];
            post = g[i] - om_p * 0.5 * (neq[i] + no) - om_m * 0.5 * (neq[i] - no) + (1.0 - 0.5 * om_m) * fi;
        } else {
            post = g[i] - om_p * neq[i] + (1.0 - 0.5 * om_p) * fi;
        }
        g_write(i, n, &nbr, post);
    }

    // Conservative Allen-Cahn: h_eq = phi Gamma(u), sharpening w (e.n) 4 phi (1 - phi) / W.
    let gn = length(m.grad);
    var nrm = vec3<f32>(0.0);
    if (gn > 1e-9) {
        nrm = m.grad / gn;
    }
    // Moving directions are rounded to fixed point; the rest population takes the integer
    // remainder, so the node's phase field is conserved exactly.
    let lam = 4.0 * m.phi * (1.0 - m.phi) / WIDTH;
    var moved = 0i;
    for (var i = 1u; i < QH; i++) {
        let hi = f32(hraw[i]) * H_INV;
        let heq = m.phi * gamma_h(i, m.u);
        let src = WTH[i] * dot(vec3<f32>(EH[i]), nrm) * lam;
        let post = hi - OMEGA_PHI * (hi - heq) + (1.0 - 0.5 * OMEGA_PHI) * src;
        let raw = i32(round(clamp(post, -1.9, 1.9) * H_SCALE));
        moved += raw;
        h_write(i, n, &nbr, raw);
    }
    h_write(0u, n, &nbr, hsum - moved);
}
