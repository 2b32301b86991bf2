/* Types shared by the framework and the generated variable table (fmu_variables.c). */
#ifndef FMU_TYPES_H
#define FMU_TYPES_H

#include <stddef.h>

#include "fmi2Functions.h"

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
