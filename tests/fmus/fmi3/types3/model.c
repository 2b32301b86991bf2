/* Types3.fmu (an FMI 3.0 test FMU of the framework, tests/fmus/fmi3/): every FMI 3.0 type.
 * Each <type>_out is <type>_in + 1 (the integers modulo their type's range), bool_out is
 * not bool_in, enum_out the item after enum_in (blue -> red); label_length is the length of
 * the String parameter label, blob_size and blob_sum the size and byte sum of the Binary
 * parameter blob; y_fixed = gain * u_fixed (3 elements) and y_n = gain * u_n (n elements, n
 * the structural parameter), y_n_sum the sum of y_n, and the n x 2 matrix mat (row-major)
 * mat[i][j] = gain * u_n[i] * (j + 1). */
#include <string.h>

#include "fmu_framework.h"

void model_initialize_data(FmuInstance *inst, ModelData *d)
{
    (void)inst;
    (void)d;
}

FmuStatus model_validate(FmuInstance *inst, const ModelData *d)
{
    (void)inst;
    (void)d;
    return FMU_OK;
}

void model_calculate(FmuInstance *inst, ModelData *d)
{
    ModelVariables *v = &d->v;
    size_t i;
    FmuUInt32 sum = 0;
    double total = 0.0;
    (void)inst;
    v->f32_out = v->f32_in + 1.0f;
    v->f64_out = v->f64_in + 1.0;
    v->i8_out = (FmuInt8)(FmuUInt8)((FmuUInt8)v->i8_in + 1u);
    v->u8_out = (FmuUInt8)(v->u8_in + 1u);
    v->i16_out = (FmuInt16)(FmuUInt16)((FmuUInt16)v->i16_in + 1u);
    v->u16_out = (FmuUInt16)(v->u16_in + 1u);
    v->i32_out = (FmuInteger)(FmuUInt32)((FmuUInt32)v->i32_in + 1u);
    v->u32_out = v->u32_in + 1u;
    v->i64_out = (FmuInt64)((FmuUInt64)v->i64_in + 1u);
    v->u64_out = v->u64_in + 1u;
    v->bool_out = v->bool_in ? FMU_FALSE : FMU_TRUE;
    v->enum_out = (v->enum_in + 1) % 3;
    v->label_length = (FmuUInt32)strlen(v->label.s);
    v->blob_size = (FmuUInt32)v->blob.size;
    for (i = 0; i < v->blob.size; i++) {
        sum += v->blob.data[i];
    }
    v->blob_sum = sum;
    for (i = 0; i < 3; i++) {
        v->y_fixed[i] = v->gain * v->u_fixed[i];
    }
    for (i = 0; i < (size_t)v->n; i++) { /* n lies in [1, 8], the arrays' capacity */
        v->y_n[i] = v->gain * v->u_n[i];
        total += v->y_n[i];
        v->mat[2 * i] = v->y_n[i];      /* row i of the n x 2 matrix, row-major */
        v->mat[2 * i + 1] = 2.0 * v->y_n[i];
    }
    v->y_n_sum = total;
}

FmuStatus model_exit_initialization(FmuInstance *inst, ModelData *d, double t)
{
    (void)inst;
    (void)d;
    (void)t;
    return FMU_OK;
}

FmuStatus model_do_step(FmuInstance *inst, ModelData *d, double t, double h)
{
    (void)inst;
    (void)d;
    (void)t;
    (void)h;
    return FMU_OK; /* no dynamics: the outputs follow the inputs (model_calculate) */
}

FmuStatus model_event_update(FmuInstance *inst, ModelData *d, double t, int *next_defined,
                              double *next_time)
{
    (void)inst;
    (void)d;
    (void)t;
    (void)next_time;
    *next_defined = 0;
    return FMU_OK;
}
