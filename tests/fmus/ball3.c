/* The bouncing ball of ball2.c as an FMI 3.0 model-exchange FMU, for blockc's tests: a state
   event, a time event, and a wish to end the simulation.

   dh/dt = v, dv/dt = -g; its event indicator is h: when h is no longer above the floor while
   the ball falls, it bounces (h = 0, v = -e v); at t = t_kick it is kicked (v = v + kick); at
   t = t_end it asks the simulation to end. Value references: 0 h, 2 v (outputs, the states),
   1 der(h), 3 der(v), 4 g, 5 e, 6 h0, 7 v0, 8 t_kick, 9 kick, 10 t_end (parameters), 11 time.
   What it does not do is in fmi3_unsupported.c and fmi3_exchange.c. */

#include <math.h>
#include <stdlib.h>

#include "fmi3Functions.h"

enum { VR_H, VR_DH, VR_V, VR_DV, VR_G, VR_E, VR_H0, VR_V0, VR_TKICK, VR_KICK, VR_TEND, VR_TIME,
       N_VARS };

typedef struct {
    double v[N_VARS];
    int kicked;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Ball;

static void say(Ball *m, fmi3Status status, const char *text) {
    if (m->log) m->log(m->env, status, "log", text);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateModelExchange(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    Ball *m = calloc(1, sizeof(Ball));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->v[VR_G] = 9.81;
    m->v[VR_E] = 0.8;
    m->v[VR_H0] = 1.0;
    m->v[VR_TKICK] = 0.75;
    m->v[VR_KICK] = 3.0;
    m->v[VR_TEND] = 1e9;
    return m;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined,
                                       fmi3Float64 stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Ball *)c)->v[VR_TIME] = start;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Ball *m = c;
    if (!(m->v[VR_G] >= 0.0)) {
        say(m, fmi3Error, "g must not be negative");
        return fmi3Error;
    }
    m->v[VR_H] = m->v[VR_H0];
    m->v[VR_V] = m->v[VR_V0];
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Ball *m = c;
    if (nValues != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARS) return fmi3Error;
        values[i] = vr[i] == VR_DH ? m->v[VR_V] : vr[i] == VR_DV ? -m->v[VR_G] : m->v[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Ball *m = c;
    if (nValues != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= VR_TIME || vr[i] < VR_G) return fmi3Error;
        m->v[vr[i]] = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { ((Ball *)c)->v[VR_TIME] = t; return fmi3OK; }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    Ball *m = c;
    if (nx != 2) return fmi3Error;
    m->v[VR_H] = x[0];
    m->v[VR_V] = x[1];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    Ball *m = c;
    if (nx != 2) return fmi3Error;
    x[0] = m->v[VR_H];
    x[1] = m->v[VR_V];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    Ball *m = c;
    if (nx != 2) return fmi3Error;
    dx[0] = m->v[VR_V];
    dx[1] = -m->v[VR_G];
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    if (nz != 1) return fmi3Error;
    z[0] = ((Ball *)c)->v[VR_H];
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 1;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 2;
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *update, fmi3Boolean *terminate,
                                    fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
                                    fmi3Boolean *timeDefined, fmi3Float64 *nextTime) {
    Ball *m = c;
    *update = *terminate = *nominalsChanged = *valuesChanged = fmi3False;
    if (m->v[VR_H] <= 0.0 && m->v[VR_V] < 0.0) {  /* the bounce */
        m->v[VR_H] = 0.0;
        m->v[VR_V] = -m->v[VR_E] * m->v[VR_V];
        *valuesChanged = fmi3True;
    }
    if (!m->kicked && m->v[VR_TIME] >= m->v[VR_TKICK]) {
        m->v[VR_V] += m->v[VR_KICK];
        m->kicked = 1;
        *valuesChanged = fmi3True;
    }
    if (m->v[VR_TIME] >= m->v[VR_TEND]) {
        say(m, fmi3OK, "the ball's time is up");
        *terminate = fmi3True;
    }
    *timeDefined = fmi3True;
    *nextTime = m->kicked ? m->v[VR_TEND] : fmin(m->v[VR_TKICK], m->v[VR_TEND]);
    return fmi3OK;
}
