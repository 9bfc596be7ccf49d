/*
 * epd.h - the exponential power distribution (EPD) of HP17 (internal).
 *
 *     D(m) = N(p)/beta^2 exp(-(tan^2 theta_m / beta^2)^p) / cos^4 theta_m
 *     N(p) = p / (pi Gamma(1/p)) = 1 / (pi Gamma(1 + 1/p))
 *     P2(x) = N(p) * integral over y in R of exp(-(x^2 + y^2)^p) dy
 *
 * P2 is the marginal of the unit-roughness slope density N exp(-|s|^(2p))
 * (integral of P2 over R is 1).  The public ctd_epd_norm / ctd_epd_log_norm
 * are declared in ctd.h and defined in epd.c.
 */
#ifndef CTD_EPD_H
#define CTD_EPD_H

#include "ctd.h"

/* D(m) for a facet at cos(theta_m) = cos_theta, roughness beta > 0, shape
 * p > 0.  cos_theta <= 0 gives 0; cos_theta in (0, 1].  Evaluated in logs,
 * so it is 0 (not NaN) where it underflows and CTD_E_DOMAIN where it would
 * overflow (out = 0).  Relative error ~ a few ulps times (tan^2/beta^2)^p. */
int ctd__epd_ndf(double cos_theta, double beta, double p, double *out);

/* The slope marginal P2(x) at unit roughness, x real, p > 0; relative error
 * <= 1e-12 for p in [0.05, 5] (exp-sinh quadrature of the y integral with
 * exp(-|x|^(2p)) factored out).  *out underflows gracefully to 0. */
int ctd__epd_p2(double x, double p, double *out);

/* P2(0) = 2 N(p) Gamma(1 + 1/(2p)) in closed form. */
int ctd__epd_p2_zero(double p, double *out);

#endif
