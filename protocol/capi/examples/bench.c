/* bench.c: what one exchange through liblbmdem_c costs a C DEM code, besides the fluid.
 *
 *   bench SCENE.toml GRAINS.txt WARMUP EXCHANGES
 *
 * GRAINS.txt: one fixed grain per line, "x y z radius" in metres. Every exchange covers so
 * little time that the fluid does no LBM step (the whole run stays within a quarter of one),
 * so what is timed is the request, the server's checks and force integration, and the
 * reply. Prints the median over the exchanges after WARMUP of the call's wall time minus the
 * server's (IPC, ms) and of the server's wall time (ms), and how many exchanges did no LBM
 * step. scripts/bench_coupling_lammps.py --c-bench runs it beside LAMMPS.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime under -std=c11 */
#include <lbmdem.h>

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: %s SCENE.toml GRAINS.txt WARMUP EXCHANGES\n", argv[0]);
        return 2;
    }
    int warmup = atoi(argv[3]), exchanges = atoi(argv[4]);
    FILE *g = fopen(argv[2], "r");
    if (!g) {
        perror(argv[2]);
        return 1;
    }
    size_t n = 0, cap = 1024;
    double *x = malloc(3 * cap * sizeof *x), *r = malloc(cap * sizeof *r);
    while (x && r && fscanf(g, "%lf %lf %lf %lf", &x[3 * n], &x[3 * n + 1], &x[3 * n + 2], &r[n]) == 4) {
        if (++n == cap) {
            cap *= 2;
            x = realloc(x, 3 * cap * sizeof *x);
            r = realloc(r, cap * sizeof *r);
        }
    }
    fclose(g);
    uint64_t *ids = malloc(n * sizeof *ids);
    double *zero = calloc(3 * n, sizeof *zero), *f = malloc(3 * n * sizeof *f), *t = malloc(3 * n * sizeof *t);
    double *ipc = malloc((size_t)exchanges * sizeof *ipc), *server = malloc((size_t)exchanges * sizeof *server);
    if (!x || !r || !ids || !zero || !f || !t || !ipc || !server) {
        fprintf(stderr, "bench: out of memory\n");
        return 1;
    }
    for (size_t i = 0; i < n; i++) ids[i] = i;
    lbmdem_session *s = lbmdem_open(argv[1], n, ids, r, NULL, x, NULL, NULL, NULL);
    if (!s) {
        fprintf(stderr, "bench: lbmdem_open: %s\n", lbmdem_last_error());
        return 1;
    }
    double dt = lbmdem_dt(s) / (4.0 * (warmup + exchanges));
    int kept = 0;
    lbmdem_reply reply;
    for (int k = 0; k < warmup + exchanges; k++) {
        double t0 = now();
        if (lbmdem_exchange(s, k * dt, dt, x, zero, zero, 0, 0.0, (uint64_t)k, f, t, &reply)) {
            fprintf(stderr, "bench: lbmdem_exchange: %s\n", lbmdem_last_error());
            lbmdem_close(s);
            return 1;
        }
        double wall = now() - t0;
        if (k >= warmup && reply.lbm_steps == 0) {
            ipc[kept] = 1e3 * (wall - reply.server_wall_s);
            server[kept] = 1e3 * reply.server_wall_s;
            kept++;
        }
    }
    lbmdem_close(s);
    if (!kept) {
        fprintf(stderr, "bench: every exchange did an LBM step\n");
        return 1;
    }
    printf("%.4f %.4f %d\n", median(ipc, kept), median(server, kept), kept);
    return 0;
}
