/*
 * conv.h - internals of the conv table (src/physics/conv.c) exposed to the tests.
 */
#ifndef CTD_CONV_H
#define CTD_CONV_H

#include <stddef.h>

#include "ctd.h"
#include "numerics/zonal.h"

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

/* Relative error of a lobe L1 = s1 (1 + 4 u1^2 x)^(-(c+1)/2) against
 * L0 = s0 (1 + 4 u0^2 x)^(-(c+1)/2), x = sin^2 theta_h in [0, 1]:
 * max |L1/L0 - 1| over the x where L0 >= floor L0(0).  L1/L0 is monotone in
 * x, so the maximum is at x = 0 or at the end of that range.  s0 <= 0 gives
 * 0 when s1 == s0, else HUGE_VAL. */
double ctd__conv_lobe_relerr(double c, double s0, double u0, double s1, double u1,
                             double floor);

/* The 1000 fit abscissae sh = 1 - q/1000 of PHYSICS.md 4.1. */
#define CTD__CONV_NFIT 1000


/* ---- shared with the generator (src/generators/gen_conv.c) ---------- */

/* HP17's recipe (PHYSICS.md 4.1): zonal degrees 0..HP17_L, Riemann sums
 * over HP17_NQ samples of x = cos theta. */
#define HP17_L 99
#define HP17_NQ 600000
/* Degree cap of the exact fits (table cells, ctd_conv_fit).  Raising it to
 * CTD__CONV_LCAP = 8192 changes fitted scale/uprime by < 1e-9 relative at
 * the narrowest cell (p = 5, beta = 0.0029, c = 3.02, u = 100; asserted by
 * tests/test_conv.c test_fit_degree_cap), far below interpolation error. */
#define LFIT 4096

/* The parameters of one zonal factor (ctd__conv_zs_fn: S at (c, u)). */
typedef struct ctd__conv_fn_par {
    double a, b;     /* (c, u) for S, (p, beta) for D */
    double scale;    /* constant factor (N(p)/beta^2 for HP17's D, else 1) */
} ctd__conv_fn_par;

double ctd__conv_zs_fn(void *ctx, double x, double s);
/* ln N(p). */
double ctd__conv_log_norm(double p);
/* Angular width of S's peak at u (the projection mesh's scale). */
double ctd__conv_width_S(double u);
/* Degree for the product S_l D_l of two coefficient series. */
int ctd__conv_product_degree(const double *s, int ls, const double *d, int ld);
/* nf projections on one mesh with doubling degree until the coefficients
 * have decayed (up to lcap); function i's coefficients at coef + i cs. */
int ctd__conv_coefs_adaptive_multi(ctd__zonal_fn fn, void *const *ctx, size_t nf,
                                   double width, int lcap, double *coef, size_t cs,
                                   int *lused);
/* The projections of one (p, beta) by either method (hp17 != 0: HP17's). */
int ctd__conv_project_D(int hp17, double p, double beta, double *coef, int *lused);
int ctd__conv_project_S(int hp17, double c, double u, double *coef, int *lused);
/* The fit abscissae sh[q] = 1 - q/NFIT and ch[q] = sqrt(1 - sh^2). */
void ctd__conv_fit_abscissae(double *sh, double *ch);
/* out[3] = scale, uprime, resid of one cell from C at the fit samples;
 * dscale is the factor already inside D (N(p)/beta^2 for HP17, else 1). */
int ctd__conv_fit_from_samples(int hp17, double u, double c, double dscale,
                               const double *sh, const double *C, double *out);
/* Fit methods: "exact" (or NULL) -> CTD__CONV_EXACT, "hp17" ->
 * CTD__CONV_HP17, "energy" -> CTD__CONV_ENERGY, else CTD_E_INVAL. */
#define CTD__CONV_EXACT 0
#define CTD__CONV_HP17 1
#define CTD__CONV_ENERGY 2
int ctd__conv_method_code(const char *method, int *code);

/* The energy-preserving fit (method "energy", docs/conv.md): the lobe
 * scale (1 + 4 uprime^2 sh^2)^(-(c+1)/2) whose integral over the hemisphere
 * in sin theta_h cos theta_h d theta_h equals ec, the same integral of C, and
 * whose uprime minimises the squared misfit of ln C at the samples sh[n] and
 * at theta_h = 0 (C(0) = c0), each weighted by the quintic smoothstep of
 * t = log10(C / (EFIT_FLOOR c0)) clamped to [0, 1]: 1 above 1e-2 of the peak,
 * 0 below 1e-3.
 * uprime in [1e-3, 1e5]; resid = max |fit - C| / max C over the samples. */
#define EFIT_FLOOR 1e-3
int ctd__conv_fit_energy(size_t n, const double *sh, const double *C, double c0, double ec,
                         double c, double *scale, double *uprime, double *resid);
/* I[l] = int_0^1 x P_l(x) dx, l = 0..L, so that the energy of a zonal series
 * sum t_l P_l(cos theta_h) is sum t_l I_l. */
void ctd__conv_energy_weights(int L, double *I);
/* CTD_OK when (p, beta, c, u) is in the domain of the fit. */
int ctd__conv_args_ok(double p, double beta, double c, double u);
/* HP17's betamax(p) knots (PHYSICS.md 4.1) and the function through them. */
extern const double ctd__conv_betamax_p[98];
extern const double ctd__conv_betamax_v[98];
double ctd__conv_betamax_at(double p);

#endif
