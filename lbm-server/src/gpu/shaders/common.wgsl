// Shared by every kernel: indexing, AA-pattern population access, and the node's
// macroscopic values (the f32 twin of CpuSolver::node in cpu/mod.rs).

fn linear_id(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

fn coords(n: u32) -> vec3<u32> {
    return vec3<u32>(n % NX, (n / NX) % NY, n / (NX * NY));
}

fn wrap(c: u32, d: i32, len: u32) -> u32 {
    let v = i32(c) + d;
    return u32(select(select(v, v - i32(len), v >= i32(len)), v + i32(len), v < 0));
}

fn neighbour(c: vec3<u32>, e: vec3<i32>) -> u32 {
    return wrap(c.x, e.x, NX) + NX * (wrap(c.y, e.y, NY) + NY * wrap(c.z, e.z, NZ));
}

fn is_fluid(n: u32) -> bool {
    return flags[n] == 0u;
}

// Material index of a solid (flags: material + 1 in the low byte, owner + 1 above).
fn material(n: u32) -> u32 {
    return min((flags[n] & 0xffu) - 1u, NMAT - 1u);
}

// Minimum-image offset of node coordinates x from a grain centre c.
fn min_image(x: vec3<f32>, c: vec3<f32>) -> vec3<f32> {
    let len = vec3<f32>(f32(NX), f32(NY), f32(NZ));
    let d = x - c;
    return d - len * round(d / len);
}

// Velocity of the wall between fluid node n and solid s = n + e at the link's midpoint:
// the surface velocity v + omega x r of the grain owning s (zero for walls and masks).
fn wall_velocity(n: u32, s: u32, e: vec3<i32>) -> vec3<f32> {
    let o = flags[s] >> OWNER_SHIFT;
    if (o == 0u) {
        return vec3<f32>(0.0);
    }
    let gr = grains[o - 1u];
    let r = min_image(vec3<f32>(coords(n)) + 0.5 * vec3<f32>(e), gr.pos.xyz);
    return gr.vel.xyz + cross(gr.omega.xyz, r);
}

// Moving bounce-back (Ladd 1994): the population leaving the wall along direction i gains
// 2 w_i (e_i . u_w) / cs2. Applied once per bounce, in the odd step of the AA pair that
// completes it, and only when a grain moves.
fn g_wall(i: u32, n: u32, s: u32) -> f32 {
    if (prm.moving == 0u) {
        return 0.0;
    }
    let uw = wall_velocity(n, s, -EG[i]);
    return 2.0 * WTG[i] * dot(vec3<f32>(EG[i]), uw) / CS2G;
}

// Phase field (cpu::stream): only the grain's translation V moves phi through the wall,
// h (1 + x) / (1 - x) with x = e_i . V / cs2, which turns the bounced population of a fluid
// moving with the grain, phi w_i (1 - x), into its equilibrium phi w_i (1 + x) exactly; a
// rotation displaces no volume and bounces phi plainly. A function of the population alone,
// so the phase pass and the collision count the same phi.
fn h_bounce(raw: i32, i: u32, n: u32, s: u32) -> i32 {
    let o = flags[s] >> OWNER_SHIFT;
    if (prm.moving == 0u || o == 0u) {
        return raw;
    }
    let x = dot(vec3<f32>(EH[i]), grains[o - 1u].vel.xyz) / CS2H;
    return i32(round(f32(raw) * ((1.0 + x) / (1.0 - x))));
}

// AA pattern, one population copy. Even steps read and write the node's own slots (writing
// direction i into slot opp(i)); odd steps read slot opp(i) of the upstream node and write
// slot i of the downstream node. A solid partner turns either access into half-way
// bounce-back on the node itself. `nbr[k]` is the neighbour along EG[k].
fn g_read(i: u32, n: u32, nbr: ptr<function, array<u32, QG>>) -> f32 {
    if (prm.parity == 0u) {
        return g_ld(i, n);
    }
    let src = (*nbr)[OPPG[i]];
    if (is_fluid(src)) {
        return g_ld(OPPG[i], src);
    }
    return g_ld(i, n) + g_wall(i, n, src);
}

fn g_write(i: u32, n: u32, nbr: ptr<function, array<u32, QG>>, v: f32) {
    if (prm.parity == 0u) {
        g_st(OPPG[i], n, v);
        return;
    }
    let dst = (*nbr)[i];
    if (is_fluid(dst)) {
        g_st(i, dst, v);
    } else {
        g_st(OPPG[i], n, v + g_wall(OPPG[i], n, dst));
    }
}

// Phase-field populations are raw fixed-point integers (value = raw * H_INV).
fn h_read(i: u32, n: u32, nbr: ptr<function, array<u32, QG>>) -> i32 {
    if (prm.parity == 0u) {
        return h_ld(i, n);
    }
    let src = (*nbr)[HMAP[OPPH[i]]];
    if (is_fluid(src)) {
        return h_ld(OPPH[i], src);
    }
    return h_bounce(h_ld(i, n), i, n, src);
}

fn h_write(i: u32, n: u32, nbr: ptr<function, array<u32, QG>>, v: i32) {
    if (prm.parity == 0u) {
        h_st(OPPH[i], n, v);
        return;
    }
    let dst = (*nbr)[HMAP[i]];
    if (is_fluid(dst)) {
        h_st(i, dst, v);
    } else {
        h_st(OPPH[i], n, h_bounce(v, OPPH[i], n, dst));
    }
}

fn neighbours(n: u32) -> array<u32, QG> {
    let c = coords(n);
    var nbr: array<u32, QG>;
    for (var i = 0u; i < QG; i++) {
        nbr[i] = neighbour(c, EG[i]);
    }
    return nbr;
}

// g_eq - w p* = Gamma_i(u) - w_i, written without the cancelling 1 for f32.
fn geq_shift(i: u32, u: vec3<f32>) -> f32 {
    let eu = dot(vec3<f32>(EG[i]), u);
    return WTG[i] * (eu / CS2G + eu * eu / (2.0 * CS2G * CS2G) - dot(u, u) / (2.0 * CS2G));
}

fn gamma_h(i: u32, u: vec3<f32>) -> f32 {
    let eu = dot(vec3<f32>(EH[i]), u);
    if (H_LINEAR) {
        return WTH[i] * (1.0 + eu / CS2H);
    }
    return WTH[i] * (1.0 + eu / CS2H + eu * eu / (2.0 * CS2H * CS2H) - dot(u, u) / (2.0 * CS2H));
}

fn density(ph: f32) -> f32 {
    return RHO_G + ph * (RHO_L - RHO_G);
}

// Local relaxation time (LatticeParams::tau): phi clamped so overshoots keep tau > 1/2.
fn tau_of(ph_in: f32) -> f32 {
    let ph = clamp(ph_in, 0.0, 1.0);
    if (BLEND == 1u) {
        return 1.0 / (1.0 / TAU_G + ph * (1.0 / TAU_L - 1.0 / TAU_G));
    }
    if (BLEND == 2u) {
        let mu = RHO_G * NU_G + ph * (RHO_L * NU_L - RHO_G * NU_G);
        return 0.5 + 3.0 * mu / density(ph);
    }
    return TAU_G + ph * (TAU_L - TAU_G);
}

fn trt_tau_minus(tau_plus: f32) -> f32 {
    return 0.5 + (3.0 / 16.0) / (tau_plus - 0.5);
}

struct Macro {
    phi: f32,
    rho: f32,
    pstar: f32,
    tau: f32,
    u: vec3<f32>,
    force: vec3<f32>,
    grad: vec3<f32>,
}

// Macroscopic values at fluid node n from its incoming populations g (see CpuSolver::node).
fn macros(n: u32, g: ptr<function, array<f32, QG>>, nbr: ptr<function, array<u32, QG>>) -> Macro {
    let phic = phi[n];
    var grad = vec3<f32>(0.0);
    var lap = 0.0;
    var nowall = 1.0; // 0 on the air side of a node with a link
    for (var i = 1u; i < QG; i++) {
        if (!is_fluid((*nbr)[i]) && phic < 0.5) {
            nowall = 0.0;
        }
        let ph = phi[(*nbr)[i]];
        grad += WTG[i] * vec3<f32>(EG[i]) * ph;
        lap += WTG[i] * (ph - phic);
    }
    grad = grad / CS2G;
    lap = lap * (2.0 / CS2G);
    let rho = density(phic);
    let drho = RHO_L - RHO_G;
    let mu = 4.0 * BETA * phic * (phic - 1.0) * (phic - 0.5) - KAPPA * lap;

    var pstar = 0.0;
    var j = vec3<f32>(0.0);
    for (var i = 0u; i < QG; i++) {
        pstar += (*g)[i];
        j += (*g)[i] * vec3<f32>(EG[i]);
    }
    var force = mu * grad - pstar * CS2G * drho * grad + rho * ACCEL + FDEN;
    let tau = tau_of(phic);
    let u0 = j + force * (0.5 / rho);
    // Viscous force from the non-equilibrium second moment (explicit, local), left out on
    // the air side of nodes with a link into a solid, where bounce-back makes that moment
    // carry the node's own momentum (cpu/collide.rs node_fields).
    var pd = vec3<f32>(0.0); // xx, yy, zz
    var po = vec3<f32>(0.0); // xy, xz, yz
    for (var i = 0u; i < QG; i++) {
        let neq = (*g)[i] - WTG[i] * pstar - geq_shift(i, u0);
        let e = vec3<f32>(EG[i]);
        pd += e * e * neq;
        po += vec3<f32>(e.x * e.y, e.x * e.z, e.y * e.z) * neq;
    }
    let pg = vec3<f32>(
        pd.x * grad.x + po.x * grad.y + po.y * grad.z,
        po.x * grad.x + pd.y * grad.y + po.z * grad.z,
        po.y * grad.x + po.z * grad.y + pd.z * grad.z,
    );
    force += (-(tau - 0.5) / tau) * drho * nowall * pg;
    let u = j + force * (0.5 / rho);
    return Macro(phic, rho, pstar, tau, u, force, grad);
}

fn is_nonfinite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) == 0x7f800000u;
}
