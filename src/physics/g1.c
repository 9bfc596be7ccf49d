/*
 * g1.c - Smith masking of the exponential power distribution: the direct
 * evaluators ctd_g1_lambda / ctd_g1_direct (PHYSICS.md section 2).  The
 * table's generator is src/generators/gen_g1.c.
 *
 * Lambda(t, p) = (2k/mu) int_mu^inf exp(-r^(2p)) r (sqrt(r^2-mu^2) - mu acos(mu/r)) dr,
 * k = N(p), mu = 1/t.  With w = r^(2p), w0 = mu^(2p), l = ln(w/w0) and
 * r = mu (1 + q), so that (1 + q)^2 = e^(l/p) and tau = sqrt(expm1(l/p))
 * gives sqrt(r^2 - mu^2) = mu tau and acos(mu/r) = atan(tau):
 *
 *   Lambda = (k mu^2 e^(-w0) / p) int_0^L exp(l/p - w0 expm1(l)) (tau - atan tau) dl.
 *
 *  - The cancelling difference sqrt(r^2-mu^2) - mu acos(mu/r) becomes
 *    tau - atan(tau), from its Taylor series below tau = 0.3; r - mu is never
 *    formed: near the singular endpoint l = 0 (behaviour l^(3/2)) the
 *    tanh-sinh rule hands the integrand l exactly.
 *  - L = ln(1 + (45 + 3.75/p)/w0): beyond x = w - w0 = 45 + 3.75/p the
 *    integrand (exp(-x) x^(3/(2p)) in x) is below 1e-18 of its peak.
 *  - The prefactor is formed in logs (it over/underflows on its own).
 *  - t >= 1e8: Lambda = t M1 - 1/2 + O(1/t), M1 = Gamma(3/(2p)) / (pi
 *    Gamma(1/p)); the O(1/t) term is P2(0)/(2t) < 1e-16 relative there.
 *  - Lambda(0) = 0; Lambda below DBL_MIN underflows to 0 (G1 = 1).
 */
#include "physics/g1.h"
#include "physics/epd.h"
#include "numerics/quad.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CTD_LN_PI 1.14472988584940017414


/* tau - atan(tau) without cancellation: tau^3/3 - tau^5/5 + ... below 0.3
 * (the 17th term is < 1e-18 of the sum there), else directly (cancellation
 * costs at most a factor 3/0.09 ~ 33 ulp at tau = 0.3, far less above). */
static double tau_minus_atan(double t)
{
    /* 1/(2k+1), k = 1..17 */
    static const double c[17] = {
        1.0 / 3.0,  1.0 / 5.0,  1.0 / 7.0,  1.0 / 9.0,  1.0 / 11.0, 1.0 / 13.0,
        1.0 / 15.0, 1.0 / 17.0, 1.0 / 19.0, 1.0 / 21.0, 1.0 / 23.0, 1.0 / 25.0,
        1.0 / 27.0, 1.0 / 29.0, 1.0 / 31.0, 1.0 / 33.0, 1.0 / 35.0};
    if (t < 0.3) {
        double t2 = t * t, s = 0.0;
        /* terms needed for t^(2K) < 1e-17 */
        int k = t < 1e-3 ? 2 : t < 1e-2 ? 4 : t < 0.03 ? 5 : t < 0.1 ? 8 : 16;
        /* Horner: t^3 (1/3 - t2 (1/5 - t2 (1/7 - ...))) */
        for (; k >= 0; k--)
            s = c[k] - t2 * s;
        return t * t2 * s;
    }
    return t - atan(t);
}

typedef struct lam_ctx {
    double w0, inv_p;
} lam_ctx;

/* Integrand in l = ln(w / w0) = ln(1 + x/w0):  with dx = w0 e^l dl,
 * (1 + q)^2 = e^(l/p) and tau = sqrt(expm1(l/p)),
 *   J dx = w0 exp(-w0 expm1(l) + l/p) (tau - atan(tau)) dl.
 * The factor w0 goes into the prefactor.  d >= 0 is l itself, exact near
 * the singular endpoint l = 0 (behaviour l^(3/2)). */
static double lam_f(void *vctx, double l, double d)
{
    const lam_ctx *c = vctx;
    double tau;
    if (d >= 0.0)
        l = d;
    tau = sqrt(expm1(l * c->inv_p));
    return exp(l * c->inv_p - c->w0 * expm1(l)) * tau_minus_atan(tau);
}

/* ln M1 = lgamma(3/(2p)) - ln pi - lgamma(1/p). */
double ctd__g1_ln_m1(double p)
{
    return lgamma(1.5 / p) - CTD_LN_PI - lgamma(1.0 / p);
}

static int check_args(double t, double p, double *out)
{
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (isnan(t) || isnan(p) || t < 0.0 || !(p > 0.0))
        return CTD_E_INVAL;
    if (p < G1_P_MIN || p > G1_P_MAX)
        return CTD_E_DOMAIN;
    return CTD_OK;
}

/* Lambda for finite t in (0, G1_T_ASYM); *out may underflow to 0.
 *   Lambda = (k mu^2 e^(-w0) / p) int_0^L exp(l/p - w0 expm1(l)) (tau - atan tau) dl
 * with L = ln(1 + X/w0), X = 45 + 3.75/p: beyond x = X the integrand
 * exp(-x) x^(3/(2p) - 1) is below 1e-18 of its peak.  tanh-sinh handles the
 * l^(3/2) endpoint; its estimates converge roughly quadratically in the
 * number of levels, so successive estimates agreeing to G1_QTOL = 1e-8 leave
 * an error far below that (checked to 1e-12 against mpmath in
 * tests/test_g1.c and tests/python/test_g1_reference.py). */
static int lambda_quad(double t, double p, double *out, ctd__quad_stat *st)
{
    lam_ctx c;
    double lnmu = -log(t), lnw0 = 2.0 * p * lnmu, ln_k, upper, integral = 0.0;
    int rc;
    if (lnw0 > log(1e6)) { /* Lambda < exp(-1e6 + 20 ln 1e6): underflows */
        *out = 0.0;
        return CTD_OK;
    }
    /* w0 enters as exp(-w0), so its relative error is multiplied by w0 (up
     * to ~700 where Lambda is representable): pow(t, -2p) is within an ulp,
     * exp(2p ln(1/t)) would not be. */
    c.w0 = pow(t, -2.0 * p);
    c.inv_p = 1.0 / p;
    if ((rc = ctd_epd_log_norm(p, &ln_k)) != CTD_OK)
        return rc;
    upper = log1p((45.0 + 3.75 / p) / c.w0);
    rc = ctd__quad_tanh_sinh(lam_f, &c, 0.0, upper, 0.0, G1_QTOL, 8, &integral, st);
    if (rc != CTD_OK)
        return rc;
    if (!(integral > 0.0)) {
        *out = 0.0;
        return CTD_OK;
    }
    *out = exp(ln_k + 2.0 * lnmu - c.w0 - log(p) + log(integral));
    return CTD_OK;
}

int ctd_g1_lambda(double t, double p, double *out)
{
    int rc = check_args(t, p, out);
    if (rc != CTD_OK)
        return rc;
    if (t == 0.0)
        return CTD_OK;
    if (isinf(t))
        return CTD_E_DOMAIN; /* Lambda(+inf) = +inf: not representable */
    if (t >= G1_T_ASYM) {
        double m1 = exp(ctd__g1_ln_m1(p));
        if (t > DBL_MAX / m1)
            return CTD_E_DOMAIN; /* Lambda itself overflows */
        *out = t * m1 - 0.5;
        return CTD_OK;
    }
    return lambda_quad(t, p, out, NULL);
}

int ctd_g1_direct(double t, double p, double *out)
{
    double lam;
    int rc = check_args(t, p, out);
    if (rc != CTD_OK)
        return rc;
    if (isinf(t))
        return CTD_OK; /* G1 = 0 */
    if (t >= G1_T_ASYM) {
        /* 1/(1 + t M1 - 1/2) = (1/t) / (M1 + 1/(2t)), no overflow */
        *out = (1.0 / t) / (exp(ctd__g1_ln_m1(p)) + 0.5 / t);
        return CTD_OK;
    }
    if ((rc = ctd_g1_lambda(t, p, &lam)) != CTD_OK)
        return rc;
    *out = 1.0 / (1.0 + lam);
    return CTD_OK;
}

