/* The model core of the native CarbodyVertical FMU (docs/design.md §7.2). */
#include "carbody_model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "byte_codec.h"
#include "linalg.h"
#include "native_fp.h"

/* ------------------------------------------------------------------ parameters */

static int fail(cv_issue *issue, cv_param_id id, int index, double value, const char *rule) {
    if (issue) {
        issue->id = id;
        issue->index = index;
        issue->value = value;
        snprintf(issue->rule, sizeof issue->rule, "%s", rule);
    }
    return 1;
}

/* The scalar parameters and their rules, in value-reference order (cv_parameters.h). */
typedef struct {
    cv_param_id id;
    size_t offset; /* of the field in cv_params */
    int rule;
} cv_scalar;
#define CV_SCALAR_ROW(id, field, vr, rule) {CV_P_##id, offsetof(cv_params, field), rule},
static const cv_scalar scalars[] = {CV_SCALAR_PARAMETERS(CV_SCALAR_ROW)};
#define CV_N_SCALARS (sizeof scalars / sizeof scalars[0])

static double scalar_value(const cv_params *p, const cv_scalar *s) {
    double v;
    memcpy(&v, (const unsigned char *)p + s->offset, sizeof v);
    return v;
}

static int check_sensors(const cv_params *p, cv_issue *issue) {
    for (int i = 0; i < CV_N_SENSORS; i++) {
        double f = p->sensor_fraction[i];
        if (!(f >= 0.0 && f <= 1.0))
            return fail(issue, CV_P_SENSOR_FRACTION, i, f,
                        "must lie in [0, 1]: a fraction of the carbody length, 0 the leading end");
    }
    return 0;
}

int cv_check_params(const cv_params *p, cv_issue *issue) {
    /* The order of VehicleParameters.__post_init__, after the FMU's n_modes range: every scalar
     * finite, the modes finite, the positive scalars, the non-negative ones, the modes' rules. */
    char rule[256];
    const cv_carbody *cb = p->carbody;
    int max_modes = cb ? CV_MAX_MODES : CV_BEAM_MAX_MODES;
    if (p->n_modes < 0 || p->n_modes > max_modes)
        return fail(issue, CV_P_N_MODES, 0, p->n_modes,
                    cb ? "the number of flexible modes must be 0..12"
                       : "the number of bending modes must be 0..4");
    int n = p->n_modes;
    for (size_t k = 0; k < CV_N_SCALARS; k++) {
        double v = scalar_value(p, &scalars[k]);
        if (!isfinite(v)) return fail(issue, scalars[k].id, 0, v, "must be finite");
    }
    for (int i = 0; i < n; i++)
        if (!isfinite(p->frequency[i]))
            return fail(issue, CV_P_FREQUENCY, i, p->frequency[i], "must be finite");
    for (int i = 0; i < n; i++)
        if (!isfinite(p->damping_ratio[i]))
            return fail(issue, CV_P_DAMPING_RATIO, i, p->damping_ratio[i], "must be finite");
    for (size_t k = 0; k < CV_N_SCALARS; k++) {
        double v = scalar_value(p, &scalars[k]);
        if (scalars[k].rule == CV_RULE_POSITIVE && !(v > 0.0))
            return fail(issue, scalars[k].id, 0, v, "must be positive");
    }
    for (size_t k = 0; k < CV_N_SCALARS; k++) {
        double v = scalar_value(p, &scalars[k]);
        if (scalars[k].rule == CV_RULE_NON_NEGATIVE && v < 0.0)
            return fail(issue, scalars[k].id, 0, v, "must not be negative");
    }
    for (int i = 0; i < n; i++)
        if (!(p->frequency[i] > 0.0))
            return fail(issue, CV_P_FREQUENCY, i, p->frequency[i],
                        "bending frequencies must be positive (Hz)");
    for (int i = 0; i < n; i++)
        if (!(p->damping_ratio[i] >= 0.0 && p->damping_ratio[i] < 1.0))
            return fail(issue, CV_P_DAMPING_RATIO, i, p->damping_ratio[i],
                        "damping ratio must lie in [0, 1)");
    if (p->half_wheelbase >= p->bogie_half_spacing) {
        snprintf(rule, sizeof rule,
                 "must be smaller than bogie.half_spacing = %.17g (l_w < l_b), otherwise the "
                 "wheelsets of the two bogies overlap",
                 p->bogie_half_spacing);
        return fail(issue, CV_P_HALF_WHEELBASE, 0, p->half_wheelbase, rule);
    }
    if (cb) { /* the wheelsets under the carbody (VehicleParameters._check_carbody) */
        double x1 = cb->suspension[0], x2 = cb->suspension[1], lw = p->half_wheelbase;
        if (!(x1 - lw > 0.0 && x2 + lw < cb->length)) {
            snprintf(rule, sizeof rule,
                     "the outer wheelsets x_s1 - l_w = %.17g m and x_s2 + l_w = %.17g m must "
                     "lie inside the carbody, 0 ... L = %.17g m",
                     x1 - lw, x2 + lw, cb->length);
            return fail(issue, CV_P_HALF_WHEELBASE, 0, lw, rule);
        }
        return check_sensors(p, issue);
    }
    double reach = p->bogie_half_spacing + p->half_wheelbase;
    if (reach >= p->carbody_length / 2.0) {
        snprintf(rule, sizeof rule,
                 "the outer wheelsets must lie inside the carbody: bogie.half_spacing + "
                 "bogie.half_wheelbase = %.17g must be below L/2 = %.17g",
                 reach, p->carbody_length / 2.0);
        return fail(issue, CV_P_BOGIE_HALF_SPACING, 0, p->bogie_half_spacing, rule);
    }
    /* The declared ranges hold for every value, used or not (docs/design.md §6.1). */
    for (int i = n; i < CV_BEAM_MAX_MODES; i++)
        if (!(isfinite(p->frequency[i]) && p->frequency[i] > 0.0))
            return fail(issue, CV_P_FREQUENCY, i, p->frequency[i],
                        "bending frequencies must be positive and finite (Hz), also of unused "
                        "modes");
    for (int i = n; i < CV_BEAM_MAX_MODES; i++)
        if (!(p->damping_ratio[i] >= 0.0 && p->damping_ratio[i] < 1.0))
            return fail(issue, CV_P_DAMPING_RATIO, i, p->damping_ratio[i],
                        "damping ratio must lie in [0, 1), also of unused modes");
    return check_sensors(p, issue);
}

/* ------------------------------------------------------------------ beam modes (beam.py) */

static double root_function(double lam) {
    /* cosh l cos l = 1  <=>  cos l - 1/cosh l = 0 */
    double s, c, e = det_exp(lam);
    det_sincos(lam, &s, &c);
    return c - 2.0 / (e + 1.0 / e);
}

void cv_free_free_roots(int n, double *roots) {
    const double pi = 3.141592653589793;
    for (int i = 1; i <= n; i++) {
        /* Bisection to the last bit on [(i + 1/2) pi -+ 1/2], where the root is bracketed. */
        double lo = (i + 0.5) * pi - 0.5, hi = (i + 0.5) * pi + 0.5;
        double flo = root_function(lo);
        for (int it = 0; it < 200; it++) {
            double mid = 0.5 * (lo + hi);
            if (mid <= lo || mid >= hi) break;
            double fm = root_function(mid);
            if (fm == 0.0) {
                lo = hi = mid;
                break;
            }
            if ((fm < 0.0) == (flo < 0.0)) {
                lo = mid;
                flo = fm;
            } else {
                hi = mid;
            }
        }
        roots[i - 1] = 0.5 * (lo + hi);
    }
}

void cv_mode_shapes(double x, double length, int n, double *y) {
    double lam[CV_MAX_MODES];
    cv_free_free_roots(n, lam);
    for (int i = 0; i < n; i++) {
        double l = lam[i];
        double el = det_exp(l), eml = det_exp(-l), sl, cl;
        det_sincos(l, &sl, &cl);
        double sinh_l = 0.5 * (el - eml), cosh_l = 0.5 * (el + eml);
        double denom = sinh_l - sl;
        double sigma = (cosh_l - cl) / denom;
        /* 1 - sigma without cancellation (beam.py, Notes). */
        double one_minus_sigma = (cl - sl - eml) / denom;
        double u = (l / length) * x, su, cu;
        det_sincos(u, &su, &cu);
        double hyperbolic = 0.5 * (one_minus_sigma * det_exp(u) + (1.0 + sigma) * det_exp(-u));
        y[i] = hyperbolic + (cu - sigma * su);
    }
}

/* ------------------------------------------------------------------ carbody description */

/* Second derivatives of the natural cubic spline through y at x (S stations) into M: the
 * operations of model/spline.py in its order (docs/design.md §2.8). */
static void spline_second(int S, const double *x, const double *y, double *M) {
    double cp[CV_MAX_STATIONS], dp[CV_MAX_STATIONS];
    for (int k = 0; k < S; k++) M[k] = 0.0;
    if (S < 3) return;
    int m = S - 2;
    /* row r (station r + 1): sub h_r, diagonal 2 (h_r + h_{r+1}), super h_{r+1} */
#define H(k) (x[(k) + 1] - x[k])
#define SLOPE(k) ((y[(k) + 1] - y[k]) / H(k))
#define RHS(r) (6.0 * (SLOPE((r) + 1) - SLOPE(r)))
#define DIAG(r) (2.0 * (H(r) + H((r) + 1)))
    double b = DIAG(0);
    cp[0] = H(1) / b;
    dp[0] = RHS(0) / b;
    for (int r = 1; r < m; r++) {
        b = DIAG(r) - H(r) * cp[r - 1];
        cp[r] = H(r + 1) / b;
        dp[r] = (RHS(r) - H(r) * dp[r - 1]) / b;
    }
    M[m] = dp[m - 1];
    for (int r = m - 2; r >= 0; r--) M[r + 1] = dp[r] - cp[r] * M[r + 2];
#undef H
#undef SLOPE
#undef RHS
#undef DIAG
}

void cv_carbody_shapes(const cv_carbody *cb, double x, double *y) {
    int S = cb->n_stations;
    if (S == 0) {
        cv_mode_shapes(x, cb->length, cb->n_modes, y);
        return;
    }
    const double *xs = cb->station;
    int lo = 0, hi = S - 1; /* k: the last station with xs[k] <= x, clipped to 0 .. S - 2 */
    while (hi - lo > 1) {
        int mid = lo + (hi - lo) / 2;
        if (xs[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    int k = lo;
    double h = xs[k + 1] - xs[k], t = x - xs[k], u = xs[k + 1] - x;
    for (int i = 0; i < cb->n_modes; i++) {
        double mk = cb->second[i][k], mk1 = cb->second[i][k + 1];
        double yk = cb->value[i][k], yk1 = cb->value[i][k + 1];
        double cubic = (mk * (u * u * u) + mk1 * (t * t * t)) / (6.0 * h);
        y[i] = cubic + (yk / h - mk * h / 6.0) * u + (yk1 / h - mk1 * h / 6.0) * t;
    }
}

void cv_use_carbody(cv_params *p, const cv_carbody *cb) {
    p->carbody = cb;
    p->carbody_mass = cb->mass;
    p->carbody_pitch_inertia = cb->pitch_inertia;
    p->carbody_length = cb->length;
    p->bogie_half_spacing = (cb->suspension[1] - cb->suspension[0]) / 2.0;
    p->n_modes = cb->n_modes;
    for (int i = 0; i < cb->n_modes; i++) {
        p->frequency[i] = cb->frequency[i];
        p->damping_ratio[i] = cb->damping_ratio[i];
    }
}

static int bad(char *why, size_t size, const char *fmt, double v) {
    snprintf(why, size, fmt, v);
    return 1;
}

#define CB_HEAD 40 /* magic, version, kind, N, S, E */
#define CB_RIGID 6

static int parse_rigid(const unsigned char *p, cv_carbody *cb, char *why, size_t size) {
    double *f[CB_RIGID] = {&cb->mass,           &cb->pitch_inertia, &cb->length,
                           &cb->centre_of_mass, &cb->suspension[0], &cb->suspension[1]};
    for (int i = 0; i < CB_RIGID; i++) {
        *f[i] = le_get_f64(p + 8 * i);
        if (!isfinite(*f[i])) return bad(why, size, "rigid-body value %g is not finite", *f[i]);
    }
    if (!(cb->mass > 0.0)) return bad(why, size, "mass = %.17g kg must be positive", cb->mass);
    if (!(cb->pitch_inertia > 0.0))
        return bad(why, size, "pitch inertia = %.17g kg m2 must be positive", cb->pitch_inertia);
    if (!(cb->length > 0.0)) return bad(why, size, "length = %.17g m must be positive", cb->length);
    if (!(cb->centre_of_mass > 0.0 && cb->centre_of_mass < cb->length))
        return bad(why, size, "centre of mass = %.17g m must lie in 0 < x_c < L",
                   cb->centre_of_mass);
    if (!(0.0 <= cb->suspension[0] && cb->suspension[0] < cb->suspension[1] &&
          cb->suspension[1] <= cb->length))
        return bad(why, size, "suspension points (x_s1 = %.17g m): need 0 <= x_s1 < x_s2 <= L",
                   cb->suspension[0]);
    return 0;
}

static int parse_modes(const unsigned char *p, cv_carbody *cb, char *why, size_t size) {
    for (int i = 0; i < cb->n_modes; i++, p += 24) {
        double f = cb->frequency[i] = le_get_f64(p);
        double xi = cb->damping_ratio[i] = le_get_f64(p + 8);
        double mi = cb->modal_mass[i] = le_get_f64(p + 16);
        if (!(isfinite(f) && f > 0.0))
            return bad(why, size, "a mode frequency = %.17g Hz must be positive and finite", f);
        if (!(xi >= 0.0 && xi < 1.0))
            return bad(why, size, "a damping ratio = %.17g must lie in [0, 1)", xi);
        if (!(isfinite(mi) && mi > 0.0))
            return bad(why, size, "a modal mass = %.17g kg must be positive and finite", mi);
    }
    return 0;
}

static int parse_stations(const unsigned char *p, cv_carbody *cb, char *why, size_t size) {
    int S = cb->n_stations;
    for (int k = 0; k < S; k++) {
        double x = cb->station[k] = le_get_f64(p + 8 * k);
        if (!isfinite(x) || (k > 0 && !(x > cb->station[k - 1])))
            return bad(why, size, "station %.17g m: stations must be finite, strictly increasing",
                       x);
    }
    double tol = 1e-9 * cb->length;
    if (S > 0 && (fabs(cb->station[0]) > tol || fabs(cb->station[S - 1] - cb->length) > tol))
        return bad(why, size, "stations end at %.17g m: they must run from 0 to L",
                   cb->station[S - 1]);
    p += 8 * (size_t)S;
    for (int i = 0; i < cb->n_modes; i++) {
        int nonzero = 0;
        for (int k = 0; k < S; k++, p += 8) {
            double v = cb->value[i][k] = le_get_f64(p);
            if (!isfinite(v)) return bad(why, size, "shape value %g is not finite", v);
            nonzero |= v != 0.0;
        }
        if (S > 0 && !nonzero)
            return bad(why, size, "the shape of mode %.0f is zero at every station", i + 1.0);
        spline_second(S, cb->station, cb->value[i], cb->second[i]);
    }
    return 0;
}

static int parse_equipment(const unsigned char *p, cv_carbody *cb, char *why, size_t size) {
    for (int k = 0; k < cb->n_equipment; k++, p += 32) {
        double m = cb->eq_mass[k] = le_get_f64(p), c = cb->eq_damping[k] = le_get_f64(p + 16);
        double s = cb->eq_stiffness[k] = le_get_f64(p + 8), x = cb->eq_position[k] = le_get_f64(p + 24);
        if (!(isfinite(m) && m > 0.0))
            return bad(why, size, "equipment mass = %.17g kg must be positive and finite", m);
        if (!(isfinite(s) && s > 0.0))
            return bad(why, size, "equipment stiffness = %.17g N/m must be positive and finite", s);
        if (!(isfinite(c) && c >= 0.0))
            return bad(why, size, "equipment damping = %.17g N s/m must be finite, >= 0", c);
        if (!(x >= 0.0 && x <= cb->length))
            return bad(why, size, "equipment position = %.17g m must lie in 0 ... L", x);
    }
    return 0;
}

int cv_parse_carbody(const unsigned char *b, size_t size, cv_carbody *cb, char *why,
                     size_t why_size) {
    memset(cb, 0, sizeof *cb);
    if (size < CB_HEAD + 8 || memcmp(b, "CVCARBD1", 8) != 0 || le_get_u64(b + 8) != 1u) {
        snprintf(why, why_size, "not a carbody file of this FMU (bad header)");
        return 1;
    }
    uint64_t N = le_get_u64(b + 16), S = le_get_u64(b + 24), E = le_get_u64(b + 32);
    if (N > CV_MAX_MODES || E > CV_MAX_EQUIPMENT || S == 1 || S > CV_MAX_STATIONS) {
        snprintf(why, why_size,
                 "%llu modes, %llu stations, %llu equipment items: this FMU takes 0..%d modes, "
                 "0 (beam shapes) or 2..%d stations and 0..%d items",
                 (unsigned long long)N, (unsigned long long)S, (unsigned long long)E,
                 CV_MAX_MODES, CV_MAX_STATIONS, CV_MAX_EQUIPMENT);
        return 1;
    }
    size_t body = 8 * (CB_RIGID + 3 * N + S + N * S + 4 * E);
    if (size != CB_HEAD + body + 8) {
        snprintf(why, why_size, "%zu bytes where %zu are due (truncated or too long)", size,
                 CB_HEAD + body + 8);
        return 1;
    }
    if (le_get_u64(b + size - 8) != fnv1a64(b, size - 8)) {
        snprintf(why, why_size, "checksum mismatch (damaged)");
        return 1;
    }
    cb->n_modes = (int)N;
    cb->n_stations = (int)S;
    cb->n_equipment = (int)E;
    const unsigned char *p = b + CB_HEAD;
    if (parse_rigid(p, cb, why, why_size)) return 1;
    p += 8 * CB_RIGID;
    if (parse_modes(p, cb, why, why_size)) return 1;
    p += 24 * N;
    if (parse_stations(p, cb, why, why_size)) return 1;
    p += 8 * (S + N * S);
    return parse_equipment(p, cb, why, why_size);
}

/* ------------------------------------------------------------------ assembly (vehicle.py) */

/* a_body(x) = [1, x_c - x, phi_1(x) .. phi_n(x), 0 ...]; x_c = L/2, phi_i = Y_i for the beam. */
static void carbody_point(const cv_model *m, double x, double *row) {
    int N = m->n_dof;
    const cv_carbody *cb = m->params.carbody;
    for (int k = 0; k < N; k++) row[k] = 0.0;
    row[0] = 1.0;
    if (cb) {
        row[1] = cb->centre_of_mass - x;
        cv_carbody_shapes(cb, x, row + 2);
        return;
    }
    row[1] = m->params.carbody_length / 2.0 - x;
    cv_mode_shapes(x, m->params.carbody_length, m->n_modes, row + 2);
}

static double bogie_position(const cv_params *p, int bogie) {
    if (p->carbody) return p->carbody->suspension[bogie - 1];
    double c = p->carbody_length / 2.0;
    return bogie == 1 ? c - p->bogie_half_spacing : c + p->bogie_half_spacing;
}

/* z = z_tj + (x_j - x) theta_tj */
static void bogie_point(const cv_model *m, int bogie, double x, double *row) {
    int N = m->n_dof, i = 2 + m->n_modes + 2 * (bogie - 1);
    for (int k = 0; k < N; k++) row[k] = 0.0;
    row[i] = 1.0;
    row[i + 1] = bogie_position(&m->params, bogie) - x;
}

static void add_outer(int N, double *K, double k, const double *a) {
    for (int r = 0; r < N; r++)
        for (int c = 0; c < N; c++) K[r * N + c] += k * (a[r] * a[c]);
}

static void secondary_rows(const cv_model *m, double rel[2][CV_MAX_DOF]) {
    double cb[CV_MAX_DOF], bp[CV_MAX_DOF];
    for (int j = 0; j < 2; j++) {
        double xj = bogie_position(&m->params, j + 1);
        carbody_point(m, xj, cb);
        bogie_point(m, j + 1, xj, bp);
        for (int k = 0; k < m->n_dof; k++) rel[j][k] = cb[k] - bp[k];
    }
}

/* Output row k: acceleration rows^T y'' = rows^T (A[N:] x + B[N:] u). */
static void acceleration_row(cv_model *m, int k, const double *row) {
    int N = m->n_dof, n = m->n_states;
    double *c = m->Cy + k * n, *d = m->Dy + k * CV_N_INPUTS;
    for (int j = 0; j < n; j++) c[j] = 0.0;
    for (int j = 0; j < CV_N_INPUTS; j++) d[j] = 0.0;
    for (int i = 0; i < N; i++) {
        double r = row[i];
        for (int j = 0; j < n; j++) c[j] += r * m->A[(N + i) * n + j];
        for (int j = 0; j < CV_N_INPUTS; j++) d[j] += r * m->B[(N + i) * CV_N_INPUTS + j];
    }
}

/* Output row k: displacement (offset 0) or velocity (offset N) rows^T [y; y']. */
static void state_row(cv_model *m, int k, const double *row, int offset) {
    int N = m->n_dof, n = m->n_states;
    double *c = m->Cy + k * n, *d = m->Dy + k * CV_N_INPUTS;
    for (int j = 0; j < n; j++) c[j] = 0.0;
    for (int j = 0; j < CV_N_INPUTS; j++) d[j] = 0.0;
    if (row)
        for (int i = 0; i < N; i++) c[offset + i] = row[i];
}

static void unit_row(const cv_model *m, int i, double *row) {
    for (int k = 0; k < m->n_dof; k++) row[k] = 0.0;
    row[i] = 1.0;
}

static void build_outputs(cv_model *m) {
    const cv_params *p = &m->params;
    int N = m->n_dof, n = m->n_modes, i1 = 2 + n;
    double l1 = bogie_position(p, 1), l2 = bogie_position(p, 2);
    double row[CV_MAX_DOF], rel[2][CV_MAX_DOF];
    carbody_point(m, p->carbody_length / 2.0, row);
    acceleration_row(m, CV_Y_ACC_CENTRE, row);
    carbody_point(m, l1, row);
    acceleration_row(m, CV_Y_ACC_BOGIE1, row);
    carbody_point(m, l2, row);
    acceleration_row(m, CV_Y_ACC_BOGIE2, row);
    for (int s = 0; s < CV_N_SENSORS; s++) {
        carbody_point(m, p->sensor_fraction[s] * p->carbody_length, row);
        acceleration_row(m, CV_Y_SENSOR_ACC1 + s, row);
    }
    unit_row(m, 0, row);
    state_row(m, CV_Y_CARBODY_Z, row, 0);
    unit_row(m, 1, row);
    state_row(m, CV_Y_CARBODY_PITCH, row, 0);
    for (int q = 0; q < CV_N_FLEX_OUTPUTS; q++) { /* q_i beyond n_modes reads 0 */
        if (q < n) unit_row(m, 2 + q, row);
        state_row(m, CV_Y_FLEX_Q1 + q, q < n ? row : NULL, 0);
    }
    for (int b = 0; b < 4; b++) {
        unit_row(m, i1 + b, row);
        state_row(m, CV_Y_BOGIE1_Z + b, row, 0);
    }
    for (int j = 0; j < 2; j++) {
        bogie_point(m, j + 1, bogie_position(p, j + 1), row);
        acceleration_row(m, CV_Y_BOGIE1_ACC + j, row);
    }
    carbody_point(m, l1, row);
    state_row(m, CV_Y_VEL_BOGIE1, row, N);
    carbody_point(m, l2, row);
    state_row(m, CV_Y_VEL_BOGIE2, row, N);
    secondary_rows(m, rel);
    for (int j = 0; j < 2; j++) {
        state_row(m, CV_Y_SECONDARY_DEFLECTION1 + j, rel[j], 0);
        state_row(m, CV_Y_SECONDARY_VELOCITY1 + j, rel[j], N);
    }
}

int cv_build(cv_model *m, const cv_params *p) {
    if (cv_check_params(p, NULL)) return 1;
    m->params = *p;
    const cv_carbody *cb = p->carbody;
    int n = m->n_modes = p->n_modes;
    int ne = m->n_equipment = cb ? cb->n_equipment : 0;
    int N = m->n_dof = 6 + n + ne;
    int ns = m->n_states = 2 * N;
    double modal[CV_MAX_MODES]; /* m_i: m_b for the beam (docs/design.md §2.2) */
    for (int i = 0; i < n; i++) modal[i] = cb ? cb->modal_mass[i] : p->carbody_mass;

    m->M[0] = p->carbody_mass;
    m->M[1] = p->carbody_pitch_inertia;
    for (int i = 0; i < n; i++) m->M[2 + i] = modal[i];
    for (int b = 0; b < 2; b++) {
        m->M[2 + n + 2 * b] = p->bogie_mass;
        m->M[3 + n + 2 * b] = p->bogie_pitch_inertia;
    }
    memset(m->K, 0, sizeof m->K);
    memset(m->C, 0, sizeof m->C);
    memset(m->Dw, 0, sizeof m->Dw);
    memset(m->Ddw, 0, sizeof m->Ddw);
    memset(m->DF, 0, sizeof m->DF);

    /* Secondary suspensions and actuators: carbody above bogie j <-> bogie j centre. */
    double rel[2][CV_MAX_DOF];
    secondary_rows(m, rel);
    for (int j = 0; j < 2; j++) {
        add_outer(N, m->K, p->secondary_stiffness, rel[j]);
        add_outer(N, m->C, p->secondary_damping, rel[j]);
        for (int k = 0; k < N; k++) m->DF[k * 2 + j] = rel[j][k];
    }
    /* Primary suspensions: bogie point above wheelset j <-> the track under it. */
    double l1 = bogie_position(p, 1), l2 = bogie_position(p, 2), lw = p->half_wheelbase;
    double xw[CV_N_TRACK] = {l1 - lw, l1 + lw, l2 - lw, l2 + lw};
    for (int j = 0; j < CV_N_TRACK; j++) {
        double a[CV_MAX_DOF];
        bogie_point(m, j < 2 ? 1 : 2, xw[j], a);
        add_outer(N, m->K, p->primary_stiffness, a);
        add_outer(N, m->C, p->primary_damping, a);
        for (int k = 0; k < N; k++) {
            m->Dw[k * CV_N_TRACK + j] = p->primary_stiffness * a[k];
            m->Ddw[k * CV_N_TRACK + j] = p->primary_damping * a[k];
        }
    }
    /* Modal stiffness m_i w^2 and damping 2 m_i xi w of the flexible modes. */
    for (int i = 0; i < n; i++) {
        double w = 2.0 * 3.141592653589793 * p->frequency[i];
        m->K[(2 + i) * N + 2 + i] += modal[i] * (w * w);
        m->C[(2 + i) * N + 2 + i] += 2.0 * modal[i] * p->damping_ratio[i] * w;
    }
    /* Suspended equipment k: carbody point at x_e <-> z_ek (docs/design.md §2.9). */
    for (int k = 0; k < ne; k++) {
        double rel[CV_MAX_DOF];
        carbody_point(m, cb->eq_position[k], rel);
        rel[6 + n + k] -= 1.0;
        add_outer(N, m->K, cb->eq_stiffness[k], rel);
        add_outer(N, m->C, cb->eq_damping[k], rel);
        m->M[6 + n + k] = cb->eq_mass[k];
    }

    /* x = [y, y']: A = [[0, I], [-M^-1 K, -M^-1 C]], B = [[0], [M^-1 [D_w D_dw D_F]]]. */
    memset(m->A, 0, sizeof m->A);
    memset(m->B, 0, sizeof m->B);
    for (int i = 0; i < N; i++) {
        double minv = 1.0 / m->M[i];
        m->A[i * ns + N + i] = 1.0;
        for (int j = 0; j < N; j++) {
            m->A[(N + i) * ns + j] = -(minv * m->K[i * N + j]);
            m->A[(N + i) * ns + N + j] = -(minv * m->C[i * N + j]);
        }
        double *b = m->B + (N + i) * CV_N_INPUTS;
        for (int j = 0; j < CV_N_TRACK; j++) {
            b[j] = minv * m->Dw[i * CV_N_TRACK + j];
            b[CV_N_TRACK + j] = minv * m->Ddw[i * CV_N_TRACK + j];
        }
        for (int j = 0; j < 2; j++) b[2 * CV_N_TRACK + j] = minv * m->DF[i * 2 + j];
    }
    build_outputs(m);
    m->clock = 0;
    m->last = 0;
    for (int c = 0; c < CV_CACHE_SIZE; c++) m->cache[c].used = 0;
    return 0;
}

int cv_equilibrium(cv_model *m, const double *u, double *x0) {
    int ns = m->n_states;
    int piv[CV_MAX_STATES];
    double *lu = m->work, *rhs = m->work + CV_MAX_STATES * CV_MAX_STATES;
    double us[CV_N_INPUTS];
    for (int j = 0; j < CV_N_INPUTS; j++) us[j] = u[j];
    for (int j = 0; j < CV_N_TRACK; j++) us[CV_N_TRACK + j] = 0.0; /* at rest: dz = 0 */
    memcpy(lu, m->A, (size_t)ns * ns * sizeof(double));
    for (int i = 0; i < ns; i++) {
        double s = 0.0;
        for (int j = 0; j < CV_N_INPUTS; j++) s += m->B[i * CV_N_INPUTS + j] * us[j];
        rhs[i] = s;
    }
    if (mat_lu(ns, lu, piv)) return 1;
    mat_lu_solve(ns, lu, piv, 1, rhs);
    for (int i = 0; i < ns; i++) x0[i] = -rhs[i];
    return 0;
}

double cv_output(const cv_model *m, int k, const double *x, const double *u) {
    int n = m->n_states;
    const double *c = m->Cy + k * n, *d = m->Dy + k * CV_N_INPUTS;
    double y = 0.0;
    for (int j = 0; j < n; j++) y += c[j] * x[j];
    /* Structural zeros skipped: an output reads no input it does not depend on (the
     * ModelStructure), so a non-finite input elsewhere cannot reach it as 0 * NaN. */
    for (int j = 0; j < CV_N_INPUTS; j++)
        if (d[j] != 0.0) y += d[j] * u[j];
    return y;
}

/* ------------------------------------------------------------------ exact step (discrete.py) */

int cv_compute_step_maps(cv_model *m, double h, double *G) {
    int n = m->n_states, na = n + CV_N_INPUTS;
    double *gen = m->work + 8 * CV_MAX_AUG * CV_MAX_AUG + 2 * CV_MAX_AUG;
    double *E = gen + CV_MAX_AUG * CV_MAX_AUG;
    /* Augmented generator [[A h, B h], [0, S h]], S: the z block integrates the dz block. */
    memset(gen, 0, (size_t)na * na * sizeof(double));
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) gen[i * na + j] = m->A[i * n + j] * h;
        for (int j = 0; j < CV_N_INPUTS; j++) gen[i * na + n + j] = m->B[i * CV_N_INPUTS + j] * h;
    }
    for (int j = 0; j < CV_N_TRACK; j++) gen[(n + j) * na + n + CV_N_TRACK + j] = h;
    int rc = mat_expm(na, gen, E, m->work);
    if (rc) return rc;
    for (int j = 0; j < na; j++) /* top n rows, column by column */
        for (int i = 0; i < n; i++) G[j * n + i] = E[i * na + j];
    return 0;
}

const double *cv_step_maps_for(cv_model *m, double h) {
    if (!(isfinite(h) && h > 0.0)) return NULL;
    uint64_t bits;
    memcpy(&bits, &h, sizeof bits);
    cv_step_maps *last = &m->cache[m->last % CV_CACHE_SIZE];
    if (last->used && last->h_bits == bits) { /* a constant step: no search */
        last->used = ++m->clock;
        return last->G;
    }
    cv_step_maps *slot = NULL, *oldest = &m->cache[0];
    for (int c = 0; c < CV_CACHE_SIZE; c++) {
        cv_step_maps *e = &m->cache[c];
        if (e->used && e->h_bits == bits) {
            slot = e;
            break;
        }
        if (e->used < oldest->used) oldest = e;
    }
    if (!slot) {
        if (cv_compute_step_maps(m, h, oldest->G)) {
            oldest->used = 0;
            return NULL;
        }
        slot = oldest;
        slot->h_bits = bits;
    }
    slot->used = ++m->clock;
    m->last = (unsigned)(slot - m->cache);
    return slot->G;
}

void cv_advance(const cv_model *m, const double *G, const double *x, const double *u,
                double *x_next) {
    int n = m->n_states, cols = n + CV_N_INPUTS, i = 0;
    double v[CV_MAX_AUG];
    memcpy(v, x, (size_t)n * sizeof(double));
    memcpy(v + n, u, CV_N_INPUTS * sizeof(double));
    /* Rows in blocks held in registers, columns in order: every x_next[i] is the sum over j
     * in ascending order (the same bits as a plain loop, whatever the vector width). Blocks
     * of 8 rows keep four independent vector add chains in flight. */
    for (; i + 8 <= n; i += 8) {
        double a[8] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
        const double *g = G + i;
        for (int j = 0; j < cols; j++, g += n) {
            double vj = v[j];
            for (int r = 0; r < 8; r++) a[r] += g[r] * vj;
        }
        for (int r = 0; r < 8; r++) x_next[i + r] = a[r];
    }
    for (; i + 4 <= n; i += 4) {
        double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
        const double *g = G + i;
        for (int j = 0; j < cols; j++, g += n) {
            double vj = v[j];
            a0 += g[0] * vj;
            a1 += g[1] * vj;
            a2 += g[2] * vj;
            a3 += g[3] * vj;
        }
        x_next[i] = a0;
        x_next[i + 1] = a1;
        x_next[i + 2] = a2;
        x_next[i + 3] = a3;
    }
    for (; i < n; i += 2) { /* n is even: 2 (6 + n_modes + n_equipment) */
        double a0 = 0.0, a1 = 0.0;
        const double *g = G + i;
        for (int j = 0; j < cols; j++, g += n) {
            a0 += g[0] * v[j];
            a1 += g[1] * v[j];
        }
        x_next[i] = a0;
        x_next[i + 1] = a1;
    }
}
