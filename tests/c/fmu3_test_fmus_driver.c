/*
 * Sanitizer harness for the framework's FMI 3.0 test FMUs (tests/fmus/fmi3/, FMI 3.0-only
 * tables: every type, arrays, structural parameters, clocks, Co-Simulation only): compiled
 * together with one test FMU's staged sources under -fsanitize=address,undefined, it runs
 * a normal event-mode co-simulation, then a long seeded random call sequence over a plain
 * and an event-mode instance with every accessor (random value references, counts, array
 * sizes, Strings, Binaries, NULLs), configuration mode, clocks, intervals, steps and FMU
 * states. Exit status 0 and no sanitizer report mean every path was memory- and UB-clean.
 *
 * usage: fmu3_test_fmus_driver [random_calls] [seed]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_variables.h"

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#define N_BUF 40

static unsigned long long rng_state = 88172645463325252ULL;

static unsigned long long next_random(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}

static double random_unit(void)
{
    return (double)(next_random() >> 11) / 9007199254740992.0;
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    (void)env;
    (void)status;
    if (getenv("FMU_DRIVER_VERBOSE") != NULL) {
        printf("[%s] %s\n", category, message);
    }
}

static int failures = 0;

static void expect(int condition, const char *what)
{
    if (!condition) {
        fprintf(stderr, "FAILED: %s\n", what);
        failures++;
    }
}

static fmi3Instance new_cs(const char *name, int event_mode)
{
    return fmi3InstantiateCoSimulation(name, MODEL_GUID, "", fmi3False, fmi3True,
                                       event_mode ? fmi3True : fmi3False,
                                       event_mode ? fmi3True : fmi3False, NULL, 0, NULL, logger,
                                       NULL);
}

static double update(fmi3Instance c, fmi3Boolean *stop)
{
    fmi3Boolean need = fmi3False, nominals, values, defined = fmi3False;
    fmi3Float64 next = 0.0;
    *stop = fmi3False;
    if (fmi3UpdateDiscreteStates(c, &need, stop, &nominals, &values, &defined, &next) != fmi3OK) {
        return HUGE_VAL;
    }
    return defined ? next : HUGE_VAL;
}

/* Steps of 0.05 s to 1 s with event mode whenever asked; every getter on the way. */
static void normal_run(void)
{
    fmi3Boolean event, stop, early;
    fmi3Float64 t = 0.0, last = 0.0, values[N_BUF];
    fmi3ValueReference vr;
    fmi3Instance c = new_cs("normal", 1);
    expect(c != NULL, "instantiate");
    expect(fmi3InstantiateModelExchange("me", MODEL_GUID, "", 0, 1, NULL, logger) == NULL,
           "no Model Exchange");
    expect(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0) == fmi3OK, "enter init");
    expect(fmi3ExitInitializationMode(c) == fmi3OK, "exit init");
    update(c, &stop);
    expect(fmi3EnterStepMode(c) == fmi3OK, "step mode");
    while (t < 1.0 - 1e-9 && !stop) {
        if (fmi3DoStep(c, t, 0.05, fmi3False, &event, &stop, &early, &last) > fmi3Warning) {
            expect(0, "step");
            break;
        }
        t = last;
        for (vr = 0; vr <= MODEL_N_VARIABLES; vr++) { /* the Float64 variables of fixed size */
            if (vr == 0 || (fmu_variable_table[vr].type == FMU_REAL &&
                            fmu_variable3_table[vr].size_vr[0] == 0)) {
                expect(fmi3GetFloat64(c, &vr, 1, values,
                                      vr == 0 ? 1 : fmu_variable3_table[vr].capacity) == fmi3OK,
                       "get Float64");
            }
        }
        if (event && !stop) {
            expect(fmi3EnterEventMode(c) == fmi3OK, "event mode");
            update(c, &stop);
            if (!stop && fmi3EnterStepMode(c) != fmi3OK) {
                expect(0, "back to step mode");
                break;
            }
        }
    }
    expect(fmi3Terminate(c) == fmi3OK, "terminate");
    fmi3FreeInstance(c);
}

static const char *const strings[] = {"", "x", "a longer text with spaces", NULL};

static void random_calls(long count)
{
    fmi3Instance inst[2];
    fmi3FMUState states[2] = {NULL, NULL};
    double time[2] = {0.0, 0.0};
    static char long_text[300];
    static unsigned char bytes[300];
    long k;
    memset(long_text, 'y', sizeof(long_text) - 1);
    inst[0] = new_cs("plain", 0);
    inst[1] = new_cs("events", 1);
    for (k = 0; k < count; k++) {
        const int which = (int)(next_random() % 2);
        fmi3Instance c = inst[which];
        fmi3ValueReference vr[4];
        union {
            fmi3Float64 f64[N_BUF];
            fmi3Float32 f32[N_BUF];
            fmi3Int64 i64[N_BUF];
            fmi3UInt64 u64[N_BUF];
            fmi3Int32 i32[N_BUF];
            fmi3UInt32 u32[N_BUF];
            fmi3Int16 i16[N_BUF];
            fmi3UInt16 u16[N_BUF];
            fmi3Int8 i8[N_BUF];
            fmi3UInt8 u8[N_BUF];
            fmi3Boolean b[N_BUF];
            fmi3String s[N_BUF];
            fmi3Binary bin[N_BUF];
        } v;
        size_t sizes[N_BUF];
        fmi3IntervalQualifier q[N_BUF];
        fmi3Boolean f1, f2, f3, f4, f5;
        fmi3Float64 last;
        const size_t nvr = (size_t)(next_random() % 4);
        const size_t nv = (size_t)(next_random() % N_BUF);
        const int set = (int)(next_random() % 2);
        size_t j, size = 0;
        for (j = 0; j < 4; j++) {
            vr[j] = (fmi3ValueReference)(next_random() % (MODEL_N_VARIABLES + 3));
        }
        for (j = 0; j < N_BUF; j++) {
            v.u64[j] = 0;
            sizes[j] = 0;
        }
        switch (next_random() % 27) {
        case 0:
            for (j = 0; j < N_BUF; j++) {
                v.f64[j] = next_random() % 8 == 0 ? (double)NAN : 10.0 * random_unit() - 5.0;
            }
            if (set) {
                fmi3SetFloat64(c, vr, nvr, v.f64, nv);
            } else {
                fmi3GetFloat64(c, vr, nvr, v.f64, nv);
            }
            break;
        case 1:
            for (j = 0; j < N_BUF; j++) {
                v.f32[j] = (float)(10.0 * random_unit() - 5.0);
            }
            if (set) {
                fmi3SetFloat32(c, vr, nvr, v.f32, nv);
            } else {
                fmi3GetFloat32(c, vr, nvr, v.f32, nv);
            }
            break;
        case 2:
            for (j = 0; j < N_BUF; j++) {
                v.u64[j] = next_random() % 4 == 0 ? next_random() : next_random() % 12;
            }
            if (set) {
                fmi3SetUInt64(c, vr, nvr, v.u64, nv);
                fmi3SetInt64(c, vr, nvr, v.i64, nv);
            } else {
                fmi3GetUInt64(c, vr, nvr, v.u64, nv);
                fmi3GetInt64(c, vr, nvr, v.i64, nv);
            }
            break;
        case 3:
            for (j = 0; j < N_BUF; j++) {
                v.u32[j] = (fmi3UInt32)next_random();
            }
            if (set) {
                fmi3SetInt32(c, vr, nvr, v.i32, nv);
                fmi3SetUInt32(c, vr, nvr, v.u32, nv);
            } else {
                fmi3GetInt32(c, vr, nvr, v.i32, nv);
                fmi3GetUInt32(c, vr, nvr, v.u32, nv);
            }
            break;
        case 4:
            for (j = 0; j < N_BUF; j++) {
                v.u16[j] = (fmi3UInt16)next_random();
            }
            if (set) {
                fmi3SetInt16(c, vr, nvr, v.i16, nv);
                fmi3SetUInt16(c, vr, nvr, v.u16, nv);
                fmi3SetInt8(c, vr, nvr, v.i8, nv);
                fmi3SetUInt8(c, vr, nvr, v.u8, nv);
            } else {
                fmi3GetInt16(c, vr, nvr, v.i16, nv);
                fmi3GetUInt16(c, vr, nvr, v.u16, nv);
                fmi3GetInt8(c, vr, nvr, v.i8, nv);
                fmi3GetUInt8(c, vr, nvr, v.u8, nv);
            }
            break;
        case 5:
            for (j = 0; j < N_BUF; j++) {
                v.b[j] = (fmi3Boolean)(next_random() % 2);
            }
            if (set) {
                fmi3SetBoolean(c, vr, nvr, v.b, nv);
                fmi3SetClock(c, vr, nvr, v.b);
            } else {
                fmi3GetBoolean(c, vr, nvr, v.b, nv);
                fmi3GetClock(c, vr, nvr, v.b);
            }
            break;
        case 6:
            for (j = 0; j < N_BUF; j++) {
                v.s[j] = next_random() % 6 == 0 ? long_text : strings[next_random() % 4];
            }
            if (set) {
                fmi3SetString(c, vr, nvr, v.s, nv);
            } else {
                fmi3GetString(c, vr, nvr, v.s, nv);
                for (j = 0; j < nv && j < N_BUF; j++) {
                    size += v.s[j] != NULL ? strlen(v.s[j]) : 0; /* readable */
                }
            }
            break;
        case 7:
            for (j = 0; j < N_BUF; j++) {
                sizes[j] = (size_t)(next_random() % 300);
                v.bin[j] = next_random() % 8 == 0 ? NULL : bytes;
            }
            if (set) {
                fmi3SetBinary(c, vr, nvr, next_random() % 8 == 0 ? NULL : sizes, v.bin, nv);
            } else if (fmi3GetBinary(c, vr, nvr, sizes, v.bin, nv) == fmi3OK) {
                for (j = 0; j < nv; j++) {
                    size += sizes[j] > 0 ? v.bin[j][sizes[j] - 1] : 0; /* readable */
                }
            }
            break;
        case 8:
        case 9:
        case 10: {
            double h = next_random() % 5 == 0 ? 1e3 * (random_unit() - 0.5)
                                              : 0.001 + 0.2 * random_unit();
            double t = next_random() % 10 == 0 ? random_unit() : time[which];
            if (fmi3DoStep(c, t, h, fmi3False, &f1, &f2, &f3, &last) <= fmi3Warning) {
                time[which] = last;
            }
            break;
        }
        case 11:
            fmi3EnterConfigurationMode(c);
            break;
        case 12:
            fmi3ExitConfigurationMode(c);
            break;
        case 13:
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
            time[which] = 0.0;
            break;
        case 14:
            fmi3ExitInitializationMode(c);
            break;
        case 15:
            if (next_random() % 2) {
                fmi3EnterEventMode(c);
            } else {
                fmi3EnterStepMode(c);
            }
            break;
        case 16:
            fmi3UpdateDiscreteStates(c, &f1, &f2, &f3, &f4, &f5,
                                     next_random() % 8 == 0 ? NULL : &last);
            break;
        case 17:
            fmi3GetIntervalDecimal(c, vr, nvr, v.f64, next_random() % 8 == 0 ? NULL : q);
            fmi3GetShiftDecimal(c, vr, nvr, v.f64);
            break;
        case 18:
            fmi3GetFMUState(c, &states[which]);
            break;
        case 19:
            if (states[which] != NULL) {
                fmi3SetFMUState(c, states[which]);
            }
            break;
        case 20:
            if (states[which] != NULL &&
                fmi3SerializedFMUStateSize(c, states[which], &size) == fmi3OK) {
                fmi3Byte *blob = (fmi3Byte *)malloc(size);
                fmi3FMUState other = NULL;
                if (fmi3SerializeFMUState(c, states[which], blob, size) == fmi3OK &&
                    fmi3DeserializeFMUState(c, blob, size, &other) == fmi3OK) {
                    fmi3FreeFMUState(c, &other);
                }
                free(blob);
            }
            break;
        case 21:
            fmi3Terminate(c);
            break;
        case 22:
            fmi3Reset(c);
            time[which] = 0.0;
            break;
        case 23:
        case 24:
        case 25:
            /* back to step mode (and event mode's first update) from the start */
            fmi3Reset(c);
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
            fmi3ExitInitializationMode(c);
            fmi3UpdateDiscreteStates(c, &f1, &f2, &f3, &f4, &f5, &last);
            fmi3EnterStepMode(c);
            time[which] = 0.0;
            break;
        default:
            fmi3FreeFMUState(c, &states[which]);
            break;
        }
        (void)size;
    }
    fmi3FreeFMUState(inst[0], &states[0]);
    fmi3FreeFMUState(inst[1], &states[1]);
    fmi3FreeInstance(inst[0]);
    fmi3FreeInstance(inst[1]);
}

int main(int argc, char **argv)
{
    long count = argc > 1 ? atol(argv[1]) : 20000;
    if (argc > 2) {
        rng_state = (unsigned long long)atoll(argv[2]) * 2654435761ULL + 1ULL;
    }
    normal_run();
    random_calls(count);
    if (failures == 0) {
        printf("ok: %ld random calls, %s (FMI 3.0 test FMU)\n", count, MODEL_IDENTIFIER_STRING);
    }
    return failures == 0 ? 0 : 1;
}
