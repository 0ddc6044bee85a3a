/* CController: a proportional controller u = Kp (r - y), the FMI call-overhead peer of
 * EpaController (same causal layout: inputs r, y [m], output u [V], direct feedthrough).
 * Real vrs: 0 r, 1 y, 2 u, 3 Kp, 4 u_max, 5 Ts; Integer vr 0: mode (1 = P, 2 = P clipped
 * to +-u_max); Boolean vr 0: enabled (u = 0 when false). */
#define MODEL_GUID "{c0a1e5b0-0002-4c1a-9e00-000000000002}"
#define N_REAL 6
#define N_REAL_INPUTS 2 /* reals 0.. are the inputs */
#define N_INT 1
#define N_BOOL 1
#include "cs_glue.h"

enum { R, Y, U, KP, UMAX, TS };
enum { MODE };
enum { ENABLED };

static void model_defaults(ModelData *d) {
    memset(d, 0, sizeof(*d));
    d->real[KP] = 1.0;
    d->real[UMAX] = 10.0;
    d->real[TS] = 0.01;
    d->integer[MODE] = 1;
    d->boolean[ENABLED] = fmi2True;
}

static int model_exit_init(Instance *c) {
    if (c->d.integer[MODE] != 1 && c->d.integer[MODE] != 2) {
        LOG_ERROR(c, "mode must be 1 (P) or 2 (P clipped), got %d", (int)c->d.integer[MODE]);
        return 1;
    }
    if (!(c->d.real[TS] > 0.0)) {
        LOG_ERROR(c, "Ts must be > 0, got %g", c->d.real[TS]);
        return 1;
    }
    return 0;
}

static void model_outputs(ModelData *d) {
    double u = d->boolean[ENABLED] ? d->real[KP] * (d->real[R] - d->real[Y]) : 0.0;
    if (d->integer[MODE] == 2) {
        if (u > d->real[UMAX]) u = d->real[UMAX];
        if (u < -d->real[UMAX]) u = -d->real[UMAX];
    }
    d->real[U] = u;
}

static void model_sample(ModelData *d, double ts) { (void)d; (void)ts; /* stateless */ }

static double model_ts(const ModelData *d) { return d->real[TS]; }
