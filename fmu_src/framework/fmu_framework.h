/*
 * The FMI framework shared by every FMU of the project, for Co-Simulation and Model
 * Exchange from the one binary, as an FMI 2.0 or an FMI 3.0 FMU over one model API.
 *
 * MODEL_FMI_VERSION (2 or 3, from the generated fmu_variables.h) selects the layer: the
 * fmi2 entry points in fmu_*.c, or the fmi3 ones in fmi3_*.c (which the FMI 3.0 build adds;
 * the shared logic of fmu_*.c serves both). The framework owns the entry points, the table of allowed calls per state, instance
 * memory (through the importer's callbacks), logging, variable access by value reference,
 * and FMU-state get/set/serialise. A model provides `model.h` (its ModelData struct, which
 * starts with the generated ModelVariables) and the hooks declared at the end of this file.
 */
#ifndef FMU_FRAMEWORK_H
#define FMU_FRAMEWORK_H

#include <stddef.h>

#include "fmu_variables.h"
#if MODEL_FMI_VERSION == 3
/* fmi3FunctionTypes.h declares its preemption callbacks without a prototype, "()" */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wstrict-prototypes"
#endif
#include "fmi3Functions.h"
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif
#else
#include "fmi2Functions.h"
#endif
#include "model.h"

#ifndef MODEL_NUMBER_OF_EVENT_INDICATORS
#define MODEL_NUMBER_OF_EVENT_INDICATORS 0
#endif

/* FMI 3.0-only tables (the framework's FMI 3.0 test FMUs) switch on the FMI 3.0 types,
   arrays, structural parameters with configuration mode, clocks, early return at the model's
   own events and termination without a discard; the other FMUs compile without them. */
#ifndef MODEL_FMI3_EXTENDED
#define MODEL_FMI3_EXTENDED 0
#endif
#ifndef MODEL_HAS_MODEL_EXCHANGE
#define MODEL_HAS_MODEL_EXCHANGE 1
#endif

/* The states of the FMI state machines (one bit each, for call masks): step complete (FMI
   3.0: step mode) and step failed are Co-Simulation's, continuous-time mode Model
   Exchange's, event mode Model Exchange's and (FMI 3.0, eventModeUsed) Co-Simulation's. FMI
   3.0's configuration mode only with MODEL_FMI3_EXTENDED (structural parameters). */
typedef enum {
    FMU_STATE_INSTANTIATED = 1 << 0,
    FMU_STATE_INITIALIZATION = 1 << 1,
    FMU_STATE_STEP_COMPLETE = 1 << 2,
    FMU_STATE_STEP_FAILED = 1 << 3,
    FMU_STATE_TERMINATED = 1 << 4,
    FMU_STATE_ERROR = 1 << 5,
    FMU_STATE_EVENT = 1 << 6,
    FMU_STATE_CONTINUOUS = 1 << 7
#if MODEL_FMI3_EXTENDED
    ,
    FMU_STATE_CONFIGURATION = 1 << 8 /* FMI 3.0 configuration mode */
#endif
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
#if MODEL_FMI_VERSION == 3
    int next_event_defined; /* the time event fmi3UpdateDiscreteStates reported last */
    double next_event_time;
#endif
    ModelData data;
} FmuSnapshot;

typedef struct FmuInstance {
    unsigned long magic;
#if MODEL_FMI_VERSION == 3
    fmi3LogMessageCallback logger;
    void *(*allocate)(size_t, size_t); /* calloc and free: FMI 3.0 has no memory callbacks */
    void (*release)(void *);
    fmi3InstanceEnvironment environment;
#else
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment environment;
#endif
    char name[FMU_NAME_LENGTH];
    int model_exchange; /* instantiated as fmi2ModelExchange (else fmi2CoSimulation) */
#if MODEL_FMI_VERSION == 3
    int event_mode_used;      /* fmi3InstantiateCoSimulation's eventModeUsed */
    int early_return_allowed; /* ... and earlyReturnAllowed */
#endif
#if MODEL_FMI3_EXTENDED
    int step_event;         /* model_do_step ended the step at an event (fmu_step_event) */
    double step_event_time; /* ... at this time */
#endif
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
void fmu_log(FmuInstance *inst, FmuStatus status, unsigned category, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* The model ends the simulation at the current communication point: called from
   model_do_step, which then returns FMU_DISCARD; fmi2GetBooleanStatus(fmi2Terminated) (FMI
   3.0: fmi3DoStep's terminateSimulation) is true from then on (until a reset, or a set FMU
   state from before). */
void fmu_request_termination(FmuInstance *inst);

/* Model Exchange: called from model_event_update when it changed the values of continuous
   states (fmi2NewDiscreteStates then reports valuesOfContinuousStatesChanged). */
void fmu_continuous_states_changed(FmuInstance *inst);

/* Communication points and sample instants are compared with this tolerance. */
double fmu_time_epsilon(double t);

#if MODEL_FMI3_EXTENDED
/* Co-Simulation: was the instance made with eventModeUsed (and earlyReturnAllowed)? */
int fmu_event_mode_used(const FmuInstance *inst);
int fmu_early_return_allowed(const FmuInstance *inst);

/* Called from model_do_step(t, h), which advanced only to t_event (t < t_event <= t + h)
   and needs event mode there (a state event): fmi3DoStep returns with eventHandlingNeeded,
   earlyReturn when t_event < t + h, and lastSuccessfulTime = t_event. Only with
   fmu_early_return_allowed, or at the step's end with fmu_event_mode_used. */
void fmu_step_event(FmuInstance *inst, double t_event);
#endif

/* ---- hooks every model implements -------------------------------------------------------- */

/* After the variables were set to their start values (instantiate, reset): set internals. */
void model_initialize_data(FmuInstance *inst, ModelData *d);

/* Checks that involve several variables; log and return FMU_ERROR when they fail. Called on
   fmi2ExitInitializationMode and after values are set in step mode. */
FmuStatus model_validate(FmuInstance *inst, const ModelData *d);

/* Compute calculated parameters and outputs from the current values. Called before values
   are read whenever values were set or time advanced (not before a step: a model whose step
   needs values derived from the inputs derives them in model_do_step). */
void model_calculate(FmuInstance *inst, ModelData *d);

/* fmi2ExitInitializationMode: the inputs and parameters are final for time t. */
FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t);

/* Advance from t to t + h with the inputs held. On a status worse than FMU_WARNING the
   framework restores the data from before the step. */
FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h);

/* Event mode (Model Exchange: fmi2NewDiscreteStates, fmi3UpdateDiscreteStates; FMI 3.0
   Co-Simulation with eventModeUsed: fmi3UpdateDiscreteStates) at time t, inputs final for t:
   update the discrete states and say when the next time event is (*next_defined = 0: none);
   a model that changes continuous states here calls fmu_continuous_states_changed.
   The continuous states are the model's variables listed in fmu_state_vr; the framework
   reads their derivatives from the variables in fmu_derivative_vr after model_calculate.
   Model Exchange state events: the event indicators are the variables the table's
   [model_exchange] event_indicators names (fmu_event_indicator_vr, in order;
   MODEL_NUMBER_OF_EVENT_INDICATORS of them), which model_calculate computes;
   fmi2/fmi3GetEventIndicators read them after it. What happens at an event is applied here. */
FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time);

#if MODEL_PROVIDES_DIRECTIONAL_DERIVATIVE
/* fmi2GetDirectionalDerivative at the current values: dv_unknown[i] = sum_j
   d unknown[i] / d known[j] * dv_known[j]. The framework has checked that the unknowns are
   outputs or state derivatives and the knowns states or inputs. */
FmuStatus model_directional_derivative(FmuInstance *inst, ModelData *d,
                                        const FmuValueReference unknown[], size_t n_unknown,
                                        const FmuValueReference known[], size_t n_known,
                                        const double dv_known[], double dv_unknown[]);
#endif

#endif
