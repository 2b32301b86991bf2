/* Model Exchange: time, continuous states and their derivatives, event and continuous-time
   mode. The continuous states are ordinary model variables (fmu_state_vr), their derivatives
   the der(x) variables (fmu_derivative_vr) that model_calculate brings up to date. */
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

static double real_of(FmuInstance *inst, fmi2ValueReference vr)
{
    double value;
    memcpy(&value, fmu_value_address(inst, &fmu_variable_table[vr]), sizeof(value));
    return value;
}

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
    fmi2Status status;
    int next_defined = 0;
    double next_time = 0.0;
    FmuInstance *inst = fmu_enter(c, MASK_NewDiscreteStates, "fmi2NewDiscreteStates");
    if (inst == NULL) {
        return fmi2Error;
    }
    if (eventInfo == NULL) {
        return fmu_error(inst, "fmi2NewDiscreteStates: eventInfo is NULL");
    }
    fmu_update_calculated(inst);
    inst->states_changed = 0;
    status = model_event_update(inst, &inst->s.data, inst->s.time, &next_defined, &next_time);
    if (status > fmi2Warning) {
        return fmu_leave(inst, status);
    }
    inst->dirty = 1;
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = inst->states_changed ? fmi2True : fmi2False;
    eventInfo->nextEventTimeDefined = next_defined ? fmi2True : fmi2False;
    eventInfo->nextEventTime = next_defined ? next_time : 0.0;
    if (next_defined) {
        fmu_log(inst, fmi2OK, FMU_LOG_EVENTS,
                "fmi2NewDiscreteStates: t = %.12g, next time event at %.12g", inst->s.time,
                next_time);
    }
    return status;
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
        return fmu_error(inst, "fmi2CompletedIntegratorStep: enterEventMode or "
                               "terminateSimulation is NULL");
    }
    *enterEventMode = fmi2False; /* no step events */
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    FmuInstance *inst = fmu_enter(c, MASK_SetTime, "fmi2SetTime");
    if (inst == NULL) {
        return fmi2Error;
    }
    if (!isfinite(time)) {
        return fmu_error(inst, "fmi2SetTime: time = %g is not finite", time);
    }
    if (time < inst->s.start_time - fmu_time_epsilon(inst->s.start_time)) {
        return fmu_error(inst, "fmi2SetTime: time = %.12g lies before the start time %.12g",
                         time, inst->s.start_time);
    }
    inst->s.time = time;
    inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    size_t i;
    FmuInstance *inst = fmu_enter(c, MASK_SetContinuousStates, "fmi2SetContinuousStates");
    if (inst == NULL ||
        !vector_ok(inst, "fmi2SetContinuousStates", x, nx, MODEL_N_STATES, "x[]")) {
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) {
        if (!fmu_real_allowed(inst, &fmu_variable_table[fmu_state_vr[i]], x[i],
                              "fmi2SetContinuousStates")) {
            return fmi2Error;
        }
    }
    for (i = 0; i < nx; i++) {
        memcpy(fmu_value_address(inst, &fmu_variable_table[fmu_state_vr[i]]), &x[i],
               sizeof(x[i]));
    }
    inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    size_t i;
    FmuInstance *inst = fmu_enter(c, MASK_GetDerivatives, "fmi2GetDerivatives");
    if (inst == NULL ||
        !vector_ok(inst, "fmi2GetDerivatives", derivatives, nx, MODEL_N_STATES, "derivatives[]")) {
        return fmi2Error;
    }
    fmu_update_calculated(inst);
    for (i = 0; i < nx; i++) {
        derivatives[i] = real_of(inst, fmu_derivative_vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetEventIndicators, "fmi2GetEventIndicators");
    if (inst == NULL || !vector_ok(inst, "fmi2GetEventIndicators", eventIndicators, ni,
                                   MODEL_NUMBER_OF_EVENT_INDICATORS, "eventIndicators[]")) {
        return fmi2Error;
    }
#if MODEL_NUMBER_OF_EVENT_INDICATORS > 0
    fmu_update_calculated(inst);
    model_event_indicators(inst, &inst->s.data, eventIndicators);
#endif
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    size_t i;
    FmuInstance *inst = fmu_enter(c, MASK_GetContinuousStates, "fmi2GetContinuousStates");
    if (inst == NULL ||
        !vector_ok(inst, "fmi2GetContinuousStates", x, nx, MODEL_N_STATES, "x[]")) {
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) {
        x[i] = real_of(inst, fmu_state_vr[i]);
    }
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    size_t i;
    FmuInstance *inst =
        fmu_enter(c, MASK_GetNominalsOfContinuousStates, "fmi2GetNominalsOfContinuousStates");
    if (inst == NULL || !vector_ok(inst, "fmi2GetNominalsOfContinuousStates", x_nominal, nx,
                                   MODEL_N_STATES, "x_nominal[]")) {
        return fmi2Error;
    }
    for (i = 0; i < nx; i++) {
        x_nominal[i] = 1.0;
    }
    return fmi2OK;
}
