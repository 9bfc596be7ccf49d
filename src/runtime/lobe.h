/*
 * lobe.h - the mesh coordinate of table "lobe" (src/runtime/lobe.c), shared
 * by the runtime's lookups and BRDF, the generator and the probes.
 *
 * Table "lobe" holds v = ln(C N(p)/beta^2) of the exact convolution C of
 * docs/physics.md 4 (N(p)/beta^2 C is the convolution with the normalised
 * NDF) at nodes uniform in q = F(theta_h) / F(pi/2), with the density
 *   F'(t) = 1/(w + t) + KH/(WH + pi/2 - t) + KE/(we + |t - te|),
 * one term per feature of C, each a closed form of (p, beta, c, u):
 *   w  = clip(sqrt(wd^2 + ws^2)), wd = beta (ln 2)^(1/(2p)) (the NDF's
 *        half-width), ws = sqrt(2^(2/(c+1)) - 1)/(2u) (S's), clip(x) =
 *        x (pi/2)/sqrt(x^2 + (pi/2)^2) (smoothly below pi/2);
 *   te = atan(beta), we = sqrt((te/(2p))^2 + 1/(2u)^2) (the NDF's edge);
 *   KH = 0.4, WH = 0.01 (the horizon, where C falls like cos^2 to a floor).
 * u = 0 is taken as 1e-9.  Integrated:
 *   F(t) = ln(1 + t/w) + KH [ln(1 + (pi/2)/WH) - ln(1 + (pi/2 - t)/WH)]
 *        + KE [sgn(t - te) ln(1 + |t - te|/we) + ln(1 + te/we)].
 */
#ifndef CTD_RUNTIME_LOBE_H
#define CTD_RUNTIME_LOBE_H

#include "ctd.h"

#define CTD__LOBE_KH 0.4
#define CTD__LOBE_WH 0.01
#define CTD__LOBE_KE 0.6
/* Node values are ln(max(C, CTD__LOBE_FLOOR C(0)) N(p)/beta^2). */
#define CTD__LOBE_FLOOR 1e-9
/* The channel of table "lobe". */
#define CTD__LOBE_CHANNEL "ln_lobe"

/* The constants of one (p, beta, c). */
typedef struct ctd__lobe_pbc {
    double wd2;   /* wd^2 */
    double kc;    /* sqrt(2^(2/(c+1)) - 1) / 2 */
    double te;    /* atan(beta) */
    double ae2;   /* (te / (2p))^2 */
} ctd__lobe_pbc;

/* The mesh at one u. */
typedef struct ctd__lobe_mesh {
    double w, te, we;
    double ete;   /* KE ln(1 + te/we) + KH ln(1 + (pi/2)/WH) */
    double ifh;   /* 1 / F(pi/2) */
} ctd__lobe_mesh;

void ctd__lobe_pbc_make(ctd__lobe_pbc *k, double p, double beta, double c);
void ctd__lobe_mesh_make(ctd__lobe_mesh *m, const ctd__lobe_pbc *k, double u);
/* q(theta_h) in [0, 1] for theta_h in [0, pi/2]. */
double ctd__lobe_q(const ctd__lobe_mesh *m, double theta_h);
/* The inverse: theta_h with q(theta_h) = q, by bisection (generators). */
double ctd__lobe_theta(const ctd__lobe_mesh *m, double q);

/* Whether t is a lobe table: id "lobe", rank 5, channel ln_lobe. */
int ctd__lobe_table_ok(const ctd_table *t);

/* Clamps x[0..n-1] (p, beta, c[, u]) to lobe table t's axes, as its
 * lookups do (NaN to the low end); returns their clamp bits. */
unsigned ctd__lobe_clamp(const ctd_table *t, double *x, int n);

/* ctd_lobe_lookup on a lobe table (ctd__lobe_table_ok): the normalised
 * lobe C N(p)/beta^2 at the clamped point into *out (finite), the clamp
 * bits 0-4 into *bits; the table's cubic rule written out for the
 * generator's layout, else ctd_table_eval.  For the BRDF (brdf.c), the
 * public lookup and the generator's certificate alike. */
int ctd__lobe_eval(const ctd_table *t, double p, double beta, double c, double u, double theta_h,
                   double *out, unsigned *bits);

#endif
