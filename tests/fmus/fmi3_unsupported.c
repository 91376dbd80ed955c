/* The FMI 3.0 functions the suite's FMI 3.0 models (lag3.c, ball3.c, gear3.c) do not
   implement: each returns fmi3Error (3).

   fmpy binds every function of the standard when it loads an FMU, so each must exist. They
   are defined here without the standard's prototypes (this file does not include its
   headers): none is called, and on this platform's C calling convention a function that
   ignores its arguments may be defined without them. */

/* (weak: a model that implements one, as gear3.c its Int32 and Boolean functions, defines
   its own) */
#define STUB(name) __attribute__((weak)) int name(void) { return 3; }

STUB(fmi3InstantiateScheduledExecution)
STUB(fmi3Reset)
STUB(fmi3GetFloat32)
STUB(fmi3GetInt8)
STUB(fmi3GetUInt8)
STUB(fmi3GetInt16)
STUB(fmi3GetUInt16)
STUB(fmi3GetInt32)
STUB(fmi3GetUInt32)
STUB(fmi3GetInt64)
STUB(fmi3GetUInt64)
STUB(fmi3GetBoolean)
STUB(fmi3GetString)
STUB(fmi3GetBinary)
STUB(fmi3GetClock)
STUB(fmi3SetFloat32)
STUB(fmi3SetInt8)
STUB(fmi3SetUInt8)
STUB(fmi3SetInt16)
STUB(fmi3SetUInt16)
STUB(fmi3SetInt32)
STUB(fmi3SetUInt32)
STUB(fmi3SetInt64)
STUB(fmi3SetUInt64)
STUB(fmi3SetBoolean)
STUB(fmi3SetString)
STUB(fmi3SetBinary)
STUB(fmi3SetClock)
STUB(fmi3GetNumberOfVariableDependencies)
STUB(fmi3GetVariableDependencies)
STUB(fmi3GetFMUState)
STUB(fmi3SetFMUState)
STUB(fmi3FreeFMUState)
STUB(fmi3SerializedFMUStateSize)
STUB(fmi3SerializeFMUState)
STUB(fmi3DeserializeFMUState)
STUB(fmi3GetDirectionalDerivative)
STUB(fmi3GetAdjointDerivative)
STUB(fmi3EnterConfigurationMode)
STUB(fmi3ExitConfigurationMode)
STUB(fmi3GetIntervalDecimal)
STUB(fmi3GetIntervalFraction)
STUB(fmi3GetShiftDecimal)
STUB(fmi3GetShiftFraction)
STUB(fmi3SetIntervalDecimal)
STUB(fmi3SetIntervalFraction)
STUB(fmi3SetShiftDecimal)
STUB(fmi3SetShiftFraction)
STUB(fmi3EvaluateDiscreteStates)
STUB(fmi3EnterStepMode)
STUB(fmi3GetOutputDerivatives)
STUB(fmi3ActivateModelPartition)

/* each interface's, for a model that does not implement it (build.py defines
   WITH_MODEL_EXCHANGE and WITH_CO_SIMULATION for one that does) */
#ifndef WITH_CO_SIMULATION
STUB(fmi3InstantiateCoSimulation)
STUB(fmi3DoStep)
#endif
#ifndef WITH_MODEL_EXCHANGE
STUB(fmi3InstantiateModelExchange)
STUB(fmi3EnterEventMode)
STUB(fmi3UpdateDiscreteStates)
STUB(fmi3EnterContinuousTimeMode)
STUB(fmi3CompletedIntegratorStep)
STUB(fmi3SetTime)
STUB(fmi3SetContinuousStates)
STUB(fmi3GetContinuousStateDerivatives)
STUB(fmi3GetEventIndicators)
STUB(fmi3GetContinuousStates)
STUB(fmi3GetNominalsOfContinuousStates)
STUB(fmi3GetNumberOfEventIndicators)
STUB(fmi3GetNumberOfContinuousStates)
#endif
