/* Model Exchange: time, continuous states and their derivatives, event and continuous-time
   mode (the shared logic, then the fmi2 entry points). The continuous states are ordinary
   model variables (fmu_state_vr), their derivatives the der(x) variables (fmu_derivative_vr)
   and the event indicators the variables the table names (fmu_event_indicator_vr), both
   brought up to date by model_calculate. */
#include <math.h>
#include <string.h>

#include "fmu_internal.h"

/* The state vector's length must be the model's; NULL arrays are errors. */
static int vector_ok(FmuInstance *inst, const char *function, const void *array, size_t n,
                     size_t expected, const char *what)
{
    if (n != expected) {
        fmu_error(inst, "%s: %s has %lu elements, %s has %lu", function, what, (unsigned long)n,
                  MODEL_IDENTIFIER_STRING, (unsigned long)expected);
        return 0;
    }
    if (n > 0 && array == NULL) {
        fmu_error(inst, "%s: %s is NULL but n = %lu", function, what, (unsigned long)n);
        return 0;
    }
    return 1;
}

static double real_of(FmuInstance *inst, FmuValueReference vr)
{
    double value;
    memcpy(&value, fmu_value_address(inst, &fmu_variable_table[vr]), sizeof(value));
    return value;
}

FmuStatus fmu_event_update(FmuInstance *inst, int *next_defined, double *next_time,
                           const char *function)
{
    FmuStatus status;
    fmu_update_calculated(inst);
    *next_defined = 0;
    *next_time = 0.0;
    inst->states_changed = 0;
    status = model_event_update(inst, &inst->s.data, inst->s.time, next_defined, next_time);
    if (status > FMU_WARNING) {
        return fmu_leave(inst, status);
    }
    inst->dirty = 1;
    if (*next_defined) {
        fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "%s: t = %.12g, next time event at %.12g",
                function, inst->s.time, *next_time);
    } else {
        *next_time = 0.0;
    }
    return status;
}

FmuStatus fmu_set_time(FmuInstance *inst, double time, const char *function)
{
    if (!isfinite(time)) {
        return fmu_error(inst, "%s: time = %g is not finite", function, time);
    }
    if (time < inst->s.start_time - fmu_time_epsilon(inst->s.start_time)) {
        return fmu_error(inst, "%s: time = %.12g lies before the start time %.12g", function,
                         time, inst->s.start_time);
    }
    inst->s.time = time;
    inst->dirty = 1;
    return FMU_OK;
}

FmuStatus fmu_set_continuous_states(FmuInstance *inst, const double x[], size_t nx,
                                    const char *function)
{
    size_t i;
    if (!vector_ok(inst, function, x, nx, MODEL_N_STATES, "x[]")) {
        return FMU_ERROR;
    }
    for (i = 0; i < nx; i++) {
        if (!fmu_real_allowed(inst, &fmu_variable_table[fmu_state_vr[i]], x[i], function)) {
            return FMU_ERROR;
        }
    }
    for (i = 0; i < nx; i++) {
        memcpy(fmu_value_address(inst, &fmu_variable_table[fmu_state_vr[i]]), &x[i],
               sizeof(x[i]));
    }
    inst->dirty = 1;
    return FMU_OK;
}

FmuStatus fmu_get_derivatives(FmuInstance *inst, double dx[], size_t nx, const char *function)
{
    size_t i;
    if (!vector_ok(inst, function, dx, nx, MODEL_N_STATES, "derivatives[]")) {
        return FMU_ERROR;
    }
    fmu_update_calculated(inst);
    for (i = 0; i < nx; i++) {
        dx[i] = real_of(inst, fmu_derivative_vr[i]);
    }
    return FMU_OK;
}

FmuStatus fmu_get_event_indicators(FmuInstance *inst, double indicators[], size_t ni,
                                   const char *function)
{
    if (!vector_ok(inst, function, indicators, ni, MODEL_NUMBER_OF_EVENT_INDICATORS,
                   "eventIndicators[]")) {
        return FMU_ERROR;
    }
#if MODEL_NUMBER_OF_EVENT_INDICATORS > 0
    {
        size_t i;
        fmu_update_calculated(inst);
        for (i = 0; i < ni; i++) {
            indicators[i] = real_of(inst, fmu_event_indicator_vr[i]);
        }
    }
#endif
    return FMU_OK;
}

FmuStatus fmu_get_continuous_states(FmuInstance *inst, double x[], size_t nx,
                                    const char *function)
{
    size_t i;
    if (!vector_ok(inst, function, x, nx, MODEL_N_STATES, "x[]")) {
        return FMU_ERROR;
    }
    for (i = 0; i < nx; i++) {
        x[i] = real_of(inst, fmu_state_vr[i]);
    }
    return FMU_OK;
}

FmuStatus fmu_get_nominals(FmuInstance *inst, double nominals[], size_t nx,
                           const char *function)
{
    size_t i;
    if (!vector_ok(inst, function, nominals, nx, MODEL_N_STATES, "x_nominal[]")) {
        return FMU_ERROR;
    }
    for (i = 0; i < nx; i++) {
        nominals[i] = 1.0;
    }
    return FMU_OK;
}

#if MODEL_FMI_VERSION == 2
fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    FmuInstance *inst = fmu_enter(c, MASK_EnterEventMode, "fmi2EnterEventMode");
    if (inst == NULL) {
        return fmi2Error;
    }
    inst->s.state = FMU_STATE_EVENT;
    inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    FmuStatus status;
    int next_defined = 0;
    double next_time = 0.0;
    FmuInstance *inst = fmu_enter(c, MASK_NewDiscreteStates, "fmi2NewDiscreteStates");
    if (inst == NULL) {
        return fmi2Error;
    }
    if (eventInfo == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2NewDiscreteStates: eventInfo is NULL");
    }
    status = fmu_event_update(inst, &next_defined, &next_time, "fmi2NewDiscreteStates");
    if (status > FMU_WARNING) {
        return (fmi2Status)status;
    }
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = inst->states_changed ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = next_defined ? fmi2True : fmi2False;
    eventInfo->nextEventTime = next_time;
    return (fmi2Status)status;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    FmuInstance *inst = fmu_enter(c, MASK_EnterContinuousTimeMode, "fmi2EnterContinuousTimeMode");
    if (inst == NULL) {
        return fmi2Error;
    }
    inst->s.state = FMU_STATE_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode,
                                       fmi2Boolean *terminateSimulation)
{
    FmuInstance *inst = fmu_enter(c, MASK_CompletedIntegratorStep, "fmi2CompletedIntegratorStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) {
        return fmi2Error;
    }
    if (enterEventMode == NULL || terminateSimulation == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2CompletedIntegratorStep: enterEventMode or "
                                           "terminateSimulation is NULL");
    }
    *enterEventMode = fmi2False; /* no step events */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    FmuInstance *inst = fmu_enter(c, MASK_SetTime, "fmi2SetTime");
    return inst == NULL ? fmi2Error : (fmi2Status)fmu_set_time(inst, time, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    FmuInstance *inst = fmu_enter(c, MASK_SetContinuousStates, "fmi2SetContinuousStates");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_set_continuous_states(inst, x, nx,
                                                                "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetDerivatives, "fmi2GetDerivatives");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_get_derivatives(inst, derivatives, nx,
                                                          "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetEventIndicators, "fmi2GetEventIndicators");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_get_event_indicators(inst, eventIndicators, ni,
                                                               "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetContinuousStates, "fmi2GetContinuousStates");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_get_continuous_states(inst, x, nx,
                                                                "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    FmuInstance *inst =
        fmu_enter(c, MASK_GetNominalsOfContinuousStates, "fmi2GetNominalsOfContinuousStates");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_get_nominals(inst, x_nominal, nx,
                                                       "fmi2GetNominalsOfContinuousStates");
}
#endif
