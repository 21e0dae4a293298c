/* LinearController: the model hooks of fmu_base.h for any discrete linear controller
 * (docs/design.md §9.2, §10.5).
 *
 * x_(k+1) = A x_k + B u_k, F_k = sat(C x_k + D u_k), the zero-order-hold realisation at the
 * design step h_d of fmu_carbody.control.LinearController.discrete, run as a sampled
 * controller with the timing of the SkyhookController (controller_fmu.c): doStep from t_k
 * computes F_k from the inputs u_k set before it and the state x_k, then advances the state;
 * the outputs read at t_(k+1) are F_k, held. So the outputs have no direct feedthrough, even
 * when D != 0, and every master couples the FMU alike. In initialisation mode and after
 * exit-initialisation (x_0 = 0) the outputs are sat(D u) of the inputs set then.
 *
 * The matrices, h_d and F_max are read from resources/controller.bin (written at build time
 * from ctrl.json; little-endian "LINCTRL1", version 1, n, m, p, h_d, F_max, A, B, C, D row
 * by row, FNV-1a 64 of all before it). Its dimensions must be those this binary was built
 * for (LC_N_STATES, LC_N_INPUTS of fmu_variables.h, p = 2): the file is read at
 * instantiation and reset, and a missing or damaged file makes exit-initialisation an Error.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "byte_codec.h"
#include "fmu_base.h"
#include "native_fp.h"

#define LC_FILE "controller.bin"
#define LC_NX LC_N_STATES
#define LC_NU LC_N_INPUTS
#define LC_NY 2
/* Arrays of at least one element (a static law has no states). */
#define LC_NX1 (LC_NX > 0 ? LC_NX : 1)
/* A communication step within this fraction of h_d is the design step (libcosim's integer
 * nanoseconds, fmpy's sums; the tolerance of SampledController). */
#define LC_STEP_TOLERANCE 1e-6
#define LC_HEAD 56
#define LC_COUNT (LC_NX * LC_NX + LC_NX * LC_NU + LC_NY * LC_NX + LC_NY * LC_NU)

#define LC_STATIC_ASSERT(name, cond) typedef char lc_assert_##name[(cond) ? 1 : -1]
/* Variables: the inputs in B's column order, then actuator.force[1], actuator.force[2]. */
LC_STATIC_ASSERT(layout, FMU_N_VARIABLES == LC_NU + 2 && LC_NU >= 1 &&
                             VR_ACTUATOR_FORCE_1 == LC_NU && VR_ACTUATOR_FORCE_2 == LC_NU + 1);

typedef struct {
    uint32_t built;
    double x[LC_NX1];    /* x_k */
    double force[LC_NY]; /* the held outputs */
    /* from resources/controller.bin */
    int loaded;
    char problem[600];
    double step, limit;
    double A[LC_NX1 * LC_NX1], B[LC_NX1 * LC_NU], C[LC_NY * LC_NX1], D[LC_NY * LC_NU];
} linear_data;

size_t model_data_size(void) { return sizeof(linear_data); }
/* The model blob of the FMU state (docs/design.md §7.5): the built flag (u32), the held
 * forces (LC_NY f64), the controller state (LC_NX f64). */
#define BLOB_BUILT 0u
#define BLOB_FORCE 4u
#define BLOB_X (BLOB_FORCE + 8u * LC_NY)
#define BLOB_BYTES (BLOB_X + 8u * LC_NX)
size_t model_snapshot_size(void) { return BLOB_BYTES; }

static linear_data *data(fmu_instance *inst) { return (linear_data *)inst->model; }

/* ------------------------------------------------------------------ the resource */
static int parse(const unsigned char *buf, linear_data *d, const char *path) {
    uint64_t n = le_get_u64(buf + 16), m = le_get_u64(buf + 24), p = le_get_u64(buf + 32);
    if (n != LC_NX || m != LC_NU || p != LC_NY) {
        snprintf(d->problem, sizeof d->problem,
                 "%.400s holds a controller of %llu states, %llu inputs, %llu outputs; this FMU was "
                 "built for %d, %d, %d",
                 path, (unsigned long long)n, (unsigned long long)m, (unsigned long long)p,
                 LC_NX, LC_NU, LC_NY);
        return 1;
    }
    d->step = le_get_f64(buf + 40);
    d->limit = le_get_f64(buf + 48);
    if (!(isfinite(d->step) && d->step > 0.0) || !(d->limit > 0.0)) {
        snprintf(d->problem, sizeof d->problem,
                 "%.400s: step %.17g s must be positive and finite, force limit %.17g N > 0", path,
                 d->step, d->limit);
        return 1;
    }
    const unsigned char *q = buf + LC_HEAD;
    double *dest[4] = {d->A, d->B, d->C, d->D};
    int count[4] = {LC_NX * LC_NX, LC_NX * LC_NU, LC_NY * LC_NX, LC_NY * LC_NU};
    for (int k = 0; k < 4; k++) {
        for (int i = 0; i < count[k]; i++, q += 8) {
            dest[k][i] = le_get_f64(q);
            if (!isfinite(dest[k][i])) {
                snprintf(d->problem, sizeof d->problem, "%.400s: non-finite entry %d of matrix %c",
                         path, i, "ABCD"[k]);
                return 1;
            }
        }
    }
    return 0;
}

/* Read the resource into d: 0, or 1 with d->problem. */
static int read_resource(fmu_instance *inst, linear_data *d) {
    if (!inst->resources) {
        snprintf(d->problem, sizeof d->problem,
                 "the master gave no resource location: the controller's matrices are in "
                 "resources/" LC_FILE);
        return 1;
    }
    char path[4200];
    snprintf(path, sizeof path, "%s%s", inst->resources, LC_FILE);
    size_t total = LC_HEAD + 8u * LC_COUNT + 8u;
    unsigned char *buf = (unsigned char *)inst->host.alloc(inst->host.ctx, total);
    if (!buf) {
        snprintf(d->problem, sizeof d->problem, "out of memory reading %.400s", path);
        return 1;
    }
    FILE *f = fopen(path, "rb");
    size_t got = f ? fread(buf, 1, total, f) : 0;
    unsigned char extra;
    int longer = f ? fread(&extra, 1, 1, f) == 1 : 0;
    if (f) fclose(f);
    int bad = 1;
    if (!f)
        snprintf(d->problem, sizeof d->problem, "cannot open %.400s", path);
    else if (got < LC_HEAD || memcmp(buf, "LINCTRL1", 8) != 0 || le_get_u64(buf + 8) != 1u)
        snprintf(d->problem, sizeof d->problem,
                 "%.400s is not a linear-controller file of this FMU (bad header)", path);
    else if (le_get_u64(buf + 16) != LC_NX || le_get_u64(buf + 24) != LC_NU ||
             le_get_u64(buf + 32) != LC_NY)
        bad = parse(buf, d, path); /* reports the dimensions */
    else if (got != total || longer)
        snprintf(d->problem, sizeof d->problem, "%.400s: truncated or too long", path);
    else if (le_get_u64(buf + total - 8) != fnv1a64(buf, total - 8))
        snprintf(d->problem, sizeof d->problem, "%.400s: checksum mismatch (damaged)", path);
    else
        bad = parse(buf, d, path);
    inst->host.release(inst->host.ctx, buf);
    return bad;
}

/* controller.bin is read here, at instantiation and reset alike, and a bad one is reported by
 * exit-initialisation (docs/design.md §9.2): model_instantiate keeps nothing (its default). */
void model_init(fmu_instance *inst) {
    linear_data *d = data(inst);
    memset(d, 0, sizeof *d);
    d->loaded = !read_resource(inst, d);
}

/* ------------------------------------------------------------------ the law */
/* F = sat(C x + D u) as SampledController: sums in index order, then Python's
 * min(max(f, -lim), lim). */
static void law(const linear_data *d, const double *x, const double *u, double *force) {
    for (int i = 0; i < LC_NY; i++) {
        double f = 0.0;
        for (int j = 0; j < LC_NX; j++) f += d->C[i * LC_NX + j] * x[j];
        for (int j = 0; j < LC_NU; j++) f += d->D[i * LC_NU + j] * u[j];
        double lim = d->limit, g = -lim > f ? -lim : f;
        force[i] = lim < g ? lim : g;
    }
}

/* x = A x + B u (into a copy: every row uses the old state). */
static void advance(linear_data *d, const double *u) {
    double next[LC_NX1];
    for (int i = 0; i < LC_NX; i++) {
        double s = 0.0;
        for (int j = 0; j < LC_NX; j++) s += d->A[i * LC_NX + j] * d->x[j];
        for (int j = 0; j < LC_NU; j++) s += d->B[i * LC_NU + j] * u[j];
        next[i] = s;
    }
    for (int i = 0; i < LC_NX; i++) d->x[i] = next[i];
}

static int non_finite_input(const double *v, char *buf, size_t size) {
    for (int j = 0; j < LC_NU; j++) {
        if (!isfinite(v[j])) {
            snprintf(buf, size, "%s = %g", fmu_variables[j].name, v[j]);
            return 1;
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ hooks */
fmu_status model_exit_initialization(fmu_instance *inst) {
    linear_data *d = data(inst);
    char why[300];
    if (!d->loaded) {
        snprintf(inst->failure, sizeof inst->failure, "%.500s", d->problem);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    if (non_finite_input(inst->values, why, sizeof why)) {
        snprintf(inst->failure, sizeof inst->failure, "initial inputs must be finite: %s", why);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    memset(d->x, 0, sizeof d->x);
    law(d, d->x, inst->values, d->force);
    d->built = 1;
    return FMU_OK;
}

fmu_status model_do_step(fmu_instance *inst, double t, double h) {
    linear_data *d = data(inst);
    if (!(fabs(h - d->step) <= LC_STEP_TOLERANCE * d->step)) {
        fmu_log(inst, FMU_DISCARD,
                "DoStep at t = %.17g s refused, state unchanged: communication step size h = "
                "%.17g s is not the controller's design step %.17g s (its discrete realisation "
                "is the zero-order hold at that step; rebuild it at the master's step: "
                "fmu-carbody control design --step)",
                t, h, d->step);
        return FMU_DISCARD;
    }
    char bad[100];
    if (non_finite_input(inst->values, bad, sizeof bad)) {
        fmu_log(inst, FMU_DISCARD,
                "DoStep at t = %.17g s refused, state unchanged: non-finite input %s", t, bad);
        return FMU_DISCARD;
    }
    law(d, d->x, inst->values, d->force);
    advance(d, inst->values);
    return FMU_OK;
}

int model_get(fmu_instance *inst, unsigned vr, double *value) {
    if (vr != VR_ACTUATOR_FORCE_1 && vr != VR_ACTUATOR_FORCE_2) return 0;
    linear_data *d = data(inst);
    int j = (int)(vr - VR_ACTUATOR_FORCE_1);
    if (inst->phase == FMU_INITIALIZATION) {
        double x0[LC_NX1] = {0.0}, force[LC_NY] = {0.0, 0.0};
        if (d->loaded) law(d, x0, inst->values, force);
        *value = force[j];
    } else {
        *value = d->built ? d->force[j] : 0.0;
    }
    return 1;
}

/* model_values_changed and the derivative hooks: the defaults (model_defaults.c), those of a
 * sampled controller. */

/* ------------------------------------------------------------------ FMU state */
static int no_parameters(const fmu_instance *inst, const double *values, char *why,
                         size_t size) {
    /* the law is the resource's: nothing to check */
    (void)inst, (void)values, (void)why, (void)size;
    return 0;
}

void model_save(const fmu_instance *inst, unsigned char *blob) {
    const linear_data *d = (const linear_data *)inst->model;
    fmu_put_u32(blob + BLOB_BUILT, d->built);
    for (int i = 0; i < LC_NY; i++) fmu_put_f64(blob + BLOB_FORCE + 8 * i, d->force[i]);
    for (int i = 0; i < LC_NX; i++) fmu_put_f64(blob + BLOB_X + 8 * i, d->x[i]);
}

int model_check(const fmu_instance *inst, const unsigned char *blob, const double *values,
                const unsigned char *user_set, int phase, char *why, size_t why_size) {
    (void)user_set;
    const linear_data *d = (const linear_data *)inst->model;
    if (fmu_check_built_state(inst, blob, values, phase, no_parameters, why, why_size)) return 1;
    if (fmu_get_u32(blob + BLOB_BUILT) && !d->loaded) {
        snprintf(why, why_size,
                 "an initialised state, but this instance has no controller: %.300s", d->problem);
        return 1;
    }
    for (int i = 0; i < LC_NY + LC_NX; i++) {
        if (!isfinite(fmu_get_f64(blob + BLOB_FORCE + 8 * i))) {
            snprintf(why, why_size, "non-finite %s", i < LC_NY ? "held force" : "state");
            return 1;
        }
    }
    return 0;
}

void model_load(fmu_instance *inst, const unsigned char *blob) {
    linear_data *d = data(inst);
    d->built = fmu_get_u32(blob + BLOB_BUILT);
    for (int i = 0; i < LC_NY; i++) d->force[i] = fmu_get_f64(blob + BLOB_FORCE + 8 * i);
    for (int i = 0; i < LC_NX; i++) d->x[i] = fmu_get_f64(blob + BLOB_X + 8 * i);
}
