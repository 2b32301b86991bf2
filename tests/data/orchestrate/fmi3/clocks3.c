/* Clocks3.fmu: a test-only FMI 3.0 Co-Simulation FMU with event mode and two time-based
 * periodic clocks, for the orchestrator's tests.
 *   input clock cin (constant interval 0.05 s)       Int32 count (clocks cin): its ticks
 *                                                     (+1 at each update with cin active)
 *   output clock cout (fixed interval 0.1 s, shift 0.03 s; the FMU ticks it, nextEventTime)
 *                                                     Float64 sample (clocks cout): u at
 *                                                     the tick
 *   Int32 got: fmi3GetClock calls that found cout active; Int32 sets: fmi3SetClock calls
 * fmi3SetClock and fmi3GetClock outside Event Mode, and fmi3GetClock of cout when it does not
 * tick, are Errors. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{3f1c2a10-0000-4000-8000-clocks3fmi30}"
#define TOL 1e-9

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    double time, u, sample, next_out;
    int count, got, sets;
    bool in_active, out_active, event_mode;
} Clocks3;

static void defaults(Clocks3 *c)
{
    c->time = c->u = c->sample = 0.0;
    c->next_out = 0.03;
    c->count = c->got = c->sets = 0;
    c->in_active = c->out_active = c->event_mode = false;
}

static fmi3Status error(Clocks3 *c, const char *msg)
{
    if (c->logger != NULL) {
        c->logger(c->env, fmi3Error, "logEvents", msg);
    }
    return fmi3Error;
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
    Clocks3 *c;
    (void)name; (void)resources; (void)visible; (void)loggingOn; (void)required;
    (void)nRequired; (void)intermediate; (void)earlyReturnAllowed;
    if (token == NULL || strcmp(token, TOKEN) != 0 || !eventModeUsed) {
        return NULL;
    }
    c = (Clocks3 *)calloc(1, sizeof(Clocks3));
    if (c == NULL) {
        return NULL;
    }
    c->logger = logger;
    c->env = env;
    defaults(c);
    return c;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDef,
    fmi3Float64 tol, fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop)
{
    Clocks3 *c = (Clocks3 *)instance;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    c->time = start;
    c->next_out = start + 0.03;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    ((Clocks3 *)instance)->event_mode = true;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    ((Clocks3 *)instance)->event_mode = true;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    Clocks3 *c = (Clocks3 *)instance;
    c->event_mode = false;
    c->in_active = c->out_active = false;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { defaults((Clocks3 *)instance); return fmi3OK; }

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock values[])
{
    Clocks3 *c = (Clocks3 *)instance;
    size_t i;
    if (!c->event_mode) {
        return error(c, "fmi3SetClock outside Event Mode");
    }
    for (i = 0; i < n; i++) {
        if (vr[i] != 1) {
            return error(c, "fmi3SetClock of no input clock");
        }
        if (values[i]) {
            c->in_active = true;
            c->sets += 1;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Clock values[])
{
    Clocks3 *c = (Clocks3 *)instance;
    size_t i;
    if (!c->event_mode) {
        return error(c, "fmi3GetClock outside Event Mode");
    }
    for (i = 0; i < n; i++) {
        if (vr[i] != 2) {
            return error(c, "fmi3GetClock of no output clock");
        }
        if (!c->out_active) {
            return error(c, "fmi3GetClock of cout when it does not tick");
        }
        values[i] = true;
        c->got += 1;
    }
    return fmi3OK;
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
    size_t n, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    size_t i;
    (void)instance;
    for (i = 0; i < n; i++) {
        intervals[i] = vr[i] == 1 ? 0.05 : 0.1;
        qualifiers[i] = fmi3IntervalUnchanged;
    }
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *again,
    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
    fmi3Boolean *nextDefined, fmi3Float64 *nextTime)
{
    Clocks3 *c = (Clocks3 *)instance;
    if (!c->event_mode) {
        return error(c, "fmi3UpdateDiscreteStates outside Event Mode");
    }
    *again = false;
    *terminate = false;
    *nominalsChanged = false;
    *valuesChanged = false;
    if (c->in_active) {           /* the tick of cin: once per activation */
        c->count += 1;
        c->in_active = false;
    }
    if (c->time + TOL * (1.0 + fabs(c->time)) >= c->next_out) {
        c->out_active = true;
        c->sample = c->u;
        c->next_out += 0.1;
    }
    *nextDefined = true;
    *nextTime = c->next_out;
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Clocks3 *c = (Clocks3 *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    if (c->event_mode) {
        return error(c, "fmi3DoStep outside Step Mode");
    }
    c->time = t + h;
    *lastSuccessfulTime = c->time;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues)
{
    Clocks3 *c = (Clocks3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: values[i] = c->time; break;
        case 4: values[i] = c->sample; break;
        case 5: values[i] = c->u; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t nValues)
{
    Clocks3 *c = (Clocks3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        if (vr[i] != 5) {
            return fmi3Error;
        }
        c->u = values[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t nValues)
{
    Clocks3 *c = (Clocks3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 3: values[i] = c->count; break;
        case 6: values[i] = c->got; break;
        case 7: values[i] = c->sets; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}
