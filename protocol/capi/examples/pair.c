/* pair.c: two sand grains joined by a water bridge, a DEM code of its own coupled to
 * lbm-server through liblbmdem_c (lbmdem.h).
 *
 *   pair SCENE.toml OUT.csv [--fixed] [--iterations N] [--substeps M] [--gap G] [--box SX SY SZ]
 *
 * The grains (radius 60 um, density 2600 kg/m^3, a linear contact spring) sit on the x axis
 * through the centre of the fluid box (SX x SY x SZ metres, default 320 x 240 x 240 um, as
 * the scene says), G metres apart (default 10e-6); the scene gives the water. Every M DEM steps (default 20) the program sends both grains' states, gets the
 * capillary force and torque on each and applies them, unchanged, until the next exchange,
 * exactly as lbmdem.yade does with YADE. --fixed keeps the grains in place (the force is
 * then that of the standalone `lbm-server run` of the same scene). Writes one CSV row per
 * exchange: the iteration, DEM time, gap, both forces and torques, and the fluid's step
 * count and clock.
 *
 * Build (scripts/test.sh does, in lbm-server/tests/c_api.rs):
 *   cargo build --release -p lbmdem-capi
 *   cc -O2 -I protocol/capi/include protocol/capi/examples/pair.c \
 *      -L target/release -llbmdem_c -Wl,-rpath,$PWD/target/release -lm -o pair
 */
#include <lbmdem.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define N 2

static int fail(const char *during) {
    fprintf(stderr, "pair: %s: %s\n", during, lbmdem_last_error());
    return 1;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s SCENE.toml OUT.csv [--fixed] [--iterations N] [--substeps M] [--gap G] [--box SX SY SZ]\n", argv[0]);
        return 2;
    }
    const char *scene = argv[1], *out = argv[2];
    int fixed = 0;
    long iterations = 600, substeps = 20;
    double gap = 10e-6, box[3] = {320e-6, 240e-6, 240e-6};
    for (int a = 3; a < argc; a++) {
        if (!strcmp(argv[a], "--fixed")) fixed = 1;
        else if (!strcmp(argv[a], "--iterations") && a + 1 < argc) iterations = atol(argv[++a]);
        else if (!strcmp(argv[a], "--substeps") && a + 1 < argc) substeps = atol(argv[++a]);
        else if (!strcmp(argv[a], "--gap") && a + 1 < argc) gap = atof(argv[++a]);
        else if (!strcmp(argv[a], "--box") && a + 3 < argc)
            for (int k = 0; k < 3; k++) box[k] = atof(argv[++a]);
        else {
            fprintf(stderr, "pair: unknown argument %s\n", argv[a]);
            return 2;
        }
    }
    if (iterations < 1 || substeps < 1) {
        fprintf(stderr, "pair: --iterations and --substeps must be >= 1\n");
        return 2;
    }

    /* The DEM side: material, time step (half the P-wave step, as YADE's PWaveTimeStep). */
    const double R = 60e-6, rho = 2600, young = 1e6;
    const double mass = rho * 4.0 / 3.0 * M_PI * R * R * R, inertia = 0.4 * mass * R * R;
    const double kn = young * R; /* YADE's FrictPhys normal stiffness for two equal spheres */
    const double dt = 0.5 * R / sqrt(young / rho);

    uint64_t ids[N] = {0, 1};
    double radii[N] = {R, R};
    double x[3 * N], v[3 * N] = {0}, w[3 * N] = {0}, f[3 * N] = {0}, t[3 * N] = {0};
    for (int i = 0; i < N; i++) {
        x[3 * i + 0] = 0.5 * box[0] + (i == 0 ? -1 : 1) * (R + 0.5 * gap);
        x[3 * i + 1] = 0.5 * box[1];
        x[3 * i + 2] = 0.5 * box[2];
    }

    lbmdem_options o;
    lbmdem_options_init(&o);
    o.client = "pair.c";
    lbmdem_session *s = lbmdem_open(scene, N, ids, radii, NULL, x, v, w, &o);
    if (!s) return fail("lbmdem_open");
    fprintf(stderr, "pair: session %s, server pid %u, dx %g m, dt %g s, log %s\n", lbmdem_session_id(s),
            lbmdem_server_pid(s), lbmdem_dx(s), lbmdem_dt(s), lbmdem_log_path(s));

    FILE *csv = fopen(out, "w");
    if (!csv) {
        perror(out);
        lbmdem_close(s);
        return 1;
    }
    fprintf(csv, "iteration,time_s,gap_m,fx0,fy0,fz0,fx1,fy1,fz1,tx0,ty0,tz0,tx1,ty1,tz1,lbm_steps_total,fluid_time_s\n");
    lbmdem_reply reply;
    for (long it = 0; it < iterations; it++) {
        double time = it * dt;
        if (it % substeps == 0) {
            if (lbmdem_exchange(s, time, substeps * dt, x, v, w, 0, 0.0, (uint64_t)it, f, t, &reply)) {
                fclose(csv);
                lbmdem_close(s);
                return fail("lbmdem_exchange");
            }
            double g = x[3] - x[0] - 2 * R;
            fprintf(csv, "%ld,%.17g,%.17g", it, time, g);
            for (int k = 0; k < 3 * N; k++) fprintf(csv, ",%.17g", f[k]);
            for (int k = 0; k < 3 * N; k++) fprintf(csv, ",%.17g", t[k]);
            fprintf(csv, ",%llu,%.17g\n", (unsigned long long)reply.lbm_steps_total, reply.fluid_time_s);
        }
        if (fixed) continue;
        /* Contact: a linear spring on the overlap, along x (the grains stay on the axis). */
        double overlap = 2 * R - (x[3] - x[0]);
        double fc = overlap > 0 ? kn * overlap : 0;
        double load[3 * N];
        memcpy(load, f, sizeof load);
        load[0] -= fc;
        load[3] += fc;
        /* Leapfrog, as YADE's NewtonIntegrator: velocities at half steps. */
        for (int k = 0; k < 3 * N; k++) {
            v[k] += dt * load[k] / mass;
            w[k] += dt * t[k] / inertia;
            x[k] += dt * v[k];
        }
    }
    fclose(csv);
    lbmdem_close(s);
    return 0;
}
