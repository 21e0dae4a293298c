/* ctypes probe of the track core (fmu_carbody/fmu/native/track/track_model.c) for
 * tests/test_track_fmu.py: numpy's generator, the spectra, the grid size and the synthesis grid. */
#include <stdlib.h>
#include <string.h>

#include "track_model.h"

#define PROBE __attribute__((visibility("default")))

static void *zalloc(void *ctx, size_t n) { (void)ctx; return calloc(1, n); }
static void release(void *ctx, void *p) { (void)ctx; free(p); }

PROBE void probe_uniform(unsigned seed, size_t n, double *out) {
    tr_pcg64 g;
    tr_pcg64_seed(&g, seed);
    for (size_t i = 0; i < n; i++) out[i] = tr_pcg64_double(&g);
}

PROBE void probe_next64(unsigned seed, size_t n, unsigned long long *out) {
    tr_pcg64 g;
    tr_pcg64_seed(&g, seed);
    for (size_t i = 0; i < n; i++) out[i] = tr_pcg64_next(&g);
}

PROBE void probe_psd(int spectrum, size_t n, const double *w, double *out) {
    for (size_t i = 0; i < n; i++) out[i] = tr_psd(spectrum, w[i]);
}

PROBE size_t probe_fast_len(double target) { return tr_fast_len(target); }

/* The synthesis grid (z_i, dz_i interleaved) into out (2 * cap doubles); its size in *n.
 * 0, or 1 with the reason in why. */
PROBE int probe_grid(int spectrum, double seed, double speed, double period, double step, double fmax,
               double *out, size_t cap, size_t *n, char *why, size_t why_size) {
    tr_synthesis p = {spectrum, seed, speed, period, step, fmax};
    tr_memory m = {zalloc, release, NULL};
    tr_track t;
    if (tr_synthesise(&p, &m, &t, why, why_size)) return 1;
    *n = t.n;
    memcpy(out, t.grid, 2 * (t.n < cap ? t.n : cap) * sizeof(double));
    tr_free(&t, &m);
    return 0;
}
