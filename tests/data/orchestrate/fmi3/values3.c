/* Values3.fmu: a test-only FMI 3.0 Co-Simulation FMU with a Binary parameter, for the
 * orchestrator's tests.
 *   blob (Binary parameter, start 0102)    blen: its length, bsum: the sum of its bytes,
 *                                           bfirst: its first byte (-1 when empty)
 *                                           (Int32 outputs)
 *   w32 (UInt32), w64 (Int64), wu64 (UInt64) parameters   d32, d64: w32, w64 as Float64;
 *                                           m64 = w64 % 1000003, mu64 = wu64 % 1000003 (C's
 *                                           %, Int32 outputs)
 *   o32, o64, ou64 = w32, w64, wu64         (UInt32, Int64, UInt64 outputs)
 *   u32, i64, u64 (UInt32, Int64, UInt64 inputs, start 0)
 *   y32, y64, yu64 = u32, i64, u64          (outputs, direct feedthrough: exactly the input)
 *   ai (Int64 input array of 8, start 0)    ao = ai (Int64 output array of 8, feedthrough)
 * fmi3SetBinary copies the bytes (the importer's buffers need not outlive the call). */
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define N_AI 8
#define TOKEN "{3f1c2a10-0000-4000-8000-values3fmi30}"

typedef struct {
    double time;
    unsigned char blob[256];
    size_t size;
    fmi3UInt32 w32;
    fmi3Int64 w64;
    fmi3UInt64 wu64;
    fmi3UInt32 u32;
    fmi3Int64 i64;
    fmi3UInt64 u64;
    fmi3Int64 ai[N_AI];
} Values3;

static void defaults(Values3 *v)
{
    v->time = 0.0;
    v->size = 2;
    v->blob[0] = 1;
    v->blob[1] = 2;
    v->w32 = 7;
    v->w64 = -7;
    v->wu64 = 7;
    v->u32 = 0;
    v->i64 = 0;
    v->u64 = 0;
    memset(v->ai, 0, sizeof(v->ai));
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
    Values3 *v;
    (void)name; (void)resources; (void)visible; (void)loggingOn; (void)required;
    (void)nRequired; (void)intermediate; (void)earlyReturnAllowed; (void)env; (void)logger;
    (void)eventModeUsed;
    if (token == NULL || strcmp(token, TOKEN) != 0) {
        return NULL;
    }
    v = (Values3 *)calloc(1, sizeof(Values3));
    if (v != NULL) {
        defaults(v);
    }
    return v;
}

void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean tolDef,
    fmi3Float64 tol, fmi3Float64 start, fmi3Boolean stopDef, fmi3Float64 stop)
{
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Values3 *)instance)->time = start;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance instance) { (void)instance; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance instance) { defaults((Values3 *)instance); return fmi3OK; }

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation,
                      fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime)
{
    Values3 *v = (Values3 *)instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = false;
    v->time = t + h;
    *lastSuccessfulTime = v->time;
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         const size_t sizes[], const fmi3Binary values[], size_t nValues)
{
    Values3 *v = (Values3 *)instance;
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        if (vr[i] != 1 || sizes[i] > sizeof(v->blob)) {
            return fmi3Error;
        }
        memcpy(v->blob, values[i], sizes[i]);
        v->size = sizes[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 values[], size_t nValues)
{
    Values3 *v = (Values3 *)instance;
    size_t i, j;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 2: values[i] = (fmi3Int32)v->size; break;
        case 3:
            values[i] = 0;
            for (j = 0; j < v->size; j++) {
                values[i] += v->blob[j];
            }
            break;
        case 4: values[i] = v->size ? v->blob[0] : -1; break;
        case 10: values[i] = (fmi3Int32)(v->w64 % 1000003); break;
        case 11: values[i] = (fmi3Int32)(v->wu64 % 1000003u); break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 values[], size_t nValues)
{
    size_t i;
    (void)nValues;
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 0: values[i] = ((Values3 *)instance)->time; break;
        case 8: values[i] = (double)((Values3 *)instance)->w32; break;
        case 9: values[i] = (double)((Values3 *)instance)->w64; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetUInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         const fmi3UInt32 values[], size_t nValues)
{
    size_t i;
    if (nValues != n) {
        return fmi3Error;
    }
    for (i = 0; i < n; i++) {
        if (vr[i] == 5) {
            ((Values3 *)instance)->w32 = values[i];
        } else if (vr[i] == 12) {
            ((Values3 *)instance)->u32 = values[i];
        } else {
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int64 values[], size_t nValues)
{
    Values3 *v = (Values3 *)instance;
    size_t i, j = 0;
    for (i = 0; i < n; i++) {
        if ((vr[i] == 6 || vr[i] == 13) && j < nValues) {
            *(vr[i] == 6 ? &v->w64 : &v->i64) = values[j++];
        } else if (vr[i] == 21 && j + N_AI <= nValues) {
            memcpy(v->ai, values + j, sizeof(v->ai));
            j += N_AI;
        } else {
            return fmi3Error;
        }
    }
    return j == nValues ? fmi3OK : fmi3Error;
}

fmi3Status fmi3SetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         const fmi3UInt64 values[], size_t nValues)
{
    size_t i;
    if (nValues != n) {
        return fmi3Error;
    }
    for (i = 0; i < n; i++) {
        if (vr[i] == 7) {
            ((Values3 *)instance)->wu64 = values[i];
        } else if (vr[i] == 14) {
            ((Values3 *)instance)->u64 = values[i];
        } else {
            return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetUInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         fmi3UInt32 values[], size_t nValues)
{
    Values3 *v = (Values3 *)instance;
    size_t i;
    if (nValues != n) {
        return fmi3Error;
    }
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 5: case 18: values[i] = v->w32; break;
        case 12: case 15: values[i] = v->u32; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                        fmi3Int64 values[], size_t nValues)
{
    Values3 *v = (Values3 *)instance;
    size_t i, j = 0;
    for (i = 0; i < n; i++) {
        if ((vr[i] == 6 || vr[i] == 19) && j < nValues) {
            values[j++] = v->w64;
        } else if ((vr[i] == 13 || vr[i] == 16) && j < nValues) {
            values[j++] = v->i64;
        } else if ((vr[i] == 21 || vr[i] == 22) && j + N_AI <= nValues) {
            memcpy(values + j, v->ai, sizeof(v->ai));
            j += N_AI;
        } else {
            return fmi3Error;
        }
    }
    return j == nValues ? fmi3OK : fmi3Error;
}

fmi3Status fmi3GetUInt64(fmi3Instance instance, const fmi3ValueReference vr[], size_t n,
                         fmi3UInt64 values[], size_t nValues)
{
    Values3 *v = (Values3 *)instance;
    size_t i;
    if (nValues != n) {
        return fmi3Error;
    }
    for (i = 0; i < n; i++) {
        switch (vr[i]) {
        case 7: case 20: values[i] = v->wu64; break;
        case 14: case 17: values[i] = v->u64; break;
        default: return fmi3Error;
        }
    }
    return fmi3OK;
}
