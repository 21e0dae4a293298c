/* The FMI-version-independent part of a native FMU (docs/design.md §7.4). */
#include "fmu_base.h"
#include "byte_codec.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "native_fp.h"

const fmu_variable fmu_variables[FMU_N_VARIABLES] = {FMU_VARIABLE_TABLE};

const char *const fmu_log_category_names[FMU_N_LOG_CATEGORIES] = {
    "logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError"};

#define SNAPSHOT_MAGIC 0x534e4150u /* "SNAP" */
/* Value reference of the FMI 3 independent variable time (after the table). */
#define FMU_VR_TIME ((uint32_t)FMU_N_VARIABLES)

/* An FMU state handed out by an instance: its serialised bytes (see encode below). */
struct fmu_snapshot {
    uint64_t magic;
    fmu_snapshot *next;
    fmu_instance *owner;
    size_t size;
    unsigned char bytes[];
};

/* ------------------------------------------------------------------ live instances */

/* The addresses of this binary's live instances (docs/design.md §7.4), the one process-wide
 * state: fmu_valid looks a pointer up here and never dereferences it, so NULL, freed,
 * foreign (another FMU's or FMI version's: another binary) and made-up pointers are refused
 * without reading the memory they point to. Open addressing from a hash of the address; a
 * removed entry becomes a tombstone and a slot never becomes empty again, so a lookup, which
 * stops at the first empty slot, finds a live instance while other threads add or remove
 * others. Writers (instantiate, free) hold a spin lock; lookups take none. */
#define REGISTRY_SIZE 4096u /* live instances per binary and process (a power of two) */
static void *registry[REGISTRY_SIZE];
static long registry_lock;
#define TOMBSTONE ((void *)registry) /* never an instance's address */

#if defined(_MSC_VER) && !defined(__clang__)
#include <intrin.h>
static void *slot_load(void **p) { return _InterlockedCompareExchangePointer(p, NULL, NULL); }
static void slot_store(void **p, void *v) { (void)_InterlockedExchangePointer(p, v); }
static void registry_acquire(void) {
    while (_InterlockedExchange(&registry_lock, 1)) {}
}
static void registry_release(void) { (void)_InterlockedExchange(&registry_lock, 0); }
#else
static void *slot_load(void **p) { return __atomic_load_n(p, __ATOMIC_ACQUIRE); }
static void slot_store(void **p, void *v) { __atomic_store_n(p, v, __ATOMIC_RELEASE); }
static void registry_acquire(void) {
    while (__atomic_exchange_n(&registry_lock, 1L, __ATOMIC_ACQUIRE)) {}
}
static void registry_release(void) { __atomic_store_n(&registry_lock, 0L, __ATOMIC_RELEASE); }
#endif

static size_t registry_home(const void *p) {
    uint64_t a = (uint64_t)(uintptr_t)p >> 4; /* allocations are 16-byte aligned */
    return (size_t)((a * 0x9e3779b97f4a7c15ull) >> 52) & (REGISTRY_SIZE - 1);
}

/* The slot holding p, or REGISTRY_SIZE. */
static size_t registry_find(const void *p) {
    size_t i = registry_home(p);
    for (size_t n = 0; n < REGISTRY_SIZE; n++, i = (i + 1) & (REGISTRY_SIZE - 1)) {
        void *e = slot_load(&registry[i]);
        if (e == p) return i;
        if (e == NULL) break;
    }
    return REGISTRY_SIZE;
}

/* 1 if p is now registered, 0 if the registry is full. */
static int registry_add(void *p) {
    int added = 0;
    registry_acquire();
    size_t i = registry_home(p);
    for (size_t n = 0; n < REGISTRY_SIZE && !added; n++, i = (i + 1) & (REGISTRY_SIZE - 1)) {
        void *e = slot_load(&registry[i]);
        if (e == NULL || e == TOMBSTONE) {
            slot_store(&registry[i], p);
            added = 1;
        }
    }
    registry_release();
    return added;
}

static void registry_remove(const void *p) {
    registry_acquire();
    size_t i = registry_find(p);
    if (i < REGISTRY_SIZE) slot_store(&registry[i], TOMBSTONE);
    registry_release();
}

int fmu_valid(const void *inst) { return inst != NULL && registry_find(inst) < REGISTRY_SIZE; }

/* ------------------------------------------------------------------ instance */

static void set_starts(fmu_instance *inst) {
    for (int i = 0; i < FMU_N_VARIABLES; i++) {
        inst->values[i] = fmu_variables[i].start;
        inst->user_set[i] = 0;
    }
}

static void create_error(const fmu_host *host, const char *name, const char *message) {
    if (host->message) host->message(host->ctx, name, FMU_ERROR, "logStatusError", message);
}

static void release_parts(const fmu_host *host, fmu_instance *inst) {
    if (inst->name) host->release(host->ctx, inst->name);
    if (inst->model) host->release(host->ctx, inst->model);
    if (inst->resources) host->release(host->ctx, inst->resources);
    host->release(host->ctx, inst);
}

/* Every field is set here and in model_init: the host's memory need not be zeroed
 * (docs/design.md §7.4). The instance is registered last, complete. */
fmu_instance *fmu_create(int fmi_version, const char *name, const fmu_host *host,
                         int logging_on, const char *resources) {
    fmu_instance *inst = (fmu_instance *)host->alloc(host->ctx, sizeof *inst);
    if (!inst) {
        create_error(host, name, "Instantiate: out of memory");
        return NULL;
    }
    size_t len = strlen(name);
    size_t rlen = resources ? strlen(resources) : 0;
    inst->name = (char *)host->alloc(host->ctx, len + 1);
    size_t model_size = model_data_size(); /* 0: the model keeps no memory */
    inst->model = model_size ? host->alloc(host->ctx, model_size) : NULL;
    inst->resources = resources ? (char *)host->alloc(host->ctx, rlen + 1) : NULL;
    if (!inst->name || (model_size && !inst->model) || (resources && !inst->resources)) {
        create_error(host, name, "Instantiate: out of memory");
        release_parts(host, inst);
        return NULL;
    }
    memcpy(inst->name, name, len + 1);
    if (resources) memcpy(inst->resources, resources, rlen + 1);
    inst->fmi_version = fmi_version;
    inst->host = *host;
    inst->log_categories = logging_on ? FMU_LOG_ALL : (FMU_LOG_WARNING | FMU_LOG_DISCARD);
    inst->phase = FMU_INSTANTIATED;
    inst->time = inst->start_time = 0.0;
    inst->failed = 0;
    memset(inst->failure, 0, sizeof inst->failure);
    inst->snapshots = NULL;
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
    set_starts(inst);
    char problem[FMU_FAILURE_SIZE];
    if (model_instantiate(inst, problem, sizeof problem)) {
        char why[FMU_FAILURE_SIZE + 32];
        snprintf(why, sizeof why, "Instantiate: %s", problem);
        create_error(host, name, why);
        release_parts(host, inst);
        return NULL;
    }
    model_init(inst);
    if (!registry_add(inst)) {
        char why[160];
        snprintf(why, sizeof why,
                 "Instantiate: %u instances of " FMU_MODEL_IDENTIFIER " are live in this "
                 "process, the most this binary keeps; free one first",
                 REGISTRY_SIZE);
        create_error(host, name, why);
        model_free(inst);
        release_parts(host, inst);
        return NULL;
    }
    return inst;
}

void fmu_destroy(fmu_instance *inst) {
    registry_remove(inst); /* first: from here on every call with inst is refused */
    fmu_host host = inst->host;
    while (inst->snapshots) {
        fmu_snapshot *next = inst->snapshots->next;
        host.release(host.ctx, inst->snapshots);
        inst->snapshots = next;
    }
    model_free(inst);
    if (inst->model) host.release(host.ctx, inst->model);
    if (inst->resources) host.release(host.ctx, inst->resources);
    host.release(host.ctx, inst->name);
    host.release(host.ctx, inst);
}

/* ------------------------------------------------------------------ logging */

static void vlog(fmu_instance *inst, fmu_status status, const char *fmt, va_list args) {
    unsigned cat = status == FMU_OK        ? FMU_LOG_EVENTS
                   : status == FMU_WARNING ? FMU_LOG_WARNING
                   : status == FMU_DISCARD ? FMU_LOG_DISCARD
                                           : FMU_LOG_ERROR;
    if (cat != FMU_LOG_ERROR && !(inst->log_categories & cat)) return; /* errors: always */
    if (!inst->host.message) return;
    char buf[1024];
    vsnprintf(buf, sizeof buf, fmt, args);
    int index = cat == FMU_LOG_EVENTS ? 0 : cat == FMU_LOG_WARNING ? 1 : cat == FMU_LOG_DISCARD ? 2 : 3;
    inst->host.message(inst->host.ctx, inst->name, status, fmu_log_category_names[index], buf);
}

void fmu_log(fmu_instance *inst, fmu_status status, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vlog(inst, status, fmt, args);
    va_end(args);
}

fmu_status fmu_error(fmu_instance *inst, const char *fmt, ...) {
    va_list args;
    va_start(args, fmt);
    vlog(inst, FMU_ERROR, fmt, args);
    va_end(args);
    return FMU_ERROR;
}

const char *fmu_phase_name(fmu_phase phase) {
    switch (phase) {
        case FMU_INSTANTIATED: return "Instantiated";
        case FMU_INITIALIZATION: return "InitializationMode";
        case FMU_STEP: return "StepMode (initialised)";
        case FMU_TERMINATED: return "Terminated";
        default: return "Error (exit-initialisation failed; call Reset or FreeInstance)";
    }
}

int fmu_allowed(fmu_instance *inst, const char *fn, unsigned mask) {
    if (inst->phase & mask) return 1;
    fmu_error(inst, "%s must not be called in state %s: ignored", fn, fmu_phase_name(inst->phase));
    return 0;
}

fmu_status fmu_set_debug_logging(fmu_instance *inst, int on, size_t n, const char *const *cats) {
    if (n > 0 && !cats) return fmu_error(inst, "SetDebugLogging: categories is NULL with n = %zu", n);
    unsigned mask = 0;
    for (size_t i = 0; i < n; i++) {
        int found = -1;
        for (int c = 0; cats[i] && c < FMU_N_LOG_CATEGORIES; c++)
            if (strcmp(cats[i], fmu_log_category_names[c]) == 0) found = c;
        if (found < 0)
            return fmu_error(inst,
                             "SetDebugLogging: unknown log category '%s' (known: logEvents, "
                             "logStatusWarning, logStatusDiscard, logStatusError); nothing changed",
                             cats[i] ? cats[i] : "(null)");
        mask |= 1u << found;
    }
    if (n == 0) mask = FMU_LOG_ALL;
    if (on)
        inst->log_categories |= mask;
    else
        inst->log_categories &= ~mask;
    return FMU_OK;
}

/* ------------------------------------------------------------------ state machine */

fmu_status fmu_enter_initialization(fmu_instance *inst, const char *fn, double start_time) {
    if (!fmu_allowed(inst, fn, FMU_INSTANTIATED)) return FMU_ERROR;
    if (!isfinite(start_time))
        return fmu_error(inst, "%s: start time %g must be finite", fn, start_time);
    inst->start_time = inst->time = start_time;
    inst->phase = FMU_INITIALIZATION;
    model_values_changed(inst, 1, 1);
    return FMU_OK;
}

fmu_status fmu_exit_initialization(fmu_instance *inst, const char *fn) {
    if (!fmu_allowed(inst, fn, FMU_INITIALIZATION)) return FMU_ERROR;
    fmu_status status = model_exit_initialization(inst);
    if (status >= FMU_ERROR) {
        inst->failed = 1;
        inst->phase = FMU_FAILED;
        return FMU_ERROR;
    }
    inst->phase = FMU_STEP;
    return status;
}

fmu_status fmu_terminate(fmu_instance *inst, const char *fn) {
    if (!fmu_allowed(inst, fn, FMU_STEP)) return FMU_ERROR;
    inst->phase = FMU_TERMINATED;
    return FMU_OK;
}

fmu_status fmu_reset(fmu_instance *inst, const char *fn) {
    if (!fmu_allowed(inst, fn, FMU_ANY_PHASE)) return FMU_ERROR;
    set_starts(inst);
    inst->phase = FMU_INSTANTIATED;
    inst->time = inst->start_time = 0.0;
    inst->failed = 0;
    inst->failure[0] = '\0';
    inst->stop_time_defined = 0;
    inst->stop_time = 0.0;
    model_free(inst);
    model_init(inst);
    return FMU_OK;
}

/* A communication point is the FMU's time if it is within this many units in the last place
 * of |time| + h (docs/design.md §7.4): more than any rounding of a master's clock, far less
 * than any step. */
#define TIME_ULPS 16.0

fmu_status fmu_do_step(fmu_instance *inst, const char *fn, double t, double h) {
    if (inst->phase == FMU_FAILED)
        return fmu_error(inst, "%s refused: %s; the instance is terminated until Reset", fn,
                         inst->failure);
    if (!fmu_allowed(inst, fn, FMU_STEP)) return FMU_ERROR;
    int h_ok = isfinite(h) && h > 0.0;
    double tolerance = TIME_ULPS * DBL_EPSILON * (fabs(inst->time) + (h_ok ? h : 0.0));
    if (!(fabs(t - inst->time) <= tolerance))
        return fmu_error(inst,
                         "%s refused, nothing done: currentCommunicationPoint = %.17g s is not "
                         "the FMU's time %.17g s (the end of the last step, the start time or "
                         "the time of a restored FMU state; tolerance %.3g s = %g ulp of "
                         "|t| + h)",
                         fn, t, inst->time, tolerance, TIME_ULPS);
    if (!h_ok) {
        fmu_log(inst, FMU_DISCARD,
                "%s at t = %.17g s refused, state unchanged: communication step size h = %g "
                "must be finite and positive",
                fn, t, h);
        return FMU_DISCARD;
    }
    fmu_status status = model_do_step(inst, t, h);
    if (status <= FMU_WARNING) inst->time = t + h;
    return status;
}

/* ------------------------------------------------------------------ get / set */

static const char *type_name(const fmu_instance *inst, fmu_type type) {
    if (inst->fmi_version == 3) return type == FMU_REAL ? "Float64" : type == FMU_INTEGER ? "Int32" : "Boolean";
    return type == FMU_REAL ? "Real" : type == FMU_INTEGER ? "Integer" : "Boolean";
}

static int known(const fmu_instance *inst, uint32_t vr, fmu_type type) {
    if (vr < FMU_N_VARIABLES) return fmu_variables[vr].type == type;
    return inst->fmi_version == 3 && vr == FMU_VR_TIME && type == FMU_REAL;
}

static fmu_status unknown_vr(fmu_instance *inst, const char *fn, fmu_type type, uint32_t vr) {
    if (vr < FMU_N_VARIABLES)
        return fmu_error(inst, "%s: value reference %u is %s, a %s variable, not %s; nothing done",
                         fn, (unsigned)vr, fmu_variables[vr].name,
                         type_name(inst, fmu_variables[vr].type), type_name(inst, type));
    return fmu_error(inst, "%s: no %s variable has value reference %u; nothing done", fn,
                     type_name(inst, type), (unsigned)vr);
}

fmu_status fmu_check_get(fmu_instance *inst, const char *fn, fmu_type type, const uint32_t *vr,
                         size_t n, const void *values) {
    if (!fmu_allowed(inst, fn, FMU_INITIALIZATION | FMU_STEP | FMU_TERMINATED | FMU_FAILED))
        return FMU_ERROR;
    if (n > 0 && (!vr || !values))
        return fmu_error(inst, "%s: NULL value reference or value array for %zu values", fn, n);
    for (size_t i = 0; i < n; i++)
        if (!known(inst, vr[i], type)) return unknown_vr(inst, fn, type, vr[i]);
    return FMU_OK;
}

fmu_status fmu_check_set(fmu_instance *inst, const char *fn, fmu_type type, const uint32_t *vr,
                         size_t n, const void *values) {
    if (!fmu_allowed(inst, fn, FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP))
        return FMU_ERROR;
    if (n > 0 && (!vr || !values))
        return fmu_error(inst, "%s: NULL value reference or value array for %zu values", fn, n);
    for (size_t i = 0; i < n; i++) {
        if (!known(inst, vr[i], type)) return unknown_vr(inst, fn, type, vr[i]);
        if (vr[i] == FMU_VR_TIME)
            return fmu_error(inst, "%s: time is the independent variable, not settable", fn);
        const fmu_variable *v = &fmu_variables[vr[i]];
        if (v->causality == FMU_PARAMETER && inst->phase == FMU_STEP)
            return fmu_error(inst,
                             "%s: %s is a fixed parameter and cannot change after "
                             "initialisation (call Reset first); nothing done",
                             fn, v->name);
        if (v->causality == FMU_OUTPUT || v->causality == FMU_LOCAL ||
            v->causality == FMU_CALCULATED_PARAMETER)
            return fmu_error(inst, "%s: %s (value reference %u) is computed by the FMU, not "
                             "settable; nothing done",
                             fn, v->name, (unsigned)vr[i]);
    }
    return FMU_OK;
}

double fmu_get(fmu_instance *inst, uint32_t vr) {
    if (vr == FMU_VR_TIME) return inst->time;
    double value;
    if (model_get(inst, vr, &value)) return value;
    return inst->values[vr];
}

void fmu_set(fmu_instance *inst, uint32_t vr, double value, int *inputs, int *parameters) {
    inst->values[vr] = value;
    inst->user_set[vr] = 1;
    if (fmu_variables[vr].causality == FMU_INPUT)
        *inputs = 1;
    else
        *parameters = 1;
}

void fmu_set_done(fmu_instance *inst, int inputs, int parameters) {
    if (inputs || parameters) model_values_changed(inst, inputs, parameters);
}

fmu_status fmu_set_input_derivatives(fmu_instance *inst, const char *fn, const uint32_t *vr,
                                     size_t n, const int *order, const double *value) {
    if (!fmu_allowed(inst, fn, FMU_INSTANTIATED | FMU_INITIALIZATION | FMU_STEP))
        return FMU_ERROR;
    if (n > 0 && (!vr || !order || !value))
        return fmu_error(inst, "%s: NULL argument array for %zu values", fn, n);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= FMU_N_VARIABLES || fmu_variables[vr[i]].type != FMU_REAL ||
            fmu_variables[vr[i]].causality != FMU_INPUT)
            return fmu_error(inst, "%s: value reference %u is not a Real input; nothing done", fn,
                             (unsigned)vr[i]);
        if (order[i] < 1)
            return fmu_error(inst, "%s: derivative order %d of %s must be >= 1; nothing done",
                             fn, order[i], fmu_variables[vr[i]].name);
    }
    fmu_status status = FMU_OK;
    for (size_t i = 0; i < n; i++) {
        fmu_status s = model_set_input_derivative(inst, vr[i], order[i], value[i]);
        if (s > status) status = s;
    }
    if (n > 0) model_values_changed(inst, 1, 0);
    return status;
}

void fmu_set_stop_time(fmu_instance *inst, int defined, double stop_time) {
    inst->stop_time_defined = defined != 0;
    inst->stop_time = defined ? stop_time : 0.0;
}

fmu_status fmu_get_output_derivatives(fmu_instance *inst, const char *fn, const uint32_t *vr,
                                      size_t n, const int *order, double *value) {
    if (!fmu_allowed(inst, fn, FMU_INITIALIZATION | FMU_STEP | FMU_TERMINATED))
        return FMU_ERROR;
    if (FMU_MAX_OUTPUT_DERIVATIVE_ORDER < 1)
        return fmu_error(inst, "%s: not provided (maxOutputDerivativeOrder = 0)", fn);
    if (n > 0 && (!vr || !order || !value))
        return fmu_error(inst, "%s: NULL argument array for %zu values", fn, n);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= FMU_N_VARIABLES || fmu_variables[vr[i]].type != FMU_REAL ||
            fmu_variables[vr[i]].causality != FMU_OUTPUT)
            return fmu_error(inst, "%s: value reference %u is not a Real output; nothing done",
                             fn, (unsigned)vr[i]);
        if (order[i] < 1 || order[i] > FMU_MAX_OUTPUT_DERIVATIVE_ORDER)
            return fmu_error(inst,
                             "%s: derivative order %d of %s must be in 1..%d "
                             "(maxOutputDerivativeOrder); nothing done",
                             fn, order[i], fmu_variables[vr[i]].name,
                             FMU_MAX_OUTPUT_DERIVATIVE_ORDER);
    }
    fmu_status status = FMU_OK;
    for (size_t i = 0; i < n; i++) {
        fmu_status s = model_get_output_derivative(inst, vr[i], order[i], &value[i]);
        if (s > status) status = s;
        if (s >= FMU_ERROR) return s;
    }
    return status;
}

/* ------------------------------------------------------------------ FMU state */

/* Serialised format, version 2 (docs/design.md §7.5, the table there), little-endian: the
 * byte offsets of the header fields, then the values (f64 each), the user-set flags (1 byte
 * each), the model blob and the FNV-1a 64 checksum of all before. */
/* Version 2: the CarbodyVertical model blob holds the slope-estimate history. States of
 * version 1 (builds before track.estimate_slope, another variable list) are refused. */
#define STATE_VERSION 2u
#define ST_TEXT 64u                                /* identifier and token: NUL padded */
#define ST_MAGIC 0u                                /* "NFMUSTAT" */
#define ST_VERSION 8u                              /* u32: STATE_VERSION */
#define ST_FMI_VERSION 12u                         /* u32: 2 or 3 */
#define ST_MODEL_IDENTIFIER 16u                    /* ST_TEXT bytes */
#define ST_TOKEN (ST_MODEL_IDENTIFIER + ST_TEXT)   /* ST_TEXT bytes */
#define ST_N_VARIABLES (ST_TOKEN + ST_TEXT)        /* u32 */
#define ST_BLOB_SIZE (ST_N_VARIABLES + 4u)         /* u32: model_snapshot_size() */
#define ST_PHASE (ST_BLOB_SIZE + 4u)               /* u32: fmu_phase */
#define ST_FAILED (ST_PHASE + 4u)                  /* u32: 0 or 1 */
#define ST_TIME (ST_FAILED + 4u)                   /* f64 */
#define ST_START_TIME (ST_TIME + 8u)               /* f64 */
#define ST_FAILURE (ST_START_TIME + 8u)            /* FMU_FAILURE_SIZE bytes, NUL-terminated */
#define OFF_VALUES (ST_FAILURE + FMU_FAILURE_SIZE) /* FMU_N_VARIABLES f64, then the flags */
/* The layout of docs/design.md §7.5: naming the offsets changed no byte. */
typedef char st_assert_layout[(ST_N_VARIABLES == 144u && ST_FAILURE == 176u &&
                               OFF_VALUES == 688u) ? 1 : -1];


static size_t state_bytes(void) {
    return OFF_VALUES + 9u * FMU_N_VARIABLES + model_snapshot_size() + 8u;
}

void fmu_put_u32(unsigned char *p, uint32_t v) {
    for (int i = 0; i < 4; i++) p[i] = (unsigned char)(v >> (8 * i));
}
void fmu_put_f64(unsigned char *p, double v) {
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    le_put_u64(p, bits);
}
uint32_t fmu_get_u32(const unsigned char *p) {
    uint32_t v = 0;
    for (int i = 3; i >= 0; i--) v = (v << 8) | p[i];
    return v;
}
double fmu_get_f64(const unsigned char *p) { return le_get_f64(p); }

int fmu_check_built_state(const fmu_instance *inst, const unsigned char *blob,
                          const double *values, int phase, fmu_param_check check_params,
                          char *why, size_t why_size) {
    uint32_t built = fmu_get_u32(blob);
    if (built > 1 || built != (phase == FMU_STEP || phase == FMU_TERMINATED)) {
        snprintf(why, why_size, "model flag inconsistent with the phase");
        return 1;
    }
    char rule[400];
    if (built && check_params(inst, values, rule, sizeof rule)) {
        snprintf(why, why_size, "an initialised state with an invalid parameter %s", rule);
        return 1;
    }
    return 0;
}


static void put_text(unsigned char *p, const char *text, size_t size) {
    memset(p, 0, size);
    size_t len = strlen(text);
    memcpy(p, text, len < size ? len : size - 1);
}

static void encode(const fmu_instance *inst, unsigned char *b) {
    size_t size = state_bytes();
    memset(b, 0, size);
    memcpy(b + ST_MAGIC, "NFMUSTAT", 8);
    fmu_put_u32(b + ST_VERSION, STATE_VERSION);
    fmu_put_u32(b + ST_FMI_VERSION, (uint32_t)inst->fmi_version);
    put_text(b + ST_MODEL_IDENTIFIER, FMU_MODEL_IDENTIFIER, ST_TEXT);
    put_text(b + ST_TOKEN, FMU_INSTANTIATION_TOKEN, ST_TEXT);
    fmu_put_u32(b + ST_N_VARIABLES, FMU_N_VARIABLES);
    fmu_put_u32(b + ST_BLOB_SIZE, (uint32_t)model_snapshot_size());
    fmu_put_u32(b + ST_PHASE, (uint32_t)inst->phase);
    fmu_put_u32(b + ST_FAILED, (uint32_t)inst->failed);
    fmu_put_f64(b + ST_TIME, inst->time);
    fmu_put_f64(b + ST_START_TIME, inst->start_time);
    put_text(b + ST_FAILURE, inst->failure, FMU_FAILURE_SIZE);
    unsigned char *p = b + OFF_VALUES;
    for (int i = 0; i < FMU_N_VARIABLES; i++, p += 8) fmu_put_f64(p, inst->values[i]);
    for (int i = 0; i < FMU_N_VARIABLES; i++) *p++ = inst->user_set[i];
    model_save(inst, p);
    p += model_snapshot_size();
    le_put_u64(p, fnv1a64(b, (size_t)(p - b)));
}

static int text_equals(const unsigned char *p, const char *text, size_t size) {
    unsigned char expect[FMU_FAILURE_SIZE];
    put_text(expect, text, size);
    return memcmp(p, expect, size) == 0;
}

/* 0 if the bytes are a complete, uncorrupted state of this FMU that can be applied. */
static int check_bytes(const fmu_instance *inst, const unsigned char *b, size_t size, char *why,
                       size_t why_size) {
    size_t expect = state_bytes();
    if (size != expect) {
        snprintf(why, why_size, "%zu bytes where a %s state has %zu (truncated or foreign)",
                 size, FMU_MODEL_IDENTIFIER, expect);
        return 1;
    }
    if (memcmp(b + ST_MAGIC, "NFMUSTAT", 8) != 0) {
        snprintf(why, why_size, "not a serialised FMU state (bad magic)");
        return 1;
    }
    if (fmu_get_u32(b + ST_VERSION) != STATE_VERSION) {
        snprintf(why, why_size, "state format version %u; this FMU reads version %u",
                 (unsigned)fmu_get_u32(b + ST_VERSION), STATE_VERSION);
        return 1;
    }
    if (fmu_get_u32(b + ST_FMI_VERSION) != (uint32_t)inst->fmi_version) {
        snprintf(why, why_size, "state of an FMI %u instance, this is FMI %d",
                 (unsigned)fmu_get_u32(b + ST_FMI_VERSION), inst->fmi_version);
        return 1;
    }
    if (!text_equals(b + ST_MODEL_IDENTIFIER, FMU_MODEL_IDENTIFIER, ST_TEXT) ||
        !text_equals(b + ST_TOKEN, FMU_INSTANTIATION_TOKEN, ST_TEXT)) {
        snprintf(why, why_size, "state of another model or build (model identifier or "
                 "instantiation token differ)");
        return 1;
    }
    if (fmu_get_u32(b + ST_N_VARIABLES) != FMU_N_VARIABLES ||
        fmu_get_u32(b + ST_BLOB_SIZE) != model_snapshot_size()) {
        snprintf(why, why_size, "state with another variable layout");
        return 1;
    }
    if (le_get_u64(b + size - 8) != fnv1a64(b, size - 8)) {
        snprintf(why, why_size, "checksum mismatch: the state bytes are corrupted");
        return 1;
    }
    uint32_t phase = fmu_get_u32(b + ST_PHASE), failed = fmu_get_u32(b + ST_FAILED);
    if (!(phase == FMU_INSTANTIATED || phase == FMU_INITIALIZATION || phase == FMU_STEP ||
          phase == FMU_TERMINATED || phase == FMU_FAILED) ||
        failed > 1 || (failed == 1) != (phase == FMU_FAILED) ||
        b[ST_FAILURE + FMU_FAILURE_SIZE - 1] != 0 ||
        !isfinite(fmu_get_f64(b + ST_TIME)) || !isfinite(fmu_get_f64(b + ST_START_TIME))) {
        snprintf(why, why_size, "inconsistent state header (phase, failure flag or time)");
        return 1;
    }
    double values[FMU_N_VARIABLES];
    const unsigned char *flags = b + OFF_VALUES + 8u * FMU_N_VARIABLES;
    for (int i = 0; i < FMU_N_VARIABLES; i++) {
        values[i] = fmu_get_f64(b + OFF_VALUES + 8u * (unsigned)i);
        if (flags[i] > 1) {
            snprintf(why, why_size, "inconsistent flags of %s", fmu_variables[i].name);
            return 1;
        }
        if (fmu_variables[i].type != FMU_REAL &&
            !(values[i] == floor(values[i]) && fabs(values[i]) <= 2147483647.0)) {
            snprintf(why, why_size, "%s = %g is not an integer", fmu_variables[i].name, values[i]);
            return 1;
        }
    }
    return model_check(inst, flags + FMU_N_VARIABLES, values, flags, (int)phase, why, why_size);
}

static void apply(fmu_instance *inst, const unsigned char *b) {
    inst->phase = (fmu_phase)fmu_get_u32(b + ST_PHASE);
    inst->failed = (int)fmu_get_u32(b + ST_FAILED);
    inst->time = fmu_get_f64(b + ST_TIME);
    inst->start_time = fmu_get_f64(b + ST_START_TIME);
    memcpy(inst->failure, b + ST_FAILURE, sizeof inst->failure);
    const unsigned char *p = b + OFF_VALUES;
    for (int i = 0; i < FMU_N_VARIABLES; i++, p += 8) inst->values[i] = fmu_get_f64(p);
    for (int i = 0; i < FMU_N_VARIABLES; i++) inst->user_set[i] = *p++;
    model_load(inst, p);
}

static fmu_snapshot *find(fmu_instance *inst, const void *state) {
    for (fmu_snapshot *s = inst->snapshots; s; s = s->next)
        if ((const void *)s == state) return s;
    return NULL;
}

static fmu_snapshot *new_snapshot(fmu_instance *inst) {
    size_t size = state_bytes();
    fmu_snapshot *s = (fmu_snapshot *)inst->host.alloc(inst->host.ctx, sizeof *s + size);
    if (!s) return NULL;
    s->magic = SNAPSHOT_MAGIC;
    s->owner = inst;
    s->size = size;
    s->next = inst->snapshots;
    inst->snapshots = s;
    return s;
}

static fmu_status not_ours(fmu_instance *inst, const char *fn) {
    return fmu_error(inst, "%s: the FMU state is not one of this instance's (freed, foreign or "
                     "NULL); nothing done",
                     fn);
}

fmu_status fmu_get_state(fmu_instance *inst, const char *fn, void **state) {
    if (!state) return fmu_error(inst, "%s: NULL pointer for the FMU state", fn);
    fmu_snapshot *s;
    if (*state) {
        s = find(inst, *state);
        if (!s) return not_ours(inst, fn);
    } else {
        s = new_snapshot(inst);
        if (!s) return fmu_error(inst, "%s: out of memory", fn);
    }
    encode(inst, s->bytes);
    *state = s;
    return FMU_OK;
}

fmu_status fmu_set_state(fmu_instance *inst, const char *fn, void *state) {
    fmu_snapshot *s = find(inst, state);
    if (!s) return not_ours(inst, fn);
    char why[256];
    if (check_bytes(inst, s->bytes, s->size, why, sizeof why))
        return fmu_error(inst, "%s: %s; nothing done", fn, why);
    apply(inst, s->bytes);
    return FMU_OK;
}

fmu_status fmu_free_state(fmu_instance *inst, const char *fn, void **state) {
    if (!state) return fmu_error(inst, "%s: NULL pointer for the FMU state", fn);
    if (!*state) return FMU_OK;
    fmu_snapshot **link = &inst->snapshots;
    while (*link && (void *)*link != *state) link = &(*link)->next;
    if (!*link) return not_ours(inst, fn);
    fmu_snapshot *s = *link;
    *link = s->next;
    s->magic = 0;
    inst->host.release(inst->host.ctx, s);
    *state = NULL;
    return FMU_OK;
}

fmu_status fmu_state_size(fmu_instance *inst, const char *fn, void *state, size_t *size) {
    fmu_snapshot *s = find(inst, state);
    if (!s) return not_ours(inst, fn);
    if (!size) return fmu_error(inst, "%s: NULL pointer for the size", fn);
    *size = s->size;
    return FMU_OK;
}

fmu_status fmu_serialize(fmu_instance *inst, const char *fn, void *state, unsigned char *bytes,
                         size_t size) {
    fmu_snapshot *s = find(inst, state);
    if (!s) return not_ours(inst, fn);
    if (!bytes) return fmu_error(inst, "%s: NULL byte buffer", fn);
    if (size < s->size)
        return fmu_error(inst, "%s: buffer of %zu bytes, the state needs %zu", fn, size, s->size);
    memcpy(bytes, s->bytes, s->size);
    return FMU_OK;
}

fmu_status fmu_deserialize(fmu_instance *inst, const char *fn, const unsigned char *bytes,
                           size_t size, void **state) {
    if (!state) return fmu_error(inst, "%s: NULL pointer for the FMU state", fn);
    if (!bytes) return fmu_error(inst, "%s: NULL byte buffer", fn);
    char why[256];
    if (check_bytes(inst, bytes, size, why, sizeof why))
        return fmu_error(inst, "%s: %s; nothing done", fn, why);
    fmu_snapshot *s = *state ? find(inst, *state) : NULL;
    if (!s) s = new_snapshot(inst);
    if (!s) return fmu_error(inst, "%s: out of memory", fn);
    memcpy(s->bytes, bytes, size);
    *state = s;
    return FMU_OK;
}
