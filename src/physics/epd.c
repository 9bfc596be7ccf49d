/*
 * epd.c - the exponential power distribution: the NDF D(m) and the slope
 * marginal P2(x) (definitions in epd.h and PHYSICS.md 1-2).  Its
 * normalisation N(p) is the runtime's (src/runtime/epd_norm.c).
 *
 * P2(x) = 2 N exp(-|x|^(2p)) * I,
 *     I = integral_0^inf exp(-|x|^(2p) [(1 + y^2/x^2)^p - 1]) dy,
 * with (1 + y^2/x^2)^p - 1 = expm1(p log1p(y^2/x^2)) (no cancellation) and
 * the exp-sinh rule of quad.c for the y integral; at x = 0 the closed form
 * 2 N Gamma(1 + 1/(2p)).
 */
#include "physics/epd.h"
#include "numerics/quad.h"

#include <float.h>
#include <math.h>


int ctd__epd_ndf(double cos_theta, double beta, double p, double *out)
{
    double c = cos_theta, tan2, lnd, ln_n;
    int rc;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (isnan(c) || isnan(beta) || isnan(p) || !(beta > 0.0) || isinf(beta) || c > 1.0)
        return CTD_E_INVAL;
    if ((rc = ctd_epd_log_norm(p, &ln_n)) != CTD_OK)
        return rc;
    if (!(c > 0.0))
        return CTD_OK;
    tan2 = (1.0 - c) * (1.0 + c) / (c * c);
    /* ln D = ln N - 2 ln beta - (tan^2/beta^2)^p - 4 ln cos */
    lnd = ln_n - 2.0 * log(beta) - exp(p * (log(tan2) - 2.0 * log(beta))) - 4.0 * log(c);
    if (tan2 == 0.0)
        lnd = ln_n - 2.0 * log(beta);
    if (lnd > 709.0)
        return CTD_E_DOMAIN;
    *out = exp(lnd);
    return CTD_OK;
}

int ctd__epd_p2_zero(double p, double *out)
{
    double ln_n;
    int rc;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if ((rc = ctd_epd_log_norm(p, &ln_n)) != CTD_OK)
        return rc;
    *out = 2.0 * exp(ln_n + lgamma(1.0 + 0.5 / p));
    return CTD_OK;
}

typedef struct p2_ctx {
    double p, x2, x2p, lx2p; /* x^2, |x|^(2p) and its log */
} p2_ctx;

static double p2_integrand(void *vctx, double y, double d)
{
    const p2_ctx *c = vctx;
    double v, lv;
    (void)d;
    /* exp(-E), E = |x|^(2p) expm1(v), v = p log1p(y^2/x^2); formed in logs
     * when |x|^(2p) underflows or expm1(v) overflows (no 0 * inf). */
    v = c->p * log1p(y * y / c->x2);
    if (c->x2p > 1e-300 && v < 700.0)
        return exp(-c->x2p * expm1(v));
    if (!(v > 0.0))
        return 1.0;
    lv = v > 30.0 ? v + log1p(-exp(-v)) : log(expm1(v));
    return exp(-exp(c->lx2p + lv));
}

int ctd__epd_p2(double x, double p, double *out)
{
    p2_ctx c;
    double ln_n, integral, scale, ax = fabs(x);
    int rc;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (isnan(x) || isnan(p) || !(p > 0.0))
        return CTD_E_INVAL;
    if ((rc = ctd_epd_log_norm(p, &ln_n)) != CTD_OK)
        return rc;
    if (isinf(x))
        return CTD_OK;
    if (ax == 0.0)
        return ctd__epd_p2_zero(p, out);
    /* P2(x) - P2(0) = O(|x|^min(2, 2p + 1)): below |x| = 1e-100 that is
     * far below rounding, and x^2, x^(2p) could underflow. */
    if (ax < 1e-100)
        return ctd__epd_p2_zero(p, out);
    c.p = p;
    c.x2 = ax * ax;
    c.lx2p = 2.0 * p * log(ax);
    c.x2p = exp(c.lx2p);
    if (c.x2p > 1e6) /* exp(-x^(2p)) underflows: P2 = 0 */
        return CTD_OK;
    /* Width of the y integrand: ~1 for |x| <= 1, else the Gaussian width
     * x^(1-p) / sqrt(p) of exp(-p x^(2p-2) y^2). */
    scale = ax > 1.0 ? exp((1.0 - p) * log(ax)) / sqrt(p) : 1.0;
    rc = ctd__quad_exp_sinh(p2_integrand, &c, 0.0, scale, 0.0, 1e-14, 10, &integral, NULL);
    if (rc != CTD_OK)
        return rc == CTD_E_NOCONV ? CTD_E_NOCONV : rc;
    *out = 2.0 * exp(ln_n - c.x2p) * integral;
    return CTD_OK;
}
