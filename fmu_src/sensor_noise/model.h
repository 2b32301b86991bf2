/* SensorNoise.fmu: the model data the framework stores, snapshots and restores. */
#ifndef MODEL_H
#define MODEL_H

#include <stdint.h>

#include "fmu_variables.h"

typedef struct {
    ModelVariables v;    /* the FMI variables (from modelDescription/SensorNoise.toml) */
    int64_t k;           /* index of the sample the outputs hold */
    double held_phi;     /* the inputs captured at that sample instant */
    double held_theta;
} ModelData;

#endif
