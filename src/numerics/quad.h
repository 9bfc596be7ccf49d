/*
 * quad.h - libctd's internal quadrature toolkit (not installed).
 *
 * Three families, each with a stated reach (verified by tests/test_quad.c
 * against exact integrals):
 *  - ctd__gauss_legendre: fixed n-point rules.
 *  - ctd__quad_gk: adaptive Gauss-Kronrod (G7/K15, global bisection of the
 *    interval with the largest error estimate).  Finite or infinite limits
 *    (infinite ranges are mapped to (0, 1] by x = a + (1 - u)/u).  For
 *    smooth integrands it reaches rel_tol down to ~1e-14.
 *  - ctd__quad_tanh_sinh on finite [a, b] and ctd__quad_exp_sinh on
 *    [a, +inf): double-exponential rules for algebraic/log endpoint
 *    singularities and exponentially decaying tails.  The step h is halved
 *    (reusing old nodes) until successive estimates agree; they reach
 *    rel_tol down to ~1e-15 for integrands analytic inside the interval.
 *    The integrand receives the distance to the nearest endpoint computed
 *    without cancellation, so it can evaluate (x - a)^alpha accurately.
 *
 * All routines: return CTD_OK when the error estimate meets
 * max(abs_tol, rel_tol * |result|); CTD_E_NOCONV when it does not (the best
 * estimate is still stored); CTD_E_DOMAIN when the integrand returned a
 * non-finite value (result 0); CTD_E_INVAL on bad arguments (result 0).
 * They allocate nothing, are reentrant and thread safe.
 */
#ifndef CTD_QUAD_H
#define CTD_QUAD_H

#include "ctd.h"

/* n-point Gauss-Legendre nodes x[n] (ascending) and weights w[n] on [-1, 1].
 * Newton on the three-term recurrence from Tricomi's initial guesses;
 * nodes and weights to a few ulps for n up to 10^5.  Returns CTD_E_INVAL for
 * n == 0. */
int ctd__gauss_legendre(size_t n, double *x, double *w);

/* Plain integrand for Gauss-Kronrod. */
typedef double (*ctd__integrand)(void *ctx, double x);

/* Integrand for the double-exponential rules: x is the abscissa and d the
 * signed distance to the nearest endpoint, computed exactly from the
 * transformation: d = x - a (>= 0) near a, d = x - b (<= 0) near b.  For
 * exp-sinh d = x - a always. */
typedef double (*ctd__integrand_de)(void *ctx, double x, double d);

/* Optional statistics (pass NULL when not wanted). */
typedef struct ctd__quad_stat {
    double abserr;   /* estimated absolute error of *result             */
    size_t evals;    /* integrand evaluations                           */
    int levels;      /* DE: step halvings done; GK: intervals used      */
} ctd__quad_stat;

/* Most intervals ctd__quad_gk ever keeps (fixed stack workspace). */
#define CTD__GK_MAX_INTERVALS 500

/* Adaptive Gauss-Kronrod G7/K15 of f over [a, b]; a < b, either may be
 * infinite (a = -inf and b = +inf together are allowed too).  abs_tol >= 0,
 * rel_tol >= 0, not both 0.  Error estimate: QUADPACK's
 * 200 |K15 - G7| scaled estimate, summed over intervals. */
int ctd__quad_gk(ctd__integrand f, void *ctx, double a, double b,
                 double abs_tol, double rel_tol, double *result,
                 ctd__quad_stat *st);

/* tanh-sinh on finite [a, b], a < b:
 *   x = (a+b)/2 + (b-a)/2 tanh(pi/2 sinh u).
 * Starts at h = 1/2 and halves h up to max_levels (0 or > 8: 8) times. */
int ctd__quad_tanh_sinh(ctd__integrand_de f, void *ctx, double a, double b,
                        double abs_tol, double rel_tol, int max_levels,
                        double *result, ctd__quad_stat *st);

/* exp-sinh on [a, +inf), a finite:  x = a + scale * exp(pi/2 sinh u).
 * scale > 0 should be the width of the bulk of the integrand (1 if
 * unknown).  Starts at h = 1/2 and halves h up to max_levels (0 or > 8: 8)
 * times. */
int ctd__quad_exp_sinh(ctd__integrand_de f, void *ctx, double a, double scale,
                       double abs_tol, double rel_tol, int max_levels,
                       double *result, ctd__quad_stat *st);

#endif
