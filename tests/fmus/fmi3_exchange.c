/* The model-exchange functions of an FMI 3.0 model without events, shared by the suite's
   models that offer model exchange (tests/fmus/build.py compiles it into each): weak, so a
   model with events (ball3.c) defines its own. */

#include "fmi3Functions.h"

#define WEAK __attribute__((weak))

WEAK fmi3Status fmi3EnterEventMode(fmi3Instance c) { (void)c; return fmi3OK; }
WEAK fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { (void)c; return fmi3OK; }

WEAK fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *update,
                                         fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                         fmi3Boolean *valuesChanged, fmi3Boolean *timeDefined,
                                         fmi3Float64 *nextTime) {
    (void)c;  /* nothing to update, no time event */
    *update = *terminate = *nominalsChanged = *valuesChanged = *timeDefined = fmi3False;
    *nextTime = 0.0;
    return fmi3OK;
}

WEAK fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noPrior,
                                            fmi3Boolean *enterEventMode,
                                            fmi3Boolean *terminate) {
    (void)c; (void)noPrior;
    *enterEventMode = fmi3False;
    *terminate = fmi3False;
    return fmi3OK;
}

WEAK fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t nz) {
    (void)c; (void)z;
    return nz ? fmi3Error : fmi3OK;
}

WEAK fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) {
    (void)c;
    *n = 0;
    return fmi3OK;
}

WEAK fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t nx) {
    (void)c;
    for (size_t i = 0; i < nx; i++) x[i] = 1.0;
    return fmi3OK;
}
