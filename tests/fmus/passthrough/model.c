/* The test FMUs FixedStep, OncePerProcess, NeedsTool and MeOnly (tests/fmus/): y = u (direct
 * feedthrough). They differ only in the capability flags of their interface tables. */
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
    d->v.y = d->v.u;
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
    (void)inst;
    (void)d;
    (void)t;
    (void)h;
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
