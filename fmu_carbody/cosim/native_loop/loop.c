/* The native master loop of the host (docs/design.md §7.7).
 *
 * A small FMI 2.0 / 3.0 co-simulation master in C: it loads an FMU's binary (dlopen /
 * LoadLibrary), resolves the FMI functions of the FMU's version, and runs the host's
 * fixed-step loop over blocks of steps, with an optional controller FMU and an optional
 * source FMU (the track of an SSP package) coupled as a fixed-step Jacobi master. The FMU
 * stays a black box called only through its FMI functions. Python (native_loop/__init__.py)
 * drives it with ctypes; every FMI status is returned and the first one worse than Warning
 * stops the loop with the step, the FMU and the call recorded. FMU log messages are
 * formatted here and passed to a callback (the host's logger).
 */
#define _POSIX_C_SOURCE 200809L
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(_WIN32)
#include <windows.h>
#define NL_EXPORT __declspec(dllexport)
typedef HMODULE nl_library;
#else
#include <dlfcn.h>
#define NL_EXPORT __attribute__((visibility("default")))
typedef void *nl_library;
#endif

#include "fmi2Functions.h"
#include "fmi3FunctionTypes.h"

/* Log callback: (environment, instance name, status, category, formatted message). */
typedef void nl_log_fn(void *env, const char *instance, int status, const char *category,
                       const char *message);

/* Failure code of a step whose FMI 3.0 fmi3DoStep returned OK or Warning but asked the
 * master to terminate the simulation (terminateSimulation = true). */
#define NL_TERMINATE_REQUESTED 16
/* Most controller inputs the loop couples. */
#define NL_MAX_COUPLED 32

typedef struct {
    int version; /* 2 or 3: which of the function sets below is resolved */
    nl_library lib;
    void *c; /* fmi2Component / fmi3Instance */
    nl_log_fn *log;
    void *log_env;
    char instance[256];     /* FMI 3.0's log callback gets no instance name */
    double start, stop;     /* FMI 3.0: given to fmi3EnterInitializationMode */
    fmi2CallbackFunctions callbacks;
    /* FMI 2.0 */
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup_experiment;
    fmi2EnterInitializationModeTYPE *enter_initialization;
    fmi2ExitInitializationModeTYPE *exit_initialization;
    fmi2TerminateTYPE *terminate;
    fmi2SetRealTYPE *set_real;
    fmi2GetRealTYPE *get_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2DoStepTYPE *do_step;
    /* FMI 3.0 */
    fmi3InstantiateCoSimulationTYPE *instantiate3;
    fmi3FreeInstanceTYPE *free_instance3;
    fmi3EnterInitializationModeTYPE *enter_initialization3;
    fmi3ExitInitializationModeTYPE *exit_initialization3;
    fmi3TerminateTYPE *terminate3;
    fmi3SetFloat64TYPE *set_float64;
    fmi3GetFloat64TYPE *get_float64;
    fmi3SetInt32TYPE *set_int32;
    fmi3DoStepTYPE *do_step3;
} nl_fmu;

/* One block of the loop: steps k_start .. k_stop - 1 (see nl_run). */
typedef struct {
    nl_fmu *vehicle;
    nl_fmu *controller; /* NULL: passive (forces as in U) */
    nl_fmu *source;     /* NULL: track inputs as in U; else the track FMU, read into U */
    long k_start, k_stop;
    const double *times; /* t_k */
    double h;
    double *u;           /* row k: [z_k (4), dz_k (4), F_k (2)], u_stride doubles apart */
    long u_stride;
    int n_set;           /* inputs set per step: 8 (track only) or 10 */
    const unsigned *vr_in;
    double *y;           /* row k: the n_out outputs at t_k */
    int n_out;
    const unsigned *vr_out;
    int n_ctrl_in;               /* controller inputs (at most NL_MAX_COUPLED) ... */
    const unsigned *ctrl_vr_in;
    const int *ctrl_cols;        /* ... set from these columns of y */
    const unsigned *ctrl_vr_out; /* 2 controller outputs, into u[8], u[9] */
    int ctrl_first;              /* 1: Gauss-Seidel, the controller steps first (no delay) */
    int n_src;                   /* source outputs (at most 8) into u[0 .. n_src) */
    const unsigned *src_vr_out;
    /* filled on failure */
    long fail_step;
    int fail_status;
    int fail_fmu; /* 0: the vehicle, 1: the controller, 2: the source failed */
    const char *fail_call;
} nl_block;

/* ------------------------------------------------------------------ library */
static void *symbol(nl_library lib, const char *name) {
#if defined(_WIN32)
    return (void *)GetProcAddress(lib, name);
#else
    return dlsym(lib, name);
#endif
}

static void unload(nl_library lib) {
#if defined(_WIN32)
    FreeLibrary(lib);
#else
    dlclose(lib);
#endif
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    nl_fmu *f = (nl_fmu *)env;
    char text[2048];
    va_list args;
    va_start(args, message);
    if (vsnprintf(text, sizeof text, message ? message : "", args) < 0) text[0] = '\0';
    va_end(args);
    if (f && f->log) f->log(f->log_env, instance ? instance : "", (int)status,
                            category ? category : "", text);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                    fmi3String message) {
    nl_fmu *f = (nl_fmu *)env;
    if (f && f->log) f->log(f->log_env, f->instance, (int)status, category ? category : "",
                            message ? message : "");
}

#define RESOLVE(field, name)                                                               \
    f->field = (name##TYPE *)symbol(f->lib, #name);                                       \
    if (!f->field) {                                                                        \
        snprintf(err, err_size, "%s exports no %s: not an FMI %s binary", path, #name,      \
                 version == 3 ? "3.0" : "2.0");                                             \
        unload(f->lib);                                                                     \
        free(f);                                                                            \
        return NULL;                                                                        \
    }

/* Load the FMU binary at path and resolve the FMI functions of version (2 or 3); NULL (why
 * in err) if the library cannot be loaded or lacks a function. */
NL_EXPORT nl_fmu *nl_open(const char *path, int version, nl_log_fn *log, void *log_env,
                          char *err, size_t err_size) {
    if (version != 2 && version != 3) {
        snprintf(err, err_size, "FMI version %d: the native loop runs FMI 2.0 and 3.0", version);
        return NULL;
    }
    nl_fmu *f = (nl_fmu *)calloc(1, sizeof *f);
    if (!f) {
        snprintf(err, err_size, "out of memory");
        return NULL;
    }
    f->version = version;
#if defined(_WIN32)
    f->lib = LoadLibraryA(path);
    if (!f->lib) {
        snprintf(err, err_size, "cannot load %s (error %lu)", path, (unsigned long)GetLastError());
        free(f);
        return NULL;
    }
#else
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        const char *why = dlerror();
        snprintf(err, err_size, "cannot load %s: %s", path, why ? why : "unknown error");
        free(f);
        return NULL;
    }
#endif
    if (version == 2) {
        RESOLVE(instantiate, fmi2Instantiate)
        RESOLVE(free_instance, fmi2FreeInstance)
        RESOLVE(setup_experiment, fmi2SetupExperiment)
        RESOLVE(enter_initialization, fmi2EnterInitializationMode)
        RESOLVE(exit_initialization, fmi2ExitInitializationMode)
        RESOLVE(terminate, fmi2Terminate)
        RESOLVE(set_real, fmi2SetReal)
        RESOLVE(get_real, fmi2GetReal)
        RESOLVE(set_integer, fmi2SetInteger)
        RESOLVE(do_step, fmi2DoStep)
    } else {
        RESOLVE(instantiate3, fmi3InstantiateCoSimulation)
        RESOLVE(free_instance3, fmi3FreeInstance)
        RESOLVE(enter_initialization3, fmi3EnterInitializationMode)
        RESOLVE(exit_initialization3, fmi3ExitInitializationMode)
        RESOLVE(terminate3, fmi3Terminate)
        RESOLVE(set_float64, fmi3SetFloat64)
        RESOLVE(get_float64, fmi3GetFloat64)
        RESOLVE(set_int32, fmi3SetInt32)
        RESOLVE(do_step3, fmi3DoStep)
    }
    f->log = log;
    f->log_env = log_env;
    f->callbacks.logger = logger;
    f->callbacks.allocateMemory = calloc;
    f->callbacks.freeMemory = free;
    f->callbacks.componentEnvironment = f;
    return f;
}

/* Instantiate for co-simulation, not visible (FMI 2.0: resources is the resource location
 * URI and token the GUID; FMI 3.0: the resource path and the instantiation token; no event
 * mode, no early return). 0 on success, -1 if the FMU returns NULL. */
NL_EXPORT int nl_instantiate(nl_fmu *f, const char *instance, const char *token,
                             const char *resources, int logging_on) {
    snprintf(f->instance, sizeof f->instance, "%s", instance);
    if (f->version == 3)
        f->c = f->instantiate3(instance, token, resources, false, logging_on != 0, false, false,
                               NULL, 0, f, logger3, NULL);
    else
        f->c = f->instantiate(instance, fmi2CoSimulation, token, resources, &f->callbacks,
                              fmi2False, logging_on ? fmi2True : fmi2False);
    return f->c ? 0 : -1;
}

/* FMI 2.0: fmi2SetupExperiment; FMI 3.0 has none: the times go to enter initialisation. */
NL_EXPORT int nl_setup_experiment(nl_fmu *f, double start, double stop) {
    f->start = start;
    f->stop = stop;
    if (f->version == 3) return 0;
    return (int)f->setup_experiment(f->c, fmi2False, 0.0, start, fmi2True, stop);
}
NL_EXPORT int nl_enter_initialization(nl_fmu *f) {
    if (f->version == 3)
        return (int)f->enter_initialization3(f->c, false, 0.0, f->start, true, f->stop);
    return (int)f->enter_initialization(f->c);
}
NL_EXPORT int nl_exit_initialization(nl_fmu *f) {
    return f->version == 3 ? (int)f->exit_initialization3(f->c)
                           : (int)f->exit_initialization(f->c);
}
NL_EXPORT int nl_terminate(nl_fmu *f) {
    return f->version == 3 ? (int)f->terminate3(f->c) : (int)f->terminate(f->c);
}

static int set_real(nl_fmu *f, const unsigned *vr, size_t n, const double *v) {
    return f->version == 3 ? (int)f->set_float64(f->c, vr, n, v, n)
                           : (int)f->set_real(f->c, vr, n, v);
}
static int get_real(nl_fmu *f, const unsigned *vr, size_t n, double *v) {
    return f->version == 3 ? (int)f->get_float64(f->c, vr, n, v, n)
                           : (int)f->get_real(f->c, vr, n, v);
}
/* One step from t over h (noSetFMUStatePriorToCurrentPoint = true); FMI 3.0: a request to
 * terminate is NL_TERMINATE_REQUESTED. */
static int do_step(nl_fmu *f, double t, double h) {
    if (f->version == 2) return (int)f->do_step(f->c, t, h, fmi2True);
    bool event = false, terminate = false, early = false;
    double last = t;
    int s = (int)f->do_step3(f->c, t, h, true, &event, &terminate, &early, &last);
    return (s <= fmi3Warning && terminate) ? NL_TERMINATE_REQUESTED : s;
}

NL_EXPORT int nl_set_real(nl_fmu *f, const unsigned *vr, size_t n, const double *v) {
    return set_real(f, vr, n, v);
}
NL_EXPORT int nl_get_real(nl_fmu *f, const unsigned *vr, size_t n, double *v) {
    return get_real(f, vr, n, v);
}
NL_EXPORT int nl_set_integer(nl_fmu *f, const unsigned *vr, size_t n, const int *v) {
    return f->version == 3 ? (int)f->set_int32(f->c, vr, n, v, n)
                           : (int)f->set_integer(f->c, vr, n, v);
}

/* Free the instance (if instantiated), then unload the library. */
NL_EXPORT void nl_close(nl_fmu *f) {
    if (!f) return;
    if (f->c) {
        if (f->version == 3)
            f->free_instance3(f->c);
        else
            f->free_instance(f->c);
    }
    unload(f->lib);
    free(f);
}

/* ------------------------------------------------------------------ the loop */
static const char *const CALLS[2][3] = {
    {"fmi2SetReal", "fmi2GetReal", "fmi2DoStep"},
    {"fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep"},
};
enum { SET, GET, STEP };

static int failed(nl_block *b, long k, int status, int which, const nl_fmu *f, int call) {
    b->fail_step = k;
    b->fail_status = status;
    b->fail_fmu = which;
    b->fail_call = CALLS[f->version == 3][call];
    return 1;
}

#define CHECK(expr, f, which, call)                                          \
    do {                                                                     \
        int s_ = (expr);                                                     \
        if (s_ > fmi2Warning) return failed(b, k, s_, which, f, call);       \
    } while (0)

/* Steps k_start .. k_stop - 1, the host's loop (docs/design.md §5.3): per step set u_k (the
 * first n_set inputs), step from t_k over h, read the outputs at t_(k+1) into row k + 1.
 * Fixed-step Jacobi master (docs/design.md §9.4): every coupled value is read at t_k before
 * any FMU steps. With a source (the track FMU), first read its outputs at t_k into
 * u_k[0 .. n_src); with a controller, read its outputs at t_k into u_k[8..9] and set its
 * inputs from row k of y. The vehicle steps first, then the controller, then the source.
 * With ctrl_first (Gauss-Seidel, controller first) the controller's inputs are set from row
 * k and it steps from t_k before its outputs are read into u_k[8..9]: for a sampled
 * controller F_k = law(y_k), the undelayed loop (docs/design.md §9.4).
 * Returns 0, or 1 with the failure recorded in b; 2 for a block the loop cannot couple. */
NL_EXPORT int nl_run(nl_block *b) {
    nl_fmu *v = b->vehicle, *c = b->controller, *src = b->source;
    if ((c && (b->n_ctrl_in < 0 || b->n_ctrl_in > NL_MAX_COUPLED)) ||
        (src && (b->n_src < 0 || b->n_src > 8)))
        return 2;
    for (long k = b->k_start; k < b->k_stop; k++) {
        double *u = b->u + k * b->u_stride;
        if (src) CHECK(get_real(src, b->src_vr_out, (size_t)b->n_src, u), src, 2, GET);
        if (c) {
            const double *y = b->y + k * b->n_out;
            double inputs[NL_MAX_COUPLED];
            for (int i = 0; i < b->n_ctrl_in; i++) inputs[i] = y[b->ctrl_cols[i]];
            if (!b->ctrl_first) CHECK(get_real(c, b->ctrl_vr_out, 2, u + 8), c, 1, GET);
            CHECK(set_real(c, b->ctrl_vr_in, (size_t)b->n_ctrl_in, inputs), c, 1, SET);
            if (b->ctrl_first) {
                CHECK(do_step(c, b->times[k], b->h), c, 1, STEP);
                CHECK(get_real(c, b->ctrl_vr_out, 2, u + 8), c, 1, GET);
            }
        }
        CHECK(set_real(v, b->vr_in, (size_t)b->n_set, u), v, 0, SET);
        CHECK(do_step(v, b->times[k], b->h), v, 0, STEP);
        if (c && !b->ctrl_first) CHECK(do_step(c, b->times[k], b->h), c, 1, STEP);
        if (src) CHECK(do_step(src, b->times[k], b->h), src, 2, STEP);
        CHECK(get_real(v, b->vr_out, (size_t)b->n_out, b->y + (k + 1) * b->n_out), v, 0, GET);
    }
    return 0;
}
