/* FMU states: get/set/free and (de)serialisation with a format/identity/size check (the
   shared logic, then the fmi2 entry points). */
#include <math.h>
#include <string.h>

#include "fmu_internal.h"

#define FMU_STATE_MAGIC 0x53544154UL /* "STAT" */
#define SERIAL_FORMAT_VERSION 1u

typedef struct {
    unsigned long magic;
    FmuSnapshot snapshot;
} FmuStateBlob;

/* Serialised layout: a header of four 32-bit words in the platform's byte order, then the
   snapshot's bytes. The state is portable between instances of the same build and platform. */
typedef struct {
    unsigned char tag[4]; /* 'F' 'M' 'U' 'S' */
    unsigned int format_version;
    unsigned int guid_hash;
    unsigned int payload_size;
} SerialHeader;

static unsigned int guid_hash(void)
{
    const char *p = MODEL_GUID;
    unsigned int h = 2166136261u; /* FNV-1a */
    for (; *p != '\0'; p++) {
        h = (h ^ (unsigned char)*p) * 16777619u;
    }
    return h;
}

static FmuStateBlob *blob_of(FmuInstance *inst, void *state, const char *function)
{
    FmuStateBlob *blob = (FmuStateBlob *)state;
    if (blob == NULL) {
        fmu_error(inst, "%s: FMUstate is NULL", function);
        return NULL;
    }
    if (blob->magic != FMU_STATE_MAGIC) {
        fmu_error(inst, "%s: FMUstate was not made by " FMU_PREFIX "GetFMUstate of %s",
                  function, MODEL_IDENTIFIER_STRING);
        return NULL;
    }
    return blob;
}

static FmuStateBlob *new_blob(FmuInstance *inst, const char *function)
{
    FmuStateBlob *blob = (FmuStateBlob *)inst->allocate(1, sizeof(FmuStateBlob));
    if (blob == NULL) {
        fmu_error(inst, "%s: out of memory", function);
        return NULL;
    }
    memset(blob, 0, sizeof(*blob));
    blob->magic = FMU_STATE_MAGIC;
    return blob;
}

FmuStatus fmu_get_state(FmuInstance *inst, void **state, const char *function)
{
    FmuStateBlob *blob;
    if (state == NULL) {
        return fmu_error(inst, "%s: FMUstate is NULL", function);
    }
    if (*state != NULL) {
        blob = blob_of(inst, *state, function);
    } else {
        blob = new_blob(inst, function);
    }
    if (blob == NULL) {
        return FMU_ERROR;
    }
    blob->snapshot = inst->s;
    *state = blob;
    return FMU_OK;
}

FmuStatus fmu_set_state(FmuInstance *inst, void *state, const char *function)
{
    FmuStateBlob *blob = blob_of(inst, state, function);
    if (blob == NULL) {
        return FMU_ERROR;
    }
    if (!fmu_state_fits_interface(inst, blob->snapshot.state)) {
        return fmu_error(inst, "%s: the state was taken in %s, a state of the other interface "
                               "(%s instance)", function, fmu_state_name(blob->snapshot.state),
                         inst->model_exchange ? "a model-exchange" : "a co-simulation");
    }
    inst->s = blob->snapshot;
    inst->dirty = 1;
    return FMU_OK;
}

FmuStatus fmu_free_state(FmuInstance *inst, void **state, const char *function)
{
    FmuStateBlob *blob;
    if (state == NULL || *state == NULL) {
        return FMU_OK;
    }
    blob = blob_of(inst, *state, function);
    if (blob == NULL) {
        return FMU_ERROR;
    }
    blob->magic = 0;
    inst->release(blob);
    *state = NULL;
    return FMU_OK;
}

FmuStatus fmu_serialized_state_size(FmuInstance *inst, void *state, size_t *size,
                                    const char *function)
{
    if (blob_of(inst, state, function) == NULL) {
        return FMU_ERROR;
    }
    if (size == NULL) {
        return fmu_error(inst, "%s: size is NULL", function);
    }
    *size = sizeof(SerialHeader) + sizeof(FmuSnapshot);
    return FMU_OK;
}

FmuStatus fmu_serialize_state(FmuInstance *inst, void *state, unsigned char serialized[],
                              size_t size, const char *function)
{
    SerialHeader header;
    const size_t needed = sizeof(SerialHeader) + sizeof(FmuSnapshot);
    FmuStateBlob *blob = blob_of(inst, state, function);
    if (blob == NULL) {
        return FMU_ERROR;
    }
    if (serialized == NULL || size < needed) {
        return fmu_error(inst, "%s: the buffer must hold %lu bytes, it has %lu", function,
                         (unsigned long)needed, serialized == NULL ? 0ul : (unsigned long)size);
    }
    memcpy(header.tag, "FMUS", 4);
    header.format_version = SERIAL_FORMAT_VERSION;
    header.guid_hash = guid_hash();
    header.payload_size = (unsigned int)sizeof(FmuSnapshot);
    memcpy(serialized, &header, sizeof(header));
    memcpy(serialized + sizeof(header), &blob->snapshot, sizeof(FmuSnapshot));
    return FMU_OK;
}

static int snapshot_plausible(const FmuSnapshot *s)
{
    switch (s->state) {
    case FMU_STATE_INSTANTIATED:
    case FMU_STATE_INITIALIZATION:
    case FMU_STATE_STEP_COMPLETE:
    case FMU_STATE_STEP_FAILED:
    case FMU_STATE_TERMINATED:
    case FMU_STATE_ERROR:
    case FMU_STATE_EVENT:
    case FMU_STATE_CONTINUOUS:
#if MODEL_FMI3_EXTENDED
    case FMU_STATE_CONFIGURATION:
#endif
        break;
    default:
        return 0;
    }
    return isfinite(s->time) && isfinite(s->start_time) && isfinite(s->stop_time) &&
           isfinite(s->tolerance) && s->tolerance > 0.0;
}

FmuStatus fmu_deserialize_state(FmuInstance *inst, const unsigned char serialized[],
                                size_t size, void **state, const char *function)
{
    SerialHeader header;
    FmuSnapshot snapshot;
    FmuStateBlob *blob;
    const size_t needed = sizeof(SerialHeader) + sizeof(FmuSnapshot);
    if (serialized == NULL || state == NULL) {
        return fmu_error(inst, "%s: serializedState or FMUstate is NULL", function);
    }
    if (size != needed) {
        return fmu_error(inst, "%s: %lu bytes given, a serialised state of this FMU has %lu",
                         function, (unsigned long)size, (unsigned long)needed);
    }
    memcpy(&header, serialized, sizeof(header));
    if (memcmp(header.tag, "FMUS", 4) != 0 || header.format_version != SERIAL_FORMAT_VERSION) {
        return fmu_error(inst, "%s: not a serialised state of format version %u", function,
                         SERIAL_FORMAT_VERSION);
    }
    if (header.guid_hash != guid_hash() || header.payload_size != sizeof(FmuSnapshot)) {
        return fmu_error(inst, "%s: the state was serialised by another FMU or build (GUID or "
                               "size differ from %s)", function, MODEL_GUID);
    }
    memcpy(&snapshot, serialized + sizeof(header), sizeof(snapshot));
    if (!snapshot_plausible(&snapshot)) {
        return fmu_error(inst, "%s: the serialised state is corrupt", function);
    }
    if (*state != NULL) {
        blob = blob_of(inst, *state, function);
    } else {
        blob = new_blob(inst, function);
    }
    if (blob == NULL) {
        return FMU_ERROR;
    }
    blob->snapshot = snapshot;
    *state = blob;
    return FMU_OK;
}

#if MODEL_FMI_VERSION == 2
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    FmuInstance *inst = fmu_enter(c, MASK_FMUstate, "fmi2GetFMUstate");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_get_state(inst, FMUstate, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    FmuInstance *inst = fmu_enter(c, MASK_FMUstate, "fmi2SetFMUstate");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_set_state(inst, FMUstate, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    FmuInstance *inst = fmu_enter(c, MASK_FMUstate, "fmi2FreeFMUstate");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_free_state(inst, FMUstate, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    FmuInstance *inst = fmu_enter(c, MASK_FMUstate, "fmi2SerializedFMUstateSize");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_serialized_state_size(inst, FMUstate, size,
                                                                "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                 fmi2Byte serializedState[], size_t size)
{
    FmuInstance *inst = fmu_enter(c, MASK_FMUstate, "fmi2SerializeFMUstate");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_serialize_state(inst, FMUstate,
                                                          (unsigned char *)serializedState, size,
                                                          "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                   size_t size, fmi2FMUstate *FMUstate)
{
    FmuInstance *inst = fmu_enter(c, MASK_FMUstate, "fmi2DeSerializeFMUstate");
    return inst == NULL ? fmi2Error
                        : (fmi2Status)fmu_deserialize_state(
                              inst, (const unsigned char *)serializedState, size, FMUstate,
                              "fmi2DeSerializeFMUstate");
}
#endif
