/* The model core of the native CarbodyVertical FMU (docs/design.md §7.2).
 *
 * The only second copy of the physics of fmu_carbody.model (docs/design.md §2.2-2.4): the
 * free-free beam modes (beam.py), the connection-formulation assembly of M, C, K, D_w, D_dw,
 * D_F and the first-order form (vehicle.py), the output rows of the FMU interface
 * (fmu/interface.py::output_maps) and the exact ramp/held step (discrete.py). The tests pin
 * every matrix to VerticalVehicle (tests/test_native_core.py). No global state: everything
 * lives in the caller's cv_model.
 */
#ifndef CARBODY_MODEL_H
#define CARBODY_MODEL_H

#include <stddef.h>
#include <stdint.h>

/* Generated at build time from fmu/interface.py: CV_SCALAR_PARAMETERS(X), the one list of the
 * scalar vehicle parameters, X(ID, field, VR, RULE) (fmu/native/carbody/parameters.py). */
#include "cv_parameters.h"

/* The rule of a scalar parameter (its declared minimum in the interface table). */
#define CV_RULE_POSITIVE 1     /* > 0 */
#define CV_RULE_NON_NEGATIVE 2 /* >= 0 */

/* Flexible modes: at most CV_BEAM_MAX_MODES for the uniform beam of the parameters (flex.n_modes),
 * at most CV_MAX_MODES for a carbody description (docs/design.md §7.2). */
#define CV_BEAM_MAX_MODES 4
#define CV_MAX_MODES 12
#define CV_MAX_EQUIPMENT 6   /* suspended equipment items of a carbody description */
#define CV_MAX_STATIONS 1024 /* stations of tabulated shapes */
#define CV_N_FLEX_OUTPUTS 4  /* flex.q[1..4]: the first four modal coordinates */
#define CV_MAX_DOF (6 + CV_MAX_MODES + CV_MAX_EQUIPMENT)
#define CV_MAX_STATES (2 * CV_MAX_DOF)
#define CV_N_TRACK 4
#define CV_N_INPUTS (2 * CV_N_TRACK + 2) /* u = [z_w1..4, dz_1..4, F_1, F_2] */
#define CV_N_SENSORS 3
#define CV_N_OUTPUTS 24
#define CV_MAX_AUG (CV_MAX_STATES + CV_N_INPUTS)
/* Step sizes whose maps are kept (fixed storage; the least recently used is replaced). */
#define CV_CACHE_SIZE 16

/* A carbody description (model/carbody.py ModalCarbody, docs/design.md §2.7) as read from a
 * carbody FMU's resources/carbody.bin (cv_parse_carbody): rigid body, N modes, shapes (exact
 * beam shapes when n_stations = 0, else tabulated, interpolated by the natural cubic spline of
 * docs/design.md §2.8 with the second derivatives 'second'), suspended equipment. */
typedef struct {
    double mass, pitch_inertia, length, centre_of_mass, suspension[2];
    int n_modes, n_equipment, n_stations;
    double frequency[CV_MAX_MODES], damping_ratio[CV_MAX_MODES], modal_mass[CV_MAX_MODES];
    double eq_mass[CV_MAX_EQUIPMENT], eq_stiffness[CV_MAX_EQUIPMENT];
    double eq_damping[CV_MAX_EQUIPMENT], eq_position[CV_MAX_EQUIPMENT];
    double station[CV_MAX_STATIONS];
    double value[CV_MAX_MODES][CV_MAX_STATIONS];
    double second[CV_MAX_MODES][CV_MAX_STATIONS];
} cv_carbody;

/* Vehicle parameters in SI units, as VehicleParameters (model/parameters.py), plus the
 * number of bending modes and the sensor positions of the FMU (as fractions of the length).
 * With a carbody description (carbody != NULL) the carbody fields, n_modes, frequency and
 * damping_ratio are the description's (the FMU copies them) and the bogies sit at its
 * suspension points. */
#define CV_PARAM_FIELD(id, field, vr, rule) double field;
typedef struct {
    CV_SCALAR_PARAMETERS(CV_PARAM_FIELD) /* carbody_mass, ..., primary_damping [SI] */
    int n_modes;
    double frequency[CV_MAX_MODES];        /* f_i [Hz], i < n_modes used (all checked) */
    double damping_ratio[CV_MAX_MODES];    /* xi_i [-] */
    double sensor_fraction[CV_N_SENSORS];  /* x_i / L, at x_i = fraction * L from the front */
    const cv_carbody *carbody;             /* NULL: the uniform beam of these fields */
} cv_params;

/* Which parameter a validation failure concerns (index for the arrays): the scalars
 * CV_P_CARBODY_MASS .. CV_P_PRIMARY_DAMPING in value-reference order, then the others. */
#define CV_PARAM_ID(id, field, vr, rule) CV_P_##id,
typedef enum {
    CV_SCALAR_PARAMETERS(CV_PARAM_ID)
    CV_P_N_MODES,
    CV_P_FREQUENCY,
    CV_P_DAMPING_RATIO,
    CV_P_SENSOR_FRACTION
} cv_param_id;

typedef struct {
    cv_param_id id;
    int index;        /* array index for frequency, damping ratio and sensor, else 0 */
    double value;     /* the offending value */
    char rule[256];   /* the rule it breaks, e.g. "must be positive" */
} cv_issue;

/* Output rows in value-reference order (fmu/interface.py::output_maps). */
typedef enum {
    CV_Y_ACC_CENTRE,
    CV_Y_ACC_BOGIE1,
    CV_Y_ACC_BOGIE2,
    CV_Y_SENSOR_ACC1,
    CV_Y_CARBODY_Z = CV_Y_SENSOR_ACC1 + CV_N_SENSORS,
    CV_Y_CARBODY_PITCH,
    CV_Y_FLEX_Q1,
    CV_Y_BOGIE1_Z = CV_Y_FLEX_Q1 + CV_N_FLEX_OUTPUTS,
    CV_Y_BOGIE1_PITCH,
    CV_Y_BOGIE2_Z,
    CV_Y_BOGIE2_PITCH,
    CV_Y_BOGIE1_ACC,
    CV_Y_BOGIE2_ACC,
    CV_Y_VEL_BOGIE1,
    CV_Y_VEL_BOGIE2,
    CV_Y_SECONDARY_DEFLECTION1,
    CV_Y_SECONDARY_VELOCITY1 = CV_Y_SECONDARY_DEFLECTION1 + 2,
    CV_Y_COUNT = CV_Y_SECONDARY_VELOCITY1 + 2
} cv_output_row;

/* One cached step: G = [Phi Gamma] (n x (n + 10)), stored column by column. */
typedef struct {
    uint64_t h_bits; /* the exact bits of the step size h */
    uint64_t used;   /* last use, for least-recently-used replacement; 0 = empty */
    double G[CV_MAX_STATES * CV_MAX_AUG];
} cv_step_maps;

typedef struct {
    cv_params params;
    int n_modes, n_equipment, n_dof, n_states;
    double M[CV_MAX_DOF];                          /* diagonal */
    double K[CV_MAX_DOF * CV_MAX_DOF];             /* row-major n_dof x n_dof */
    double C[CV_MAX_DOF * CV_MAX_DOF];
    double Dw[CV_MAX_DOF * CV_N_TRACK];            /* n_dof x 4 */
    double Ddw[CV_MAX_DOF * CV_N_TRACK];
    double DF[CV_MAX_DOF * 2];                     /* n_dof x 2 */
    double A[CV_MAX_STATES * CV_MAX_STATES];       /* n_states x n_states */
    double B[CV_MAX_STATES * CV_N_INPUTS];         /* n_states x 10 */
    double Cy[CV_N_OUTPUTS * CV_MAX_STATES];       /* output rows, 24 x n_states */
    double Dy[CV_N_OUTPUTS * CV_N_INPUTS];         /* 24 x 10 */
    uint64_t clock;                                /* cache use counter */
    unsigned last;                                 /* cache slot of the last step */
    cv_step_maps cache[CV_CACHE_SIZE];
    double work[8 * CV_MAX_AUG * CV_MAX_AUG + 2 * CV_MAX_AUG + 2 * CV_MAX_AUG * CV_MAX_AUG];
} cv_model;

/* 0 if p satisfies the rules of VehicleParameters.__post_init__ and the FMU's (n_modes in
 * 0..4; the declared ranges of unused modes; sensor fractions in [0, 1]); else 1 with the
 * first broken rule in *issue, checked in the order of fmu/interface.py's
 * parameters_from_values (docs/design.md §7.2). With a carbody description the carbody's own
 * data were checked by cv_parse_carbody; the wheelsets must then lie inside the carbody,
 * x_s1 - l_w > 0 and x_s2 + l_w < L (VehicleParameters._check_carbody). */
int cv_check_params(const cv_params *p, cv_issue *issue);

/* First n roots of cosh(l) cos(l) = 1 (n <= CV_MAX_MODES). */
void cv_free_free_roots(int n, double *roots);

/* Y_i(x), i < n, of the free-free beam of length L (beam.py, cancellation-free form). */
void cv_mode_shapes(double x, double length, int n, double *y);

/* Parse the carbody resource (bytes, size; the format of fmu/native/carbody/spec.py's
 * carbody_resource) into *cb and compute the spline second derivatives: 0, or 1 with the
 * first broken rule in why. */
int cv_parse_carbody(const unsigned char *bytes, size_t size, cv_carbody *cb, char *why,
                     size_t why_size);

/* p's carbody fields, n_modes, frequencies and damping ratios from cb, and p->carbody = cb
 * (VehicleParameters.with_carbody). */
void cv_use_carbody(cv_params *p, const cv_carbody *cb);

/* phi_i(x), i < cb->n_modes: the beam shapes or the natural cubic spline (docs/design.md §2.8). */
void cv_carbody_shapes(const cv_carbody *cb, double x, double *y);

/* Assemble M, C, K, D_*, A, B and the output rows for valid parameters p (checked first:
 * returns the check's result). Empties the step cache. */
int cv_build(cv_model *m, const cv_params *p);

/* Static equilibrium on the track z (m) with held forces F (N): x0 = -A^{-1} B u_static,
 * u_static = [z, 0, F]. Returns 0, or 1 if A is singular. */
int cv_equilibrium(cv_model *m, const double *u, double *x0);

/* y_k = Cy_k x + Dy_k u (zero entries of Dy_k skipped). */
double cv_output(const cv_model *m, int k, const double *x, const double *u);

/* The step maps of size h (computed once per distinct bit pattern of h and cached).
 * Returns NULL if h is not finite and positive or its exponential cannot be formed. */
const double *cv_step_maps_for(cv_model *m, double h);

/* Step maps computed afresh into G (n_states x (n_states + 10), column by column): 0 or the
 * mat_expm error. */
int cv_compute_step_maps(cv_model *m, double h, double *G);

/* x_next = G [x; u] for the maps of cv_step_maps_for. */
void cv_advance(const cv_model *m, const double *G, const double *x, const double *u,
                double *x_next);

#endif
