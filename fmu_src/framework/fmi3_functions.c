/* The FMI 3.0 entry points of both interfaces (Model Exchange's own are in fmi3_me.c) over
   the shared logic of fmu_*.c: instances, initialisation, event and step mode, values of
   the types Float64, Int32 and Boolean (every other type has no variables), FMU states,
   directional and adjoint derivatives. Clocks, configuration mode, scheduled execution and
   variable dependencies are not supported: those calls log why and return fmi3Error.
   MODEL_FMI3_EXTENDED (an FMI 3.0-only table: the framework's FMI 3.0 test FMUs) adds every
   type and arrays (fmu_get/set_values3 of fmu_access.c), configuration mode, periodic input
   and triggered output clocks with their intervals, early return at the model's own events
   (fmu_step_event) and termination without a discard. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_internal.h"

/* The stored Integer is an fmi3Int32 and the stored Real an fmi3Float64, byte for byte. */
typedef char fmi3_int32_is_int[(sizeof(fmi3Int32) == sizeof(FmuInteger)) ? 1 : -1];
typedef char fmi3_float64_is_double[(sizeof(fmi3Float64) == sizeof(FmuReal)) ? 1 : -1];

fmi3Status fmi3_status(FmuStatus status)
{
    return status > FMU_FATAL ? fmi3Error : (fmi3Status)status;
}

static fmi3Status error3(FmuInstance *inst, const char *message, const char *function)
{
    return fmi3_status(fmu_error(inst, "%s: %s", function, message));
}

FmuInstance *fmi3_enter_me(fmi3Instance instance, unsigned allowed_states, const char *function)
{
    FmuInstance *inst = fmu_enter(instance, allowed_states, function);
    if (inst != NULL && !inst->model_exchange) {
        fmu_error(inst, "%s: a Model Exchange function, called on a co-simulation instance",
                  function);
        return NULL;
    }
    return inst;
}

/* ---- instances --------------------------------------------------------------------------- */

static FmuInstance *instantiate(fmi3String instanceName, fmi3String instantiationToken,
                                fmi3Boolean loggingOn, fmi3InstanceEnvironment environment,
                                fmi3LogMessageCallback logMessage, int model_exchange,
                                const char *function)
{
    FmuInstance *inst;
    const char *name = instanceName != NULL ? instanceName : "";
    if (instantiationToken == NULL || strcmp(instantiationToken, MODEL_GUID) != 0) {
        if (logMessage != NULL) {
            logMessage(environment, fmi3Error, "logStatusError",
                       model_exchange
                           ? "fmi3InstantiateModelExchange: the instantiationToken does not "
                             "match this FMU's modelDescription.xml " MODEL_GUID
                           : "fmi3InstantiateCoSimulation: the instantiationToken does not "
                             "match this FMU's modelDescription.xml " MODEL_GUID);
        }
        return NULL;
    }
    inst = (FmuInstance *)calloc(1, sizeof(FmuInstance));
    if (inst == NULL) {
        if (logMessage != NULL) {
            logMessage(environment, fmi3Error, "logStatusError", "fmi3Instantiate: out of memory");
        }
        return NULL;
    }
    inst->logger = logMessage;
    inst->allocate = calloc;
    inst->release = free;
    inst->environment = environment;
    fmu_init_instance(inst, name, model_exchange, loggingOn ? 1 : 0);
    fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "%s: %s instance \"%s\"", function,
            MODEL_IDENTIFIER_STRING, inst->name);
    return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible,
                                          fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)resourcePath;
    (void)visible;
#if !MODEL_HAS_MODEL_EXCHANGE
    (void)instanceName;
    (void)instantiationToken;
    (void)loggingOn;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateModelExchange: " MODEL_IDENTIFIER_STRING
                   " is a Co-Simulation FMU (no <ModelExchange>)");
    }
    return NULL;
#else
    return instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment,
                       logMessage, 1, "fmi3InstantiateModelExchange");
#endif
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    FmuInstance *inst;
    (void)resourcePath;
    (void)visible;
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate; /* providesIntermediateUpdate="false": never called */
    if (eventModeUsed && !MODEL_HAS_EVENT_MODE) {
        if (logMessage != NULL) {
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: eventModeUsed, but " MODEL_IDENTIFIER_STRING
                       " has no event mode (hasEventMode=\"false\")");
        }
        return NULL;
    }
    if (nRequiredIntermediateVariables > 0) {
        if (logMessage != NULL) {
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       "fmi3InstantiateCoSimulation: intermediate variables are not supported "
                       "(providesIntermediateUpdate=\"false\")");
        }
        return NULL;
    }
    inst = instantiate(instanceName, instantiationToken, loggingOn, instanceEnvironment,
                       logMessage, 0, "fmi3InstantiateCoSimulation");
    if (inst != NULL) {
        inst->event_mode_used = eventModeUsed ? 1 : 0;
        inst->early_return_allowed = earlyReturnAllowed ? 1 : 0;
    }
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    if (logMessage != NULL) {
        logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                   "fmi3InstantiateScheduledExecution: " MODEL_IDENTIFIER_STRING
                   " supports Model Exchange and Co-Simulation, not Scheduled Execution");
    }
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance)
{
    FmuInstance *inst = (FmuInstance *)instance;
    if (inst == NULL || inst->magic != FMU_INSTANCE_MAGIC) {
        return;
    }
    inst->magic = 0;
    free(inst);
}

const char *fmi3GetVersion(void)
{
    return fmi3Version;
}

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[])
{
    FmuInstance *inst = fmu_enter(instance, MASK3_SetDebugLogging, "fmi3SetDebugLogging");
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_debug_logging(inst, loggingOn ? 1 : 0, nCategories, categories,
                                             "fmi3SetDebugLogging"));
}

/* ---- life cycle ------------------------------------------------------------------------- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined,
                                       fmi3Float64 tolerance, fmi3Float64 startTime,
                                       fmi3Boolean stopTimeDefined, fmi3Float64 stopTime)
{
    FmuStatus status;
    FmuInstance *inst =
        fmu_enter(instance, MASK3_EnterInitializationMode, "fmi3EnterInitializationMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    status = fmu_setup_experiment(inst, toleranceDefined ? 1 : 0, tolerance, startTime,
                                  stopTimeDefined ? 1 : 0, stopTime,
                                  "fmi3EnterInitializationMode");
    if (status > FMU_WARNING) {
        return fmi3_status(status);
    }
    inst->s.state = FMU_STATE_INITIALIZATION;
    inst->dirty = 1;
    return fmi3_status(status);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    FmuInstance *inst =
        fmu_enter(instance, MASK3_ExitInitializationMode, "fmi3ExitInitializationMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    /* Model Exchange and Co-Simulation with eventModeUsed go to event mode (FMI 3.0, 4.2.1) */
    return fmi3_status(fmu_exit_initialization(
        inst, inst->model_exchange || inst->event_mode_used ? FMU_STATE_EVENT
                                                            : FMU_STATE_STEP_COMPLETE,
        "fmi3ExitInitializationMode"));
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_EnterEventMode, "fmi3EnterEventMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    if (!inst->model_exchange && !inst->event_mode_used) {
        return error3(inst, "the instance was made with eventModeUsed = false",
                      "fmi3EnterEventMode");
    }
    inst->s.state = FMU_STATE_EVENT;
    inst->dirty = 1;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_Terminate, "fmi3Terminate");
    if (inst == NULL) {
        return fmi3Error;
    }
    inst->s.state = FMU_STATE_TERMINATED;
    return fmi3OK;
}

fmi3Status fmi3Reset(fmi3Instance instance)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_Reset, "fmi3Reset");
    if (inst == NULL) {
        return fmi3Error;
    }
    fmu_set_start_values(inst);
    fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "fmi3Reset: start values restored");
    return fmi3OK;
}

/* ---- values ------------------------------------------------------------------------------ */

#if !MODEL_FMI3_EXTENDED
/* Every variable is a scalar: nValues must be nValueReferences. */
static FmuInstance *enter_values(fmi3Instance instance, unsigned mask, size_t nvr,
                                 size_t n_values, const char *function)
{
    FmuInstance *inst = fmu_enter(instance, mask, function);
    if (inst != NULL && n_values != nvr) {
        fmu_error(inst, "%s: nValues = %lu, but the %lu variables are scalars (nValues must "
                        "be nValueReferences)", function, (unsigned long)n_values,
                  (unsigned long)nvr);
        return NULL;
    }
    return inst;
}

static int is_enumeration(FmuValueReference vr)
{
    size_t i;
    for (i = 0; fmu_enumeration_vr[i] != 0; i++) {
        if (fmu_enumeration_vr[i] == vr) {
            return 1;
        }
    }
    return 0;
}

/* The Integer variables are Int32, the Enumerations (Integer variables with items, also
   stored as C ints) are got and set as Int64 (FMI 3.0, 2.2.3.1): each accessor refuses the
   other's. */
static int integers_ok(FmuInstance *inst, const fmi3ValueReference vr[], size_t nvr,
                       int enumerations, const char *function)
{
    size_t i;
    for (i = 0; i < nvr; i++) {
        if (vr[i] >= 1 && vr[i] <= MODEL_N_VARIABLES &&
            fmu_variable_table[vr[i]].type == FMU_INTEGER &&
            is_enumeration(vr[i]) != enumerations) {
            fmu_error(inst, "%s: value reference %u is %s, %s", function, (unsigned)vr[i],
                      fmu_variable_table[vr[i]].name,
                      enumerations ? "an Int32 variable (fmi3Get/SetInt32)"
                                   : "an Enumeration variable (fmi3Get/SetInt64)");
            return 0;
        }
    }
    return 1;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Float64 values[], size_t nValues)
{
    size_t i;
    FmuInstance *inst =
        enter_values(instance, MASK3_Get, nValueReferences, nValues, "fmi3GetFloat64");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3GetFloat64", nValueReferences, valueReferences, values)) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences && valueReferences[i] != 0; i++) {
    }
    if (i == nValueReferences) {
        return fmi3_status(fmu_get_values(inst, valueReferences, nValueReferences, values,
                                          FMU_REAL, sizeof(fmi3Float64), "fmi3GetFloat64"));
    }
    /* value reference 0 is the independent variable, time */
    for (i = 0; i < nValueReferences; i++) {
        FmuStatus status = FMU_OK;
        if (valueReferences[i] == 0) {
            values[i] = inst->s.time;
        } else {
            status = fmu_get_values(inst, &valueReferences[i], 1, &values[i], FMU_REAL,
                                    sizeof(fmi3Float64), "fmi3GetFloat64");
        }
        if (status > FMU_WARNING) {
            return fmi3_status(status);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int32 values[], size_t nValues)
{
    FmuInstance *inst =
        enter_values(instance, MASK3_Get, nValueReferences, nValues, "fmi3GetInt32");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3GetInt32", nValueReferences, valueReferences, values) ||
        !integers_ok(inst, valueReferences, nValueReferences, 0, "fmi3GetInt32")) {
        return fmi3Error;
    }
    return fmi3_status(fmu_get_values(inst, valueReferences, nValueReferences, values,
                                      FMU_INTEGER, sizeof(fmi3Int32), "fmi3GetInt32"));
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, fmi3Boolean values[], size_t nValues)
{
    size_t i;
    FmuInstance *inst =
        enter_values(instance, MASK3_Get, nValueReferences, nValues, "fmi3GetBoolean");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3GetBoolean", nValueReferences, valueReferences, values)) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) { /* stored as int, fmi3Boolean is a bool */
        FmuBoolean b = FMU_FALSE;
        FmuStatus status = fmu_get_values(inst, &valueReferences[i], 1, &b, FMU_BOOLEAN,
                                          sizeof(b), "fmi3GetBoolean");
        if (status > FMU_WARNING) {
            return fmi3_status(status);
        }
        values[i] = b ? fmi3True : fmi3False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Float64 values[], size_t nValues)
{
    FmuInstance *inst =
        enter_values(instance, MASK3_Set, nValueReferences, nValues, "fmi3SetFloat64");
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_values(inst, valueReferences, nValueReferences, values, FMU_REAL,
                                      sizeof(fmi3Float64), "fmi3SetFloat64"));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int32 values[], size_t nValues)
{
    FmuInstance *inst =
        enter_values(instance, MASK3_Set, nValueReferences, nValues, "fmi3SetInt32");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3SetInt32", nValueReferences, valueReferences, values) ||
        !integers_ok(inst, valueReferences, nValueReferences, 0, "fmi3SetInt32")) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_values(inst, valueReferences, nValueReferences, values,
                                      FMU_INTEGER, sizeof(fmi3Int32), "fmi3SetInt32"));
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Int64 values[], size_t nValues)
{
    size_t i;
    FmuInstance *inst =
        enter_values(instance, MASK3_Get, nValueReferences, nValues, "fmi3GetInt64");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3GetInt64", nValueReferences, valueReferences, values) ||
        !integers_ok(inst, valueReferences, nValueReferences, 1, "fmi3GetInt64")) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        FmuInteger n = 0;
        FmuStatus status = fmu_get_values(inst, &valueReferences[i], 1, &n, FMU_INTEGER,
                                          sizeof(n), "fmi3GetInt64");
        if (status > FMU_WARNING) {
            return fmi3_status(status);
        }
        values[i] = n;
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Int64 values[], size_t nValues)
{
    size_t i;
    FmuInstance *inst =
        enter_values(instance, MASK3_Set, nValueReferences, nValues, "fmi3SetInt64");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3SetInt64", nValueReferences, valueReferences, values) ||
        !integers_ok(inst, valueReferences, nValueReferences, 1, "fmi3SetInt64")) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        FmuInteger n;
        FmuStatus status;
        if (values[i] < -2147483647 - 1 || values[i] > 2147483647) {
            return fmi3_status(fmu_error(inst, "fmi3SetInt64: value reference %u: %lld is not "
                                               "an item of its enumeration",
                                         (unsigned)valueReferences[i], (long long)values[i]));
        }
        n = (FmuInteger)values[i];
        status = fmu_set_values(inst, &valueReferences[i], 1, &n, FMU_INTEGER, sizeof(n),
                                "fmi3SetInt64");
        if (status > FMU_WARNING) {
            return fmi3_status(status);
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                          size_t nValueReferences, const fmi3Boolean values[], size_t nValues)
{
    size_t i;
    FmuInstance *inst =
        enter_values(instance, MASK3_Set, nValueReferences, nValues, "fmi3SetBoolean");
    if (inst == NULL ||
        !fmu_arrays_ok(inst, "fmi3SetBoolean", nValueReferences, valueReferences, values)) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        FmuBoolean b = values[i] ? FMU_TRUE : FMU_FALSE;
        FmuStatus status = fmu_set_values(inst, &valueReferences[i], 1, &b, FMU_BOOLEAN,
                                          sizeof(b), "fmi3SetBoolean");
        if (status > FMU_WARNING) {
            return fmi3_status(status);
        }
    }
    return fmi3OK;
}

/* The types the FMUs have no variables of: an empty call is fine, any reference an error. */
static fmi3Status no_variables(fmi3Instance instance, unsigned mask,
                               const fmi3ValueReference vr[], size_t nvr, const void *values,
                               const char *type, const char *function)
{
    FmuInstance *inst = fmu_enter(instance, mask, function);
    if (inst == NULL || !fmu_arrays_ok(inst, function, nvr, vr, values)) {
        return fmi3Error;
    }
    if (nvr > 0) {
        return fmi3_status(fmu_error(inst, "%s: %s has no %s variables (value reference %u)",
                                     function, MODEL_IDENTIFIER_STRING, type, (unsigned)vr[0]));
    }
    return fmi3OK;
}

#define FMI3_NO_GETTER(T, ctype)                                                              \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],  \
                          size_t nValueReferences, ctype values[], size_t nValues)            \
    {                                                                                         \
        (void)nValues;                                                                        \
        return no_variables(instance, MASK3_Get, valueReferences, nValueReferences, values,   \
                            #T, "fmi3Get" #T);                                                \
    }
#define FMI3_NO_SETTER(T, ctype)                                                              \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],  \
                          size_t nValueReferences, const ctype values[], size_t nValues)      \
    {                                                                                         \
        (void)nValues;                                                                        \
        return no_variables(instance, MASK3_Set, valueReferences, nValueReferences, values,   \
                            #T, "fmi3Set" #T);                                                \
    }

FMI3_NO_GETTER(Float32, fmi3Float32)
FMI3_NO_GETTER(Int8, fmi3Int8)
FMI3_NO_GETTER(UInt8, fmi3UInt8)
FMI3_NO_GETTER(Int16, fmi3Int16)
FMI3_NO_GETTER(UInt16, fmi3UInt16)
FMI3_NO_GETTER(UInt32, fmi3UInt32)
FMI3_NO_GETTER(UInt64, fmi3UInt64)
FMI3_NO_GETTER(String, fmi3String)
FMI3_NO_SETTER(Float32, fmi3Float32)
FMI3_NO_SETTER(Int8, fmi3Int8)
FMI3_NO_SETTER(UInt8, fmi3UInt8)
FMI3_NO_SETTER(Int16, fmi3Int16)
FMI3_NO_SETTER(UInt16, fmi3UInt16)
FMI3_NO_SETTER(UInt32, fmi3UInt32)
FMI3_NO_SETTER(UInt64, fmi3UInt64)
FMI3_NO_SETTER(String, fmi3String)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    (void)valueSizes;
    (void)nValues;
    return no_variables(instance, MASK3_Get, valueReferences, nValueReferences, values,
                        "Binary", "fmi3GetBinary");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    (void)valueSizes;
    (void)nValues;
    return no_variables(instance, MASK3_Set, valueReferences, nValueReferences, values,
                        "Binary", "fmi3SetBinary");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    return no_variables(instance, MASK3_Get, valueReferences, nValueReferences, values, "Clock",
                        "fmi3GetClock");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    return no_variables(instance, MASK3_Set, valueReferences, nValueReferences, values, "Clock",
                        "fmi3SetClock");
}

#else /* MODEL_FMI3_EXTENDED: every FMI 3.0 type, arrays and clocks (fmu_access.c) */

#define FMI3_GETTER(T, ctype, type, enumerations)                                             \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],  \
                          size_t nValueReferences, ctype values[], size_t nValues)            \
    {                                                                                         \
        FmuInstance *inst = fmu_enter(instance, MASK3_Get, "fmi3Get" #T);                     \
        if (inst == NULL) {                                                                   \
            return fmi3Error;                                                                 \
        }                                                                                     \
        return fmi3_status(fmu_get_values3(inst, valueReferences, nValueReferences, values,   \
                                           nValues, NULL, type, enumerations, "fmi3Get" #T)); \
    }
#define FMI3_SETTER(T, ctype, type, enumerations)                                             \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference valueReferences[],  \
                          size_t nValueReferences, const ctype values[], size_t nValues)      \
    {                                                                                         \
        FmuInstance *inst = fmu_enter(instance, MASK3_Set | FMU_STATE_CONFIGURATION,          \
                                      "fmi3Set" #T);                                          \
        if (inst == NULL) {                                                                   \
            return fmi3Error;                                                                 \
        }                                                                                     \
        return fmi3_status(fmu_set_values3(inst, valueReferences, nValueReferences, values,   \
                                           nValues, NULL, type, enumerations, "fmi3Set" #T)); \
    }

FMI3_GETTER(Float32, fmi3Float32, FMU_FLOAT32, 0)
FMI3_GETTER(Float64, fmi3Float64, FMU_REAL, 0)
FMI3_GETTER(Int8, fmi3Int8, FMU_INT8, 0)
FMI3_GETTER(UInt8, fmi3UInt8, FMU_UINT8, 0)
FMI3_GETTER(Int16, fmi3Int16, FMU_INT16, 0)
FMI3_GETTER(UInt16, fmi3UInt16, FMU_UINT16, 0)
FMI3_GETTER(Int32, fmi3Int32, FMU_INTEGER, 0)
FMI3_GETTER(UInt32, fmi3UInt32, FMU_UINT32, 0)
FMI3_GETTER(UInt64, fmi3UInt64, FMU_UINT64, 0)
FMI3_GETTER(Boolean, fmi3Boolean, FMU_BOOLEAN, 0)
FMI3_GETTER(String, fmi3String, FMU_STRING, 0)
FMI3_SETTER(Float32, fmi3Float32, FMU_FLOAT32, 0)
FMI3_SETTER(Float64, fmi3Float64, FMU_REAL, 0)
FMI3_SETTER(Int8, fmi3Int8, FMU_INT8, 0)
FMI3_SETTER(UInt8, fmi3UInt8, FMU_UINT8, 0)
FMI3_SETTER(Int16, fmi3Int16, FMU_INT16, 0)
FMI3_SETTER(UInt16, fmi3UInt16, FMU_UINT16, 0)
FMI3_SETTER(Int32, fmi3Int32, FMU_INTEGER, 0)
FMI3_SETTER(UInt32, fmi3UInt32, FMU_UINT32, 0)
FMI3_SETTER(UInt64, fmi3UInt64, FMU_UINT64, 0)
FMI3_SETTER(Boolean, fmi3Boolean, FMU_BOOLEAN, 0)
FMI3_SETTER(String, fmi3String, FMU_STRING, 0)

/* Int64: the Int64 variables, and the Enumerations (FMI 3.0, 2.2.3.1) */
FMI3_GETTER(Int64, fmi3Int64, FMU_INT64, 0)
FMI3_SETTER(Int64, fmi3Int64, FMU_INT64, 0)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, size_t valueSizes[], fmi3Binary values[],
                         size_t nValues)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_Get, "fmi3GetBinary");
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_get_values3(inst, valueReferences, nValueReferences, values, nValues,
                                       valueSizes, FMU_BINARY, 0, "fmi3GetBinary"));
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                         size_t nValueReferences, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_Set | FMU_STATE_CONFIGURATION, "fmi3SetBinary");
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_values3(inst, valueReferences, nValueReferences, values, nValues,
                                       valueSizes, FMU_BINARY, 0, "fmi3SetBinary"));
}

/* Clocks: an output clock's tick is reported once (then it reads inactive); input clocks are
   activated in event mode, and every clock is inactive again after
   fmi3UpdateDiscreteStates. */
fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, fmi3Clock values[])
{
    FmuInstance *inst = fmu_enter(instance, MASK3_Get, "fmi3GetClock");
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_get_values3(inst, valueReferences, nValueReferences, values,
                                       nValueReferences, NULL, FMU_CLOCK, 0, "fmi3GetClock"));
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                        size_t nValueReferences, const fmi3Clock values[])
{
    FmuInstance *inst = fmu_enter(instance, FMU_STATE_EVENT, "fmi3SetClock");
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_set_values3(inst, valueReferences, nValueReferences, values,
                                       nValueReferences, NULL, FMU_CLOCK, 0, "fmi3SetClock"));
}

static void deactivate_clocks(FmuInstance *inst)
{
    FmuValueReference vr;
    const FmuBoolean inactive = FMU_FALSE;
    for (vr = 1; vr <= MODEL_N_VARIABLES; vr++) {
        if (fmu_variable_table[vr].type == FMU_CLOCK) {
            memcpy(fmu_value_address(inst, &fmu_variable_table[vr]), &inactive,
                   sizeof(inactive));
        }
    }
}

#endif /* MODEL_FMI3_EXTENDED */

/* ---- unsupported features -------------------------------------------------------------- */

/* Log why and return fmi3Error (the instance enters the error state). */
static fmi3Status unsupported(fmi3Instance instance, const char *function, const char *why)
{
    FmuInstance *inst = fmu_enter(instance, FMU_ANY_STATE, function);
    if (inst == NULL) {
        return fmi3Error;
    }
    return fmi3_status(fmu_error(inst, "%s: not supported (%s)", function, why));
}

#if MODEL_FMI3_EXTENDED
#define NO_CLOCKS "clocks are evaluated in fmi3UpdateDiscreteStates"
#else
#define NO_CLOCKS "the FMU has no clocks"
#endif

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance,
                                               fmi3ValueReference valueReference,
                                               size_t *nDependencies)
{
    (void)valueReference;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetNumberOfVariableDependencies",
                       "the dependencies are in modelDescription.xml's <ModelStructure>");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[],
                                       fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[],
                                       fmi3DependencyKind dependencyKinds[], size_t nDependencies)
{
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return unsupported(instance, "fmi3GetVariableDependencies",
                       "the dependencies are in modelDescription.xml's <ModelStructure>");
}

#if !MODEL_FMI3_EXTENDED
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EnterConfigurationMode",
                       "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    return unsupported(instance, "fmi3ExitConfigurationMode",
                       "the FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

/* the clocks' other functions below answer that the FMU has none */
#define NO_FRACTION NO_CLOCKS
#define CONSTANT_INTERVAL NO_CLOCKS

#else /* MODEL_FMI3_EXTENDED: configuration mode sets structural parameters; the periodic
         input clocks have their constant interval, and no shift */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance)
{
    FmuInstance *inst =
        fmu_enter(instance, FMU_STATE_INSTANTIATED, "fmi3EnterConfigurationMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    inst->s.state = FMU_STATE_CONFIGURATION;
    return fmi3OK;
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance)
{
    FmuInstance *inst =
        fmu_enter(instance, FMU_STATE_CONFIGURATION, "fmi3ExitConfigurationMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    inst->s.state = FMU_STATE_INSTANTIATED;
    inst->dirty = 1;
    return fmi3OK;
}

/* The periodic input clocks among vr[] (logged, NULL otherwise). */
static FmuInstance *enter_clocks(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                 const void *out, const char *function)
{
    size_t i;
    FmuInstance *inst = fmu_enter(instance, MASK3_Get, function);
    if (inst == NULL || !fmu_arrays_ok(inst, function, nvr, vr, out)) {
        return NULL;
    }
    for (i = 0; i < nvr; i++) {
        if (vr[i] < 1 || vr[i] > MODEL_N_VARIABLES ||
            fmu_variable_table[vr[i]].type != FMU_CLOCK ||
            !(fmu_variable3_table[vr[i]].interval > 0.0)) {
            fmu_error(inst, "%s: value reference %u is not a periodic input Clock", function,
                      (unsigned)vr[i]);
            return NULL;
        }
    }
    return inst;
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[])
{
    size_t i;
    FmuInstance *inst = enter_clocks(instance, valueReferences, nValueReferences, intervals,
                                     "fmi3GetIntervalDecimal");
    if (inst == NULL || (nValueReferences > 0 && qualifiers == NULL)) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        intervals[i] = fmu_variable3_table[valueReferences[i]].interval;
        qualifiers[i] = inst->s.state == FMU_STATE_INITIALIZATION ? fmi3IntervalChanged
                                                                  : fmi3IntervalUnchanged;
    }
    return fmi3OK;
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[])
{
    size_t i;
    FmuInstance *inst = enter_clocks(instance, valueReferences, nValueReferences, shifts,
                                     "fmi3GetShiftDecimal");
    if (inst == NULL) {
        return fmi3Error;
    }
    for (i = 0; i < nValueReferences; i++) {
        shifts[i] = 0.0;
    }
    return fmi3OK;
}

#define NO_FRACTION "the clocks have supportsFraction=\"false\""
#define CONSTANT_INTERVAL "the clocks' intervals are constant"

#endif /* MODEL_FMI3_EXTENDED */

/* Fractions, and setting intervals or shifts: not supported by either build (the reasons
   above) */

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[],
                                   fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    (void)qualifiers;
    return unsupported(instance, "fmi3GetIntervalFraction", NO_FRACTION);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[],
                                fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3GetShiftFraction", NO_FRACTION);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)intervals;
    return unsupported(instance, "fmi3SetIntervalDecimal", CONSTANT_INTERVAL);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance,
                                   const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetIntervalFraction", CONSTANT_INTERVAL);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)shifts;
    return unsupported(instance, "fmi3SetShiftDecimal", CONSTANT_INTERVAL);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[])
{
    (void)valueReferences;
    (void)nValueReferences;
    (void)counters;
    (void)resolutions;
    return unsupported(instance, "fmi3SetShiftFraction", CONSTANT_INTERVAL);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance)
{
    return unsupported(instance, "fmi3EvaluateDiscreteStates", NO_CLOCKS);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime)
{
    (void)clockReference;
    (void)activationTime;
    return unsupported(instance, "fmi3ActivateModelPartition",
                       "no Scheduled Execution; " NO_CLOCKS);
}

/* ---- FMU states -------------------------------------------------------------------------- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_FMUState, "fmi3GetFMUState");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_get_state(inst, FMUState, "fmi3GetFMUState"));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_FMUState, "fmi3SetFMUState");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_set_state(inst, FMUState, "fmi3SetFMUState"));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_FMUState, "fmi3FreeFMUState");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_free_state(inst, FMUState, "fmi3FreeFMUState"));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_FMUState, "fmi3SerializedFMUStateSize");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_serialized_state_size(inst, FMUState, size,
                                                                "fmi3SerializedFMUStateSize"));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState,
                                 fmi3Byte serializedState[], size_t size)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_FMUState, "fmi3SerializeFMUState");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_serialize_state(inst, FMUState, serializedState, size,
                                                          "fmi3SerializeFMUState"));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[],
                                   size_t size, fmi3FMUState *FMUState)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_FMUState, "fmi3DeserializeFMUState");
    return inst == NULL ? fmi3Error
                        : fmi3_status(fmu_deserialize_state(inst, serializedState, size,
                                                            FMUState,
                                                            "fmi3DeserializeFMUState"));
}

/* ---- derivatives ------------------------------------------------------------------------- */

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                        size_t nUnknowns, const fmi3ValueReference knowns[],
                                        size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                        fmi3Float64 sensitivity[], size_t nSensitivity)
{
    FmuInstance *inst =
        fmu_enter(instance, MASK3_Derivatives, "fmi3GetDirectionalDerivative");
    if (inst == NULL) {
        return fmi3Error;
    }
    if (nSeed != nKnowns || nSensitivity != nUnknowns) {
        return fmi3_status(fmu_error(inst, "fmi3GetDirectionalDerivative: nSeed = %lu must be "
                                           "nKnowns = %lu and nSensitivity = %lu nUnknowns = "
                                           "%lu (scalar variables)", (unsigned long)nSeed,
                                     (unsigned long)nKnowns, (unsigned long)nSensitivity,
                                     (unsigned long)nUnknowns));
    }
    return fmi3_status(fmu_directional_derivative(inst, unknowns, nUnknowns, knowns, nKnowns,
                                                  seed, sensitivity,
                                                  "fmi3GetDirectionalDerivative"));
}

/* sensitivity[j] = sum_i seed[i] d unknown[i] / d known[j]: the transposed Jacobian times the
   seed, from the same Jacobian entries as the directional derivative (column j is the
   directional derivative along known[j]). */
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[],
                                    size_t nUnknowns, const fmi3ValueReference knowns[],
                                    size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
                                    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    static const char function[] = "fmi3GetAdjointDerivative";
    const double one = 1.0;
    double *column = NULL;
    size_t i = 0, j = 0;
    FmuStatus status = FMU_OK;
    FmuInstance *inst = fmu_enter(instance, MASK3_Derivatives, function);
    if (inst == NULL) {
        return fmi3Error;
    }
    if (nSeed != nUnknowns || nSensitivity != nKnowns) {
        return fmi3_status(fmu_error(inst, "%s: nSeed = %lu must be nUnknowns = %lu and "
                                           "nSensitivity = %lu nKnowns = %lu (scalar variables)",
                                     function, (unsigned long)nSeed, (unsigned long)nUnknowns,
                                     (unsigned long)nSensitivity, (unsigned long)nKnowns));
    }
#if MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE
    if ((nUnknowns > 0 && (seed == NULL || unknowns == NULL)) ||
        (nKnowns > 0 && (sensitivity == NULL || knowns == NULL))) {
        return fmi3_status(fmu_error(inst, "%s: an array is NULL but its length is not 0 "
                                           "(nUnknowns = %lu, nKnowns = %lu)", function,
                                     (unsigned long)nUnknowns, (unsigned long)nKnowns));
    }
    if (nUnknowns > 16u * (MODEL_N_VARIABLES + 1u) || nKnowns > 16u * (MODEL_N_VARIABLES + 1u)) {
        return fmi3_status(fmu_error(inst, "%s: nUnknowns = %lu or nKnowns = %lu is implausibly "
                                           "large for %d variables", function,
                                     (unsigned long)nUnknowns, (unsigned long)nKnowns,
                                     MODEL_N_VARIABLES));
    }
    for (i = 0; i < nUnknowns; i++) {
        if (!isfinite(seed[i])) {
            return fmi3_status(fmu_error(inst, "%s: seed[%lu] = %g is not finite", function,
                                         (unsigned long)i, seed[i]));
        }
    }
    column = (double *)inst->allocate(nUnknowns > 0 ? nUnknowns : 1, sizeof(double));
    if (column == NULL) {
        return fmi3_status(fmu_error(inst, "%s: out of memory", function));
    }
    /* without knowns, this call only checks the unknowns */
    status = nKnowns > 0 ? FMU_OK
                         : fmu_directional_derivative(inst, unknowns, nUnknowns, knowns, 0, &one,
                                                      column, function);
    for (j = 0; j < nKnowns && status <= FMU_WARNING; j++) {
        double sum = 0.0;
        status = fmu_directional_derivative(inst, unknowns, nUnknowns, &knowns[j], 1, &one,
                                            column, function);
        for (i = 0; i < nUnknowns; i++) {
            sum += seed[i] * column[i];
        }
        sensitivity[j] = sum;
    }
    inst->release(column);
    return fmi3_status(status);
#else
    (void)unknowns;
    (void)knowns;
    (void)seed;
    (void)sensitivity;
    (void)i;
    (void)j;
    (void)one;
    (void)column;
    (void)status;
    return fmi3_status(fmu_error(inst, "%s: not supported (providesAdjointDerivatives="
                                       "\"false\")", function));
#endif
}

/* ---- event mode (both interfaces) -------------------------------------------------------- */

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation,
                                    fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged,
                                    fmi3Boolean *nextEventTimeDefined, fmi3Float64 *nextEventTime)
{
    int next_defined = 0;
    double next_time = 0.0;
    FmuStatus status;
    FmuInstance *inst =
        fmu_enter(instance, MASK3_UpdateDiscreteStates, "fmi3UpdateDiscreteStates");
    if (inst == NULL) {
        return fmi3Error;
    }
    if (discreteStatesNeedUpdate == NULL || terminateSimulation == NULL ||
        nominalsOfContinuousStatesChanged == NULL || valuesOfContinuousStatesChanged == NULL ||
        nextEventTimeDefined == NULL || nextEventTime == NULL) {
        return error3(inst, "an output argument is NULL", "fmi3UpdateDiscreteStates");
    }
    status = fmu_event_update(inst, &next_defined, &next_time, "fmi3UpdateDiscreteStates");
    if (status > FMU_WARNING) {
        return fmi3_status(status);
    }
    inst->s.next_event_defined = next_defined;
    inst->s.next_event_time = next_time;
#if MODEL_FMI3_EXTENDED
    deactivate_clocks(inst);
#endif
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = inst->s.terminate_requested ? fmi3True : fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = inst->states_changed ? fmi3True : fmi3False;
    *nextEventTimeDefined = next_defined ? fmi3True : fmi3False;
    *nextEventTime = next_time;
    return fmi3_status(status);
}

/* ---- Co-Simulation ----------------------------------------------------------------------- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    FmuInstance *inst = fmu_enter(instance, MASK3_EnterStepMode, "fmi3EnterStepMode");
    if (inst == NULL) {
        return fmi3Error;
    }
    if (inst->model_exchange) {
        return error3(inst, "a Co-Simulation function, called on a model-exchange instance",
                      "fmi3EnterStepMode");
    }
    inst->s.state = FMU_STATE_STEP_COMPLETE;
#if MODEL_FMI3_EXTENDED
    deactivate_clocks(inst);
#endif
    return fmi3OK;
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[],
                                    fmi3Float64 values[], size_t nValues)
{
    FmuInstance *inst =
        fmu_enter(instance, MASK3_GetOutputDerivatives, "fmi3GetOutputDerivatives");
    (void)valueReferences;
    (void)orders;
    (void)values;
    (void)nValues;
    if (inst == NULL) {
        return fmi3Error;
    }
    if (nValueReferences == 0) {
        return fmi3OK;
    }
    return error3(inst, "not supported (maxOutputDerivativeOrder=\"0\")",
                  "fmi3GetOutputDerivatives");
}

/* With eventModeUsed the step ends at the next time event (the sample instant that
   fmi3UpdateDiscreteStates reported) when earlyReturnAllowed, and asks for event mode there
   (eventHandlingNeeded; also when the step ends at the event, or, without early return,
   passed it: the model then sampled inside the step as without event mode); without
   eventModeUsed, the model samples inside the step as in FMI 2.0. */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    const double t = currentCommunicationPoint;
    double h = communicationStepSize;
    int event = 0, early = 0, at_event = 0;
    double event_time = 0.0;
    FmuStatus status;
    FmuInstance *inst = fmu_enter(instance, MASK3_DoStep, "fmi3DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (inst == NULL) {
        return fmi3Error;
    }
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL ||
        lastSuccessfulTime == NULL) {
        return error3(inst, "an output argument is NULL", "fmi3DoStep");
    }
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = inst->s.time;
#if MODEL_FMI3_EXTENDED
    if (inst->s.terminate_requested) {
        /* the FMU asked to terminate: no further step (the importer calls fmi3Terminate) */
        fmu_log(inst, FMU_WARNING, FMU_LOG_WARNING,
                "fmi3DoStep: the FMU asked to terminate at t = %.12g; no further steps",
                inst->s.time);
        *terminateSimulation = fmi3True;
        return fmi3Warning;
    }
#endif
    if (inst->event_mode_used && inst->s.next_event_defined && isfinite(t) && isfinite(h) &&
        h > 0.0) {
        const double end_eps = fmu_time_epsilon(t + h);
        event_time = inst->s.next_event_time;
        if (event_time <= t + h + end_eps) {
            event = 1; /* in this step, at its end, or passed without event mode at it */
            if (event_time > t + fmu_time_epsilon(t)) {
                if (event_time >= t + h - end_eps) {
                    at_event = 1;
                } else if (inst->early_return_allowed) {
                    at_event = early = 1;
                    h = event_time - t;
                }
            }
        }
    }
    status = fmu_do_step(inst, t, h, "fmi3DoStep");
    if (status == FMU_DISCARD) {
        *lastSuccessfulTime = inst->s.time;
        *terminateSimulation = inst->s.terminate_requested ? fmi3True : fmi3False;
        return fmi3Discard;
    }
    if (status > FMU_WARNING) {
        return fmi3_status(status);
    }
#if MODEL_FMI3_EXTENDED
    if (inst->step_event) {
        /* the model's own event (fmu_step_event): the step ended there (fmu_do_step set the
           time), before a time event the step was to end at */
        event = 1;
        at_event = 0;
        early = inst->step_event_time <
                t + communicationStepSize - fmu_time_epsilon(t + communicationStepSize);
        fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "fmi3DoStep: %s at the model's event t = %.12g",
                early ? "early return" : "step end", inst->step_event_time);
    }
#endif
    if (at_event) {
        /* at the event: exactly its time (an early return's t + (event_time - t), or a
           communication point within the time resolution of it, may differ in the last
           bits), so that the sample instants are start + k*Ts exactly */
        inst->s.time = event_time;
        fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "fmi3DoStep: %s at the time event t = %.12g",
                early ? "early return" : "step end", event_time);
    }
    *eventHandlingNeeded = event ? fmi3True : fmi3False;
    *earlyReturn = early ? fmi3True : fmi3False;
    *terminateSimulation = inst->s.terminate_requested ? fmi3True : fmi3False;
    *lastSuccessfulTime = inst->s.time;
    return fmi3_status(status);
}
