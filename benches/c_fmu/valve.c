/* CValve: a proportional valve's spool as a continuous first-order lag, tau du/dt = u_cmd - u,
 * solved exactly over an internal step h with the command held: a stand-in for a vendor valve
 * FMU between EpaController and EpaPlant (its own toolchain, its own step, no feedthrough:
 * the output is a state). Real vrs: 0 u_cmd, 1 u, 2 tau, 3 h. tau = 0 passes the held command
 * on at the next internal step. */
#define MODEL_GUID "{c0a1e5b0-0003-4c1a-9e00-000000000003}"
#define N_REAL 4
#define N_REAL_INPUTS 1 /* reals 0.. are the inputs */
#define N_INT 0
#define N_BOOL 0
#include "cs_glue.h"

enum { U_CMD, U, TAU, H };

static void model_defaults(ModelData *d) {
    memset(d, 0, sizeof(*d));
    d->real[TAU] = 0.005;
    d->real[H] = 0.001;
}

static int model_exit_init(Instance *c) {
    if (!(c->d.real[TAU] >= 0.0)) {
        LOG_ERROR(c, "tau must be >= 0, got %g", c->d.real[TAU]);
        return 1;
    }
    if (!(c->d.real[H] > 0.0)) {
        LOG_ERROR(c, "h must be > 0, got %g", c->d.real[H]);
        return 1;
    }
    c->d.real[U] = 0.0; /* the spool starts centred */
    return 0;
}

static void model_outputs(ModelData *d) { (void)d; /* u is the state: no feedthrough */ }

static void model_sample(ModelData *d, double h) {
    double decay = d->real[TAU] > 0.0 ? exp(-h / d->real[TAU]) : 0.0;
    d->real[U] = d->real[U_CMD] + (d->real[U] - d->real[U_CMD]) * decay;
}

static double model_ts(const ModelData *d) { return d->real[H]; }
