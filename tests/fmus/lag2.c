/* A first-order lag as an FMI 2.0 FMU, co-simulation and model exchange, for blockc's tests
   (tests/fmus/build.py).

   dy/dt = (u - y) / T. Co-simulation steps it exactly for an input held over the step:
   y(t + h) = u + (y(t) - u) * exp(-h / T). Model exchange gives y as its one continuous state
   and (u - y) / T as its derivative. Value references: 0 u (input), 1 y (output, the state),
   2 T (parameter, s), 3 y0 (parameter), 4 e = u - y (an output that depends on the input: a
   direct feedthrough), 5 der(y). A negative T is refused at initialization (fmi2Error, with a
   log message), a step with h <= 0 or an input that is not a number too. The functions it
   does not implement are in fmi2_unsupported.c and fmi2_exchange.c. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_U, VR_Y, VR_T, VR_Y0, VR_E, VR_DER, N_VARS };

typedef struct {
    double v[N_VARS];
    double time;
    fmi2CallbackFunctions cb;
    fmi2String name;
    int initialized;
} Lag;

static void say(Lag *m, fmi2Status status, const char *text) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, status, "log", text);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                              fmi2Boolean logging) {
    (void)guid; (void)location; (void)visible; (void)logging;
    (void)type;
    Lag *m = calloc(1, sizeof(Lag));
    if (!m) return NULL;
    m->cb = *cb;
    m->name = name;
    m->v[VR_U] = 1.0;
    m->v[VR_T] = 0.1;
    m->v[VR_Y0] = 0.0;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Lag *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Lag *m = c;
    if (!(m->v[VR_T] > 0.0)) {
        say(m, fmi2Error, "T must be positive");
        return fmi2Error;
    }
    m->v[VR_Y] = m->v[VR_Y0];
    m->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Lag *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return fmi2Error;
        value[i] = vr[i] == VR_E ? m->v[VR_U] - m->v[VR_Y]
                 : vr[i] == VR_DER ? (m->v[VR_U] - m->v[VR_Y]) / m->v[VR_T] : m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Lag *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS || vr[i] == VR_Y || vr[i] >= VR_E) return fmi2Error;
        m->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Lag *m = c;
    (void)noPrior;
    if (!(h > 0.0)) {
        say(m, fmi2Error, "the step must be positive");
        return fmi2Error;
    }
    double u = m->v[VR_U];
    if (isnan(u)) {
        say(m, fmi2Error, "the input u is not a number");
        return fmi2Error;
    }
    m->v[VR_Y] = u + (m->v[VR_Y] - u) * exp(-h / m->v[VR_T]);
    m->time = t + h;
    return fmi2OK;
}

/* ---- model exchange: y the state, no events */

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Lag *)c)->time = t; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    if (nx != 1) return fmi2Error;
    ((Lag *)c)->v[VR_Y] = x[0];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    if (nx != 1) return fmi2Error;
    x[0] = ((Lag *)c)->v[VR_Y];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Lag *m = c;
    if (nx != 1) return fmi2Error;
    if (isnan(m->v[VR_U])) {
        say(m, fmi2Error, "the input u is not a number");
        return fmi2Error;
    }
    dx[0] = (m->v[VR_U] - m->v[VR_Y]) / m->v[VR_T];
    return fmi2OK;
}
