/* Helicopter.fmu: the model data the framework stores, snapshots and restores. */
#ifndef MODEL_H
#define MODEL_H

#include "dynamics.h"
#include "fmu_variables.h"

typedef struct {
    ModelVariables v; /* the FMI variables (generated from modelDescription/Helicopter.toml) */
    HeliParams p;     /* parameters as the generated dynamics take them */
    HeliLumped q;     /* m, J_L, l_c */
    double h_next;    /* the integrator's step-size proposal, carried from step to step */
    long steps;
    long evaluations;
} ModelData;

#endif
