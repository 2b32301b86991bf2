/* The FMI 3.0 layer's helpers (fmi3_*.c only): the allowed-call table for FMI 3.0's states
   in the scheme of fmu_internal.h, and the status mapping. */
#ifndef FMI3_INTERNAL_H
#define FMI3_INTERNAL_H

#include "fmu_internal.h"

/* FMI 3.0, section 3.2 (Model Exchange: 3.3, Co-Simulation: 4.2). Step mode is
   FMU_STATE_STEP_COMPLETE; event mode is Model Exchange's and, with eventModeUsed,
   Co-Simulation's; a discarded step leaves the instance in FMU_STATE_STEP_FAILED, where only
   getters, FMU states, fmi3Terminate and fmi3Reset are allowed. Configuration mode is
   entered only by the FMUs of FMI 3.0-only tables (MODEL_FMI3_EXTENDED: structural
   parameters; the others refuse fmi3EnterConfigurationMode); reconfiguration, clock
   activation and intermediate update mode never. */
#define MASK3_SetDebugLogging FMU_ANY_STATE
#define MASK3_EnterInitializationMode FMU_STATE_INSTANTIATED
#define MASK3_ExitInitializationMode FMU_STATE_INITIALIZATION
#define MASK3_EnterEventMode (FMU_STATE_CONTINUOUS | FMU_STATE_STEP_COMPLETE)
#define MASK3_Terminate                                                                      \
    (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK3_Reset FMU_ANY_STATE
#define MASK3_Get MASK_Get
#define MASK3_Set MASK_Set
#define MASK3_FMUState FMU_ANY_STATE
#define MASK3_Derivatives MASK_Get
#define MASK3_UpdateDiscreteStates FMU_STATE_EVENT
#define MASK3_EvaluateDiscreteStates (FMU_STATE_INITIALIZATION | FMU_STATE_EVENT)
/* Model Exchange */
#define MASK3_EnterContinuousTimeMode FMU_STATE_EVENT
#define MASK3_CompletedIntegratorStep FMU_STATE_CONTINUOUS
#define MASK3_SetTime (FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK3_SetContinuousStates FMU_STATE_CONTINUOUS
#define MASK3_GetDerivatives                                                                 \
    (FMU_STATE_INITIALIZATION | FMU_STATE_EVENT | FMU_STATE_CONTINUOUS | FMU_STATE_TERMINATED | \
     FMU_STATE_ERROR)
#define MASK3_GetEventIndicators MASK3_GetDerivatives
#define MASK3_GetContinuousStates MASK3_GetDerivatives
#define MASK3_GetNominals (FMU_STATE_INSTANTIATED | MASK3_GetDerivatives)
#define MASK3_GetNumber FMU_ANY_STATE
/* Co-Simulation */
#define MASK3_EnterStepMode FMU_STATE_EVENT
#define MASK3_DoStep FMU_STATE_STEP_COMPLETE
#define MASK3_GetOutputDerivatives                                                           \
    (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_TERMINATED | FMU_STATE_ERROR)

/* The fmi3Status of a framework status (fmi3 has no pending: an error). */
fmi3Status fmi3_status(FmuStatus status);

/* fmu_enter for the functions of one interface: NULL (logged, error state) for an instance
   of the other. */
FmuInstance *fmi3_enter_me(fmi3Instance instance, unsigned allowed_states, const char *function);

#endif
