/* Co-simulation stepping (shared) and the fmi2 status queries; unsupported features answer
   with an error. */
#include <math.h>

#include "fmu_internal.h"

FmuStatus fmu_do_step(FmuInstance *inst, double t, double h, const char *function)
{
    FmuStatus status;
    if (!isfinite(t) || !isfinite(h) || !(h > 0.0)) {
        return fmu_error(inst, "%s: communication point %g and step size %g must be finite and "
                               "the step size > 0", function, t, h);
    }
    if (fabs(t - inst->s.time) > fmu_time_epsilon(inst->s.time)) {
        return fmu_error(inst, "%s: communication point %.12g does not match the FMU's time "
                               "%.12g", function, t, inst->s.time);
    }
    if (inst->s.stop_time_defined && t + h > inst->s.stop_time + fmu_time_epsilon(t)) {
        return fmu_error(inst, "%s: the step to %.12g goes beyond the stop time %.12g", function,
                         t + h, inst->s.stop_time);
    }
    inst->backup = inst->s.data;
#if MODEL_FMI3_EXTENDED
    inst->step_event = 0;
#endif
    status = model_do_step(inst, &inst->s.data, t, h);
    if (status > FMU_WARNING) {
        inst->s.data = inst->backup;
        if (status == FMU_DISCARD) {
            inst->s.state = FMU_STATE_STEP_FAILED;
            return FMU_DISCARD;
        }
        return fmu_leave(inst, status);
    }
    inst->s.time = t + h;
    inst->dirty = 1;
#if MODEL_FMI3_EXTENDED
    if (inst->step_event) { /* the model stopped at its own event (fmu_step_event) */
        inst->s.time = inst->step_event_time;
    }
    if (inst->s.terminate_requested) {
        /* FMI 3.0: the step is made and fmi3DoStep reports terminateSimulation (fmi3OK) */
        return status;
    }
#endif
    if (inst->s.terminate_requested) { /* the step is made, and the model ends the simulation */
        inst->s.state = FMU_STATE_STEP_FAILED;
        return FMU_DISCARD;
    }
    return status;
}

void fmu_request_termination(FmuInstance *inst)
{
    inst->s.terminate_requested = 1;
}

#if MODEL_FMI3_EXTENDED
int fmu_event_mode_used(const FmuInstance *inst)
{
    return !inst->model_exchange && inst->event_mode_used;
}

int fmu_early_return_allowed(const FmuInstance *inst)
{
    return fmu_event_mode_used(inst) && inst->early_return_allowed;
}

void fmu_step_event(FmuInstance *inst, double t_event)
{
    if (!inst->step_event || t_event < inst->step_event_time) {
        inst->step_event = 1;
        inst->step_event_time = t_event;
    }
}
#endif

void fmu_continuous_states_changed(FmuInstance *inst)
{
    inst->states_changed = 1;
}

#if MODEL_FMI_VERSION == 2
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    FmuInstance *inst = fmu_enter(c, MASK_DoStep, "fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_do_step(inst, currentCommunicationPoint, communicationStepSize,
                                   "fmi2DoStep");
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    FmuInstance *inst = (FmuInstance *)c;
    if (inst == NULL || inst->magic != FMU_INSTANCE_MAGIC) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_error(inst, "fmi2CancelStep: steps run synchronously, there is none to cancel");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[])
{
    FmuInstance *inst =
        fmu_enter(c, MASK_SetRealInputDerivatives, "fmi2SetRealInputDerivatives");
    (void)vr;
    (void)order;
    (void)value;
    if (inst == NULL) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    return (fmi2Status)fmu_error(inst, "fmi2SetRealInputDerivatives: not supported "
                           "(canInterpolateInputs=\"false\"; inputs are held over a step)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t nvr, const fmi2Integer order[], fmi2Real value[])
{
    FmuInstance *inst =
        fmu_enter(c, MASK_GetRealOutputDerivatives, "fmi2GetRealOutputDerivatives");
    (void)vr;
    (void)order;
    (void)value;
    if (inst == NULL) {
        return fmi2Error;
    }
    if (nvr == 0) {
        return fmi2OK;
    }
    return (fmi2Status)fmu_error(inst, "fmi2GetRealOutputDerivatives: not supported "
                           "(maxOutputDerivativeOrder=\"0\")");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetStatus, "fmi2GetStatus");
    if (inst == NULL || value == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2GetStatus: value is NULL");
    }
    if (s == fmi2DoStepStatus) {
        *value = inst->s.state == FMU_STATE_STEP_FAILED ? fmi2Discard : fmi2OK;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetStatus, "fmi2GetRealStatus");
    if (inst == NULL || value == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2GetRealStatus: value is NULL");
    }
    if (s == fmi2LastSuccessfulTime) {
        *value = inst->s.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetStatus, "fmi2GetIntegerStatus");
    (void)s;
    if (inst == NULL || value == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2GetIntegerStatus: value is NULL");
    }
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetStatus, "fmi2GetBooleanStatus");
    if (inst == NULL || value == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2GetBooleanStatus: value is NULL");
    }
    if (s == fmi2Terminated) {
        *value = inst->s.terminate_requested ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    FmuInstance *inst = fmu_enter(c, MASK_GetStatus, "fmi2GetStringStatus");
    (void)s;
    if (inst == NULL || value == NULL) {
        return (fmi2Status)fmu_error(inst, "fmi2GetStringStatus: value is NULL");
    }
    return fmi2Discard;
}
#endif
