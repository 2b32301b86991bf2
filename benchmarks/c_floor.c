/* The compiled floor of the closed-loop benchmark: scenarios/closed_loop.yaml (heli ->
 * sensor -> ctrl -> heli, Gauss-Seidel) as a hand-written C master. It loads the three FMU
 * binaries with dlopen and makes exactly the FMI calls orchestrate makes on that scenario,
 * in the same order (docs/scenario.md, "Initialisation" and the step loop of
 * orchestrate/run/algorithms.py):
 *
 *   per instance in listing order: fmi2Instantiate (visible false, logging on),
 *     fmi2SetupExperiment, fmi2SetReal/fmi2SetInteger of its parameters and start values;
 *   fmi2EnterInitializationMode of every instance;
 *   in Gauss-Seidel order: fmi2SetReal of the inputs (references at the start time),
 *     fmi2GetReal of the outputs;
 *   fmi2ExitInitializationMode of every instance; fmi2GetReal of every instance again;
 *   per macro step k, per instance in Gauss-Seidel order: copy its inputs from the outputs
 *     (or from the pre-sampled references), fmi2SetReal, fmi2DoStep(t_k, h), fmi2GetReal.
 *
 * What it needs to know about the FMUs (library, GUID, value references, parameter values,
 * the references' shape) comes from a config file that benchmarks/c_floor.py writes; the
 * structure of the loop is written out here. It records nothing:
 *
 *   c_floor CONFIG time          the step loop once; prints its seconds and the last outputs
 *   c_floor CONFIG trace FILE    the same, writing the bus (18 outputs, 8 inputs) after the
 *                                initialisation and after every step to FILE (float64 rows)
 *   c_floor CONFIG alone FILE R  each FMU alone, R times, fed with the inputs of a trace: its
 *                                set/step/get per step, timed; checks its outputs against it
 *
 * Output lines are "key value..." with doubles as C99 hex floats (%a: exact).
 */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <math.h>

#include "fmi2FunctionTypes.h"

enum { HELI, SENSOR, CTRL, N_FMUS };
enum { MAX_VALUES = 16, MAX_TEXT = 4096 };

/* the bus: outputs then inputs, the layout of benchmarks/floor.py */
enum {
    HO = 0, N_HO = 14, SO = HO + N_HO, N_SO = 2, CO = SO + N_SO, N_CO = 2,
    HI = CO + N_CO, N_HI = 2, SI = HI + N_HI, N_SI = 2, CI = SI + N_SI, N_CI = 4,
    N_BUS = CI + N_CI
};
/* output slots the loop reads (positions in each FMU's get, model order) */
enum { H_PHI = HO + 0, H_THETA = HO + 2, S_PHI_MEAS = SO + 0, S_THETA_MEAS = SO + 1,
       C_U1 = CO + 0, C_U2 = CO + 1 };

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization_mode;
    fmi2ExitInitializationModeTYPE *exit_initialization_mode;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} Api;

typedef struct {
    char name[64];
    char library[MAX_TEXT];
    char guid[256];
    char resources[MAX_TEXT];
    void *handle;
    Api api;
    fmi2ValueReference in_vr[MAX_VALUES];
    fmi2ValueReference out_vr[MAX_VALUES];
    size_t n_in, n_out;
    /* parameters and start values, one fmi2Set<Type> call per type */
    fmi2ValueReference real_vr[MAX_VALUES], int_vr[MAX_VALUES], bool_vr[MAX_VALUES];
    fmi2Real real_value[MAX_VALUES];
    fmi2Integer int_value[MAX_VALUES];
    fmi2Boolean bool_value[MAX_VALUES];
    size_t n_real, n_int, n_bool;
    fmi2Component c;
} Fmu;

typedef struct {
    double start, stop, step, tolerance;
    int tolerance_defined;
    long steps;
    /* ctrl.theta_ref: square; ctrl.phi_ref: step (orchestrate/scenario/stimuli.py's formulas) */
    double sq_period, sq_first, sq_second, sq_time, sq_duty;
    double st_time, st_before, st_after;
    Fmu fmu[N_FMUS];
} Config;

static void die(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    fputs("c_floor: ", stderr);
    vfprintf(stderr, format, args);
    fputc('\n', stderr);
    va_end(args);
    exit(1);
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    if (status == fmi2OK) {
        return;
    }
    va_start(args, message);
    fprintf(stderr, "[%s] %s: ", instance ? instance : "?", category ? category : "");
    vfprintf(stderr, message ? message : "", args);
    fputc('\n', stderr);
    va_end(args);
}

static void *allocate(size_t n, size_t size) { return calloc(n, size); }

static const fmi2CallbackFunctions CALLBACKS = {logger, allocate, free, NULL, NULL};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---- the config ------------------------------------------------------------------------ */

static void word(FILE *f, char *out, size_t size, const char *what)
{
    char format[32];
    snprintf(format, sizeof format, "%%%zus", size - 1);
    if (fscanf(f, format, out) != 1) {
        die("config: expected %s", what);
    }
}

static double real(FILE *f, const char *what)
{
    char text[64];
    char *end;
    double x;
    word(f, text, sizeof text, what);
    x = strtod(text, &end);
    if (*end != '\0') {
        die("config: %s is not a number: %s", what, text);
    }
    return x;
}

static long integer(FILE *f, const char *what)
{
    char text[64];
    char *end;
    long x;
    word(f, text, sizeof text, what);
    x = strtol(text, &end, 10);
    if (*end != '\0') {
        die("config: %s is not an integer: %s", what, text);
    }
    return x;
}

static size_t vrs(FILE *f, fmi2ValueReference *out, size_t expected, const char *what)
{
    long n = integer(f, what);
    long i;
    if (n < 0 || n > MAX_VALUES || (expected && (size_t)n != expected)) {
        die("config: %s: %ld value references", what, n);
    }
    for (i = 0; i < n; i++) {
        out[i] = (fmi2ValueReference)integer(f, what);
    }
    return (size_t)n;
}

static void read_config(const char *path, Config *cfg)
{
    static const size_t n_in[N_FMUS] = {N_HI, N_SI, N_CI};
    static const size_t n_out[N_FMUS] = {N_HO, N_SO, N_CO};
    char key[64];
    int i;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        die("cannot open %s", path);
    }
    memset(cfg, 0, sizeof *cfg);
    word(f, key, sizeof key, "experiment");
    cfg->start = real(f, "start");
    cfg->stop = real(f, "stop");
    cfg->step = real(f, "step");
    cfg->steps = integer(f, "steps");
    cfg->tolerance_defined = (int)integer(f, "tolerance defined");
    cfg->tolerance = real(f, "tolerance");
    word(f, key, sizeof key, "square");
    cfg->sq_period = real(f, "period");
    cfg->sq_first = real(f, "first");
    cfg->sq_second = real(f, "second");
    cfg->sq_time = real(f, "time");
    cfg->sq_duty = real(f, "duty");
    word(f, key, sizeof key, "step");
    cfg->st_time = real(f, "time");
    cfg->st_before = real(f, "before");
    cfg->st_after = real(f, "after");
    for (i = 0; i < N_FMUS; i++) {
        Fmu *u = &cfg->fmu[i];
        word(f, key, sizeof key, "fmu");
        word(f, u->name, sizeof u->name, "instance name");
        word(f, u->library, sizeof u->library, "library");
        word(f, u->guid, sizeof u->guid, "guid");
        word(f, u->resources, sizeof u->resources, "resource location");
        word(f, key, sizeof key, "inputs");
        u->n_in = vrs(f, u->in_vr, n_in[i], "inputs");
        word(f, key, sizeof key, "outputs");
        u->n_out = vrs(f, u->out_vr, n_out[i], "outputs");
        for (;;) {
            word(f, key, sizeof key, "values or end");
            if (strcmp(key, "end") == 0) {
                break;
            }
            if (u->n_real == MAX_VALUES || u->n_int == MAX_VALUES || u->n_bool == MAX_VALUES) {
                die("config: too many values for %s", u->name);
            }
            if (strcmp(key, "real") == 0) {
                u->real_vr[u->n_real] = (fmi2ValueReference)integer(f, "vr");
                u->real_value[u->n_real++] = real(f, "value");
            } else if (strcmp(key, "integer") == 0) {
                u->int_vr[u->n_int] = (fmi2ValueReference)integer(f, "vr");
                u->int_value[u->n_int++] = (fmi2Integer)integer(f, "value");
            } else if (strcmp(key, "boolean") == 0) {
                u->bool_vr[u->n_bool] = (fmi2ValueReference)integer(f, "vr");
                u->bool_value[u->n_bool++] = (fmi2Boolean)integer(f, "value");
            } else {
                die("config: unknown key %s", key);
            }
        }
    }
    fclose(f);
}

/* ---- loading and the life cycle -------------------------------------------------------- */

static void symbol(Fmu *u, const char *name, void *out, size_t size)
{
    void *p = dlsym(u->handle, name);
    if (p == NULL) {
        die("%s: no %s in %s", u->name, name, u->library);
    }
    memcpy(out, &p, size);   /* object pointer -> function pointer, as POSIX allows */
}

#define SYMBOL(u, field, name) symbol((u), (name), &(u)->api.field, sizeof (u)->api.field)

static void load(Fmu *u)
{
    u->handle = dlopen(u->library, RTLD_NOW | RTLD_LOCAL);
    if (u->handle == NULL) {
        die("%s: %s", u->name, dlerror());
    }
    SYMBOL(u, instantiate, "fmi2Instantiate");
    SYMBOL(u, free_instance, "fmi2FreeInstance");
    SYMBOL(u, setup_experiment, "fmi2SetupExperiment");
    SYMBOL(u, enter_initialization_mode, "fmi2EnterInitializationMode");
    SYMBOL(u, exit_initialization_mode, "fmi2ExitInitializationMode");
    SYMBOL(u, terminate, "fmi2Terminate");
    SYMBOL(u, set_real, "fmi2SetReal");
    SYMBOL(u, set_integer, "fmi2SetInteger");
    SYMBOL(u, set_boolean, "fmi2SetBoolean");
    SYMBOL(u, get_real, "fmi2GetReal");
    SYMBOL(u, do_step, "fmi2DoStep");
}

static void check(const Fmu *u, const char *function, fmi2Status status, double t)
{
    if (status > fmi2Warning) {
        die("%s: %s returned %d at t = %.17g", u->name, function, (int)status, t);
    }
}

/* fmi2Instantiate, fmi2SetupExperiment, parameters and start values (one instance) */
static void instantiate(const Config *cfg, Fmu *u)
{
    u->c = u->api.instantiate(u->name, fmi2CoSimulation, u->guid, u->resources, &CALLBACKS,
                              fmi2False, fmi2True);
    if (u->c == NULL) {
        die("%s: fmi2Instantiate returned NULL", u->name);
    }
    check(u, "fmi2SetupExperiment",
          u->api.setup_experiment(u->c, cfg->tolerance_defined ? fmi2True : fmi2False,
                                  cfg->tolerance, cfg->start, fmi2True, cfg->stop),
          cfg->start);
    if (u->n_real) {
        check(u, "fmi2SetReal", u->api.set_real(u->c, u->real_vr, u->n_real, u->real_value),
              cfg->start);
    }
    if (u->n_int) {
        check(u, "fmi2SetInteger",
              u->api.set_integer(u->c, u->int_vr, u->n_int, u->int_value), cfg->start);
    }
    if (u->n_bool) {
        check(u, "fmi2SetBoolean",
              u->api.set_boolean(u->c, u->bool_vr, u->n_bool, u->bool_value), cfg->start);
    }
}

static void release(Fmu *u, double t)
{
    check(u, "fmi2Terminate", u->api.terminate(u->c), t);
    u->api.free_instance(u->c);
    u->c = NULL;
}

static void set(const Fmu *u, const double *in, double t)
{
    check(u, "fmi2SetReal", u->api.set_real(u->c, u->in_vr, u->n_in, in), t);
}

static void get(const Fmu *u, double *out, double t)
{
    check(u, "fmi2GetReal", u->api.get_real(u->c, u->out_vr, u->n_out, out), t);
}

/* ---- the references, sampled before the loop ------------------------------------------- */

static double square(const Config *cfg, double t)
{
    double x = (t - cfg->sq_time) / cfg->sq_period;
    double frac = x - floor(x + 1e-9);
    double value = frac < cfg->sq_duty - 1e-9 ? cfg->sq_first : cfg->sq_second;
    double tol = 1e-9 * fmax(1.0, fabs(cfg->sq_time));
    return t < cfg->sq_time - tol ? cfg->sq_first : value;
}

static double step_signal(const Config *cfg, double t)
{
    double tol = 1e-9 * fmax(1.0, fabs(cfg->st_time));
    return t >= cfg->st_time - tol ? cfg->st_after : cfg->st_before;
}

/* ---- the closed loop ------------------------------------------------------------------- */

/* Initialise the three instances; run every macro step. trace: NULL, or (steps + 1) rows of
 * N_BUS doubles. Returns the seconds of the step loop; the bus holds the last state. */
static double closed_loop(const Config *cfg, double *bus, double *trace)
{
    const Fmu *heli = &cfg->fmu[HELI], *sensor = &cfg->fmu[SENSOR], *ctrl = &cfg->fmu[CTRL];
    const fmi2Component hc = heli->c, sc = sensor->c, cc = ctrl->c;
    fmi2SetRealTYPE *const hset = heli->api.set_real, *const sset = sensor->api.set_real,
                    *const cset = ctrl->api.set_real;
    fmi2GetRealTYPE *const hget = heli->api.get_real, *const sget = sensor->api.get_real,
                    *const cget = ctrl->api.get_real;
    fmi2DoStepTYPE *const hstep = heli->api.do_step, *const sstep = sensor->api.do_step,
                   *const cstep = ctrl->api.do_step;
    const fmi2ValueReference *const hin = heli->in_vr, *const hout = heli->out_vr,
                             *const sin_ = sensor->in_vr, *const sout = sensor->out_vr,
                             *const cin = ctrl->in_vr, *const cout = ctrl->out_vr;
    const long n = cfg->steps;
    const double start = cfg->start, h = cfg->step;
    double *theta_ref = malloc((size_t)(n + 1) * sizeof *theta_ref);
    double *phi_ref = malloc((size_t)(n + 1) * sizeof *phi_ref);
    double t0, wall;
    long k;
    int i;
    if (theta_ref == NULL || phi_ref == NULL) {
        die("out of memory");
    }
    for (k = 0; k <= n; k++) {
        double t = start + (double)k * h;
        theta_ref[k] = square(cfg, t);
        phi_ref[k] = step_signal(cfg, t);
    }
    for (i = 0; i < N_BUS; i++) {
        bus[i] = 0.0;
    }
    /* the start values of the inputs the master sets (heli.u1, heli.u2 start at 0) */
    for (i = 0; i < N_FMUS; i++) {
        check(&cfg->fmu[i], "fmi2EnterInitializationMode",
              cfg->fmu[i].api.enter_initialization_mode(cfg->fmu[i].c), start);
    }
    set(heli, bus + HI, start);
    get(heli, bus + HO, start);
    bus[SI + 0] = bus[H_PHI];
    bus[SI + 1] = bus[H_THETA];
    set(sensor, bus + SI, start);
    get(sensor, bus + SO, start);
    bus[CI + 0] = theta_ref[0];
    bus[CI + 1] = phi_ref[0];
    bus[CI + 2] = bus[S_THETA_MEAS];
    bus[CI + 3] = bus[S_PHI_MEAS];
    set(ctrl, bus + CI, start);
    get(ctrl, bus + CO, start);
    for (i = 0; i < N_FMUS; i++) {
        check(&cfg->fmu[i], "fmi2ExitInitializationMode",
              cfg->fmu[i].api.exit_initialization_mode(cfg->fmu[i].c), start);
    }
    get(heli, bus + HO, start);
    get(sensor, bus + SO, start);
    get(ctrl, bus + CO, start);
    if (trace != NULL) {
        memcpy(trace, bus, N_BUS * sizeof *bus);
    }

    t0 = now();
    for (k = 0; k < n; k++) {
        const double t = start + (double)k * h;
        bus[HI + 0] = bus[C_U1];
        bus[HI + 1] = bus[C_U2];
        if (hset(hc, hin, N_HI, bus + HI) > fmi2Warning || hstep(hc, t, h, fmi2True) > fmi2Warning
                || hget(hc, hout, N_HO, bus + HO) > fmi2Warning) {
            die("heli failed at t = %.17g", t);
        }
        bus[SI + 0] = bus[H_PHI];
        bus[SI + 1] = bus[H_THETA];
        if (sset(sc, sin_, N_SI, bus + SI) > fmi2Warning
                || sstep(sc, t, h, fmi2True) > fmi2Warning
                || sget(sc, sout, N_SO, bus + SO) > fmi2Warning) {
            die("sensor failed at t = %.17g", t);
        }
        bus[CI + 0] = theta_ref[k];
        bus[CI + 1] = phi_ref[k];
        bus[CI + 2] = bus[S_THETA_MEAS];
        bus[CI + 3] = bus[S_PHI_MEAS];
        if (cset(cc, cin, N_CI, bus + CI) > fmi2Warning || cstep(cc, t, h, fmi2True) > fmi2Warning
                || cget(cc, cout, N_CO, bus + CO) > fmi2Warning) {
            die("ctrl failed at t = %.17g", t);
        }
        if (trace != NULL) {
            memcpy(trace + (size_t)(k + 1) * N_BUS, bus, N_BUS * sizeof *bus);
        }
    }
    wall = now() - t0;
    free(theta_ref);
    free(phi_ref);
    return wall;
}

/* ---- one FMU alone, fed with the inputs of a trace ------------------------------------- */

static double alone(const Config *cfg, Fmu *u, int in_slot, int out_slot, const double *trace,
                    double *out, int *same)
{
    const long n = cfg->steps;
    const double start = cfg->start, h = cfg->step;
    const fmi2Component c = u->c;
    fmi2SetRealTYPE *const setr = u->api.set_real;
    fmi2GetRealTYPE *const getr = u->api.get_real;
    fmi2DoStepTYPE *const stepr = u->api.do_step;
    const fmi2ValueReference *const in_vr = u->in_vr, *const out_vr = u->out_vr;
    const size_t n_in = u->n_in, n_out = u->n_out;
    double t0, wall;
    long k;
    size_t j;
    /* the initialisation calls the closed loop makes for this instance */
    check(u, "fmi2EnterInitializationMode", u->api.enter_initialization_mode(c), start);
    set(u, trace + in_slot, start);
    get(u, out, start);
    check(u, "fmi2ExitInitializationMode", u->api.exit_initialization_mode(c), start);
    get(u, out, start);
    /* step k sets the inputs that trace row k + 1 holds; outputs go straight into `out` */
    t0 = now();
    for (k = 0; k < n; k++) {
        const double t = start + (double)k * h;
        if (setr(c, in_vr, n_in, trace + (size_t)(k + 1) * N_BUS + in_slot) > fmi2Warning
                || stepr(c, t, h, fmi2True) > fmi2Warning
                || getr(c, out_vr, n_out, out + (size_t)(k + 1) * n_out) > fmi2Warning) {
            die("%s failed at t = %.17g", u->name, t);
        }
    }
    wall = now() - t0;
    *same = 1;
    for (k = 0; k <= n; k++) {
        for (j = 0; j < n_out; j++) {
            if (memcmp(&out[(size_t)k * n_out + j], &trace[(size_t)k * N_BUS + out_slot + (long)j],
                       sizeof(double)) != 0) {
                *same = 0;
            }
        }
    }
    return wall;
}

/* ---- main ------------------------------------------------------------------------------ */

static void print_state(const double *bus)
{
    int i;
    printf("outputs");
    for (i = 0; i < CO + N_CO; i++) {
        printf(" %a", bus[i]);
    }
    printf("\n");
}

int main(int argc, char **argv)
{
    static Config cfg;
    double bus[N_BUS];
    const char *mode;
    int i;
    if (argc < 3) {
        fprintf(stderr, "usage: c_floor CONFIG time | trace FILE | alone FILE REPEAT\n");
        return 2;
    }
    read_config(argv[1], &cfg);
    mode = argv[2];
    for (i = 0; i < N_FMUS; i++) {
        load(&cfg.fmu[i]);
    }
    if (strcmp(mode, "time") == 0 || strcmp(mode, "trace") == 0) {
        double *trace = NULL;
        double wall;
        FILE *f = NULL;
        if (strcmp(mode, "trace") == 0) {
            if (argc < 4) {
                die("trace needs a file");
            }
            trace = malloc((size_t)(cfg.steps + 1) * N_BUS * sizeof *trace);
            if (trace == NULL) {
                die("out of memory");
            }
        }
        for (i = 0; i < N_FMUS; i++) {
            instantiate(&cfg, &cfg.fmu[i]);
        }
        wall = closed_loop(&cfg, bus, trace);
        for (i = 0; i < N_FMUS; i++) {
            release(&cfg.fmu[i], cfg.start + (double)cfg.steps * cfg.step);
        }
        if (trace != NULL) {
            f = fopen(argv[3], "wb");
            if (f == NULL || fwrite(trace, sizeof *trace, (size_t)(cfg.steps + 1) * N_BUS, f)
                                 != (size_t)(cfg.steps + 1) * N_BUS) {
                die("cannot write %s", argv[3]);
            }
            fclose(f);
            free(trace);
        }
        printf("seconds %a\nsteps %ld\n", wall, cfg.steps);
        print_state(bus);
    } else if (strcmp(mode, "alone") == 0) {
        static const int in_slot[N_FMUS] = {HI, SI, CI};
        static const int out_slot[N_FMUS] = {HO, SO, CO};
        const size_t rows = (size_t)(cfg.steps + 1);
        double *trace, *out;
        long repeat, r;
        FILE *f;
        if (argc < 5) {
            die("alone needs a trace file and a repeat count");
        }
        repeat = strtol(argv[4], NULL, 10);
        trace = malloc(rows * N_BUS * sizeof *trace);
        out = malloc(rows * MAX_VALUES * sizeof *out);
        if (trace == NULL || out == NULL) {
            die("out of memory");
        }
        f = fopen(argv[3], "rb");
        if (f == NULL || fread(trace, sizeof *trace, rows * N_BUS, f) != rows * N_BUS) {
            die("cannot read %s", argv[3]);
        }
        fclose(f);
        for (i = 0; i < N_FMUS; i++) {
            double best = INFINITY;
            int same = 1;
            for (r = 0; r < (repeat > 0 ? repeat : 1); r++) {
                int ok;
                double wall;
                instantiate(&cfg, &cfg.fmu[i]);
                wall = alone(&cfg, &cfg.fmu[i], in_slot[i], out_slot[i], trace, out, &ok);
                release(&cfg.fmu[i], cfg.start + (double)cfg.steps * cfg.step);
                best = wall < best ? wall : best;
                same = same && ok;
            }
            printf("alone %s %a %s\n", cfg.fmu[i].name, best, same ? "identical" : "DIFFER");
        }
        free(trace);
        free(out);
    } else {
        die("unknown mode %s", mode);
    }
    for (i = 0; i < N_FMUS; i++) {
        dlclose(cfg.fmu[i].handle);
    }
    return 0;
}
