/* SkyhookController: the model hooks of fmu_base.h (docs/design.md §9.2).
 *
 * F_j = sat(-c_sky v_j, F_max), exactly fmu_carbody.cosim.control.Skyhook, as a sampled
 * controller: the forces output at t_(k+1) are the law applied to the velocities input at
 * t_k (computed in doStep from the inputs the step started with, held over the step), so
 * the outputs have no direct feedthrough and every master couples them alike. In
 * initialisation mode and after exit-initialisation they are the law of the inputs set then.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_base.h"
#include "native_fp.h"

#define SK_STATIC_ASSERT(name, cond) typedef char sk_assert_##name[(cond) ? 1 : -1]
SK_STATIC_ASSERT(layout, VR_SKYHOOK_FORCE_LIMIT == VR_SKYHOOK_GAIN + 1 &&
                             VR_CARBODY_VEL_BOGIE2 == VR_CARBODY_VEL_BOGIE1 + 1 &&
                             VR_ACTUATOR_FORCE_2 == VR_ACTUATOR_FORCE_1 + 1);

typedef struct {
    uint32_t built;
    double force[2]; /* the held outputs */
} skyhook_data;

size_t model_data_size(void) { return sizeof(skyhook_data); }
/* The model blob of the FMU state (docs/design.md §7.5): the built flag (u32), then the
 * held forces (2 f64). */
#define BLOB_BUILT 0
#define BLOB_FORCE 4
#define BLOB_BYTES (BLOB_FORCE + 16)
size_t model_snapshot_size(void) { return BLOB_BYTES; }

static skyhook_data *data(fmu_instance *inst) { return (skyhook_data *)inst->model; }

void model_init(fmu_instance *inst) { memset(data(inst), 0, sizeof(skyhook_data)); }

/* Skyhook.__post_init__'s rules: 0, or 1 with "NAME = VALUE: RULE". */
static int check_params(const double *v, char *why, size_t size) {
    double gain = v[VR_SKYHOOK_GAIN], limit = v[VR_SKYHOOK_FORCE_LIMIT];
    if (!(isfinite(gain) && gain >= 0.0)) {
        snprintf(why, size, "skyhook.gain = %.17g: must be finite and >= 0 (N s/m)", gain);
        return 1;
    }
    if (!(limit > 0.0)) { /* +inf: no saturation */
        snprintf(why, size, "skyhook.force_limit = %.17g: must be > 0 (N)", limit);
        return 1;
    }
    return 0;
}

/* The law in Skyhook.__call__'s order: f = -gain * v, then min(max(f, -lim), lim). */
static void law(const double *v, double *force) {
    double gain = v[VR_SKYHOOK_GAIN], lim = v[VR_SKYHOOK_FORCE_LIMIT];
    for (int j = 0; j < 2; j++) {
        double f = -gain * v[VR_CARBODY_VEL_BOGIE1 + j];
        double g = -lim > f ? -lim : f; /* Python max(f, -lim) */
        force[j] = lim < g ? lim : g;   /* Python min(g, lim) */
    }
}

static int non_finite_input(const double *v, char *buf, size_t size) {
    for (int j = 0; j < 2; j++) {
        double x = v[VR_CARBODY_VEL_BOGIE1 + j];
        if (!isfinite(x)) {
            snprintf(buf, size, "%s = %g", fmu_variables[VR_CARBODY_VEL_BOGIE1 + j].name, x);
            return 1;
        }
    }
    return 0;
}

fmu_status model_exit_initialization(fmu_instance *inst) {
    char why[300];
    if (check_params(inst->values, why, sizeof why)) {
        snprintf(inst->failure, sizeof inst->failure, "invalid parameter %s", why);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    if (non_finite_input(inst->values, why, sizeof why)) {
        snprintf(inst->failure, sizeof inst->failure, "initial inputs must be finite: %s", why);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    law(inst->values, data(inst)->force);
    data(inst)->built = 1;
    return FMU_OK;
}

fmu_status model_do_step(fmu_instance *inst, double t, double h) {
    (void)h;
    char bad[100];
    if (non_finite_input(inst->values, bad, sizeof bad)) {
        fmu_log(inst, FMU_DISCARD,
                "DoStep at t = %.17g s refused, state unchanged: non-finite input %s", t, bad);
        return FMU_DISCARD;
    }
    law(inst->values, data(inst)->force);
    return FMU_OK;
}

int model_get(fmu_instance *inst, unsigned vr, double *value) {
    if (vr != VR_ACTUATOR_FORCE_1 && vr != VR_ACTUATOR_FORCE_2) return 0;
    int j = (int)(vr - VR_ACTUATOR_FORCE_1);
    char why[300];
    if (inst->phase == FMU_INITIALIZATION) {
        double force[2] = {0.0, 0.0};
        if (!check_params(inst->values, why, sizeof why)) law(inst->values, force);
        *value = force[j];
    } else {
        *value = data(inst)->built ? data(inst)->force[j] : 0.0;
    }
    return 1;
}

/* model_values_changed and the derivative hooks: the defaults (model_defaults.c), those of a
 * sampled controller. */

/* The parameter rules on a restored state's values (fmu_check_built_state). */
static int restored_params(const fmu_instance *inst, const double *v, char *why, size_t size) {
    (void)inst;
    return check_params(v, why, size);
}

void model_save(const fmu_instance *inst, unsigned char *blob) {
    const skyhook_data *d = (const skyhook_data *)inst->model;
    fmu_put_u32(blob + BLOB_BUILT, d->built);
    fmu_put_f64(blob + BLOB_FORCE, d->force[0]);
    fmu_put_f64(blob + BLOB_FORCE + 8, d->force[1]);
}

int model_check(const fmu_instance *inst, const unsigned char *blob, const double *values,
                const unsigned char *user_set, int phase, char *why, size_t why_size) {
    (void)user_set;
    if (fmu_check_built_state(inst, blob, values, phase, restored_params, why, why_size))
        return 1;
    if (!isfinite(fmu_get_f64(blob + BLOB_FORCE)) ||
        !isfinite(fmu_get_f64(blob + BLOB_FORCE + 8))) {
        snprintf(why, why_size, "non-finite held force");
        return 1;
    }
    return 0;
}

void model_load(fmu_instance *inst, const unsigned char *blob) {
    skyhook_data *d = data(inst);
    d->built = fmu_get_u32(blob + BLOB_BUILT);
    d->force[0] = fmu_get_f64(blob + BLOB_FORCE);
    d->force[1] = fmu_get_f64(blob + BLOB_FORCE + 8);
}
