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
    DOPRI5_BAD_ARGUMENT,
    DOPRI5_EVENT /* dopri5_integrate_events: stopped at an event before t1 (or at t1) */
} Dopri5Result;

/* An event condition: nonzero when the event has happened at (t, x). It must be false at
   the start of the integration; ctx is passed through unchanged. */
typedef int (*Dopri5Condition)(void *ctx, double t, const double *x);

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

/* As dopri5_integrate, and after each accepted step the condition is checked on the step's
   dense output (the 4th-order continuous extension of Dormand and Prince, Hairer, Norsett &
   Wanner I, II.6) at a quarter, half, three quarters and the end of the step; at the first
   point where it holds the earliest instant it holds is located by bisection on the dense
   output down to adjacent doubles. Then x is the dense output there (the step's end value
   when that is the end), *t_event that instant, and DOPRI5_EVENT is returned; otherwise as
   dopri5_integrate (DOPRI5_OK: x at t1, no event). The arithmetic of the steps themselves is
   exactly dopri5_integrate's. */
Dopri5Result dopri5_integrate_events(Dopri5Rhs f, void *ctx, size_t n, double *x, double t0,
                                     double t1, double rtol, double atol, double *h_next,
                                     long max_steps, Dopri5Counters *counters,
                                     Dopri5Condition condition, void *condition_ctx,
                                     double *t_event);

const char *dopri5_result_text(Dopri5Result result);

#endif
