// Step 1 and 2 of a time step: phi = sum_i h_i at fluid nodes (read with the AA pattern of
// the coming step), then ghost phi in the solids next to fluid (wetting condition).

@compute @workgroup_size(WG)
fn phase(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let n = linear_id(gid, nwg);
    if (n >= NN || !is_fluid(n)) {
        return;
    }
    // Integer sum: exact, so phi is the same number the collision conserves.
    var s = 0i;
    if (prm.parity == 0u) {
        for (var i = 0u; i < QH; i++) {
            s += h_ld(i, n);
        }
    } else {
        let c = coords(n);
        for (var i = 0u; i < QH; i++) {
            let src = neighbour(c, -EH[i]);
            if (is_fluid(src)) {
                s += h_ld(OPPH[i], src);
            } else {
                s += h_bounce(h_ld(i, n), i, n, src);
            }
        }
    }
    phi[n] = f32(s) * H_INV;
}

// Wetting ghost (physics::params::wetting_ghost): phi_s - phi_f = a d phi_m (1 - phi_m),
// phi_m = (phi_s + phi_f) / 2, a = (4/W) cos(theta), d the fluid-to-solid distance.
fn wetting_ghost(phi_f: f32, a_in: f32, dist: f32) -> f32 {
    let a = a_in * dist;
    if (abs(a) < 1e-12) {
        return phi_f;
    }
    let b = 2.0 - a;
    let disc = max(b * b + 8.0 * a * phi_f, 0.0);
    let phi_m = (-b + sqrt(disc)) / (2.0 * a);
    return 2.0 * phi_m - phi_f;
}

// physics::params::wetting_ghost_logistic: the condition integrated along the normal
// (grains, whose probe distance reaches 2.4 lu).
fn wetting_ghost_logistic(phi_f: f32, a: f32, dist: f32) -> f32 {
    let ph = clamp(phi_f, 0.0, 1.0);
    let e = exp(a * dist);
    return ph * e / (1.0 - ph + ph * e);
}

fn wrap_any(b: i32, len: u32) -> u32 {
    let l = i32(len);
    return u32(((b % l) + l) % l);
}

// Trilinear phi at node coordinates x over the fluid corners of its cell (cpu::wetting::plan);
// returns (weighted sum, fluid weight, weighted centroid of the fluid corners).
struct Sample {
    acc: f32,
    wsum: f32,
    cen: vec3<f32>,
}

fn interpolate_fluid(x: vec3<f32>) -> Sample {
    let base = floor(x);
    let t = x - base;
    let b = vec3<i32>(base);
    var acc = 0.0;
    var wsum = 0.0;
    var cen = vec3<f32>(0.0);
    for (var corner = 0u; corner < 8u; corner++) {
        let o = vec3<u32>(corner & 1u, (corner >> 1u) & 1u, (corner >> 2u) & 1u);
        let ofs = vec3<f32>(o);
        let w3 = ofs * t + (1.0 - ofs) * (1.0 - t);
        let w = w3.x * w3.y * w3.z;
        let k = wrap_any(b.x + i32(o.x), NX) + NX * (wrap_any(b.y + i32(o.y), NY) + NY * wrap_any(b.z + i32(o.z), NZ));
        if (is_fluid(k)) {
            acc += w * phi[k];
            wsum += w;
            cen += w * (base + ofs);
        }
    }
    return Sample(acc, wsum, cen);
}

// One thread per boundary solid (cpu::wetting::plan and eval). On a grain: the wetting condition along
// the true sphere normal from phi interpolated at the probe point (particles::wetting_probe).
// Elsewhere: the average of the ghost towards each fluid face neighbour; solids touching
// fluid only along edges or corners use the weighted fluid neighbours of the stencil.
@compute @workgroup_size(WG)
fn wetting(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = linear_id(gid, nwg);
    if (k >= prm.nboundary) {
        return;
    }
    let entry = boundary[k];
    let s = entry.x;
    if (s == EMPTY_SLOT) {
        return;
    }
    let a = WET_A[material(s)];
    let c = coords(s);
    if (entry.y > 0u) {
        let sp = grains[entry.y - 1u].pos;
        let x = vec3<f32>(c);
        let d = min_image(x, sp.xyz);
        let r = max(length(d), 1e-9);
        let inside = max(sp.w - r, 0.0);
        let dist = inside + max(inside, PROBE_MIN);
        let nrm = d / r;
        let ip = interpolate_fluid(x + nrm * dist);
        if (ip.wsum > 0.01) {
            // Extrapolate over the normal distance of the fluid corners' weight centroid,
            // where the renormalised interpolation really samples (cpu::wetting::plan and eval).
            let d_eff = max(dot(ip.cen / ip.wsum - x, nrm), dist);
            phi[s] = wetting_ghost_logistic(ip.acc / ip.wsum, a, d_eff);
            return;
        }
    }
    var sum = 0.0;
    var wsum = 0.0;
    // Face directions are 1..6 in every velocity set.
    for (var i = 1u; i < 7u; i++) {
        let m = neighbour(c, EG[i]);
        if (is_fluid(m)) {
            sum += wetting_ghost(phi[m], a, 1.0);
            wsum += 1.0;
        }
    }
    if (wsum == 0.0) {
        for (var i = 7u; i < QG; i++) {
            let m = neighbour(c, EG[i]);
            if (is_fluid(m)) {
                sum += WTG[i] * wetting_ghost(phi[m], a, 1.0);
                wsum += WTG[i];
            }
        }
    }
    phi[s] = select(0.0, sum / wsum, wsum > 0.0);
}
