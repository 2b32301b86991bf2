/*
 * The FMI 2.0 framework shared by every FMU of the project, for Co-Simulation and Model
 * Exchange from the one binary.
 *
 * The framework owns the fmi2 entry points, the table of allowed calls per state, instance
 * memory (through the importer's callbacks), logging, variable access by value reference,
 * and FMU-state get/set/serialise. A model provides `model.h` (its ModelData struct, which
 * starts with the generated ModelVariables) and the hooks declared at the end of this file.
 */
#ifndef FMU_FRAMEWORK_H
#define FMU_FRAMEWORK_H

#include <stddef.h>

#include "fmi2Functions.h"
#include "fmu_variables.h"
#include "model.h"

/* The states of the FMI 2.0 state machines (one bit each, for call masks): step complete
   and step failed are Co-Simulation's, event and continuous-time mode Model Exchange's. */
typedef enum {
    FMU_STATE_INSTANTIATED = 1 << 0,
    FMU_STATE_INITIALIZATION = 1 << 1,
    FMU_STATE_STEP_COMPLETE = 1 << 2,
    FMU_STATE_STEP_FAILED = 1 << 3,
    FMU_STATE_TERMINATED = 1 << 4,
    FMU_STATE_ERROR = 1 << 5,
    FMU_STATE_EVENT = 1 << 6,
    FMU_STATE_CONTINUOUS = 1 << 7
} FmuState;

/* Log categories; bit i is category i of the model description's <LogCategories>. */
enum {
    FMU_LOG_EVENTS = 1 << 0,
    FMU_LOG_WARNING = 1 << 1,
    FMU_LOG_DISCARD = 1 << 2,
    FMU_LOG_ERROR = 1 << 3,
    FMU_LOG_FATAL = 1 << 4,
    FMU_LOG_ALL_CATEGORIES = (1 << 5) - 1
};

#define FMU_NAME_LENGTH 128
#define FMU_MESSAGE_LENGTH 1024

/* Everything fmi2GetFMUstate saves: the state-machine position, time and model data. */
typedef struct {
    FmuState state;
    double time;
    double start_time;
    double stop_time;
    int stop_time_defined;
    double tolerance;
    int terminate_requested; /* the model ended the simulation (fmu_request_termination) */
    ModelData data;
} FmuSnapshot;

typedef struct FmuInstance {
    unsigned long magic;
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment environment;
    char name[FMU_NAME_LENGTH];
    int model_exchange; /* instantiated as fmi2ModelExchange (else fmi2CoSimulation) */
    int logging_on;
    unsigned log_categories;
    int dirty; /* values were set since calculated values were last updated */
    int states_changed; /* model_event_update changed continuous states (fmu_me.c) */
    FmuSnapshot s;
    ModelData backup; /* model data before the current step, restored when it fails */
    char message[FMU_MESSAGE_LENGTH];
    char escaped[2 * FMU_MESSAGE_LENGTH];
} FmuInstance;

/* ---- services for models ------------------------------------------------------------- */

/* Log a message. Errors, discards and fatal messages always reach the logger; warnings and
   events only when logging is on and their category is enabled. */
void fmu_log(FmuInstance *inst, fmi2Status status, unsigned category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The model ends the simulation at the current communication point: called from
   model_do_step, which then returns fmi2Discard; fmi2GetBooleanStatus(fmi2Terminated) is
   true from then on (until fmi2Reset, or fmi2SetFMUstate to a state from before). */
void fmu_request_termination(FmuInstance *inst);

/* Model Exchange: called from model_event_update when it changed the values of continuous
   states (fmi2NewDiscreteStates then reports valuesOfContinuousStatesChanged). */
void fmu_continuous_states_changed(FmuInstance *inst);

/* Communication points and sample instants are compared with this tolerance. */
double fmu_time_epsilon(double t);

/* ---- hooks every model implements -------------------------------------------------------- */

/* After the variables were set to their start values (instantiate, reset): set internals. */
void model_initialize_data(FmuInstance *inst, ModelData *d);

/* Checks that involve several variables; log and return fmi2Error when they fail. Called on
   fmi2ExitInitializationMode and after values are set in step mode. */
fmi2Status model_validate(FmuInstance *inst, const ModelData *d);

/* Compute calculated parameters and outputs from the current values. Called before values
   are read whenever values were set or time advanced (not before a step: a model whose step
   needs values derived from the inputs derives them in model_do_step). */
void model_calculate(FmuInstance *inst, ModelData *d);

/* fmi2ExitInitializationMode: the inputs and parameters are final for time t. */
fmi2Status model_exit_initialization(FmuInstance *inst, ModelData *d, double t);

/* Advance from t to t + h with the inputs held. On a status worse than fmi2Warning the
   framework restores the data from before the step. */
fmi2Status model_do_step(FmuInstance *inst, ModelData *d, double t, double h);

/* Model Exchange, fmi2NewDiscreteStates at time t (event mode, inputs final for t): update
   the discrete states and say when the next time event is (*next_defined = 0: none); a
   model that changes continuous states here calls fmu_continuous_states_changed.
   The continuous states are the model's variables listed in fmu_state_vr; the framework
   reads their derivatives from the variables in fmu_derivative_vr after model_calculate. */
fmi2Status model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time);

#if MODEL_NUMBER_OF_EVENT_INDICATORS > 0
/* the event indicators at the current values (after model_calculate) */
void model_event_indicators(FmuInstance *inst, const ModelData *d, double indicators[]);
#endif

#if MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE
/* fmi2GetDirectionalDerivative at the current values: dv_unknown[i] = sum_j
   d unknown[i] / d known[j] * dv_known[j]. The framework has checked that the unknowns are
   outputs or state derivatives and the knowns states or inputs. */
fmi2Status model_directional_derivative(FmuInstance *inst, ModelData *d,
                                        const fmi2ValueReference unknown[], size_t n_unknown,
                                        const fmi2ValueReference known[], size_t n_known,
                                        const double dv_known[], double dv_unknown[]);
#endif

#endif
