/* Helicopter.fmu: parameter checks, outputs and the step, around the generated dynamics. */
#include <math.h>

#include "dopri5.h"
#include "dynamics.h"
#include "fmu_framework.h"

#define MAX_INTERNAL_STEPS 200000L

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

static fmi2Integer saturated(long n)
{
    return n > 2147483647L ? (fmi2Integer)2147483647L : (fmi2Integer)n;
}

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    d->h_next = 0.0;
    d->steps = 0;
    d->evaluations = 0;
    refresh_parameters(d);
}

fmi2Status model_validate(FmuInstance *inst, const ModelData *d)
{
    ModelData tmp = *d;
    double a, b, c, min_d11;
    refresh_parameters(&tmp);
    if (!(tmp.q.m > 0.0)) {
        fmu_log(inst, fmi2Error, FMU_LOG_ERROR,
                "m = m_l + m1 + m2 + m_w = %g: the arm needs a positive total mass", tmp.q.m);
        return fmi2Error;
    }
    /* D11(theta) = [cos sin] [[J_L + J_A, -h m l_c], [-h m l_c, h^2 m + J_A]] [cos sin]^T */
    a = tmp.q.J_L + tmp.p.J_A;
    b = -tmp.p.h * tmp.q.m * tmp.q.l_c;
    c = tmp.p.h * tmp.p.h * tmp.q.m + tmp.p.J_A;
    min_d11 = 0.5 * ((a + c) - sqrt((a - c) * (a - c) + 4.0 * b * b));
    if (!(min_d11 > 1e-12 * (a + c))) {
        fmu_log(inst, fmi2Error, FMU_LOG_ERROR,
                "the azimuth inertia D11(theta) reaches %g kg.m2 (h = %g, J_A = %g, J_L = %g, "
                "l_c = %g): it must stay positive for every theta; use h > 0 or J_A > 0",
                min_d11, tmp.p.h, tmp.p.J_A, tmp.q.J_L, tmp.q.l_c);
        return fmi2Error;
    }
    return fmi2OK;
}

void model_calculate(FmuInstance *inst, ModelData *d)
{
    double x[HELI_N_STATES], y[HELI_N_OUTPUTS];
    ModelVariables *v = &d->v;
    (void)inst;
    refresh_parameters(d);
    v->m = d->q.m;
    v->J_L = d->q.J_L;
    v->l_c = d->q.l_c;
    state_of(v, x);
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
}

fmi2Status model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    (void)inst;
    (void)t;
    refresh_parameters(d);
    d->h_next = 0.0;
    return fmi2OK;
}

fmi2Status model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    double x[HELI_N_STATES];
    RhsContext ctx;
    Dopri5Counters counters = {0, 0, 0};
    Dopri5Result result;
    ModelVariables *v = &d->v;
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
        fmu_log(inst, fmi2Discard, FMU_LOG_DISCARD,
                "fmi2DoStep: the step from t = %.12g to %.12g failed: %s (theta = %g, dphi = %g); "
                "the state stays at t = %.12g", t, t + h, dopri5_result_text(result), v->theta,
                v->dphi, t);
        return fmi2Discard;
    }
    v->phi = x[HELI_PHI];
    v->dphi = x[HELI_DPHI];
    v->theta = x[HELI_THETA];
    v->dtheta = x[HELI_DTHETA];
    v->omega1 = x[HELI_OMEGA1];
    v->omega2 = x[HELI_OMEGA2];
    return fmi2OK;
}
