/* Lag.fmu (a test FMU, tests/fmus/): the model data the framework stores and restores. */
#ifndef MODEL_H
#define MODEL_H

#include "fmu_variables.h"

typedef struct {
    ModelVariables v;
} ModelData;

#endif
