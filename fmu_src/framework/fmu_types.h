/* Types shared by the framework and the generated variable table (fmu_variables.c). */
#ifndef FMU_TYPES_H
#define FMU_TYPES_H

#include <stddef.h>

/* The model API's own names for statuses and value types, free of an FMI version: each FMI
   layer (fmi2 in fmu_*.c, fmi3 in fmi3_*.c) maps them to its version's. The statuses have
   the numbers of fmi2Status and fmi3Status (fmi3 has no pending). The stored Integer and
   Boolean values are C ints in both versions (fmi2Integer, fmi3Int32; fmi2Boolean; the fmi3
   layer converts fmi3Boolean, a bool). */
typedef enum {
    FMU_OK = 0,
    FMU_WARNING = 1,
    FMU_DISCARD = 2,
    FMU_ERROR = 3,
    FMU_FATAL = 4,
    FMU_PENDING = 5
} FmuStatus;

typedef unsigned int FmuValueReference;
typedef double FmuReal;
typedef int FmuInteger;
typedef int FmuBoolean;
#define FMU_TRUE 1
#define FMU_FALSE 0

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
