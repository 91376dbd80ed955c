/* A mass-spring-damper as an FMI 2.0 FMU, co-simulation and model exchange, for blockc's
   tests: two states, two outputs, parameters.

   x' = v, v' = (f - c v - k x) / m. Co-simulation holds the force f over a step and integrates
   it by ten steps of the classical Runge-Kutta method within it; model exchange gives x and v
   as its states. Value references: 0 f (input), 1 x, 2 v (outputs, the states), 3 k, 4 c,
   5 m, 6 x0 (parameters), 7 der(x), 8 der(v). A mass that is not positive is refused at
   initialization, a step with h <= 0 or a force that is not a number too. The functions it
   does not implement are in fmi2_unsupported.c and fmi2_exchange.c. */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_F, VR_X, VR_V, VR_K, VR_C, VR_M, VR_X0, VR_DX, VR_DV, N_VARS };

typedef struct {
    double v[N_VARS];
    double time;
    fmi2CallbackFunctions cb;
    fmi2String name;
    int initialized;
} Osc;

static void say(Osc *m, fmi2Status status, const char *text) {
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
    Osc *m = calloc(1, sizeof(Osc));
    if (!m) return NULL;
    m->cb = *cb;
    m->name = name;
    m->v[VR_K] = 40.0;
    m->v[VR_C] = 0.5;
    m->v[VR_M] = 1.0;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Osc *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Osc *m = c;
    if (!(m->v[VR_M] > 0.0)) {
        say(m, fmi2Error, "m must be positive");
        return fmi2Error;
    }
    m->v[VR_X] = m->v[VR_X0];
    m->v[VR_V] = 0.0;
    m->initialized = 1;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

static double acceleration(const Osc *m) {
    return (m->v[VR_F] - m->v[VR_C] * m->v[VR_V] - m->v[VR_K] * m->v[VR_X]) / m->v[VR_M];
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Osc *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return fmi2Error;
        value[i] = vr[i] == VR_DX ? m->v[VR_V] : vr[i] == VR_DV ? acceleration(m)
                 : m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Osc *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= VR_DX || vr[i] == VR_X || vr[i] == VR_V) return fmi2Error;
        m->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    Osc *m = c;
    (void)noPrior;
    if (!(h > 0.0)) {
        say(m, fmi2Error, "the step must be positive");
        return fmi2Error;
    }
    double f = m->v[VR_F], k = m->v[VR_K], damping = m->v[VR_C], mass = m->v[VR_M];
    if (isnan(f)) {
        say(m, fmi2Error, "the force f is not a number");
        return fmi2Error;
    }
    double x = m->v[VR_X], v = m->v[VR_V], dt = h / 10.0;
    for (int i = 0; i < 10; i++) {
        double k1x = v, k1v = (f - damping * v - k * x) / mass;
        double x2 = x + 0.5 * dt * k1x, v2 = v + 0.5 * dt * k1v;
        double k2x = v2, k2v = (f - damping * v2 - k * x2) / mass;
        double x3 = x + 0.5 * dt * k2x, v3 = v + 0.5 * dt * k2v;
        double k3x = v3, k3v = (f - damping * v3 - k * x3) / mass;
        double x4 = x + dt * k3x, v4 = v + dt * k3v;
        double k4x = v4, k4v = (f - damping * v4 - k * x4) / mass;
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    m->v[VR_X] = x;
    m->v[VR_V] = v;
    m->time = t + h;
    return fmi2OK;
}

/* ---- model exchange: x and v the states, no events */

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Osc *)c)->time = t; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Osc *m = c;
    if (nx != 2) return fmi2Error;
    m->v[VR_X] = x[0];
    m->v[VR_V] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Osc *m = c;
    if (nx != 2) return fmi2Error;
    x[0] = m->v[VR_X];
    x[1] = m->v[VR_V];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Osc *m = c;
    if (nx != 2) return fmi2Error;
    if (isnan(m->v[VR_F])) {
        say(m, fmi2Error, "the force f is not a number");
        return fmi2Error;
    }
    dx[0] = m->v[VR_V];
    dx[1] = acceleration(m);
    return fmi2OK;
}
