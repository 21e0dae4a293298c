/* Dense linear algebra and deterministic elementary functions (docs/design.md §7.3). */
#include "linalg.h"

#include <math.h>
#include <string.h>

#include "native_fp.h"

/* ------------------------------------------------------------------ elementary functions */

/* ln 2 = LN2_HI + LN2_LO with LN2_HI of 32 significant bits: k LN2_HI is exact for |k| < 2^21. */
static const double LN2_HI = 0x1.62e42feep-1;
static const double LN2_LO = 0x1.a39ef35793c76p-33;
static const double INV_LN2 = 0x1.71547652b82fep+0;

double det_exp(double x) {
    if (x != x) return x;
    if (x > 709.782712893384) return HUGE_VAL;
    if (x < -745.2) return 0.0;
    double k = floor(x * INV_LN2 + 0.5);
    double r = (x - k * LN2_HI) - k * LN2_LO; /* |r| <= ln2/2 (+ rounding) */
    /* Taylor series to r^13: the remainder (ln2/2)^14/14! is below 1e-17 relative. */
    double p = 1.0 / 6227020800.0;
    p = p * r + 1.0 / 479001600.0;
    p = p * r + 1.0 / 39916800.0;
    p = p * r + 1.0 / 3628800.0;
    p = p * r + 1.0 / 362880.0;
    p = p * r + 1.0 / 40320.0;
    p = p * r + 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    return ldexp(p, (int)k);
}

double det_log(double x) {
    if (x != x || x < 0.0) return (x - x) / (x - x); /* NaN */
    if (x == 0.0) return -HUGE_VAL;
    if (x > 1.7976931348623157e308) return x;
    int e;
    double m = frexp(x, &e); /* x = m 2^e, m in [1/2, 1) */
    if (m < 0x1.6a09e667f3bcdp-1) { /* 1/sqrt 2: m in [1/sqrt 2, sqrt 2) */
        m *= 2.0;
        e--;
    }
    /* ln m = 2 atanh f, f = (m - 1)/(m + 1), |f| <= 0.1716: the series to f^27 leaves less
     * than 1e-18 relative. */
    double f = (m - 1.0) / (m + 1.0), z = f * f;
    double p = 1.0 / 27.0;
    p = p * z + 1.0 / 25.0;
    p = p * z + 1.0 / 23.0;
    p = p * z + 1.0 / 21.0;
    p = p * z + 1.0 / 19.0;
    p = p * z + 1.0 / 17.0;
    p = p * z + 1.0 / 15.0;
    p = p * z + 1.0 / 13.0;
    p = p * z + 1.0 / 11.0;
    p = p * z + 1.0 / 9.0;
    p = p * z + 1.0 / 7.0;
    p = p * z + 1.0 / 5.0;
    p = p * z + 1.0 / 3.0;
    double lm = 2.0 * f + 2.0 * f * (z * p);
    double k = (double)e;
    return k * LN2_HI + (lm + k * LN2_LO);
}

double det_pow(double x, double y) { return det_exp(y * det_log(x)); }

/* pi/2 = PIO2_1 + PIO2_2 + PIO2_3, the first two of 33 significant bits. */
static const double PIO2_1 = 0x1.921fb544p+0;
static const double PIO2_2 = 0x1.0b4611a6p-34;
static const double PIO2_3 = 0x1.3198a2e037073p-69;
static const double TWO_OVER_PI = 0x1.45f306dc9c883p-1;

static double sin_kernel(double r) {
    double z = r * r;
    double p = 1.0 / 355687428096000.0; /* 1/17! */
    p = p * z - 1.0 / 1307674368000.0;
    p = p * z + 1.0 / 6227020800.0;
    p = p * z - 1.0 / 39916800.0;
    p = p * z + 1.0 / 362880.0;
    p = p * z - 1.0 / 5040.0;
    p = p * z + 1.0 / 120.0;
    p = p * z - 1.0 / 6.0;
    return r + r * (z * p);
}

static double cos_kernel(double r) {
    double z = r * r;
    double p = 1.0 / 6402373705728000.0; /* 1/18! */
    p = p * z - 1.0 / 20922789888000.0;
    p = p * z + 1.0 / 87178291200.0;
    p = p * z - 1.0 / 479001600.0;
    p = p * z + 1.0 / 3628800.0;
    p = p * z - 1.0 / 40320.0;
    p = p * z + 1.0 / 720.0;
    p = p * z - 1.0 / 24.0;
    p = p * z + 0.5;
    return 1.0 - z * p;
}

void det_sincos(double x, double *s, double *c) {
    double k = floor(x * TWO_OVER_PI + 0.5);
    double r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3; /* |r| <= pi/4 (+ rounding) */
    double sr = sin_kernel(r), cr = cos_kernel(r);
    long q = (long)fmod(k, 4.0);
    if (q < 0) q += 4;
    switch (q) {
        case 0: *s = sr; *c = cr; break;
        case 1: *s = cr; *c = -sr; break;
        case 2: *s = -sr; *c = -cr; break;
        default: *s = -cr; *c = sr; break;
    }
}

/* ------------------------------------------------------------------ matrices */

void mat_mul(int n, const double *a, const double *b, double *c) {
    for (int i = 0; i < n; i++) {
        double *ci = c + (size_t)i * n;
        for (int j = 0; j < n; j++) ci[j] = 0.0;
        for (int k = 0; k < n; k++) {
            double aik = a[(size_t)i * n + k];
            const double *bk = b + (size_t)k * n;
            for (int j = 0; j < n; j++) ci[j] += aik * bk[j];
        }
    }
}

double mat_norm1(int n, const double *a) {
    double best = 0.0;
    for (int j = 0; j < n; j++) {
        double sum = 0.0;
        for (int i = 0; i < n; i++) sum += fabs(a[(size_t)i * n + j]);
        if (sum != sum) return sum;
        if (sum > best) best = sum;
    }
    return best;
}

int mat_lu(int n, double *a, int *piv) {
    for (int k = 0; k < n; k++) {
        int p = k;
        double best = fabs(a[(size_t)k * n + k]);
        for (int i = k + 1; i < n; i++) {
            double v = fabs(a[(size_t)i * n + k]);
            if (v > best) {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if (!(best > 0.0) || !isfinite(best)) return 1;
        if (p != k) {
            for (int j = 0; j < n; j++) {
                double t = a[(size_t)k * n + j];
                a[(size_t)k * n + j] = a[(size_t)p * n + j];
                a[(size_t)p * n + j] = t;
            }
        }
        double pivot = a[(size_t)k * n + k];
        for (int i = k + 1; i < n; i++) {
            double l = a[(size_t)i * n + k] / pivot;
            a[(size_t)i * n + k] = l;
            for (int j = k + 1; j < n; j++) a[(size_t)i * n + j] -= l * a[(size_t)k * n + j];
        }
    }
    return 0;
}

void mat_lu_solve(int n, const double *lu, const int *piv, int nrhs, double *b) {
    for (int k = 0; k < n; k++) {
        int p = piv[k];
        if (p != k) {
            for (int j = 0; j < nrhs; j++) {
                double t = b[(size_t)k * nrhs + j];
                b[(size_t)k * nrhs + j] = b[(size_t)p * nrhs + j];
                b[(size_t)p * nrhs + j] = t;
            }
        }
    }
    for (int i = 1; i < n; i++) { /* forward: unit lower triangle */
        for (int k = 0; k < i; k++) {
            double l = lu[(size_t)i * n + k];
            for (int j = 0; j < nrhs; j++) b[(size_t)i * nrhs + j] -= l * b[(size_t)k * nrhs + j];
        }
    }
    for (int i = n - 1; i >= 0; i--) { /* backward: upper triangle */
        for (int k = i + 1; k < n; k++) {
            double u = lu[(size_t)i * n + k];
            for (int j = 0; j < nrhs; j++) b[(size_t)i * nrhs + j] -= u * b[(size_t)k * nrhs + j];
        }
        double d = lu[(size_t)i * n + i];
        for (int j = 0; j < nrhs; j++) b[(size_t)i * nrhs + j] /= d;
    }
}

/* ------------------------------------------------------------------ matrix exponential */

/* Pade coefficients b_0..b_m of r_m (Higham 2005, eq. 2.2 ff). */
static const double PADE3[] = {120.0, 60.0, 12.0, 1.0};
static const double PADE5[] = {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0};
static const double PADE7[] = {17297280.0, 8648640.0, 1995840.0, 277200.0,
                               25200.0,    1512.0,    56.0,      1.0};
static const double PADE9[] = {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0,
                               30270240.0,    2162160.0,    110880.0,     3960.0,
                               90.0,          1.0};
static const double PADE13[] = {64764752532480000.0, 32382376266240000.0, 7771770303897600.0,
                                1187353796428800.0,  129060195264000.0,   10559470521600.0,
                                670442572800.0,      33522128640.0,       1323241920.0,
                                40840800.0,          960960.0,            16380.0,
                                182.0,               1.0};

/* theta_m of Al-Mohy & Higham (2009), Table 3.1 (double precision); THETA13_2005 is
 * Higham's (2005) bound on the 1-norm, used when the powers' norms overflow. */
static const double THETA3 = 1.495585217958292e-2;
static const double THETA5 = 2.539398330063230e-1;
static const double THETA7 = 9.504178996162932e-1;
static const double THETA9 = 2.097847961257068e0;
static const double THETA13 = 4.25;
static const double THETA13_2005 = 5.371920351148152;

/* 1/|c_{2m+1}| = (2m)! (2m+1)! / (m!)^2: the leading coefficient of the backward error. */
static double c_recip(int m) {
    switch (m) {
        case 3: return 100800.0;
        case 5: return 10059033600.0;
        case 7: return 4487938430976000.0;
        case 9: return 5914384781877411840000.0;
        default: return 113250775606021113483283660800000000.0;
    }
}

static double power(double x, int k) {
    double r = 1.0;
    for (int i = 0; i < k; i++) r *= x;
    return r;
}

/* ||A^k||_1 2^{-s k} <= theta^k, i.e. ||(2^-s A)^k||^{1/k} <= theta. */
static int below(double norm_k, int k, int s, double theta) {
    return ldexp(norm_k, -s * k) <= power(theta, k);
}

/* ell(2^-s A, m) of Al-Mohy & Higham (2009), eq. (5.1): extra squarings so that the
 * truncation error of r_m stays below the unit roundoff, from the exact 1-norm of
 * |2^-s A|^{2m+1} (vector-matrix products with the all-ones vector). Returns -1 on overflow. */
static int ell(int n, const double *a, double norm_a, int s, int m, double *v, double *w) {
    double f = ldexp(1.0, -s); /* exact scaling by a power of two */
    for (int j = 0; j < n; j++) v[j] = 1.0;
    for (int p = 0; p < 2 * m + 1; p++) {
        for (int j = 0; j < n; j++) w[j] = 0.0;
        for (int i = 0; i < n; i++) {
            double vi = v[i];
            const double *ai = a + (size_t)i * n;
            for (int j = 0; j < n; j++) w[j] += vi * (fabs(ai[j]) * f);
        }
        memcpy(v, w, (size_t)n * sizeof(double));
    }
    double big = 0.0;
    for (int j = 0; j < n; j++)
        if (v[j] > big) big = v[j];
    double alpha = big / (ldexp(norm_a, -s) * c_recip(m));
    if (!isfinite(alpha)) return -1;
    double q = ldexp(alpha, 53); /* alpha / u, u = 2^-53 */
    int l = 0;
    while (q > 1.0) {
        q = ldexp(q, -2 * m);
        l++;
    }
    return l;
}

static void scale(int n, double *a, int e) {
    for (int i = 0; i < n * n; i++) a[i] = ldexp(a[i], e);
}

static void identity(int n, double *a) {
    memset(a, 0, (size_t)n * n * sizeof(double));
    for (int i = 0; i < n; i++) a[(size_t)i * n + i] = 1.0;
}

/* r_m(A) = (V - U)^{-1} (V + U) for m = 3, 5, 7, 9 from the even powers pw[0] = I (unused),
 * pw[1] = A^2, pw[2] = A^4, ...; result in u. */
static void pade_low(int n, const double *a, const double *const *pw, const double *b, int m,
                     double *u, double *v, double *t) {
    size_t nn = (size_t)n * n;
    for (size_t i = 0; i < nn; i++) {
        t[i] = 0.0;
        v[i] = 0.0;
    }
    for (int k = m / 2; k >= 1; k--) {
        for (size_t i = 0; i < nn; i++) {
            t[i] += b[2 * k + 1] * pw[k][i];
            v[i] += b[2 * k] * pw[k][i];
        }
    }
    for (int i = 0; i < n; i++) {
        t[(size_t)i * n + i] += b[1];
        v[(size_t)i * n + i] += b[0];
    }
    mat_mul(n, a, t, u);
}

static void pade13(int n, const double *a, const double *a2, const double *a4, const double *a6,
                   double *u, double *v, double *t) {
    const double *b = PADE13;
    size_t nn = (size_t)n * n;
    for (size_t i = 0; i < nn; i++) t[i] = b[13] * a6[i] + b[11] * a4[i] + b[9] * a2[i];
    mat_mul(n, a6, t, u);
    for (size_t i = 0; i < nn; i++) u[i] += b[7] * a6[i] + b[5] * a4[i] + b[3] * a2[i];
    for (int i = 0; i < n; i++) u[(size_t)i * n + i] += b[1];
    mat_mul(n, a, u, t); /* t = U */
    for (size_t i = 0; i < nn; i++) u[i] = b[12] * a6[i] + b[10] * a4[i] + b[8] * a2[i];
    mat_mul(n, a6, u, v);
    for (size_t i = 0; i < nn; i++) v[i] += b[6] * a6[i] + b[4] * a4[i] + b[2] * a2[i];
    for (int i = 0; i < n; i++) v[(size_t)i * n + i] += b[0];
    memcpy(u, t, nn * sizeof(double));
}

int mat_expm(int n, const double *a, double *e, double *work) {
    enum { MAX_N = 64 };
    int piv[MAX_N];
    if (n <= 0 || n > MAX_N) return -1;
    size_t nn = (size_t)n * n;
    double *as = work, *a2 = as + nn, *a4 = a2 + nn, *a6 = a4 + nn, *a8 = a6 + nn;
    double *u = a8 + nn, *v = u + nn, *t = v + nn, *vec = t + nn, *vec2 = vec + n;

    double norm_a = mat_norm1(n, a);
    if (!isfinite(norm_a)) return -1;
    if (norm_a == 0.0) {
        identity(n, e);
        return 0;
    }
    memcpy(as, a, nn * sizeof(double));
    mat_mul(n, as, as, a2);
    mat_mul(n, a2, a2, a4);
    mat_mul(n, a2, a4, a6);
    double n4 = mat_norm1(n, a4), n6 = mat_norm1(n, a6);

    int m = 0, s = 0;
    const double *pw[5] = {NULL, a2, a4, a6, a8};
    if (below(n4, 4, 0, THETA3) && below(n6, 6, 0, THETA3) &&
        ell(n, as, norm_a, 0, 3, vec, vec2) == 0) {
        m = 3;
    } else if (below(n4, 4, 0, THETA5) && below(n6, 6, 0, THETA5) &&
               ell(n, as, norm_a, 0, 5, vec, vec2) == 0) {
        m = 5;
    } else {
        mat_mul(n, a4, a4, a8);
        double n8 = mat_norm1(n, a8);
        if (below(n6, 6, 0, THETA7) && below(n8, 8, 0, THETA7) &&
            ell(n, as, norm_a, 0, 7, vec, vec2) == 0) {
            m = 7;
        } else if (below(n6, 6, 0, THETA9) && below(n8, 8, 0, THETA9) &&
                   ell(n, as, norm_a, 0, 9, vec, vec2) == 0) {
            m = 9;
        } else {
            m = 13;
            mat_mul(n, a4, a6, t);
            double n10 = mat_norm1(n, t);
            if (isfinite(n6) && isfinite(n8) && isfinite(n10)) {
                /* s = max(ceil(log2(eta5 / theta13)), 0), eta5 = min(max(d6, d8), max(d8, d10)). */
                while (s <= 1100 && !((below(n6, 6, s, THETA13) && below(n8, 8, s, THETA13)) ||
                                      (below(n8, 8, s, THETA13) && below(n10, 10, s, THETA13))))
                    s++;
                int extra = ell(n, as, norm_a, s, 13, vec, vec2);
                if (extra < 0) return -1;
                s += extra;
                if (s > 1000) return -1;
                scale(n, as, -s);
                scale(n, a2, -2 * s);
                scale(n, a4, -4 * s);
                scale(n, a6, -6 * s);
            } else {
                /* Powers overflow: Higham (2005)'s choice from ||A||_1 alone. */
                while (s <= 1100 && !(ldexp(norm_a, -s) <= THETA13_2005)) s++;
                if (s > 1000) return -1;
                scale(n, as, -s);
                mat_mul(n, as, as, a2);
                mat_mul(n, a2, a2, a4);
                mat_mul(n, a2, a4, a6);
            }
        }
    }

    if (m == 13) {
        pade13(n, as, a2, a4, a6, u, v, t);
    } else {
        const double *b = m == 3 ? PADE3 : m == 5 ? PADE5 : m == 7 ? PADE7 : PADE9;
        pade_low(n, as, pw, b, m, u, v, t);
    }
    /* (V - U) X = (V + U) */
    for (size_t i = 0; i < nn; i++) {
        double ui = u[i], vi = v[i];
        t[i] = vi - ui;
        u[i] = vi + ui;
    }
    if (mat_lu(n, t, piv) != 0) return -2;
    mat_lu_solve(n, t, piv, n, u);
    /* Undo the scaling: X <- X^2, s times (a2 is free now). */
    double *x = u, *y = a2;
    for (int k = 0; k < s; k++) {
        mat_mul(n, x, x, y);
        double *tmp = x;
        x = y;
        y = tmp;
    }
    for (size_t i = 0; i < nn; i++) {
        if (!isfinite(x[i])) return -3;
        e[i] = x[i];
    }
    return 0;
}
