/* Dense linear solves shared by the FMU wrapper (cosim_core.h: the LTI models' matrix
 * exponential) and the nonlinear FMU's trim (heli_init.c): one Gaussian elimination with
 * partial pivoting (Golub & Van Loan, Matrix Computations, 4th ed., 2013, alg. 3.4.1), so a
 * fix to it reaches both. static inline: a translation unit that does not call it compiles it
 * to nothing and says nothing under -Wall.
 */
#ifndef COSIM_LINALG_H
#define COSIM_LINALG_H

#include <math.h>

/* Solve a X = b in place for the n x n row-major a (LU with partial pivoting), m right-hand
 * sides: b is n x m row-major and receives the solution. Returns 0, or 1 if a is singular. */
static inline int cosim_solve(int n, int m, double *a, double *b) {
    int i, j, k, piv;
    double t, best;
    for (k = 0; k < n; k++) {
        piv = k;
        best = fabs(a[k * n + k]);
        for (i = k + 1; i < n; i++)
            if (fabs(a[i * n + k]) > best) { best = fabs(a[i * n + k]); piv = i; }
        if (!(best > 0.0)) return 1;
        if (piv != k) {
            for (j = 0; j < n; j++) { t = a[k * n + j]; a[k * n + j] = a[piv * n + j]; a[piv * n + j] = t; }
            for (j = 0; j < m; j++) { t = b[k * m + j]; b[k * m + j] = b[piv * m + j]; b[piv * m + j] = t; }
        }
        for (i = k + 1; i < n; i++) {
            t = a[i * n + k] / a[k * n + k];
            if (t == 0.0) continue;
            for (j = k; j < n; j++) a[i * n + j] -= t * a[k * n + j];
            for (j = 0; j < m; j++) b[i * m + j] -= t * b[k * m + j];
        }
    }
    for (k = n - 1; k >= 0; k--) {
        for (j = 0; j < m; j++) {
            t = b[k * m + j];
            for (i = k + 1; i < n; i++) t -= a[k * n + i] * b[i * m + j];
            b[k * m + j] = t / a[k * n + k];
        }
    }
    return 0;
}

#endif
