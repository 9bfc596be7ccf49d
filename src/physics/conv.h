/*
 * conv.h - internals of the conv table (src/physics/conv.c) exposed to the tests.
 */
#ifndef CTD_CONV_H
#define CTD_CONV_H

#include <stddef.h>

/* Highest zonal degree the exact method uses. */
#define CTD__CONV_LCAP 8192

/* The two zonal factors of PHYSICS.md 4, as functions of x = cos, s = sin:
 *   S(x) = (1 + 4 u^2 s^2)^(-(c+1)/2) x^2,  Dn(x) = exp(-(s^2/(x^2 beta^2))^p) / x^4. */
double ctd__conv_S(double c, double u, double x, double s);
double ctd__conv_Dn(double p, double beta, double x, double s);

/* Exact zonal coefficients of S (c, u) and Dn (p, beta) for l = 0..*lused
 * (<= lcap): the projection is repeated with doubled degree until the
 * coefficients have decayed to 1e-13 of their largest |f_l| or lcap is
 * reached.  coef has lcap + 1 entries. */
int ctd__conv_coefs_S(double c, double u, int lcap, double *coef, int *lused);
int ctd__conv_coefs_D(double p, double beta, int lcap, double *coef, int *lused);

/* C(theta_h) by Funk-Hecke from the exact coefficients (independent of the
 * direct quadrature of ctd_conv_direct), with the degree used in *lused. */
int ctd__conv_zonal(double theta_h, double p, double beta, double c, double u,
                    double *out, int *lused);

/* The fit of PHYSICS.md 4.1 on given samples: least squares of
 * scale (1 + 4 uprime^2 sh^2)^(-(c+1)/2) against C[n] at sh[n], scale and
 * uprime >= 0, over uprime in [0, 1e5].  resid = max |fit - C| / max C. */
int ctd__conv_fit_samples(size_t n, const double *sh, const double *C, double c,
                          double *scale, double *uprime, double *resid);

/* The 1000 fit abscissae sh = 1 - q/1000 of PHYSICS.md 4.1. */
#define CTD__CONV_NFIT 1000

#endif
