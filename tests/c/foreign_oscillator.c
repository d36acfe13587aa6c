/* A small FMI 2.0 Co-Simulation unit written without railcosim's runtime, as a foreign unit from another tool
 * would be: a mass on a spring and damper to the ground.
 *
 *   MASS (default):  m x'' = -k x - c x' + F_in                 inputs F_in; outputs x, v
 *   COUPLER:         m x'' = -k x - c x' - kc (x - x_in) - cc (v - v_in)
 *                    F_out = kc (x - x_in) + cc (v - v_in)     inputs x_in, v_in; outputs x, v, F_out
 *
 * Value references (Real): 0 x, 1 v, 2 m, 3 k, 4 c, 5 x0, 6 F_in | x_in, 7 v_in, 8 kc, 9 cc, 10 F_out.
 * Integrates with RK4, 20 sub-steps a communication step, inputs held constant. */
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define NV 11

typedef struct {
    double r[NV];
    double time;
    int initialized;
    fmi2CallbackFunctions cb;
} Osc;

static void rhs(const Osc *o, const double *s, double *ds) {
    double x = s[0], v = s[1], m = o->r[2], k = o->r[3], c = o->r[4];
#ifdef COUPLER
    double f = -k * x - c * v - o->r[8] * (x - o->r[6]) - o->r[9] * (v - o->r[7]);
#else
    double f = -k * x - c * v + o->r[6];
#endif
    ds[0] = v;
    ds[1] = f / m;
}

static void outputs(Osc *o) {
#ifdef COUPLER
    o->r[10] = o->r[8] * (o->r[0] - o->r[6]) + o->r[9] * (o->r[1] - o->r[7]);
#endif
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)name; (void)guid; (void)res; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !cb) return NULL;
    Osc *o = (Osc *)calloc(1, sizeof(Osc));
    if (!o) return NULL;
    o->cb = *cb;
    o->r[2] = 1.0;
    o->r[3] = 1.0;
    return o;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd,
                               fmi2Real t1) {
    (void)td; (void)tol; (void)sd; (void)t1;
    ((Osc *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Osc *o = (Osc *)c;
    o->r[0] = o->r[5];
    o->r[1] = 0.0;
    o->initialized = 1;
    outputs(o);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Osc *o = (Osc *)c;
    if (!o->initialized) { /* initialization mode: the state is the start value */
        o->r[0] = o->r[5];
        outputs(o);
    }
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi2Error;
        value[i] = o->r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Osc *o = (Osc *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NV) return fmi2Error;
        o->r[vr[i]] = value[i];
    }
    if (o->initialized) outputs(o);
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet) {
    Osc *o = (Osc *)c;
    (void)t; (void)noSet;
    double s[2] = {o->r[0], o->r[1]}, k1[2], k2[2], k3[2], k4[2], tmp[2];
    const int n = 20;
    double dt = h / n;
    for (int i = 0; i < n; i++) {
        rhs(o, s, k1);
        for (int j = 0; j < 2; j++) tmp[j] = s[j] + 0.5 * dt * k1[j];
        rhs(o, tmp, k2);
        for (int j = 0; j < 2; j++) tmp[j] = s[j] + 0.5 * dt * k2[j];
        rhs(o, tmp, k3);
        for (int j = 0; j < 2; j++) tmp[j] = s[j] + dt * k3[j];
        rhs(o, tmp, k4);
        for (int j = 0; j < 2; j++) s[j] += dt / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    }
    o->r[0] = s[0];
    o->r[1] = s[1];
    o->time += h;
    outputs(o);
    return fmi2OK;
}

#include "fmi2_unsupported.h" /* the calls this small unit does not offer */
