/* Events3.fmu: a test-only FMI 3.0 Co-Simulation FMU with event mode, for the orchestrator's
 * tests.
 *   x' = u (explicit Euler per step)                 Float64 output x
 *   time events every `period` (nextEventTime)        Int32 output n: how many
 *   state events when x reaches `level` (then level += 0.5; eventHandlingNeeded after the
 *   step that reached it; its update asks for a second one)   Int32 output m: how many
 *   updates                                           Int32 output q: fmi3UpdateDiscreteStates calls
 * With signal_time the step also sets eventHandlingNeeded when it reaches a time event (else
 * only nextEventTime says so). The m-th state event with m = max_m sets terminateSimulation.
 * fmi3DoStep outside Step Mode and fmi3UpdateDiscreteStates outside Event Mode are Errors. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{3f1c2a10-0000-4000-8000-events3fmi30}"
#define TOL 1e-9

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    double time, u, x, level, period, next_tick;
    int n, m, q, max_m, second;
    bool signal_time, pending, event_mode;
} Events3;

static void defaults(Events3 *e)
{
    e->time = e->u = e->x = 0.0;
    e->level = 0.5;
    e->period = 0.25;
    e->next_tick = 0.25;
    e->n = e->m = e->q = e->second = 0;
    e->max_m = 1000;
    e->signal_time = e->pending = false;
    e->event_mode = false;
}

static void say(Events3 *e, fmi3Status status, const char *msg)
{
    if (e->logger != NULL) {
        e->logger(e->env, status, "logEvents", msg);
    }
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean on, size_t n,
                               const fmi3String categories[])
{
    (void)instance; (void)on; (void)n; (void)categories;
    return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token,
    fmi3String resources, fmi3Boolean visible, fmi3Boolean loggingOn,
    fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
    const fmi3ValueReference required[], size_t nRequired,
    fmi3InstanceEnvironment env, fmi3LogMessageCallback logger,
    fmi3IntermediateUpdateCallback intermediate)
{
    Events3 *e;
    (void)name; (void)resources; (void)visible; (void)loggingOn; (void)required;
    (void)nRequired; (void)intermediate; (void)earlyReturnAllowed;
    if (token == NULL || strcmp(token, TOKEN) != 0 || !eventModeUsed) {
        return NULL;   /* this FMU needs the importer's event mode */
    }
    e = (Events3 *)calloc(1, sizeof(Events3));
    if (e == NULL) {
        return NULL;
    }
    e->logger = logger;
    e->env = env;
    defaults(e);
    return e;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDef,
    fmi3Float64 tol, fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop)
{
    Events3 *e = (Events3 *)instance;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    e->time = start;
    e->next_tick = start + e->period;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    ((Events3 *)instance)->event_mode = true;   /* with eventModeUsed: Event Mode next */
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    ((Events3 *)instance)->event_mode = true;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    ((Events3 *)instance)->event_mode = false;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { defaults((Events3 *)instance); return fmi3OK; }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *again,
    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
    fmi3Boolean *nextDefined, fmi3Float64 *nextTime)
{
    Events3 *e = (Events3 *)instance;
    if (!e->event_mode) {
        say(e, fmi3Error, "fmi3UpdateDiscreteStates outside Event Mode");
        return fmi3Error;
    }
    e->q += 1;
    *again = false;
    *terminate = false;
    *nominalsChanged = false;
    *valuesChanged = false;
    if (e->second) {            /* the second update a state event asked for */
        e->second = 0;
    } else {
        if (e->time + TOL * (1.0 + fabs(e->time)) >= e->next_tick) {
            e->n += 1;
            e->next_tick += e->period;
        }
        if (e->pending) {
            e->pending = false;
            e->m += 1;
            e->level += 0.5;
            e->second = 1;
            *again = true;
        }
    }
    *terminate = e->m >= e->max_m;
    *nextDefined = true;
    *nextTime = e->next_tick;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Events3 *e = (Events3 *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    if (e->event_mode) {
        say(e, fmi3Error, "fmi3DoStep outside Step Mode");
        return fmi3Error;
    }
    if (fabs(t - e->time) > TOL * (1.0 + fabs(t))) {
        say(e, fmi3Error, "bad communication point");
        return fmi3Error;
    }
    e->x += h * e->u;
    e->time = t + h;
    if (e->x + TOL >= e->level) {
        e->pending = true;
        *eventHandlingNeeded = true;
    }
    if (e->signal_time && e->time + TOL * (1.0 + fabs(e->time)) >= e->next_tick) {
        *eventHandlingNeeded = true;
    }
    *lastSuccessfulTime = e->time;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues)
{
    Events3 *e = (Events3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: values[i] = e->time; break;
        case 1: values[i] = e->u; break;
        case 2: values[i] = e->x; break;
        case 5: values[i] = e->level; break;
        case 6: values[i] = e->period; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t nValues)
{
    Events3 *e = (Events3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 1: e->u = values[i]; break;
        case 6: e->period = values[i]; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t nValues)
{
    Events3 *e = (Events3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 3: values[i] = e->n; break;
        case 4: values[i] = e->m; break;
        case 9: values[i] = e->q; break;
        case 8: values[i] = e->max_m; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 values[], size_t nValues)
{
    Events3 *e = (Events3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        if (vr[i] != 8) {
            return fmi3Error;
        }
        e->max_m = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean values[], size_t nValues)
{
    Events3 *e = (Events3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        if (vr[i] != 7) {
            return fmi3Error;
        }
        e->signal_time = values[i];
    }
    return fmi3OK;
}
