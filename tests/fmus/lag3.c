/* The first-order lag of lag2.c as an FMI 3.0 FMU, co-simulation and model exchange, for
   blockc's tests.

   dy/dt = (u - y) / T, stepped exactly for an input held over the step (co-simulation), or y
   the one continuous state (model exchange). Value references: 0 u (input), 1 y (output),
   2 T (parameter, s), 3 y0 (parameter), 4 time, 5 e = u - y (an output that depends on the
   input), 6 der(y). A T that is not positive is refused at initialization, an input that is
   not a number at a step or a derivative (fmi3Error, with a log message). What this model
   does not do is in fmi3_unsupported.c and fmi3_exchange.c. */

#include <math.h>
#include <stdlib.h>

#include "fmi3Functions.h"

enum { VR_U, VR_Y, VR_T, VR_Y0, VR_TIME, VR_E, VR_DER, N_VARS };

typedef struct {
    double v[N_VARS];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Lag;

static void say(Lag *m, fmi3Status status, const char *text) {
    if (m->log) m->log(m->env, status, "log", text);
}

static Lag *new_lag(fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    Lag *m = calloc(1, sizeof(Lag));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->v[VR_U] = 1.0;
    m->v[VR_T] = 0.1;
    return m;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n,
                               const fmi3String categories[]) {
    (void)c; (void)on; (void)n; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean eventMode, fmi3Boolean earlyReturn,
    const fmi3ValueReference required[], size_t nRequired, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)eventMode;
    (void)earlyReturn; (void)required; (void)nRequired; (void)update;
    return new_lag(env, log);
}

fmi3Instance fmi3InstantiateModelExchange(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    return new_lag(env, log);
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined,
                                       fmi3Float64 stop) {
    (void)c; (void)tolDefined; (void)tol; (void)start; (void)stopDefined; (void)stop;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Lag *m = c;
    if (!(m->v[VR_T] > 0.0)) {
        say(m, fmi3Error, "T must be positive");
        return fmi3Error;
    }
    m->v[VR_Y] = m->v[VR_Y0];
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t nValues) {
    Lag *m = c;
    if (nValues != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARS) return fmi3Error;
        values[i] = vr[i] == VR_E ? m->v[VR_U] - m->v[VR_Y]
                  : vr[i] == VR_DER ? (m->v[VR_U] - m->v[VR_Y]) / m->v[VR_T] : m->v[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    Lag *m = c;
    if (nValues != nvr) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_VARS || vr[i] == VR_Y || vr[i] >= VR_TIME) return fmi3Error;
        m->v[vr[i]] = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    Lag *m = c;
    (void)noPrior;
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = t;
    if (!(h > 0.0)) {
        say(m, fmi3Error, "the step must be positive");
        return fmi3Error;
    }
    double u = m->v[VR_U];
    if (isnan(u)) {
        say(m, fmi3Error, "the input u is not a number");
        return fmi3Error;
    }
    m->v[VR_Y] = u + (m->v[VR_Y] - u) * exp(-h / m->v[VR_T]);
    *lastSuccessfulTime = t + h;
    return fmi3OK;
}

/* ---- model exchange: y the state, no events */

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { ((Lag *)c)->v[VR_TIME] = t; return fmi3OK; }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    if (nx != 1) return fmi3Error;
    ((Lag *)c)->v[VR_Y] = x[0];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    if (nx != 1) return fmi3Error;
    x[0] = ((Lag *)c)->v[VR_Y];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    Lag *m = c;
    if (nx != 1) return fmi3Error;
    if (isnan(m->v[VR_U])) {
        say(m, fmi3Error, "the input u is not a number");
        return fmi3Error;
    }
    dx[0] = (m->v[VR_U] - m->v[VR_Y]) / m->v[VR_T];
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 1;
    return fmi3OK;
}
