/* Types3.fmu (an FMI 3.0 test FMU of the framework, tests/fmus/fmi3/): the model data. */
#ifndef MODEL_H
#define MODEL_H

#include "fmu_variables.h"

typedef struct {
    ModelVariables v;
} ModelData;

#endif
