/* The model-exchange functions of an FMI 2.0 model without events, shared by the suite's
   models that offer model exchange (tests/fmus/build.py compiles it into each): weak, so a
   model with events (ball2.c) defines its own. */

#include <string.h>

#include "fmi2Functions.h"

#define WEAK __attribute__((weak))

WEAK fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
WEAK fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

WEAK fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info) {
    (void)c;
    memset(info, 0, sizeof *info);  /* nothing to update, no time event */
    return fmi2OK;
}

WEAK fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noPrior,
                                            fmi2Boolean *enterEventMode,
                                            fmi2Boolean *terminate) {
    (void)c; (void)noPrior;
    *enterEventMode = fmi2False;
    *terminate = fmi2False;
    return fmi2OK;
}

WEAK fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t nz) {
    (void)c; (void)z;
    return nz ? fmi2Error : fmi2OK;
}

WEAK fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)c;
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi2OK;
}
