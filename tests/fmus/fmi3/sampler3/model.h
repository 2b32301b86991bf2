/* Sampler3.fmu (an FMI 3.0 test FMU of the framework, tests/fmus/fmi3/): the model data. */
#ifndef MODEL_H
#define MODEL_H

#include "fmu_variables.h"

typedef struct {
    ModelVariables v;
    int out_due; /* an out_clock tick at the step's end, for z_c in event mode */
} ModelData;

#endif
