/* The forward-sensitivity integrator of orchestrate.estimate (compiled by
 * orchestrate.run.loop.ccompile, called through ctypes by orchestrate/estimate/kernel.py).
 *
 * The augmented system z = (x, S), S = dx/dq (nx rows, ns columns), is integrated with an
 * embedded Dormand-Prince 5(4) method whose error control covers every component of z:
 *     x' = f(x, u, p)
 *     S' = (df/dx) S + df/dq
 * (df/dx) S is one directional-derivative call per column of S (seed = the column, knowns =
 * the states, unknowns = the derivatives) on the base instance. Column k < np is the
 * parameter q_k: df/dq_k = (f(p + h_k) - f(p - h_k)) / dp[k], evaluated on two further
 * instances initialised with the perturbed parameters (no re-simulation); columns k >= np
 * are initial states (no forcing term).
 * The input is held on [t_i, t_{i+1}); the integration restarts at every sample time. At each
 * sample the outputs y and their sensitivities dy/dq = (dy/dx) S + dy/dq are recorded.
 * Return: 0 success; 1 an FMU call returned Discard, Error or Fatal; 2 a value is not
 * finite; 3 the step size underflowed or the step budget was exhausted. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

typedef int (*set_time_t)(void *, double);
typedef int (*set_real_t)(void *, const unsigned int *, size_t, const double *);
typedef int (*set_states_t)(void *, const double *, size_t);
typedef int (*get_der_t)(void *, double *, size_t);
typedef int (*get_dd_t)(void *, const unsigned int *, size_t, const unsigned int *, size_t,
                        const double *, double *);
typedef int (*get_real_t)(void *, const unsigned int *, size_t, double *);

typedef struct {
    void *c;
    set_time_t set_time;
    set_real_t set_real;
    set_states_t set_states;
    get_der_t get_der;
    get_dd_t get_dd;
    get_real_t get_real;
} inst_t;

#define MAX_INST 129
#define MAX_N 4096
#define MAX_X 64

typedef struct {
    inst_t inst[MAX_INST];
    int ninst, nx, nu, ny, np, ns;
    const unsigned int *dx_vr, *x_vr, *u_vr, *y_vr;
    const double *dp;
    long rhs_count;
} problem_t;

#define CHECK(call) do { if ((call) > 1) return 1; } while (0)

/* the inputs are set once per sample interval on every instance (set_inputs); a point is
   the time and the states */
static int point(const problem_t *P, const inst_t *in, double t, const double *u,
                 const double *x) {
    (void)u;
    CHECK(in->set_time(in->c, t));
    CHECK(in->set_states(in->c, x, (size_t)P->nx));
    return 0;
}

static int set_inputs(const problem_t *P, const double *u) {
    int j;
    if (P->nu == 0) return 0;
    for (j = 0; j < P->ninst; j++)
        CHECK(P->inst[j].set_real(P->inst[j].c, P->u_vr, (size_t)P->nu, u));
    return 0;
}

static int rhs(problem_t *P, double t, const double *u, const double *z, double *dz) {
    int nx = P->nx, s, k, i, r;
    double fp[MAX_X], fm[MAX_X];
    const inst_t *base = &P->inst[0];
    P->rhs_count++;
    if ((r = point(P, base, t, u, z)) != 0) return r;
    CHECK(base->get_der(base->c, dz, (size_t)nx));
    if (P->ns > nx) {          /* fewer calls: the Jacobian by unit seeds, then J S */
        double J[MAX_X * MAX_X], seed[MAX_X];
        for (i = 0; i < nx; i++) seed[i] = 0.0;
        for (k = 0; k < nx; k++) {
            seed[k] = 1.0;
            CHECK(base->get_dd(base->c, P->dx_vr, (size_t)nx, P->x_vr, (size_t)nx, seed,
                               J + k * nx));   /* column k */
            seed[k] = 0.0;
        }
        for (s = 0; s < P->ns; s++) {
            const double *S = z + nx + s * nx;
            double *dS = dz + nx + s * nx;
            for (i = 0; i < nx; i++) {
                double acc = 0.0;
                for (k = 0; k < nx; k++) acc += J[k * nx + i] * S[k];
                dS[i] = acc;
            }
        }
    } else {
        for (s = 0; s < P->ns; s++)
            CHECK(base->get_dd(base->c, P->dx_vr, (size_t)nx, P->x_vr, (size_t)nx,
                               z + nx + s * nx, dz + nx + s * nx));
    }
    for (k = 0; k < P->np; k++) {
        const inst_t *plus = &P->inst[1 + 2 * k], *minus = &P->inst[2 + 2 * k];
        if ((r = point(P, plus, t, u, z)) != 0) return r;
        CHECK(plus->get_der(plus->c, fp, (size_t)nx));
        if ((r = point(P, minus, t, u, z)) != 0) return r;
        CHECK(minus->get_der(minus->c, fm, (size_t)nx));
        for (i = 0; i < nx; i++) dz[nx + k * nx + i] += (fp[i] - fm[i]) / P->dp[k];
    }
    for (i = 0; i < nx * (1 + P->ns); i++)
        if (!isfinite(dz[i])) return 2;
    return 0;
}

static int outputs(problem_t *P, double t, const double *u, const double *z, double *y,
                   double *dy) {
    int ny = P->ny, nx = P->nx, s, k, i, r;
    double yp[MAX_X], ym[MAX_X];
    const inst_t *base = &P->inst[0];
    if (ny == 0) return 0;
    if ((r = point(P, base, t, u, z)) != 0) return r;
    CHECK(base->get_real(base->c, P->y_vr, (size_t)ny, y));
    for (s = 0; s < P->ns; s++)   /* dy[i * ns + s] */
    {
        double col[MAX_X];
        CHECK(base->get_dd(base->c, P->y_vr, (size_t)ny, P->x_vr, (size_t)nx,
                           z + nx + s * nx, col));
        for (i = 0; i < ny; i++) dy[i * P->ns + s] = col[i];
    }
    for (k = 0; k < P->np; k++) {
        const inst_t *plus = &P->inst[1 + 2 * k], *minus = &P->inst[2 + 2 * k];
        if ((r = point(P, plus, t, u, z)) != 0) return r;
        CHECK(plus->get_real(plus->c, P->y_vr, (size_t)ny, yp));
        if ((r = point(P, minus, t, u, z)) != 0) return r;
        CHECK(minus->get_real(minus->c, P->y_vr, (size_t)ny, ym));
        for (i = 0; i < ny; i++) dy[i * P->ns + k] += (yp[i] - ym[i]) / P->dp[k];
    }
    for (i = 0; i < ny; i++) if (!isfinite(y[i])) return 2;
    for (i = 0; i < ny * P->ns; i++) if (!isfinite(dy[i])) return 2;
    return 0;
}

/* Dormand-Prince 5(4) tableau */
static const double c2 = 1.0 / 5, c3 = 3.0 / 10, c4 = 4.0 / 5, c5 = 8.0 / 9;
static const double a21 = 1.0 / 5;
static const double a31 = 3.0 / 40, a32 = 9.0 / 40;
static const double a41 = 44.0 / 45, a42 = -56.0 / 15, a43 = 32.0 / 9;
static const double a51 = 19372.0 / 6561, a52 = -25360.0 / 2187, a53 = 64448.0 / 6561,
                    a54 = -212.0 / 729;
static const double a61 = 9017.0 / 3168, a62 = -355.0 / 33, a63 = 46732.0 / 5247,
                    a64 = 49.0 / 176, a65 = -5103.0 / 18656;
static const double b1 = 35.0 / 384, b3 = 500.0 / 1113, b4 = 125.0 / 192, b5 = -2187.0 / 6784,
                    b6 = 11.0 / 84;
static const double e1 = 71.0 / 57600, e3 = -71.0 / 16695, e4 = 71.0 / 1920,
                    e5 = -17253.0 / 339200, e6 = 22.0 / 525, e7 = -1.0 / 40;

/* stats: [0] rhs evaluations, [1] accepted steps, [2] rejected steps, [3] failing sample */
int sens_integrate(const void *const *handles, const void *const *functions, int ninst,
                   int nx, int nu, int ny, int np, int ns,
                   const unsigned int *dx_vr, const unsigned int *x_vr,
                   const unsigned int *u_vr, const unsigned int *y_vr, const double *dp,
                   int nt, const double *times, const double *u, const double *z0,
                   double rtol, double atol, double h_init, long max_steps,
                   double *Y, double *dY, double *X, long *stats) {
    problem_t P;
    double *z, *zn, *k1, *k2, *k3, *k4, *k5, *k6, *k7, *w, *block;
    int N = nx * (1 + ns), i, j, r;
    long steps = 0, rejected = 0;
    double h = h_init;
    if (ninst > MAX_INST || N > MAX_N || nx > MAX_X || ny > MAX_X || ninst != 1 + 2 * np)
        return 4;
    block = (double *)malloc(sizeof(double) * 10 * (size_t)N);
    if (block == NULL) return 4;
    z = block; zn = z + N; k1 = zn + N; k2 = k1 + N; k3 = k2 + N; k4 = k3 + N;
    k5 = k4 + N; k6 = k5 + N; k7 = k6 + N; w = k7 + N;
    memset(&P, 0, sizeof P);
    for (j = 0; j < ninst; j++) {
        inst_t *in = &P.inst[j];
        in->c = (void *)handles[j];
        /* object pointer -> function pointer through memcpy (ISO C has no cast for it) */
        memcpy(&in->set_time, &functions[6 * j + 0], sizeof in->set_time);
        memcpy(&in->set_real, &functions[6 * j + 1], sizeof in->set_real);
        memcpy(&in->set_states, &functions[6 * j + 2], sizeof in->set_states);
        memcpy(&in->get_der, &functions[6 * j + 3], sizeof in->get_der);
        memcpy(&in->get_dd, &functions[6 * j + 4], sizeof in->get_dd);
        memcpy(&in->get_real, &functions[6 * j + 5], sizeof in->get_real);
    }
    P.ninst = ninst; P.nx = nx; P.nu = nu; P.ny = ny; P.np = np; P.ns = ns;
    P.dx_vr = dx_vr; P.x_vr = x_vr; P.u_vr = u_vr; P.y_vr = y_vr; P.dp = dp;
    P.rhs_count = 0;
    memcpy(z, z0, sizeof(double) * (size_t)N);
    stats[3] = -1;
    for (j = 0; j < nt; j++) {
        const double *uj = u + (size_t)j * (size_t)nu;
        double t = times[j];
        memcpy(X + (size_t)j * (size_t)N, z, sizeof(double) * (size_t)N);
        if ((r = set_inputs(&P, uj)) != 0) { stats[3] = j; goto done; }
        if ((r = outputs(&P, t, uj, z, Y + (size_t)j * (size_t)ny,
                         dY + (size_t)j * (size_t)ny * (size_t)ns)) != 0) {
            stats[3] = j;
            goto done;
        }
        if (j == nt - 1) break;
        {
            double tend = times[j + 1];
            int fresh = 1;
            while (t < tend) {
                double err = 0.0, fac, hh;
                int last = 0;
                if (fresh) {
                    if ((r = rhs(&P, t, uj, z, k1)) != 0) { stats[3] = j; goto done; }
                    fresh = 0;
                }
                if (h >= tend - t || t + 1.01 * h >= tend) { hh = tend - t; last = 1; }
                else hh = h;
                if (hh <= 1e-14 * fmax(1.0, fabs(t)) || ++steps > max_steps) {
                    r = 3; stats[3] = j; goto done;
                }
                for (i = 0; i < N; i++) w[i] = z[i] + hh * a21 * k1[i];
                if ((r = rhs(&P, t + c2 * hh, uj, w, k2)) != 0) goto shrink;
                for (i = 0; i < N; i++) w[i] = z[i] + hh * (a31 * k1[i] + a32 * k2[i]);
                if ((r = rhs(&P, t + c3 * hh, uj, w, k3)) != 0) goto shrink;
                for (i = 0; i < N; i++)
                    w[i] = z[i] + hh * (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
                if ((r = rhs(&P, t + c4 * hh, uj, w, k4)) != 0) goto shrink;
                for (i = 0; i < N; i++)
                    w[i] = z[i] + hh * (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
                if ((r = rhs(&P, t + c5 * hh, uj, w, k5)) != 0) goto shrink;
                for (i = 0; i < N; i++)
                    w[i] = z[i] + hh * (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i]
                                        + a65 * k5[i]);
                if ((r = rhs(&P, last ? tend : t + hh, uj, w, k6)) != 0) goto shrink;
                for (i = 0; i < N; i++)
                    zn[i] = z[i] + hh * (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i]
                                         + b6 * k6[i]);
                if ((r = rhs(&P, last ? tend : t + hh, uj, zn, k7)) != 0) goto shrink;
                for (i = 0; i < N; i++) {
                    double e = hh * (e1 * k1[i] + e3 * k3[i] + e4 * k4[i] + e5 * k5[i]
                                     + e6 * k6[i] + e7 * k7[i]);
                    double sc = atol + rtol * fmax(fabs(z[i]), fabs(zn[i]));
                    err += (e / sc) * (e / sc);
                }
                err = sqrt(err / N);
                if (!isfinite(err)) goto shrink;
                fac = err > 0.0 ? 0.9 * pow(err, -0.2) : 5.0;
                fac = fmin(5.0, fmax(0.2, fac));
                if (err <= 1.0) {
                    t = last ? tend : t + hh;
                    memcpy(z, zn, sizeof(double) * (size_t)N);
                    memcpy(k1, k7, sizeof(double) * (size_t)N);
                    if (!last || fac < 1.0 || hh >= h) h = hh * fac;
                    continue;
                }
                rejected++;
                h = hh * fmax(0.2, fac);
                continue;
            shrink:               /* a failed evaluation inside the step: a smaller step */
                rejected++;
                h = hh * 0.25;
                if (h <= 1e-14 * fmax(1.0, fabs(t))) { stats[3] = j; goto done; }
            }
        }
    }
    r = 0;
done:
    stats[0] = P.rhs_count;
    stats[1] = steps;
    stats[2] = rejected;
    free(block);
    return r;
}
