/* Dense linear algebra and deterministic elementary functions of the native FMUs.
 *
 * docs/design.md §7.3: everything here is plain IEEE-754 double arithmetic in a fixed order
 * (no libm transcendental functions, no fused multiply-add), so that every platform the FMU
 * is built for computes the same bits. Matrices are row-major, n x n unless stated.
 */
#ifndef NATIVE_LINALG_H
#define NATIVE_LINALG_H

#include <stddef.h>

/* e^x, |relative error| below 2 ulp for |x| < 700; +inf above, 0 below the double range. */
double det_exp(double x);

/* ln x for x > 0 (within 2 ulp; frexp reduction to [1/sqrt 2, sqrt 2), atanh series); -inf for
 * 0, NaN for negative or NaN x, +inf for +inf. */
double det_log(double x);

/* x^y = e^(y ln x) for x > 0 (relative error below 1e-15 for |y ln x| < 40). */
double det_pow(double x, double y);

/* sin x and cos x for |x| < 1e6 (Cody-Waite reduction by pi/2; below 2 ulp there). */
void det_sincos(double x, double *s, double *c);

/* c = a b for n x n matrices (c must not alias a or b). */
void mat_mul(int n, const double *a, const double *b, double *c);

/* Maximum absolute column sum (1-norm); a NaN entry gives NaN. */
double mat_norm1(int n, const double *a);

/* LU factorisation with partial pivoting in place. Returns 0, or 1 if a pivot is zero or
 * not finite. */
int mat_lu(int n, double *a, int *piv);

/* Solve (LU) X = B for nrhs right-hand sides; b is n x nrhs row-major, overwritten by X. */
void mat_lu_solve(int n, const double *lu, const int *piv, int nrhs, double *b);

/* Workspace (in doubles) that mat_expm needs for an n x n matrix. */
#define MAT_EXPM_WORK(n) (8 * (n) * (n) + 2 * (n))

/* e = expm(a) by scaling and squaring with a Pade approximant of degree 3, 5, 7, 9 or 13
 * chosen as in Al-Mohy & Higham (2009), Algorithm 6.1, with exact 1-norms of the matrix
 * powers (docs/design.md §7.3). Returns 0 on success, -1 if a has a non-finite entry or a
 * norm too large to scale (more than 1000 squarings), -2 if the Pade denominator is
 * singular, -3 if the result is not finite. e must not alias a. On failure e is undefined. */
int mat_expm(int n, const double *a, double *e, double *work);

#endif
