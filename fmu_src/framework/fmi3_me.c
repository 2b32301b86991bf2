/* The FMI 3.0 Model Exchange entry points over the shared logic of fmu_me.c: continuous-time
   mode, time, continuous states, their derivatives, event indicators (the model's, when it
   declares MODEL_NUMBER_OF_EVENT_INDICATORS > 0). */
#include "fmi3_internal.h"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_EnterContinuousTimeMode, "fmi3EnterContinuousTimeMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    inst->s.state = FMU_STATE_CONTINUOUS;
    return fmi3OK;
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance,
                                       fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode,
                                       fmi3Boolean *terminateSimulation)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_CompletedIntegratorStep, "fmi3CompletedIntegratorStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) {
        return fmi3Error;
    }
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return fmi3_status(fmu_error(inst, "fmi3CompletedIntegratorStep: enterEventMode or "
                                           "terminateSimulation is NULL"));
    }
    *enterEventMode = fmi3False; /* no step events */
    *terminateSimulation = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time)
{
    FmuInstance *inst = fmi3_enter_me(instance, MASK3_SetTime, "fmi3SetTime");
    return inst == NULL ? fmi3Error : fmi3_status(fmu_set_time(inst, time, "fmi3SetTime"));
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_SetContinuousStates, "fmi3SetContinuousStates");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_set_continuous_states(inst, continuousStates,
                                                                nContinuousStates,
                                                                "fmi3SetContinuousStates"));
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates)
{
    FmuInstance *inst = fmi3_enter_me(instance, MASK3_GetDerivatives,
                                      "fmi3GetContinuousStateDerivatives");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_get_derivatives(inst, derivatives, nContinuousStates,
                                                          "fmi3GetContinuousStateDerivatives"));
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[],
                                  size_t nEventIndicators)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_GetEventIndicators, "fmi3GetEventIndicators");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_get_event_indicators(inst, eventIndicators,
                                                               nEventIndicators,
                                                               "fmi3GetEventIndicators"));
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[],
                                   size_t nContinuousStates)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_GetContinuousStates, "fmi3GetContinuousStates");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_get_continuous_states(inst, continuousStates,
                                                                nContinuousStates,
                                                                "fmi3GetContinuousStates"));
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates)
{
    FmuInstance *inst = fmi3_enter_me(instance, MASK3_GetNominals,
                                      "fmi3GetNominalsOfContinuousStates");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_get_nominals(inst, nominals, nContinuousStates,
                                                       "fmi3GetNominalsOfContinuousStates"));
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_GetNumber, "fmi3GetNumberOfEventIndicators");
    if (inst == NULL) {
        return fmi3Error;
    }
    if (nEventIndicators == NULL) {
        return fmi3_status(fmu_error(inst, "fmi3GetNumberOfEventIndicators: nEventIndicators "
                                           "is NULL"));
    }
    *nEventIndicators = MODEL_NUMBER_OF_EVENT_INDICATORS;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates)
{
    FmuInstance *inst =
        fmi3_enter_me(instance, MASK3_GetNumber, "fmi3GetNumberOfContinuousStates");
    if (inst == NULL) {
        return fmi3Error;
    }
    if (nContinuousStates == NULL) {
        return fmi3_status(fmu_error(inst, "fmi3GetNumberOfContinuousStates: nContinuousStates "
                                           "is NULL"));
    }
    *nContinuousStates = MODEL_N_STATES;
    return fmi3OK;
}
