/* A gearbox as an FMI 2.0 FMU, co-simulation and model exchange, for blockc's tests: integer
   and boolean variables beside real ones, and a model exchange FMU without states.

   w_out = w_in / ratio(gear) while the clutch is closed and 1 <= gear <= n_gears, else 0,
   ratio(g) = r1 * q^(g - 1); engaged says whether it drives; gear_seen is the gear clipped to
   [0, n_gears]. Co-simulation computes the outputs of a step from its inputs at the step's
   start; model exchange when they are got (each output depends on the inputs). Value
   references, by type (FMI 2.0 numbers each type's apart, so they overlap): Real 0 w_in,
   1 w_out, 2 r1, 3 q; Integer 0 gear, 1 gear_seen, 2 n_gears; Boolean 0 clutch, 1 engaged,
   2 direct (a parameter: drive whatever the clutch). The functions it does not implement are
   in fmi2_unsupported.c and fmi2_exchange.c. */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { R_WIN, R_WOUT, R_R1, R_Q, N_REALS };
enum { I_GEAR, I_SEEN, I_NGEARS, N_INTS };
enum { B_CLUTCH, B_ENGAGED, B_DIRECT, N_BOOLS };

typedef struct {
    double r[N_REALS];
    int i[N_INTS];
    int b[N_BOOLS];
    int cosimulation;
    int continuous_time;  /* model exchange: in continuous-time mode */
    fmi2CallbackFunctions cb;
    fmi2String name;
} Gear;

static void say(Gear *m, fmi2Status status, const char *text) {
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, status, "log", text);
}

static void compute(Gear *m) {
    int g = m->i[I_GEAR], n = m->i[I_NGEARS];
    int drives = (m->b[B_CLUTCH] || m->b[B_DIRECT]) && g >= 1 && g <= n;
    m->r[R_WOUT] = drives ? m->r[R_WIN] / (m->r[R_R1] * pow(m->r[R_Q], g - 1)) : 0.0;
    m->b[B_ENGAGED] = drives ? fmi2True : fmi2False;
    m->i[I_SEEN] = g < 0 ? 0 : g > n ? n : g;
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
    Gear *m = calloc(1, sizeof(Gear));
    if (!m) return NULL;
    m->cb = *cb;
    m->name = name;
    m->cosimulation = type == fmi2CoSimulation;
    m->r[R_R1] = 3.5;
    m->r[R_Q] = 0.7;
    m->i[I_NGEARS] = 5;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop) {
    (void)c; (void)tolDefined; (void)tol; (void)start; (void)stopDefined; (void)stop;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Gear *m = c;
    if (m->i[I_NGEARS] < 1) {
        say(m, fmi2Error, "n_gears must be at least 1");
        return fmi2Error;
    }
    compute(m);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

/* model exchange computes the outputs when they are read; co-simulation at its steps */
static void refresh(Gear *m) { if (!m->cosimulation) compute(m); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Gear *m = c;
    refresh(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REALS) return fmi2Error;
        v[k] = m->r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[]) {
    Gear *m = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_REALS || vr[k] == R_WOUT) return fmi2Error;
        m->r[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
    Gear *m = c;
    refresh(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_INTS) return fmi2Error;
        v[k] = m->i[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
    Gear *m = c;
    if (m->continuous_time) {
        say(m, fmi2Error, "a discrete input set in continuous-time mode");
        return fmi2Error;
    }
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_INTS || vr[k] == I_SEEN) return fmi2Error;
        m->i[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
    Gear *m = c;
    refresh(m);
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_BOOLS) return fmi2Error;
        v[k] = m->b[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
    Gear *m = c;
    if (m->continuous_time) {
        say(m, fmi2Error, "a discrete input set in continuous-time mode");
        return fmi2Error;
    }
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_BOOLS || vr[k] == B_ENGAGED) return fmi2Error;
        if (v[k] != fmi2True && v[k] != fmi2False) {
            say(m, fmi2Error, "a boolean is neither fmi2True nor fmi2False");
            return fmi2Error;
        }
        m->b[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noPrior) {
    (void)t; (void)h; (void)noPrior;
    compute(c);
    return fmi2OK;
}

/* ---- model exchange: no states, no events */

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)c; (void)t; return fmi2OK; }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)c; (void)x;
    return nx ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c; (void)x;
    return nx ? fmi2Error : fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t nx) {
    (void)c; (void)dx;
    return nx ? fmi2Error : fmi2OK;
}

/* the modes, which decide when a discrete input may be set (event mode and initialization,
   never continuous-time mode: the standard's rule, enforced) */
fmi2Status fmi2EnterEventMode(fmi2Component c) { ((Gear *)c)->continuous_time = 0; return fmi2OK; }

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    ((Gear *)c)->continuous_time = 1;
    return fmi2OK;
}
