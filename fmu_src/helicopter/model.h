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
    int on_stop;      /* end stops: -1 resting on the lower stop, +1 on the upper, 0 free */
    long impacts;     /* impacts on the end stops since initialisation */
} ModelData;

#endif
