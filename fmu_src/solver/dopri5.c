/* Dormand-Prince 5(4) with local extrapolation (the 5th-order solution is propagated) and
   the classical step-size controller; coefficients from Dormand & Prince (1980) as given in
   Hairer, Norsett & Wanner, Solving ODEs I, Table 5.2. */
#include "dopri5.h"

#include <math.h>
#include <string.h>

static const double c2 = 1.0 / 5.0, c3 = 3.0 / 10.0, c4 = 4.0 / 5.0, c5 = 8.0 / 9.0;
static const double a21 = 1.0 / 5.0;
static const double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
static const double a41 = 44.0 / 45.0, a42 = -56.0 / 15.0, a43 = 32.0 / 9.0;
static const double a51 = 19372.0 / 6561.0, a52 = -25360.0 / 2187.0, a53 = 64448.0 / 6561.0,
                    a54 = -212.0 / 729.0;
static const double a61 = 9017.0 / 3168.0, a62 = -355.0 / 33.0, a63 = 46732.0 / 5247.0,
                    a64 = 49.0 / 176.0, a65 = -5103.0 / 18656.0;
static const double b1 = 35.0 / 384.0, b3 = 500.0 / 1113.0, b4 = 125.0 / 192.0,
                    b5 = -2187.0 / 6784.0, b6 = 11.0 / 84.0;
/* dense output (Hairer, Norsett & Wanner I, II.6, dopri5.f): the 4th-order continuous
   extension y(t_old + s h) = r1 + s (r2 + (1 - s) (r3 + s (r4 + (1 - s) r5))) */
static const double dd1 = -12715105075.0 / 11282082432.0, dd3 = 87487479700.0 / 32700410799.0,
                    dd4 = -10690763975.0 / 1880347072.0, dd5 = 701980252875.0 / 199316789632.0,
                    dd6 = -1453857185.0 / 822651844.0, dd7 = 69997945.0 / 29380423.0;
/* b - b_hat: the difference between the 5th- and the embedded 4th-order weights */
static const double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0, e4 = 71.0 / 1920.0,
                    e5 = -17253.0 / 339200.0, e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;

static const double safety = 0.9, fac_min = 0.2, fac_max = 5.0;

typedef struct {
    Dopri5Rhs f;
    void *ctx;
    size_t n;
    Dopri5Counters *counters;
} System;

static void eval(const System *sys, double t, const double *x, double *dx)
{
    sys->f(sys->ctx, t, x, dx);
    sys->counters->evaluations++;
}

static double rms_norm(size_t n, const double *v, const double *scale)
{
    double sum = 0.0;
    size_t i;
    for (i = 0; i < n; i++) {
        double r = v[i] / scale[i];
        sum += r * r;
    }
    return sqrt(sum / (double)n);
}

/* Hairer's starting-step heuristic (Solving ODEs I, II.4). */
static double initial_step(const System *sys, double t, const double *x, const double *dx0,
                           double rtol, double atol, double span)
{
    double scale[DOPRI5_MAX_N], x1[DOPRI5_MAX_N], dx1[DOPRI5_MAX_N], diff[DOPRI5_MAX_N];
    double d0, d1, d2, h0, h1;
    size_t i;
    for (i = 0; i < sys->n; i++) {
        scale[i] = atol + rtol * fabs(x[i]);
    }
    d0 = rms_norm(sys->n, x, scale);
    d1 = rms_norm(sys->n, dx0, scale);
    h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    if (h0 > span) {
        h0 = span;
    }
    for (i = 0; i < sys->n; i++) {
        x1[i] = x[i] + h0 * dx0[i];
    }
    eval(sys, t + h0, x1, dx1);
    for (i = 0; i < sys->n; i++) {
        diff[i] = dx1[i] - dx0[i];
    }
    d2 = rms_norm(sys->n, diff, scale) / h0;
    if (!isfinite(d2)) {
        return h0 * 1e-3;
    }
    h1 = (d1 > d2 ? d1 : d2) <= 1e-15 ? fmax(1e-6, h0 * 1e-3)
                                       : pow(0.01 / (d1 > d2 ? d1 : d2), 1.0 / 5.0);
    return fmin(100.0 * h0, h1);
}

static int all_finite(size_t n, const double *v)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (!isfinite(v[i])) {
            return 0;
        }
    }
    return 1;
}

/* An event condition and where the first event was found. */
typedef struct {
    Dopri5Condition condition;
    void *ctx;
    double t;             /* the event's instant */
    double x[DOPRI5_MAX_N]; /* the state there */
} Events;

/* The dense output of the accepted step from (t_old, y) of size step at fraction s. */
static void dense(size_t n, double s, double r[5][DOPRI5_MAX_N], double *out)
{
    double s1 = 1.0 - s;
    size_t i;
    for (i = 0; i < n; i++) {
        out[i] = r[0][i] + s * (r[1][i] + s1 * (r[2][i] + s * (r[3][i] + s1 * r[4][i])));
    }
}

/* After the step from t_old to t_new (y to y_new, stages k): does the condition hold inside
   it? Then the earliest instant (bisection on the dense output) goes into ev. */
static int find_event(Events *ev, size_t n, double t_old, double t_new, double step,
                      const double *y, const double *y_new, const double *k1, const double *k3,
                      const double *k4, const double *k5, const double *k6, const double *k7)
{
    static const double fractions[4] = {0.25, 0.5, 0.75, 1.0};
    double r[5][DOPRI5_MAX_N], xs[DOPRI5_MAX_N];
    double ta, tb;
    size_t i, j;
    for (i = 0; i < n; i++) {
        double ydiff = y_new[i] - y[i], bspl = step * k1[i] - ydiff;
        r[0][i] = y[i];
        r[1][i] = ydiff;
        r[2][i] = bspl;
        r[3][i] = ydiff - step * k7[i] - bspl;
        r[4][i] = step * (dd1 * k1[i] + dd3 * k3[i] + dd4 * k4[i] + dd5 * k5[i] + dd6 * k6[i] +
                          dd7 * k7[i]);
    }
    ta = t_old;
    tb = t_new;
    for (j = 0; j < 4; j++) {
        double tj = j == 3 ? t_new : t_old + fractions[j] * step;
        if (j == 3) {
            memcpy(xs, y_new, n * sizeof(double));
        } else {
            dense(n, fractions[j], r, xs);
        }
        if (ev->condition(ev->ctx, tj, xs)) {
            tb = tj;
            memcpy(ev->x, xs, n * sizeof(double));
            break;
        }
        ta = tj;
    }
    if (j == 4) {
        return 0;
    }
    for (;;) {
        double mid = ta + 0.5 * (tb - ta);
        if (!(mid > ta && mid < tb)) {
            break;
        }
        dense(n, (mid - t_old) / step, r, xs);
        if (ev->condition(ev->ctx, mid, xs)) {
            tb = mid;
            memcpy(ev->x, xs, n * sizeof(double));
        } else {
            ta = mid;
        }
    }
    ev->t = tb;
    return 1;
}

static Dopri5Result integrate(Dopri5Rhs f, void *ctx, size_t n, double *x, double t0, double t1,
                              double rtol, double atol, double *h_next, long max_steps,
                              Dopri5Counters *counters, Events *ev)
{
    System sys;
    double y[DOPRI5_MAX_N], y_new[DOPRI5_MAX_N], tmp[DOPRI5_MAX_N], err[DOPRI5_MAX_N];
    double scale[DOPRI5_MAX_N];
    double k1[DOPRI5_MAX_N], k2[DOPRI5_MAX_N], k3[DOPRI5_MAX_N], k4[DOPRI5_MAX_N];
    double k5[DOPRI5_MAX_N], k6[DOPRI5_MAX_N], k7[DOPRI5_MAX_N];
    double t = t0, h;
    long steps = 0;
    int last_rejected = 0, last_nonfinite = 0;
    size_t i;

    if (f == NULL || x == NULL || h_next == NULL || counters == NULL || n == 0 ||
        n > DOPRI5_MAX_N || !(t1 > t0) || !(rtol > 0.0) || !(atol > 0.0) || max_steps <= 0) {
        return DOPRI5_BAD_ARGUMENT;
    }
    sys.f = f;
    sys.ctx = ctx;
    sys.n = n;
    sys.counters = counters;
    memcpy(y, x, n * sizeof(double));
    if (!all_finite(n, y)) {
        return DOPRI5_NONFINITE;
    }
    eval(&sys, t, y, k1);
    if (!all_finite(n, k1)) {
        return DOPRI5_NONFINITE;
    }
    h = *h_next > 0.0 && isfinite(*h_next) ? *h_next
                                           : initial_step(&sys, t, y, k1, rtol, atol, t1 - t0);

    while (t < t1) {
        double h_min = 1e-13 * fmax(1.0, fabs(t));
        double remaining = t1 - t;
        double step, e, fac;
        int last;
        if (steps >= max_steps) {
            return DOPRI5_TOO_MANY_STEPS;
        }
        if (h < h_min) {
            return last_nonfinite ? DOPRI5_NONFINITE : DOPRI5_STEP_TOO_SMALL;
        }
        /* a step that would leave a sliver shorter than h_min is stretched to the end */
        last = h >= remaining - h_min;
        step = last ? remaining : h;

        for (i = 0; i < n; i++) tmp[i] = y[i] + step * a21 * k1[i];
        eval(&sys, t + c2 * step, tmp, k2);
        for (i = 0; i < n; i++) tmp[i] = y[i] + step * (a31 * k1[i] + a32 * k2[i]);
        eval(&sys, t + c3 * step, tmp, k3);
        for (i = 0; i < n; i++) tmp[i] = y[i] + step * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
        eval(&sys, t + c4 * step, tmp, k4);
        for (i = 0; i < n; i++)
            tmp[i] = y[i] + step * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
        eval(&sys, t + c5 * step, tmp, k5);
        for (i = 0; i < n; i++)
            tmp[i] = y[i] + step * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] +
                                    a65 * k5[i]);
        eval(&sys, t + step, tmp, k6);
        for (i = 0; i < n; i++)
            y_new[i] = y[i] + step * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] +
                                      b6 * k6[i]);
        eval(&sys, t + step, y_new, k7);
        for (i = 0; i < n; i++) {
            err[i] = step * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i] + e6 * k6[i] +
                             e7 * k7[i]);
            scale[i] = atol + rtol * fmax(fabs(y[i]), fabs(y_new[i]));
        }
        e = rms_norm(n, err, scale);

        if (!isfinite(e) || !all_finite(n, k7)) {
            last_nonfinite = 1;
            last_rejected = 1;
            counters->rejected++;
            steps++;
            h = step * fac_min;
            continue;
        }
        last_nonfinite = 0;
        fac = e > 0.0 ? safety * pow(e, -1.0 / 5.0) : fac_max;
        fac = fmin(last_rejected ? 1.0 : fac_max, fmax(fac_min, fac));
        steps++;
        if (e <= 1.0) {
            double t_old = t;
            t = last ? t1 : t + step;
            counters->steps++;
            last_rejected = 0;
            /* a step shortened to hit t1 does not shrink the proposal for the next call */
            h = last && step < h ? fmax(h, step * fac) : step * fac;
            if (ev != NULL &&
                find_event(ev, n, t_old, t, step, y, y_new, k1, k3, k4, k5, k6, k7)) {
                memcpy(x, ev->x, n * sizeof(double));
                *h_next = h;
                return DOPRI5_EVENT;
            }
            memcpy(y, y_new, n * sizeof(double));
            memcpy(k1, k7, n * sizeof(double)); /* first-same-as-last */
        } else {
            counters->rejected++;
            last_rejected = 1;
            h = step * fac;
        }
    }
    memcpy(x, y, n * sizeof(double));
    *h_next = h;
    return DOPRI5_OK;
}

Dopri5Result dopri5_integrate(Dopri5Rhs f, void *ctx, size_t n, double *x, double t0, double t1,
                              double rtol, double atol, double *h_next, long max_steps,
                              Dopri5Counters *counters)
{
    return integrate(f, ctx, n, x, t0, t1, rtol, atol, h_next, max_steps, counters, NULL);
}

Dopri5Result dopri5_integrate_events(Dopri5Rhs f, void *ctx, size_t n, double *x, double t0,
                                     double t1, double rtol, double atol, double *h_next,
                                     long max_steps, Dopri5Counters *counters,
                                     Dopri5Condition condition, void *condition_ctx,
                                     double *t_event)
{
    Events ev;
    Dopri5Result result;
    if (condition == NULL || t_event == NULL) {
        return DOPRI5_BAD_ARGUMENT;
    }
    ev.condition = condition;
    ev.ctx = condition_ctx;
    ev.t = t1;
    result = integrate(f, ctx, n, x, t0, t1, rtol, atol, h_next, max_steps, counters, &ev);
    *t_event = ev.t;
    return result;
}

const char *dopri5_result_text(Dopri5Result result)
{
    switch (result) {
    case DOPRI5_OK:
        return "ok";
    case DOPRI5_TOO_MANY_STEPS:
        return "the internal step limit was reached";
    case DOPRI5_STEP_TOO_SMALL:
        return "the step size fell below the time resolution";
    case DOPRI5_NONFINITE:
        return "the solution became non-finite";
    case DOPRI5_BAD_ARGUMENT:
        return "invalid arguments";
    case DOPRI5_EVENT:
        return "stopped at an event";
    }
    return "unknown result";
}
