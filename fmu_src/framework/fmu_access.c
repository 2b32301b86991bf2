/* Getting and setting values (fmi2Get/Set{Real,Integer,Boolean,String}; the fmi3 layer's
   Float64, Int32 and Boolean ones): value references checked against the generated
   variable table, values checked against each variable's rules. */
#include <math.h>
#include <string.h>

#include "fmu_internal.h"

#if MODEL_FMI3_EXTENDED
static const char *const type_names[] = {"Real",  "Integer", "Boolean", "Float32", "Int8",
                                         "UInt8", "Int16",   "UInt16",  "UInt32",  "Int64",
                                         "UInt64", "String", "Binary",  "Clock"};
#else
static const char *const type_names[] = {"Real", "Integer", "Boolean"};
#endif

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

#if MODEL_FMI3_EXTENDED
/* The FMI 3.0 rules of structural parameters (configuration mode, or before
   initialisation) and clocked inputs (event mode, while their clock is active) on top of
   settable's: 0 when they refuse (logged), else *ok updated. */
static int settable3(FmuInstance *inst, const FmuVariable *var, int *ok, const char *function)
{
    const FmuVariable3 *x = &fmu_variable3_table[var - fmu_variable_table];
    const char *why = NULL;
    if (var->causality == FMU_STRUCTURAL_PARAMETER) {
        *ok = inst->s.state == FMU_STATE_CONFIGURATION || inst->s.state == FMU_STATE_INSTANTIATED;
        why = "a structural parameter is set in configuration mode or before "
              "fmi3EnterInitializationMode";
    } else if (inst->s.state == FMU_STATE_CONFIGURATION) {
        *ok = 0;
        why = "configuration mode sets structural parameters only";
    } else if (*ok && x->clock_vr != 0 && inst->s.state == FMU_STATE_STEP_COMPLETE) {
        *ok = 0;
        why = "a clocked input is set in event mode, while its clock is active";
    } else if (*ok && x->clock_vr != 0 && inst->s.state == FMU_STATE_EVENT) {
        FmuBoolean active = FMU_FALSE;
        memcpy(&active, fmu_value_address(inst, &fmu_variable_table[x->clock_vr]),
               sizeof(active));
        *ok = active;
        why = "its clock is not active (fmi3SetClock first)";
    }
    if (!*ok && why != NULL) {
        fmu_error(inst, "%s: %s cannot be set in state '%s': %s", function, var->name,
                  fmu_state_name(inst->s.state), why);
        return 0;
    }
    return 1;
}
#endif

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
#if MODEL_FMI3_EXTENDED
    if (!settable3(inst, var, &ok, function)) {
        return 0;
    }
#endif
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

#if MODEL_FMI3_EXTENDED
/* ---- FMI 3.0-only tables: every FMI 3.0 type, arrays ------------------------------------ */

static int is_enumeration3(FmuValueReference vr)
{
    size_t i;
    for (i = 0; fmu_enumeration_vr[i] != 0; i++) {
        if (fmu_enumeration_vr[i] == vr) {
            return 1;
        }
    }
    return 0;
}

/* The size of one element in the API's array (fmi3Float64, ..., fmi3Clock). */
static size_t api_size(FmuType type, int enumerations)
{
    switch (type) {
    case FMU_REAL:
        return sizeof(fmi3Float64);
    case FMU_INTEGER:
        return enumerations ? sizeof(fmi3Int64) : sizeof(fmi3Int32);
    case FMU_BOOLEAN:
        return sizeof(fmi3Boolean);
    case FMU_FLOAT32:
        return sizeof(fmi3Float32);
    case FMU_INT8:
        return sizeof(fmi3Int8);
    case FMU_UINT8:
        return sizeof(fmi3UInt8);
    case FMU_INT16:
        return sizeof(fmi3Int16);
    case FMU_UINT16:
        return sizeof(fmi3UInt16);
    case FMU_UINT32:
        return sizeof(fmi3UInt32);
    case FMU_INT64:
        return sizeof(fmi3Int64);
    case FMU_UINT64:
        return sizeof(fmi3UInt64);
    case FMU_STRING:
        return sizeof(fmi3String);
    case FMU_BINARY:
        return sizeof(fmi3Binary);
    case FMU_CLOCK:
        return sizeof(fmi3Clock);
    }
    return 1;
}

/* The number of elements a variable has now: an array sized by structural parameters has
   its fixed dimensions times the parameters' values (each within its range, which the
   setter checks, so within the capacity). */
static size_t elements3(FmuInstance *inst, FmuValueReference vr)
{
    const FmuVariable3 *x = &fmu_variable3_table[vr];
    size_t n = x->fixed_elements, i;
    if (x->size_vr[0] == 0) {
        return x->capacity;
    }
    for (i = 0; i < 2 && x->size_vr[i] != 0; i++) {
        FmuUInt64 size;
        memcpy(&size, fmu_value_address(inst, &fmu_variable_table[x->size_vr[i]]), sizeof(size));
        if (size > x->capacity) {
            return x->capacity;
        }
        n *= (size_t)size;
    }
    return n < x->capacity ? n : x->capacity;
}

/* The variable behind vr for an accessor of `type` (Int32 and Enumerations by `enumerations`),
   or NULL (logged). */
static const FmuVariable *lookup3(FmuInstance *inst, FmuValueReference vr, FmuType type,
                                  int enumerations, const char *function)
{
    const FmuVariable *var = lookup(inst, vr, type, function);
    if (var != NULL && type == FMU_INTEGER && is_enumeration3(vr) != enumerations) {
        fmu_error(inst, "%s: value reference %u is %s, %s", function, (unsigned)vr, var->name,
                  enumerations ? "an Int32 variable (fmi3Get/SetInt32)"
                               : "an Enumeration variable (fmi3Get/SetInt64)");
        return NULL;
    }
    return var;
}

/* One stored element as a double (the range checks). */
static double as_double(FmuType type, const void *p)
{
    switch (type) {
    case FMU_REAL:
        return *(const FmuReal *)p;
    case FMU_FLOAT32:
        return *(const FmuFloat32 *)p;
    case FMU_INTEGER:
        return *(const FmuInteger *)p;
    case FMU_INT8:
        return *(const FmuInt8 *)p;
    case FMU_UINT8:
        return *(const FmuUInt8 *)p;
    case FMU_INT16:
        return *(const FmuInt16 *)p;
    case FMU_UINT16:
        return *(const FmuUInt16 *)p;
    case FMU_UINT32:
        return *(const FmuUInt32 *)p;
    case FMU_INT64:
        return (double)*(const FmuInt64 *)p;
    case FMU_UINT64:
        return (double)*(const FmuUInt64 *)p;
    default:
        return 0.0;
    }
}

static size_t stored_size(FmuType type)
{
    switch (type) {
    case FMU_REAL:
        return sizeof(FmuReal);
    case FMU_INTEGER:
        return sizeof(FmuInteger);
    case FMU_BOOLEAN:
    case FMU_CLOCK:
        return sizeof(FmuBoolean);
    case FMU_FLOAT32:
        return sizeof(FmuFloat32);
    case FMU_INT8:
    case FMU_UINT8:
        return 1;
    case FMU_INT16:
    case FMU_UINT16:
        return 2;
    case FMU_UINT32:
        return 4;
    case FMU_INT64:
    case FMU_UINT64:
        return 8;
    case FMU_STRING:
        return sizeof(FmuString);
    case FMU_BINARY:
        return sizeof(FmuBinary);
    }
    return 1;
}

/* The accessor fmi3Get/SetInt64 takes the Int64 variables and the Enumerations (stored as
   FMU_INTEGER): the type and `enumerations` of the variable vr for an accessor's. */
static FmuType variable_type3(FmuValueReference vr, FmuType type, int *enumerations)
{
    if (type == FMU_INT64 && vr >= 1 && vr <= MODEL_N_VARIABLES && is_enumeration3(vr)) {
        *enumerations = 1;
        return FMU_INTEGER;
    }
    return type;
}

FmuStatus fmu_get_values3(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                          void *values, size_t n_values, size_t sizes[], FmuType accessor,
                          int enumerations_of_accessor, const char *function)
{
    const size_t api = api_size(accessor, enumerations_of_accessor);
    size_t i, k, p = 0;
    if (!fmu_arrays_ok(inst, function, nvr, vr, values) ||
        (accessor == FMU_BINARY && nvr > 0 && sizes == NULL)) {
        return fmu_error(inst, "%s: an array is NULL", function);
    }
    fmu_update_calculated(inst);
    for (i = 0; i < nvr; i++) {
        const FmuVariable *var;
        size_t n, stored;
        char *base;
        int enumerations = enumerations_of_accessor;
        const FmuType type = variable_type3(vr[i], accessor, &enumerations);
        if (type == FMU_REAL && vr[i] == 0) { /* the independent variable, time */
            if (p + 1 > n_values) {
                break;
            }
            ((fmi3Float64 *)values)[p++] = inst->s.time;
            continue;
        }
        var = lookup3(inst, vr[i], type, enumerations, function);
        if (var == NULL) {
            return FMU_ERROR;
        }
        n = elements3(inst, vr[i]);
        stored = stored_size(type);
        if (p + n > n_values) {
            break;
        }
        base = (char *)fmu_value_address(inst, var);
        for (k = 0; k < n; k++, p++) {
            const char *from = base + k * stored;
            char *to = (char *)values + p * api;
            if (type == FMU_BOOLEAN || type == FMU_CLOCK) {
                FmuBoolean b;
                fmi3Boolean out;
                memcpy(&b, from, sizeof(b));
                out = b ? fmi3True : fmi3False;
                memcpy(to, &out, sizeof(out));
                if (type == FMU_CLOCK && var->causality == FMU_OUTPUT) {
                    b = FMU_FALSE; /* an output clock's tick is reported once */
                    memcpy(base, &b, sizeof(b));
                }
            } else if (type == FMU_INTEGER && enumerations) {
                FmuInteger m;
                fmi3Int64 out;
                memcpy(&m, from, sizeof(m));
                out = m;
                memcpy(to, &out, sizeof(out));
            } else if (type == FMU_STRING) {
                fmi3String out = ((const FmuString *)(const void *)from)->s;
                memcpy(to, &out, sizeof(out));
            } else if (type == FMU_BINARY) {
                const FmuBinary *b = (const FmuBinary *)(const void *)from;
                fmi3Binary out = b->data;
                memcpy(to, &out, sizeof(out));
                sizes[p] = b->size;
            } else {
                memcpy(to, from, stored);
            }
        }
    }
    if (i < nvr || p != n_values) {
        return fmu_error(inst, "%s: nValues = %lu, but the variables have %s%lu values",
                         function, (unsigned long)n_values, i < nvr ? "more than " : "",
                         (unsigned long)p);
    }
    return FMU_OK;
}

/* Check one API element for var and store it at `to`; 0 rejects it (logged). */
static int accept3(FmuInstance *inst, const FmuVariable *var, FmuType type, int enumerations,
                   const char *from, size_t size, char *to, const char *function)
{
    if (type == FMU_BOOLEAN || type == FMU_CLOCK) {
        fmi3Boolean in;
        FmuBoolean b;
        memcpy(&in, from, sizeof(in));
        b = in ? FMU_TRUE : FMU_FALSE;
        memcpy(to, &b, sizeof(b));
        return 1;
    }
    if (type == FMU_STRING) {
        fmi3String in;
        size_t len;
        memcpy(&in, from, sizeof(in));
        if (in == NULL) {
            fmu_error(inst, "%s: %s: the value is NULL", function, var->name);
            return 0;
        }
        len = strlen(in);
        if (len >= FMU_STRING_CAPACITY) {
            fmu_error(inst, "%s: %s: %lu bytes, more than the %d the FMU stores", function,
                      var->name, (unsigned long)len, FMU_STRING_CAPACITY - 1);
            return 0;
        }
        memcpy(((FmuString *)(void *)to)->s, in, len + 1);
        return 1;
    }
    if (type == FMU_BINARY) {
        fmi3Binary in;
        FmuBinary *b = (FmuBinary *)(void *)to;
        memcpy(&in, from, sizeof(in));
        if (size > FMU_BINARY_CAPACITY || (size > 0 && in == NULL)) {
            fmu_error(inst, "%s: %s: %lu bytes (at most %d, and not NULL)", function, var->name,
                      (unsigned long)size, FMU_BINARY_CAPACITY);
            return 0;
        }
        b->size = size;
        if (size > 0) {
            memcpy(b->data, in, size);
        }
        return 1;
    }
    if (type == FMU_INTEGER && enumerations) {
        fmi3Int64 in;
        FmuInteger m;
        memcpy(&in, from, sizeof(in));
        if ((var->has_min && (double)in < var->min) || (var->has_max && (double)in > var->max)) {
            fmu_error(inst, "%s: %s = %lld is not an item of its enumeration", function,
                      var->name, (long long)in);
            return 0;
        }
        m = (FmuInteger)in;
        memcpy(to, &m, sizeof(m));
        return 1;
    }
    {
        union {
            FmuReal r;
            FmuInt64 i;
            FmuUInt64 u;
        } tmp;
        double x;
        memcpy(&tmp, from, stored_size(type));
        x = as_double(type, &tmp);
        if (type == FMU_REAL || type == FMU_FLOAT32) {
            if (!fmu_real_allowed(inst, var, x, function)) {
                return 0;
            }
        } else if ((var->has_min && x < var->min) || (var->has_max && x > var->max)) {
            fmu_error(inst, "%s: %s = %.17g is outside its range [%.17g, %.17g]", function,
                      var->name, x, var->has_min ? var->min : -HUGE_VAL,
                      var->has_max ? var->max : HUGE_VAL);
            return 0;
        }
        memcpy(to, &tmp, stored_size(type));
        return 1;
    }
}

FmuStatus fmu_set_values3(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                          const void *values, size_t n_values, const size_t sizes[],
                          FmuType accessor, int enumerations_of_accessor, const char *function)
{
    const size_t api = api_size(accessor, enumerations_of_accessor);
    size_t i, k, p = 0, total = 0;
    int parameters = 0;
    if (!fmu_arrays_ok(inst, function, nvr, vr, values) ||
        (accessor == FMU_BINARY && nvr > 0 && sizes == NULL)) {
        return fmu_error(inst, "%s: an array is NULL", function);
    }
    for (i = 0; i < nvr; i++) { /* the count first: a call with a wrong nValues sets nothing */
        int enumerations = enumerations_of_accessor;
        const FmuType type = variable_type3(vr[i], accessor, &enumerations);
        const FmuVariable *var = lookup3(inst, vr[i], type, enumerations, function);
        if (var == NULL) {
            return FMU_ERROR;
        }
        total += elements3(inst, vr[i]);
    }
    if (total != n_values) {
        return fmu_error(inst, "%s: nValues = %lu, but the variables have %lu values", function,
                         (unsigned long)n_values, (unsigned long)total);
    }
    for (i = 0; i < nvr; i++) {
        const FmuVariable *var = &fmu_variable_table[vr[i]];
        const size_t n = elements3(inst, vr[i]);
        char *base = (char *)fmu_value_address(inst, var);
        int enumerations = enumerations_of_accessor;
        const FmuType type = variable_type3(vr[i], accessor, &enumerations);
        const size_t stored = stored_size(type);
        if (!settable(inst, var, function)) {
            return FMU_ERROR;
        }
        for (k = 0; k < n; k++, p++) {
            if (!accept3(inst, var, type, enumerations, (const char *)values + p * api,
                         type == FMU_BINARY ? sizes[p] : 0, base + k * stored, function)) {
                return FMU_ERROR;
            }
        }
        parameters |= var->causality == FMU_PARAMETER;
    }
    return after_set(inst, parameters);
}
#endif
