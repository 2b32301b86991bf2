/* The test FMU Lag (tests/fmus/): x' = (K u - x) / tau. Co-Simulation steps exactly for an
 * input held over the step; Model Exchange gives der(x) and the directional derivatives
 * d der(x)/dx = -1/tau, d der(x)/du = K/tau, dx/dx = 1. */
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
    d->v.der_x = (d->v.K * d->v.u - d->v.x) / d->v.tau;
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
    double target = d->v.K * d->v.u;
    (void)inst;
    (void)t;
    d->v.x = target + (d->v.x - target) * exp(-h / d->v.tau);
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    (void)inst;
    (void)d;
    (void)t;
    (void)next_time;
    *next_defined = 0;
    return FMU_OK;
}

FmuStatus model_directional_derivative(FmuInstance *inst, ModelData *d,
                                        const FmuValueReference unknown[], size_t n_unknown,
                                        const FmuValueReference known[], size_t n_known,
                                        const double dv_known[], double dv_unknown[])
{
    size_t i, j;
    (void)inst;
    for (i = 0; i < n_unknown; i++) {
        double sum = 0.0;
        for (j = 0; j < n_known; j++) {
            double entry = 0.0;
            if (unknown[i] == VR_der_x) {
                entry = known[j] == VR_x ? -1.0 / d->v.tau : d->v.K / d->v.tau;
            } else if (unknown[i] == VR_x) {
                entry = known[j] == VR_x ? 1.0 : 0.0;
            }
            sum += entry * dv_known[j];
        }
        dv_unknown[i] = sum;
    }
    return FMU_OK;
}
