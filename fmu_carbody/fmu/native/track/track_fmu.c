/* TrackIrregularity: the model hooks of fmu_base.h on the track core (docs/design.md §9.1).
 *
 * No inputs and no dynamic state: the outputs at the communication point t are functions of
 * the parameters and of t. Wheelset j (1 leading) is at s_j(t) = s_0 + V (t - t_start) - d_j,
 * d = (0, 2 l_w, 2 l_b, 2 l_b + 2 l_w), s_0 = profile start + d_4 (the trailing wheelset on
 * the first point at the start), as fmu_carbody.track.wheelset_inputs. track.z[j] = z(s_j),
 * track.velocity[j] = V dz/ds(s_j), track.dz[j] = the chord (z_j(t + h) - z_j(t)) / h over
 * the coming step h = track.step; their output derivatives are the exact time derivatives of
 * these functions of t. Communication points within 1e-6 h of the grid
 * t_start + k h are taken as that grid point, so a master's rounded times (libcosim's
 * nanoseconds, fmpy's sums) give the samples the Python host computes at t_k = k h.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "fmu_base.h"
#include "native_fp.h"
#include "track_model.h"

#define TR_STATIC_ASSERT(name, cond) typedef char tr_assert_##name[(cond) ? 1 : -1]
TR_STATIC_ASSERT(parameters, VR_TRACK_MAX_FREQUENCY - VR_VEHICLE_SPEED == 7);
TR_STATIC_ASSERT(outputs, VR_TRACK_DZ_1 - VR_TRACK_Z_1 == TR_N_WHEELSETS &&
                              VR_TRACK_VELOCITY_1 - VR_TRACK_DZ_1 == TR_N_WHEELSETS &&
                              VR_TRACK_VELOCITY_4 - VR_TRACK_Z_1 == 3 * TR_N_WHEELSETS - 1);

#define N_KEY 8
#define N_OUT (3 * TR_N_WHEELSETS)
#define PROFILE_FILE "profile.bin"
/* A communication point within this fraction of a step of the grid t_start + k h is that grid
 * point: masters that convert integer time (libcosim: ns / 1e9) or sum their steps (fmpy's SSP
 * master: 60 000 additions drift by up to ~1e-10 s) then sample where the host samples. */
#define GRID_TOLERANCE 1e-6

typedef struct {
    uint32_t built; /* initialised (the FMU state blob) */
    /* derived from the parameters, rebuilt on demand */
    int ready;
    double key[N_KEY];
    tr_track track;
    double V, d[TR_N_WHEELSETS];
    int cached;
    /* the outputs at cache_t and their time derivatives (docs/design.md §9.1) */
    double cache_t, out[N_OUT], rate[N_OUT];
    int warned_step; /* the step-mismatch warning was given (once per instance) */
} track_data;

size_t model_data_size(void) { return sizeof(track_data); }
/* The model blob of the FMU state (docs/design.md §7.5): the built flag (u32) alone. */
#define BLOB_BUILT 0
#define BLOB_BYTES 4
size_t model_snapshot_size(void) { return BLOB_BYTES; }

static track_data *data(fmu_instance *inst) { return (track_data *)inst->model; }

static tr_memory memory(fmu_instance *inst) {
    tr_memory m = {inst->host.alloc, inst->host.release, inst->host.ctx};
    return m;
}

void model_init(fmu_instance *inst) {
    track_data *d = data(inst);
    memset(d, 0, sizeof *d);
}

void model_free(fmu_instance *inst) {
    track_data *d = data(inst);
    tr_memory m = memory(inst);
    tr_free(&d->track, &m);
    d->ready = 0;
    d->cached = 0;
}

static int spectrum_code(const double *v) {
    return (int)v[VR_TRACK_SPECTRUM]; /* an Int32 (fmi*SetInt*, checked FMU states) */
}

/* The bogie geometry rules of VehicleParameters that concern the track (0 < l_w < l_b). */
static int check_geometry(const double *v, char *why, size_t size) {
    double lb = v[VR_BOGIE_HALF_SPACING], lw = v[VR_BOGIE_HALF_WHEELBASE];
    if (!(isfinite(lb) && lb > 0.0)) {
        snprintf(why, size, "bogie.half_spacing = %.17g: must be positive and finite (m)", lb);
        return 1;
    }
    if (!(isfinite(lw) && lw > 0.0)) {
        snprintf(why, size, "bogie.half_wheelbase = %.17g: must be positive and finite (m)", lw);
        return 1;
    }
    if (!(lw < lb)) {
        snprintf(why, size,
                 "bogie.half_wheelbase = %.17g: must be smaller than bogie.half_spacing = %.17g",
                 lw, lb);
        return 1;
    }
    return 0;
}

static void synthesis_of(const double *v, tr_synthesis *p) {
    p->spectrum = spectrum_code(v);
    p->seed = v[VR_TRACK_SEED];
    p->speed_kmh = v[VR_VEHICLE_SPEED];
    p->period = v[VR_TRACK_PERIOD];
    p->step = v[VR_TRACK_STEP];
    p->max_frequency = v[VR_TRACK_MAX_FREQUENCY];
}

/* Every parameter rule that needs no allocation: 0, or 1 with "NAME = VALUE: RULE". */
static int check_params(const double *v, char *why, size_t size) {
    if (check_geometry(v, why, size)) return 1;
    double speed = v[VR_VEHICLE_SPEED], step = v[VR_TRACK_STEP];
    if (!(isfinite(speed) && speed > 0.0)) {
        snprintf(why, size, "vehicle.speed = %.17g: must be a positive, finite speed in km/h",
                 speed);
        return 1;
    }
    if (!(isfinite(step) && step > 0.0)) {
        snprintf(why, size, "track.step = %.17g: must be positive and finite (s)", step);
        return 1;
    }
    tr_synthesis p;
    synthesis_of(v, &p);
    /* A measured profile reads no seed, period or f_max: their declared ranges still hold. */
    if (spectrum_code(v) == TR_MEASURED) return tr_check_values(&p, why, size);
    return tr_check(&p, NULL, why, size);
}

/* The track of the current parameters: 0, or 1 with why. */
static int ensure_track(fmu_instance *inst, char *why, size_t size) {
    track_data *d = data(inst);
    const double *v = inst->values;
    if (d->ready && memcmp(d->key, v + VR_VEHICLE_SPEED, sizeof d->key) == 0) return 0;
    model_free(inst);
    if (check_params(v, why, size)) return 1;
    tr_memory m = memory(inst);
    if (spectrum_code(v) == TR_MEASURED) {
        if (!inst->resources) {
            snprintf(why, size,
                     "track.spectrum = 0: plays the measured profile in resources/, but the "
                     "master gave no resource location");
            return 1;
        }
        char path[4200];
        snprintf(path, sizeof path, "%s%s", inst->resources, PROFILE_FILE);
        char problem[600];
        if (tr_read_profile(path, &m, &d->track, problem, sizeof problem)) {
            snprintf(why, size,
                     "track.spectrum = 0 (measured profile): %s; this FMU plays a measured "
                     "profile only when built with one",
                     problem);
            return 1;
        }
    } else {
        tr_synthesis p;
        synthesis_of(v, &p);
        if (tr_synthesise(&p, &m, &d->track, why, size)) return 1;
    }
    double lb = v[VR_BOGIE_HALF_SPACING], lw = v[VR_BOGIE_HALF_WHEELBASE];
    d->d[0] = 0.0;
    d->d[1] = 2.0 * lw;
    d->d[2] = 2.0 * lb;
    d->d[3] = 2.0 * lb + 2.0 * lw;
    d->V = v[VR_VEHICLE_SPEED] / 3.6;
    memcpy(d->key, v + VR_VEHICLE_SPEED, sizeof d->key);
    d->ready = 1;
    d->cached = 0;
    return 0;
}

/* Outputs at communication point t into d->out (z, dz, velocity) and their time derivatives
 * into d->rate: 0, or 1 with why (a measured profile too short). Needs ensure_track. */
static int compute(fmu_instance *inst, double t, char *why, size_t size) {
    track_data *d = data(inst);
    if (d->cached && memcmp(&d->cache_t, &t, sizeof t) == 0) return 0;
    double h = inst->values[VR_TRACK_STEP], t0 = inst->start_time;
    double k = floor((t - t0) / h + 0.5), tr, tn;
    if (fabs(t - (t0 + k * h)) <= GRID_TOLERANCE * h) {
        tr = k * h; /* the host's t_k = k h */
        tn = (k + 1.0) * h;
    } else {
        tr = t - t0;
        tn = tr + h;
    }
    if (!(tn > tr)) {
        snprintf(why, size,
                 "t = %.17g s: the chord over track.step = %g s is below the resolution of "
                 "the time there",
                 t, h);
        return 1;
    }
    const tr_track *tk = &d->track;
    double s0 = tk->start + d->d[3];
    double slack = 8.0 * DBL_EPSILON * fmax(fmax(fabs(tk->start), fabs(tk->end)), 1.0);
    double out[N_OUT], rate[N_OUT];
    for (int j = 0; j < TR_N_WHEELSETS; j++) {
        double s = s0 + d->V * tr - d->d[j], sn = s0 + d->V * tn - d->d[j];
        if (!(isfinite(s) && isfinite(sn))) {
            snprintf(why, size,
                     "wheelset %d at s = %g m at t = %.17g s: the position overflows (bogie "
                     "geometry or time beyond any track)",
                     j + 1, s, t);
            return 1;
        }
        if (!tk->periodic && s > tk->end + slack) {
            snprintf(why, size,
                     "the measured profile ends at s = %.9g m, but wheelset %d needs s = %.9g m "
                     "at t = %.17g s",
                     tk->end, j + 1, s, t);
            return 1;
        }
        if (!tk->periodic && s > tk->end) s = tk->end;
        double z, dz, d2z;
        tr_eval(tk, s, &z, &dz, &d2z);
        out[j] = z;
        out[2 * TR_N_WHEELSETS + j] = rate[j] = d->V * dz; /* d/dt z(s_j(t)) */
        rate[2 * TR_N_WHEELSETS + j] = d->V * d->V * d2z;
        if (!tk->periodic && sn > tk->end + slack) {
            out[TR_N_WHEELSETS + j] = d->V * dz; /* past the end: the rate, as the host's last row */
            rate[TR_N_WHEELSETS + j] = d->V * d->V * d2z;
        } else {
            if (!tk->periodic && sn > tk->end) sn = tk->end;
            double zn, dzn, d2zn;
            tr_eval(tk, sn, &zn, &dzn, &d2zn);
            out[TR_N_WHEELSETS + j] = (zn - z) / (tn - tr);
            rate[TR_N_WHEELSETS + j] = (d->V * dzn - d->V * dz) / (tn - tr);
        }
    }
    memcpy(d->out, out, sizeof out);
    memcpy(d->rate, rate, sizeof rate);
    d->cache_t = t;
    d->cached = 1;
    return 0;
}

fmu_status model_exit_initialization(fmu_instance *inst) {
    track_data *d = data(inst);
    char why[700];
    if (ensure_track(inst, why, sizeof why)) {
        /* The failure text is the state's fixed-size field (§7.5): cut explicitly. */
        snprintf(inst->failure, sizeof inst->failure, "invalid parameter %.*s",
                 (int)sizeof inst->failure - 19, why);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    const tr_track *tk = &d->track;
    if (!tk->periodic && inst->stop_time_defined) {
        double need = tk->start + d->d[3] + d->V * (inst->stop_time - inst->start_time);
        if (need > tk->end * (1 + 1e-12) + 1e-9) {
            snprintf(inst->failure, sizeof inst->failure,
                     "invalid parameter vehicle.speed = %.17g: the measured profile ends at "
                     "s = %.9g m, but a run to the stop time %.9g s needs s up to %.9g m "
                     "(V T + wheelset spacing %.9g m)",
                     inst->values[VR_VEHICLE_SPEED], tk->end, inst->stop_time, need, d->d[3]);
            return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
        }
    }
    if (compute(inst, inst->time, why, sizeof why)) {
        snprintf(inst->failure, sizeof inst->failure, "%.*s", (int)sizeof inst->failure - 1, why);
        return fmu_error(inst, "ExitInitializationMode: %s", inst->failure);
    }
    d->built = 1;
    return FMU_OK;
}

fmu_status model_do_step(fmu_instance *inst, double t, double h) {
    char why[700];
    if (ensure_track(inst, why, sizeof why))
        return fmu_error(inst, "DoStep at t = %.17g s: %s", t, why);
    track_data *d = data(inst);
    double step = inst->values[VR_TRACK_STEP];
    if (!d->warned_step && fabs(h - step) > GRID_TOLERANCE * h) {
        /* The chord of track.dz is over track.step (docs/design.md §9.1): with another
         * communication step the carbody integrates a slope that is not its track's. */
        d->warned_step = 1;
        fmu_log(inst, FMU_WARNING,
                "DoStep at t = %.17g s with the communication step %.17g s, but track.step = "
                "%.17g s: the chord slope track.dz is over track.step, not over the master's "
                "step; set the parameter track.step to the master's communication step. "
                "Warned once.",
                t, h, step);
    }
    if (compute(inst, t + h, why, sizeof why)) {
        fmu_log(inst, FMU_DISCARD, "DoStep at t = %.17g s refused: %s", t, why);
        return FMU_DISCARD;
    }
    return FMU_OK;
}

/* The outputs now (zeros when they cannot be computed: invalid parameters in initialisation
 * mode, a failed instance). */
static const double *current(fmu_instance *inst) {
    track_data *d = data(inst);
    char why[700];
    if (inst->phase == FMU_FAILED || ensure_track(inst, why, sizeof why) ||
        compute(inst, inst->time, why, sizeof why))
        return NULL;
    return d->out;
}

int model_get(fmu_instance *inst, unsigned vr, double *value) {
    if (vr >= VR_TRACK_Z_1 && vr <= VR_TRACK_VELOCITY_4) {
        const double *out = current(inst);
        *value = out ? out[vr - VR_TRACK_Z_1] : 0.0;
        return 1;
    }
    return 0;
}

void model_values_changed(fmu_instance *inst, int inputs, int parameters) {
    (void)inputs;
    if (parameters) data(inst)->cached = 0;
}

/* Order 1: the time derivative at the communication point t, as the standard defines it, of
 * the function of t each output is: of track.z[j] V dz/ds(s_j) (= track.velocity[j], the
 * derivative of the realisation's spline); of the chord track.dz[j] (V dz/ds(s_j(t + h)) -
 * V dz/ds(s_j(t))) / h; of track.velocity[j] V^2 d2z/ds2(s_j). The exact piecewise-linear
 * input of the carbody FMU is the chord, connected as track.dz (docs/design.md §9.1). */
fmu_status model_get_output_derivative(fmu_instance *inst, unsigned vr, int order,
                                       double *value) {
    (void)order;
    if (!current(inst))
        return fmu_error(inst, "output derivative of %s: the track cannot be evaluated now",
                         fmu_variables[vr].name);
    *value = data(inst)->rate[vr - VR_TRACK_Z_1];
    return FMU_OK;
}

/* ------------------------------------------------------------------ FMU state blob */

void model_save(const fmu_instance *inst, unsigned char *blob) {
    fmu_put_u32(blob + BLOB_BUILT, ((const track_data *)inst->model)->built);
}

/* The parameter rules on a restored state's values (fmu_check_built_state). */
static int restored_params(const fmu_instance *inst, const double *v, char *why, size_t size) {
    (void)inst;
    return check_params(v, why, size);
}

int model_check(const fmu_instance *inst, const unsigned char *blob, const double *values,
                const unsigned char *user_set, int phase, char *why, size_t why_size) {
    (void)user_set;
    return fmu_check_built_state(inst, blob, values, phase, restored_params, why, why_size);
}

void model_load(fmu_instance *inst, const unsigned char *blob) {
    track_data *d = data(inst);
    d->built = fmu_get_u32(blob + BLOB_BUILT);
    d->cached = 0; /* the track itself follows the restored parameters on demand */
}
