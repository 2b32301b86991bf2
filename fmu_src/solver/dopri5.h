/* Dormand-Prince 5(4): an embedded, error-controlled explicit Runge-Kutta integrator for
   small systems (at most DOPRI5_MAX_N states), without memory allocation or global state. */
#ifndef DOPRI5_H
#define DOPRI5_H

#include <stddef.h>

#define DOPRI5_MAX_N 16

/* dx = f(t, x); ctx is passed through unchanged. */
typedef void (*Dopri5Rhs)(void *ctx, double t, const double *x, double *dx);

typedef enum {
    DOPRI5_OK = 0,
    DOPRI5_TOO_MANY_STEPS, /* max_steps internal steps did not reach t1 */
    DOPRI5_STEP_TOO_SMALL, /* the error control asked for a step below the time resolution */
    DOPRI5_NONFINITE,      /* the solution or its derivative became non-finite */
    DOPRI5_BAD_ARGUMENT
} Dopri5Result;

typedef struct {
    long steps;       /* accepted steps */
    long rejected;    /* rejected steps */
    long evaluations; /* calls of f */
} Dopri5Counters;

/* Integrate x from t0 to t1 (t1 > t0) with the error per component scaled by
   atol + rtol * |x|. *h_next carries the step-size proposal from one call to the next (0:
   choose one). x and *h_next change only when DOPRI5_OK is returned; the counters always
   accumulate. */
Dopri5Result dopri5_integrate(Dopri5Rhs f, void *ctx, size_t n, double *x, double t0, double t1,
                              double rtol, double atol, double *h_next, long max_steps,
                              Dopri5Counters *counters);

const char *dopri5_result_text(Dopri5Result result);

#endif
