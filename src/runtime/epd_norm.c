/*
 * epd_norm.c - the normalisation N(p) of the exponential power distribution
 * (PHYSICS.md 1), which the BRDF needs at run time.
 *
 * N(p) = p / (pi Gamma(1/p)) is written as 1 / (pi Gamma(1 + 1/p)) and
 * evaluated as exp(-ln pi - lgamma(1 + 1/p)): no overflow of Gamma(1/p)
 * (Gamma(20) ~ 1.2e17 at p = 0.05, Gamma(51.3) ~ 1e65 at p = 0.0195) and no
 * cancellation between ln p and lgamma(1/p) at large p.
 */
#include "ctd.h"

#include <float.h>
#include <math.h>

#define CTD_LN_PI 1.14472988584940017414

int ctd_epd_log_norm(double p, double *out)
{
    double v;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (isnan(p) || !(p > 0.0))
        return CTD_E_INVAL;
    if (isinf(p))
        return CTD_E_DOMAIN;
    v = -CTD_LN_PI - lgamma(1.0 + 1.0 / p);
    if (!isfinite(v))
        return CTD_E_DOMAIN; /* p below ~1e-306: ln N(p) < -DBL_MAX */
    *out = v;
    return CTD_OK;
}

int ctd_epd_norm(double p, double *out)
{
    double l;
    int rc;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if ((rc = ctd_epd_log_norm(p, &l)) != CTD_OK)
        return rc;
    /* N(p) < DBL_MIN (p below ~0.0033) cannot be returned to full
     * precision: callers must use ctd_epd_log_norm there. */
    if (l < log(DBL_MIN))
        return CTD_E_DOMAIN;
    *out = exp(l);
    return CTD_OK;
}
