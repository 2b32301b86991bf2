/* Helpers shared by the framework's own source files; models do not include this. */
#ifndef FMU_INTERNAL_H
#define FMU_INTERNAL_H

#include <stdarg.h>

#include "fmu_framework.h"

#define FMU_INSTANCE_MAGIC 0x48454c49UL /* "HELI" */

/* The prefix of the entry points' names, for messages that name another entry point. */
#if MODEL_FMI_VERSION == 3
#define FMU_PREFIX "fmi3"
#else
#define FMU_PREFIX "fmi2"
#endif

#if MODEL_FMI3_EXTENDED
#define FMU_ANY_STATE                                                                        \
    (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE |          \
     FMU_STATE_STEP_FAILED | FMU_STATE_TERMINATED | FMU_STATE_ERROR | FMU_STATE_EVENT |     \
     FMU_STATE_CONTINUOUS | FMU_STATE_CONFIGURATION)
#else
#define FMU_ANY_STATE                                                                        \
    (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE |          \
     FMU_STATE_STEP_FAILED | FMU_STATE_TERMINATED | FMU_STATE_ERROR | FMU_STATE_EVENT |     \
     FMU_STATE_CONTINUOUS)
#endif

/* The table of allowed calls: which states each fmi2 function may be called in (FMI 2.0,
   sections 3.2.3 and 4.2.4); fmi3_internal.h adds FMI 3.0's in the same scheme. Co-Simulation instances never enter event or continuous-time
   mode, Model Exchange instances never step complete or step failed, so the masks of
   fmi2DoStep and of the Model Exchange functions also keep each interface to its own. */
#define MASK_SetDebugLogging FMU_ANY_STATE
#define MASK_SetupExperiment FMU_STATE_INSTANTIATED
#define MASK_EnterInitializationMode FMU_STATE_INSTANTIATED
#define MASK_ExitInitializationMode FMU_STATE_INITIALIZATION
#define MASK_Terminate                                                                       \
    (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK_Reset FMU_ANY_STATE
#define MASK_Get                                                                             \
    (FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED |           \
     FMU_STATE_TERMINATED | FMU_STATE_ERROR | FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK_Set                                                                             \
    (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE |          \
     FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK_FMUstate FMU_ANY_STATE
#define MASK_DirectionalDerivative MASK_Get
/* Model Exchange */
#define MASK_EnterEventMode (FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK_NewDiscreteStates FMU_STATE_EVENT
#define MASK_EnterContinuousTimeMode FMU_STATE_EVENT
#define MASK_CompletedIntegratorStep FMU_STATE_CONTINUOUS
#define MASK_SetTime (FMU_STATE_EVENT | FMU_STATE_CONTINUOUS)
#define MASK_SetContinuousStates FMU_STATE_CONTINUOUS
#define MASK_GetDerivatives                                                                  \
    (FMU_STATE_EVENT | FMU_STATE_CONTINUOUS | FMU_STATE_TERMINATED | FMU_STATE_ERROR)
#define MASK_GetEventIndicators (FMU_STATE_INITIALIZATION | MASK_GetDerivatives)
#define MASK_GetContinuousStates MASK_GetEventIndicators
#define MASK_GetNominalsOfContinuousStates (FMU_STATE_INSTANTIATED | MASK_GetDerivatives)
#define MASK_SetRealInputDerivatives                                                         \
    (FMU_STATE_INSTANTIATED | FMU_STATE_INITIALIZATION | FMU_STATE_STEP_COMPLETE)
#define MASK_GetRealOutputDerivatives                                                        \
    (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_TERMINATED | FMU_STATE_ERROR)
#define MASK_DoStep FMU_STATE_STEP_COMPLETE
#define MASK_CancelStep 0
#define MASK_GetStatus (FMU_STATE_STEP_COMPLETE | FMU_STATE_STEP_FAILED | FMU_STATE_TERMINATED)

/* The instance behind c when c is one and the call is allowed in its state; otherwise NULL
   (with a log line and the instance moved to the error state when c is an instance). */
FmuInstance *fmu_enter(void *c, unsigned allowed_states, const char *function);

/* Return status, moving the instance to the error state when status is FMU_ERROR or worse. */
FmuStatus fmu_leave(FmuInstance *inst, FmuStatus status);

/* Log an FMU_ERROR and move the instance to the error state. */
FmuStatus fmu_error(FmuInstance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

void fmu_vlog(FmuInstance *inst, FmuStatus status, unsigned category, const char *fmt,
              va_list args);

const char *fmu_state_name(FmuState state);

/* Bring calculated values up to date before they are read. */
void fmu_update_calculated(FmuInstance *inst);

/* Is the state one of the instance's interface (Co-Simulation or Model Exchange)? */
int fmu_state_fits_interface(const FmuInstance *inst, FmuState state);

/* The address of a variable's value in the instance's ModelVariables. */
void *fmu_value_address(FmuInstance *inst, const FmuVariable *var);

/* Check one value for a Real variable (finite, sign and range rules); log and return 0 when
   it is not allowed. `function` names the caller in the message. */
int fmu_real_allowed(FmuInstance *inst, const FmuVariable *var, double value,
                     const char *function);

#if MODEL_FMI3_EXTENDED
/* The FMI 3.0 get and set of an FMI 3.0-only table, every type and arrays: values[] holds
   the API's elements (fmi3Float64, ..., fmi3Boolean, fmi3String, fmi3Binary, fmi3Clock),
   n_values of them in all; `enumerations` selects the Enumerations (Int64) or the Int32
   variables among the FMU_INTEGER ones; sizes[] are a Binary's. Getting an output Clock
   reports its tick once. */
FmuStatus fmu_get_values3(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                          void *values, size_t n_values, size_t sizes[], FmuType type,
                          int enumerations, const char *function);
FmuStatus fmu_set_values3(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                          const void *values, size_t n_values, const size_t sizes[],
                          FmuType type, int enumerations, const char *function);
#endif

/* ---- the bodies of the entry points, shared by the fmi2 and fmi3 layers -------------------
   Each is called after fmu_enter admitted the call; `function` names the entry point in
   messages. */

/* A new instance's fields after its callbacks are set: name, logging, start values. */
void fmu_init_instance(FmuInstance *inst, const char *name, int model_exchange,
                       int logging_on);

/* Start values, instantiated state (instantiate and reset). */
void fmu_set_start_values(FmuInstance *inst);

FmuStatus fmu_setup_experiment(FmuInstance *inst, int tolerance_defined, double tolerance,
                               double start_time, int stop_time_defined, double stop_time,
                               const char *function);

/* Leave initialisation mode for `next` (event or step mode). */
FmuStatus fmu_exit_initialization(FmuInstance *inst, FmuState next, const char *function);

FmuStatus fmu_set_debug_logging(FmuInstance *inst, int logging_on, size_t n_categories,
                                const char *const categories[], const char *function);

/* Get or set nvr values of one type (element size `size`, the stored form). */
FmuStatus fmu_get_values(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                         void *value, FmuType type, size_t size, const char *function);
FmuStatus fmu_set_values(FmuInstance *inst, const FmuValueReference vr[], size_t nvr,
                         const void *value, FmuType type, size_t size, const char *function);

/* The arrays of a get or set call: NULL with nvr > 0, implausible sizes. */
int fmu_arrays_ok(FmuInstance *inst, const char *function, size_t nvr, const void *vr,
                  const void *value);

/* One communication step from t to t + h (model_do_step; data restored when it fails). */
FmuStatus fmu_do_step(FmuInstance *inst, double t, double h, const char *function);

/* Event mode: model_event_update at the current time. */
FmuStatus fmu_event_update(FmuInstance *inst, int *next_defined, double *next_time,
                           const char *function);

/* Model Exchange */
FmuStatus fmu_set_time(FmuInstance *inst, double time, const char *function);
FmuStatus fmu_set_continuous_states(FmuInstance *inst, const double x[], size_t nx,
                                    const char *function);
FmuStatus fmu_get_derivatives(FmuInstance *inst, double dx[], size_t nx, const char *function);
FmuStatus fmu_get_event_indicators(FmuInstance *inst, double indicators[], size_t ni,
                                   const char *function);
FmuStatus fmu_get_continuous_states(FmuInstance *inst, double x[], size_t nx,
                                    const char *function);
FmuStatus fmu_get_nominals(FmuInstance *inst, double nominals[], size_t nx,
                           const char *function);

/* dv_unknown = J dv_known after checking the references (outputs and state derivatives;
   states and inputs) and the seed. */
FmuStatus fmu_directional_derivative(FmuInstance *inst, const FmuValueReference unknown[],
                                     size_t n_unknown, const FmuValueReference known[],
                                     size_t n_known, const double dv_known[],
                                     double dv_unknown[], const char *function);

/* FMU states */
FmuStatus fmu_get_state(FmuInstance *inst, void **state, const char *function);
FmuStatus fmu_set_state(FmuInstance *inst, void *state, const char *function);
FmuStatus fmu_free_state(FmuInstance *inst, void **state, const char *function);
FmuStatus fmu_serialized_state_size(FmuInstance *inst, void *state, size_t *size,
                                    const char *function);
FmuStatus fmu_serialize_state(FmuInstance *inst, void *state, unsigned char serialized[],
                              size_t size, const char *function);
FmuStatus fmu_deserialize_state(FmuInstance *inst, const unsigned char serialized[],
                                size_t size, void **state, const char *function);

#endif
