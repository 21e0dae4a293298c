/* CarbodyVertical: the model hooks of fmu_base.h on the model core (docs/design.md §7.2, §7.4).
 *
 * Semantics as the pythonfmu slave (docs/design.md §6): parameters are fixed after
 * exit-initialisation; the state starts at rest in static equilibrium with the inputs set
 * by then; over a step the track is the ramp z + dz (t - t_k) and the forces are held;
 * outputs after doStep are y = C x + D u at the end of the ramp, and once the master sets an
 * input they are re-evaluated with the inputs as set. With track.estimate_slope the slope
 * over a step is that of the parabola through the track.z of the last two successful steps and
 * z_k (docs/design.md §6.2), computed in the slave's order of operations.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "byte_codec.h"
#include "carbody_model.h"
#include "fmu_base.h"
#include "native_fp.h"

/* The generated variable table must have the layout this file relies on. */
#define CV_STATIC_ASSERT(name, cond) typedef char cv_assert_##name[(cond) ? 1 : -1]
CV_STATIC_ASSERT(frequencies, VR_FLEX_FREQUENCY_4 - VR_FLEX_FREQUENCY_1 == 3);
CV_STATIC_ASSERT(ratios, VR_FLEX_DAMPING_RATIO_4 - VR_FLEX_DAMPING_RATIO_1 == 3);
CV_STATIC_ASSERT(sensors, VR_SENSOR_X_3 - VR_SENSOR_X_1 == 2 &&
                              VR_SENSOR_FRACTION_3 - VR_SENSOR_FRACTION_1 == 2);
CV_STATIC_ASSERT(inputs, VR_ACTUATOR_FORCE_2 - VR_TRACK_Z_1 == CV_N_INPUTS - 1 &&
                             VR_TRACK_DZ_1 - VR_TRACK_Z_1 == CV_N_TRACK);
CV_STATIC_ASSERT(outputs, VR_SECONDARY_VELOCITY_2 - VR_CARBODY_ACC_CENTRE == CV_N_OUTPUTS - 1 &&
                              CV_Y_COUNT == CV_N_OUTPUTS);

/* Samples kept for the slope estimate: those of the last two successful steps. */
#define CV_HISTORY 2

typedef struct {
    /* dynamic state (the FMU state blob) */
    uint32_t built;        /* initialised: the model of the parameters is in 'model' */
    uint32_t have_last_z;  /* last_z holds the track of the previous step */
    uint32_t slope_seen;   /* some step had a non-zero track.dz */
    uint32_t warned_slope; /* the zero-slope warning was given */
    uint32_t n_history;    /* samples in hist_t/hist_z (estimate mode), oldest first */
    double x[CV_MAX_STATES];
    double u_eff[CV_N_INPUTS]; /* input vector the outputs are evaluated with */
    double last_z[CV_N_TRACK];
    double hist_t[CV_HISTORY], hist_z[CV_HISTORY][CV_N_TRACK];
    double slope[CV_N_TRACK]; /* the estimated slope of the last step (estimate mode) */
    /* derived data, rebuilt on demand */
    int model_ready; /* 'model' holds the model of model.params */
    int init_valid;  /* initialisation-mode equilibrium is up to date */
    int init_ok;
    double x_init[CV_MAX_STATES];
    cv_model model;
    /* kept for the instance's life (model_instantiate): a carbody build's description */
    int has_carbody;
    cv_carbody carbody;
} carbody_data;

/* The model blob of the FMU state (docs/design.md §7.5), little-endian: byte offsets of the
 * five u32 flags, then the f64 arrays. */
#define BLOB_BUILT 0
#define BLOB_HAVE_LAST_Z 4
#define BLOB_SLOPE_SEEN 8
#define BLOB_WARNED_SLOPE 12
#define BLOB_N_HISTORY 16
#define BLOB_X 20                                          /* x[CV_MAX_STATES] */
#define BLOB_U_EFF (BLOB_X + 8 * CV_MAX_STATES)            /* u_eff[CV_N_INPUTS] */
#define BLOB_LAST_Z (BLOB_U_EFF + 8 * CV_N_INPUTS)         /* last_z[CV_N_TRACK] */
#define BLOB_HIST_T (BLOB_LAST_Z + 8 * CV_N_TRACK)         /* hist_t[CV_HISTORY] */
#define BLOB_HIST_Z (BLOB_HIST_T + 8 * CV_HISTORY)         /* hist_z[CV_HISTORY][CV_N_TRACK] */
#define BLOB_SLOPE (BLOB_HIST_Z + 8 * CV_HISTORY * CV_N_TRACK) /* slope[CV_N_TRACK] */
#define BLOB_BYTES (BLOB_SLOPE + 8 * CV_N_TRACK)

size_t model_data_size(void) { return sizeof(carbody_data); }
size_t model_snapshot_size(void) { return BLOB_BYTES; }

static carbody_data *data(fmu_instance *inst) { return (carbody_data *)inst->model; }

static int estimating(const double *values) { return values[VR_TRACK_ESTIMATE_SLOPE] != 0.0; }

static const cv_carbody *carbody_of(const fmu_instance *inst) {
    const carbody_data *d = (const carbody_data *)inst->model;
    return d->has_carbody ? &d->carbody : NULL;
}

/* The carbody length: the parameter, or a carbody build's description (docs/design.md §7.2). */
static double carbody_length(const fmu_instance *inst) {
    const cv_carbody *cb = carbody_of(inst);
    return cb ? cb->length : inst->values[VR_CARBODY_LENGTH];
}

/* The calculated parameter sensor.x[i + 1] = sensor.fraction[i + 1] carbody.length [m], the
 * product the model core places the sensor at (docs/design.md §6.1). */
static double sensor_position(const fmu_instance *inst, int i) {
    return inst->values[VR_SENSOR_FRACTION_1 + i] * carbody_length(inst);
}

/* A carbody build's calculated parameters, read from its description: 1 with *value, else 0. */
static int carbody_value(const cv_carbody *cb, unsigned vr, double *value) {
    if (!cb) return 0;
    if (vr == VR_CARBODY_MASS) *value = cb->mass;
    else if (vr == VR_CARBODY_PITCH_INERTIA) *value = cb->pitch_inertia;
    else if (vr == VR_CARBODY_LENGTH) *value = cb->length;
    else if (vr == VR_BOGIE_HALF_SPACING) *value = (cb->suspension[1] - cb->suspension[0]) / 2.0;
    else if (vr == VR_FLEX_N_MODES) *value = cb->n_modes;
    else if (vr >= VR_FLEX_FREQUENCY_1 && vr <= VR_FLEX_FREQUENCY_4) {
        int i = (int)(vr - VR_FLEX_FREQUENCY_1);
        *value = i < cb->n_modes ? cb->frequency[i] : 0.0; /* 0: no such mode */
    } else if (vr >= VR_FLEX_DAMPING_RATIO_1 && vr <= VR_FLEX_DAMPING_RATIO_4) {
        int i = (int)(vr - VR_FLEX_DAMPING_RATIO_1);
        *value = i < cb->n_modes ? cb->damping_ratio[i] : 0.0;
    } else
        return 0;
    return 1;
}

static void params_from_values(const double *v, const cv_carbody *cb, cv_params *p) {
    memset(p, 0, sizeof *p);
#define CV_COPY(id, field, vr, rule) p->field = v[vr];
    CV_SCALAR_PARAMETERS(CV_COPY)
#undef CV_COPY
    for (int i = 0; i < CV_N_SENSORS; i++) p->sensor_fraction[i] = v[VR_SENSOR_FRACTION_1 + i];
    if (cb) { /* the description's rigid body and modes replace the parameters' (with_carbody) */
        cv_use_carbody(p, cb);
        return;
    }
    double n = v[VR_FLEX_N_MODES]; /* an integer (fmi*SetInt*, checked state) */
    p->n_modes = n >= -1.0 && n <= CV_BEAM_MAX_MODES + 1 ? (int)n : -1;
    for (int i = 0; i < CV_BEAM_MAX_MODES; i++) {
        p->frequency[i] = v[VR_FLEX_FREQUENCY_1 + i];
        p->damping_ratio[i] = v[VR_FLEX_DAMPING_RATIO_1 + i];
    }
}

static unsigned issue_vr(const cv_issue *issue) {
    switch (issue->id) {
        case CV_P_N_MODES: return VR_FLEX_N_MODES;
        case CV_P_FREQUENCY: return VR_FLEX_FREQUENCY_1 + (unsigned)issue->index;
        case CV_P_DAMPING_RATIO: return VR_FLEX_DAMPING_RATIO_1 + (unsigned)issue->index;
        case CV_P_SENSOR_FRACTION: return VR_SENSOR_FRACTION_1 + (unsigned)issue->index;
#define CV_ISSUE_VR(id, field, vr, rule) \
    case CV_P_##id: return vr;
        CV_SCALAR_PARAMETERS(CV_ISSUE_VR)
#undef CV_ISSUE_VR
    }
    return VR_CARBODY_MASS; /* not reached: every id is a case */
}

/* Bit-for-bit equal parameters (memcmp: -0.0 differs from 0.0, as the step cache needs). */
static int same_params(const cv_params *a, const cv_params *b) {
    if (a->n_modes != b->n_modes || a->carbody != b->carbody) return 0;
#define CV_SAME(id, field, vr, rule) \
    if (memcmp(&a->field, &b->field, sizeof(double)) != 0) return 0;
    CV_SCALAR_PARAMETERS(CV_SAME)
#undef CV_SAME
    return memcmp(a->frequency, b->frequency, sizeof a->frequency) == 0 &&
           memcmp(a->damping_ratio, b->damping_ratio, sizeof a->damping_ratio) == 0 &&
           memcmp(a->sensor_fraction, b->sensor_fraction, sizeof a->sensor_fraction) == 0;
}

/* Build d->model for p unless it already holds it (the step cache then stays valid). */
static void ensure_model(carbody_data *d, const cv_params *p) {
    if (d->model_ready && same_params(&d->model.params, p)) return;
    d->model_ready = cv_build(&d->model, p) == 0;
}

#ifdef CV_CARBODY_RESOURCE
/* The bytes of resources/CV_CARBODY_RESOURCE (host memory, *size) or NULL with why. */
static unsigned char *read_resource(fmu_instance *inst, size_t *size, char *why, size_t n) {
    char path[4200];
    if (!inst->resources) {
        snprintf(why, n, "this FMU carries its carbody in resources/" CV_CARBODY_RESOURCE
                         ", but the master gave no resource location");
        return NULL;
    }
    snprintf(path, sizeof path, "%s%s", inst->resources, CV_CARBODY_RESOURCE);
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(why, n, "cannot open the carbody description %s", path);
        return NULL;
    }
    size_t cap = 64 + 8 * (6 + 3 * CV_MAX_MODES + CV_MAX_STATIONS * (1 + CV_MAX_MODES) +
                           4 * CV_MAX_EQUIPMENT);
    unsigned char *buf = (unsigned char *)inst->host.alloc(inst->host.ctx, cap + 1);
    if (!buf) {
        fclose(f);
        snprintf(why, n, "out of memory reading %s", path);
        return NULL;
    }
    *size = fread(buf, 1, cap + 1, f);
    fclose(f);
    if (*size > cap) {
        inst->host.release(inst->host.ctx, buf);
        snprintf(why, n, "carbody description %s: larger than any this FMU takes", path);
        return NULL;
    }
    return buf;
}
#endif

/* A carbody build reads and checks its description once (docs/design.md §7.2): the file must
 * be the one the build wrote (its FNV-1a 64 is compiled in), so a replaced or damaged
 * resources/ is an Error at instantiation, never a different vehicle under the same token. */
int model_instantiate(fmu_instance *inst, char *why, size_t why_size) {
    carbody_data *d = data(inst);
    d->has_carbody = 0;
#ifdef CV_CARBODY_RESOURCE
    size_t size = 0;
    unsigned char *bytes = read_resource(inst, &size, why, why_size);
    if (!bytes) return 1;
    int rc = 0;
    char problem[300];
    if (size < 8 || le_get_u64(bytes + size - 8) != CV_CARBODY_CHECKSUM) {
        snprintf(why, why_size,
                 "resources/" CV_CARBODY_RESOURCE " is not the carbody description this FMU "
                 "was built with (checksum differs): rebuild the FMU with fmu-carbody build "
                 "--carbody FILE");
        rc = 1;
    } else if (cv_parse_carbody(bytes, size, &d->carbody, problem, sizeof problem)) {
        snprintf(why, why_size, "resources/" CV_CARBODY_RESOURCE ": %s", problem);
        rc = 1;
    }
    inst->host.release(inst->host.ctx, bytes);
    if (rc) return 1;
    d->has_carbody = 1;
#else
    (void)why, (void)why_size;
#endif
    return 0;
}

/* Every field the model reads (the memory is not zeroed, docs/design.md §7.4). */
void model_init(fmu_instance *inst) {
    carbody_data *d = data(inst);
    d->built = d->have_last_z = d->slope_seen = d->warned_slope = d->n_history = 0;
    memset(d->x, 0, sizeof d->x);
    memset(d->u_eff, 0, sizeof d->u_eff);
    memset(d->last_z, 0, sizeof d->last_z);
    memset(d->hist_t, 0, sizeof d->hist_t);
    memset(d->hist_z, 0, sizeof d->hist_z);
    memset(d->slope, 0, sizeof d->slope);
    d->model_ready = 0; /* 'model' is built before any use */
    d->init_valid = d->init_ok = 0;
    memset(d->x_init, 0, sizeof d->x_init);
}

/* model_free and model_get_output_derivative: the defaults (model_defaults.c); everything
 * lives in carbody_data and maxOutputDerivativeOrder = 0. */

static const double *inputs(const fmu_instance *inst) { return inst->values + VR_TRACK_Z_1; }

/* "track.z[1] = nan, ..." for the non-finite inputs; 0 if all are finite. */
static int non_finite_inputs(const double *u, char *buf, size_t size) {
    int count = 0;
    size_t used = 0;
    buf[0] = '\0';
    for (int j = 0; j < CV_N_INPUTS; j++) {
        if (isfinite(u[j])) continue;
        if (used < size) {
            int w = snprintf(buf + used, size - used, "%s%s = %g", count ? ", " : "",
                             fmu_variables[VR_TRACK_Z_1 + j].name, u[j]);
            if (w > 0) used += (size_t)w;
        }
        count++;
    }
    return count;
}

fmu_status model_exit_initialization(fmu_instance *inst) {
    carbody_data *d = data(inst);
    cv_params p;
    cv_issue issue;
    params_from_values(inst->values, carbody_of(inst), &p);
    if (cv_check_params(&p, &issue)) {
        snprintf(inst->failure, sizeof inst->failure, "invalid parameter %s = %.17g: %s",
                 fmu_variables[issue_vr(&issue)].name, issue.value, issue.rule);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    const double *u = inputs(inst);
    char bad[200];
    if (non_finite_inputs(u, bad, sizeof bad)) {
        snprintf(inst->failure, sizeof inst->failure, "initial inputs must be finite: %s", bad);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    ensure_model(d, &p);
    if (!d->model_ready || cv_equilibrium(&d->model, u, d->x)) {
        snprintf(inst->failure, sizeof inst->failure,
                 "no static equilibrium for these parameters (singular stiffness)");
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    memcpy(d->u_eff, u, sizeof d->u_eff);
    memcpy(d->last_z, u, sizeof d->last_z);
    d->have_last_z = 1;
    d->slope_seen = d->warned_slope = 0;
    d->n_history = 0;
    memset(d->slope, 0, sizeof d->slope);
    if (estimating(inst->values)) /* track.dz is ignored: the slope estimate, 0 so far */
        memcpy(d->u_eff + CV_N_TRACK, d->slope, sizeof d->slope);
    d->built = 1;
    return FMU_OK;
}

/* The number of history samples taken before t, oldest first: hist_*[0 .. result). A step
 * starts at the FMU's time (fmu_do_step refuses any other t), which a restored FMU state sets
 * together with its own history, so every sample is before t unless a step shorter than the
 * resolution of t left the time unchanged: such a sample is skipped, as the slave does. */
static uint32_t history_before(const carbody_data *d, double t) {
    uint32_t first = d->n_history;
    while (first > 0 && d->hist_t[first - 1] >= t) first--;
    return first;
}

/* Slope over [t, t + h] of the Lagrange polynomial through the usable history samples (at most
 * two, the latest) and (t, z): dz_j = (p_j(t + h) - z_j) / h. The same operations in the same
 * order as the slave's _estimated_slope, so both FMUs compute the same bits. */
static void estimated_slope(const carbody_data *d, double t, double h, const double *z,
                            double *slope) {
    uint32_t usable = history_before(d, t);
    uint32_t start = usable > CV_HISTORY ? usable - CV_HISTORY : 0;
    double nt[CV_HISTORY + 1];
    const double *nz[CV_HISTORY + 1];
    int n = 0;
    for (uint32_t i = start; i < usable; i++, n++) {
        nt[n] = d->hist_t[i];
        nz[n] = d->hist_z[i];
    }
    nt[n] = t;
    nz[n] = z;
    n++;
    double x = t + h, w[CV_HISTORY + 1];
    for (int i = 0; i < n; i++) {
        w[i] = 1.0;
        for (int j = 0; j < n; j++)
            if (j != i) w[i] *= (x - nt[j]) / (nt[i] - nt[j]);
    }
    for (int j = 0; j < CV_N_TRACK; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += w[i] * nz[i][j];
        slope[j] = (s - z[j]) / h;
    }
}

/* Keep (t, z) as the newest sample, after the latest one taken before t. */
static void remember_track(carbody_data *d, double t, const double *z) {
    uint32_t usable = history_before(d, t);
    if (usable > 0) {
        d->hist_t[0] = d->hist_t[usable - 1];
        memcpy(d->hist_z[0], d->hist_z[usable - 1], sizeof d->hist_z[0]);
    }
    d->n_history = usable > 0 ? 2u : 1u;
    d->hist_t[d->n_history - 1] = t;
    memcpy(d->hist_z[d->n_history - 1], z, sizeof d->hist_z[0]);
}

fmu_status model_do_step(fmu_instance *inst, double t, double h) {
    carbody_data *d = data(inst);
    const double *u = inputs(inst);
    char bad[200];
    if (non_finite_inputs(u, bad, sizeof bad)) {
        fmu_log(inst, FMU_DISCARD,
                "DoStep at t = %.17g s refused, state unchanged: non-finite input(s) %s", t, bad);
        return FMU_DISCARD;
    }
    const double *G = cv_step_maps_for(&d->model, h);
    if (!G) {
        fmu_log(inst, FMU_DISCARD,
                "DoStep at t = %.17g s refused, state unchanged: the exact step map of "
                "h = %g s is out of floating-point range",
                t, h);
        return FMU_DISCARD;
    }
    int estimate = estimating(inst->values);
    double u_step[CV_N_INPUTS], slope[CV_N_TRACK];
    memcpy(u_step, u, sizeof u_step);
    if (estimate) { /* track.dz is ignored */
        estimated_slope(d, t, h, u, slope);
        memcpy(u_step + CV_N_TRACK, slope, sizeof slope);
    }
    double xn[CV_MAX_STATES];
    cv_advance(&d->model, G, d->x, u_step, xn);
    int n = d->model.n_states;
    double sum = 0.0;
    for (int i = 0; i < n; i++) sum += xn[i] * 0.0; /* NaN unless every entry is finite */
    for (int j = 0; estimate && j < CV_N_TRACK; j++) sum += slope[j] * 0.0;
    if (sum != 0.0) {
        fmu_log(inst, FMU_DISCARD,
                "DoStep at t = %.17g s refused, state unchanged: the inputs drive the state out "
                "of floating-point range",
                t);
        return FMU_DISCARD;
    }
    const double *z = u, *dz = u_step + CV_N_TRACK;
    if (estimate) {
        remember_track(d, t, z);
        memcpy(d->slope, slope, sizeof slope);
    } else if (!d->slope_seen) {
        int moved = 0;
        for (int j = 0; j < CV_N_TRACK; j++) {
            if (dz[j] != 0.0) d->slope_seen = 1;
            if (d->have_last_z && z[j] != d->last_z[j]) moved = 1;
        }
        if (!d->slope_seen && moved && !d->warned_slope) {
            d->warned_slope = 1;
            fmu_log(inst, FMU_WARNING,
                    "track.z changes between steps while track.dz stays 0 (from t = %.17g s): "
                    "the track is then held over each step, a first-order approximation; pass "
                    "the chord slope over the coming step in track.dz[j] (or as the input "
                    "derivative of track.z[j]), or set the parameter track.estimate_slope = "
                    "true, for the exact piecewise-linear response. Warned once.",
                    t);
        }
    }
    memcpy(d->x, xn, (size_t)n * sizeof(double));
    for (int j = 0; j < CV_N_TRACK; j++) {
        d->u_eff[j] = z[j] + h * dz[j]; /* the end of the ramp */
        d->u_eff[CV_N_TRACK + j] = dz[j];
        d->last_z[j] = z[j];
    }
    d->u_eff[2 * CV_N_TRACK] = u[2 * CV_N_TRACK];
    d->u_eff[2 * CV_N_TRACK + 1] = u[2 * CV_N_TRACK + 1];
    d->have_last_z = 1;
    return FMU_OK;
}

static void update_init_equilibrium(fmu_instance *inst) {
    carbody_data *d = data(inst);
    if (d->init_valid) return;
    d->init_valid = 1;
    d->init_ok = 0;
    cv_params p;
    params_from_values(inst->values, carbody_of(inst), &p);
    char bad[8];
    if (cv_check_params(&p, NULL) || non_finite_inputs(inputs(inst), bad, sizeof bad)) return;
    ensure_model(d, &p);
    d->init_ok = d->model_ready && cv_equilibrium(&d->model, inputs(inst), d->x_init) == 0;
}

int model_get(fmu_instance *inst, unsigned vr, double *value) {
    carbody_data *d = data(inst);
    if (vr >= VR_CARBODY_ACC_CENTRE && vr <= VR_SECONDARY_VELOCITY_2) {
        int k = (int)(vr - VR_CARBODY_ACC_CENTRE);
        *value = 0.0;
        if (inst->phase == FMU_INITIALIZATION) {
            /* InitialUnknowns: the equilibrium the instance will start from. */
            update_init_equilibrium(inst);
            if (d->init_ok) {
                double u[CV_N_INPUTS];
                memcpy(u, inputs(inst), sizeof u);
                if (estimating(inst->values)) memset(u + CV_N_TRACK, 0, CV_N_TRACK * sizeof u[0]);
                *value = cv_output(&d->model, k, d->x_init, u);
            }
        } else if (d->built) {
            *value = cv_output(&d->model, k, d->x, d->u_eff);
        }
        return 1;
    }
    if (vr >= VR_SENSOR_X_1 && vr <= VR_SENSOR_X_3) {
        *value = sensor_position(inst, (int)(vr - VR_SENSOR_X_1));
        return 1;
    }
    if (carbody_value(carbody_of(inst), vr, value)) return 1;
    if (vr == VR_STATUS_TERMINATED) {
        *value = inst->failed ? 1.0 : 0.0;
        return 1;
    }
    return 0;
}

void model_values_changed(fmu_instance *inst, int inputs_changed, int parameters_changed) {
    carbody_data *d = data(inst);
    (void)parameters_changed;
    d->init_valid = 0;
    if (inputs_changed && d->built) {
        memcpy(d->u_eff, inputs(inst), sizeof d->u_eff);
        if (estimating(inst->values)) /* track.dz is ignored: the last step's estimate */
            memcpy(d->u_eff + CV_N_TRACK, d->slope, sizeof d->slope);
    }
}

fmu_status model_set_input_derivative(fmu_instance *inst, unsigned vr, int order,
                                      double value) {
    /* Order 1 on track.z[j] is the slope over the coming step, i.e. track.dz[j]. Forces are
     * held and dz is constant over a step, so other derivatives do not enter the model. */
    if (order == 1 && vr >= VR_TRACK_Z_1 && vr < VR_TRACK_Z_1 + CV_N_TRACK) {
        unsigned target = VR_TRACK_DZ_1 + (vr - VR_TRACK_Z_1);
        inst->values[target] = value;
        inst->user_set[target] = 1;
    }
    return FMU_OK;
}

/* ------------------------------------------------------------------ FMU state blob */

static void put_f64s(unsigned char *p, const double *v, int n) {
    for (int i = 0; i < n; i++) fmu_put_f64(p + 8 * i, v[i]);
}
static void get_f64s(const unsigned char *p, double *v, int n) {
    for (int i = 0; i < n; i++) v[i] = fmu_get_f64(p + 8 * i);
}
/* 1 if every one of the n f64 at p is finite. */
static int finite_f64s(const unsigned char *p, int n) {
    for (int i = 0; i < n; i++)
        if (!isfinite(fmu_get_f64(p + 8 * i))) return 0;
    return 1;
}

void model_save(const fmu_instance *inst, unsigned char *b) {
    const carbody_data *d = (const carbody_data *)inst->model;
    fmu_put_u32(b + BLOB_BUILT, d->built);
    fmu_put_u32(b + BLOB_HAVE_LAST_Z, d->have_last_z);
    fmu_put_u32(b + BLOB_SLOPE_SEEN, d->slope_seen);
    fmu_put_u32(b + BLOB_WARNED_SLOPE, d->warned_slope);
    fmu_put_u32(b + BLOB_N_HISTORY, d->n_history);
    put_f64s(b + BLOB_X, d->x, CV_MAX_STATES);
    put_f64s(b + BLOB_U_EFF, d->u_eff, CV_N_INPUTS);
    put_f64s(b + BLOB_LAST_Z, d->last_z, CV_N_TRACK);
    put_f64s(b + BLOB_HIST_T, d->hist_t, CV_HISTORY);
    for (int i = 0; i < CV_HISTORY; i++)
        put_f64s(b + BLOB_HIST_Z + 8 * CV_N_TRACK * i, d->hist_z[i], CV_N_TRACK);
    put_f64s(b + BLOB_SLOPE, d->slope, CV_N_TRACK);
}

/* The parameter rules on a restored state's values (fmu_check_built_state): "NAME (RULE)". */
static int restored_params(const fmu_instance *inst, const double *values, char *rule,
                           size_t size) {
    cv_params params;
    cv_issue issue;
    params_from_values(values, carbody_of(inst), &params);
    if (!cv_check_params(&params, &issue)) return 0;
    snprintf(rule, size, "%s (%s)", fmu_variables[issue_vr(&issue)].name, issue.rule);
    return 1;
}

int model_check(const fmu_instance *inst, const unsigned char *b, const double *values,
                const unsigned char *user_set, int phase, char *why, size_t why_size) {
    (void)user_set;
    /* The built flag against the phase, and the parameters of a built state: shared. */
    if (fmu_check_built_state(inst, b, values, phase, restored_params, why, why_size)) return 1;
    static const int flags[] = {BLOB_HAVE_LAST_Z, BLOB_SLOPE_SEEN, BLOB_WARNED_SLOPE};
    for (size_t k = 0; k < sizeof flags / sizeof flags[0]; k++) {
        if (fmu_get_u32(b + flags[k]) > 1) {
            snprintf(why, why_size, "inconsistent model flags");
            return 1;
        }
    }
    uint32_t n_history = fmu_get_u32(b + BLOB_N_HISTORY);
    if (n_history > CV_HISTORY) {
        snprintf(why, why_size, "slope-estimate history of %u samples (at most %d)",
                 (unsigned)n_history, CV_HISTORY);
        return 1;
    }
    if (!finite_f64s(b + BLOB_X, CV_MAX_STATES)) {
        snprintf(why, why_size, "non-finite model state");
        return 1;
    }
    if (!finite_f64s(b + BLOB_LAST_Z, CV_N_TRACK)) {
        snprintf(why, why_size, "non-finite track history");
        return 1;
    }
    /* Slope-estimate history (hist_t, hist_z, then slope: contiguous): finite, times
     * increasing; the slope finite. */
    if (!finite_f64s(b + BLOB_HIST_T, (BLOB_BYTES - BLOB_HIST_T) / 8)) {
        snprintf(why, why_size, "non-finite slope-estimate history or slope");
        return 1;
    }
    const unsigned char *times = b + BLOB_HIST_T;
    if (n_history == CV_HISTORY && !(fmu_get_f64(times) < fmu_get_f64(times + 8))) {
        snprintf(why, why_size, "slope-estimate history with times out of order");
        return 1;
    }
    return 0;
}

void model_load(fmu_instance *inst, const unsigned char *b) {
    carbody_data *d = data(inst);
    d->built = fmu_get_u32(b + BLOB_BUILT);
    d->have_last_z = fmu_get_u32(b + BLOB_HAVE_LAST_Z);
    d->slope_seen = fmu_get_u32(b + BLOB_SLOPE_SEEN);
    d->warned_slope = fmu_get_u32(b + BLOB_WARNED_SLOPE);
    d->n_history = fmu_get_u32(b + BLOB_N_HISTORY);
    get_f64s(b + BLOB_X, d->x, CV_MAX_STATES);
    get_f64s(b + BLOB_U_EFF, d->u_eff, CV_N_INPUTS);
    get_f64s(b + BLOB_LAST_Z, d->last_z, CV_N_TRACK);
    get_f64s(b + BLOB_HIST_T, d->hist_t, CV_HISTORY);
    for (int i = 0; i < CV_HISTORY; i++)
        get_f64s(b + BLOB_HIST_Z + 8 * CV_N_TRACK * i, d->hist_z[i], CV_N_TRACK);
    get_f64s(b + BLOB_SLOPE, d->slope, CV_N_TRACK);
    d->init_valid = 0;
    if (d->built) {
        cv_params params;
        params_from_values(inst->values, carbody_of(inst), &params);
        ensure_model(d, &params); /* checked by model_check: cannot fail */
    }
}
