/*
 * lh_linalg: the few dense small-matrix routines the lighthouse solvers need
 * (n <= 12, row-major). Small enough that a library call (LAPACK) would cost
 * more in set-up than the sums, and the solvers need them allocation-free.
 *
 * Thread rules: pure functions on caller memory.
 */
#ifndef HMD_LH_LINALG_H
#define HMD_LH_LINALG_H

#include "tracking/quat.h"

#define LH_LINALG_MAX 12

/* The unit eigenvector of the smallest eigenvalue of the symmetric n x n
 * matrix a (cyclic Jacobi; a is destroyed). Returns that eigenvalue, NAN for
 * n out of range or a non-finite matrix. */
double lh_sym_min_eigvec(int n, double *a, double *v_out);

/* Solves a x = b in place (b becomes x) for a symmetric positive definite
 * n x n a (Cholesky; a is destroyed). Returns 0, or -1 when a is not
 * positive definite to working precision. */
int lh_chol_solve(int n, double *a, double *b);

/* The same in two parts, for any n >= 1 and many right-hand sides: a's
 * lower triangle becomes its Cholesky factor L (0, or -1 when not positive
 * definite), then b becomes (L L^T)^-1 b. */
int lh_chol_factor(int n, double *a);
void lh_chol_subst(int n, const double *l, double *b);

/* The rotation nearest (Frobenius) to the 3x3 m, det m > 0 (polar
 * decomposition by Newton's iteration), as a unit quaternion. Returns 0, -1
 * for a singular or non-finite m. */
int lh_nearest_rotation(const double m[9], quat *q_out);

/* The unit quaternion (w >= 0) of a rotation matrix r (row-major). */
quat lh_quat_from_matrix(const double r[9]);

#endif
