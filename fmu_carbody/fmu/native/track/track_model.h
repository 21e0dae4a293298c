/* Track irregularity core of the TrackIrregularity FMU (docs/design.md §9.1).
 *
 * The realisation contract: for the same spectrum, seed, period, speed, step and band this
 * computes the profile fmu_carbody.track.synthesise_profile computes, i.e.
 *   - the phases of numpy's default_rng(seed).uniform(0, 2 pi, K) (SeedSequence + PCG64 +
 *     next_double, reproduced bit for bit),
 *   - the harmonic sum z(s) = sum_k a_k cos(Omega_k s + phi_k), a_k = sqrt(2 S_v ΔΩ), and its
 *     exact slope on the same grid of n points (n the smallest even 5-smooth number of at
 *     least ceil(L_p / lambda_min * 16), scipy.fft.next_fast_len), evaluated by an FFT of its
 *     own (the values agree with pocketfft's to rounding, ~1e-16 of the RMS),
 *   - scipy's CubicHermiteSpline through (z, dz/ds) on the grid, its coefficients and its
 *     evaluation in scipy's order of operations;
 * and, for a measured profile, evaluates the not-a-knot spline's PPoly coefficients that the
 * build wrote into resources/ (scipy's CubicSpline), the same way.
 * Deterministic arithmetic as the rest of the native code (docs/design.md §7.3).
 */
#ifndef NATIVE_TRACK_MODEL_H
#define NATIVE_TRACK_MODEL_H

#include <stddef.h>
#include <stdint.h>

#define TR_N_WHEELSETS 4
/* Largest synthesis grid (points): 4 Mi, i.e. L_p / lambda_min up to 262144 (at 200 km/h and
 * 1 ms a comfort window of about 1700 s); the synthesis then needs 48 bytes per point. */
#define TR_MAX_GRID (1u << 22)

/* Spectrum codes of the Integer parameter track.spectrum (fmu_carbody.fmu.native.track). */
enum {
    TR_MEASURED = 0, /* the measured profile in resources/ (profile builds only) */
    TR_GERMAN_HIGH = 1,
    TR_GERMAN_LOW = 2,
    TR_FRA_1 = 3, /* ... TR_FRA_1 + 5 = FRA class 6 */
    TR_CHINESE = 9,
    TR_N_CODES = 10
};

/* Memory services (like malloc: the memory is not necessarily zeroed). */
typedef struct {
    void *(*alloc)(void *ctx, size_t size);
    void (*release)(void *ctx, void *p);
    void *ctx;
} tr_memory;

/* What a synthesis depends on (all checked by tr_check). */
typedef struct {
    int spectrum;        /* 1..9 */
    double seed;         /* integer >= 0 */
    double speed_kmh;    /* V [km/h] > 0 */
    double period;       /* L_p [m] */
    double step;         /* h [s]: caps f_max at 1/(4h) */
    double max_frequency; /* f_max [Hz] */
} tr_synthesis;

/* A C1 piecewise cubic z(s). Periodic (synthesis): the grid s_i = i ds, nodes z_i = grid[2i],
 * dz/ds_i = grid[2i+1] with i taken mod n. Measured: scipy PPoly breakpoints x[0..m-1] and
 * coefficients c[4 i + 0..3] of interval i. */
typedef struct {
    int periodic;
    size_t n;
    double ds;
    double *grid;
    size_t m;
    double *x, *c;
    double start, end; /* measured: x[0], x[m-1] */
} tr_track;

/* One-sided spatial PSD S_v(Omega) [m^2/(rad/m)] of spectrum code 1..9 at Omega [rad/m], in
 * the order of operations of fmu_carbody.track.spectra. */
double tr_psd(int spectrum, double omega);

/* Smallest 2^a 3^b 5^c >= target (scipy.fft.next_fast_len(target, real=True)); 0 if above
 * TR_MAX_GRID. */
size_t tr_fast_len(double target);

/* numpy.random.default_rng(seed) for 0 <= seed < 2^32: SeedSequence(seed) seeding PCG64. */
typedef struct {
    uint64_t state_hi, state_lo, inc_hi, inc_lo;
} tr_pcg64;
void tr_pcg64_seed(tr_pcg64 *g, uint32_t seed);
uint64_t tr_pcg64_next(tr_pcg64 *g);
/* Generator.random(): (next >> 11) 2^-53. */
double tr_pcg64_double(tr_pcg64 *g);

/* Check the synthesis parameters; on failure 1 and "<parameter> = <value>: <rule>" in why.
 * *n_grid gets the grid size. */
int tr_check(const tr_synthesis *p, size_t *n_grid, char *why, size_t why_size);
/* The single-value rules of tr_check's seed, period, step and f_max (what the FMU declares as
 * their ranges): 0, or 1 with "<parameter> = <value>: <rule>" in why. */
int tr_check_values(const tr_synthesis *p, char *why, size_t why_size);
/* Synthesise the periodic profile (tr_check first). 0, or 1 with why (out of memory). */
int tr_synthesise(const tr_synthesis *p, const tr_memory *mem, tr_track *track, char *why,
                  size_t why_size);
/* Free what tr_synthesise or tr_read_profile allocated; the track is empty afterwards. */
void tr_free(tr_track *track, const tr_memory *mem);

/* Read a measured profile written by fmu_carbody (resources/profile.bin, format in
 * fmu_carbody.fmu.native.track). 0, or 1 with why. */
int tr_read_profile(const char *path, const tr_memory *mem, tr_track *track, char *why,
                    size_t why_size);

/* z, dz/ds and d2z/ds2 at s (s >= 0 for periodic tracks; start <= s <= end for measured ones,
 * the caller clips). */
void tr_eval(const tr_track *track, double s, double *z, double *dz, double *d2z);

#endif
