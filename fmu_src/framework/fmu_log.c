/* Logging through the importer's logger callback, honouring loggingOn and categories. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_internal.h"

static const char *const category_names[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal"};

static unsigned category_for(FmuStatus status, unsigned category)
{
    switch (status) {
    case FMU_WARNING:
        return FMU_LOG_WARNING;
    case FMU_DISCARD:
        return FMU_LOG_DISCARD;
    case FMU_ERROR:
        return FMU_LOG_ERROR;
    case FMU_FATAL:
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

#if MODEL_FMI_VERSION == 2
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
#endif

void fmu_vlog(FmuInstance *inst, FmuStatus status, unsigned category, const char *fmt,
              va_list args)
{
    unsigned cat = category_for(status, category);
    if (inst == NULL || inst->logger == NULL || (inst->log_categories & cat) == 0) {
        return;
    }
    vsnprintf(inst->message, sizeof(inst->message), fmt, args);
#if MODEL_FMI_VERSION == 3
    /* FMI 3.0's message is plain text (no format string, no escapes); fmi3 has no pending */
    inst->logger(inst->environment, status > FMU_FATAL ? fmi3Error : (fmi3Status)status,
                 category_name(cat), inst->message);
#else
    escape(inst->message, inst->escaped, sizeof(inst->escaped));
    inst->logger(inst->environment, inst->name, (fmi2Status)status, category_name(cat),
                 inst->escaped);
#endif
}

void fmu_log(FmuInstance *inst, FmuStatus status, unsigned category, const char *fmt, ...)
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

FmuStatus fmu_set_debug_logging(FmuInstance *inst, int logging_on, size_t n_categories,
                                const char *const categories[], const char *function)
{
    unsigned bits = 0;
    size_t i;
    if (n_categories > 0 && categories == NULL) {
        return fmu_error(inst, "%s: categories is NULL but nCategories = %lu", function,
                         (unsigned long)n_categories);
    }
    for (i = 0; i < n_categories; i++) {
        unsigned one = 0;
        if (categories[i] == NULL || !find_category(categories[i], &one)) {
            return fmu_error(inst, "%s: unknown log category \"%s\"; known: logEvents, "
                                   "logStatusWarning, logStatusDiscard, logStatusError, "
                                   "logStatusFatal, logAll",
                             function, categories[i] == NULL ? "(null)" : categories[i]);
        }
        bits |= one;
    }
    if (n_categories == 0) {
        bits = FMU_LOG_ALL_CATEGORIES;
    }
    inst->logging_on = logging_on ? 1 : 0;
    if (logging_on) {
        inst->log_categories |= bits;
    } else {
        inst->log_categories &= ~bits;
    }
    return FMU_OK;
}

#if MODEL_FMI_VERSION == 2
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    FmuInstance *inst = fmu_enter(c, MASK_SetDebugLogging, "fmi2SetDebugLogging");
    if (inst == NULL) {
        return fmi2Error;
    }
    return (fmi2Status)fmu_set_debug_logging(inst, loggingOn, nCategories, categories,
                                             "fmi2SetDebugLogging");
}
#endif
