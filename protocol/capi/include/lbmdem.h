/* lbmdem.h: couple a DEM code written in C, C++ or Fortran to lbm-server.
 *
 * The library (liblbmdem_c.so, built by `cargo build --release -p lbmdem-capi`, in
 * target/release/) starts `lbm-server serve`, opens a session over shared memory and
 * exchanges grain states for capillary forces and torques: the same session, checks and
 * error texts as the Python module that couples YADE and LAMMPS. docs/protocol.md,
 * "Coupling your own DEM code", walks through examples/fixed_pair.c.
 *
 * Conventions:
 *  - SI units everywhere: m, s, kg, N, N m, rad/s.
 *  - Arrays are flat, in the order of the ids given to lbmdem_open:
 *    positions[3 * i + a] is axis a (x, y, z) of grain i.
 *  - States are those at the start of the interval [time_s, time_s + advance_s]; the loads
 *    returned are the fluid's at its end, to be applied over the DEM's next interval (one
 *    interval of lag, explicit coupling). Apply them unchanged until the next exchange.
 *  - Forces act on the grain, torques are about its centre; a water bridge between two
 *    grains pulls each towards the other.
 *  - Functions that can fail return 0 (or a non-NULL handle) and -1 (NULL) on failure;
 *    lbmdem_last_error() then says what and where. A failed exchange (a refused request,
 *    a dead or stalled server, a blow-up in the fluid) closes the session: call
 *    lbmdem_close.
 *  - The server is started with this process as its parent and exits when it dies.
 *  - Not thread-safe per session: one thread drives a session.
 */
#ifndef LBMDEM_H
#define LBMDEM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Protocol version of this header (lbmdem_protocol_version() says the library's). */
#define LBMDEM_PROTOCOL_VERSION 5u

/* Request flags for lbmdem_exchange (protocol/src/wire.rs). */
#define LBMDEM_FLAG_DIAGNOSTICS 1u /* reductions and guards on this exchange */
#define LBMDEM_FLAG_FRAME 2u       /* a VTK frame of the fields in out_dir */
#define LBMDEM_FLAG_ANALYSIS 4u    /* saturation, suction, clusters, bubbles (reads the fields back) */
#define LBMDEM_FLAG_CHECKPOINT 8u  /* the whole fluid state to out_dir/checkpoint.lbm */

typedef struct lbmdem_session lbmdem_session;

typedef struct lbmdem_options {
    uint64_t size;           /* sizeof(lbmdem_options); set by lbmdem_options_init */
    const char *server;      /* lbm-server executable; NULL: $LBMDEM_SERVER, else PATH */
    const char *session;     /* session id (1-64 of A-Z a-z 0-9 - _); NULL: a fresh one */
    const char *client;      /* who is calling, for the server's log; NULL: "liblbmdem_c" */
    const char *out_dir;     /* server outputs and server.log; NULL: none, log in /tmp */
    const char *scene_dir;   /* relative paths of the scene; NULL: the scene file's folder */
    const char *log_path;    /* the server's log; NULL: out_dir/server.log or a temp file */
    const char *backend;     /* "auto", "cpu" or "gpu"; NULL: auto */
    const char *resume;      /* a checkpoint.lbm to continue from; NULL: none */
    double start_time_s;     /* DEM time at which the fluid starts */
    double origin_m[3];      /* DEM position of the fluid box's lower corner */
    double hello_timeout_s;  /* longest wait for the server to accept (default 300) */
    double step_timeout_s;   /* longest wait for one reply; 0: none (default) */
} lbmdem_options;

/* The reply header of one exchange: the wire type ReplyHeader, byte for byte
 * (docs/protocol.md gives each field's meaning and offset). */
typedef struct lbmdem_reply {
    uint64_t session_key;
    uint64_t sequence;
    uint32_t status;            /* 0 ok (an error reply makes lbmdem_exchange fail) */
    uint32_t diagnostics_fresh;
    uint64_t lbm_steps_total;
    uint64_t lbm_steps;
    double fluid_time_s;        /* within dt/2 of time_s + advance_s */
    double water_volume_m3;
    double water_change_rel;
    double max_mach;
    double server_wall_s;
    double shift_pending_lu;
    double water_shifted_m3;
    uint64_t analysis_fresh;    /* 1 when LBMDEM_FLAG_ANALYSIS was set on this exchange */
    uint64_t analysis_step;
    double saturation;
    double suction_pa;          /* paper eq. 10; NaN without bulk air */
    double air_pressure_pa;
    uint64_t water_clusters;
    uint64_t air_bubbles;
    double largest_cluster_share;
    double unresolved_share;
    double interface_area_m2;
    double interface_motion_m;
    double motion_interval_s;
    double kinetic_energy_j;
    double pressure_spread_pa;
    double water_volume_sharp_m3; /* water inside phi = 1/2; water_volume_m3 is the sum of phi */
    char message[512];
} lbmdem_reply;

/* Fill *options with the defaults. */
void lbmdem_options_init(lbmdem_options *options);

/* Start lbm-server and open a session with n grains. scene: the fluid scene as TOML text
 * (docs/scenes.md, without grains) or the path of a .toml file. ids and radii: n values;
 * positions: 3 n. materials (n, index into the scene's [[materials]]), velocities and
 * angular_velocities (3 n) may be NULL (zero). options may be NULL (the defaults).
 * Returns NULL on failure (a refused scene: lbmdem_last_error() gives the server's reason). */
lbmdem_session *lbmdem_open(const char *scene, size_t n, const uint64_t *ids, const double *radii,
                            const uint32_t *materials, const double *positions, const double *velocities,
                            const double *angular_velocities, const lbmdem_options *options);

/* One exchange: the states at DEM time time_s, for an interval of advance_s seconds.
 * Writes 3 n forces (N) and torques (N m) and, unless reply is NULL, the reply header.
 * flags: LBMDEM_FLAG_* bits. shift_lu: queue an interface shift (lattice units, paper
 * eqs. 8-9): negative evaporates, positive condenses, 0 none. dem_iteration: for logs. */
int lbmdem_exchange(lbmdem_session *session, double time_s, double advance_s, const double *positions,
                    const double *velocities, const double *angular_velocities, uint32_t flags, double shift_lu,
                    uint64_t dem_iteration, double *forces, double *torques, lbmdem_reply *reply);

/* Goodbye, wait up to 10 s for the server to exit (then kill it), free the handle. */
void lbmdem_close(lbmdem_session *session);

/* What the last failed call on this thread said ("" after a success). */
const char *lbmdem_last_error(void);

uint32_t lbmdem_protocol_version(void);
size_t lbmdem_reply_size(void); /* sizeof(lbmdem_reply) in the library: 728 */

double lbmdem_dx(const lbmdem_session *session);             /* lattice spacing (m) */
double lbmdem_dt(const lbmdem_session *session);             /* LBM time step (s) */
double lbmdem_water_density(const lbmdem_session *session);  /* kg/m^3 */
double lbmdem_water_viscosity(const lbmdem_session *session); /* kinematic, m^2/s */
int lbmdem_lattice(const lbmdem_session *session, uint64_t out[3]); /* nodes per axis */
int lbmdem_is_open(const lbmdem_session *session);           /* 0 after a failure */
const char *lbmdem_session_id(const lbmdem_session *session);
const char *lbmdem_log_path(const lbmdem_session *session);
uint32_t lbmdem_server_pid(const lbmdem_session *session);

#ifdef __cplusplus
}
#endif

#endif /* LBMDEM_H */
