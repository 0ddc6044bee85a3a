/* Minimal FMI 2.0 Co-Simulation glue shared by the C test FMUs (CPlant, CController, CValve).
 *
 * A model file defines MODEL_GUID, N_REAL, N_REAL_INPUTS, N_INT, N_BOOL, includes this header,
 * then implements the model hooks declared below. Variables live in one array per type,
 * indexed by value reference. The first N_REAL_INPUTS reals are the inputs, the only variables
 * settable after initialization (the models have no Integer or Boolean inputs). This is a test
 * and benchmark peer for the Rust importer: it checks GUID, state machine, value references,
 * NaN inputs and the step size, and reports misuse as fmi2Error with a printf-style logger
 * message (format + varargs), the way most exporters do. It keeps the callbacks *pointer*
 * (allowed by FMI 2.0), so an importer that passes a short-lived struct would be caught.
 * Written from the standard headers only. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef enum { ST_INSTANTIATED, ST_INIT, ST_STEP, ST_TERMINATED, ST_ERROR } RunState;

typedef struct {
    fmi2Real real[N_REAL];
    fmi2Integer integer[N_INT + 1];
    fmi2Boolean boolean[N_BOOL + 1];
    fmi2Real time;
    long n_steps;
} ModelData;

typedef struct {
    ModelData d;
    RunState state;
    int logging_on;
    int outputs_dirty;
    char *name;
    const fmi2CallbackFunctions *cb; /* kept as a pointer on purpose (see above) */
} Instance;

/* model hooks */
static void model_defaults(ModelData *d);
static int model_exit_init(Instance *c);          /* 0 ok, else error already logged */
static void model_outputs(ModelData *d);          /* outputs from inputs and state (feedthrough) */
static void model_sample(ModelData *d, double ts); /* advance one period */
static double model_ts(const ModelData *d);

#define LOG_ERROR(c, ...) \
    do { if ((c)->cb && (c)->cb->logger) (c)->cb->logger((c)->cb->componentEnvironment, (c)->name, fmi2Error, "logStatusError", __VA_ARGS__); } while (0)

static int bad_state(Instance *c, const char *fn, int allowed_mask) {
    if (!c) return 1;
    if ((1 << c->state) & allowed_mask) return 0;
    LOG_ERROR(c, "%s: not allowed in state %d", fn, (int)c->state);
    return 1;
}
#define M_INST (1 << ST_INSTANTIATED)
#define M_INIT (1 << ST_INIT)
#define M_STEP (1 << ST_STEP)
#define M_TERM (1 << ST_TERMINATED)
#define FIXED_AFTER_INIT "%s: vr %u is not an input; only inputs can be set after fmi2ExitInitializationMode"
#define M_ANY (M_INST | M_INIT | M_STEP | M_TERM | (1 << ST_ERROR))

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
#if defined(FATAL_AT_STEP) && defined(FREE_MARKER)
/* Test builds: set at the first fmi2Fatal; a later fmi2GetVersion is logged to the marker file. */
static int fatal_returned = 0;
const char *fmi2GetVersion(void) {
    if (fatal_returned) {
        FILE *marker = fopen(FREE_MARKER, "a");
        if (marker) { fputs("fmi2GetVersion after fmi2Fatal\n", marker); fclose(marker); }
    }
    return fmi2Version;
}
#else
const char *fmi2GetVersion(void) { return fmi2Version; }
#endif

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)n; (void)cat;
    if (!c) return fmi2Error;
    ((Instance *)c)->logging_on = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)resources; (void)visible;
    if (!cb || !cb->logger || !name || !name[0]) return NULL;
    if (type != fmi2CoSimulation) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError", "only Co-Simulation is supported");
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                   "wrong GUID \"%s\", expected \"%s\"", guid ? guid : "(null)", MODEL_GUID);
        return NULL;
    }
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->name = strdup(name);
    c->cb = cb;
    c->logging_on = logging_on;
    c->state = ST_INSTANTIATED;
    c->outputs_dirty = 1;
    model_defaults(&c->d);
    return c;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *i = (Instance *)c;
    if (!i) return;
#ifdef FREE_MARKER
    /* Test builds: append the instance's name to a file, so a test sees which were freed. */
    FILE *marker = fopen(FREE_MARKER, "a");
    if (marker) { fprintf(marker, "%s\n", i->name); fclose(marker); }
#endif
    free(i->name);
    free(i);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_def, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_def, fmi2Real stop) {
    (void)tol_def; (void)tol; (void)stop_def; (void)stop;
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2SetupExperiment", M_INST)) return fmi2Error;
    i->d.time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2EnterInitializationMode", M_INST)) return fmi2Error;
    i->state = ST_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2ExitInitializationMode", M_INIT)) return fmi2Error;
    if (model_exit_init(i) != 0) { i->state = ST_ERROR; return fmi2Error; }
    i->outputs_dirty = 1;
    i->state = ST_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2Terminate", M_STEP)) return fmi2Error;
    i->state = ST_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2Reset", M_ANY)) return fmi2Error;
    model_defaults(&i->d);
    i->state = ST_INSTANTIATED;
    i->outputs_dirty = 1;
    return fmi2OK;
}

#define CHECK_VR(i, fn, vr, n)                                                   \
    if ((long)(vr) >= (long)(n)) {                                               \
        LOG_ERROR(i, "%s: unknown value reference %u", fn, (unsigned)(vr));      \
        return fmi2Error;                                                        \
    }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2GetReal", M_INIT | M_STEP | M_TERM | M_INST)) return fmi2Error;
    if (i->outputs_dirty) { model_outputs(&i->d); i->outputs_dirty = 0; }
    for (size_t k = 0; k < nvr; k++) {
        CHECK_VR(i, "fmi2GetReal", vr[k], N_REAL);
        value[k] = i->d.real[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2SetReal", M_INST | M_INIT | M_STEP)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        CHECK_VR(i, "fmi2SetReal", vr[k], N_REAL);
        if (i->state == ST_STEP && vr[k] >= N_REAL_INPUTS) {
            LOG_ERROR(i, FIXED_AFTER_INIT, "fmi2SetReal", (unsigned)vr[k]);
            return fmi2Error;
        }
        if (!isfinite(value[k])) {
            LOG_ERROR(i, "fmi2SetReal: value of vr %u is not finite (%g)", (unsigned)vr[k], value[k]);
            return fmi2Error;
        }
        i->d.real[vr[k]] = value[k];
    }
    i->outputs_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2GetInteger", M_ANY)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        CHECK_VR(i, "fmi2GetInteger", vr[k], N_INT);
        value[k] = i->d.integer[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2SetInteger", M_INST | M_INIT | M_STEP)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        CHECK_VR(i, "fmi2SetInteger", vr[k], N_INT);
        if (i->state == ST_STEP) {
            LOG_ERROR(i, FIXED_AFTER_INIT, "fmi2SetInteger", (unsigned)vr[k]);
            return fmi2Error;
        }
        i->d.integer[vr[k]] = value[k];
    }
    i->outputs_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2GetBoolean", M_ANY)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        CHECK_VR(i, "fmi2GetBoolean", vr[k], N_BOOL);
        value[k] = i->d.boolean[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2SetBoolean", M_INST | M_INIT | M_STEP)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        CHECK_VR(i, "fmi2SetBoolean", vr[k], N_BOOL);
        if (i->state == ST_STEP) {
            LOG_ERROR(i, FIXED_AFTER_INIT, "fmi2SetBoolean", (unsigned)vr[k]);
            return fmi2Error;
        }
        i->d.boolean[vr[k]] = value[k] ? fmi2True : fmi2False;
    }
    i->outputs_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr; (void)value;
    Instance *i = (Instance *)c;
    if (!i) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    LOG_ERROR(i, "fmi2GetString: this FMU has no String variables");
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr; (void)value;
    Instance *i = (Instance *)c;
    if (!i) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    LOG_ERROR(i, "fmi2SetString: this FMU has no String variables");
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *i = (Instance *)c;
    if (!i || !s) return fmi2Error;
    if (!*s) *s = malloc(sizeof(ModelData));
    if (!*s) return fmi2Error;
    memcpy(*s, &i->d, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Instance *i = (Instance *)c;
    if (!i || !s) return fmi2Error;
    memcpy(&i->d, s, sizeof(ModelData));
    i->outputs_dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    if (!c || !s) return fmi2Error;
    free(*s);
    *s = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size) {
    (void)s;
    if (!c || !size) return fmi2Error;
    *size = sizeof(ModelData);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte out[], size_t size) {
    if (!c || !s || size < sizeof(ModelData)) return fmi2Error;
    memcpy(out, s, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte in[], size_t size, fmi2FMUstate *s) {
    if (!c || !s || size != sizeof(ModelData)) return fmi2Error;
    if (!*s) *s = malloc(sizeof(ModelData));
    if (!*s) return fmi2Error;
    memcpy(*s, in, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dz[],
                                        fmi2Real du[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)du;
    Instance *i = (Instance *)c;
    if (i) LOG_ERROR(i, "fmi2GetDirectionalDerivative is not supported");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    Instance *i = (Instance *)c;
    if (i) LOG_ERROR(i, "fmi2SetRealInputDerivatives is not supported");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    Instance *i = (Instance *)c;
    if (i) LOG_ERROR(i, "fmi2GetRealOutputDerivatives is not supported");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Instance *i = (Instance *)c;
    if (bad_state(i, "fmi2DoStep", M_STEP)) return fmi2Error;
#ifdef FATAL_AT_STEP
    /* Test builds: stand in for an FMU whose computations broke (FMI 2.0's fmi2Fatal). */
    if (i->d.n_steps >= FATAL_AT_STEP) {
        LOG_ERROR(i, "fmi2DoStep: the model's memory is corrupted (a test build's fmi2Fatal)");
#ifdef FREE_MARKER
        fatal_returned = 1;
#endif
        return fmi2Fatal;
    }
#endif
    double ts = model_ts(&i->d);
    double tol = 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
    if (fabs(t - i->d.time) > tol) {
        LOG_ERROR(i, "fmi2DoStep: communication point %.17g differs from the FMU time %.17g", t, i->d.time);
        return fmi2Error;
    }
    double nf = h / ts;
    long n = nf > 0.5 && nf < 1e9 ? (long)(nf + 0.5) : 0; /* no libm call per step */
    if (n < 1 || fabs(nf - (double)n) > 1e-6) {
        LOG_ERROR(i, "fmi2DoStep: communication step size %g is not a multiple of Ts = %g", h, ts);
        return fmi2Error;
    }
    for (long k = 0; k < n; k++) {
        if (i->outputs_dirty) { model_outputs(&i->d); i->outputs_dirty = 0; }
        model_sample(&i->d, ts);
        i->outputs_dirty = 1;
    }
    i->d.time = t + h;
    i->d.n_steps += n;
#ifdef STEP_COUNTER_VR
    i->d.integer[STEP_COUNTER_VR] = (fmi2Integer)i->d.n_steps;
#endif
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    Instance *i = (Instance *)c;
    if (!i || !v || s != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = i->d.time;
    return fmi2OK;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
