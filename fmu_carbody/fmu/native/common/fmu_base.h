/* The FMI-version-independent part of a native FMU (docs/design.md §7.4).
 *
 * fmi2.c and fmi3.c are thin layers over this file; a model (e.g. carbody_fmu.c) supplies
 * the model_* hooks below. The variable table comes from the generated fmu_variables.h,
 * written at build time from the Python interface tables, so the variable list has one
 * source. Value references are the indices into that table. Nothing here is global: every
 * call works on the caller's fmu_instance.
 */
#ifndef NATIVE_FMU_BASE_H
#define NATIVE_FMU_BASE_H

#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

typedef enum { FMU_OK, FMU_WARNING, FMU_DISCARD, FMU_ERROR, FMU_FATAL } fmu_status;
typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN } fmu_type;
/* FMU_CALCULATED_PARAMETER: fixed, computed from the parameters by model_get, not settable. */
typedef enum {
    FMU_PARAMETER,
    FMU_CALCULATED_PARAMETER,
    FMU_INPUT,
    FMU_OUTPUT,
    FMU_LOCAL
} fmu_causality;

typedef struct {
    const char *name;
    fmu_type type;
    fmu_causality causality;
    double start;
} fmu_variable;

#include "fmu_variables.h" /* generated: FMU_N_VARIABLES, FMU_VARIABLE_TABLE, VR_* */

extern const fmu_variable fmu_variables[FMU_N_VARIABLES];

/* Phases of the co-simulation state machine, as bits for "allowed in" masks. FAILED is the
 * FMI error state: entered when exit-initialisation rejects the parameters. */
typedef enum {
    FMU_INSTANTIATED = 1,
    FMU_INITIALIZATION = 2,
    FMU_STEP = 4,
    FMU_TERMINATED = 8,
    FMU_FAILED = 16
} fmu_phase;
#define FMU_ANY_PHASE 31u

/* Log categories (modelDescription LogCategories). */
enum { FMU_LOG_EVENTS = 1, FMU_LOG_WARNING = 2, FMU_LOG_DISCARD = 4, FMU_LOG_ERROR = 8 };
#define FMU_LOG_ALL 15u
#define FMU_N_LOG_CATEGORIES 4
extern const char *const fmu_log_category_names[FMU_N_LOG_CATEGORIES];

#define FMU_FAILURE_SIZE 512

typedef struct fmu_instance fmu_instance;
typedef struct fmu_snapshot fmu_snapshot;

/* Host services, filled in by the FMI layer. */
typedef struct {
    /* size bytes or NULL; not necessarily zeroed (an FMI 2 host's allocateMemory may act like
     * malloc): whoever allocates initialises every field (docs/design.md §7.4). */
    void *(*alloc)(void *ctx, size_t size);
    void (*release)(void *ctx, void *p);
    void (*message)(void *ctx, const char *instance_name, fmu_status status,
                    const char *category, const char *message);
    void *ctx;
} fmu_host;

struct fmu_instance {
    int fmi_version;
    char *name;
    fmu_host host;
    unsigned log_categories;
    fmu_phase phase;
    double time, start_time;
    int failed; /* exit-initialisation rejected the parameters (status.terminated) */
    char failure[FMU_FAILURE_SIZE];
    double values[FMU_N_VARIABLES];
    unsigned char user_set[FMU_N_VARIABLES];
    fmu_snapshot *snapshots; /* FMU states handed out by this instance */
    void *model;             /* model_data_size() bytes owned by the model hooks */
    /* The FMU's resources/ directory as a file-system path ending in a separator, or NULL
     * when the master gave none (fmi2: fmuResourceLocation as a file URI; fmi3: resourcePath). */
    char *resources;
    /* The stop time the master announced (fmi2SetupExperiment, fmi3EnterInitializationMode). */
    int stop_time_defined;
    double stop_time;
};

/* ------------------------------------------------------------------ hooks of the model */
/* model_do_step is required; every other hook is optional: a model defines those it uses,
 * its spec lists them (NativeFmuSpec.hooks: FMU_HAS_<HOOK> in fmu_variables.h) and the
 * others take the defaults of model_defaults.c, named after each declaration below. */
/* Default 0: no model memory (inst->model is NULL). */
size_t model_data_size(void);
/* Once at instantiation, before model_init (inst->resources is set, the model's memory is
 * uninitialised): load what the instance keeps for its life, e.g. data in resources/. 0, or 1
 * with why (the instance is then not created: Error at instantiation). Default 0. */
int model_instantiate(fmu_instance *inst, char *why, size_t why_size);
/* A clean model at instantiation and reset (parameters and inputs are in inst->values). At
 * instantiation the model's memory is uninitialised: set every field the model reads.
 * Default: nothing. */
void model_init(fmu_instance *inst);
/* Release what the model allocated (through inst->host) before a reset and at free.
 * Default: nothing. */
void model_free(fmu_instance *inst);
/* Validate the parameters and build the model; on failure log and return FMU_ERROR.
 * Default FMU_OK. */
fmu_status model_exit_initialization(fmu_instance *inst);
/* Required. One communication step; FMU_DISCARD leaves the model untouched. */
fmu_status model_do_step(fmu_instance *inst, double t, double h);
/* Value of an output or a derived variable: 1 if the model supplies *value, else 0 (the
 * stored value is read). Default 0. */
int model_get(fmu_instance *inst, unsigned vr, double *value);
/* After an fmi*Set* call that changed inputs and/or parameters. Default: nothing (no
 * feedthrough: outputs change in doStep). */
void model_values_changed(fmu_instance *inst, int inputs, int parameters);
/* fmi2SetRealInputDerivatives for one (valid Real input) variable. Default Error; required
 * when canInterpolateInputs. */
fmu_status model_set_input_derivative(fmu_instance *inst, unsigned vr, int order,
                                      double value);
/* fmi2GetRealOutputDerivatives / fmi3GetOutputDerivatives for one Real output and an order
 * in 1..FMU_MAX_OUTPUT_DERIVATIVE_ORDER (checked by the caller). Default Error; required
 * when maxOutputDerivativeOrder > 0. */
fmu_status model_get_output_derivative(fmu_instance *inst, unsigned vr, int order,
                                       double *value);
/* FMU state: the model's dynamic part as a fixed-size little-endian blob. The four hooks
 * go together (FMU_HAS_MODEL_STATE); default a blob of 0 bytes, always accepted. */
size_t model_snapshot_size(void);
void model_save(const fmu_instance *inst, unsigned char *blob);
/* 0 if blob (with the snapshot's values and phase) may be applied, else 1 with a reason. */
int model_check(const fmu_instance *inst, const unsigned char *blob, const double *values,
                const unsigned char *user_set, int phase, char *why, size_t why_size);
/* Apply a checked blob after inst->values and the phase have been restored (cannot fail). */
void model_load(fmu_instance *inst, const unsigned char *blob);

/* ------------------------------------------------------------------ for the FMI layers */
/* resources: the resources/ directory as a path ending in a separator, or NULL. NULL when out
 * of memory or when the registry of live instances is full (logged through host->message
 * with name as the instance name). */
fmu_instance *fmu_create(int fmi_version, const char *name, const fmu_host *host,
                         int logging_on, const char *resources);
void fmu_destroy(fmu_instance *inst);
/* Is inst a live instance of this binary? Looked up by address in the registry of live
 * instances, never dereferenced: NULL, freed, foreign and made-up pointers give 0. */
int fmu_valid(const void *inst);

void fmu_log(fmu_instance *inst, fmu_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
/* Log an error and return FMU_ERROR. */
fmu_status fmu_error(fmu_instance *inst, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* 1 if inst->phase is in the mask, else log "fn not allowed in phase" and return 0. */
int fmu_allowed(fmu_instance *inst, const char *fn, unsigned mask);
const char *fmu_phase_name(fmu_phase phase);

fmu_status fmu_set_debug_logging(fmu_instance *inst, int on, size_t n, const char *const *cats);
fmu_status fmu_enter_initialization(fmu_instance *inst, const char *fn, double start_time);
fmu_status fmu_exit_initialization(fmu_instance *inst, const char *fn);
fmu_status fmu_terminate(fmu_instance *inst, const char *fn);
fmu_status fmu_reset(fmu_instance *inst, const char *fn);
fmu_status fmu_do_step(fmu_instance *inst, const char *fn, double t, double h);

/* Checks of a get/set call (all value references first, so a call is never half-applied). */
fmu_status fmu_check_get(fmu_instance *inst, const char *fn, fmu_type type, const uint32_t *vr,
                         size_t n, const void *values);
fmu_status fmu_check_set(fmu_instance *inst, const char *fn, fmu_type type, const uint32_t *vr,
                         size_t n, const void *values);
double fmu_get(fmu_instance *inst, uint32_t vr);
/* Store one value (after fmu_check_set); call fmu_set_done once after the loop. */
void fmu_set(fmu_instance *inst, uint32_t vr, double value, int *inputs, int *parameters);
void fmu_set_done(fmu_instance *inst, int inputs, int parameters);
fmu_status fmu_set_input_derivatives(fmu_instance *inst, const char *fn, const uint32_t *vr,
                                     size_t n, const int *order, const double *value);
fmu_status fmu_get_output_derivatives(fmu_instance *inst, const char *fn, const uint32_t *vr,
                                      size_t n, const int *order, double *value);
/* Record the stop time the master announced. */
void fmu_set_stop_time(fmu_instance *inst, int defined, double stop_time);

/* FMU state (same semantics in FMI 2 and 3). */
fmu_status fmu_get_state(fmu_instance *inst, const char *fn, void **state);
fmu_status fmu_set_state(fmu_instance *inst, const char *fn, void *state);
fmu_status fmu_free_state(fmu_instance *inst, const char *fn, void **state);
fmu_status fmu_state_size(fmu_instance *inst, const char *fn, void *state, size_t *size);
fmu_status fmu_serialize(fmu_instance *inst, const char *fn, void *state, unsigned char *bytes,
                         size_t size);
fmu_status fmu_deserialize(fmu_instance *inst, const char *fn, const unsigned char *bytes,
                           size_t size, void **state);

/* Little-endian encoding of the serialised state (portable between platforms). */
void fmu_put_u32(unsigned char *p, uint32_t v);
void fmu_put_f64(unsigned char *p, double v);
uint32_t fmu_get_u32(const unsigned char *p);
double fmu_get_f64(const unsigned char *p);

/* For a model blob that starts with a "built" flag (u32, 1 once initialised): 0 when the flag
 * agrees with the phase and, for a built state, the parameters pass check_params (a model's
 * rules on the restored values, for inst: returns nonzero and writes the parameter and its
 * rule into its buffer); else 1 with the reason in why. The one check of a restored built
 * state every model shares (docs/design.md §7.5). */
typedef int (*fmu_param_check)(const fmu_instance *inst, const double *values, char *rule,
                               size_t size);
int fmu_check_built_state(const fmu_instance *inst, const unsigned char *blob,
                          const double *values, int phase, fmu_param_check check_params,
                          char *why, size_t why_size);

#endif
