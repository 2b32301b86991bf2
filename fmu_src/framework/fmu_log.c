/* Logging through the importer's logger callback, honouring loggingOn and categories. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_internal.h"

static const char *const category_names[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal"};

static unsigned category_for(fmi2Status status, unsigned category)
{
    switch (status) {
    case fmi2Warning:
        return FMU_LOG_WARNING;
    case fmi2Discard:
        return FMU_LOG_DISCARD;
    case fmi2Error:
        return FMU_LOG_ERROR;
    case fmi2Fatal:
        return FMU_LOG_FATAL;
    default:
        return category;
    }
}

static const char *category_name(unsigned category)
{
    size_t i;
    for (i = 0; i < sizeof(category_names) / sizeof(category_names[0]); i++) {
        if (category == (1u << i)) {
            return category_names[i];
        }
    }
    return "logEvents";
}

/* The logger interprets its message as a format string ('%') with FMI's '#' escapes. */
static void escape(const char *in, char *out, size_t out_len)
{
    size_t j = 0;
    for (; *in != '\0' && j + 2 < out_len; in++) {
        if (*in == '%' || *in == '#') {
            out[j++] = *in;
        }
        out[j++] = *in;
    }
    out[j] = '\0';
}

void fmu_vlog(FmuInstance *inst, fmi2Status status, unsigned category, const char *fmt,
              va_list args)
{
    unsigned cat = category_for(status, category);
    if (inst == NULL || inst->logger == NULL || (inst->log_categories & cat) == 0) {
        return;
    }
    vsnprintf(inst->message, sizeof(inst->message), fmt, args);
    escape(inst->message, inst->escaped, sizeof(inst->escaped));
    inst->logger(inst->environment, inst->name, status, category_name(cat), inst->escaped);
}

void fmu_log(FmuInstance *inst, fmi2Status status, unsigned category, const char *fmt, ...)
{
    va_list args;
    va_start(args, fmt);
    fmu_vlog(inst, status, category, fmt, args);
    va_end(args);
}

double fmu_time_epsilon(double t)
{
    return 1e-9 * (fabs(t) > 1.0 ? fabs(t) : 1.0);
}

static int find_category(const char *name, unsigned *bits)
{
    size_t i;
    if (strcmp(name, "logAll") == 0) {
        *bits = FMU_LOG_ALL_CATEGORIES;
        return 1;
    }
    for (i = 0; i < sizeof(category_names) / sizeof(category_names[0]); i++) {
        if (strcmp(name, category_names[i]) == 0) {
            *bits = 1u << i;
            return 1;
        }
    }
    return 0;
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    FmuInstance *inst = fmu_enter(c, MASK_SetDebugLogging, "fmi2SetDebugLogging");
    unsigned bits = 0;
    size_t i;
    if (inst == NULL) {
        return fmi2Error;
    }
    if (nCategories > 0 && categories == NULL) {
        return fmu_error(inst, "fmi2SetDebugLogging: categories is NULL but nCategories = %lu",
                         (unsigned long)nCategories);
    }
    for (i = 0; i < nCategories; i++) {
        unsigned one = 0;
        if (categories[i] == NULL || !find_category(categories[i], &one)) {
            return fmu_error(inst, "fmi2SetDebugLogging: unknown log category \"%s\"; known: "
                                   "logEvents, logStatusWarning, logStatusDiscard, "
                                   "logStatusError, logStatusFatal, logAll",
                             categories[i] == NULL ? "(null)" : categories[i]);
        }
        bits |= one;
    }
    if (nCategories == 0) {
        bits = FMU_LOG_ALL_CATEGORIES;
    }
    inst->logging_on = loggingOn ? 1 : 0;
    if (loggingOn) {
        inst->log_categories |= bits;
    } else {
        inst->log_categories &= ~bits;
    }
    return fmi2OK;
}
