/*
 * zonal.h - zonal (axially symmetric) functions on the sphere: Legendre
 * polynomials, Legendre projections and the Funk-Hecke convolution.
 * Internal to libctd (see zonal.c for the maths and the accuracy claims).
 */
#ifndef CTD_ZONAL_H
#define CTD_ZONAL_H

#include <stddef.h>

/* A zonal function f(theta) given as f(x = cos theta, s = sin theta), both
 * passed so that narrow lobes avoid the cancellation in 1 - x^2.  It is only
 * ever called for theta in [0, pi/2] (x >= 0): every function here vanishes
 * on the lower hemisphere. */
typedef double (*ctd__zonal_fn)(void *ctx, double x, double s);

/* P_0(x) .. P_lmax(x) into p[lmax + 1] by the three-term recurrence.
 * lmax >= 0, |x| <= 1. */
void ctd__legendre_all(double x, int lmax, double *p);

/* Zonal coefficients f_l = 2 pi * int_0^1 f(x) P_l(x) dx, l = 0..lmax, into
 * coef[lmax + 1], by composite 20-point Gauss-Legendre in theta on a mesh
 * refined geometrically towards theta = 0 below `width` (the angular scale
 * of f's peak, radians) and with panels no wider than 6 pi / (lmax + 1) so
 * that P_lmax is resolved.  Returns CTD_OK, CTD_E_INVAL or CTD_E_NOMEM. */
int ctd__zonal_project(ctd__zonal_fn f, void *ctx, double width, int lmax,
                       double *coef);

/* The same for nf functions f(ctx[i], x, s) sharing one mesh (one width):
 * function i's coefficients go to coef + i cs.  Each function gets exactly
 * the coefficients ctd__zonal_project gives it alone where every function is
 * non-zero at the same nodes (the mesh and the order of every sum are the
 * same); the Legendre recurrence, most of the work, is shared. */
int ctd__zonal_project_multi(ctd__zonal_fn f, void *const *ctx, size_t nf, double width,
                             int lmax, double *coef, size_t cs);

/* HP17's projection (PHYSICS.md 4.1): the left Riemann sum
 *     f_l = 2 pi / nq * sum_{q=0}^{nq-1} f(x_q) P_l(x_q),  x_q = 1 - q / nq. */
int ctd__zonal_project_riemann(ctd__zonal_fn f, void *ctx, size_t nq, int lmax,
                               double *coef);

/* Funk-Hecke: (a*b)(x) = sum_{l=0}^{lmax} (2l+1)/(4 pi) a_l b_l P_l(x). */
double ctd__zonal_conv(const double *a, const double *b, int lmax, double x);

#endif
