/* Bounce3.fmu (an FMI 3.0 test FMU of the framework, tests/fmus/fmi3/), Co-Simulation:
 *   x ramps with der(x) = rate from 0 and is reset to 0 when it reaches threshold, a state
 *     event (resets counts them, t_reset is the last one's time);
 *   ticks counts the time events at start + k * period, k >= 1 (t_tick: the last one's time);
 *   at t_end the FMU asks to terminate (terminateSimulation);
 *   a step across t_discard (t < t_discard < t + h) longer than h_max is refused with
 *     fmi3Discard (a retry with a shorter step from the same state succeeds).
 * With eventModeUsed the state event and the time events are handled in event mode
 * (fmi3UpdateDiscreteStates; the time events and t_end are its nextEventTime): with
 * earlyReturnAllowed fmi3DoStep returns early at each of them (lastSuccessfulTime), without
 * it a state event inside a step is handled inside the step, and a time event passed in a
 * step is counted inside it. Without event mode everything happens inside the steps, an
 * event at a step's end in that step, and the step that reaches t_end ends the simulation. */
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
    (void)d;
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    (void)inst;
    (void)d;
    (void)t;
    return FMU_OK;
}

static double tick_time(const FmuInstance *inst, const ModelVariables *v, FmuInteger k)
{
    return inst->s.start_time + (double)k * v->period;
}

/* Count the time events before `until` (and at it, with at_until). */
static void count_ticks(const FmuInstance *inst, ModelVariables *v, double until, int at_until)
{
    const double eps = fmu_time_epsilon(until);
    for (;;) {
        const double next = tick_time(inst, v, v->ticks + 1);
        if (at_until ? next > until + eps : next >= until - eps) {
            return;
        }
        v->ticks += 1;
        v->t_tick = next;
    }
}

static void reset(ModelVariables *v, double t)
{
    v->x = 0.0;
    v->resets += 1;
    v->t_reset = t;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    ModelVariables *v = &d->v;
    const double end = t + h;
    const double eps = fmu_time_epsilon(end);
    const int event_mode = fmu_event_mode_used(inst);
    double now = t;
    double te;
    if (v->t_discard >= 0.0 && t < v->t_discard - fmu_time_epsilon(t) &&
        end > v->t_discard + eps && h > v->h_max * (1.0 + 1e-9)) {
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "fmi3DoStep: the step of %.12g s from t = %.12g crosses t_discard = %.12g and "
                "is longer than h_max = %.12g s", h, t, v->t_discard, v->h_max);
        return FMU_DISCARD;
    }
    for (;;) {
        te = now + (v->threshold - v->x) / v->rate; /* x reaches threshold */
        if (te >= end - eps) {
            break;
        }
        count_ticks(inst, v, te, 0);
        if (fmu_early_return_allowed(inst)) { /* the reset happens in event mode */
            v->x = v->threshold;
            fmu_step_event(inst, te);
            return FMU_OK;
        }
        reset(v, te);
        now = te;
    }
    count_ticks(inst, v, end, !event_mode);
    if (fabs(te - end) <= eps) { /* the state event at the step's end */
        v->x = v->threshold;
        if (event_mode) {
            fmu_step_event(inst, end);
        } else {
            reset(v, end);
        }
    } else {
        v->x += v->rate * (end - now);
    }
    if (!event_mode && end >= v->t_end - eps) {
        fmu_request_termination(inst);
    }
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    ModelVariables *v = &d->v;
    const double eps = fmu_time_epsilon(t);
    double next;
    if ((t - inst->s.start_time) / v->period - (double)v->ticks > 1e6) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR,
                "fmi3UpdateDiscreteStates: t = %.12g lies more than 1e6 time events after the "
                "last one", t);
        return FMU_ERROR;
    }
    count_ticks(inst, v, t, 1);
    if (v->x >= v->threshold * (1.0 - 1e-12)) {
        reset(v, t);
    }
    if (t >= v->t_end - eps) {
        fmu_request_termination(inst);
    }
    next = tick_time(inst, v, v->ticks + 1);
    if (t < v->t_end - eps && v->t_end < next) {
        next = v->t_end;
    }
    *next_defined = 1;
    *next_time = next;
    return FMU_OK;
}
