/* Call-sequence fuzz of the native CarbodyVertical FMU (tests/test_native_robustness.py).
 *
 * Built together with the FMU's sources under AddressSanitizer and UBSan, with FUZZ_FMI = 2
 * or 3. Runs N random FMI calls with random arguments (wrong-state calls, NaNs, absurd step
 * sizes, NULL pointers, unknown value references, corrupted serialised states) against a
 * few instances and checks every returned status against an oracle of the rules of
 * docs/design.md §7.4. Prints "fuzz: N calls ok" and exits 0, or names the first mismatch
 * and exits 1. Usage: native_fuzz SEED N
 *
 * With FUZZ_CARBODY_DATA = 1: a carbody build (docs/design.md §7.1) whose resources/ directory
 * is FMU_TEST_RESOURCES (ending in '/'); its description's parameters (flex.n_modes here) are
 * calculated, so setting them is an Error in every state, and the knobs are tunable ones.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if FUZZ_FMI == 3
#include "fmi3Functions.h"
#else
#include "fmi2Functions.h"
#endif
#include "fmu_variables.h"

/* ------------------------------------------------------------------ random numbers */
static uint64_t rng_state;
static uint64_t next_u64(void) { /* splitmix64 */
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static int pick(int n) { return (int)(next_u64() % (uint64_t)n); }
static double uniform(void) { return (double)(next_u64() >> 11) * 0x1.0p-53; }

/* ------------------------------------------------------------------ logging */
static int logged_status = -1;
static int bad_message = 0;

static void check_message(const char *category, const char *message) {
    if (!category || !message) bad_message = 1;
#if FUZZ_FMI != 3
    /* FMI 2: every '%' doubled (hosts use the message as a printf format). */
    for (const char *c = message; c && *c; c++) {
        if (*c == '%') {
            if (c[1] != '%') bad_message = 1;
            c++;
        }
    }
#endif
}

#if FUZZ_FMI == 3
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message) {
    (void)env;
    if ((int)status > logged_status) logged_status = (int)status;
    check_message(category, message);
}
#else
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    (void)name;
    if ((int)status > logged_status) logged_status = (int)status;
    check_message(category, message);
}
static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
#endif

/* ------------------------------------------------------------------ oracle */
enum { OK = 0, DISCARD = 2, ERROR = 3 };
enum { NONE = 0, INSTANTIATED = 1, INIT = 2, STEP = 4, TERMINATED = 8, FAILED = 16 };

/* Parameters the fuzz changes, with values and whether each is valid. */
typedef struct {
    unsigned vr;
    int integer; /* 0 Real, 1 Integer, 2 Boolean */
    int n;
    double values[4];
} knob;
#ifndef FUZZ_CARBODY_DATA
#define FUZZ_CARBODY_DATA 0
#endif
#if FUZZ_CARBODY_DATA
/* The same roles by index: [0] 3 values, 1 valid; [4] its second invalid; [5] the Integer
 * flex.n_modes, calculated here; [6] the Boolean slope estimate. l_w = 4 m puts the outer
 * wheelset ahead of the carbody (x_s1 = 3.2 m, tests.native_support.fe_with_equipment). */
static const knob KNOBS[] = {
    {VR_SECONDARY_DAMPING, 0, 3, {2.0e4, -5.0, NAN}},
    {VR_PRIMARY_DAMPING, 0, 2, {10.0, -1.0}},
    {VR_BOGIE_HALF_WHEELBASE, 0, 2, {1.5, 4.0}},
    {VR_SENSOR_FRACTION_3, 0, 3, {0.75, 1.5, INFINITY}},
    {VR_SENSOR_FRACTION_1, 0, 2, {0.05, -0.5}},
    {VR_FLEX_N_MODES, 1, 4, {0.0, 4.0, 5.0, -1.0}},
    {VR_TRACK_ESTIMATE_SLOPE, 2, 2, {0.0, 1.0}}, /* both valid */
};
#define CALCULATED(k) ((k) == 5)
#else
#define CALCULATED(k) 0
static const knob KNOBS[] = {
    {VR_CARBODY_MASS, 0, 3, {40000.0, -5.0, NAN}},
    {VR_PRIMARY_DAMPING, 0, 2, {10.0, -1.0}},
    {VR_BOGIE_HALF_WHEELBASE, 0, 2, {1.5, 9.0}},
    {VR_SENSOR_FRACTION_3, 0, 3, {0.75, 1.5, INFINITY}},
    {VR_FLEX_DAMPING_RATIO_1, 0, 2, {0.05, 1.5}},
    {VR_FLEX_N_MODES, 1, 4, {0.0, 4.0, 5.0, -1.0}},
    {VR_TRACK_ESTIMATE_SLOPE, 2, 2, {0.0, 1.0}}, /* both valid */
};
#endif
#define N_KNOBS ((int)(sizeof KNOBS / sizeof KNOBS[0]))
#define N_INPUTS 10

typedef struct {
    int choice[N_KNOBS]; /* -1: default */
    int input_bad[N_INPUTS];
} values_t;

static int valid(const values_t *v) {
    if (v->choice[5] >= 2) return 0;
    if (v->choice[0] >= 1 || v->choice[1] >= 1 || v->choice[2] >= 1 || v->choice[3] >= 1)
        return 0;
    if (v->choice[4] == 1) return 0; /* xi = 1.5: outside its declared range, used or not */
    return 1;
}
static int inputs_finite(const values_t *v) {
    for (int j = 0; j < N_INPUTS; j++)
        if (v->input_bad[j]) return 0;
    return 1;
}

#define N_STATES 3
#define N_BLOBS 3
/* Every record keeps the FMU's time t: a doStep must start there (docs/design.md §7.4). */
typedef struct {
    int live;
    int phase;
    values_t values;
    double t;
    void *ptr;
} snapshot;

typedef struct {
    unsigned char *bytes;
    size_t size;
    int phase;
    values_t values;
    double t;
} blob;

typedef struct {
    void *c;
    int phase;
    values_t values;
    double t;
    snapshot states[N_STATES];
} slot;

#define N_SLOTS 3
static slot slots[N_SLOTS];
static blob blobs[N_BLOBS];
static long calls = 0, mismatches = 0, by_status[5];

static void expect(const char *what, int got, int want, int can_log) {
    calls++;
    if (got >= 0 && got < 5) by_status[got]++;
    if (got != want) {
        mismatches++;
        if (mismatches < 10)
            fprintf(stderr, "mismatch #%ld at call %ld: %s returned %d, expected %d\n", mismatches,
                    calls, what, got, want);
    }
    /* Errors are always logged (Discard too unless the host switched that category off). */
    if (can_log && got >= ERROR && logged_status < got) {
        mismatches++;
        if (mismatches < 10)
            fprintf(stderr, "call %ld: %s returned %d without logging it\n", calls, what, got);
    }
    if (bad_message) {
        mismatches++;
        fprintf(stderr, "call %ld: %s logged a malformed message\n", calls, what);
        bad_message = 0;
    }
    logged_status = -1;
}

static int readable(int phase) {
    return phase == INIT || phase == STEP || phase == TERMINATED || phase == FAILED;
}
static int writable(int phase) {
    return phase == INSTANTIATED || phase == INIT || phase == STEP;
}

/* ------------------------------------------------------------------ FMI version layer */
#if FUZZ_FMI == 3
#define STATUS int
static void *instantiate(int good_token) {
    return fmi3InstantiateCoSimulation("fuzz%s", good_token ? FMU_INSTANTIATION_TOKEN : "{x}",
                                       getenv("FMU_TEST_RESOURCES"), 0, pick(2), 0, 0, NULL, 0,
                                       NULL, logger, NULL);
}
static void free_instance(void *c) { fmi3FreeInstance(c); }
static int enter_init(void *c, double t0) { return fmi3EnterInitializationMode(c, 0, 0, t0, 0, 0); }
static int exit_init(void *c) { return fmi3ExitInitializationMode(c); }
static int terminate(void *c) { return fmi3Terminate(c); }
static int reset(void *c) { return fmi3Reset(c); }
static int do_step(void *c, double t, double h) {
    fmi3Boolean a, b, e;
    fmi3Float64 last;
    return fmi3DoStep(c, t, h, 0, &a, &b, &e, &last);
}
static int set_real(void *c, const unsigned *vr, size_t n, const double *v) {
    return fmi3SetFloat64(c, vr, n, v, n);
}
static int get_real(void *c, const unsigned *vr, size_t n, double *v) {
    return fmi3GetFloat64(c, vr, n, v, n);
}
static int set_int(void *c, const unsigned *vr, size_t n, const int *v) {
    return fmi3SetInt32(c, vr, n, v, n);
}
static int set_bool(void *c, const unsigned *vr, size_t n, const int *v) {
    fmi3Boolean b[8];
    for (size_t i = 0; i < n && i < 8; i++) b[i] = v[i] != 0;
    return fmi3SetBoolean(c, vr, n, b, n);
}
static int get_state(void *c, void **s) { return fmi3GetFMUState(c, s); }
static int set_state(void *c, void *s) { return fmi3SetFMUState(c, s); }
static int free_state(void *c, void **s) { return fmi3FreeFMUState(c, s); }
static int state_size(void *c, void *s, size_t *n) { return fmi3SerializedFMUStateSize(c, s, n); }
static int serialize(void *c, void *s, unsigned char *b, size_t n) {
    return fmi3SerializeFMUState(c, s, b, n);
}
static int deserialize(void *c, const unsigned char *b, size_t n, void **s) {
    return fmi3DeserializeFMUState(c, b, n, s);
}
static int debug_logging(void *c, int on, size_t n, const char *const *cats) {
    return fmi3SetDebugLogging(c, on, n, cats);
}
#else
/* FMU_TEST_RESOURCES as a file URI (a carbody build reads its description there). */
static const char *location(void) {
    static char uri[4200];
    const char *dir = getenv("FMU_TEST_RESOURCES");
    if (!dir) return NULL;
    snprintf(uri, sizeof uri, "file://%s", dir);
    return uri;
}
static void *instantiate(int good_token) {
    return fmi2Instantiate("fuzz%s", fmi2CoSimulation,
                           good_token ? FMU_INSTANTIATION_TOKEN : "{x}", location(), &callbacks,
                           0, pick(2));
}
static void free_instance(void *c) { fmi2FreeInstance(c); }
static int enter_init(void *c, double t0) {
    (void)t0;
    return fmi2EnterInitializationMode(c);
}
static int exit_init(void *c) { return fmi2ExitInitializationMode(c); }
static int terminate(void *c) { return fmi2Terminate(c); }
static int reset(void *c) { return fmi2Reset(c); }
static int do_step(void *c, double t, double h) { return fmi2DoStep(c, t, h, 0); }
static int set_real(void *c, const unsigned *vr, size_t n, const double *v) {
    return fmi2SetReal(c, vr, n, v);
}
static int get_real(void *c, const unsigned *vr, size_t n, double *v) {
    return fmi2GetReal(c, vr, n, v);
}
static int set_int(void *c, const unsigned *vr, size_t n, const int *v) {
    return fmi2SetInteger(c, vr, n, v);
}
static int set_bool(void *c, const unsigned *vr, size_t n, const int *v) {
    return fmi2SetBoolean(c, vr, n, v);
}
static int get_state(void *c, void **s) { return fmi2GetFMUstate(c, s); }
static int set_state(void *c, void *s) { return fmi2SetFMUstate(c, s); }
static int free_state(void *c, void **s) { return fmi2FreeFMUstate(c, s); }
static int state_size(void *c, void *s, size_t *n) { return fmi2SerializedFMUstateSize(c, s, n); }
static int serialize(void *c, void *s, unsigned char *b, size_t n) {
    return fmi2SerializeFMUstate(c, s, (fmi2Byte *)b, n);
}
static int deserialize(void *c, const unsigned char *b, size_t n, void **s) {
    return fmi2DeSerializeFMUstate(c, (const fmi2Byte *)b, n, s);
}
static int debug_logging(void *c, int on, size_t n, const char *const *cats) {
    return fmi2SetDebugLogging(c, on, n, cats);
}
#endif

/* ------------------------------------------------------------------ serialised states */
static uint64_t fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 14695981039346656037ull;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ull;
    }
    return h;
}
static void reseal(unsigned char *b, size_t n) {
    uint64_t h = fnv1a(b, n - 8);
    for (int i = 0; i < 8; i++) b[n - 8 + i] = (unsigned char)(h >> (8 * i));
}

/* Corrupt a copy of b: every variant must be refused. Returns the new size. */
static size_t corrupt(unsigned char *dst, const blob *b) {
    size_t n = b->size;
    memcpy(dst, b->bytes, n);
    switch (pick(7)) {
        case 0: dst[pick((int)n)] ^= (unsigned char)(1 + pick(255)); return n; /* flipped */
        case 1: return (size_t)pick((int)n);                                /* truncated */
        case 2: dst[n] = 0; return n + 1;                                    /* too long */
        case 3: memset(dst + 16, 'X', 8); reseal(dst, n); return n;        /* other model */
        case 4: dst[8] = (unsigned char)(1 + 2 * pick(2)); reseal(dst, n); return n; /* v1, v3 */
        case 5: /* phase inconsistent with the failure flag */
            dst[152] = b->phase == FAILED ? STEP : FAILED;
            reseal(dst, n);
            return n;
        default:
            /* flex.n_modes = 7 in an initialised state; in a carbody build, whose flex.n_modes
             * is calculated from its description (its slot unused), secondary.damping = -7 */
            if (b->phase == STEP || b->phase == TERMINATED) {
                double seven = FUZZ_CARBODY_DATA ? -7.0 : 7.0;
                uint64_t bits;
                memcpy(&bits, &seven, 8);
                unsigned vr = FUZZ_CARBODY_DATA ? VR_SECONDARY_DAMPING : VR_FLEX_N_MODES;
                size_t off = 176 + 512 + 8 * (size_t)vr;
                for (int i = 0; i < 8; i++) dst[off + i] = (unsigned char)(bits >> (8 * i));
                reseal(dst, n);
                return n;
            }
            dst[0] = 'M';
            return n;
    }
}

/* ------------------------------------------------------------------ one random call */
static const double H_GOOD[] = {1e-3, 5e-4, 2e-3, 1e-300};
static const double H_BAD[] = {0.0, -1e-3, NAN, INFINITY, -INFINITY, 1e300};

static void fresh_values(values_t *v) {
    for (int k = 0; k < N_KNOBS; k++) v->choice[k] = -1;
    for (int j = 0; j < N_INPUTS; j++) v->input_bad[j] = 0;
}

/* Relative frequency of each operation below (most calls are steps of live instances). */
static const int WEIGHT[24] = {1, 1, 4, 4, 8, 8, 8, 1, 2, 4, 4, 4, 6, 3, 3, 2, 3, 2, 3, 2, 2, 1, 1, 3};

static int pick_op(void) {
    int total = 0;
    for (int i = 0; i < 24; i++) total += WEIGHT[i];
    int r = pick(total);
    for (int i = 0; i < 24; i++) {
        if (r < WEIGHT[i]) return i;
        r -= WEIGHT[i];
    }
    return 23;
}

static void one_call(void) {
    slot *s = &slots[pick(N_SLOTS)];
    void *c = s->c;
    int r, op = pick_op();
    if (!c && op > 1) op = 0;
    /* Walk towards the initialised state half of the time, so that most steps are legal. */
    if ((s->phase == INSTANTIATED || s->phase == INIT) && pick(2)) op = s->phase == INIT ? 3 : 2;
    switch (op) {
        case 0: { /* instantiate (sometimes with a wrong token) */
            if (c) {
                free_instance(c);
                calls++;
            }
            int good = pick(8) != 0;
            s->c = instantiate(good);
            calls++;
            if ((s->c != NULL) != good) {
                mismatches++;
                fprintf(stderr, "instantiate with %s token gave %p\n", good ? "good" : "bad", s->c);
            }
            s->phase = s->c ? INSTANTIATED : NONE;
            s->t = 0.0;
            fresh_values(&s->values);
            memset(s->states, 0, sizeof s->states);
            logged_status = -1;
            break;
        }
        case 1: /* NULL instance: Error, and FreeInstance(NULL) is harmless */
            free_instance(NULL);
            expect("doStep(NULL)", do_step(NULL, 0.0, 1e-3), ERROR, 0);
            expect("exitInit(NULL)", exit_init(NULL), ERROR, 0);
            break;
        case 2:
#if FUZZ_FMI == 3
            r = enter_init(c, 0.0);
#else
            if (pick(2)) {
                r = fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
                expect("setupExperiment", r, s->phase == INSTANTIATED ? OK : ERROR, 1);
                break;
            }
            r = enter_init(c, 0.0);
#endif
            expect("enterInit", r, s->phase == INSTANTIATED ? OK : ERROR, 1);
            if (s->phase == INSTANTIATED) s->phase = INIT;
            break;
        case 3: {
            r = exit_init(c);
            int want = ERROR;
            if (s->phase == INIT) want = valid(&s->values) && inputs_finite(&s->values) ? OK : ERROR;
            expect("exitInit", r, want, 1);
            if (s->phase == INIT) s->phase = want == OK ? STEP : FAILED;
            break;
        }
        case 4:
        case 5:
        case 6: { /* doStep: mostly good, sometimes from a time that is not the FMU's */
            int bad_h = pick(6) == 0, bad_t = pick(20) == 0;
            /* Not 1e-300 with the slope estimate: samples 1e-300 s apart extrapolated over a
             * longer step overflow, a Discard the oracle does not model. */
            int estimate = s->values.choice[6] == 1;
            double h = bad_h ? H_BAD[pick(6)] : H_GOOD[pick(estimate ? 3 : 4)];
            /* Far outside the tolerance 16 ulp of |t| + h (h counts when finite and positive). */
            double off = 1e-3 * (1.0 + fabs(s->t) + (isfinite(h) && h > 0.0 ? h : 0.0));
            double t = s->t;
            if (bad_t) t = pick(3) == 0 ? NAN : pick(2) ? s->t - off : s->t + off * (1 + uniform());
            r = do_step(c, t, h);
            int want = ERROR;
            if (s->phase == STEP && !bad_t)
                want = bad_h || !inputs_finite(&s->values) ? DISCARD : OK;
            expect("doStep", r, want, 1);
            if (r == OK) s->t = t + h;
            break;
        }
        case 7:
            r = terminate(c);
            expect("terminate", r, s->phase == STEP ? OK : ERROR, 1);
            if (s->phase == STEP) s->phase = TERMINATED;
            break;
        case 8:
            r = reset(c);
            expect("reset", r, OK, 1); /* in every phase, the way out of a failed one */
            s->phase = INSTANTIATED;
            s->t = 0.0;
            fresh_values(&s->values);
            break;
        case 9: { /* set a parameter */
            int k = pick(N_KNOBS), n_valid = KNOBS[k].integer ? 2 : 1;
            int choice = pick(4) ? pick(n_valid) : pick(KNOBS[k].n); /* mostly valid */
            unsigned vr = KNOBS[k].vr;
            if (KNOBS[k].integer) {
                int v = (int)KNOBS[k].values[choice];
                r = KNOBS[k].integer == 2 ? set_bool(c, &vr, 1, &v) : set_int(c, &vr, 1, &v);
            } else {
                r = set_real(c, &vr, 1, &KNOBS[k].values[choice]);
            }
            int ok = (s->phase == INSTANTIATED || s->phase == INIT) && !CALCULATED(k);
            expect("set parameter", r, ok ? OK : ERROR, 1);
            if (ok) s->values.choice[k] = choice;
            break;
        }
        case 10:
        case 11: { /* set inputs, sometimes non-finite */
            unsigned vr[N_INPUTS];
            double v[N_INPUTS];
            int n = 1 + pick(N_INPUTS), bad[N_INPUTS];
            for (int i = 0; i < n; i++) {
                int j = pick(N_INPUTS);
                vr[i] = VR_TRACK_Z_1 + (unsigned)j;
                bad[i] = pick(30) == 0;
                v[i] = bad[i] ? (pick(2) ? NAN : -INFINITY) : (j < 8 ? 1e-2 : 1e3) * (2 * uniform() - 1);
            }
            r = set_real(c, vr, (size_t)n, v);
            expect("set inputs", r, writable(s->phase) ? OK : ERROR, 1);
            if (writable(s->phase))
                for (int i = 0; i < n; i++) s->values.input_bad[vr[i] - VR_TRACK_Z_1] = bad[i];
            break;
        }
        case 12: { /* get outputs and parameters */
            unsigned vr[4] = {VR_CARBODY_ACC_CENTRE, VR_BOGIE1_ACC, VR_SENSOR_X_2, VR_FLEX_Q_4};
            double v[4];
            r = get_real(c, vr, 4, v);
            expect("get", r, readable(s->phase) ? OK : ERROR, 1);
            break;
        }
        case 13: { /* misuse: unknown VR, output written, NULL arrays, wrong type */
            unsigned vr = (unsigned[]){9999u, VR_CARBODY_ACC_CENTRE, VR_FLEX_N_MODES,
                                       VR_STATUS_TERMINATED, VR_SENSOR_X_1}[pick(5)];
            double v = 1.0;
            int which = pick(3);
            if (which == 0)
                r = set_real(c, &vr, 1, &v);
            else if (which == 1)
                r = get_real(c, &vr, 1, &v);
            else
                r = get_real(c, NULL, 2, NULL);
            int want = ERROR;
            if (which == 1 && (vr == VR_CARBODY_ACC_CENTRE || vr == VR_SENSOR_X_1))
                want = readable(s->phase) ? OK : ERROR; /* sensor.x: calculated, read-only */
            expect("misuse", r, want, 1);
            break;
        }
        case 14:
        case 15: { /* get an FMU state */
            int i = pick(N_STATES);
            snapshot *st = &s->states[i];
            void *p = st->live ? st->ptr : NULL;
            r = get_state(c, &p);
            expect("getFMUState", r, OK, 1);
            st->live = 1;
            st->ptr = p;
            st->phase = s->phase;
            st->values = s->values;
            st->t = s->t;
            break;
        }
        case 16: { /* set an FMU state (live, or a foreign pointer) */
            int i = pick(N_STATES);
            snapshot *st = &s->states[i];
            double fake[8] = {0};
            if (!st->live || pick(10) == 0) {
                r = set_state(c, pick(2) ? (void *)fake : NULL);
                expect("setFMUState(foreign)", r, ERROR, 1);
            } else {
                r = set_state(c, st->ptr);
                expect("setFMUState", r, OK, 1);
                s->phase = st->phase;
                s->values = st->values;
                s->t = st->t; /* a restored state sets the FMU's time */
            }
            break;
        }
        case 17: {
            int i = pick(N_STATES);
            snapshot *st = &s->states[i];
            void *p = st->live ? st->ptr : NULL;
            r = free_state(c, &p);
            expect("freeFMUState", r, OK, 1);
            st->live = 0;
            if (p != NULL) {
                mismatches++;
                fprintf(stderr, "freeFMUState left the pointer set\n");
            }
            break;
        }
        case 18: { /* serialise a live state */
            int i = pick(N_STATES);
            snapshot *st = &s->states[i];
            if (!st->live) {
                size_t n;
                double fake[8] = {0};
                expect("serializedSize(foreign)", state_size(c, fake, &n), ERROR, 1);
                break;
            }
            size_t n = 0;
            expect("serializedSize", state_size(c, st->ptr, &n), OK, 1);
            blob *b = &blobs[pick(N_BLOBS)];
            free(b->bytes);
            b->bytes = (unsigned char *)malloc(n + 1);
            b->size = n;
            r = serialize(c, st->ptr, b->bytes, n);
            expect("serialize", r, OK, 1);
            b->phase = st->phase;
            b->values = st->values;
            b->t = st->t;
            break;
        }
        case 19:
        case 20: { /* deserialise: intact, or corrupted */
            blob *b = &blobs[pick(N_BLOBS)];
            if (!b->bytes) break;
            int i = pick(N_STATES);
            snapshot *st = &s->states[i];
            void *p = st->live ? st->ptr : NULL;
            if (pick(2)) {
                unsigned char *bad = (unsigned char *)malloc(b->size + 1);
                size_t n = corrupt(bad, b);
                r = deserialize(c, bad, n, &p);
                expect("deserialize(corrupted)", r, ERROR, 1);
                free(bad);
            } else {
                r = deserialize(c, b->bytes, b->size, &p);
                expect("deserialize", r, OK, 1);
                st->live = 1;
                st->ptr = p;
                st->phase = b->phase;
                st->values = b->values;
                st->t = b->t;
            }
            break;
        }
        case 21: { /* debug logging, with a category containing '%' */
            const char *cats[2] = {"logStatusError", pick(2) ? "logEvents" : "100%s bogus"};
            size_t n = (size_t)pick(3);
            r = debug_logging(c, pick(2), n, cats);
            expect("setDebugLogging", r, n == 2 && cats[1][0] == '1' ? ERROR : OK, 1);
            break;
        }
        case 22: { /* NULL FMU-state pointers */
            expect("getFMUState(NULL)", get_state(c, NULL), ERROR, 1);
            expect("freeFMUState(NULL)", free_state(c, NULL), ERROR, 1);
            void *p = NULL;
            expect("deserialize(NULL)", deserialize(c, NULL, 10, &p), ERROR, 1);
            break;
        }
        default: {
#if FUZZ_FMI == 3
            unsigned vr = VR_TRACK_Z_1;
            double v[2] = {0.0, 0.0};
            r = fmi3SetFloat64(c, &vr, 1, v, 2); /* nValues does not match */
            expect("setFloat64(nValues)", r, ERROR, 1);
#else
            unsigned vr[2] = {VR_TRACK_Z_1 + (unsigned)pick(4), VR_ACTUATOR_FORCE_1};
            int order[2] = {1, pick(3)};
            double v[2] = {0.1 * (2 * uniform() - 1), 5.0};
            r = fmi2SetRealInputDerivatives(c, vr, 2, order, v);
            int want = writable(s->phase) && order[1] >= 1 ? OK : ERROR;
            expect("setRealInputDerivatives", r, want, 1);
            if (want == OK) s->values.input_bad[vr[0] - VR_TRACK_Z_1 + 4] = 0;
#endif
            break;
        }
    }
}

int main(int argc, char **argv) {
    rng_state = argc > 1 ? strtoull(argv[1], NULL, 10) : 1;
    long n = argc > 2 ? atol(argv[2]) : 100000;
    while (calls < n) one_call();
    for (int i = 0; i < N_SLOTS; i++)
        if (slots[i].c) free_instance(slots[i].c);
    for (int i = 0; i < N_BLOBS; i++) free(blobs[i].bytes);
    if (mismatches) {
        fprintf(stderr, "fuzz: %ld mismatches in %ld calls\n", mismatches, calls);
        return 1;
    }
    printf("fuzz: %ld calls ok (%ld OK, %ld Discard, %ld Error)\n", calls, by_status[OK],
           by_status[DISCARD], by_status[ERROR]);
    return 0;
}
