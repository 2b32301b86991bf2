/* Terminator.fmu (a test FMU, tests/fmus/): x integrates the input u (x' = u, exact for an
 * input held over the step) and the FMU ends the simulation at t_end: a step that would go
 * beyond t_end returns FMU_DISCARD and fmi2GetBooleanStatus(fmi2Terminated) is true. With
 * complete_last_step (as the Reference-FMUs' Stair), the step that reaches t_end is made
 * and then the simulation ends: Discard, Terminated, fmi2LastSuccessfulTime = its end. */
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
    if (d->v.complete_last_step && t + h >= d->v.t_end - fmu_time_epsilon(d->v.t_end)) {
        d->v.x += h * d->v.u;
        fmu_request_termination(inst);
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "the simulation ends at t = %.12g (t_end = %.12g)", t + h, d->v.t_end);
        return FMU_OK;
    }
    if (t + h > d->v.t_end + fmu_time_epsilon(d->v.t_end)) {
        fmu_request_termination(inst);
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "the simulation ends at t = %.12g: the step to %.12g would pass t_end = %.12g",
                t, t + h, d->v.t_end);
        return FMU_DISCARD;
    }
    d->v.x += h * d->v.u;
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
