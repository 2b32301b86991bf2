/* Types shared by the framework and the generated variable table (fmu_variables.c). */
#ifndef FMU_TYPES_H
#define FMU_TYPES_H

#include <stddef.h>
#include <stdint.h>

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

/* FMU_REAL, FMU_INTEGER and FMU_BOOLEAN are the types of both FMI versions (FMI 3.0:
   Float64, Int32 and Enumeration, Boolean); the others are FMI 3.0's, for the FMI 3.0-only
   tables (MODEL_FMI3_EXTENDED). */
typedef enum {
    FMU_REAL,
    FMU_INTEGER,
    FMU_BOOLEAN,
    FMU_FLOAT32,
    FMU_INT8,
    FMU_UINT8,
    FMU_INT16,
    FMU_UINT16,
    FMU_UINT32,
    FMU_INT64,
    FMU_UINT64,
    FMU_STRING,
    FMU_BINARY,
    FMU_CLOCK
} FmuType;

/* The stored values of the FMI 3.0-only types: numbers as themselves, a String as text of
   at most FMU_STRING_CAPACITY - 1 bytes, a Binary as at most FMU_BINARY_CAPACITY bytes, a
   Clock as its activation state (an FmuBoolean). Fixed capacities keep the model data a
   plain struct, which FMU states copy and serialise as bytes. */
typedef float FmuFloat32;
typedef int8_t FmuInt8;
typedef uint8_t FmuUInt8;
typedef int16_t FmuInt16;
typedef uint16_t FmuUInt16;
typedef uint32_t FmuUInt32;
typedef int64_t FmuInt64;
typedef uint64_t FmuUInt64;
#define FMU_STRING_CAPACITY 256
#define FMU_BINARY_CAPACITY 256
typedef struct {
    char s[FMU_STRING_CAPACITY];
} FmuString;
typedef struct {
    size_t size;
    unsigned char data[FMU_BINARY_CAPACITY];
} FmuBinary;

typedef enum {
    FMU_PARAMETER,
    FMU_CALCULATED_PARAMETER,
    FMU_INPUT,
    FMU_OUTPUT,
    FMU_LOCAL,
    FMU_STRUCTURAL_PARAMETER /* FMI 3.0-only tables */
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

/* What the FMI 3.0-only tables add per variable (fmu_variable3_table, indexed by value
   reference like fmu_variable_table): the elements stored (1 for a scalar; an array, flat
   in row-major order, the product of its dimensions, a structural parameter's counted with
   its max), the product of its fixed dimensions, the value references of the structural
   parameters among its dimensions (0: none; the array has fixed_elements times their values
   elements), the clock of a clocked variable (0: none) and a periodic input Clock's
   interval. */
typedef struct {
    size_t capacity;
    size_t fixed_elements;
    FmuValueReference size_vr[2];
    FmuValueReference clock_vr;
    double interval;
} FmuVariable3;

#endif
