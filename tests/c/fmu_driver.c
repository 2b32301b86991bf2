/*
 * Sanitizer harness: compiled together with one FMU's staged sources (and the generated
 * variable table) under -fsanitize=address,undefined, it drives the fmi2 API through a
 * normal run of each interface (Co-Simulation and Model Exchange), a list of misuses, and a
 * long seeded random call sequence over a co-simulation and a model-exchange instance that
 * mixes the functions of both interfaces.
 * Exit status 0 and no sanitizer report mean every path was memory- and UB-clean; the
 * harness also checks that every allocation made through the callbacks is freed.
 *
 * usage: fmu_driver [random_calls] [seed]
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_variables.h"

static long live_allocations = 0;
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

static void *allocate(size_t n, size_t size)
{
    void *p = calloc(n, size);
    if (p != NULL) {
        live_allocations++;
    }
    return p;
}

static void release(void *p)
{
    if (p != NULL) {
        live_allocations--;
    }
    free(p);
}

/* A logger as importers write it: the message is a format string with the varargs. */
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    char buffer[4096];
    va_list args;
    (void)env;
    (void)status;
    va_start(args, message);
    vsnprintf(buffer, sizeof(buffer), message, args);
    va_end(args);
    if (getenv("FMU_DRIVER_VERBOSE") != NULL) {
        printf("[%s] %s: %s\n", category, name, buffer);
    }
}

static const fmi2CallbackFunctions callbacks = {logger, allocate, release, NULL, NULL};

static int failures = 0;

static void expect(int condition, const char *what)
{
    if (!condition) {
        fprintf(stderr, "FAILED: %s\n", what);
        failures++;
    }
}

static fmi2Component new_instance(const char *name)
{
    return fmi2Instantiate(name, fmi2CoSimulation, MODEL_GUID, "file:///tmp", &callbacks,
                           fmi2False, fmi2True);
}

static fmi2Component new_me_instance(const char *name)
{
    return fmi2Instantiate(name, fmi2ModelExchange, MODEL_GUID, "file:///tmp", &callbacks,
                           fmi2False, fmi2True);
}

/* The event iteration of Model Exchange; returns the next time event (or HUGE_VAL). */
static double event_iteration(fmi2Component c)
{
    fmi2EventInfo info;
    memset(&info, 0, sizeof(info));
    info.newDiscreteStatesNeeded = fmi2True;
    while (info.newDiscreteStatesNeeded) {
        if (fmi2NewDiscreteStates(c, &info) != fmi2OK) {
            return HUGE_VAL;
        }
    }
    return info.nextEventTimeDefined ? info.nextEventTime : HUGE_VAL;
}

/* Model Exchange with an explicit Euler integrator, stopping at every time event. */
static void normal_run_me(void)
{
    fmi2Component c = new_me_instance("normal-me");
    fmi2ValueReference vr[MODEL_N_VARIABLES], known[MODEL_N_STATES + 1];
    fmi2Real values[MODEL_N_VARIABLES], x[MODEL_N_STATES + 1], dx[MODEL_N_STATES + 1];
    fmi2Real z[MODEL_NUMBER_OF_EVENT_INDICATORS + 1];
    fmi2Real nominal[MODEL_N_STATES + 1], seed[MODEL_N_STATES + 1];
    fmi2FMUstate state = NULL;
    fmi2Boolean enter_event = fmi2True, terminate = fmi2True;
    size_t n_real = 0, n_out = 0, i;
    double t = 0.0, next_event;
    int k;
    expect(c != NULL, "instantiate ME");
    for (i = 1; i <= MODEL_N_VARIABLES; i++) {
        if (fmu_variable_table[i].type == FMU_REAL) {
            vr[n_real++] = (fmi2ValueReference)i;
        }
    }
    expect(fmi2GetNominalsOfContinuousStates(c, nominal, MODEL_N_STATES) == fmi2OK, "nominals");
    expect(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup ME");
    expect(fmi2EnterInitializationMode(c) == fmi2OK, "enter init ME");
    expect(fmi2GetContinuousStates(c, x, MODEL_N_STATES) == fmi2OK, "states in init");
    expect(fmi2ExitInitializationMode(c) == fmi2OK, "exit init ME");
    next_event = event_iteration(c);
    expect(fmi2EnterContinuousTimeMode(c) == fmi2OK, "continuous-time mode");
    for (k = 0; k < 400; k++) {
        double h = 0.005;
        if (t + h >= next_event) {
            h = next_event - t;
        }
        expect(fmi2GetContinuousStates(c, x, MODEL_N_STATES) == fmi2OK, "get x");
        expect(fmi2GetDerivatives(c, dx, MODEL_N_STATES) == fmi2OK, "get dx");
        expect(fmi2GetEventIndicators(c, z, MODEL_NUMBER_OF_EVENT_INDICATORS) == fmi2OK,
               "event indicators");
        for (i = 0; i < MODEL_N_STATES; i++) {
            x[i] += h * dx[i];
        }
        t += h;
        expect(fmi2SetTime(c, t) == fmi2OK, "set time");
        expect(fmi2SetContinuousStates(c, x, MODEL_N_STATES) == fmi2OK, "set x");
        expect(fmi2CompletedIntegratorStep(c, fmi2True, &enter_event, &terminate) == fmi2OK &&
               !enter_event && !terminate, "completed integrator step");
        expect(fmi2GetReal(c, vr, n_real, values) == fmi2OK, "get ME");
        if (t >= next_event) {
            expect(fmi2EnterEventMode(c) == fmi2OK, "enter event mode");
            next_event = event_iteration(c);
            expect(next_event > t, "next event after now");
            expect(fmi2EnterContinuousTimeMode(c) == fmi2OK, "back to continuous-time mode");
        }
    }
    for (i = 1; i <= MODEL_N_VARIABLES && n_out < MODEL_N_STATES + 1; i++) {
        if (fmu_variable_table[i].causality == FMU_OUTPUT && fmu_variable_table[i].type == FMU_REAL) {
            known[n_out++] = (fmi2ValueReference)i;
        }
    }
    for (i = 0; i < MODEL_N_STATES; i++) {
        seed[i] = 1.0;
    }
    expect(fmi2GetFMUstate(c, &state) == fmi2OK, "get ME state");
    expect(fmi2SetFMUstate(c, state) == fmi2OK, "set ME state");
    expect(fmi2Terminate(c) == fmi2OK, "terminate ME");
    expect(fmi2GetDirectionalDerivative(c, known, n_out, fmu_state_vr, MODEL_N_STATES, seed,
                                        dx) == (MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE
                                                    ? fmi2OK : fmi2Error),
           "directional derivative after terminate");
    expect(fmi2FreeFMUstate(c, &state) == fmi2OK, "free ME state");
    fmi2FreeInstance(c);
}

static void normal_run(void)
{
    fmi2Component c = new_instance("normal");
    fmi2ValueReference vr[MODEL_N_VARIABLES];
    fmi2Real values[MODEL_N_VARIABLES];
    fmi2FMUstate state = NULL, copy = NULL;
    fmi2Byte *bytes;
    size_t n_real = 0, size = 0;
    int k, i;
    expect(c != NULL, "instantiate");
    for (i = 1; i <= MODEL_N_VARIABLES; i++) {
        if (fmu_variable_table[i].type == FMU_REAL) {
            vr[n_real++] = (fmi2ValueReference)i;
        }
    }
    expect(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK, "setup");
    expect(fmi2EnterInitializationMode(c) == fmi2OK, "enter init");
    expect(fmi2GetReal(c, vr, n_real, values) == fmi2OK, "get in init");
    expect(fmi2ExitInitializationMode(c) == fmi2OK, "exit init");
    for (k = 0; k < 200; k++) {
        expect(fmi2DoStep(c, k * 0.01, 0.01, fmi2True) == fmi2OK, "step");
        expect(fmi2GetReal(c, vr, n_real, values) == fmi2OK, "get");
    }
    expect(fmi2GetFMUstate(c, &state) == fmi2OK, "get state");
    expect(fmi2SerializedFMUstateSize(c, state, &size) == fmi2OK && size > 0, "size");
    bytes = (fmi2Byte *)malloc(size);
    expect(fmi2SerializeFMUstate(c, state, bytes, size) == fmi2OK, "serialize");
    expect(fmi2DeSerializeFMUstate(c, bytes, size, &copy) == fmi2OK, "deserialize");
    expect(fmi2SetFMUstate(c, copy) == fmi2OK, "set state");
    /* corrupt payloads with a valid header must be rejected or be harmless */
    for (k = 0; k < 50; k++) {
        fmi2FMUstate junk = NULL;
        size_t j;
        for (j = 16; j < size; j++) {
            if (next_random() % 8 == 0) {
                bytes[j] = (fmi2Byte)(next_random() & 0xff);
            }
        }
        if (fmi2DeSerializeFMUstate(c, bytes, size, &junk) == fmi2OK) {
            if (fmi2SetFMUstate(c, junk) == fmi2OK) {
                fmi2DoStep(c, 2.0, 0.01, fmi2True);
            }
            fmi2FreeFMUstate(c, &junk);
        }
        fmi2Reset(c);
    }
    expect(fmi2DeSerializeFMUstate(c, bytes, size - 1, &copy) == fmi2Error, "short state");
    free(bytes);
    fmi2Reset(c);
    expect(fmi2FreeFMUstate(c, &state) == fmi2OK, "free state");
    expect(fmi2FreeFMUstate(c, &copy) == fmi2OK, "free copy");
    fmi2FreeInstance(c);
}

static void misuse(void)
{
    fmi2Component c;
    fmi2ValueReference bad_vr[2] = {0, MODEL_N_VARIABLES + 7};
    fmi2Real values[2] = {0.0, 0.0};
    fmi2String unknown_category[1] = {"noSuchCategory"};
    fmi2EventInfo info;
    fmi2Boolean flag;
    fmi2FMUstate cs_state = NULL;
    expect(fmi2Instantiate("x", (fmi2Type)7, MODEL_GUID, "", &callbacks, 0, 1) == NULL,
           "unknown fmuType refused");
    expect(fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &callbacks, 0, 1) == NULL,
           "wrong guid refused");
    expect(fmi2Instantiate("x", fmi2CoSimulation, MODEL_GUID, "", NULL, 0, 1) == NULL,
           "no callbacks refused");
    expect(fmi2DoStep(NULL, 0.0, 0.1, 1) == fmi2Error, "NULL instance");
    c = new_instance(NULL);
    expect(fmi2DoStep(c, 0.0, 0.1, 1) == fmi2Error, "step before init");
    fmi2Reset(c);
    expect(fmi2GetReal(c, bad_vr, 1, values) == fmi2Error, "get while instantiated");
    fmi2Reset(c);
    expect(fmi2SetReal(c, bad_vr, 2, values) == fmi2Error, "bad value reference");
    fmi2Reset(c);
    expect(fmi2SetReal(c, NULL, 2, values) == fmi2Error, "NULL vr");
    fmi2Reset(c);
    expect(fmi2SetDebugLogging(c, 1, 1, unknown_category) == fmi2Error, "bad category");
    fmi2Reset(c);
    expect(fmi2SetupExperiment(c, 1, -1.0, 0.0, 0, 0.0) == fmi2Error, "bad tolerance");
    fmi2Reset(c);
    expect(fmi2EnterInitializationMode(c) == fmi2OK, "enter");
    expect(fmi2ExitInitializationMode(c) == fmi2OK, "exit");
    expect(fmi2DoStep(c, 5.0, 0.1, 1) == fmi2Error, "wrong communication point");
    expect(fmi2DoStep(c, 0.0, 0.1, 1) == fmi2Error, "step in error state");
    expect(fmi2Reset(c) == fmi2OK, "reset from error");
    expect(fmi2CancelStep(c) == fmi2Error, "cancel");
    expect(fmi2SetTime(c, 1.0) == fmi2Error, "ME call on a CS instance");
    fmi2Reset(c);
    expect(fmi2GetFMUstate(c, &cs_state) == fmi2OK, "CS state");
    fmi2FreeInstance(c);

    c = new_me_instance("me-misuse");
    expect(c != NULL, "instantiate ME");
    expect(fmi2SetFMUstate(c, cs_state) == fmi2OK, "instantiated state fits both");
    fmi2FreeFMUstate(c, &cs_state);
    expect(fmi2EnterEventMode(c) == fmi2Error, "event mode before init");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    expect(fmi2ExitInitializationMode(c) == fmi2OK, "exit init to event mode");
    expect(fmi2DoStep(c, 0.0, 0.1, 1) == fmi2Error, "CS call on an ME instance");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    expect(fmi2NewDiscreteStates(c, NULL) == fmi2Error, "NULL eventInfo");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    expect(fmi2SetContinuousStates(c, values, 0) == fmi2Error, "states in event mode");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    expect(fmi2NewDiscreteStates(c, &info) == fmi2OK, "new discrete states");
    expect(fmi2EnterContinuousTimeMode(c) == fmi2OK, "continuous");
    expect(fmi2SetContinuousStates(c, values, MODEL_N_STATES + 1) == fmi2Error, "wrong nx");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    fmi2NewDiscreteStates(c, &info);
    fmi2EnterContinuousTimeMode(c);
    expect(fmi2GetDerivatives(c, NULL, MODEL_N_STATES) == (MODEL_N_STATES ? fmi2Error : fmi2OK),
           "NULL derivatives");
    expect(fmi2GetEventIndicators(c, NULL, MODEL_NUMBER_OF_EVENT_INDICATORS) ==
               (MODEL_NUMBER_OF_EVENT_INDICATORS ? fmi2Error : fmi2OK),
           "NULL event indicators");
    expect(fmi2GetEventIndicators(c, values, MODEL_NUMBER_OF_EVENT_INDICATORS + 1) == fmi2Error,
           "wrong number of event indicators");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    fmi2NewDiscreteStates(c, &info);
    fmi2EnterContinuousTimeMode(c);
    expect(fmi2SetTime(c, NAN) == fmi2Error, "non-finite time");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    fmi2NewDiscreteStates(c, &info);
    fmi2EnterContinuousTimeMode(c);
    expect(fmi2CompletedIntegratorStep(c, 1, NULL, &flag) == fmi2Error, "NULL flags");
    fmi2Reset(c);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    expect(fmi2GetDirectionalDerivative(c, bad_vr, 2, bad_vr, 2, values, values) == fmi2Error,
           "bad directional derivative references");
    fmi2FreeInstance(c);
}

static fmi2Real random_real(void)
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
    fmi2Component inst[2];
    fmi2FMUstate states[2] = {NULL, NULL};
    double time[2] = {0.0, 0.0};
    long k;
    inst[0] = new_instance("a");
    inst[1] = new_me_instance("b");
    for (k = 0; k < count; k++) {
        int which = (int)(next_random() % 2);
        fmi2Component c = inst[which];
        fmi2ValueReference vr[4];
        fmi2Real r[4];
        fmi2Integer n[4];
        fmi2Boolean b[4];
        size_t nvr = (size_t)(next_random() % 4), j, size = 0;
        for (j = 0; j < 4; j++) {
            vr[j] = (fmi2ValueReference)(next_random() % (MODEL_N_VARIABLES + 3));
            r[j] = random_real();
            n[j] = (fmi2Integer)(next_random() % 2001) - 1000;
            b[j] = (fmi2Boolean)(next_random() % 3);
        }
        switch (next_random() % 32) {
        case 0:
            fmi2SetupExperiment(c, (fmi2Boolean)(next_random() % 2), random_unit() * 1e-4, 0.0,
                                (fmi2Boolean)(next_random() % 2), 100.0 * random_unit());
            time[which] = 0.0;
            break;
        case 1:
            fmi2EnterInitializationMode(c);
            break;
        case 2:
            fmi2ExitInitializationMode(c);
            break;
        case 3:
        case 4:
        case 5: {
            double h = next_random() % 5 == 0 ? random_real() : 0.001 + 0.2 * random_unit();
            double t = next_random() % 10 == 0 ? random_real() : time[which];
            if (fmi2DoStep(c, t, h, fmi2False) == fmi2OK) {
                time[which] = t + h;
            }
            break;
        }
        case 6:
            fmi2SetReal(c, vr, nvr, r);
            break;
        case 7:
            fmi2GetReal(c, vr, nvr, r);
            break;
        case 8:
            fmi2SetInteger(c, vr, nvr, n);
            fmi2GetInteger(c, vr, nvr, n);
            break;
        case 9:
            fmi2SetBoolean(c, vr, nvr, b);
            fmi2GetBoolean(c, vr, nvr, b);
            break;
        case 10:
            fmi2GetFMUstate(c, &states[which]);
            break;
        case 11:
            if (states[which] != NULL) {
                fmi2SetFMUstate(c, states[which]);
            }
            break;
        case 12:
            fmi2FreeFMUstate(c, &states[which]);
            break;
        case 13:
            if (states[which] != NULL &&
                fmi2SerializedFMUstateSize(c, states[which], &size) == fmi2OK) {
                fmi2Byte *bytes = (fmi2Byte *)malloc(size);
                fmi2FMUstate other = NULL;
                if (fmi2SerializeFMUstate(c, states[which], bytes, size) == fmi2OK &&
                    fmi2DeSerializeFMUstate(c, bytes, size, &other) == fmi2OK) {
                    fmi2FreeFMUstate(c, &other);
                }
                free(bytes);
            }
            break;
        case 14:
            fmi2Terminate(c);
            break;
        case 15:
            fmi2Reset(c);
            time[which] = 0.0;
            break;
        case 16:
            fmi2SetDebugLogging(c, (fmi2Boolean)(next_random() % 2), 0, NULL);
            break;
        case 17:
        case 18:
        case 19:
            /* back to step mode, with random values set on the way */
            fmi2Reset(c);
            fmi2SetReal(c, vr, nvr, r);
            fmi2EnterInitializationMode(c);
            fmi2SetInteger(c, vr, nvr, n);
            if (fmi2ExitInitializationMode(c) != fmi2OK) {
                fmi2Reset(c);
                fmi2EnterInitializationMode(c);
                fmi2ExitInitializationMode(c);
            }
            time[which] = 0.0;
            break;
        case 21:
            fmi2EnterEventMode(c);
            break;
        case 22: {
            fmi2EventInfo info;
            fmi2NewDiscreteStates(c, next_random() % 8 == 0 ? NULL : &info);
            break;
        }
        case 23:
            fmi2EnterContinuousTimeMode(c);
            break;
        case 24: {
            fmi2Boolean enter, stop;
            fmi2CompletedIntegratorStep(c, fmi2True, next_random() % 8 == 0 ? NULL : &enter,
                                        &stop);
            break;
        }
        case 25:
            fmi2SetTime(c, next_random() % 4 == 0 ? random_real() : time[which] + random_unit());
            break;
        case 26:
        case 27: {
            fmi2Real x[MODEL_N_STATES + 4];
            size_t nx = next_random() % 8 == 0 ? (size_t)(next_random() % 4) : MODEL_N_STATES;
            for (j = 0; j < MODEL_N_STATES + 4; j++) {
                x[j] = random_real();
            }
            if (next_random() % 2) {
                fmi2SetContinuousStates(c, next_random() % 8 == 0 ? NULL : x, nx);
            } else {
                fmi2GetContinuousStates(c, x, nx);
                fmi2GetDerivatives(c, next_random() % 8 == 0 ? NULL : x, nx);
                fmi2GetNominalsOfContinuousStates(c, x, nx);
                fmi2GetEventIndicators(c, x, nx);
            }
            break;
        }
        case 28: {
            fmi2Real dv[4];
            fmi2GetDirectionalDerivative(c, vr, nvr, vr + 1, nvr > 0 ? nvr - 1 : 0, r,
                                         next_random() % 8 == 0 ? NULL : dv);
            break;
        }
        case 29: {
            fmi2Real dv[MODEL_N_STATES + 1], seed[MODEL_N_STATES + 1];
            for (j = 0; j < MODEL_N_STATES + 1; j++) {
                seed[j] = random_real();
            }
            fmi2GetDirectionalDerivative(c, fmu_derivative_vr, MODEL_N_STATES, fmu_state_vr,
                                         MODEL_N_STATES, seed, dv);
            break;
        }
        case 30:
            if (states[1 - which] != NULL) {
                fmi2SetFMUstate(c, states[1 - which]); /* the other interface's state */
            }
            break;
        default: {
            fmi2Status s;
            fmi2Real last;
            fmi2Boolean terminated;
            fmi2GetStatus(c, fmi2DoStepStatus, &s);
            fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &last);
            fmi2GetBooleanStatus(c, fmi2Terminated, &terminated);
            break;
        }
        }
    }
    fmi2FreeFMUstate(inst[0], &states[0]);
    fmi2FreeFMUstate(inst[1], &states[1]);
    fmi2FreeInstance(inst[0]);
    fmi2FreeInstance(inst[1]);
}

int main(int argc, char **argv)
{
    long count = argc > 1 ? atol(argv[1]) : 20000;
    if (argc > 2) {
        rng_state = (unsigned long long)atoll(argv[2]) * 2654435761ULL + 1ULL;
    }
    normal_run();
    normal_run_me();
    misuse();
    random_calls(count);
    expect(live_allocations == 0, "every allocation freed");
    if (failures == 0) {
        printf("ok: %ld random calls, %s\n", count, MODEL_IDENTIFIER_STRING);
    }
    return failures == 0 ? 0 : 1;
}
