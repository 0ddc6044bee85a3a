/* CPlant: a discrete integrator y(k+1) = y(k) + b*u(k), the FMI call-overhead peer of EpaPlant
 * (same causal layout: input u [V], output y [m]). Real vrs: 0 u, 1 y, 2 b, 3 y0, 4 Ts;
 * Integer vr 0: n_steps (output, samples taken). */
#define MODEL_GUID "{c0a1e5b0-0001-4c1a-9e00-000000000001}"
#define N_REAL 5
#define N_REAL_INPUTS 1 /* reals 0.. are the inputs */
#define N_INT 1
#define N_BOOL 0
#define STEP_COUNTER_VR 0
#include "cs_glue.h"

enum { U, Y, B, Y0, TS };

static void model_defaults(ModelData *d) {
    memset(d, 0, sizeof(*d));
    d->real[B] = 0.5;
    d->real[Y0] = 0.0;
    d->real[TS] = 0.01;
}

static int model_exit_init(Instance *c) {
    if (!(c->d.real[TS] > 0.0)) {
        LOG_ERROR(c, "Ts must be > 0, got %g", c->d.real[TS]);
        return 1;
    }
    c->d.real[Y] = c->d.real[Y0];
    return 0;
}

static void model_outputs(ModelData *d) { (void)d; /* y is the state: no feedthrough */ }

static void model_sample(ModelData *d, double ts) {
    (void)ts;
    d->real[Y] += d->real[B] * d->real[U];
}

static double model_ts(const ModelData *d) { return d->real[TS]; }
