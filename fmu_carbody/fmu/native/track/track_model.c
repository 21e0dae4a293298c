/* Track irregularity core of the TrackIrregularity FMU (docs/design.md §9.1): spectra, the
 * seeded realisation of fmu_carbody.track.synthesise_profile, its FFT and the interpolants. */
#include "track_model.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "byte_codec.h"
#include "linalg.h"
#include "native_fp.h"

static const double TWO_PI = 2.0 * 3.141592653589793; /* 2.0 * math.pi, as the Python side */

/* ------------------------------------------------------------------ spectra (§3.1, 3.4, 3.5) */

/* FRA roughness A_v [cm^2 rad/m] of classes 1..6 (fmu_carbody.track.spectra). */
static const double FRA_ROUGHNESS[6] = {1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339};
/* TB/T 3352-2014: breakpoints n [1/m], A_i [mm^2/(1/m)], k_i. */
static const double CN_BREAK[3] = {0.0187, 0.0474, 0.1533};
static const double CN_A[4] = {1.0544e-5, 3.5588e-3, 1.9784e-2, 3.9488e-4};
static const double CN_K[4] = {3.3891, 1.9271, 1.3643, 3.4516};

double tr_psd(int spectrum, double w) {
    double w2 = w * w;
    if (spectrum == TR_GERMAN_HIGH || spectrum == TR_GERMAN_LOW) {
        /* A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)) */
        const double A = spectrum == TR_GERMAN_HIGH ? 1.080e-6 : 4.032e-7;
        const double oc = 0.8246, orr = 0.0206;
        return A * (oc * oc) / ((w2 + orr * orr) * (w2 + oc * oc));
    }
    if (spectrum >= TR_FRA_1 && spectrum < TR_FRA_1 + 6) {
        /* k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2)), A_v in m^2 rad/m */
        const double k = 0.25, oc = 0.8245;
        const double A = FRA_ROUGHNESS[spectrum - TR_FRA_1] * 1e-4;
        return k * A * (oc * oc) / (w2 * (w2 + oc * oc));
    }
    if (spectrum == TR_CHINESE) {
        /* 1e-6 S(Omega / 2 pi) / (2 pi), S(n) = A_i n^-k_i, n >= 1/200 m held */
        double n = w / TWO_PI;
        const double n_min = 1.0 / 200.0;
        if (n < n_min) n = n_min;
        int seg = 0;
        while (seg < 3 && CN_BREAK[seg] <= n) seg++; /* searchsorted(side="right") */
        double S = CN_A[seg] * det_pow(n, -CN_K[seg]);
        return 1e-6 * S / TWO_PI;
    }
    return 0.0;
}

/* ------------------------------------------------------------------ grid size */

static int smooth5(size_t n) {
    while (n % 2 == 0) n /= 2;
    while (n % 3 == 0) n /= 3;
    while (n % 5 == 0) n /= 5;
    return n == 1;
}

size_t tr_fast_len(double target) {
    if (!(target <= (double)TR_MAX_GRID)) return 0;
    size_t n = target < 1.0 ? 1u : (size_t)target;
    while (!smooth5(n)) n++;
    return n <= TR_MAX_GRID ? n : 0;
}

/* ------------------------------------------------------------------ numpy's default_rng */

/* 64 x 64 -> 128 bit product, portable (no __int128: the sources also build with MSVC). */
static void mul64(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo) {
    uint64_t a0 = a & 0xffffffffu, a1 = a >> 32, b0 = b & 0xffffffffu, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    *lo = (mid << 32) | (p00 & 0xffffffffu);
    *hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

/* PCG64's multiplier (numpy: PCG_DEFAULT_MULTIPLIER_HIGH/LOW). */
static const uint64_t PCG_MULT_HI = 2549297995355413924ull, PCG_MULT_LO = 4865540595714422341ull;

/* state = state * MULT + inc (mod 2^128) */
static void pcg_step(tr_pcg64 *g) {
    uint64_t hi, lo;
    mul64(g->state_lo, PCG_MULT_LO, &hi, &lo);
    hi += g->state_hi * PCG_MULT_LO + g->state_lo * PCG_MULT_HI;
    uint64_t nlo = lo + g->inc_lo;
    hi += g->inc_hi + (nlo < lo);
    g->state_hi = hi;
    g->state_lo = nlo;
}

/* SeedSequence(seed).generate_state(4, uint64) for a seed of one 32-bit word (numpy's
 * bit_generator.pyx: hashmix, mix, pool of 4 words). */
static void seed_sequence(uint32_t seed, uint64_t out[4]) {
    const uint32_t INIT_A = 0x43b0d7e5u, MULT_A = 0x931e8875u, INIT_B = 0x8b51f9ddu,
                   MULT_B = 0x58f38dedu, MIX_L = 0xca01f9ddu, MIX_R = 0x4973f715u;
    uint32_t pool[4], hash = INIT_A;
    for (int i = 0; i < 4; i++) {
        uint32_t v = i == 0 ? seed : 0u; /* entropy [seed], the pool padded by hashing 0 */
        v ^= hash;
        hash *= MULT_A;
        v *= hash;
        v ^= v >> 16;
        pool[i] = v;
    }
    for (int src = 0; src < 4; src++)
        for (int dst = 0; dst < 4; dst++) {
            if (src == dst) continue;
            uint32_t v = pool[src];
            v ^= hash;
            hash *= MULT_A;
            v *= hash;
            v ^= v >> 16;
            uint32_t r = MIX_L * pool[dst] - MIX_R * v;
            r ^= r >> 16;
            pool[dst] = r;
        }
    uint32_t words[8], hb = INIT_B;
    for (int i = 0; i < 8; i++) {
        uint32_t v = pool[i % 4];
        v ^= hb;
        hb *= MULT_B;
        v *= hb;
        v ^= v >> 16;
        words[i] = v;
    }
    for (int i = 0; i < 4; i++) out[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
}

void tr_pcg64_seed(tr_pcg64 *g, uint32_t seed) {
    uint64_t s[4];
    seed_sequence(seed, s);
    /* pcg64_set_seed: initstate = (s[0] << 64) | s[1], initseq = (s[2] << 64) | s[3];
     * srandom: state = 0, inc = initseq << 1 | 1, step, state += initstate, step. */
    g->inc_hi = (s[2] << 1) | (s[3] >> 63);
    g->inc_lo = (s[3] << 1) | 1u;
    g->state_hi = g->state_lo = 0;
    pcg_step(g);
    uint64_t lo = g->state_lo + s[1];
    g->state_hi += s[0] + (lo < g->state_lo);
    g->state_lo = lo;
    pcg_step(g);
}

uint64_t tr_pcg64_next(tr_pcg64 *g) {
    pcg_step(g); /* XSL-RR output of the new state */
    uint64_t x = g->state_hi ^ g->state_lo;
    unsigned r = (unsigned)(g->state_hi >> 58);
    return (x >> r) | (x << ((64u - r) & 63u));
}

double tr_pcg64_double(tr_pcg64 *g) {
    return (double)(tr_pcg64_next(g) >> 11) * (1.0 / 9007199254740992.0);
}

/* ------------------------------------------------------------------ parameters */

typedef struct {
    double V, lam_min, lam_max, d_omega, lo, hi;
    size_t n;
} band;

/* The rules of the parameters a synthesis reads that concern one value each: the seed and
 * the three positive lengths, frequencies and steps (also checked for a measured profile,
 * which does not read them: the declared ranges hold for every value, docs/design.md §9.1). */
int tr_check_values(const tr_synthesis *p, char *why, size_t size) {
    if (!(p->seed >= 0.0 && p->seed < 4294967296.0 && p->seed == floor(p->seed))) {
        snprintf(why, size, "track.seed = %.17g: must be a non-negative integer", p->seed);
        return 1;
    }
    const struct {
        const char *name;
        double value;
        const char *unit;
    } pos[] = {{"track.period", p->period, "m"},
               {"track.step", p->step, "s"},
               {"track.max_frequency", p->max_frequency, "Hz"}};
    for (int i = 0; i < 3; i++)
        if (!(isfinite(pos[i].value) && pos[i].value > 0.0)) {
            snprintf(why, size, "%s = %.17g: must be positive and finite (%s)", pos[i].name,
                     pos[i].value, pos[i].unit);
            return 1;
        }
    return 0;
}

static int band_of(const tr_synthesis *p, band *b, char *why, size_t size) {
    if (!(isfinite(p->speed_kmh) && p->speed_kmh > 0.0)) {
        snprintf(why, size, "vehicle.speed = %.17g: must be a positive, finite speed in km/h",
                 p->speed_kmh);
        return 1;
    }
    if (!(p->spectrum >= TR_GERMAN_HIGH && p->spectrum < TR_N_CODES)) {
        snprintf(why, size,
                 "track.spectrum = %d: unknown spectrum code; 1 german_high, 2 german_low, "
                 "3..8 fra_class1..6, 9 chinese_ballastless (0: the measured profile of a "
                 "profile build)",
                 p->spectrum);
        return 1;
    }
    if (tr_check_values(p, why, size)) return 1;
    /* As cosim.host.run_profile and track.synthesise_profile. */
    b->V = p->speed_kmh / 3.6;
    double cap = 0.25 / p->step;
    double f_max = cap < p->max_frequency ? cap : p->max_frequency;
    b->lam_min = b->V / f_max;
    b->lam_max = p->period;
    if (p->spectrum >= TR_FRA_1 && p->spectrum < TR_FRA_1 + 6 && 2000.0 < p->period)
        b->lam_max = 2000.0; /* synthesis_max_wavelength_m of the FRA spectra */
    if (b->lam_max <= b->lam_min) {
        /* Both ends of the band are parameters: name the one of each end with its value, the
         * band limit f_max as the one that sets it (track.max_frequency, or track.step's cap). */
        int capped = cap < p->max_frequency, fra = b->lam_max < p->period;
        snprintf(why, size,
                 "track.period = %.17g and %s = %.17g: the longest wavelength %.6g m%s must "
                 "exceed the shortest V/f_max = %.6g m (vehicle.speed = %.9g km/h, f_max = %s "
                 "= %.6g Hz); %sraise f_max above V/%.6g m = %.6g Hz",
                 p->period, capped ? "track.step" : "track.max_frequency",
                 capped ? p->step : p->max_frequency, b->lam_max,
                 fra ? " (the FRA spectra's cap)" : " (track.period)", b->lam_min, p->speed_kmh,
                 capped ? "1/(4 track.step)" : "track.max_frequency", f_max,
                 fra ? "" : "lengthen track.period or ", b->lam_max, b->V / b->lam_max);
        return 1;
    }
    double target = ceil(p->period / b->lam_min * 16.0);
    size_t n = tr_fast_len(target);
    if (n == 0 || n + n % 2 > TR_MAX_GRID) {
        snprintf(why, size,
                 "track.period = %.17g: needs a synthesis grid of %.6g points, more than %u "
                 "(shorten the period or lower track.max_frequency)",
                 p->period, target, TR_MAX_GRID);
        return 1;
    }
    b->n = n + n % 2;
    b->d_omega = TWO_PI / p->period;
    b->lo = TWO_PI / b->lam_max * (1 - 1e-12);
    b->hi = TWO_PI / b->lam_min * (1 + 1e-12);
    size_t kept = 0;
    for (size_t k = 1; k < b->n / 2 && !kept; k++) {
        double w = (double)k * b->d_omega;
        kept = w >= b->lo && w <= b->hi;
    }
    if (!kept) {
        snprintf(why, size,
                 "track.period = %.17g: no harmonic of the period lies between wavelengths "
                 "%.6g and %.6g m",
                 p->period, b->lam_min, b->lam_max);
        return 1;
    }
    return 0;
}

int tr_check(const tr_synthesis *p, size_t *n_grid, char *why, size_t why_size) {
    band b;
    if (band_of(p, &b, why, why_size)) return 1;
    if (n_grid) *n_grid = b.n;
    return 0;
}

/* ------------------------------------------------------------------ FFT */

/* One Stockham pass of radix p (self-sorting, no bit reversal): sub-transforms of length
 * len = n / s at stride s; y[q + s (p j + r)] = (sum_t x[q + s (j + t m)] w_p^(t r)) w_len^(j r),
 * m = len / p, w_N = e^(+2 pi i / N) from the table tw[i] = w_n^i. */
static void fft_pass(size_t n, size_t s, size_t p, const double *x, double *y, const double *tw) {
    size_t m = n / s / p, np = n / p;
    double ar[5], ai[5];
    for (size_t j = 0; j < m; j++) {
        for (size_t q = 0; q < s; q++) {
            for (size_t t = 0; t < p; t++) {
                ar[t] = x[2 * (q + s * (j + t * m))];
                ai[t] = x[2 * (q + s * (j + t * m)) + 1];
            }
            for (size_t r = 0; r < p; r++) {
                double br = 0.0, bi = 0.0;
                for (size_t t = 0; t < p; t++) {
                    size_t k = np * ((t * r) % p);
                    double wr = tw[2 * k], wi = tw[2 * k + 1];
                    br += ar[t] * wr - ai[t] * wi;
                    bi += ar[t] * wi + ai[t] * wr;
                }
                size_t k = s * j * r;
                double wr = tw[2 * k], wi = tw[2 * k + 1];
                size_t o = 2 * (q + s * (p * j + r));
                y[o] = br * wr - bi * wi;
                y[o + 1] = br * wi + bi * wr;
            }
        }
    }
}

/* In-place y_j = sum_k a_k e^(+2 pi i j k / n) of interleaved complex a (n 5-smooth), using
 * the scratch b; returns the buffer holding the result (a or b). */
static double *fft_inverse(size_t n, double *a, double *b, double *tw) {
    /* w_n^i from the smallest equivalent angle (conjugate and reflection symmetries with
     * exact integer arithmetic), so that the rounded argument 2 pi j / n stays below pi/4. */
    for (size_t i = 0; i < n; i++) {
        size_t j = 2 * i <= n ? i : n - i;
        double sign = 2 * i <= n ? 1.0 : -1.0, sn, cs;
        if (8 * j <= n) {
            det_sincos(TWO_PI * (double)j / (double)n, &sn, &cs);
        } else if (n % 4 == 0 && 8 * j <= 3 * n) { /* pi/4 < theta <= 3 pi/4: pi/2 - theta */
            double c2, s2;
            size_t q = n / 4;
            double x = TWO_PI * (double)(j > q ? j - q : q - j) / (double)n;
            det_sincos(x, &s2, &c2);
            sn = c2;
            cs = j > q ? -s2 : s2;
        } else if (4 * j <= n) {
            det_sincos(TWO_PI * (double)j / (double)n, &sn, &cs);
        } else { /* theta > pi/2: pi - theta */
            double c2, s2;
            det_sincos(TWO_PI * (double)(n / 2 - j) / (double)n, &s2, &c2);
            sn = s2;
            cs = -c2;
        }
        tw[2 * i] = cs;
        tw[2 * i + 1] = sign * sn;
    }
    size_t s = 1, rest = n;
    double *x = a, *y = b;
    while (rest > 1) {
        size_t p = rest % 4 == 0 ? 4 : rest % 2 == 0 ? 2 : rest % 3 == 0 ? 3 : 5;
        fft_pass(n, s, p, x, y, tw);
        double *t = x;
        x = y;
        y = t;
        s *= p;
        rest /= p;
    }
    return x;
}

/* ------------------------------------------------------------------ synthesis */

int tr_synthesise(const tr_synthesis *p, const tr_memory *mem, tr_track *track, char *why,
                  size_t why_size) {
    band b;
    memset(track, 0, sizeof *track);
    if (band_of(p, &b, why, why_size)) return 1;
    size_t n = b.n, bytes = 2 * n * sizeof(double);
    double *a = (double *)mem->alloc(mem->ctx, bytes);
    double *s = (double *)mem->alloc(mem->ctx, bytes);
    double *tw = (double *)mem->alloc(mem->ctx, bytes);
    if (!a || !s || !tw) {
        if (a) mem->release(mem->ctx, a);
        if (s) mem->release(mem->ctx, s);
        if (tw) mem->release(mem->ctx, tw);
        snprintf(why, why_size, "out of memory for a synthesis grid of %zu points", n);
        return 1;
    }
    memset(a, 0, bytes); /* harmonics outside the band stay 0 (the memory is not zeroed) */
    tr_pcg64 g;
    tr_pcg64_seed(&g, (uint32_t)p->seed);
    /* Harmonic k: c_k = a_k e^(i phi_k), d_k = i Omega_k c_k (the slope); a[k] = (c + i d)/2,
     * a[n-k] = (conj c + i conj d)/2, so the transform is z_j + i dz_j. */
    for (size_t k = 1; k < n / 2; k++) {
        double w = (double)k * b.d_omega;
        if (!(w >= b.lo && w <= b.hi)) continue;
        double amp = sqrt(2.0 * tr_psd(p->spectrum, w) * b.d_omega);
        double phase = 0.0 + TWO_PI * tr_pcg64_double(&g); /* Generator.uniform(0, 2 pi) */
        double sn, cs;
        det_sincos(phase, &sn, &cs);
        double cr = amp * cs, ci = amp * sn, dr = -w * ci, di = w * cr;
        a[2 * k] = 0.5 * (cr - di);
        a[2 * k + 1] = 0.5 * (ci + dr);
        a[2 * (n - k)] = 0.5 * (cr + di);
        a[2 * (n - k) + 1] = 0.5 * (dr - ci);
    }
    double *out = fft_inverse(n, a, s, tw);
    mem->release(mem->ctx, tw);
    mem->release(mem->ctx, out == a ? s : a);
    track->periodic = 1;
    track->n = n;
    track->ds = p->period / (double)n;
    track->grid = out;
    track->start = 0.0;
    track->end = HUGE_VAL;
    return 0;
}

void tr_free(tr_track *track, const tr_memory *mem) {
    if (track->grid) mem->release(mem->ctx, track->grid);
    if (track->x) mem->release(mem->ctx, track->x);
    if (track->c) mem->release(mem->ctx, track->c);
    memset(track, 0, sizeof *track);
}

/* ------------------------------------------------------------------ measured profile */


/* Format (little-endian): "TRKPROF1", u32 version 1, u32 0, u64 m, m breakpoints (f64),
 * 4 (m - 1) coefficients (f64, interval by interval: c0 s^3 + c1 s^2 + c2 s + c3 with s the
 * distance from the interval's start), u64 FNV-1a 64 of everything before. */
int tr_read_profile(const char *path, const tr_memory *mem, tr_track *track, char *why,
                    size_t why_size) {
    memset(track, 0, sizeof *track);
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(why, why_size, "cannot open the measured profile %s", path);
        return 1;
    }
    unsigned char head[24];
    int bad = fread(head, 1, sizeof head, f) != sizeof head;
    uint64_t m = bad ? 0 : le_get_u64(head + 16);
    if (bad || memcmp(head, "TRKPROF1", 8) != 0 || le_get_u64(head + 8) != 1u) {
        fclose(f);
        snprintf(why, why_size, "%s is not a measured-profile file of this FMU (bad header)",
                 path);
        return 1;
    }
    if (m < 2 || m > (1u << 26)) {
        fclose(f);
        snprintf(why, why_size, "%s: %llu breakpoints (need 2 to 2^26)", path,
                 (unsigned long long)m);
        return 1;
    }
    size_t body = (size_t)(m + 4 * (m - 1)) * 8u, total = sizeof head + body + 8u;
    unsigned char *buf = (unsigned char *)mem->alloc(mem->ctx, total);
    double *x = (double *)mem->alloc(mem->ctx, (size_t)m * sizeof(double));
    double *c = (double *)mem->alloc(mem->ctx, (size_t)(4 * (m - 1)) * sizeof(double));
    if (!buf || !x || !c) {
        fclose(f);
        if (buf) mem->release(mem->ctx, buf);
        if (x) mem->release(mem->ctx, x);
        if (c) mem->release(mem->ctx, c);
        snprintf(why, why_size, "out of memory reading %s", path);
        return 1;
    }
    memcpy(buf, head, sizeof head);
    size_t got = fread(buf + sizeof head, 1, body + 8u, f);
    unsigned char extra;
    int longer = fread(&extra, 1, 1, f) == 1;
    fclose(f);
    const char *problem = NULL;
    if (got != body + 8u || longer)
        problem = "truncated or too long";
    else if (le_get_u64(buf + total - 8) != fnv1a64(buf, total - 8))
        problem = "checksum mismatch (damaged)";
    for (size_t i = 0; !problem && i < m; i++) {
        x[i] = le_get_f64(buf + sizeof head + 8 * i);
        if (!isfinite(x[i]) || (i > 0 && !(x[i] > x[i - 1])))
            problem = "distances not finite and strictly increasing";
    }
    for (size_t i = 0; !problem && i < 4 * (m - 1); i++) {
        c[i] = le_get_f64(buf + sizeof head + 8 * (m + i));
        if (!isfinite(c[i])) problem = "non-finite spline coefficient";
    }
    mem->release(mem->ctx, buf);
    if (problem) {
        mem->release(mem->ctx, x);
        mem->release(mem->ctx, c);
        snprintf(why, why_size, "measured profile %s: %s", path, problem);
        return 1;
    }
    track->periodic = 0;
    track->m = (size_t)m;
    track->x = x;
    track->c = c;
    track->start = x[0];
    track->end = x[m - 1];
    return 0;
}

/* ------------------------------------------------------------------ evaluation */

/* scipy's PPoly evaluation of c0 u^3 + c1 u^2 + c2 u + c3 (evaluate_poly1: the powers of u
 * built up and summed from the constant term), its derivative with the coefficients
 * (3 c0, 2 c1, c2) of PPoly.derivative(), and the second derivative. */
static void poly(const double c[4], double u, double *z, double *dz, double *d2z) {
    double u2 = u * u, u3 = u2 * u;
    *z = c[3] + c[2] * u + c[1] * u2 + c[0] * u3;
    double e0 = 3.0 * c[0], e1 = 2.0 * c[1];
    *dz = c[2] + e1 * u + e0 * u2;
    *d2z = e1 + 2.0 * e0 * u;
}

void tr_eval(const tr_track *t, double s, double *z, double *dz, double *d2z) {
    double c[4], u;
    if (t->periodic) {
        double ds = t->ds;
        /* Beyond 2^52 intervals the interval index is not exact (and the search below would
         * not end): reduce by whole periods first. No run reaches it (1e14 m at ds = 0.02 m). */
        if (!(fabs(s) < 4503599627370496.0 * ds)) s = fmod(s, (double)t->n * ds);
        double fi = floor(s / ds);
        size_t i = fi > 0.0 ? (size_t)fi : 0u;
        while (i > 0 && (double)i * ds > s) i--; /* scipy: x[i] <= s < x[i + 1] */
        while ((double)(i + 1) * ds <= s) i++;
        double x0 = (double)i * ds, dx = (double)(i + 1) * ds - x0;
        const double *g0 = t->grid + 2 * (i % t->n), *g1 = t->grid + 2 * ((i + 1) % t->n);
        /* CubicHermiteSpline's coefficients of the interval */
        double slope = (g1[0] - g0[0]) / dx;
        double tt = (g0[1] + g1[1] - 2 * slope) / dx;
        c[0] = tt / dx;
        c[1] = (slope - g0[1]) / dx - tt;
        c[2] = g0[1];
        c[3] = g0[0];
        u = s - x0;
    } else {
        size_t lo = 0, hi = t->m - 1; /* largest i <= m - 2 with x[i] <= s */
        while (hi - lo > 1) {
            size_t mid = lo + (hi - lo) / 2;
            if (t->x[mid] <= s)
                lo = mid;
            else
                hi = mid;
        }
        memcpy(c, t->c + 4 * lo, sizeof c);
        u = s - t->x[lo];
    }
    poly(c, u, z, dz, d2z);
}
