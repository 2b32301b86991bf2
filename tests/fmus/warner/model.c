/* Warner.fmu (a test FMU, tests/fmus/): y = u clipped to [-u_max, u_max] (direct
 * feedthrough); a step with |u| > u_max returns FMU_WARNING with a message, as does
 * fmi2ExitInitializationMode when warn_at_init is true; a step from t >= pending_time
 * returns FMU_PENDING (as an FMU that runs its steps asynchronously would). */
#include <math.h>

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
    d->v.y = fabs(d->v.u) > d->v.u_max ? copysign(d->v.u_max, d->v.u) : d->v.u;
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    if (d->v.warn_at_init) {
        fmu_log(inst, FMU_WARNING, FMU_LOG_WARNING,
                "initialised at t = %.12g with warn_at_init = true", t);
        return FMU_WARNING;
    }
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    (void)h;
    if (t >= d->v.pending_time) {
        return FMU_PENDING;
    }
    if (fabs(d->v.u) > d->v.u_max) {
        fmu_log(inst, FMU_WARNING, FMU_LOG_WARNING,
                "u = %.6g at t = %.12g is beyond u_max = %.6g; y is clipped", d->v.u, t,
                d->v.u_max);
        return FMU_WARNING;
    }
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
