/*
 * g1.c - Smith masking of the exponential power distribution: the direct
 * evaluators ctd_g1_lambda / ctd_g1_direct, the typed lookup ctd_g1_eval
 * and the generator of table "g1" (ctd__gen_g1).  PHYSICS.md section 2.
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
#include "physics/epd.h"
#include "generators/generate.h"
#include "runtime/table_impl.h"
#include "numerics/quad.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define CTD_LN_PI 1.14472988584940017414
#define G1_P_MIN 0.05
#define G1_P_MAX 5.0
#define G1_T_ASYM 1e8

/* Table presets (chosen with build/bench/bench_g1 --sweep; docs/g1.md). */
#define G1_RATIONAL_A 1.0
/* The p axis of default and compact: rational, w = p/(p + 0.2), dense at
 * small p like a log (node spacing ~ (p + 0.2)^2 instead of ~ p) but one
 * division instead of a log() per lookup.  With knots uniform in -1/p the
 * knot interval costs one more division (table.c, rel_uniform). */
#define G1_P_WARP_A 0.2
/* Stored encoding of G1: identity.  LOG1M (v = -ln(1 - G1)) was tried and
 * moved the worst cells without lowering the maximum error. */
#define G1_ENCODING CTD_ENC_IDENTITY
#define G1_DEFAULT_NP 360
#define G1_DEFAULT_NT 2560
#define G1_DEFAULT_KNOTS 16384
#define G1_COMPACT_NP 38
#define G1_COMPACT_NT 192
#define G1_COMPACT_KNOTS 1024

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
static double ln_m1(double p)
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
#define G1_QTOL 1e-8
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
        double m1 = exp(ln_m1(p));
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
        *out = (1.0 / t) / (exp(ln_m1(p)) + 0.5 / t);
        return CTD_OK;
    }
    if ((rc = ctd_g1_lambda(t, p, &lam)) != CTD_OK)
        return rc;
    *out = 1.0 / (1.0 + lam);
    return CTD_OK;
}

/* ---- typed lookup ------------------------------------------------------ */

int ctd_g1_eval(const ctd_table *g1, double p, double t, unsigned flags,
                double *out, unsigned *clamped)
{
    double x[2];
    unsigned cl;
    int rc;
    if (out == NULL) {
        if (clamped != NULL)
            *clamped = 0;
        return CTD_E_INVAL;
    }
    x[0] = p;
    x[1] = t;
    if (!(flags & CTD_FALLBACK_DIRECT))
        return ctd__typed_eval(g1, CTD__KIND_G1, x, out, clamped);
    rc = ctd__typed_eval(g1, CTD__KIND_G1, x, out, &cl);
    if (clamped != NULL)
        *clamped = cl;
    if (cl != 0 && rc == CTD_OK && (flags & CTD_FALLBACK_DIRECT)) {
        rc = ctd_g1_direct(t, p, out);
        if (rc != CTD_OK)
            *out = 0.0;
    }
    return rc;
}

/* ---- generator ---------------------------------------------------------- */

/* A layout: p axis, t axis, and optionally a relative t axis.  With
 * knots > 0 the stored t coordinate is t' = t / f(p), f piecewise linear
 * through `knots` knots uniform in -1/p with f = 1/M1(p): it moves the
 * masking transition, which sits near t ~ 1/M1(p) (4e-14 at p = 0.05,
 * 4.8 at p = 5), to t' ~ 1 for every p.  Without it no grid with a few
 * thousand nodes can resolve G1 at small p to 1e-6. */
typedef struct g1_layout {
    ctd__axis_plan p, t;
    int hp17_p, hp17_t; /* nodes by HP17's formulas (no override given) */
    size_t knots;
    int encoding;       /* of channel g1 (enum ctd_encoding) */
} g1_layout;

typedef struct g1_fill {
    const double *p, *t, *f; /* nodes, and f(p_i) (NULL: absolute t) */
    size_t nt;
    int encoding;
    double *values;
} g1_fill;

static int g1_fill_item(void *vctx, size_t i)
{
    const g1_fill *c = vctx;
    size_t ip = i / c->nt, it = i % c->nt;
    double t = c->t[it], v;
    int rc;
    if (c->f != NULL && isfinite(t))
        t *= c->f[ip];
    rc = ctd_g1_direct(t, c->p[ip], &v);
    if (rc != CTD_OK)
        return rc;
    if (c->encoding == CTD_ENC_IDENTITY) {
        c->values[i] = v;
        return CTD_OK;
    }
    rc = ctd_encode_value(c->encoding, v, &c->values[i]);
    return rc == CTD_E_DOMAIN ? CTD_OK : rc; /* G1 = 1: stored as the cap */
}

static int g1_point(void *ctx, const double *coords, double *values)
{
    (void)ctx;
    return ctd_g1_direct(coords[1], coords[0], &values[0]);
}

/* f(y) through the knots, exactly as the table evaluates it. */
static double knot_eval(const double *kx, const double *ky, size_t n, double y)
{
    size_t lo = 0, hi = n - 1;
    if (!(y > kx[0]))
        return ky[0];
    if (y >= kx[hi])
        return ky[hi];
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (kx[mid] <= y)
            lo = mid;
        else
            hi = mid;
    }
    return ky[lo] + (ky[hi] - ky[lo]) * (y - kx[lo]) / (kx[hi] - kx[lo]);
}

#define G1_MAX_POINTS 200000
#define G1_MAX_VALUES 50000000u
#define G1_MAX_KNOTS 65536u /* the format's limit on a relative axis */

static int g1_build(const g1_layout *L, const ctd_gen_opts *o, ctd_table **out,
                    double *max_err, double *worst, size_t *npts)
{
    ctd_axis ax[2];
    double *pn = NULL, *tn = NULL, *kx = NULL, *ky = NULL, *fp = NULL;
    const char *chan[1] = {"g1"};
    ctd_table *t = NULL;
    g1_fill fill;
    size_t i;
    int rc;

    *out = NULL;
    if (L->p.n < 2 || L->t.n < 2 || L->p.n > G1_MAX_VALUES / L->t.n)
        return CTD_E_LIMIT;
    pn = malloc(L->p.n * sizeof *pn);
    tn = malloc(L->t.n * sizeof *tn);
    if (pn == NULL || tn == NULL) {
        rc = CTD_E_NOMEM;
        goto done;
    }
    if (L->hp17_p) {
        /* row r holds p = 5/(100 - r) */
        for (i = 0; i < L->p.n; i++)
            pn[i] = 5.0 / (100.0 - (double)i);
    } else if ((rc = ctd__plan_nodes(&L->p, pn)) != CTD_OK) {
        goto done;
    }
    if (L->hp17_t) {
        /* column s holds t = 1/[ln(1/(1 - s/1000))]^20; node j is s = 999 - j */
        for (i = 0; i + 1 < L->t.n; i++) {
            double s = 999.0 - (double)i;
            tn[i] = exp(-20.0 * log(-log1p(-s / 1000.0)));
        }
        tn[L->t.n - 1] = HUGE_VAL;
    } else if ((rc = ctd__plan_nodes(&L->t, tn)) != CTD_OK) {
        goto done;
    }
    for (i = 0; i < L->p.n; i++)
        if (!(pn[i] >= G1_P_MIN && pn[i] <= G1_P_MAX)) {
            rc = CTD_E_DOMAIN;
            goto done;
        }
    memset(ax, 0, sizeof ax);
    ax[0].name = "p";
    ax[0].unit = "1";
    ax[0].warp = L->p.warp;
    ax[0].warp_a = L->p.warp_a;
    ax[0].n = L->p.n;
    ax[0].nodes = pn;
    ax[0].clamp_lo = ax[0].clamp_hi = NAN;
    ax[0].interp = ctd__plan_interp(o, "p", 1);
    ax[1].name = "t";
    ax[1].unit = "1";
    ax[1].warp = L->t.warp;
    ax[1].warp_a = L->t.warp_a;
    ax[1].n = L->t.n;
    ax[1].nodes = tn;
    ax[1].clamp_lo = ax[1].clamp_hi = NAN;
    ax[1].interp = ctd__plan_interp(o, "t", 1);
    if (L->knots >= 2) {
        double w0 = -1.0 / pn[0], w1 = -1.0 / pn[L->p.n - 1];
        kx = malloc(L->knots * sizeof *kx);
        ky = malloc(L->knots * sizeof *ky);
        fp = malloc(L->p.n * sizeof *fp);
        if (kx == NULL || ky == NULL || fp == NULL) {
            rc = CTD_E_NOMEM;
            goto done;
        }
        for (i = 0; i < L->knots; i++) {
            double w = w0 + (w1 - w0) * (double)i / (double)(L->knots - 1);
            kx[i] = i == 0 ? pn[0] : i + 1 == L->knots ? pn[L->p.n - 1] : -1.0 / w;
            ky[i] = exp(-ln_m1(kx[i]));
        }
        for (i = 0; i < L->p.n; i++)
            fp[i] = knot_eval(kx, ky, L->knots, pn[i]);
        ax[1].rel_axis = 0;
        ax[1].rel_n = L->knots;
        ax[1].rel_x = kx;
        ax[1].rel_y = ky;
    }
    if ((rc = ctd_table_create(&t, "g1", o->dtype ? o->dtype : CTD_F64, 2, ax, 1, chan)) != CTD_OK)
        goto done;
    if (L->encoding != CTD_ENC_IDENTITY &&
        (rc = ctd_table_set_encoding(t, 0, L->encoding)) != CTD_OK)
        goto done;
    fill.encoding = L->encoding;
    fill.p = pn;
    fill.t = tn;
    fill.f = fp;
    fill.nt = L->t.n;
    fill.values = ctd_table_values(t);
    rc = ctd__parallel_for(L->p.n * L->t.n, o->threads, g1_fill_item, &fill, o->progress,
                           o->progress_user, "g1 values");
    if (rc != CTD_OK)
        goto done;
    rc = ctd__measure_error(t, g1_point, NULL, o->threads, G1_MAX_POINTS, max_err, worst, npts);
done:
    free(pn);
    free(tn);
    free(kx);
    free(ky);
    free(fp);
    if (rc != CTD_OK) {
        ctd_table_free(t);
        t = NULL;
    }
    *out = t;
    return rc;
}

static void g1_preset(const char *range, g1_layout *L)
{
    memset(L, 0, sizeof *L);
    L->p.lo = G1_P_MIN;
    L->p.hi = G1_P_MAX;
    L->p.warp = CTD_WARP_RECIPROCAL;
    L->p.warp_a = 0.0;
    L->t.lo = 0.0;
    L->t.hi = HUGE_VAL;
    if (strcmp(range, "hp17") == 0) {
        L->p.n = 100;
        L->t.n = 1000;
        L->t.warp = CTD_WARP_EXPINVPOW;
        L->t.warp_a = 20.0;
        L->t.lo = exp(-20.0 * log(-log1p(-0.999)));
        L->hp17_p = L->hp17_t = 1;
    } else if (strcmp(range, "compact") == 0) {
        L->p.warp = CTD_WARP_RATIONAL;
        L->p.warp_a = G1_P_WARP_A;
        L->p.n = G1_COMPACT_NP;
        L->t.n = G1_COMPACT_NT;
        L->t.warp = CTD_WARP_RATIONAL;
        L->t.warp_a = G1_RATIONAL_A;
        L->knots = G1_COMPACT_KNOTS;
        L->encoding = G1_ENCODING;
    } else {
        L->p.warp = CTD_WARP_RATIONAL;
        L->p.warp_a = G1_P_WARP_A;
        L->p.n = G1_DEFAULT_NP;
        L->t.n = G1_DEFAULT_NT;
        L->t.warp = CTD_WARP_RATIONAL;
        L->t.warp_a = G1_RATIONAL_A;
        L->knots = G1_DEFAULT_KNOTS;
        L->encoding = G1_ENCODING;
    }
}

int ctd__gen_g1(const ctd_gen_opts *o, ctd_table **out)
{
    const char *range = o->range != NULL ? o->range : "default";
    g1_layout L;
    ctd_table *t = NULL;
    double err = 0.0, target, worst[2] = {0.0, 0.0};
    size_t npts = 0;
    int rc, iter;

    if (out == NULL)
        return CTD_E_INVAL;
    *out = NULL;
    if (o->method != NULL && strcmp(o->method, "direct") != 0)
        return CTD_E_UNSUPPORTED;
    g1_preset(range, &L);
    if (ctd__override(o, "p") != NULL) {
        ctd__plan_apply(&L.p, o, "p");
        L.hp17_p = 0;
    }
    if (ctd__override(o, "t") != NULL) {
        ctd__plan_apply(&L.t, o, "t");
        L.hp17_t = 0;
    }
    target = o->tol > 0.0 ? o->tol
             : strcmp(range, "compact") == 0 ? 1e-4
             : strcmp(range, "hp17") == 0 ? 0.0 : 1e-6;
    for (iter = 0;; iter++) {
        double grow;
        if ((rc = g1_build(&L, o, &t, &err, worst, &npts)) != CTD_OK)
            return rc;
        if (!(o->tol > 0.0) || err <= o->tol)
            break;
        if (iter >= 8) {
            ctd_table_free(t);
            return CTD_E_NOCONV;
        }
        /* bilinear error ~ h^2: grow both axes by sqrt(err/tol), a bit more */
        grow = 1.1 * sqrt(err / o->tol);
        if (grow > 4.0)
            grow = 4.0;
        L.p.n = (size_t)ceil((double)(L.p.n - 1) * grow) + 1;
        L.t.n = (size_t)ceil((double)(L.t.n - 1) * grow) + 1;
        /* the knots' share of the error also falls like 1/knots^2 */
        if (L.knots > 0) {
            double k = ceil((double)L.knots * grow);
            L.knots = k < (double)G1_MAX_KNOTS ? (size_t)k : G1_MAX_KNOTS;
        }
        L.hp17_p = L.hp17_t = 0;
        ctd_table_free(t);
        t = NULL;
    }
    if ((rc = ctd__meta_common(t, o, range, "direct")) != CTD_OK ||
        (rc = ctd__meta_setf(t, "quadrature",
                             "tanh-sinh in l = ln(1 + x/w0) on [0, ln(1 + (45 + 3.75/p)/w0)], "
                             "levels until successive estimates agree to %.0e (quadratic "
                             "convergence: ~1e-16); t >= %.0e: t M1 - 1/2",
                             G1_QTOL, G1_T_ASYM)) != CTD_OK ||
        (rc = target > 0.0 ? ctd__meta_setf(t, "tolerance", "%.3e", target)
                           : ctd_table_meta_set(t, "tolerance", "none (HP17's layout)")) != CTD_OK ||
        (rc = ctd__meta_error(t, &err, npts,
                              "max |table - ctd_g1_direct| over the centre (in warped "
                              "coordinates) of every cell, or a seeded sample of cells "
                              "each displaced from its centre by up to 1/4 cell")) != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    if ((rc = ctd__meta_setf(t, "error.worst", "p=%.6g t=%.6g", worst[0], worst[1])) != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    if (L.knots > 0 && (rc = ctd__meta_setf(t, "axis.t.relative",
                                            "t / f(p), f = 1/M1(p) = pi Gamma(1/p) / "
                                            "Gamma(3/(2p)) at %lu knots uniform in -1/p",
                                            (unsigned long)L.knots)) != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    *out = t;
    return CTD_OK;
}
