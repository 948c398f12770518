// Read-only observation of the current state: fields for output, and the whole-domain
// reductions for history and guards (solver::Diagnostics). Run after `phase`/`wetting`.

fn load_g(n: u32, nbr: ptr<function, array<u32, QG>>) -> array<f32, QG> {
    var g: array<f32, QG>;
    for (var i = 0u; i < QG; i++) {
        g[i] = g_read(i, n, nbr);
    }
    return g;
}

// Fields of nodes offset .. offset+count into the slab: phi, p = p* rho cs2, u.
@compute @workgroup_size(WG)
fn fields(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let k = linear_id(gid, nwg);
    if (k >= prm.count) {
        return;
    }
    let n = prm.offset + k;
    var v = array<f32, 5>(0.0, 0.0, 0.0, 0.0, 0.0);
    if (is_fluid(n)) {
        var nbr = neighbours(n);
        var g = load_g(n, &nbr);
        let m = macros(n, &g, &nbr);
        v = array<f32, 5>(m.phi, m.pstar * m.rho * CS2G, m.u.x, m.u.y, m.u.z);
    }
    for (var w = 0u; w < OUT_WORDS; w++) {
        outbuf[k * OUT_WORDS + w] = v[w];
    }
}

// Sums: 0 phi, 1 water nodes, 2 kinetic energy, 3-5 momentum, 6 p bulk water, 7 bulk water
// nodes, 8 p bulk air, 9 bulk air nodes, 10 non-finite nodes, 11 fluid nodes.
const NSUM: u32 = 12u;
const BULK: f32 = 0.01;
var<workgroup> s_sum: array<array<f32, 12>, WG>;
var<workgroup> s_max: array<f32, WG>;
var<workgroup> s_arg: array<u32, WG>;
var<workgroup> s_first: array<u32, WG>;

@compute @workgroup_size(WG)
fn reduce(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>,
          @builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let t = lid.x;
    var acc: array<f32, 12>;
    for (var k = 0u; k < NSUM; k++) {
        acc[k] = 0.0;
    }
    var vmax = -1.0;
    var arg = 0u;
    var first = 0xffffffffu;
    let stride = nwg.x * WG;
    for (var n = gid.x; n < NN; n += stride) {
        if (!is_fluid(n)) {
            continue;
        }
        acc[11] += 1.0;
        var nbr = neighbours(n);
        var g = load_g(n, &nbr);
        let m = macros(n, &g, &nbr);
        let p = m.pstar * m.rho * CS2G;
        if (is_nonfinite(m.phi) || is_nonfinite(p) || is_nonfinite(m.u.x) || is_nonfinite(m.u.y) || is_nonfinite(m.u.z)) {
            acc[10] += 1.0;
            first = min(first, n);
            continue;
        }
        acc[0] += m.phi;
        acc[1] += select(0.0, 1.0, m.phi > 0.5);
        let u2 = dot(m.u, m.u);
        acc[2] += 0.5 * m.rho * u2;
        acc[3] += m.rho * m.u.x;
        acc[4] += m.rho * m.u.y;
        acc[5] += m.rho * m.u.z;
        if (m.phi > 1.0 - BULK) {
            acc[6] += p;
            acc[7] += 1.0;
        } else if (m.phi < BULK) {
            acc[8] += p;
            acc[9] += 1.0;
        }
        let s = sqrt(u2);
        if (s > vmax) {
            vmax = s;
            arg = n;
        }
    }
    s_sum[t] = acc;
    s_max[t] = vmax;
    s_arg[t] = arg;
    s_first[t] = first;
    workgroupBarrier();
    for (var w = WG / 2u; w > 0u; w = w / 2u) {
        if (t < w) {
            for (var k = 0u; k < NSUM; k++) {
                s_sum[t][k] += s_sum[t + w][k];
            }
            if (s_max[t + w] > s_max[t]) {
                s_max[t] = s_max[t + w];
                s_arg[t] = s_arg[t + w];
            }
            s_first[t] = min(s_first[t], s_first[t + w]);
        }
        workgroupBarrier();
    }
    if (t == 0u) {
        let base = wid.x * PARTIAL_WORDS;
        for (var k = 0u; k < NSUM; k++) {
            partials[base + k] = bitcast<u32>(s_sum[0][k]);
        }
        partials[base + 12u] = bitcast<u32>(s_max[0]);
        partials[base + 13u] = s_arg[0];
        partials[base + 14u] = s_first[0];
        partials[base + 15u] = 0u;
    }
}
