/* Directional derivatives (fmi2GetDirectionalDerivative; fmi3's directional and adjoint
   derivatives build on the same check), for both interfaces: the framework checks the value
   references (unknowns: outputs and state derivatives; knowns: continuous states and
   inputs), the model computes the product of its Jacobian with the seed dvKnown. */
#include <math.h>

#include "fmu_internal.h"

/* Is vr in the list (fmu_state_vr or fmu_derivative_vr, each ending with 0)? */
static int listed(const FmuValueReference *list, FmuValueReference vr)
{
    size_t i;
    for (i = 0; list[i] != 0; i++) {
        if (list[i] == vr) {
            return 1;
        }
    }
    return 0;
}

static int references_ok(FmuInstance *inst, const FmuValueReference vr[], size_t n,
                         int unknowns, const char *function)
{
    size_t i;
    for (i = 0; i < n; i++) {
        const FmuVariable *var;
        int ok;
        if (vr[i] == 0 || vr[i] > MODEL_N_VARIABLES) {
            fmu_error(inst, "%s: value reference %u is not a variable of %s (valid: 1..%d)",
                      function, (unsigned)vr[i], MODEL_IDENTIFIER_STRING, MODEL_N_VARIABLES);
            return 0;
        }
        var = &fmu_variable_table[vr[i]];
        ok = var->type == FMU_REAL &&
             (unknowns ? var->causality == FMU_OUTPUT || listed(fmu_derivative_vr, vr[i])
                       : var->causality == FMU_INPUT || listed(fmu_state_vr, vr[i]));
        if (!ok) {
            fmu_error(inst, "%s: %s (value reference %u) cannot be %s; %s", function,
                      var->name, (unsigned)vr[i], unknowns ? "an unknown" : "a known",
                      unknowns ? "unknowns are Real outputs and state derivatives"
                               : "knowns are continuous states and Real inputs");
            return 0;
        }
    }
    return 1;
}

FmuStatus fmu_directional_derivative(FmuInstance *inst, const FmuValueReference unknown[],
                                     size_t n_unknown, const FmuValueReference known[],
                                     size_t n_known, const double dv_known[],
                                     double dv_unknown[], const char *function)
{
#if MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE
    size_t i;
    if ((n_unknown > 0 && (unknown == NULL || dv_unknown == NULL)) ||
        (n_known > 0 && (known == NULL || dv_known == NULL))) {
        return fmu_error(inst, "%s: an array is NULL but its length is not 0 (nUnknown = %lu, "
                               "nKnown = %lu)", function, (unsigned long)n_unknown,
                         (unsigned long)n_known);
    }
    if (n_unknown > 16u * (MODEL_N_VARIABLES + 1u) || n_known > 16u * (MODEL_N_VARIABLES + 1u)) {
        return fmu_error(inst, "%s: nUnknown = %lu or nKnown = %lu is implausibly large for %d "
                               "variables", function, (unsigned long)n_unknown,
                         (unsigned long)n_known, MODEL_N_VARIABLES);
    }
    if (!references_ok(inst, unknown, n_unknown, 1, function) ||
        !references_ok(inst, known, n_known, 0, function)) {
        return FMU_ERROR;
    }
    for (i = 0; i < n_known; i++) {
        if (!isfinite(dv_known[i])) {
            return fmu_error(inst, "%s: dvKnown[%lu] = %g is not finite", function,
                             (unsigned long)i, dv_known[i]);
        }
    }
    fmu_update_calculated(inst);
    return fmu_leave(inst, model_directional_derivative(inst, &inst->s.data, unknown, n_unknown,
                                                        known, n_known, dv_known, dv_unknown));
#else
    (void)references_ok;
    (void)unknown;
    (void)n_unknown;
    (void)known;
    (void)n_known;
    (void)dv_known;
    (void)dv_unknown;
    return fmu_error(inst, "%s: not supported (providesDirectionalDerivative=\"false\")",
                     function);
#endif
}

#if MODEL_FMI_VERSION == 2
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[])
{
    FmuInstance *inst =
        fmu_enter(c, MASK_DirectionalDerivative, "fmi2GetDirectionalDerivative");
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_directional_derivative(inst, vUnknown_ref, nUnknown, vKnown_ref,
                                                  nKnown, dvKnown, dvUnknown,
                                                  "fmi2GetDirectionalDerivative");
}
#endif
