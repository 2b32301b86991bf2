/* Types shared by the framework and the generated variable table (fmu_variables.c). */
#ifndef FMU_TYPES_H
#define FMU_TYPES_H

#include <stddef.h>

#include "fmi2Functions.h"

/* The model API's own names for statuses and value types, free of an FMI version (the
   framework maps them to each version's); for now aliases of the FMI 2.0 ones. */
typedef fmi2Status FmuStatus;
#define FMU_OK fmi2OK
#define FMU_WARNING fmi2Warning
#define FMU_DISCARD fmi2Discard
#define FMU_ERROR fmi2Error
#define FMU_FATAL fmi2Fatal
#define FMU_PENDING fmi2Pending
typedef fmi2ValueReference FmuValueReference;
typedef fmi2Real FmuReal;
typedef fmi2Integer FmuInteger;
typedef fmi2Boolean FmuBoolean;
#define FMU_TRUE fmi2True
#define FMU_FALSE fmi2False

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN } FmuType;

typedef enum {
    FMU_PARAMETER,
    FMU_CALCULATED_PARAMETER,
    FMU_INPUT,
    FMU_OUTPUT,
    FMU_LOCAL
} FmuCausality;

typedef enum { FMU_CONSTANT, FMU_FIXED, FMU_TUNABLE, FMU_DISCRETE, FMU_CONTINUOUS } FmuVariability;

typedef enum { FMU_INITIAL_NONE, FMU_INITIAL_EXACT, FMU_INITIAL_CALCULATED } FmuInitial;

/* What fmi2SetReal accepts besides a finite value. */
typedef enum { FMU_CHECK_FINITE, FMU_CHECK_POSITIVE, FMU_CHECK_NONNEGATIVE } FmuCheck;

typedef struct {
    const char *name;
    FmuType type;
    FmuCausality causality;
    FmuVariability variability;
    FmuInitial initial;
    FmuCheck check;
    int has_min;
    double min;
    int has_max;
    double max;
    size_t offset; /* of the value in ModelVariables */
} FmuVariable;

#endif
