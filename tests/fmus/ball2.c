/* A bouncing ball as an FMI 2.0 model-exchange FMU, for blockc's tests (tests/fmus/build.py):
   a state event, a time event, and a wish to end the simulation.

   dh/dt = v, dv/dt = -g. Its event indicator is h: when h is no longer above the floor while
   the ball falls, the ball bounces (h = 0, v = -e v). At t = t_kick (a time event) it is
   kicked upwards (v = v + kick); at t = t_end (a time event) it asks the simulation to end.
   Value references: 0 h (output, a state), 1 der(h), 2 v (output, a state), 3 der(v), 4 g,
   5 e, 6 h0, 7 v0, 8 t_kick, 9 kick, 10 t_end (parameters). The functions it does not
   implement are in fmi2_unsupported.c and fmi2_exchange.c. */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_H, VR_DH, VR_V, VR_DV, VR_G, VR_E, VR_H0, VR_V0, VR_TKICK, VR_KICK, VR_TEND, N_VARS };

typedef struct {
    double v[N_VARS];
    double time;
    int kicked;
    fmi2CallbackFunctions cb;
    fmi2String name;
} Ball;

static void say(Ball *m, fmi2Status status, const char *text) {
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
    if (type != fmi2ModelExchange) return NULL;
    Ball *m = calloc(1, sizeof(Ball));
    if (!m) return NULL;
    m->cb = *cb;
    m->name = name;
    m->v[VR_G] = 9.81;
    m->v[VR_E] = 0.8;
    m->v[VR_H0] = 1.0;
    m->v[VR_TKICK] = 0.75;
    m->v[VR_KICK] = 3.0;
    m->v[VR_TEND] = 1e9;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Ball *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Ball *m = c;
    if (!(m->v[VR_G] >= 0.0)) {
        say(m, fmi2Error, "g must not be negative");
        return fmi2Error;
    }
    m->v[VR_H] = m->v[VR_H0];
    m->v[VR_V] = m->v[VR_V0];
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Ball *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return fmi2Error;
        value[i] = vr[i] == VR_DH ? m->v[VR_V] : vr[i] == VR_DV ? -m->v[VR_G] : m->v[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[]) {
    Ball *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VARS || vr[i] < VR_G) return fmi2Error;
        m->v[vr[i]] = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { ((Ball *)c)->time = t; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Ball *m = c;
    if (nx != 2) return fmi2Error;
    m->v[VR_H] = x[0];
    m->v[VR_V] = x[1];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Ball *m = c;
    if (nx != 2) return fmi2Error;
    x[0] = m->v[VR_H];
    x[1] = m->v[VR_V];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    Ball *m = c;
    if (nx != 2) return fmi2Error;
    dx[0] = m->v[VR_V];
    dx[1] = -m->v[VR_G];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    if (nz != 1) return fmi2Error;
    z[0] = ((Ball *)c)->v[VR_H];
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    Ball *m = c;
    memset(info, 0, sizeof *info);
    if (m->v[VR_H] <= 0.0 && m->v[VR_V] < 0.0) {  /* the bounce */
        m->v[VR_H] = 0.0;
        m->v[VR_V] = -m->v[VR_E] * m->v[VR_V];
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (!m->kicked && m->time >= m->v[VR_TKICK]) {
        m->v[VR_V] += m->v[VR_KICK];
        m->kicked = 1;
        info->valuesOfContinuousStatesChanged = fmi2True;
    }
    if (m->time >= m->v[VR_TEND]) {
        say(m, fmi2OK, "the ball's time is up");
        info->terminateSimulation = fmi2True;
    }
    info->nextEventTimeDefined = fmi2True;
    info->nextEventTime = m->kicked ? m->v[VR_TEND] : fmin(m->v[VR_TKICK], m->v[VR_TEND]);
    return fmi2OK;
}
