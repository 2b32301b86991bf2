/* Sampler3.fmu (an FMI 3.0 test FMU of the framework, tests/fmus/fmi3/), Co-Simulation with
 * event mode:
 *   in_clock is a periodic input clock (constant interval 0.1 s): at each of its ticks (the
 *     importer activates it with fmi3SetClock in event mode, then fmi3UpdateDiscreteStates)
 *     y_c = 2 * u_c, in_ticks += 1 and in_sum += u_c;
 *   out_clock is an output clock the FMU ticks at start + k * out_period, k >= 1 (its time
 *     events, nextEventTime): fmi3GetClock reports the tick once in the event mode at that
 *     time, before fmi3UpdateDiscreteStates, which sets z_c = in_ticks (after an in_clock
 *     tick of the same instant); out_ticks counts its ticks. */
#include "fmu_framework.h"

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    d->out_due = 0;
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

static double out_time(const FmuInstance *inst, const ModelVariables *v, FmuInteger k)
{
    return inst->s.start_time + (double)k * v->out_period;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    ModelVariables *v = &d->v;
    const double end = t + h;
    while (out_time(inst, v, v->out_ticks + 1) <= end + fmu_time_epsilon(end)) {
        v->out_ticks += 1;
        v->out_clock = FMU_TRUE;
        d->out_due = 1;
    }
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    ModelVariables *v = &d->v;
    (void)t;
    if (v->in_clock) {
        v->y_c = 2.0 * v->u_c;
        v->in_ticks += 1;
        v->in_sum += v->u_c;
    }
    if (d->out_due) {
        v->z_c = v->in_ticks;
        d->out_due = 0;
    }
    *next_defined = 1;
    *next_time = out_time(inst, v, v->out_ticks + 1);
    return FMU_OK;
}
