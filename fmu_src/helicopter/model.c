/* Helicopter.fmu: parameter checks, outputs, the state derivatives (Model Exchange), the
   directional derivatives and the Co-Simulation step, around the generated dynamics. */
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
    heli_derivatives(&d->p, &d->q, x, u, dx);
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
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    (void)inst;
    (void)t;
    refresh_parameters(d);
    d->h_next = 0.0;
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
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
        fmu_log(inst, FMU_DISCARD, FMU_LOG_DISCARD,
                "fmi2DoStep: the step from t = %.12g to %.12g failed: %s (theta = %g, dphi = %g); "
                "the state stays at t = %.12g", t, t + h, dopri5_result_text(result), v->theta,
                v->dphi, t);
        return FMU_DISCARD;
    }
    v->phi = x[HELI_PHI];
    v->dphi = x[HELI_DPHI];
    v->theta = x[HELI_THETA];
    v->dtheta = x[HELI_DTHETA];
    v->omega1 = x[HELI_OMEGA1];
    v->omega2 = x[HELI_OMEGA2];
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    (void)inst;
    (void)d;
    (void)t;
    (void)next_time;
    *next_defined = 0; /* purely continuous: no events */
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
    heli_jacobian(&d->p, &d->q, x, u, J);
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
