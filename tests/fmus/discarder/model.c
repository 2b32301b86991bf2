/* Discarder.fmu (a test FMU, tests/fmus/): x integrates the input u (x' = u, exact for an
 * input held over the step); a step longer than h_max is refused with FMU_DISCARD (the FMU
 * stays at the communication point, ready for a shorter step after fmi2SetFMUstate or as it
 * is). steps counts the completed steps and h_last is the size of the last one. */
#include "fmu_framework.h"

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    (void)d;
}

FmuStatus model_validate(FmuInstance *inst, const ModelData *d)
{
    (void)inst;
    (void)d;
    return FMU_OK;
}

void model_calculate(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    (void)d;
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    (void)inst;
    (void)d;
    (void)t;
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    if (h > d->v.h_max * (1.0 + 1e-9)) {
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "the step of %.12g s from t = %.12g is longer than h_max = %.12g s", h, t,
                d->v.h_max);
        return FMU_DISCARD;
    }
    d->v.x += h * d->v.u;
    d->v.steps += 1;
    d->v.h_last = h;
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    (void)inst;
    (void)d;
    (void)t;
    (void)next_time;
    *next_defined = 0; /* Model Exchange: no time events (and no continuous states) */
    return FMU_OK;
}
