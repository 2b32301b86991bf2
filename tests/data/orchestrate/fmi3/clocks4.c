/* Clocks4.fmu: a test-only FMI 3.0 Co-Simulation FMU with event mode, two input clocks and
 * a clocked input, for the orchestrator's tests of ticks between communication points,
 * clocked inputs and a tunable interval that changes during the run.
 *   input clock cin (constant interval 0.015 s)
 *     Float64 ui (input, clocks cin): may be set only while cin is active (else Error)
 *     Float64 last (clocks cin): ui at cin's last tick; Int32 n_in: cin's ticks;
 *     Float64 t_in: the time the FMU was at at cin's last tick; Int32 ui_sets: sets of ui
 *   input clock ctun (tunable, interval 0.1 s): Int32 n_tun, Float64 t_tun as for cin; at
 *     its first tick at or after t = 0.5 s the FMU changes its interval to 0.05 s
 *     (fmi3GetIntervalDecimal then says fmi3IntervalChanged once)
 *   Float64 y (output): the time (a source to connect to another instance's ui)
 * fmi3SetClock outside Event Mode, fmi3DoStep in Event Mode are Errors. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TOKEN "{3f1c2a10-0000-4000-8000-clocks4fmi30}"
#define TOL 1e-9

typedef struct {
    fmi3LogMessageCallback logger;
    fmi3InstanceEnvironment env;
    double time, ui, last, t_in, t_tun, tun_interval;
    int n_in, n_tun, ui_sets;
    bool in_active, tun_active, event_mode, tun_changed, tun_told;
} Clocks4;

static void defaults(Clocks4 *c)
{
    c->time = c->ui = c->last = c->t_in = c->t_tun = 0.0;
    c->tun_interval = 0.1;
    c->n_in = c->n_tun = c->ui_sets = 0;
    c->in_active = c->tun_active = c->event_mode = c->tun_changed = c->tun_told = false;
}

static fmi3Status error(Clocks4 *c, const char *msg)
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
    Clocks4 *c;
    (void)name; (void)resources; (void)visible; (void)loggingOn; (void)required;
    (void)nRequired; (void)intermediate; (void)earlyReturnAllowed;
    if (token == NULL || strcmp(token, TOKEN) != 0 || !eventModeUsed) {
        return NULL;
    }
    c = (Clocks4 *)calloc(1, sizeof(Clocks4));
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
    Clocks4 *c = (Clocks4 *)instance;
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    c->time = start;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance)
{
    ((Clocks4 *)instance)->event_mode = true;
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance)
{
    ((Clocks4 *)instance)->event_mode = true;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance instance)
{
    Clocks4 *c = (Clocks4 *)instance;
    c->event_mode = false;
    c->in_active = c->tun_active = false;
    return fmi3OK;
}

fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { defaults((Clocks4 *)instance); return fmi3OK; }

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Clock values[])
{
    Clocks4 *c = (Clocks4 *)instance;
    size_t i;
    if (!c->event_mode) {
        return error(c, "fmi3SetClock outside Event Mode");
    }
    for (i = 0; i < n; i++) {
        if (vr[i] == 1) {
            c->in_active = c->in_active || values[i];
        } else if (vr[i] == 2) {
            c->tun_active = c->tun_active || values[i];
        } else {
            return error(c, "fmi3SetClock of no input clock");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[],
    size_t n, fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[])
{
    Clocks4 *c = (Clocks4 *)instance;
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] == 1) {
            intervals[i] = 0.015;
            qualifiers[i] = fmi3IntervalUnchanged;
        } else if (vr[i] == 2) {
            if (!c->event_mode) {
                return error(c, "fmi3GetIntervalDecimal of ctun outside Event Mode");
            }
            intervals[i] = c->tun_interval;
            qualifiers[i] = c->tun_changed ? fmi3IntervalChanged : fmi3IntervalUnchanged;
            c->tun_changed = false;
        } else {
            return error(c, "fmi3GetIntervalDecimal of no clock");
        }
    }
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *again,
    fmi3Boolean *terminate, fmi3Boolean *nominalsChanged, fmi3Boolean *valuesChanged,
    fmi3Boolean *nextDefined, fmi3Float64 *nextTime)
{
    Clocks4 *c = (Clocks4 *)instance;
    if (!c->event_mode) {
        return error(c, "fmi3UpdateDiscreteStates outside Event Mode");
    }
    *again = false;
    *terminate = false;
    *nominalsChanged = false;
    *valuesChanged = false;
    *nextDefined = false;
    *nextTime = 0.0;
    if (c->in_active) {           /* the tick of cin: once per activation */
        c->n_in += 1;
        c->t_in = c->time;
        c->last = c->ui;
        c->in_active = false;
    }
    if (c->tun_active) {
        c->n_tun += 1;
        c->t_tun = c->time;
        c->tun_active = false;
        if (!c->tun_told && c->time + TOL >= 0.5) {
            c->tun_interval = 0.05;
            c->tun_changed = c->tun_told = true;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Clocks4 *c = (Clocks4 *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = false;
    *terminateSimulation = false;
    *earlyReturn = false;
    if (c->event_mode) {
        return error(c, "fmi3DoStep outside Step Mode");
    }
    if (h <= 0.0) {
        return error(c, "fmi3DoStep with a step that is not positive");
    }
    c->time = t + h;
    *lastSuccessfulTime = c->time;
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues)
{
    Clocks4 *c = (Clocks4 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: values[i] = c->time; break;
        case 3: values[i] = c->ui; break;
        case 4: values[i] = c->last; break;
        case 6: values[i] = c->t_in; break;
        case 8: values[i] = c->t_tun; break;
        case 10: values[i] = c->time; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 values[], size_t nValues)
{
    Clocks4 *c = (Clocks4 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        if (vr[i] != 3) {
            return error(c, "fmi3SetFloat64 of no input");
        }
        if (!c->in_active) {
            return error(c, "the clocked input ui set while its clock cin is not active");
        }
        c->ui = values[i];
        c->ui_sets += 1;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t nValues)
{
    Clocks4 *c = (Clocks4 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 5: values[i] = c->n_in; break;
        case 7: values[i] = c->n_tun; break;
        case 9: values[i] = c->ui_sets; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}
