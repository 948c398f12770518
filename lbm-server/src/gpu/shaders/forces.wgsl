// Force and torque on each grain (particles/loads.rs; the f32 twin of
// CpuSolver::load_words). One workgroup per grain walks the grain's boundary segment; each
// link from a fluid node f into a boundary solid s of the grain adds its momentum exchange,
// its Korteweg term and what the sharp pressure jump needs; then the workgroup walks the
// grain's geodesic mesh row by row for the sharp contact line and wet cap
// (particles/contact_line.rs). Run after `phase`/`wetting` (ghost phi).

const NW: u32 = 37u;
var<workgroup> s_acc: array<array<f32, 37>, WG>;

// particles::contact_line::vertex.
fn mesh_point(face: u32, i: u32, j: u32, n: u32) -> vec3<f32> {
    let t = FACES[face];
    let a = ICO[t.x];
    let p = a + (ICO[t.y] - a) * (f32(i) / f32(n)) + (ICO[t.z] - a) * (f32(j) / f32(n));
    return normalize(p);
}

// A solid with a fluid neighbour: the wetting pass gives it a ghost phi.
fn has_ghost(k: u32) -> bool {
    let c = coords(k);
    for (var i = 1u; i < QG; i++) {
        if (is_fluid(neighbour(c, EG[i]))) {
            return true;
        }
    }
    return false;
}

// CpuSolver::phi_on_sphere: phi at x (relative to the centre) over the cell's fluid and
// boundary-solid corners, weights renormalised.
fn phi_on_sphere(centre: vec3<f32>, x: vec3<f32>) -> f32 {
    let at = centre + x;
    let base = floor(at);
    let t = at - base;
    let dims = vec3<i32>(i32(NX), i32(NY), i32(NZ));
    var acc = 0.0;
    var wsum = 0.0;
    for (var corner = 0u; corner < 8u; corner++) {
        let o = vec3<u32>(corner & 1u, (corner >> 1u) & 1u, (corner >> 2u) & 1u);
        let off = vec3<f32>(o);
        let w3 = mix(vec3<f32>(1.0) - t, t, off);
        let wt = w3.x * w3.y * w3.z;
        let cx = base + off;
        let ci = ((vec3<i32>(cx) % dims) + dims) % dims;
        let k = u32(ci.x) + NX * (u32(ci.y) + NY * u32(ci.z));
        if (is_fluid(k) || has_ghost(k)) {
            acc += wt * phi[k];
            wsum += wt;
        }
    }
    return select(0.0, acc / wsum, wsum > 0.0);
}

struct Cut { line: vec3<f32>, torque: vec3<f32>, length: f32, wet: vec3<f32> }

// particles::contact_line::cut, with cos and sin of the contact angle.
fn cut(p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, v: vec3<f32>, radius: f32, cs: vec2<f32>) -> Cut {
    let p = array<vec3<f32>, 3>(p0, p1, p2);
    let wet = vec3<bool>(v.x > 0.0, v.y > 0.0, v.z > 0.0);
    let nwet = u32(wet.x) + u32(wet.y) + u32(wet.z);
    let centroid = (p0 + p1 + p2) / 3.0;
    let nc = length(centroid);
    let area = 0.5 * length(cross(p1 - p0, p2 - p0)) * (radius / nc) * (radius / nc);
    let outward = centroid / nc;
    var out = Cut(vec3<f32>(0.0), vec3<f32>(0.0), 0.0, vec3<f32>(0.0));
    if (nwet == 0u || nwet == 3u) {
        if (nwet == 3u) {
            out.wet = outward * area;
        }
        return out;
    }
    // The corner alone on its side, and where the line crosses its two edges.
    let lone_wet = nwet == 1u;
    var lone = 2u;
    if (wet.x == lone_wet) {
        lone = 0u;
    } else if (wet.y == lone_wet) {
        lone = 1u;
    }
    let j = (lone + 1u) % 3u;
    let k = (lone + 2u) % 3u;
    let sj = v[lone] / (v[lone] - v[j]);
    let sk = v[lone] / (v[lone] - v[k]);
    let corner = sj * sk;
    out.wet = outward * (select(1.0 - corner, corner, lone_wet) * area);
    let a = mix(p[lone], p[j], sj);
    let b = mix(p[lone], p[k], sk);
    let seg = b - a;
    let chord = length(seg);
    if (chord < 1e-12) {
        return out;
    }
    let mid = 0.5 * (a + b);
    let nm = length(mid);
    let ns = mid / nm;
    let len = chord * radius / nm;
    var tw = cross(ns, seg / chord);
    if ((dot(tw, p[lone] - mid) > 0.0) != lone_wet) {
        tw = -tw;
    }
    let m = len * (cs.y * ns + cs.x * tw);
    out.line = m;
    out.torque = cross(ns * radius, m);
    out.length = len;
    return out;
}

fn grad_phi(f: u32) -> vec3<f32> {
    let c = coords(f);
    var grad = vec3<f32>(0.0);
    for (var i = 1u; i < QG; i++) {
        grad += WTG[i] * vec3<f32>(EG[i]) * phi[neighbour(c, EG[i])];
    }
    return grad / CS2G;
}

@compute @workgroup_size(WG)
fn loads(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>,
         @builtin(num_workgroups) nwg: vec3<u32>) {
    let gi = wid.x + wid.y * nwg.x;
    let t = lid.x;
    var acc: array<f32, 37>;
    for (var k = 0u; k < NW; k++) {
        acc[k] = 0.0;
    }
    if (gi < prm.ngrains) {
        let gr = grains[gi];
        let c = gr.pos.xyz;
        for (var k = gr.seg.x + t; k < gr.seg.x + gr.seg.y; k += WG) {
            let s = boundary[k].x;
            if (s == EMPTY_SLOT) {
                continue;
            }
            let cs = coords(s);
            for (var i = 1u; i < QG; i++) {
                // e_i runs from the fluid node f into the solid s.
                let e = vec3<f32>(EG[i]);
                let f = neighbour(cs, -EG[i]);
                if (!is_fluid(f)) {
                    continue;
                }
                let r = min_image(vec3<f32>(coords(f)) + 0.5 * e, c);
                let uw = gr.vel.xyz + cross(gr.omega.xyz, r);
                let bb = 2.0 * WTG[i] * dot(e, uw) / CS2G;
                // Slot opp(i) of f holds the population leaving the wall: after an odd step
                // already bounced (gin), after an even step still the one going in (gout).
                let raw = g_ld(OPPG[i], f);
                var gin = raw;
                var gout = raw + bb;
                if (prm.parity == 1u) {
                    gin = raw - bb;
                    gout = raw;
                }
                let ph = phi[f];
                let rho = density(ph);
                let da = -2.0 * WTG[i] / CS2G * e;
                let grad = grad_phi(f);
                let gn = length(grad);
                let fk = BETA * ph * ph * (1.0 - ph) * (1.0 - ph) + 0.5 * KAPPA * gn * gn;
                let f_mem = rho * ((gout + gin) * e - (gout - gin) * uw);
                let f_kort = fk * da - KAPPA * grad * dot(grad, da);
                let nh = select(vec3<f32>(0.0), grad / gn, gn > 1e-9);
                let f_line = SIGMA * gn * (da - nh * dot(nh, da));
                let t_mem = cross(r, f_mem);
                let t_kort = cross(r, f_kort);
                let t_line = cross(r, f_line);
                let ns = r / max(length(r), 1e-9);
                let area = dot(da, ns);
                let v = array<vec3<f32>, 6>(f_mem, f_kort, t_mem, t_kort, f_line, t_line);
                let at = array<u32, 6>(0u, 6u, 9u, 15u, 31u, 34u);
                for (var q = 0u; q < 6u; q++) {
                    acc[at[q]] += v[q].x;
                    acc[at[q] + 1u] += v[q].y;
                    acc[at[q] + 2u] += v[q].z;
                }
                acc[18] += ph * area;
                acc[19] += area;
                acc[24] += ph * da.x;
                acc[25] += ph * da.y;
                acc[26] += ph * da.z;
                // The link's pressure, from the populations it exchanges (at rest g = w_i p*).
                let pressure = rho * CS2G * (gin + gout) / (2.0 * WTG[i]);
                if (ph > 1.0 - PURE_PHASE) {
                    acc[27] += pressure;
                    acc[28] += 1.0;
                } else if (ph < PURE_PHASE) {
                    acc[29] += pressure;
                    acc[30] += 1.0;
                }
            }
        }
        // The geodesic mesh, one row of one face per thread at a time.
        let n = gr.seg.z;
        let mat = gr.seg.w;
        let cos_t = select(0.0, WET_A[min(mat, NMAT - 1u)] * WIDTH / 4.0, mat < NMAT);
        let cs = vec2<f32>(cos_t, sqrt(max(1.0 - cos_t * cos_t, 0.0)));
        let radius = gr.pos.w;
        for (var row = t; row < 20u * n; row += WG) {
            let face = row / n;
            let i = row % n;
            // Grid points (i, j) and (i + 1, j), carried along the row.
            var pa = radius * mesh_point(face, i, 0u, n);
            var pb = radius * mesh_point(face, i + 1u, 0u, n);
            var va = phi_on_sphere(c, pa) - 0.5;
            var vb = phi_on_sphere(c, pb) - 0.5;
            for (var j = 0u; j < n - i; j++) {
                let pc = radius * mesh_point(face, i, j + 1u, n);
                let vc = phi_on_sphere(c, pc) - 0.5;
                var cuts = array<Cut, 2>(cut(pa, pb, pc, vec3<f32>(va, vb, vc), radius, cs), Cut(vec3<f32>(0.0), vec3<f32>(0.0), 0.0, vec3<f32>(0.0)));
                var pd = pb;
                var vd = vb;
                if (j + 1u < n - i) {
                    pd = radius * mesh_point(face, i + 1u, j + 1u, n);
                    vd = phi_on_sphere(c, pd) - 0.5;
                    cuts[1] = cut(pb, pd, pc, vec3<f32>(vb, vd, vc), radius, cs);
                }
                for (var q = 0u; q < 2u; q++) {
                    let cq = cuts[q];
                    acc[3] += SIGMA * cq.line.x;
                    acc[4] += SIGMA * cq.line.y;
                    acc[5] += SIGMA * cq.line.z;
                    acc[12] += SIGMA * cq.torque.x;
                    acc[13] += SIGMA * cq.torque.y;
                    acc[14] += SIGMA * cq.torque.z;
                    acc[20] += cq.length;
                    acc[21] += cq.wet.x;
                    acc[22] += cq.wet.y;
                    acc[23] += cq.wet.z;
                }
                pa = pc;
                va = vc;
                pb = pd;
                vb = vd;
            }
        }
    }
    s_acc[t] = acc;
    workgroupBarrier();
    for (var w = WG / 2u; w > 0u; w = w / 2u) {
        if (t < w) {
            for (var k = 0u; k < NW; k++) {
                s_acc[t][k] += s_acc[t + w][k];
            }
        }
        workgroupBarrier();
    }
    if (t == 0u && gi < prm.ngrains) {
        for (var k = 0u; k < LOAD_WORDS; k++) {
            outbuf[gi * LOAD_WORDS + k] = select(0.0, s_acc[0][k], k < NW);
        }
    }
}
