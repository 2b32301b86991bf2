/* Getting and setting values (fmi2Get/Set{Real,Integer,Boolean,String}; the fmi3 layer's
   Float64, Int32 and Boolean ones): value references checked against the generated
   variable table, values checked against each variable's rules. */
#include <math.h>
#include <string.h>

#include "fmu_internal.h"

static const char *const type_names[] = {"Real", "Integer", "Boolean"};

static const FmuVariable *lookup(FmuInstance *inst, FmuValueReference vr, FmuType type,
                                 const char *function)
{
    const FmuVariable *var;
    if (vr == 0 || vr > MODEL_N_VARIABLES) {
        fmu_error(inst, "%s: value reference %u is not a variable of %s (valid: 1..%d)",
                  function, (unsigned)vr, MODEL_IDENTIFIER_STRING, MODEL_N_VARIABLES);
        return NULL;
    }
    var = &fmu_variable_table[vr];
    if (var->type != type) {
        fmu_error(inst, "%s: value reference %u is %s, a %s variable", function, (unsigned)vr,
                  var->name, type_names[var->type]);
        return NULL;
    }
    return var;
}

void *fmu_value_address(FmuInstance *inst, const FmuVariable *var)
{
    return (char *)&inst->s.data.v + var->offset;
}

int fmu_arrays_ok(FmuInstance *inst, const char *function, size_t nvr, const void *vr,
                     const void *value)
{
    if (nvr > 0 && (vr == NULL || value == NULL)) {
        fmu_error(inst, "%s: %s is NULL but nvr = %lu", function,
                  vr == NULL ? "vr[]" : "value[]", (unsigned long)nvr);
        return 0;
    }
    if (nvr > 16u * (MODEL_N_VARIABLES + 1u)) {
        fmu_error(inst, "%s: nvr = %lu is implausibly large for %d variables", function,
                  (unsigned long)nvr, MODEL_N_VARIABLES);
        return 0;
    }
    return 1;
}

/* May `var` be set in the instance's current state? (FMI 2.0, section 4.2.4) */
static int settable(FmuInstance *inst, const FmuVariable *var, const char *function)
{
    int ok;
    switch (inst->s.state) {
    case FMU_STATE_INSTANTIATED:
    case FMU_STATE_INITIALIZATION:
        ok = var->initial == FMU_INITIAL_EXACT || var->causality == FMU_INPUT;
        break;
    case FMU_STATE_STEP_COMPLETE:
    case FMU_STATE_EVENT:
        ok = var->causality == FMU_INPUT ||
             (var->causality == FMU_PARAMETER && var->variability == FMU_TUNABLE);
        break;
    case FMU_STATE_CONTINUOUS:
        ok = var->causality == FMU_INPUT && var->variability == FMU_CONTINUOUS;
        break;
    default:
        ok = 0;
        break;
    }
    if (!ok) {
        const char *why = var->causality == FMU_CALCULATED_PARAMETER ||
                                  var->initial == FMU_INITIAL_CALCULATED
                              ? "it is calculated by the FMU"
                          : inst->s.state == FMU_STATE_CONTINUOUS
                              ? "continuous-time mode takes continuous inputs only (Model "
                                "Exchange: " FMU_PREFIX "SetContinuousStates for the states, "
                                "event mode for the rest)"
                              : "it is not tunable; set it before " FMU_PREFIX
                                "ExitInitializationMode";
        fmu_error(inst, "%s: %s cannot be set in state '%s': %s", function, var->name,
                  fmu_state_name(inst->s.state), why);
    }
    return ok;
}

int fmu_real_allowed(FmuInstance *inst, const FmuVariable *var, double value,
                     const char *function)
{
    const char *rule = NULL;
    if (!isfinite(value)) {
        rule = "a finite number";
    } else if (var->check == FMU_CHECK_POSITIVE && !(value > 0.0)) {
        rule = "> 0";
    } else if (var->check == FMU_CHECK_NONNEGATIVE && !(value >= 0.0)) {
        rule = ">= 0";
    } else if ((var->has_min && value < var->min) || (var->has_max && value > var->max)) {
        fmu_error(inst, "%s: %s = %.12g is outside its range [%g, %g]", function, var->name,
                  value, var->has_min ? var->min : -HUGE_VAL, var->has_max ? var->max : HUGE_VAL);
        return 0;
    }
    if (rule != NULL) {
        fmu_error(inst, "%s: %s = %.12g is not allowed: it must be %s", function, var->name,
                  value, rule);
        return 0;
    }
    return 1;
}

static FmuStatus after_set(FmuInstance *inst, int parameters_changed)
{
    inst->dirty = 1;
    if (parameters_changed &&
        (inst->s.state == FMU_STATE_STEP_COMPLETE || inst->s.state == FMU_STATE_EVENT)) {
        return fmu_leave(inst, model_validate(inst, &inst->s.data));
    }
    return FMU_OK;
}

/* The getters of the three types differ only in the element type. */
FmuStatus fmu_get_values(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                         void *value, FmuType type, size_t size, const char *function)
{
    size_t i;
    if (!fmu_arrays_ok(inst, function, nvr, vr, value)) {
        return FMU_ERROR;
    }
    fmu_update_calculated(inst);
    for (i = 0; i < nvr; i++) {
        const FmuVariable *var = lookup(inst, vr[i], type, function);
        if (var == NULL) {
            return FMU_ERROR;
        }
        memcpy((char *)value + i * size, fmu_value_address(inst, var), size);
    }
    return FMU_OK;
}

#if MODEL_FMI_VERSION == 2
static fmi2Status get_values(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                             void *value, FmuType type, size_t size, const char *function)
{
    FmuInstance *inst = fmu_enter(c, MASK_Get, function);
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_get_values(inst, vr, nvr, value, type, size, function);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[])
{
    return get_values(c, vr, nvr, value, FMU_REAL, sizeof(fmi2Real), "fmi2GetReal");
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[])
{
    return get_values(c, vr, nvr, value, FMU_INTEGER, sizeof(fmi2Integer), "fmi2GetInteger");
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[])
{
    return get_values(c, vr, nvr, value, FMU_BOOLEAN, sizeof(fmi2Boolean), "fmi2GetBoolean");
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[])
{
    FmuInstance *inst = fmu_enter(c, MASK_Get, "fmi2GetString");
    if (inst == NULL || !fmu_arrays_ok(inst, "fmi2GetString", nvr, vr, value)) {
        return fmi2Error;
    }
    if (nvr > 0) {
        return (fmi2Status)fmu_error(inst, "fmi2GetString: %s has no String variables (value reference %u)",
                         MODEL_IDENTIFIER_STRING, (unsigned)vr[0]);
    }
    return fmi2OK;
}

#endif

/* Check one value for its variable and convert it to the stored form; 0 rejects it (after
   logging why). */
typedef int (*Accept)(FmuInstance *inst, const FmuVariable *var, const void *in, void *out,
                      const char *function);

static int accept_real(FmuInstance *inst, const FmuVariable *var, const void *in, void *out,
                       const char *function)
{
    double value;
    memcpy(&value, in, sizeof(value));
    if (!fmu_real_allowed(inst, var, value, function)) {
        return 0;
    }
    memcpy(out, &value, sizeof(value));
    return 1;
}

static int accept_integer(FmuInstance *inst, const FmuVariable *var, const void *in, void *out,
                          const char *function)
{
    FmuInteger value;
    memcpy(&value, in, sizeof(value));
    if ((var->has_min && value < var->min) || (var->has_max && value > var->max)) {
        fmu_error(inst, "%s: %s = %d is outside its range [%g, %g]", function, var->name,
                  (int)value, var->min, var->max);
        return 0;
    }
    memcpy(out, &value, sizeof(value));
    return 1;
}

static int accept_boolean(FmuInstance *inst, const FmuVariable *var, const void *in, void *out,
                          const char *function)
{
    FmuBoolean value;
    (void)inst;
    (void)var;
    (void)function;
    memcpy(&value, in, sizeof(value));
    value = value ? FMU_TRUE : FMU_FALSE;
    memcpy(out, &value, sizeof(value));
    return 1;
}

FmuStatus fmu_set_values(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                         const void *value, FmuType type, size_t size, const char *function)
{
    size_t i;
    int parameters = 0;
    const Accept accept = type == FMU_REAL      ? accept_real
                          : type == FMU_INTEGER ? accept_integer
                                                : accept_boolean;
    if (!fmu_arrays_ok(inst, function, nvr, vr, value)) {
        return FMU_ERROR;
    }
    for (i = 0; i < nvr; i++) {
        const FmuVariable *var = lookup(inst, vr[i], type, function);
        if (var == NULL || !settable(inst, var, function) ||
            !accept(inst, var, (const char *)value + i * size, fmu_value_address(inst, var),
                    function)) {
            return FMU_ERROR;
        }
        parameters |= var->causality == FMU_PARAMETER;
    }
    return after_set(inst, parameters);
}

#if MODEL_FMI_VERSION == 2
static fmi2Status set_values(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                             const void *value, FmuType type, size_t size, const char *function)
{
    FmuInstance *inst = fmu_enter(c, MASK_Set, function);
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_set_values(inst, vr, nvr, value, type, size, function);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[])
{
    return set_values(c, vr, nvr, value, FMU_REAL, sizeof(fmi2Real), "fmi2SetReal");
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[])
{
    return set_values(c, vr, nvr, value, FMU_INTEGER, sizeof(fmi2Integer), "fmi2SetInteger");
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[])
{
    return set_values(c, vr, nvr, value, FMU_BOOLEAN, sizeof(fmi2Boolean), "fmi2SetBoolean");
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[])
{
    FmuInstance *inst = fmu_enter(c, MASK_Set, "fmi2SetString");
    if (inst == NULL || !fmu_arrays_ok(inst, "fmi2SetString", nvr, vr, value)) {
        return fmi2Error;
    }
    if (nvr > 0) {
        return (fmi2Status)fmu_error(inst, "fmi2SetString: %s has no String variables (value reference %u)",
                         MODEL_IDENTIFIER_STRING, (unsigned)vr[0]);
    }
    return fmi2OK;
}
#endif
