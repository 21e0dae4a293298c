/* Test-only entry points into the native model core (tests/test_native_core.py loads this
 * library with ctypes). Not part of any FMU. */
#include <stdlib.h>
#include <string.h>

#include "carbody_model.h"
#include "linalg.h"

#if defined(_WIN32)
#define PROBE __declspec(dllexport)
#else
#define PROBE __attribute__((visibility("default")))
#endif

/* A, B, C, D of a built model into the caller's arrays (row-major, as the model holds them). */
static void copy_state_space(const cv_model *m, int *n_states, double *A, double *B, double *C,
                             double *D) {
    int ns = *n_states = m->n_states;
    memcpy(A, m->A, sizeof(double) * (size_t)ns * ns);
    memcpy(B, m->B, sizeof(double) * (size_t)ns * CV_N_INPUTS);
    memcpy(C, m->Cy, sizeof(double) * (size_t)CV_N_OUTPUTS * ns);
    memcpy(D, m->Dy, sizeof(double) * (size_t)CV_N_OUTPUTS * CV_N_INPUTS);
}

/* pv: the Real parameters in FMU order (the CV_N_SCALAR_PARAMETERS scalars, 4 frequencies,
 * 4 damping ratios), then the 3 sensor fractions sensor.fraction[1..3]. */
static void params(const double *pv, int n_modes, cv_params *p) {
    memset(p, 0, sizeof *p);
    int k = 0;
#define PROBE_COPY(id, field, vr, rule) p->field = pv[k++];
    CV_SCALAR_PARAMETERS(PROBE_COPY)
#undef PROBE_COPY
    p->n_modes = n_modes;
    for (int i = 0; i < CV_BEAM_MAX_MODES; i++) {
        p->frequency[i] = pv[k + i];
        p->damping_ratio[i] = pv[k + CV_BEAM_MAX_MODES + i];
    }
    k += 2 * CV_BEAM_MAX_MODES;
    for (int i = 0; i < CV_N_SENSORS; i++) p->sensor_fraction[i] = pv[k + i];
}

PROBE int probe_check(const double *pv, int n_modes, int *id, int *index, double *value,
                      char *rule, int rule_size) {
    cv_params p;
    cv_issue issue;
    params(pv, n_modes, &p);
    int bad = cv_check_params(&p, &issue);
    if (bad) {
        *id = (int)issue.id;
        *index = issue.index;
        *value = issue.value;
        strncpy(rule, issue.rule, (size_t)rule_size - 1);
        rule[rule_size - 1] = '\0';
    }
    return bad;
}

/* A (ns x ns), B (ns x 10), C (24 x ns), D (24 x 10), row-major. */
PROBE int probe_state_space(const double *pv, int n_modes, double *A, double *B, double *C,
                            double *D, int *n_states) {
    cv_params p;
    params(pv, n_modes, &p);
    cv_model *m = (cv_model *)calloc(1, sizeof *m);
    if (!m) return -1;
    int rc = cv_build(m, &p);
    if (rc == 0) {
        copy_state_space(m, n_states, A, B, C, D);
    }
    free(m);
    return rc;
}

/* G = [Phi Gamma] (ns x (ns + 10)) column by column, as the FMU steps with it. */
PROBE int probe_step_maps(const double *pv, int n_modes, double h, double *G) {
    cv_params p;
    params(pv, n_modes, &p);
    cv_model *m = (cv_model *)calloc(1, sizeof *m);
    if (!m) return -1;
    int rc = cv_build(m, &p);
    if (rc == 0) rc = cv_compute_step_maps(m, h, G);
    free(m);
    return rc;
}

PROBE int probe_equilibrium(const double *pv, int n_modes, const double *u, double *x0) {
    cv_params p;
    params(pv, n_modes, &p);
    cv_model *m = (cv_model *)calloc(1, sizeof *m);
    if (!m) return -1;
    int rc = cv_build(m, &p);
    if (rc == 0) rc = cv_equilibrium(m, u, x0);
    free(m);
    return rc;
}

PROBE int probe_expm(int n, const double *a, double *e) {
    double *work = (double *)malloc(sizeof(double) * MAT_EXPM_WORK(n));
    if (!work) return -1;
    int rc = mat_expm(n, a, e, work);
    free(work);
    return rc;
}

PROBE void probe_roots(int n, double *roots) { cv_free_free_roots(n, roots); }

PROBE void probe_mode_shapes(double x, double length, int n, double *y) {
    cv_mode_shapes(x, length, n, y);
}

PROBE double probe_exp(double x) { return det_exp(x); }

PROBE void probe_sincos(double x, double *s, double *c) { det_sincos(x, s, c); }

/* A carbody build's model: pv as above for the bogies, suspensions and sensors; the carbody
 * fields, modes and bogie positions from the resource bytes (as carbody_fmu.c does). */
static cv_carbody *carbody_params(const double *pv, const unsigned char *bytes, size_t size,
                                  cv_params *p, char *why, int why_size) {
    cv_carbody *cb = (cv_carbody *)calloc(1, sizeof *cb);
    if (!cb) return NULL;
    if (cv_parse_carbody(bytes, size, cb, why, (size_t)why_size)) {
        free(cb);
        return NULL;
    }
    params(pv, 0, p);
    cv_use_carbody(p, cb);
    return cb;
}

/* 0 and the state space as probe_state_space; 1 with why if the bytes are refused; 2 if the
 * parameters are; -1 out of memory. */
PROBE int probe_carbody_state_space(const double *pv, const unsigned char *bytes, size_t size,
                                    double *A, double *B, double *C, double *D, int *n_states,
                                    char *why, int why_size) {
    cv_params p;
    cv_carbody *cb = carbody_params(pv, bytes, size, &p, why, why_size);
    if (!cb) return 1;
    cv_model *m = (cv_model *)calloc(1, sizeof *m);
    if (!m) {
        free(cb);
        return -1;
    }
    int rc = cv_build(m, &p) ? 2 : 0;
    if (rc == 0) {
        copy_state_space(m, n_states, A, B, C, D);
    }
    free(m);
    free(cb);
    return rc;
}

/* phi_i(x) of the resource's carbody: 0, or 1 with why. */
PROBE int probe_carbody_shapes(const unsigned char *bytes, size_t size, double x, double *y,
                               char *why, int why_size) {
    cv_carbody *cb = (cv_carbody *)calloc(1, sizeof *cb);
    if (!cb) return -1;
    int rc = cv_parse_carbody(bytes, size, cb, why, (size_t)why_size);
    if (rc == 0) cv_carbody_shapes(cb, x, y);
    free(cb);
    return rc;
}

