/* Instance life cycle: instantiate, set up, initialise, terminate, reset, free (the shared
   logic, then the fmi2 entry points). */
#include <math.h>
#include <stdarg.h>
#include <string.h>

#include "fmu_internal.h"

const char *fmu_state_name(FmuState state)
{
    switch (state) {
    case FMU_STATE_INSTANTIATED:
        return "instantiated";
    case FMU_STATE_INITIALIZATION:
        return "initialization mode";
    case FMU_STATE_STEP_COMPLETE:
        return "step mode";
    case FMU_STATE_STEP_FAILED:
        return "step failed";
    case FMU_STATE_TERMINATED:
        return "terminated";
    case FMU_STATE_ERROR:
        return "error";
    case FMU_STATE_EVENT:
        return "event mode";
    case FMU_STATE_CONTINUOUS:
        return "continuous-time mode";
#if MODEL_FMI3_EXTENDED
    case FMU_STATE_CONFIGURATION:
        return "configuration mode";
#endif
    }
    return "unknown";
}

int fmu_state_fits_interface(const FmuInstance *inst, FmuState state)
{
    switch (state) {
    case FMU_STATE_INSTANTIATED:
    case FMU_STATE_INITIALIZATION:
    case FMU_STATE_TERMINATED:
    case FMU_STATE_ERROR:
        return 1;
#if MODEL_FMI3_EXTENDED
    case FMU_STATE_CONFIGURATION:
        return 1;
#endif
    case FMU_STATE_STEP_COMPLETE:
    case FMU_STATE_STEP_FAILED:
        return !inst->model_exchange;
    case FMU_STATE_EVENT:
#if MODEL_FMI_VERSION == 3
        return inst->model_exchange || inst->event_mode_used;
#endif
    case FMU_STATE_CONTINUOUS:
        return inst->model_exchange;
    }
    return 0;
}

FmuInstance *fmu_enter(void *c, unsigned allowed_states, const char *function)
{
    FmuInstance *inst = (FmuInstance *)c;
    if (inst == NULL || inst->magic != FMU_INSTANCE_MAGIC) {
        return NULL;
    }
    if ((inst->s.state & allowed_states) == 0) {
        fmu_error(inst, "%s: illegal call in state '%s'", function, fmu_state_name(inst->s.state));
        return NULL;
    }
    return inst;
}

FmuStatus fmu_leave(FmuInstance *inst, FmuStatus status)
{
    if (inst != NULL && status >= FMU_ERROR) {
        inst->s.state = FMU_STATE_ERROR;
    }
    return status;
}

FmuStatus fmu_error(FmuInstance *inst, const char *fmt, ...)
{
    va_list args;
    if (inst == NULL) {
        return FMU_ERROR;
    }
    va_start(args, fmt);
    fmu_vlog(inst, FMU_ERROR, FMU_LOG_ERROR, fmt, args);
    va_end(args);
    inst->s.state = FMU_STATE_ERROR;
    return FMU_ERROR;
}

void fmu_update_calculated(FmuInstance *inst)
{
    if (inst->dirty) {
        model_calculate(inst, &inst->s.data);
        inst->dirty = 0;
    }
}

void fmu_set_start_values(FmuInstance *inst)
{
    memset(&inst->s.data, 0, sizeof(inst->s.data));
    fmu_variables_set_start(&inst->s.data.v);
    model_initialize_data(inst, &inst->s.data);
    inst->s.state = FMU_STATE_INSTANTIATED;
    inst->s.time = 0.0;
    inst->s.start_time = 0.0;
    inst->s.stop_time = 0.0;
    inst->s.stop_time_defined = 0;
    inst->s.terminate_requested = 0;
#if MODEL_FMI_VERSION == 3
    inst->s.next_event_defined = 0;
    inst->s.next_event_time = 0.0;
#endif
#if MODEL_FMI3_EXTENDED
    inst->step_event = 0;
    inst->step_event_time = 0.0;
#endif
    inst->s.tolerance = MODEL_DEFAULT_TOLERANCE;
    inst->dirty = 1;
}

void fmu_init_instance(FmuInstance *inst, const char *name, int model_exchange,
                       int logging_on)
{
    size_t i;
    inst->magic = FMU_INSTANCE_MAGIC;
    inst->model_exchange = model_exchange;
    for (i = 0; name[i] != '\0' && i + 1 < sizeof(inst->name); i++) {
        inst->name[i] = name[i];
    }
    inst->logging_on = logging_on ? 1 : 0;
    inst->log_categories =
        logging_on ? (unsigned)FMU_LOG_ALL_CATEGORIES : (unsigned)(FMU_LOG_ERROR | FMU_LOG_FATAL);
    fmu_set_start_values(inst);
}

FmuStatus fmu_setup_experiment(FmuInstance *inst, int tolerance_defined, double tolerance,
                               double start_time, int stop_time_defined, double stop_time,
                               const char *function)
{
    if (!isfinite(start_time)) {
        return fmu_error(inst, "%s: startTime = %g is not finite", function, start_time);
    }
    if (stop_time_defined && !(isfinite(stop_time) && stop_time >= start_time)) {
        return fmu_error(inst, "%s: stopTime = %g must be finite and >= startTime = %g",
                         function, stop_time, start_time);
    }
    if (tolerance_defined) {
        if (!(isfinite(tolerance) && tolerance > 0.0 && tolerance < 1.0)) {
            return fmu_error(inst, "%s: tolerance = %g must lie in (0, 1)", function,
                             tolerance);
        }
        inst->s.tolerance = tolerance < 1e-13 ? 1e-13 : tolerance;
        if (tolerance < 1e-13) {
            fmu_log(inst, FMU_OK, FMU_LOG_EVENTS,
                    "%s: tolerance %g raised to 1e-13, the tightest the integrator can meet "
                    "in double precision", function, tolerance);
        }
    }
    inst->s.start_time = start_time;
    inst->s.time = start_time;
    inst->s.stop_time_defined = stop_time_defined ? 1 : 0;
    inst->s.stop_time = stop_time_defined ? stop_time : 0.0;
    return FMU_OK;
}

FmuStatus fmu_exit_initialization(FmuInstance *inst, FmuState next, const char *function)
{
    FmuStatus status = model_validate(inst, &inst->s.data);
    if (status > FMU_WARNING) {
        return fmu_leave(inst, status);
    }
    fmu_update_calculated(inst);
    status = model_exit_initialization(inst, &inst->s.data, inst->s.time);
    if (status > FMU_WARNING) {
        return fmu_leave(inst, status);
    }
    inst->dirty = 1;
    inst->s.state = next;
    fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "%s: %s at t = %.12g", function,
            fmu_state_name(inst->s.state), inst->s.time);
    return status;
}

#if MODEL_FMI_VERSION == 2

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn)
{
    FmuInstance *inst;
    const char *name = instanceName != NULL ? instanceName : "";
    const char *problem = NULL;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) {
        if (functions != NULL && functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "fmi2Instantiate: allocateMemory and freeMemory are required");
        }
        return NULL;
    }
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        problem = "fmi2Instantiate: fmuType must be fmi2ModelExchange or fmi2CoSimulation";
    } else if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        problem = "fmi2Instantiate: the GUID does not match this FMU's modelDescription.xml "
                  MODEL_GUID;
    }
    if (problem != NULL) {
        if (functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              problem);
        }
        return NULL;
    }
    inst = (FmuInstance *)functions->allocateMemory(1, sizeof(FmuInstance));
    if (inst == NULL) {
        if (functions->logger != NULL) {
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "fmi2Instantiate: out of memory");
        }
        return NULL;
    }
    memset(inst, 0, sizeof(*inst));
    inst->logger = functions->logger;
    inst->allocate = functions->allocateMemory;
    inst->release = functions->freeMemory;
    inst->environment = functions->componentEnvironment;
    fmu_init_instance(inst, name, fmuType == fmi2ModelExchange, loggingOn);
    fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "fmi2Instantiate: %s %s instance \"%s\"",
            MODEL_IDENTIFIER_STRING, inst->model_exchange ? "model-exchange" : "co-simulation",
            inst->name);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    FmuInstance *inst = (FmuInstance *)c;
    fmi2CallbackFreeMemory release;
    if (inst == NULL || inst->magic != FMU_INSTANCE_MAGIC) {
        return;
    }
    release = inst->release;
    inst->magic = 0;
    release(inst);
}

const char *fmi2GetTypesPlatform(void)
{
    return fmi2TypesPlatform;
}

const char *fmi2GetVersion(void)
{
    return fmi2Version;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    FmuInstance *inst = fmu_enter(c, MASK_SetupExperiment, "fmi2SetupExperiment");
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_setup_experiment(inst, toleranceDefined, tolerance, startTime,
                                            stopTimeDefined, stopTime, "fmi2SetupExperiment");
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    FmuInstance *inst = fmu_enter(c, MASK_EnterInitializationMode, "fmi2EnterInitializationMode");
    if (inst == NULL) {
        return fmi2Error;
    }
    inst->s.state = FMU_STATE_INITIALIZATION;
    inst->dirty = 1;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    FmuInstance *inst = fmu_enter(c, MASK_ExitInitializationMode, "fmi2ExitInitializationMode");
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_exit_initialization(
        inst, inst->model_exchange ? FMU_STATE_EVENT : FMU_STATE_STEP_COMPLETE,
        "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    FmuInstance *inst = fmu_enter(c, MASK_Terminate, "fmi2Terminate");
    if (inst == NULL) {
        return fmi2Error;
    }
    inst->s.state = FMU_STATE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    FmuInstance *inst = fmu_enter(c, MASK_Reset, "fmi2Reset");
    if (inst == NULL) {
        return fmi2Error;
    }
    fmu_set_start_values(inst);
    fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "fmi2Reset: start values restored");
    return fmi2OK;
}

#endif
