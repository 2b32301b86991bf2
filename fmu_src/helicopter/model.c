/* Helicopter.fmu: parameter checks, outputs, the state derivatives (Model Exchange), the
   directional derivatives and the Co-Simulation step, around the generated dynamics; the
   end stops (docs/model.md#end-stops). */
#include <math.h>
#include <string.h>

#include "dopri5.h"
#include "dynamics.h"
#include "fmu_framework.h"

#define MAX_INTERNAL_STEPS 200000L
#define MAX_STOP_EVENTS 100000L  /* impacts and take-offs within one communication step */
#define REST_SPEED 1e-3          /* rad/s: below this after an impact the arm rests */

typedef struct {
    const HeliParams *p;
    const HeliLumped *q;
    double u[2];
} RhsContext;

static void rhs(void *ctx, double t, const double *x, double *dx)
{
    const RhsContext *c = (const RhsContext *)ctx;
    (void)t;
    heli_derivatives(c->p, c->q, x, c->u, dx);
}

/* ---- end stops ------------------------------------------------------------------------- */

/* The stops and the mode of the arm, for the right-hand side and the event condition. */
typedef struct {
    RhsContext rc;
    double theta_min, theta_max;
    int on_stop;      /* -1, +1: resting on that stop; 0: free */
    long evaluations; /* of the condition's elevation acceleration */
} StopContext;

static double stop_angle(const StopContext *c, int side)
{
    return side < 0 ? c->theta_min : c->theta_max;
}

/* dx/dt with the arm resting on the stop `side` (theta there, dtheta = 0 and both held);
   phi, dphi, omega1, omega2 follow their equations. ddtheta (21c) is returned: the
   acceleration the stop takes up. */
static double resting_derivatives(const StopContext *c, int side, const double *x, double *dx)
{
    double xr[HELI_N_STATES], ddtheta;
    memcpy(xr, x, sizeof(xr));
    xr[HELI_THETA] = stop_angle(c, side);
    xr[HELI_DTHETA] = 0.0;
    heli_derivatives(c->rc.p, c->rc.q, xr, c->rc.u, dx);
    ddtheta = dx[HELI_DTHETA];
    dx[HELI_THETA] = 0.0;
    dx[HELI_DTHETA] = 0.0;
    return ddtheta;
}

static void stop_rhs(void *ctx, double t, const double *x, double *dx)
{
    const StopContext *c = (const StopContext *)ctx;
    (void)t;
    if (c->on_stop == 0) {
        heli_derivatives(c->rc.p, c->rc.q, x, c->rc.u, dx);
    } else {
        (void)resting_derivatives(c, c->on_stop, x, dx);
    }
}

/* The event: free, theta beyond a stop; resting, the acceleration no longer into the stop. */
static int stop_condition(void *ctx, double t, const double *x)
{
    StopContext *c = (StopContext *)ctx;
    double dx[HELI_N_STATES];
    (void)t;
    if (c->on_stop == 0) {
        return x[HELI_THETA] < c->theta_min || x[HELI_THETA] > c->theta_max;
    }
    c->evaluations++;
    return !((double)c->on_stop * resting_derivatives(c, c->on_stop, x, dx) > 0.0);
}

/* Free arm at or beyond a stop: put it on the stop; moving into it, the impact
   dtheta -> -e dtheta (counted); when then |dtheta| < REST_SPEED, or it was 0, the arm rests
   if the acceleration there points into the stop. Returns whether x changed. */
static int arrive(StopContext *c, double e, double *x, long *impacts)
{
    double dx[HELI_N_STATES], before[HELI_N_STATES];
    int side = x[HELI_THETA] <= c->theta_min ? -1 : x[HELI_THETA] >= c->theta_max ? 1 : 0;
    if (side == 0) {
        return 0;
    }
    memcpy(before, x, sizeof(before));
    x[HELI_THETA] = stop_angle(c, side);
    if ((double)side * x[HELI_DTHETA] > 0.0) {
        x[HELI_DTHETA] = -e * x[HELI_DTHETA];
        if (*impacts < 2147483647L) {
            (*impacts)++;
        }
        if (fabs(x[HELI_DTHETA]) < REST_SPEED) {
            x[HELI_DTHETA] = 0.0;
        }
    }
    if (x[HELI_DTHETA] == 0.0 && (double)side * resting_derivatives(c, side, x, dx) > 0.0) {
        c->on_stop = side;
    }
    return memcmp(before, x, sizeof(before)) != 0;
}

/* Resting arm whose acceleration no longer points into the stop: it leaves, from the stop at
   rest. Returns whether x changed. */
static int take_off(StopContext *c, double *x)
{
    double before[HELI_N_STATES];
    memcpy(before, x, sizeof(before));
    x[HELI_THETA] = stop_angle(c, c->on_stop);
    x[HELI_DTHETA] = 0.0;
    c->on_stop = 0;
    return memcmp(before, x, sizeof(before)) != 0;
}

static void stop_context(const ModelData *d, StopContext *c)
{
    c->rc.p = &d->p;
    c->rc.q = &d->q;
    c->rc.u[0] = d->v.u1;
    c->rc.u[1] = d->v.u2;
    c->theta_min = d->v.theta_min;
    c->theta_max = d->v.theta_max;
    c->on_stop = d->on_stop;
    c->evaluations = 0;
}

static void set_state(ModelVariables *v, const double x[HELI_N_STATES])
{
    v->phi = x[HELI_PHI];
    v->dphi = x[HELI_DPHI];
    v->theta = x[HELI_THETA];
    v->dtheta = x[HELI_DTHETA];
    v->omega1 = x[HELI_OMEGA1];
    v->omega2 = x[HELI_OMEGA2];
}

static void refresh_parameters(ModelData *d)
{
    const ModelVariables *v = &d->v;
    HeliParams *p = &d->p;
    p->l1 = v->l1;
    p->l2 = v->l2;
    p->m_l = v->m_l;
    p->h = v->h;
    p->m_w = v->m_w;
    p->l_w = v->l_w;
    p->m1 = v->m1;
    p->m2 = v->m2;
    p->T1 = v->T1;
    p->T2 = v->T2;
    p->k1 = v->k1;
    p->k2 = v->k2;
    p->C1 = v->C1;
    p->C2 = v->C2;
    p->D1 = v->D1;
    p->D2 = v->D2;
    p->J_A = v->J_A;
    p->g = v->g;
    p->kappa = v->corrected ? 1.0 : 0.0;
    heli_lumped(p, &d->q);
}

static void state_of(const ModelVariables *v, double x[HELI_N_STATES])
{
    x[HELI_PHI] = v->phi;
    x[HELI_DPHI] = v->dphi;
    x[HELI_THETA] = v->theta;
    x[HELI_DTHETA] = v->dtheta;
    x[HELI_OMEGA1] = v->omega1;
    x[HELI_OMEGA2] = v->omega2;
}

static FmuInteger saturated(long n)
{
    return n > 2147483647L ? (FmuInteger)2147483647L : (FmuInteger)n;
}

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    d->h_next = 0.0;
    d->steps = 0;
    d->evaluations = 0;
    d->on_stop = 0;
    d->impacts = 0;
    refresh_parameters(d);
}

FmuStatus model_validate(FmuInstance *inst, const ModelData *d)
{
    ModelData tmp = *d;
    double a, b, c, min_d11;
    refresh_parameters(&tmp);
    if (!(tmp.q.m > 0.0)) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR,
                "m = m_l + m1 + m2 + m_w = %g: the arm needs a positive total mass", tmp.q.m);
        return FMU_ERROR;
    }
    /* D11(theta) = [cos sin] [[J_L + J_A, -h m l_c], [-h m l_c, h^2 m + J_A]] [cos sin]^T */
    a = tmp.q.J_L + tmp.p.J_A;
    b = -tmp.p.h * tmp.q.m * tmp.q.l_c;
    c = tmp.p.h * tmp.p.h * tmp.q.m + tmp.p.J_A;
    min_d11 = 0.5 * ((a + c) - sqrt((a - c) * (a - c) + 4.0 * b * b));
    if (!(min_d11 > 1e-12 * (a + c))) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR,
                "the azimuth inertia D11(theta) reaches %g kg.m2 (h = %g, J_A = %g, J_L = %g, "
                "l_c = %g): it must stay positive for every theta; use h > 0 or J_A > 0",
                min_d11, tmp.p.h, tmp.p.J_A, tmp.q.J_L, tmp.q.l_c);
        return FMU_ERROR;
    }
    if (!(tmp.v.theta_min < tmp.v.theta_max)) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR,
                "the end stops theta_min = %g rad and theta_max = %g rad: theta_min must be "
                "below theta_max", tmp.v.theta_min, tmp.v.theta_max);
        return FMU_ERROR;
    }
    return FMU_OK;
}

void model_calculate(FmuInstance *inst, ModelData *d)
{
    double x[HELI_N_STATES], y[HELI_N_OUTPUTS], u[2], dx[HELI_N_STATES];
    ModelVariables *v = &d->v;
    (void)inst;
    refresh_parameters(d);
    v->m = d->q.m;
    v->J_L = d->q.J_L;
    v->l_c = d->q.l_c;
    state_of(v, x);
    u[0] = v->u1;
    u[1] = v->u2;
    /* the event indicators (fmu_event_indicator_vr: the framework's GetEventIndicators
       reads them): without stops 1.0, never an event; in flight the distances to the stops */
    v->stop_lower_indicator = v->end_stops ? v->theta - v->theta_min : 1.0;
    v->stop_upper_indicator = v->end_stops ? v->theta_max - v->theta : 1.0;
    if (v->end_stops && d->on_stop != 0) {
        /* resting: theta at the stop and dtheta = 0 in the equations, both held; the
           indicator of that stop is the acceleration into it, the other one the span */
        StopContext c;
        double into;
        stop_context(d, &c);
        into = (double)d->on_stop * resting_derivatives(&c, d->on_stop, x, dx);
        v->stop_lower_indicator = d->on_stop < 0 ? into : v->theta_max - v->theta_min;
        v->stop_upper_indicator = d->on_stop > 0 ? into : v->theta_max - v->theta_min;
        x[HELI_THETA] = stop_angle(&c, d->on_stop);
        x[HELI_DTHETA] = 0.0;
    } else {
        heli_derivatives(&d->p, &d->q, x, u, dx);
    }
    v->der_phi = dx[HELI_PHI];
    v->der_dphi = dx[HELI_DPHI];
    v->der_theta = dx[HELI_THETA];
    v->der_dtheta = dx[HELI_DTHETA];
    v->der_omega1 = dx[HELI_OMEGA1];
    v->der_omega2 = dx[HELI_OMEGA2];
    heli_outputs(&d->p, &d->q, x, y);
    v->F1 = y[HELI_OUT_F1];
    v->F2 = y[HELI_OUT_F2];
    v->tau_phi = y[HELI_OUT_TAU_PHI];
    v->tau_theta = y[HELI_OUT_TAU_THETA];
    v->E_kin = y[HELI_OUT_E_KIN];
    v->E_pot = y[HELI_OUT_E_POT];
    v->E = y[HELI_OUT_E];
    v->p_phi = y[HELI_OUT_P_PHI];
    v->solver_steps = saturated(d->steps);
    v->rhs_evaluations = saturated(d->evaluations);
    v->on_stop = (FmuInteger)d->on_stop;
    v->stop_impacts = saturated(d->impacts);
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    (void)t;
    refresh_parameters(d);
    d->h_next = 0.0;
    d->on_stop = 0;
    d->impacts = 0;
    if (d->v.end_stops) {
        StopContext c;
        double x[HELI_N_STATES];
        if (!(d->v.theta >= d->v.theta_min && d->v.theta <= d->v.theta_max)) {
            fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR,
                    "theta = %g rad lies outside the end stops [theta_min, theta_max] = "
                    "[%g, %g] rad: start theta between the stops, or set end_stops = false",
                    d->v.theta, d->v.theta_min, d->v.theta_max);
            return FMU_ERROR;
        }
        /* starting on a stop: moving into it is an impact, at rest it may rest there */
        stop_context(d, &c);
        state_of(&d->v, x);
        (void)arrive(&c, d->v.restitution, x, &d->impacts);
        d->on_stop = c.on_stop;
        set_state(&d->v, x);
        if (d->on_stop != 0) {
            fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "the arm starts resting on the %s stop",
                    d->on_stop < 0 ? "lower" : "upper");
        }
    }
    return FMU_OK;
}

/* The Co-Simulation step with end stops: integrate from event to event (located on the
   dense output), applying impacts, rests and take-offs. */
static FmuStatus do_step_with_stops(FmuInstance *inst, ModelData *d, double t, double h)
{
    double x[HELI_N_STATES], t_now = t, t_end = t + h, t_event = t;
    StopContext c;
    Dopri5Counters counters = {0, 0, 0};
    Dopri5Result result = DOPRI5_OK;
    long events = 0, impacts = d->impacts;
    stop_context(d, &c);
    state_of(&d->v, x);
    if (c.on_stop != 0 && stop_condition(&c, t, x)) {
        (void)take_off(&c, x); /* resting, and the acceleration already points away */
    }
    while (t_now < t_end) {
        result = dopri5_integrate_events(stop_rhs, &c, HELI_N_STATES, x, t_now, t_end,
                                         inst->s.tolerance, inst->s.tolerance, &d->h_next,
                                         MAX_INTERNAL_STEPS, &counters, stop_condition, &c,
                                         &t_event);
        if (result != DOPRI5_EVENT) {
            break;
        }
        if (++events > MAX_STOP_EVENTS) {
            d->evaluations += counters.evaluations + c.evaluations;
            d->steps += counters.steps;
            fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                    "fmi2DoStep: more than %ld impacts and take-offs of the end stops between "
                    "t = %.12g and %.12g; the state stays at t = %.12g", MAX_STOP_EVENTS, t,
                    t_end, t);
            return FMU_DISCARD;
        }
        t_now = t_event;
        if (c.on_stop == 0) {
            (void)arrive(&c, d->v.restitution, x, &impacts);
        } else {
            (void)take_off(&c, x);
        }
        fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "t = %.15g: %s (theta = %.15g, dtheta = %.15g)",
                t_now, c.on_stop != 0 ? "the arm rests on a stop" : "end stop",
                x[HELI_THETA], x[HELI_DTHETA]);
    }
    d->evaluations += counters.evaluations + c.evaluations;
    d->steps += counters.steps;
    if (result != DOPRI5_OK) {
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "fmi2DoStep: the step from t = %.12g to %.12g failed: %s (theta = %g, dphi = %g); "
                "the state stays at t = %.12g", t, t_end, dopri5_result_text(result),
                d->v.theta, d->v.dphi, t);
        return FMU_DISCARD;
    }
    set_state(&d->v, x);
    d->on_stop = c.on_stop;
    d->impacts = impacts;
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    double x[HELI_N_STATES];
    RhsContext ctx;
    Dopri5Counters counters = {0, 0, 0};
    Dopri5Result result;
    ModelVariables *v = &d->v;
    if (v->end_stops) {
        return do_step_with_stops(inst, d, t, h);
    }
    ctx.p = &d->p;
    ctx.q = &d->q;
    ctx.u[0] = v->u1;
    ctx.u[1] = v->u2;
    state_of(v, x);
    result = dopri5_integrate(rhs, &ctx, HELI_N_STATES, x, t, t + h, inst->s.tolerance,
                              inst->s.tolerance, &d->h_next, MAX_INTERNAL_STEPS, &counters);
    d->evaluations += counters.evaluations;
    d->steps += counters.steps;
    if (result != DOPRI5_OK) {
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "fmi2DoStep: the step from t = %.12g to %.12g failed: %s (theta = %g, dphi = %g); "
                "the state stays at t = %.12g", t, t + h, dopri5_result_text(result), v->theta,
                v->dphi, t);
        return FMU_DISCARD;
    }
    set_state(v, x);
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    (void)next_time;
    *next_defined = 0; /* no time events */
    if (d->v.end_stops) {
        StopContext c;
        double x[HELI_N_STATES], dx[HELI_N_STATES];
        int changed;
        long impacts = d->impacts;
        stop_context(d, &c);
        state_of(&d->v, x);
        if (c.on_stop == 0) {
            changed = arrive(&c, d->v.restitution, x, &d->impacts);
        } else if (!((double)c.on_stop * resting_derivatives(&c, c.on_stop, x, dx) > 0.0)) {
            changed = take_off(&c, x);
        } else {
            /* still resting: theta and dtheta back on the stop should they have drifted */
            double before[HELI_N_STATES];
            memcpy(before, x, sizeof(before));
            x[HELI_THETA] = stop_angle(&c, c.on_stop);
            x[HELI_DTHETA] = 0.0;
            changed = memcmp(before, x, sizeof(before)) != 0;
        }
        if (changed || c.on_stop != d->on_stop) {
            fmu_log(inst, FMU_OK, FMU_LOG_EVENTS,
                    "t = %.15g: %s (theta = %.15g, dtheta = %.15g)", t,
                    c.on_stop != 0 ? "the arm rests on a stop"
                    : d->on_stop != 0 ? "the arm leaves its stop"
                    : impacts != d->impacts ? "impact on an end stop" : "end stop", x[HELI_THETA],
                    x[HELI_DTHETA]);
            set_state(&d->v, x);
            d->on_stop = c.on_stop;
            fmu_continuous_states_changed(inst);
        }
    }
    return FMU_OK;
}

/* Row of the Jacobian for an unknown, or -1 - i for the state x[i] (an output too). */
static int jacobian_row(FmuValueReference vr)
{
    switch (vr) {
    case VR_der_phi: return HELI_JAC_ROW_DER_PHI;
    case VR_der_dphi: return HELI_JAC_ROW_DER_DPHI;
    case VR_der_theta: return HELI_JAC_ROW_DER_THETA;
    case VR_der_dtheta: return HELI_JAC_ROW_DER_DTHETA;
    case VR_der_omega1: return HELI_JAC_ROW_DER_OMEGA1;
    case VR_der_omega2: return HELI_JAC_ROW_DER_OMEGA2;
    case VR_F1: return HELI_JAC_ROW_OUT_F1;
    case VR_F2: return HELI_JAC_ROW_OUT_F2;
    case VR_tau_phi: return HELI_JAC_ROW_OUT_TAU_PHI;
    case VR_tau_theta: return HELI_JAC_ROW_OUT_TAU_THETA;
    case VR_E_kin: return HELI_JAC_ROW_OUT_E_KIN;
    case VR_E_pot: return HELI_JAC_ROW_OUT_E_POT;
    case VR_E: return HELI_JAC_ROW_OUT_E;
    case VR_p_phi: return HELI_JAC_ROW_OUT_P_PHI;
    case VR_phi: return -1 - HELI_PHI;
    case VR_dphi: return -1 - HELI_DPHI;
    case VR_theta: return -1 - HELI_THETA;
    case VR_dtheta: return -1 - HELI_DTHETA;
    case VR_omega1: return -1 - HELI_OMEGA1;
    case VR_omega2: return -1 - HELI_OMEGA2;
    default: return HELI_JAC_ROWS; /* not an unknown; the framework has ruled this out */
    }
}

static int jacobian_column(FmuValueReference vr)
{
    switch (vr) {
    case VR_phi: return HELI_JAC_COL_PHI;
    case VR_dphi: return HELI_JAC_COL_DPHI;
    case VR_theta: return HELI_JAC_COL_THETA;
    case VR_dtheta: return HELI_JAC_COL_DTHETA;
    case VR_omega1: return HELI_JAC_COL_OMEGA1;
    case VR_omega2: return HELI_JAC_COL_OMEGA2;
    case VR_u1: return HELI_JAC_COL_U1;
    case VR_u2: return HELI_JAC_COL_U2;
    default: return HELI_JAC_COLS;
    }
}

FmuStatus model_directional_derivative(FmuInstance *inst, ModelData *d,
                                        const FmuValueReference unknown[], size_t n_unknown,
                                        const FmuValueReference known[], size_t n_known,
                                        const double dv_known[], double dv_unknown[])
{
    double x[HELI_N_STATES], u[2], J[HELI_JAC_ROWS][HELI_JAC_COLS];
    size_t i, j;
    refresh_parameters(d);
    state_of(&d->v, x);
    u[0] = d->v.u1;
    u[1] = d->v.u2;
    if (d->v.end_stops && d->on_stop != 0) {
        x[HELI_THETA] = d->on_stop < 0 ? d->v.theta_min : d->v.theta_max;
        x[HELI_DTHETA] = 0.0;
    }
    heli_jacobian(&d->p, &d->q, x, u, J);
    if (d->v.end_stops && d->on_stop != 0) {
        /* resting: theta and dtheta are held, and nothing depends on their values */
        for (i = 0; i < HELI_JAC_ROWS; i++) {
            for (j = 0; j < HELI_JAC_COLS; j++) {
                if (i == HELI_JAC_ROW_DER_THETA || i == HELI_JAC_ROW_DER_DTHETA ||
                    j == HELI_JAC_COL_THETA || j == HELI_JAC_COL_DTHETA) {
                    J[i][j] = 0.0;
                }
            }
        }
    }
    for (i = 0; i < n_unknown; i++) {
        int row = jacobian_row(unknown[i]);
        double sum = 0.0;
        if (row >= HELI_JAC_ROWS) {
            fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR, "value reference %u is not an unknown",
                    (unsigned)unknown[i]);
            return FMU_ERROR;
        }
        for (j = 0; j < n_known; j++) {
            int col = jacobian_column(known[j]);
            if (col >= HELI_JAC_COLS) {
                fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR, "value reference %u is not a known",
                        (unsigned)known[j]);
                return FMU_ERROR;
            }
            if (row >= 0) {
                sum += J[row][col] * dv_known[j];
            } else if (col == -1 - row) {
                sum += dv_known[j]; /* d x[i] / d x[i] */
            }
        }
        dv_unknown[i] = sum;
    }
    return FMU_OK;
}
