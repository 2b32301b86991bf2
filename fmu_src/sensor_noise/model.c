/* SensorNoise.fmu: sample-and-hold with direct feedthrough at the sample instants.

   Co-Simulation: a step takes the sample of every instant in [t, t + h]. Model Exchange:
   every sample instant is a time event; in event mode at a sample instant the outputs follow
   the inputs just set, in continuous-time mode they hold. */
#include <math.h>

#include "fmu_framework.h"
#include "noise.h"

enum { CHANNEL_PHI = 0, CHANNEL_THETA = 1 };

/* Index of the last sample instant at or before t (with the framework's time tolerance). */
static int64_t sample_at(const FmuInstance *inst, const ModelData *d, double t)
{
    double n = floor((t - inst->s.start_time) / d->v.Ts + fmu_time_epsilon(t) / d->v.Ts);
    /* Model Exchange can set any finite time: keep the conversion defined */
    if (!(n < 9e18)) {
        return INT64_C(9000000000000000000);
    }
    return n > -9e18 ? (int64_t)n : -INT64_C(9000000000000000000);
}

static int is_sample_instant(const FmuInstance *inst, const ModelData *d, double t)
{
    int64_t k = sample_at(inst, d, t);
    return fabs(inst->s.start_time + (double)k * d->v.Ts - t) <= fmu_time_epsilon(t);
}

static double quantise(double x, double q)
{
    return q > 0.0 ? q * floor(x / q + 0.5) : x;
}

static void capture(ModelData *d, int64_t k)
{
    d->k = k;
    d->held_phi = d->v.phi;
    d->held_theta = d->v.theta;
}

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    capture(d, 0);
}

FmuStatus model_validate(FmuInstance *inst, const ModelData *d)
{
    if (d->v.Ts < 1e-9) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR, "Ts = %g s is below the time resolution 1e-9 s",
                d->v.Ts);
        return FMU_ERROR;
    }
    return FMU_OK;
}

void model_calculate(FmuInstance *inst, ModelData *d)
{
    ModelVariables *v = &d->v;
    double z_phi, z_theta, rho = v->correlation;
    /* feedthrough: at a sample instant the held sample is the input just set (not in
       continuous-time mode, where the outputs hold between the time events) */
    if (inst->s.state != FMU_STATE_INSTANTIATED && inst->s.state != FMU_STATE_CONTINUOUS &&
        is_sample_instant(inst, d, inst->s.time)) {
        capture(d, sample_at(inst, d, inst->s.time));
    }
    z_phi = noise_gaussian(v->seed, CHANNEL_PHI, d->k);
    z_theta = rho * z_phi + sqrt(1.0 - rho * rho) * noise_gaussian(v->seed, CHANNEL_THETA, d->k);
    v->phi_meas = quantise(d->held_phi + v->bias_phi + v->sigma_phi * z_phi, v->quant_phi);
    v->theta_meas =
        quantise(d->held_theta + v->bias_theta + v->sigma_theta * z_theta, v->quant_theta);
    v->sample_index = d->k > 2147483647 ? 2147483647 : (FmuInteger)d->k;
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    capture(d, sample_at(inst, d, t));
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    /* the inputs are held over the step: they are the sample at t when t is a sample
       instant (set since the outputs were last read), and a sample instant inside
       (t, t + h] takes them too */
    int64_t k_start = sample_at(inst, d, t);
    int64_t k_end = sample_at(inst, d, t + h);
    if (is_sample_instant(inst, d, t)) {
        capture(d, k_start);
    }
    if (k_end > k_start) {
        capture(d, k_end);
    }
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    int64_t k = sample_at(inst, d, t);
    if (is_sample_instant(inst, d, t)) {
        capture(d, k);
    }
    *next_defined = 1;
    *next_time = inst->s.start_time + (double)(k + 1) * d->v.Ts;
    return FMU_OK;
}
