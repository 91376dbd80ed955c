/* The gearbox of gear2.c as an FMI 3.0 FMU, co-simulation and model exchange, for blockc's
   tests: Int32 and Boolean variables beside Float64 ones, model exchange without states.

   w_out = w_in / ratio(gear) while the clutch is closed (or direct) and 1 <= gear <= n_gears,
   else 0, ratio(g) = r1 * q^(g - 1); engaged says whether it drives; gear_seen is the gear
   clipped to [0, n_gears]. Value references: Float64 0 w_in, 1 w_out, 2 r1, 3 q; Int32 4 gear,
   5 gear_seen, 6 n_gears; Boolean 7 clutch, 8 engaged, 9 direct; 10 time. What it does not
   do is in fmi3_unsupported.c and fmi3_exchange.c. */

#include <math.h>
#include <stdlib.h>

#include "fmi3Functions.h"

enum { R_WIN, R_WOUT, R_R1, R_Q, I_GEAR, I_SEEN, I_NGEARS, B_CLUTCH, B_ENGAGED, B_DIRECT,
       VR_TIME };

typedef struct {
    double r[4];
    int i[3];
    int b[3];
    int cosimulation;
    int continuous_time;  /* model exchange: in continuous-time mode */
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Gear;

static void say(Gear *m, fmi3Status status, const char *text) {
    if (m->log) m->log(m->env, status, "log", text);
}

static void compute(Gear *m) {
    int g = m->i[I_GEAR - 4], n = m->i[I_NGEARS - 4];
    int drives = (m->b[B_CLUTCH - 7] || m->b[B_DIRECT - 7]) && g >= 1 && g <= n;
    m->r[R_WOUT] = drives ? m->r[R_WIN] / (m->r[R_R1] * pow(m->r[R_Q], g - 1)) : 0.0;
    m->b[B_ENGAGED - 7] = drives;
    m->i[I_SEEN - 4] = g < 0 ? 0 : g > n ? n : g;
}

static void refresh(Gear *m) { if (!m->cosimulation) compute(m); }

static Gear *new_gear(fmi3InstanceEnvironment env, fmi3LogMessageCallback log, int cosim) {
    Gear *m = calloc(1, sizeof(Gear));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->cosimulation = cosim;
    m->r[R_R1] = 3.5;
    m->r[R_Q] = 0.7;
    m->i[I_NGEARS - 4] = 5;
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
    return new_gear(env, log, 1);
}

fmi3Instance fmi3InstantiateModelExchange(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging;
    return new_gear(env, log, 0);
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined,
                                       fmi3Float64 stop) {
    (void)c; (void)tolDefined; (void)tol; (void)start; (void)stopDefined; (void)stop;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) {
    Gear *m = c;
    if (m->i[I_NGEARS - 4] < 1) {
        say(m, fmi3Error, "n_gears must be at least 1");
        return fmi3Error;
    }
    compute(m);
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 v[], size_t nv) {
    Gear *m = c;
    if (nv != nvr) return fmi3Error;
    refresh(m);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] > R_Q) return fmi3Error;
        v[k] = m->r[vr[k]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 v[], size_t nv) {
    Gear *m = c;
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] > R_Q || vr[k] == R_WOUT) return fmi3Error;
        m->r[vr[k]] = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 v[], size_t nv) {
    Gear *m = c;
    if (nv != nvr) return fmi3Error;
    refresh(m);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] < I_GEAR || vr[k] > I_NGEARS) return fmi3Error;
        v[k] = m->i[vr[k] - I_GEAR];
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 v[], size_t nv) {
    Gear *m = c;
    if (m->continuous_time) {
        say(m, fmi3Error, "a discrete input set in continuous-time mode");
        return fmi3Error;
    }
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] < I_GEAR || vr[k] > I_NGEARS || vr[k] == I_SEEN) return fmi3Error;
        m->i[vr[k] - I_GEAR] = v[k];
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean v[], size_t nv) {
    Gear *m = c;
    if (nv != nvr) return fmi3Error;
    refresh(m);
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] < B_CLUTCH || vr[k] > B_DIRECT) return fmi3Error;
        v[k] = m->b[vr[k] - B_CLUTCH] ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean v[], size_t nv) {
    Gear *m = c;
    if (m->continuous_time) {
        say(m, fmi3Error, "a discrete input set in continuous-time mode");
        return fmi3Error;
    }
    if (nv != nvr) return fmi3Error;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] < B_CLUTCH || vr[k] > B_DIRECT || vr[k] == B_ENGAGED) return fmi3Error;
        m->b[vr[k] - B_CLUTCH] = v[k] ? 1 : 0;
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noPrior,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    (void)noPrior;
    compute(c);
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    *lastSuccessfulTime = t + h;
    return fmi3OK;
}

/* ---- model exchange: no states, no events */

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)c; (void)t; return fmi3OK; }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t nx) {
    (void)c; (void)x;
    return nx ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    (void)c; (void)x;
    return nx ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t nx) {
    (void)c; (void)dx;
    return nx ? fmi3Error : fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 0;
    return fmi3OK;
}

/* the modes, which decide when a discrete input may be set (event mode and initialization,
   never continuous-time mode: the standard's rule, enforced) */
fmi3Status fmi3EnterEventMode(fmi3Instance c) { ((Gear *)c)->continuous_time = 0; return fmi3OK; }

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) {
    ((Gear *)c)->continuous_time = 1;
    return fmi3OK;
}
