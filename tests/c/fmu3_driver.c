/*
 * Sanitizer harness for the FMI 3.0 layer: compiled together with one FMI 3.0 FMU's staged
 * sources under -fsanitize=address,undefined, it drives the fmi3 API through a normal run
 * of Co-Simulation (without and with event mode and early return) and of Model Exchange,
 * a list of misuses, and a long seeded random call sequence over a co-simulation, an
 * event-mode co-simulation and a model-exchange instance that mixes the functions of all.
 * Exit status 0 and no sanitizer report (leaks included: FMI 3.0 FMUs allocate with
 * calloc/free) mean every path was memory- and UB-clean.
 *
 * usage: fmu3_driver [random_calls] [seed]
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

/* event_mode: eventModeUsed and earlyReturnAllowed, when the FMU has event mode (an FMU
   without refuses eventModeUsed: then an instance without) */
static fmi3Instance new_cs(const char *name, int event_mode)
{
    const fmi3Boolean events = event_mode && MODEL_HAS_EVENT_MODE ? fmi3True : fmi3False;
    return fmi3InstantiateCoSimulation(name, MODEL_GUID, "", fmi3False, fmi3True, events, events,
                                       NULL, 0, NULL, logger, NULL);
}

static fmi3Instance new_me(const char *name)
{
    return fmi3InstantiateModelExchange(name, MODEL_GUID, "", fmi3False, fmi3True, NULL, logger);
}

static size_t real_vrs(fmi3ValueReference vr[])
{
    size_t n = 0, i;
    for (i = 1; i <= MODEL_N_VARIABLES; i++) {
        if (fmu_variable_table[i].type == FMU_REAL) {
            vr[n++] = (fmi3ValueReference)i;
        }
    }
    return n;
}

/* fmi3UpdateDiscreteStates until no update is needed; the next time event (or HUGE_VAL). */
static double update(fmi3Instance c)
{
    fmi3Boolean need = fmi3True, stop, nominals, values, defined = fmi3False;
    fmi3Float64 next = 0.0;
    while (need) {
        if (fmi3UpdateDiscreteStates(c, &need, &stop, &nominals, &values, &defined, &next) !=
            fmi3OK) {
            return HUGE_VAL;
        }
    }
    return defined ? next : HUGE_VAL;
}

static void normal_run_cs(int event_mode_wanted)
{
    const int event_mode = event_mode_wanted && MODEL_HAS_EVENT_MODE;
    fmi3Instance c = new_cs("normal", event_mode);
    fmi3ValueReference vr[MODEL_N_VARIABLES + 1];
    fmi3Float64 values[MODEL_N_VARIABLES + 1], last = 0.0;
    fmi3FMUState state = NULL, copy = NULL;
    fmi3Byte *bytes;
    fmi3Boolean event, stop, early;
    size_t n_real = real_vrs(vr), size = 0;
    double t = 0.0;
    int k;
    expect(c != NULL, "instantiate CS");
    vr[n_real++] = 0; /* time */
    expect(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK,
           "enter init");
    expect(fmi3GetFloat64(c, vr, n_real, values, n_real) == fmi3OK, "get in init");
    expect(fmi3ExitInitializationMode(c) == fmi3OK, "exit init");
    if (event_mode) {
        update(c);
        expect(fmi3EnterStepMode(c) == fmi3OK, "step mode");
    }
    for (k = 0; k < 200 && failures == 0; k++) {
        double target = (k + 1) * 0.013;
        while (t < target - 1e-12 && failures == 0) {
            expect(fmi3DoStep(c, t, target - t, fmi3True, &event, &stop, &early, &last) ==
                   fmi3OK, "step");
            t = last;
            if (event) {
                expect(fmi3EnterEventMode(c) == fmi3OK, "event mode");
                update(c);
                expect(fmi3EnterStepMode(c) == fmi3OK, "back to step mode");
            }
        }
        expect(fmi3GetFloat64(c, vr, n_real, values, n_real) == fmi3OK, "get");
    }
    expect(fmi3GetFMUState(c, &state) == fmi3OK, "get state");
    expect(fmi3SerializedFMUStateSize(c, state, &size) == fmi3OK && size > 0, "size");
    bytes = (fmi3Byte *)malloc(size);
    expect(fmi3SerializeFMUState(c, state, bytes, size) == fmi3OK, "serialize");
    expect(fmi3DeserializeFMUState(c, bytes, size, &copy) == fmi3OK, "deserialize");
    expect(fmi3SetFMUState(c, copy) == fmi3OK, "set state");
    for (k = 0; k < 50; k++) {
        fmi3FMUState junk = NULL;
        size_t j;
        for (j = 16; j < size; j++) {
            if (next_random() % 8 == 0) {
                bytes[j] = (fmi3Byte)(next_random() & 0xff);
            }
        }
        if (fmi3DeserializeFMUState(c, bytes, size, &junk) == fmi3OK) {
            if (fmi3SetFMUState(c, junk) == fmi3OK) {
                fmi3DoStep(c, 2.6, 0.01, fmi3True, &event, &stop, &early, &last);
            }
            fmi3FreeFMUState(c, &junk);
        }
        fmi3Reset(c);
    }
    expect(fmi3DeserializeFMUState(c, bytes, size - 1, &copy) == fmi3Error, "short state");
    free(bytes);
    fmi3Reset(c);
    expect(fmi3FreeFMUState(c, &state) == fmi3OK, "free state");
    expect(fmi3FreeFMUState(c, &copy) == fmi3OK, "free copy");
    fmi3FreeInstance(c);
}

static void normal_run_me(void)
{
    fmi3Instance c = new_me("normal-me");
    fmi3ValueReference vr[MODEL_N_VARIABLES], out[MODEL_N_VARIABLES];
    fmi3Float64 values[MODEL_N_VARIABLES], x[MODEL_N_STATES + 1], dx[MODEL_N_STATES + 1];
    fmi3Float64 seed[MODEL_N_VARIABLES], sens[MODEL_N_VARIABLES];
    fmi3Float64 z[MODEL_NUMBER_OF_EVENT_INDICATORS + 1], zv[MODEL_NUMBER_OF_EVENT_INDICATORS + 1];
    fmi3Boolean enter = fmi3True, stop = fmi3True;
    size_t n_real = real_vrs(vr), n_out = 0, n = 99, nz = 99, i;
    double t = 0.0, next;
    int k;
    expect(c != NULL, "instantiate ME");
    expect(fmi3GetNumberOfContinuousStates(c, &n) == fmi3OK && n == MODEL_N_STATES, "nx");
    /* the count of the generated header, which is the modelDescription's (the same table) */
    expect(fmi3GetNumberOfEventIndicators(c, &nz) == fmi3OK &&
               nz == MODEL_NUMBER_OF_EVENT_INDICATORS, "nz");
    nz = MODEL_NUMBER_OF_EVENT_INDICATORS;
    expect(fmi3GetNominalsOfContinuousStates(c, x, MODEL_N_STATES) == fmi3OK, "nominals");
    expect(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0) == fmi3OK,
           "enter init ME");
    expect(fmi3GetContinuousStates(c, x, MODEL_N_STATES) == fmi3OK, "states in init");
    expect(fmi3ExitInitializationMode(c) == fmi3OK, "exit init ME");
    next = update(c);
    expect(fmi3EnterContinuousTimeMode(c) == fmi3OK, "continuous-time mode");
    for (k = 0; k < 400; k++) {
        double h = t + 0.005 >= next ? next - t : 0.005;
        expect(fmi3GetContinuousStates(c, x, MODEL_N_STATES) == fmi3OK, "get x");
        expect(fmi3GetContinuousStateDerivatives(c, dx, MODEL_N_STATES) == fmi3OK, "get dx");
        expect(fmi3GetEventIndicators(c, z, nz) == fmi3OK, "event indicators");
        /* they are the values of the variables the <EventIndicator> elements name */
        expect(fmi3GetFloat64(c, fmu_event_indicator_vr, nz, zv, nz) == fmi3OK &&
                   memcmp(z, zv, nz * sizeof(z[0])) == 0, "event indicators are variables");
        for (i = 0; i < MODEL_N_STATES; i++) {
            x[i] += h * dx[i];
        }
        t += h;
        expect(fmi3SetTime(c, t) == fmi3OK, "set time");
        expect(fmi3SetContinuousStates(c, x, MODEL_N_STATES) == fmi3OK, "set x");
        expect(fmi3CompletedIntegratorStep(c, fmi3True, &enter, &stop) == fmi3OK && !enter &&
               !stop, "completed integrator step");
        expect(fmi3GetFloat64(c, vr, n_real, values, n_real) == fmi3OK, "get ME");
        if (t >= next) {
            expect(fmi3EnterEventMode(c) == fmi3OK, "enter event mode");
            next = update(c);
            expect(next > t, "next event after now");
            expect(fmi3EnterContinuousTimeMode(c) == fmi3OK, "continuous-time mode again");
        }
    }
    for (i = 1; i <= MODEL_N_VARIABLES; i++) {
        if (fmu_variable_table[i].causality == FMU_OUTPUT && fmu_variable_table[i].type == FMU_REAL) {
            seed[n_out] = 1.0;
            out[n_out++] = (fmi3ValueReference)i;
        }
    }
    expect(fmi3GetDirectionalDerivative(c, out, n_out, fmu_state_vr, MODEL_N_STATES, seed,
                                        MODEL_N_STATES, sens, n_out) ==
               (MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE ? fmi3OK : fmi3Error), "directional");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
    expect(fmi3GetAdjointDerivative(c, out, n_out, fmu_state_vr, MODEL_N_STATES, seed, n_out,
                                    sens, MODEL_N_STATES) ==
               (MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE ? fmi3OK : fmi3Error), "adjoint");
    fmi3FreeInstance(c);
}

static void misuse(void)
{
    fmi3Instance c;
    fmi3ValueReference bad_vr[2] = {0, MODEL_N_VARIABLES + 7};
    fmi3Float64 values[4] = {0.0, 0.0, 0.0, 0.0};
    fmi3String unknown_category[1] = {"noSuchCategory"};
    fmi3Boolean a, b, e, d, f;
    fmi3Float64 g;
    fmi3Int64 big[1] = {(fmi3Int64)1 << 40};
    fmi3FMUState cs_state = NULL;
    expect(fmi3InstantiateCoSimulation("x", "{wrong}", "", 0, 1, 0, 0, NULL, 0, NULL, logger,
                                       NULL) == NULL, "wrong token refused");
    expect(fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 1, 0, 0, bad_vr, 2, NULL, NULL,
                                       NULL) == NULL, "intermediate variables refused");
    c = fmi3InstantiateCoSimulation("x", MODEL_GUID, "", 0, 1, 1, 1, NULL, 0, NULL, logger, NULL);
    expect((c == NULL) == !MODEL_HAS_EVENT_MODE, "eventModeUsed refused exactly without event mode");
    fmi3FreeInstance(c);
    expect(fmi3InstantiateModelExchange(NULL, NULL, NULL, 0, 0, NULL, NULL) == NULL,
           "NULL token refused");
    expect(fmi3InstantiateScheduledExecution("x", MODEL_GUID, "", 0, 1, NULL, logger, NULL, NULL,
                                             NULL) == NULL, "scheduled execution refused");
    expect(fmi3DoStep(NULL, 0.0, 0.1, 1, &a, &b, &e, &g) == fmi3Error, "NULL instance");
    fmi3FreeInstance(NULL);
    c = new_cs(NULL, 0);
    expect(fmi3DoStep(c, 0.0, 0.1, 1, &a, &b, &e, &g) == fmi3Error, "step before init");
    fmi3Reset(c);
    expect(fmi3GetFloat64(c, bad_vr, 1, values, 1) == fmi3Error, "get while instantiated");
    fmi3Reset(c);
    expect(fmi3SetFloat64(c, bad_vr, 2, values, 2) == fmi3Error, "bad value reference");
    fmi3Reset(c);
    expect(fmi3SetFloat64(c, NULL, 2, values, 2) == fmi3Error, "NULL vr");
    fmi3Reset(c);
    expect(fmi3SetFloat64(c, bad_vr + 1, 1, values, 3) == fmi3Error, "nValues");
    fmi3Reset(c);
    expect(fmi3SetInt64(c, bad_vr + 1, 1, big, 1) == fmi3Error, "Int64 out of range");
    fmi3Reset(c);
    expect(fmi3SetDebugLogging(c, 1, 1, unknown_category) == fmi3Error, "bad category");
    fmi3Reset(c);
    expect(fmi3EnterInitializationMode(c, 1, -1.0, 0.0, 0, 0.0) == fmi3Error, "bad tolerance");
    fmi3Reset(c);
    expect(fmi3EnterConfigurationMode(c) == fmi3Error, "configuration mode");
    fmi3Reset(c);
    expect(fmi3EvaluateDiscreteStates(c) == fmi3Error, "evaluate discrete states");
    fmi3Reset(c);
    expect(fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0) == fmi3OK, "enter");
    expect(fmi3ExitInitializationMode(c) == fmi3OK, "exit");
    expect(fmi3DoStep(c, 0.0, 0.1, 1, NULL, &b, &e, &g) == fmi3Error, "NULL eventHandling");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    expect(fmi3DoStep(c, 5.0, 0.1, 1, &a, &b, &e, &g) == fmi3Error, "wrong communication point");
    expect(fmi3DoStep(c, 0.0, 0.1, 1, &a, &b, &e, &g) == fmi3Error, "step in error state");
    expect(fmi3Reset(c) == fmi3OK, "reset from error");
    expect(fmi3SetTime(c, 1.0) == fmi3Error, "ME call on a CS instance");
    fmi3Reset(c);
    expect(fmi3GetFMUState(c, &cs_state) == fmi3OK, "CS state");
    fmi3FreeInstance(c);

    c = new_me("me-misuse");
    expect(c != NULL, "instantiate ME");
    expect(fmi3SetFMUState(c, cs_state) == fmi3OK, "instantiated state fits both");
    fmi3FreeFMUState(c, &cs_state);
    expect(fmi3EnterEventMode(c) == fmi3Error, "event mode before init");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    expect(fmi3ExitInitializationMode(c) == fmi3OK, "exit init to event mode");
    expect(fmi3DoStep(c, 0.0, 0.1, 1, &a, &b, &e, &g) == fmi3Error, "CS call on an ME instance");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    expect(fmi3UpdateDiscreteStates(c, &a, &b, &e, &d, &f, NULL) == fmi3Error, "NULL next");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    expect(fmi3SetContinuousStates(c, values, 0) == fmi3Error, "states in event mode");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    update(c);
    expect(fmi3EnterContinuousTimeMode(c) == fmi3OK, "continuous");
    expect(fmi3SetContinuousStates(c, values, MODEL_N_STATES + 1) == fmi3Error, "wrong nx");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    update(c);
    fmi3EnterContinuousTimeMode(c);
    expect(fmi3SetTime(c, NAN) == fmi3Error, "non-finite time");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    update(c);
    fmi3EnterContinuousTimeMode(c);
    expect(fmi3CompletedIntegratorStep(c, 1, NULL, &a) == fmi3Error, "NULL flags");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    update(c);
    fmi3EnterContinuousTimeMode(c);
    expect(fmi3GetEventIndicators(c, NULL, MODEL_NUMBER_OF_EVENT_INDICATORS) ==
               (MODEL_NUMBER_OF_EVENT_INDICATORS ? fmi3Error : fmi3OK),
           "NULL event indicators");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    fmi3ExitInitializationMode(c);
    update(c);
    fmi3EnterContinuousTimeMode(c);
    expect(fmi3GetEventIndicators(c, values, MODEL_NUMBER_OF_EVENT_INDICATORS + 1) == fmi3Error,
           "wrong number of event indicators");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    expect(fmi3GetDirectionalDerivative(c, bad_vr, 2, bad_vr, 2, values, 2, values, 2) ==
           fmi3Error, "bad directional derivative references");
    fmi3Reset(c);
    fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
    expect(fmi3GetAdjointDerivative(c, bad_vr, 2, bad_vr, 2, values, 2, values, 2) ==
           fmi3Error, "bad adjoint derivative references");
    fmi3FreeInstance(c);
}

static fmi3Float64 random_real(void)
{
    switch (next_random() % 10) {
    case 0:
        return NAN;
    case 1:
        return INFINITY;
    case 2:
        return -1e300;
    case 3:
        return 0.0;
    case 4:
        return -random_unit();
    default:
        return random_unit() * 10.0;
    }
}

static void random_calls(long count)
{
    fmi3Instance inst[3];
    fmi3FMUState states[3] = {NULL, NULL, NULL};
    double time[3] = {0.0, 0.0, 0.0};
    long k;
    inst[0] = new_cs("a", 0);
    inst[1] = new_cs("b", 1);
    inst[2] = new_me("c");
    for (k = 0; k < count; k++) {
        int which = (int)(next_random() % 3);
        fmi3Instance c = inst[which];
        fmi3ValueReference vr[4];
        fmi3Float64 r[4], sens[4];
        fmi3Int32 n[4];
        fmi3Int64 n64[4];
        fmi3Boolean b[4], f1, f2, f3, f4, f5;
        fmi3Float64 last;
        size_t nvr = (size_t)(next_random() % 4), j, size = 0;
        size_t nv = next_random() % 8 == 0 ? (size_t)(next_random() % 4) : nvr;
        for (j = 0; j < 4; j++) {
            vr[j] = (fmi3ValueReference)(next_random() % (MODEL_N_VARIABLES + 3));
            r[j] = random_real();
            n[j] = (fmi3Int32)(next_random() % 2001) - 1000;
            n64[j] = (fmi3Int64)(next_random() % 5) - 2;
            b[j] = (fmi3Boolean)(next_random() % 2);
        }
        switch (next_random() % 30) {
        case 0:
            fmi3EnterInitializationMode(c, (fmi3Boolean)(next_random() % 2),
                                        random_unit() * 1e-4, 0.0,
                                        (fmi3Boolean)(next_random() % 2), 100.0 * random_unit());
            time[which] = 0.0;
            break;
        case 1:
            fmi3ExitInitializationMode(c);
            break;
        case 2:
        case 3:
        case 4: {
            double h = next_random() % 5 == 0 ? random_real() : 0.001 + 0.2 * random_unit();
            double t = next_random() % 10 == 0 ? random_real() : time[which];
            if (fmi3DoStep(c, t, h, fmi3False, &f1, &f2, &f3, &last) <= fmi3Warning) {
                time[which] = last;
            }
            break;
        }
        case 5:
            fmi3SetFloat64(c, vr, nvr, r, nv);
            break;
        case 6:
            fmi3GetFloat64(c, vr, nvr, r, nv);
            break;
        case 7:
            fmi3SetInt32(c, vr, nvr, n, nv);
            fmi3GetInt32(c, vr, nvr, n, nv);
            break;
        case 8:
            fmi3SetInt64(c, vr, nvr, n64, nv);
            fmi3GetInt64(c, vr, nvr, n64, nv);
            break;
        case 9:
            fmi3SetBoolean(c, vr, nvr, b, nv);
            fmi3GetBoolean(c, vr, nvr, b, nv);
            break;
        case 10:
            fmi3GetFMUState(c, &states[which]);
            break;
        case 11:
            if (states[which] != NULL) {
                fmi3SetFMUState(c, states[which]);
            }
            break;
        case 12:
            fmi3FreeFMUState(c, &states[which]);
            break;
        case 13:
            if (states[which] != NULL &&
                fmi3SerializedFMUStateSize(c, states[which], &size) == fmi3OK) {
                fmi3Byte *bytes = (fmi3Byte *)malloc(size);
                fmi3FMUState other = NULL;
                if (fmi3SerializeFMUState(c, states[which], bytes, size) == fmi3OK &&
                    fmi3DeserializeFMUState(c, bytes, size, &other) == fmi3OK) {
                    fmi3FreeFMUState(c, &other);
                }
                free(bytes);
            }
            break;
        case 14:
            fmi3Terminate(c);
            break;
        case 15:
            fmi3Reset(c);
            time[which] = 0.0;
            break;
        case 16:
            fmi3SetDebugLogging(c, (fmi3Boolean)(next_random() % 2), 0, NULL);
            break;
        case 17:
        case 18:
            /* to step or event mode, with random values set on the way */
            fmi3Reset(c);
            fmi3SetFloat64(c, vr, nvr, r, nvr);
            fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
            fmi3SetInt32(c, vr, nvr, n, nvr);
            if (fmi3ExitInitializationMode(c) != fmi3OK) {
                fmi3Reset(c);
                fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0);
                fmi3ExitInitializationMode(c);
            }
            time[which] = 0.0;
            break;
        case 19:
            fmi3EnterEventMode(c);
            break;
        case 20:
            fmi3UpdateDiscreteStates(c, &f1, &f2, &f3, &f4, &f5,
                                     next_random() % 8 == 0 ? NULL : &last);
            break;
        case 21:
            if (next_random() % 2) {
                fmi3EnterContinuousTimeMode(c);
            } else {
                fmi3EnterStepMode(c);
            }
            break;
        case 22:
            fmi3CompletedIntegratorStep(c, fmi3True, next_random() % 8 == 0 ? NULL : &f1, &f2);
            break;
        case 23:
            fmi3SetTime(c, next_random() % 4 == 0 ? random_real() : time[which] + random_unit());
            break;
        case 24:
        case 25: {
            fmi3Float64 x[MODEL_N_STATES + 4];
            size_t nx = next_random() % 8 == 0 ? (size_t)(next_random() % 4) : MODEL_N_STATES;
            for (j = 0; j < MODEL_N_STATES + 4; j++) {
                x[j] = random_real();
            }
            if (next_random() % 2) {
                fmi3SetContinuousStates(c, next_random() % 8 == 0 ? NULL : x, nx);
            } else {
                fmi3GetContinuousStates(c, x, nx);
                fmi3GetContinuousStateDerivatives(c, next_random() % 8 == 0 ? NULL : x, nx);
                fmi3GetNominalsOfContinuousStates(c, x, nx);
                fmi3GetEventIndicators(c, x, nx);
                fmi3GetNumberOfContinuousStates(c, next_random() % 4 == 0 ? NULL : &size);
            }
            break;
        }
        case 26: {
            size_t nk = nvr > 0 ? nvr - 1 : 0;
            if (next_random() % 2) {
                fmi3GetDirectionalDerivative(c, vr, nvr, vr + 1, nk, r, nk,
                                             next_random() % 8 == 0 ? NULL : sens, nvr);
            } else {
                fmi3GetAdjointDerivative(c, vr, nvr, vr + 1, nk, r, next_random() % 8 ? nvr : 3,
                                         next_random() % 8 == 0 ? NULL : sens, nk);
            }
            break;
        }
        case 27:
            if (states[(which + 1) % 3] != NULL) {
                fmi3SetFMUState(c, states[(which + 1) % 3]); /* another instance's state */
            }
            break;
        case 28:
            fmi3GetOutputDerivatives(c, vr, nvr, n, r, nvr);
            fmi3SetUInt8(c, vr, nvr, (const fmi3UInt8 *)n, nvr);
            fmi3GetClock(c, vr, nvr, b);
            break;
        default:
            fmi3GetIntervalDecimal(c, vr, nvr, r, NULL);
            fmi3EnterConfigurationMode(c);
            break;
        }
    }
    fmi3FreeFMUState(inst[0], &states[0]);
    fmi3FreeFMUState(inst[1], &states[1]);
    fmi3FreeFMUState(inst[2], &states[2]);
    fmi3FreeInstance(inst[0]);
    fmi3FreeInstance(inst[1]);
    fmi3FreeInstance(inst[2]);
}

int main(int argc, char **argv)
{
    long count = argc > 1 ? atol(argv[1]) : 20000;
    if (argc > 2) {
        rng_state = (unsigned long long)atoll(argv[2]) * 2654435761ULL + 1ULL;
    }
    normal_run_cs(0);
    normal_run_cs(1);
    normal_run_me();
    misuse();
    random_calls(count);
    if (failures == 0) {
        printf("ok: %ld random calls, %s (FMI 3.0)\n", count, MODEL_IDENTIFIER_STRING);
    }
    return failures == 0 ? 0 : 1;
}
