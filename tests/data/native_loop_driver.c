/* Drives cosim/native_loop/loop.c without Python, for the ASan/UBSan run of the loop
 * (tests/test_native_loop.py): open, instantiate, initialise and run a native FMU in blocks
 * of FMI version 2 or 3 over heap arrays of exactly n + 1 rows, with one input of one step
 * replaced by a fault value when asked (the fuzz cases: nan, inf, -inf, 1e300, ...).
 *
 *   native_loop_driver BINARY VERSION TOKEN RESOURCES N FAULT_STEP FAULT_VALUE FAULT_INPUT
 *                      VR_IN(10, comma) VR_OUT(3, comma)
 *
 * FAULT_STEP < 0: no fault. FAULT_VALUE is read by strtod; FAULT_INPUT is its column 0..9.
 * Prints "ok <y[n][0]>" or "failed step <k> status <s> call <name>"; exit 0 either way
 * (everything freed), 2 on a load or instantiate error (message printed).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

typedef void nl_log_fn(void *, const char *, int, const char *, const char *);
typedef struct {
    void *vehicle, *controller, *source;
    long k_start, k_stop;
    const double *times;
    double h;
    double *u;
    long u_stride;
    int n_set;
    const unsigned *vr_in;
    double *y;
    int n_out;
    const unsigned *vr_out;
    int n_ctrl_in;
    const unsigned *ctrl_vr_in;
    const int *ctrl_cols;
    const unsigned *ctrl_vr_out;
    int ctrl_first;
    int n_src;
    const unsigned *src_vr_out;
    long fail_step;
    int fail_status, fail_fmu;
    const char *fail_call;
} nl_block;
void *nl_open(const char *, int, nl_log_fn *, void *, char *, size_t);
int nl_instantiate(void *, const char *, const char *, const char *, int);
int nl_setup_experiment(void *, double, double);
int nl_enter_initialization(void *);
int nl_exit_initialization(void *);
int nl_terminate(void *);
int nl_set_real(void *, const unsigned *, size_t, const double *);
int nl_get_real(void *, const unsigned *, size_t, double *);
void nl_close(void *);
int nl_run(nl_block *);

static int logged;
static void log_message(void *env, const char *instance, int status, const char *category,
                        const char *message) {
    (void)env;
    logged++;
    fprintf(stderr, "[%s %d %s] %s\n", instance, status, category, message);
}

static void parse(const char *text, unsigned *out, int n) {
    char *end;
    for (int i = 0; i < n; i++) {
        out[i] = (unsigned)strtoul(text, &end, 10);
        text = *end ? end + 1 : end;
    }
}

int main(int argc, char **argv) {
    if (argc != 11) return 3;
    char err[1024];
    void *f = nl_open(argv[1], atoi(argv[2]), log_message, NULL, err, sizeof err);
    if (!f) {
        printf("open failed: %s\n", err);
        return 2;
    }
    if (nl_instantiate(f, "driver", argv[3], argv[4], 0)) {
        printf("instantiate failed\n");
        nl_close(f);
        return 2;
    }
    long n = atol(argv[5]), fault_step = atol(argv[6]);
    double fault = strtod(argv[7], NULL);
    int fault_input = atoi(argv[8]);
    if (fault_input < 0 || fault_input > 9) fault_input = 0;
    unsigned vr_in[10], vr_out[3];
    parse(argv[9], vr_in, 10);
    parse(argv[10], vr_out, 3);
    double *u = (double *)calloc((size_t)(n + 1) * 10, sizeof(double));
    double *y = (double *)calloc((size_t)(n + 1) * 3, sizeof(double));
    double *t = (double *)malloc((size_t)(n + 1) * sizeof(double));
    for (long k = 0; k <= n; k++) {
        t[k] = 1e-3 * (double)k;
        for (int j = 0; j < 4; j++) u[10 * k + j] = 1e-3 * sin(t[k] * 20.0 - 0.4 * j);
    }
    if (fault_step >= 0 && fault_step < n) u[10 * fault_step + fault_input] = fault;
    int status = nl_setup_experiment(f, 0.0, t[n]) | nl_enter_initialization(f);
    status |= nl_set_real(f, vr_in, 8, u) | nl_exit_initialization(f);
    status |= nl_get_real(f, vr_out, 3, y) | nl_set_real(f, vr_in, 10, u);
    nl_block b = {0};
    b.vehicle = f;
    b.times = t;
    b.h = 1e-3;
    b.u = u;
    b.u_stride = 10;
    b.vr_in = vr_in;
    b.y = y;
    b.n_out = 3;
    b.vr_out = vr_out;
    b.n_set = fault_input >= 8 ? 10 : 8; /* a fault in a force: set the forces every step */
    int failed = status > 1;
    for (long start = 0; !failed && start < n; start += 1000) {
        b.k_start = start;
        b.k_stop = start + 1000 < n ? start + 1000 : n;
        failed = nl_run(&b);
    }
    if (failed)
        printf("failed step %ld status %d call %s logged %d\n", b.fail_step, b.fail_status,
               b.fail_call ? b.fail_call : "(setup)", logged);
    else
        printf("ok %.17g\n", y[3 * n]);
    if (!failed) nl_terminate(f);
    nl_close(f);
    free(u);
    free(y);
    free(t);
    return 0;
}
