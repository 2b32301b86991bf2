/* Controller.fmu: runs the sampled controller of controller_core.c (mode 0, PID) or lqg.c
   (mode 1, LQG) inside fmi2DoStep.

   At every sample instant t_k = startTime + k*Ts that falls in [t, t + h) of a step the
   controller samples its inputs (held over the step) and computes (u1, u2); the outputs
   show the latest sample at the end of the step and hold until the next one. The outputs
   do not depend on the inputs within a step (no direct feedthrough).

   Model Exchange: every sample instant is a time event; fmi2NewDiscreteStates at t_k
   samples the inputs set for t_k, and the outputs hold until the next event. */
#include <math.h>
#include <string.h>

#include "controller_core.h"
#include "fmu_framework.h"
#include "lqg.h"

#define MODE_LQG 1

/* Every Real field of CtrlParams, named as the FMU parameter. */
#define CTRL_REAL_PARAMETERS                                                                 \
    X(Ts) X(wf_theta) X(wf_phi) X(Kp_theta) X(Ki_theta) X(Kd_theta) X(Tf_theta) X(tr_theta) \
    X(Imax_theta) X(vmax_theta) X(ereset_theta) X(Kp_phi) X(Ki_phi) X(Kd_phi) X(Tf_phi)     \
    X(tr_phi) X(Imax_phi) X(vmax_phi) X(ereset_phi) X(u1_min) X(u1_max) X(u2_min)         \
    X(u2_max) X(l1) X(l2) X(m_l) X(h) X(m_w) X(l_w) X(m1) X(m2) X(T1) X(T2) X(k1) X(k2)     \
    X(C1) X(C2) X(D1) X(D2) X(J_A) X(g)

static void params_of(const ModelVariables *v, CtrlParams *p)
{
#define X(name) p->name = v->name;
    CTRL_REAL_PARAMETERS
#undef X
    p->corrected = v->corrected ? 1 : 0;
    p->rotors_at_rest = v->rotors_at_rest ? 1 : 0;
}

/* The LQG matrices are runs of consecutive Real variables of the interface table, row-major,
   in the order helirig/design/lqg.py writes them; the typedefs fail to compile if a run has
   not the length of its matrix. */
#define LQG_RUN(first, last, n) \
    typedef char lqg_run_##first[(VR_##last - VR_##first + 1 == (n)) ? 1 : -1]
LQG_RUN(K_u1_phi, K_u2_ztheta, LQG_NU * (LQG_NX + LQG_NZ));
LQG_RUN(L_phi_phi, L_omega2_theta, LQG_NX * LQG_NY);
LQG_RUN(Ad_phi_phi, Ad_omega2_omega2, LQG_NX * LQG_NX);
LQG_RUN(Bd_phi_u1, Bd_omega2_u2, LQG_NX * LQG_NU);
LQG_RUN(C_phi_phi, C_theta_omega2, LQG_NY * LQG_NX);
LQG_RUN(x0_phi, x0_omega2, LQG_NX);
LQG_RUN(u0_u1, u0_u2, LQG_NU);
LQG_RUN(Nx_phi_r_phi, Nx_omega2_d3r_theta, LQG_NX * LQG_NR);
LQG_RUN(Nu_u1_r_phi, Nu_u2_d3r_theta, LQG_NU * LQG_NR);
#undef LQG_RUN

static void copy_run(const ModelVariables *v, int first, double *out, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        memcpy(&out[i], (const char *)v + fmu_variable_table[first + i].offset, sizeof(double));
    }
}

static void lqg_params_of(const ModelVariables *v, LqgParams *q)
{
    copy_run(v, VR_K_u1_phi, &q->K[0][0], LQG_NU * (LQG_NX + LQG_NZ));
    copy_run(v, VR_L_phi_phi, &q->L[0][0], LQG_NX * LQG_NY);
    copy_run(v, VR_Ad_phi_phi, &q->Ad[0][0], LQG_NX * LQG_NX);
    copy_run(v, VR_Bd_phi_u1, &q->Bd[0][0], LQG_NX * LQG_NU);
    copy_run(v, VR_C_phi_phi, &q->C[0][0], LQG_NY * LQG_NX);
    copy_run(v, VR_x0_phi, q->x0, LQG_NX);
    copy_run(v, VR_u0_u1, q->u0, LQG_NU);
    copy_run(v, VR_Nx_phi_r_phi, &q->Nx[0][0], LQG_NX * LQG_NR);
    copy_run(v, VR_Nu_u1_r_phi, &q->Nu[0][0], LQG_NU * LQG_NR);
    q->schedule = v->lqg_schedule ? 1 : 0;
}

static void inputs_of(const ModelVariables *v, CtrlInputs *in)
{
    in->theta_ref = v->theta_ref;
    in->phi_ref = v->phi_ref;
    in->theta_meas = v->theta_meas;
    in->phi_meas = v->phi_meas;
}

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    d->next_k = 0;
}

FmuStatus model_validate(FmuInstance *inst, const ModelData *d)
{
    CtrlParams p;
    LqgParams q;
    char message[256];
    params_of(&d->v, &p);
    lqg_params_of(&d->v, &q);
    if (ctrl_check_params(&p, message, sizeof(message)) != 0
        || (d->v.mode == MODE_LQG && lqg_check_params(&q, message, sizeof(message)) != 0)) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR, "invalid parameter: %s", message);
        return FMU_ERROR;
    }
    return FMU_OK;
}

/* Start of both laws (the one not selected stays unused): the outputs of either are the
   voltages that hold the measured attitude. */
static void init_laws(const ModelData *d, CtrlState *s, LqgState *q, double u[2])
{
    CtrlParams p;
    LqgParams lp;
    CtrlInputs in;
    double u_lqg[2];
    params_of(&d->v, &p);
    lqg_params_of(&d->v, &lp);
    inputs_of(&d->v, &in);
    ctrl_init(&p, s, &in, u);
    lqg_init(&p, &lp, q, &in, u_lqg);
    if (d->v.mode == MODE_LQG) {
        u[0] = u_lqg[0];
        u[1] = u_lqg[1];
    }
}

/* Before step mode the outputs are those ctrl_init gives for the current inputs, so a
   master that propagates values in initialisation mode sees the start voltages. */
void model_calculate(FmuInstance *inst, ModelData *d)
{
    CtrlParams p;
    LqgParams q;
    CtrlState scratch;
    LqgState scratch_lqg;
    double u[2];
    char message[256];
    if (inst->s.state != FMU_STATE_INITIALIZATION) {
        return;
    }
    params_of(&d->v, &p);
    lqg_params_of(&d->v, &q);
    if (ctrl_check_params(&p, message, sizeof(message)) != 0
        || (d->v.mode == MODE_LQG && lqg_check_params(&q, message, sizeof(message)) != 0)) {
        return; /* reported by model_validate when initialisation ends */
    }
    init_laws(d, &scratch, &scratch_lqg, u);
    d->v.u1 = u[0];
    d->v.u2 = u[1];
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    double u[2];
    (void)t;
    init_laws(d, &d->s, &d->q, u);
    d->v.u1 = u[0];
    d->v.u2 = u[1];
    d->next_k = 0;
    fmu_log(inst, FMU_OK, FMU_LOG_EVENTS, "start voltages u1 = %g V, u2 = %g V", u[0], u[1]);
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    CtrlParams p;
    LqgParams q;
    CtrlInputs in;
    double u[2];
    const double end = t + h - fmu_time_epsilon(t + h);
    params_of(&d->v, &p);
    lqg_params_of(&d->v, &q);
    inputs_of(&d->v, &in);
    while (inst->s.start_time + (double)d->next_k * p.Ts < end) {
        if (d->v.mode == MODE_LQG) {
            lqg_sample(&p, &q, &d->q, &in, u);
        } else {
            ctrl_sample(&p, &d->s, &in, u);
        }
        d->v.u1 = u[0];
        d->v.u2 = u[1];
        d->next_k++;
    }
    return FMU_OK;
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    CtrlParams p;
    LqgParams q;
    CtrlInputs in;
    double u[2];
    const double until = t + fmu_time_epsilon(t);
    params_of(&d->v, &p);
    lqg_params_of(&d->v, &q);
    inputs_of(&d->v, &in);
    if ((until - inst->s.start_time) / p.Ts - (double)d->next_k > 1e6) {
        fmu_log(inst, FMU_ERROR, FMU_LOG_ERROR,
                "fmi2NewDiscreteStates: t = %.12g lies more than 1e6 sample instants after the "
                "next one, %.12g; enter event mode at every nextEventTime", t,
                inst->s.start_time + (double)d->next_k * p.Ts);
        return FMU_ERROR;
    }
    while (inst->s.start_time + (double)d->next_k * p.Ts <= until) {
        if (d->v.mode == MODE_LQG) {
            lqg_sample(&p, &q, &d->q, &in, u);
        } else {
            ctrl_sample(&p, &d->s, &in, u);
        }
        d->v.u1 = u[0];
        d->v.u2 = u[1];
        d->next_k++;
    }
    *next_defined = 1;
    *next_time = inst->s.start_time + (double)d->next_k * p.Ts;
    return FMU_OK;
}
