/*
 * conv.c - table conv: the spherical convolution C = S*D of the diffraction
 * lobe with the NDF (PHYSICS.md 4), its two-parameter fit, the HP17 recipe
 * that reproduces the shipped table, the exact method, and the typed lookup.
 *
 *   S(x)  = (1 + 4 u^2 (1 - x^2))^(-(c+1)/2) x^2          (x = h.m > 0)
 *   Dn(m) = exp(-(tan^2 theta_m / beta^2)^p) / cos^4 theta_m  (m.n > 0)
 *   C(theta_h) = int S(h.m) Dn(m) d omega_m
 *
 * Two independent evaluators of C:
 *  - ctd_conv_direct: nested adaptive Gauss-Legendre in spherical coordinates
 *    about n, (theta, phi) of m, with
 *        C = int_0^{pi/2} sin t Dn(t) [2 int_0^{phi_max} S(A + B cos phi) dphi] dt,
 *        A = cos theta_h cos t, B = sin theta_h sin t,
 *    phi_max = acos(-A/B) where the clip h.m = 0 is reached (S is C^1 there,
 *    so the inner integrand is smooth on [0, phi_max]).  Breakpoints put
 *    panels at the scale of each peak: geometric towards t = 0 at the scale
 *    beta (D's peak, a cusp for p < 1), geometric about t = theta_h at the
 *    scale 1/(2u) (S's peak), the clip onset t = pi/2 - theta_h, and in phi
 *    geometric from 0 at the scale sqrt((1/(4u^2) + (t-theta_h)^2) / B).
 *    Every panel is bisected until its 16-point GL value changes by at most
 *    1e-13 of the whole integral (positive integrands, so the estimate from
 *    the initial panels is a safe scale) or 1e-14 of itself (the rounding
 *    floor).  The accepted value is the finer of the two, whose error is far
 *    below the test quantity.  Observed agreement with the zonal path and
 *    closed forms: 1e-12 relative or better; the contract is 1e-8.
 *  - the zonal path (Funk-Hecke, zonal.c) with coefficients computed to the
 *    degree at which they have decayed (up to CTD__CONV_LCAP; LFIT for fits).
 *    This is what the tables use: the projections of every D (p, beta) and
 *    S (c, u) are computed once per table (the S of one u for all c on one
 *    mesh, sharing the Legendre recurrence), and C at the 1000 fit samples
 *    is a blocked matrix product with P_l(cos theta_q) generated on the fly,
 *    each sample summed only to the degree Bernstein's bound on |P_l| says
 *    it needs (series_at_samples).
 * The tests check one against the other, against closed forms at p = 1,
 * u = 0, and against scipy (tests/python/test_conv_reference.py).
 *
 * The fit: for fixed uprime the best scale is linear least squares,
 *   scale = sum C g / sum g^2,  g_q = (1 + 4 v sh_q^2)^(-(c+1)/2),  v = uprime^2,
 * so the fit is a 1-D minimisation of E(v) = sum (scale g - C)^2.  It scans
 * uprime on a fixed log grid (0 and 10^(-3 + k/3), k = 0..24) on every 8th
 * sample, then polishes the best grid minimum (and the runner-up local
 * minimum when the scan cannot separate them within 25%) by safeguarded
 * Newton on dE/dv (envelope theorem: dE/dv = 2 scale sum r g_v), first on the
 * scan's samples to 1e-6, then on all samples to 1e-13, and keeps the lower.
 * Nothing depends on neighbouring cells.
 */
#include "physics/conv.h"
#include "generators/generate.h"
#include "runtime/table_impl.h"
#include "numerics/quad.h"
#include "numerics/zonal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define HALF_PI 1.57079632679489661923

/* ------------------------------------------------------------------ */
/* The two factors                                                     */
/* ------------------------------------------------------------------ */

double ctd__conv_S(double c, double u, double x, double s)
{
    if (!(x > 0.0))
        return 0.0;
    return x * x * exp(-0.5 * (c + 1.0) * log1p(4.0 * u * u * s * s));
}

double ctd__conv_Dn(double p, double beta, double x, double s)
{
    double t2, e;
    if (!(x > 0.0))
        return 0.0;
    if (s == 0.0)
        return 1.0 / (x * x * x * x);
    t2 = (s / x) * (s / x) / (beta * beta);
    e = exp(p * log(t2));
    if (e > 745.0)
        return 0.0;
    return exp(-e - 4.0 * log(x));
}

/* ln N(p), N(p) = p / (pi Gamma(1/p)). */
static double log_norm(double p)
{
    return log(p) - log(PI) - lgamma(1.0 / p);
}

/* ------------------------------------------------------------------ */
/* Adaptive Gauss-Legendre on panels                                   */
/* ------------------------------------------------------------------ */

#define AQ_N 16
#define AQ_STACK 256

typedef double (*aq_fn)(void *ctx, double t);

typedef struct aq_rule {
    double x[AQ_N], w[AQ_N];
} aq_rule;

static double aq_panel(const aq_rule *r, aq_fn f, void *ctx, double a, double b)
{
    double c = 0.5 * (a + b), h = 0.5 * (b - a), s = 0.0;
    int j;
    for (j = 0; j < AQ_N; j++)
        s += r->w[j] * f(ctx, c + h * r->x[j]);
    return s * h;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y ? 1 : 0;
}

/* Integral of a non-negative f over [brk[0], brk[n-1]] (brk sorted; equal
 * neighbours skipped).  Each panel is bisected until the GL value changes
 * by <= rtol * (estimate of the whole integral), or by <= 1e-14 of the
 * panel's own value (the rounding floor of f), with at most max_evals
 * evaluations of f (CTD_E_NOCONV beyond). */
static int aq_integrate(const aq_rule *r, aq_fn f, void *ctx, const double *brk,
                        size_t nbrk, double rtol, long max_evals, double *out)
{
    double sa[AQ_STACK], sb[AQ_STACK], si[AQ_STACK];
    double est = 0.0, sum = 0.0;
    size_t top = 0, k;
    long evals = 0;

    *out = 0.0;
    for (k = nbrk; k-- > 1;) {
        double a = brk[k - 1], b = brk[k];
        if (!(b > a))
            continue;
        if (top >= AQ_STACK)
            return CTD_E_NOCONV;
        sa[top] = a;
        sb[top] = b;
        si[top] = aq_panel(r, f, ctx, a, b);
        est += fabs(si[top]);
        top++;
    }
    if (!(est > 0.0))
        return isfinite(est) ? CTD_OK : CTD_E_NOCONV;
    while (top > 0) {
        double a, b, m, il, ir, iw;
        top--;
        a = sa[top];
        b = sb[top];
        iw = si[top];
        m = 0.5 * (a + b);
        il = aq_panel(r, f, ctx, a, m);
        ir = aq_panel(r, f, ctx, m, b);
        evals += 2 * AQ_N;
        if (fabs(il + ir - iw) <= rtol * est ||
            fabs(il + ir - iw) <= 1e-14 * (fabs(il) + fabs(ir)) || !(m > a && b > m)) {
            sum += il + ir;
            continue;
        }
        if (top + 2 > AQ_STACK || evals > max_evals)
            return CTD_E_NOCONV;
        sa[top] = m; sb[top] = b; si[top] = ir; top++;
        sa[top] = a; sb[top] = m; si[top] = il; top++;
    }
    if (!isfinite(sum))
        return CTD_E_NOCONV;
    *out = sum;
    return CTD_OK;
}

/* ------------------------------------------------------------------ */
/* Direct quadrature of C(theta_h)                                     */
/* ------------------------------------------------------------------ */

typedef struct direct_ctx {
    aq_rule rule;
    double th, p, beta, c, u;
    double ch, sh;
    /* inner state for the current t */
    double A, B, dd;
    long calls; /* outer integrand evaluations, bounded by DIRECT_MAX_OUTER */
    int status;
} direct_ctx;

/* Work bound of the nested quadrature: a call that has not converged after
 * this many outer evaluations (each an inner adaptive integral) fails with
 * CTD_E_NOCONV instead of running for minutes. */
#define DIRECT_MAX_OUTER 20000L

/* S(A + B cos phi); near x = 1 the form 1 - x = 2 sin^2((t - th)/2) +
 * 2 B sin^2(phi/2) keeps sin^2 accurate for narrow lobes, elsewhere the
 * direct form keeps x accurate near the clip x = 0. */
static double inner_fn(void *vctx, double phi)
{
    direct_ctx *d = vctx;
    double x = d->A + d->B * cos(phi), s2;
    if (x > 0.5) {
        /* near the peak: 1 - x without cancellation */
        double sp = sin(0.5 * phi);
        double omx = d->dd + 2.0 * d->B * sp * sp;
        x = 1.0 - omx;
        s2 = omx * (1.0 + x);
    } else {
        if (!(x > 0.0))
            return 0.0;
        s2 = (1.0 - x) * (1.0 + x);
    }
    return x * x * exp(-0.5 * (d->c + 1.0) * log1p(4.0 * d->u * d->u * s2));
}

static double outer_fn(void *vctx, double t)
{
    direct_ctx *d = vctx;
    double st = sin(t), ct = cos(t), dn, brk[48], phimax, phw, val;
    size_t nb = 0;
    int rc;

    if (d->status != CTD_OK)
        return 0.0; /* already failed: finish the outer pass cheaply */
    if (++d->calls > DIRECT_MAX_OUTER) {
        d->status = CTD_E_NOCONV;
        return 0.0;
    }
    dn = ctd__conv_Dn(d->p, d->beta, ct, st);
    if (dn == 0.0 || st == 0.0)
        return 0.0;
    d->A = d->ch * ct;
    d->B = d->sh * st;
    {
        double hs = sin(0.5 * (t - d->th));
        d->dd = 2.0 * hs * hs;
    }
    if (d->B <= 1e-300) {
        /* theta_h = 0: h.m = cos t for every phi. */
        return st * dn * 2.0 * PI *
               ctd__conv_S(d->c, d->u, cos(t - d->th), fabs(sin(t - d->th)));
    }
    phimax = d->A >= d->B ? PI : acos(-d->A / d->B);
    if (d->u > 0.0) {
        double dt = t - d->th;
        phw = sqrt((0.25 / (d->u * d->u) + dt * dt) / d->B);
    } else {
        phw = PI;
    }
    brk[nb++] = 0.0;
    if (phw < phimax) {
        double q = phw / 16.0;
        while (q < phimax && nb < 46) {
            brk[nb++] = q;
            q *= 4.0;
        }
    }
    brk[nb++] = phimax;
    rc = aq_integrate(&d->rule, inner_fn, d, brk, nb, 1e-13, 100000L, &val);
    if (rc != CTD_OK) {
        d->status = rc;
        return 0.0;
    }
    return st * dn * 2.0 * val;
}

int ctd_conv_direct(double theta_h, double p, double beta, double c, double u,
                    double *out)
{
    direct_ctx d;
    double brk[160], q, v;
    size_t nb = 0, k;
    int rc;

    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (isnan(theta_h) || isnan(p) || isnan(beta) || isnan(c) || isnan(u))
        return CTD_E_INVAL;
    if (!(theta_h >= 0.0 && theta_h <= HALF_PI) || !(p >= 0.1 && p <= 10.0) ||
        !(beta >= 1e-4 && beta <= 2.0) || !(c > 1.0 && c <= 10.0) ||
        !(u >= 0.0 && u <= 1000.0))
        return CTD_E_DOMAIN;
    memset(&d, 0, sizeof d);
    if ((rc = ctd__gauss_legendre(AQ_N, d.rule.x, d.rule.w)) != CTD_OK)
        return rc;
    d.th = theta_h;
    d.p = p;
    d.beta = beta;
    d.c = c;
    d.u = u;
    d.ch = cos(theta_h);
    d.sh = sin(theta_h);

    /* D's peak: geometric towards 0 below beta, doubling above. */
    brk[nb++] = 0.0;
    for (k = 30; k >= 1; k--)
        brk[nb++] = ldexp(beta, -(int)k);
    for (q = beta; q < HALF_PI && nb < 70; q *= 2.0)
        brk[nb++] = q;
    /* S's peak about theta_h. */
    if (u > 0.0) {
        double w = 0.5 / u;
        for (q = w / 4.0; q < HALF_PI && nb < 150; q *= 4.0) {
            if (theta_h - q > 0.0)
                brk[nb++] = theta_h - q;
            if (theta_h + q < HALF_PI)
                brk[nb++] = theta_h + q;
        }
    }
    brk[nb++] = theta_h;
    if (HALF_PI - theta_h > 0.0)
        brk[nb++] = HALF_PI - theta_h;
    brk[nb++] = HALF_PI;
    for (k = 0; k < nb; k++) {
        if (brk[k] < 0.0)
            brk[k] = 0.0;
        if (brk[k] > HALF_PI)
            brk[k] = HALF_PI;
    }
    qsort(brk, nb, sizeof brk[0], cmp_double);
    rc = aq_integrate(&d.rule, outer_fn, &d, brk, nb, 1e-13, 100000L, &v);
    if (rc == CTD_OK && d.status != CTD_OK)
        rc = d.status;
    if (rc != CTD_OK)
        return rc;
    if (!isfinite(v) || v < 0.0)
        return CTD_E_NOCONV;
    *out = v;
    return CTD_OK;
}

/* ------------------------------------------------------------------ */
/* Exact zonal coefficients                                            */
/* ------------------------------------------------------------------ */

typedef struct fn_par {
    double a, b;     /* (c, u) for S, (p, beta) for D */
    double scale;    /* constant factor (N(p)/beta^2 for HP17's D, else 1) */
} fn_par;

static double zs_fn(void *ctx, double x, double s)
{
    const fn_par *f = ctx;
    return f->scale * ctd__conv_S(f->a, f->b, x, s);
}

static double zd_fn(void *ctx, double x, double s)
{
    const fn_par *f = ctx;
    return f->scale * ctd__conv_Dn(f->a, f->b, x, s);
}

/* The stopping rule of the doubling degree: coefficients c[0..L] are done
 * when max_{l > 3L/4} |c_l| <= 1e-13 max_l |c_l| (rounding leaves |c_l| ~
 * 1e-16 max |c_l|) or L = lcap.  Then *last is the degree kept: trailing
 * coefficients below 1e-15 max |c_l| trimmed (none at the cap). */
static int coefs_done(const double *c, int L, int lcap, int *last)
{
    double m = 0.0, tail = 0.0;
    int l;
    for (l = 0; l <= L; l++) {
        double v = fabs(c[l]);
        if (v > m)
            m = v;
        if (l > 3 * L / 4 && v > tail)
            tail = v;
    }
    if (!(tail <= 1e-13 * m || L >= lcap))
        return 0;
    *last = L;
    if (tail <= 1e-13 * m)
        while (*last > 0 && fabs(c[*last]) <= 1e-15 * m)
            (*last)--;
    return 1;
}

/* Projects with doubling degree until coefs_done. */
static int coefs_adaptive(ctd__zonal_fn fn, void *ctx, double width, int lcap,
                          double *coef, int *lused)
{
    int L = 64, rc;
    while (L < lcap && (double)L * width < 12.0)
        L *= 2;
    if (L > lcap)
        L = lcap;
    for (;;) {
        if ((rc = ctd__zonal_project(fn, ctx, width, L, coef)) != CTD_OK)
            return rc;
        if (coefs_done(coef, L, lcap, lused))
            return CTD_OK;
        L = 2 * L > lcap ? lcap : 2 * L;
    }
}

/* coefs_adaptive for nf functions with one width (one mesh), sharing the
 * Legendre recurrence (ctd__zonal_project_multi): each function leaves the
 * doubling sequence at the degree coefs_adaptive would stop it at alone, with
 * the same coefficients.  Function i: coef + i cs (cs >= lcap + 1), lused[i]. */
static int coefs_adaptive_multi(ctd__zonal_fn fn, void *const *ctx, size_t nf, double width,
                                int lcap, double *coef, size_t cs, int *lused)
{
    int L = 64, rc = CTD_OK, l;
    size_t *act, nact = nf, i, k;
    void **actx;
    double *tmp;
    while (L < lcap && (double)L * width < 12.0)
        L *= 2;
    if (L > lcap)
        L = lcap;
    tmp = malloc(nf * ((size_t)lcap + 1) * sizeof(double) + nf * (sizeof(size_t) + sizeof(void *)));
    if (tmp == NULL)
        return CTD_E_NOMEM;
    act = (size_t *)(void *)(tmp + nf * ((size_t)lcap + 1));
    actx = (void **)(void *)(act + nf);
    for (i = 0; i < nf; i++)
        act[i] = i;
    while (nact > 0) {
        size_t keep = 0;
        for (k = 0; k < nact; k++)
            actx[k] = ctx[act[k]];
        if ((rc = ctd__zonal_project_multi(fn, actx, nact, width, L, tmp, (size_t)L + 1)) !=
            CTD_OK)
            break;
        for (k = 0; k < nact; k++) {
            const double *c = tmp + k * ((size_t)L + 1);
            if (coefs_done(c, L, lcap, &lused[act[k]])) {
                for (l = 0; l <= L; l++)
                    coef[act[k] * cs + (size_t)l] = c[l];
            } else {
                act[keep++] = act[k];
            }
        }
        nact = keep;
        L = 2 * L > lcap ? lcap : 2 * L;
    }
    free(tmp);
    return rc;
}

static double width_S(double u)
{
    return u > 0.0 ? 0.5 / u : 1.0;
}

int ctd__conv_coefs_S(double c, double u, int lcap, double *coef, int *lused)
{
    fn_par f;
    if (coef == NULL || lused == NULL || lcap < 1 || !(c > 1.0) || !(u >= 0.0))
        return CTD_E_INVAL;
    f.a = c;
    f.b = u;
    f.scale = 1.0;
    return coefs_adaptive(zs_fn, &f, width_S(u), lcap, coef, lused);
}

int ctd__conv_coefs_D(double p, double beta, int lcap, double *coef, int *lused)
{
    fn_par f;
    if (coef == NULL || lused == NULL || lcap < 1 || !(p > 0.0) || !(beta > 0.0))
        return CTD_E_INVAL;
    f.a = p;
    f.b = beta;
    f.scale = 1.0;
    return coefs_adaptive(zd_fn, &f, beta, lcap, coef, lused);
}

/* Degree for the product S_l D_l: both series are available to min(LS, LD);
 * trailing terms whose absolute sum is below 1e-14 of C(0) = sum t_l are
 * dropped. */
static int product_degree(const double *s, int ls, const double *d, int ld)
{
    int L = ls < ld ? ls : ld, l;
    double total = 0.0, tail = 0.0;
    for (l = 0; l <= L; l++)
        total += (double)(2 * l + 1) * s[l] * d[l];
    total = fabs(total);
    while (L > 0) {
        double v = (double)(2 * L + 1) * fabs(s[L] * d[L]);
        if (tail + v > 1e-14 * total)
            break;
        tail += v;
        L--;
    }
    return L;
}

int ctd__conv_zonal(double theta_h, double p, double beta, double c, double u,
                    double *out, int *lused)
{
    double *s, *d;
    int ls, ld, L, rc;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (!(theta_h >= 0.0 && theta_h <= HALF_PI))
        return CTD_E_DOMAIN;
    s = malloc(2 * ((size_t)CTD__CONV_LCAP + 1) * sizeof(double));
    if (s == NULL)
        return CTD_E_NOMEM;
    d = s + CTD__CONV_LCAP + 1;
    rc = ctd__conv_coefs_S(c, u, CTD__CONV_LCAP, s, &ls);
    if (rc == CTD_OK)
        rc = ctd__conv_coefs_D(p, beta, CTD__CONV_LCAP, d, &ld);
    if (rc == CTD_OK) {
        L = product_degree(s, ls, d, ld);
        *out = ctd__zonal_conv(s, d, L, cos(theta_h));
        if (lused != NULL)
            *lused = L;
    }
    free(s);
    return rc;
}

/* ------------------------------------------------------------------ */
/* The fit                                                             */
/* ------------------------------------------------------------------ */

typedef struct fit_prob {
    size_t n, stride;   /* samples used: indices 0, stride, 2 stride, ... */
    const double *s2;   /* sh^2 */
    const double *C;
    double a;           /* (c+1)/2 */
    double *g;          /* scratch: the model at each sample */
} fit_prob;

typedef struct fit_val {
    double E, scale, d1, d2; /* objective, best scale, dE/dv, d2E/dv2 */
} fit_val;

/* E(v) with the optimal scale, and (derivs) its first two derivatives in v:
 *   g_v = -4 a sh^2 g / w,  g_vv = 16 a (a+1) sh^4 g / w^2,  w = 1 + 4 v sh^2,
 *   dE/dv = 2 s sum r g_v                       (sum r g = 0 at the optimum),
 *   d2E/dv2 = 2 s_v sum r g_v + 2 s sum (s_v g + s g_v) g_v + 2 s sum r g_vv. */
static void fit_eval(const fit_prob *f, double v, int derivs, fit_val *o)
{
    double sg = 0.0, sgg = 0.0, s, e = 0.0;
    double scv = 0.0, sggv = 0.0, rgv = 0.0, gv2 = 0.0, rgvv = 0.0;
    size_t q;
    for (q = 0; q < f->n; q += f->stride) {
        double g = exp(-f->a * log1p(4.0 * v * f->s2[q]));
        f->g[q] = g;
        sg += f->C[q] * g;
        sgg += g * g;
    }
    s = sgg > 0.0 ? sg / sgg : 0.0;
    if (s < 0.0)
        s = 0.0;
    for (q = 0; q < f->n; q += f->stride) {
        double g = f->g[q], r = s * g - f->C[q];
        e += r * r;
        if (derivs) {
            double w = 1.0 + 4.0 * v * f->s2[q];
            double gv = -4.0 * f->a * f->s2[q] * g / w;
            double gvv = 16.0 * f->a * (f->a + 1.0) * f->s2[q] * f->s2[q] * g / (w * w);
            scv += f->C[q] * gv;
            sggv += g * gv;
            rgv += r * gv;
            gv2 += gv * gv;
            rgvv += r * gvv;
        }
    }
    o->E = e;
    o->scale = s;
    o->d1 = 2.0 * s * rgv;
    o->d2 = 0.0;
    if (derivs && sgg > 0.0) {
        double sv = (scv * sgg - sg * 2.0 * sggv) / (sgg * sgg);
        o->d2 = 2.0 * sv * rgv + 2.0 * s * (sv * sggv + s * gv2) + 2.0 * s * rgvv;
    }
}

/* Safeguarded Newton for dE/dv = 0 in [lo, hi] from v: a Newton step when
 * E'' > 0 and the step stays inside the shrinking bracket, else bisection
 * (geometric when the bracket spans more than a factor 4).  Returns the
 * stationary point, or a bracket end when E is monotone there. */
static double fit_polish(const fit_prob *f, double lo, double hi, double v, double rtol)
{
    fit_val m;
    int it;
    for (it = 0; it < 80; it++) {
        double nv;
        fit_eval(f, v, 1, &m);
        if (m.d1 == 0.0)
            return v;
        if (m.d1 < 0.0)
            lo = v;
        else
            hi = v;
        if (v == 0.0 && m.d1 > 0.0)
            return 0.0; /* E increases from uprime = 0 */
        nv = m.d2 > 0.0 ? v - m.d1 / m.d2 : -1.0;
        if (!(nv > lo && nv < hi))
            nv = lo > 0.0 && hi / lo > 4.0 ? sqrt(lo * hi) : 0.5 * (lo + hi);
        if (fabs(nv - v) <= rtol * v || hi - lo <= 1e-15 * hi)
            return nv;
        v = nv;
    }
    return v;
}

#define FIT_NGRID 26

int ctd__conv_fit_samples(size_t n, const double *sh, const double *C, double c,
                          double *scale, double *uprime, double *resid)
{
    double grid[FIT_NGRID], eg[FIT_NGRID], *s2, best_v = 0.0, best_e, cmax = 0.0;
    int cand[2] = {-1, -1}, k, j;
    fit_prob f;
    fit_val o;
    size_t q;

    if (scale) *scale = 0.0;
    if (uprime) *uprime = 0.0;
    if (resid) *resid = 0.0;
    if (n < 2 || sh == NULL || C == NULL || !(c > 1.0) || scale == NULL || uprime == NULL)
        return CTD_E_INVAL;
    s2 = malloc(2 * n * sizeof(double));
    if (s2 == NULL)
        return CTD_E_NOMEM;
    f.g = s2 + n;
    for (q = 0; q < n; q++) {
        if (!isfinite(C[q]) || !isfinite(sh[q])) {
            free(s2);
            return CTD_E_INVAL;
        }
        s2[q] = sh[q] * sh[q];
        if (fabs(C[q]) > cmax)
            cmax = fabs(C[q]);
    }
    f.n = n;
    f.s2 = s2;
    f.C = C;
    f.a = 0.5 * (c + 1.0);
    f.stride = n >= 256 ? 8 : 1;
    grid[0] = 0.0;
    for (k = 1; k < FIT_NGRID; k++)
        grid[k] = pow(10.0, -3.0 + (double)(k - 1) / 3.0);
    for (k = 0; k < FIT_NGRID; k++) {
        fit_eval(&f, grid[k] * grid[k], 0, &o);
        eg[k] = o.E;
    }
    /* The two lowest local minima of the coarse scan. */
    for (k = 0; k < FIT_NGRID; k++) {
        int ismin = (k == 0 || eg[k] <= eg[k - 1]) && (k == FIT_NGRID - 1 || eg[k] <= eg[k + 1]);
        if (!ismin)
            continue;
        if (cand[0] < 0 || eg[k] < eg[cand[0]]) {
            cand[1] = cand[0];
            cand[0] = k;
        } else if (cand[1] < 0 || eg[k] < eg[cand[1]]) {
            cand[1] = k;
        }
    }
    for (j = 0; j < 2; j++) {
        int kk = cand[j];
        double lo, hi, v;
        /* The runner-up is polished only when the coarse scan cannot tell
         * the two apart (within 25%): the flat-objective case. */
        if (kk < 0 || (j == 1 && !(eg[kk] <= 1.25 * eg[cand[0]])))
            continue;
        lo = kk > 0 ? grid[kk - 1] : 0.0;
        hi = kk < FIT_NGRID - 1 ? grid[kk + 1] : grid[kk];
        /* Newton on the scan's subset of samples first (cheap; its minimum
         * is within a few 1e-3 of the full one), then on all samples from
         * there, where it converges in a few quadratic steps. */
        v = grid[kk] * grid[kk];
        f.stride = n >= 256 ? 8 : 1;
        if (f.stride > 1)
            v = fit_polish(&f, lo * lo, hi * hi, v, 1e-6);
        f.stride = 1;
        v = fit_polish(&f, lo * lo, hi * hi, v, 1e-13);
        if (j == 0) {
            best_v = v;
        } else {
            fit_eval(&f, best_v, 0, &o);
            best_e = o.E;
            fit_eval(&f, v, 0, &o);
            if (o.E < best_e)
                best_v = v;
        }
    }
    fit_eval(&f, best_v, 0, &o);
    *scale = o.scale;
    *uprime = sqrt(best_v);
    if (resid != NULL) {
        double r = 0.0;
        for (q = 0; q < n; q++) {
            double e = fabs(o.scale * f.g[q] - C[q]);
            if (e > r)
                r = e;
        }
        *resid = cmax > 0.0 ? r / cmax : 0.0;
    }
    free(s2);
    return CTD_OK;
}
/* betamax(p) of HP17 (PHYSICS.md 4.1), the 98 knots of /work/shared/betamax.tsv
 * (ctd/shared/betamax.tsv), p ascending 0.15 .. 5.00 step 0.05. */
static const double betamax_p[98] = {
    0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.65, 0.70,
    0.75, 0.80, 0.85, 0.90, 0.95, 1.00, 1.05, 1.10, 1.15, 1.20, 1.25, 1.30,
    1.35, 1.40, 1.45, 1.50, 1.55, 1.60, 1.65, 1.70, 1.75, 1.80, 1.85, 1.90,
    1.95, 2.00, 2.05, 2.10, 2.15, 2.20, 2.25, 2.30, 2.35, 2.40, 2.45, 2.50,
    2.55, 2.60, 2.65, 2.70, 2.75, 2.80, 2.85, 2.90, 2.95, 3.00, 3.05, 3.10,
    3.15, 3.20, 3.25, 3.30, 3.35, 3.40, 3.45, 3.50, 3.55, 3.60, 3.65, 3.70,
    3.75, 3.80, 3.85, 3.90, 3.95, 4.00, 4.05, 4.10, 4.15, 4.20, 4.25, 4.30,
    4.35, 4.40, 4.45, 4.50, 4.55, 4.60, 4.65, 4.70, 4.75, 4.80, 4.85, 4.90,
    4.95, 5.00};
static const double betamax_v[98] = {
    0.001, 0.015, 0.055, 0.121, 0.195, 0.261, 0.327, 0.389, 0.418, 0.448,
    0.469, 0.47, 0.472, 0.461, 0.441, 0.416, 0.388, 0.348, 0.308, 0.268,
    0.236, 0.211, 0.191, 0.175, 0.163, 0.153, 0.145, 0.138, 0.132, 0.127,
    0.123, 0.119, 0.116, 0.113, 0.11, 0.108, 0.106, 0.104, 0.102, 0.1,
    0.099, 0.098, 0.096, 0.095, 0.094, 0.093, 0.092, 0.092, 0.091, 0.09,
    0.089, 0.089, 0.088, 0.087, 0.087, 0.086, 0.086, 0.085, 0.085, 0.084,
    0.084, 0.083, 0.082, 0.081, 0.079, 0.078, 0.077, 0.076, 0.075, 0.074,
    0.074, 0.073, 0.072, 0.071, 0.07, 0.07, 0.069, 0.068, 0.068, 0.067,
    0.066, 0.066, 0.065, 0.065, 0.064, 0.064, 0.063, 0.063, 0.062, 0.062,
    0.061, 0.061, 0.06, 0.06, 0.06, 0.059, 0.059, 0.058};

/* betamax(p): the knot value at a knot, linear in between, constant beyond
 * the end knots (the same rule as a relative axis record). */
static double betamax_at(double p)
{
    size_t j;
    if (p <= betamax_p[0])
        return betamax_v[0];
    if (p >= betamax_p[97])
        return betamax_v[97];
    for (j = 0; j + 1 < 98 && betamax_p[j + 1] < p; j++)
        ;
    if (p == betamax_p[j + 1])
        return betamax_v[j + 1];
    return betamax_v[j] + (betamax_v[j + 1] - betamax_v[j]) * (p - betamax_p[j]) /
                              (betamax_p[j + 1] - betamax_p[j]);
}

/* ------------------------------------------------------------------ */
/* One cell: C at the fit samples, then the fit                        */
/* ------------------------------------------------------------------ */

#define HP17_L 99
#define HP17_NQ 600000

/* Degree cap of the exact fits (table cells, ctd_conv_fit).  Raising it to
 * CTD__CONV_LCAP = 8192 changes fitted scale/uprime by < 1e-9 relative at
 * the narrowest cell (p = 5, beta = 0.0029, c = 3.02, u = 100; asserted by
 * tests/test_conv.c test_fit_degree_cap), far below interpolation error. */
#define LFIT 4096

static void fit_abscissae(double *sh, double *ch)
{
    int q;
    for (q = 0; q < CTD__CONV_NFIT; q++) {
        double d = (double)q / (double)CTD__CONV_NFIT; /* 1 - sh */
        sh[q] = 1.0 - d;
        ch[q] = sqrt(d * (2.0 - d));
    }
}

/* out[3] = scale, uprime, resid of one cell from the samples C[NFIT].
 * dscale is the factor already inside D (N(p)/beta^2 for HP17, else 1);
 * hp17 selects HP17's u = 0 rule. */
static int fit_from_samples(int hp17, double u, double c, double dscale,
                            const double *sh, const double *C, double *out)
{
    int rc, q;
    if (hp17 && u == 0.0) {
        double m = 0.0, cmax = 0.0, r = 0.0;
        for (q = 0; q < CTD__CONV_NFIT; q++) {
            m += C[q];
            if (fabs(C[q]) > cmax)
                cmax = fabs(C[q]);
        }
        m /= (double)CTD__CONV_NFIT;
        for (q = 0; q < CTD__CONV_NFIT; q++)
            if (fabs(m - C[q]) > r)
                r = fabs(m - C[q]);
        out[0] = m / dscale;
        out[1] = 0.0;
        out[2] = cmax > 0.0 ? r / cmax : 0.0;
        return CTD_OK;
    }
    rc = ctd__conv_fit_samples(CTD__CONV_NFIT, sh, C, c, &out[0], &out[1], &out[2]);
    out[0] /= dscale;
    if (rc == CTD_OK && !(isfinite(out[0]) && isfinite(out[1]) && isfinite(out[2])))
        rc = CTD_E_NOCONV;
    return rc;
}

static int conv_args_ok(double p, double beta, double c, double u)
{
    if (isnan(p) || isnan(beta) || isnan(c) || isnan(u))
        return CTD_E_INVAL;
    if (!(p >= 0.1 && p <= 10.0) || !(beta >= 1e-4 && beta <= 2.0) ||
        !(c > 1.0 && c <= 10.0) || !(u >= 0.0 && u <= 1000.0))
        return CTD_E_DOMAIN;
    return CTD_OK;
}

static int method_code(const char *method, int *hp17)
{
    if (method == NULL || strcmp(method, "exact") == 0)
        *hp17 = 0;
    else if (strcmp(method, "hp17") == 0)
        *hp17 = 1;
    else
        return CTD_E_INVAL;
    return CTD_OK;
}

/* The projections of one (p, beta) and one (c, u) by either method. */
static int project_D(int hp17, double p, double beta, double *coef, int *lused)
{
    if (hp17) {
        fn_par f;
        f.a = p;
        f.b = beta;
        f.scale = exp(log_norm(p)) / (beta * beta);
        *lused = HP17_L;
        return ctd__zonal_project_riemann(zd_fn, &f, HP17_NQ, HP17_L, coef);
    }
    return ctd__conv_coefs_D(p, beta, LFIT, coef, lused);
}

static int project_S(int hp17, double c, double u, double *coef, int *lused)
{
    if (hp17) {
        fn_par f;
        f.a = c;
        f.b = u;
        f.scale = 1.0;
        *lused = HP17_L;
        return ctd__zonal_project_riemann(zs_fn, &f, HP17_NQ, HP17_L, coef);
    }
    return ctd__conv_coefs_S(c, u, LFIT, coef, lused);
}

int ctd_conv_fit(double p, double beta, double c, double u, const char *method,
                 double *scale, double *uprime, double *resid)
{
    double sh[CTD__CONV_NFIT], ch[CTD__CONV_NFIT], C[CTD__CONV_NFIT], out[3];
    double *s, *d, dscale;
    int hp17, rc, ls = 0, ld = 0, L, q;

    if (scale != NULL)
        *scale = 0.0;
    if (uprime != NULL)
        *uprime = 0.0;
    if (resid != NULL)
        *resid = 0.0;
    if (scale == NULL || uprime == NULL)
        return CTD_E_INVAL;
    if ((rc = method_code(method, &hp17)) != CTD_OK)
        return rc;
    if ((rc = conv_args_ok(p, beta, c, u)) != CTD_OK)
        return rc;
    s = malloc(2 * ((size_t)LFIT + 1) * sizeof(double));
    if (s == NULL)
        return CTD_E_NOMEM;
    d = s + LFIT + 1;
    rc = project_S(hp17, c, u, s, &ls);
    if (rc == CTD_OK)
        rc = project_D(hp17, p, beta, d, &ld);
    if (rc == CTD_OK) {
        L = hp17 ? HP17_L : product_degree(s, ls, d, ld);
        fit_abscissae(sh, ch);
        for (q = 0; q < CTD__CONV_NFIT; q++)
            C[q] = ctd__zonal_conv(s, d, L, ch[q]);
        dscale = hp17 ? exp(log_norm(p)) / (beta * beta) : 1.0;
        rc = fit_from_samples(hp17, u, c, dscale, sh, C, out);
    }
    free(s);
    if (rc != CTD_OK)
        return rc;
    *scale = out[0];
    *uprime = out[1];
    if (resid != NULL)
        *resid = out[2];
    return CTD_OK;
}

/* ------------------------------------------------------------------ */
/* Typed lookup                                                        */
/* ------------------------------------------------------------------ */

int ctd_conv_eval(const ctd_table *conv, double p, double beta, double c,
                  double u, unsigned flags, double out[3], unsigned *clamped)
{
    double x[4];
    unsigned cl = 0;
    int rc;

    if (clamped != NULL)
        *clamped = 0;
    if (out == NULL)
        return CTD_E_INVAL;
    x[0] = p;
    x[1] = beta;
    x[2] = c;
    x[3] = u;
    rc = ctd__typed_eval(conv, CTD__KIND_CONV, x, out, &cl);
    if (clamped != NULL)
        *clamped = cl;
    if (rc == CTD_OK && cl != 0 && (flags & CTD_FALLBACK_DIRECT) != 0) {
        double r = 0.0;
        int has_resid = ctd_table_channel_index(conv, "resid") >= 0;
        rc = ctd_conv_fit(p, beta, c, u, "exact", &out[0], &out[1], &r);
        if (rc != CTD_OK) {
            out[0] = out[1] = out[2] = 0.0;
            return rc;
        }
        out[2] = has_resid ? r : 0.0;
    }
    return rc;
}

/* ------------------------------------------------------------------ */
/* The generator                                                       */
/* ------------------------------------------------------------------ */

/* HP17's projections of every D (p, beta) and S (c, u) of the grid at once:
 * item k sums the Riemann nodes q in [k RB_SEG, (k+1) RB_SEG) for all
 * functions, sharing P_l(x_q) and the logarithms of x_q; the partial sums
 * are added in item order, so the result is independent of the threads. */
#define RB_SEG 8192
#define RB_SUB 128

typedef struct rb_ctx {
    const struct conv_gen *g;
    size_t nd, ns, nf;    /* D functions, S functions, total */
    double *part;         /* nseg x nf x (HP17_L + 1) */
    double *dlogb, *dnorm; /* per D: 2 ln beta, N(p)/beta^2 */
} rb_ctx;

static double gen_beta(const struct conv_gen *g, size_t ip, size_t ib);

static int rb_item(void *vctx, size_t k);


struct conv_gen {
    int hp17, rel;
    size_t n[4];            /* p, beta, c, u */
    double *ax[4];          /* node positions (beta: beta_rel when rel) */
    size_t ls;              /* coefficient stride, lcap + 1 */
    double *dco, *sco;      /* n0*n1 and n2*n3 coefficient rows */
    int *dl, *sl;           /* degrees available per row */
    int lf;
    double sh[CTD__CONV_NFIT], ch[CTD__CONV_NFIT];
    double *val;
    int maxdeg;             /* largest degree a cell used (exact) */
    int *celldeg;           /* per (p, beta, c) item */
};
typedef struct conv_gen conv_gen;

static double gen_beta(const struct conv_gen *g, size_t ip, size_t ib)
{
    double b = g->ax[1][ib];
    return g->rel ? b * betamax_at(g->ax[0][ip]) : b;
}

static int gen_d_item(void *vctx, size_t i)
{
    conv_gen *g = vctx;
    size_t ip = i / g->n[1], ib = i % g->n[1];
    return project_D(g->hp17, g->ax[0][ip], gen_beta(g, ip, ib), g->dco + i * g->ls,
                     &g->dl[i]);
}

/* Exact method (HP17's recipe has hp17_project_all): item iu projects S (c, u)
 * for every c of the grid at once (one mesh per u, coefs_adaptive_multi). */
static int gen_s_item(void *vctx, size_t i)
{
    conv_gen *g = vctx;
    size_t ic, iu = i, nc = g->n[2], nu = g->n[3];
    fn_par *fp;
    void **ctx;
    int rc, *lu;
    fp = malloc(nc * (sizeof *fp + sizeof *ctx + sizeof *lu));
    if (fp == NULL)
        return CTD_E_NOMEM;
    ctx = (void **)(void *)(fp + nc);
    lu = (int *)(void *)(ctx + nc);
    for (ic = 0; ic < nc; ic++) {
        fp[ic].a = g->ax[2][ic];
        fp[ic].b = g->ax[3][iu];
        fp[ic].scale = 1.0;
        ctx[ic] = &fp[ic];
    }
    rc = coefs_adaptive_multi(zs_fn, ctx, nc, width_S(g->ax[3][iu]), LFIT, g->sco + iu * g->ls,
                              nu * g->ls, lu);
    for (ic = 0; ic < nc && rc == CTD_OK; ic++)
        g->sl[ic * nu + iu] = lu[ic];
    free(fp);
    return rc;
}

/* ------------------------------------------------------------------ */
/* C at the fit samples: many truncated Legendre series at once        */
/* ------------------------------------------------------------------ */

/* The series of one item, C_{u,q} = sum_{l <= L_{u,q}} t_{u,l} P_l(x_q), is
 * a product of a (u x l) and an (l x q) matrix.  P_l(x_q) is generated by
 * the three-term recurrence on the fly (SR_QB samples at a time, SR_LC
 * degrees per chunk) instead of being read from a 1000 x 4097 table, and
 * used for SR_G series at once from registers: per degree 16 multiply-adds
 * for 4 vector loads.  Every (u, q) is summed in one accumulator in
 * increasing l, so the result is a fixed function of the inputs (blocking
 * and threads do not change the bytes; the SSE2 and the plain C kernel do
 * the same operations in the same order, and ISO C mode does not contract
 * them into FMAs).
 *
 * Degree per sample.  Bernstein's inequality |P_l(cos th)| <= sqrt(2 / (pi l
 * sin th)) (l >= 1, 0 < th < pi) bounds the terms beyond a degree L:
 *     |sum_{l > L} t_l P_l(x_q)| <= min(A(L), sqrt(2 / (pi sin th_q)) R(L)),
 *     A(L) = sum_{l > L} |t_l|,  R(L) = sum_{l > L} |t_l| / sqrt(l),
 * so sample q stops at the smallest L for which this bound is <= SR_TOL
 * |C(0)|, |C(0)| = |sum_l t_l| (the budget product_degree uses for the whole
 * series).  A narrow lobe needs its high degrees only near theta_h = 0
 * (small sin th); at the samples away from the pole P_l is small and the
 * series stops much earlier. */

#define SR_LC 64 /* degrees per chunk */
#define SR_QB 4  /* samples per block */
#define SR_SB 32 /* samples whose recurrences advance together (8 blocks) */
#define SR_G 4   /* series per register block */
#define SR_TOL 1e-14

#if defined(__SSE2__) && !defined(CTD_NO_SIMD)
#include <emmintrin.h>
/* acc[4k + j] += sum_{l < n} t[8l + 2k] P[ps l + j], k < 4 series, j < 4
 * samples (each t stored twice, so that a vector load broadcasts it). */
static void sr_kernel(const double *t, const double *P, size_t ps, int n, double *acc)
{
    __m128d c00 = _mm_loadu_pd(acc + 0), c01 = _mm_loadu_pd(acc + 2);
    __m128d c10 = _mm_loadu_pd(acc + 4), c11 = _mm_loadu_pd(acc + 6);
    __m128d c20 = _mm_loadu_pd(acc + 8), c21 = _mm_loadu_pd(acc + 10);
    __m128d c30 = _mm_loadu_pd(acc + 12), c31 = _mm_loadu_pd(acc + 14);
    int l;
    for (l = 0; l < n; l++) {
        __m128d p0 = _mm_loadu_pd(P + ps * (size_t)l), p1 = _mm_loadu_pd(P + ps * (size_t)l + 2);
        __m128d t0 = _mm_loadu_pd(t + 8 * l), t1 = _mm_loadu_pd(t + 8 * l + 2);
        __m128d t2 = _mm_loadu_pd(t + 8 * l + 4), t3 = _mm_loadu_pd(t + 8 * l + 6);
        c00 = _mm_add_pd(c00, _mm_mul_pd(t0, p0));
        c01 = _mm_add_pd(c01, _mm_mul_pd(t0, p1));
        c10 = _mm_add_pd(c10, _mm_mul_pd(t1, p0));
        c11 = _mm_add_pd(c11, _mm_mul_pd(t1, p1));
        c20 = _mm_add_pd(c20, _mm_mul_pd(t2, p0));
        c21 = _mm_add_pd(c21, _mm_mul_pd(t2, p1));
        c30 = _mm_add_pd(c30, _mm_mul_pd(t3, p0));
        c31 = _mm_add_pd(c31, _mm_mul_pd(t3, p1));
    }
    _mm_storeu_pd(acc + 0, c00);
    _mm_storeu_pd(acc + 2, c01);
    _mm_storeu_pd(acc + 4, c10);
    _mm_storeu_pd(acc + 6, c11);
    _mm_storeu_pd(acc + 8, c20);
    _mm_storeu_pd(acc + 10, c21);
    _mm_storeu_pd(acc + 12, c30);
    _mm_storeu_pd(acc + 14, c31);
}
/* One step of the recurrence for SR_SB samples:
 * v = a x P_l - b P_{l-1};  s0, s1 <- s1, v;  pr = v. */
static void sr_step(double a, double b, const double *xs, double *s0, double *s1, double *pr)
{
    __m128d va = _mm_set1_pd(a), vb = _mm_set1_pd(b);
    int j;
    for (j = 0; j < SR_SB; j += 2) {
        __m128d x = _mm_loadu_pd(xs + j), p0 = _mm_loadu_pd(s0 + j), p1 = _mm_loadu_pd(s1 + j);
        __m128d v = _mm_sub_pd(_mm_mul_pd(_mm_mul_pd(va, x), p1), _mm_mul_pd(vb, p0));
        _mm_storeu_pd(s0 + j, p1);
        _mm_storeu_pd(s1 + j, v);
        _mm_storeu_pd(pr + j, v);
    }
}
#else
static void sr_step(double a, double b, const double *xs, double *s0, double *s1, double *pr)
{
    int j;
    for (j = 0; j < SR_SB; j++) {
        double v = a * xs[j] * s1[j] - b * s0[j];
        s0[j] = s1[j];
        s1[j] = v;
        pr[j] = v;
    }
}

static void sr_kernel(const double *t, const double *P, size_t ps, int n, double *acc)
{
    double c[16];
    int l, k, j;
    for (k = 0; k < 16; k++)
        c[k] = acc[k];
    for (l = 0; l < n; l++)
        for (k = 0; k < SR_G; k++)
            for (j = 0; j < SR_QB; j++)
                c[k * SR_QB + j] += t[8 * l + 2 * k] * P[ps * (size_t)l + (size_t)j];
    for (k = 0; k < 16; k++)
        acc[k] = c[k];
}
#endif

/* Per-sample degree of one series t[0..L] (see above) at the last sample of
 * each block, lq[b] (samples q = 4b..4b+3; sin th_q = sh[q] decreases with
 * q, so the last sample of a block needs the most); blocks past nq up to
 * nbt get -1.  cum: scratch for
 * 2 (L + 2) doubles.  exact = 0 (the HP17 recipe): lq[b] = L. */
static void sr_degrees(const double *t, int L, int exact, const double *sh, size_t nq,
                       size_t nbt, double *cum, int *lq)
{
    double *A = cum, *R = cum + L + 2, tol = 0.0;
    size_t nb = (nq + SR_QB - 1) / SR_QB, b;
    int l, Lq = L;
    if (exact) {
        for (l = 0; l <= L; l++)
            tol += t[l];
        tol = SR_TOL * fabs(tol);
        A[L + 1] = R[L + 1] = 0.0;
        for (l = L; l >= 1; l--) {
            A[l] = A[l + 1] + fabs(t[l]);
            R[l] = R[l + 1] + fabs(t[l]) / sqrt((double)l);
        }
    }
    for (b = nb; b < nbt; b++)
        lq[b] = -1; /* padding */
    for (b = nb; b-- > 0;) {
        size_t q = b * SR_QB + SR_QB - 1 < nq ? b * SR_QB + SR_QB - 1 : nq - 1;
        if (exact && sh[q] > 0.0) {
            /* keeping degrees < Lq drops the terms l >= Lq */
            double f = sqrt(2.0 / (PI * sh[q]));
            while (Lq > 0) {
                double e = A[Lq], e2 = f * R[Lq];
                if ((e2 < e ? e2 : e) > tol)
                    break;
                Lq--;
            }
        }
        lq[b] = Lq;
    }
}

/* C[u nq + q] (u < nu, q < nq) = sum_{l <= L_{u,q}} t[u ts + l] P_l(x[q]),
 * with degrees L[u] and, when exact, the per-sample degrees of sr_degrees
 * (sh[q] = sin th_q decreasing in q).  Returns CTD_OK or CTD_E_NOMEM. */
static int series_at_samples(size_t nu, const double *t, size_t ts, const int *L, int exact,
                             size_t nq, const double *x, const double *sh, double *C)
{
    size_t ng = (nu + SR_G - 1) / SR_G, nsb = (nq + SR_SB - 1) / SR_SB;
    size_t nb = nsb * (SR_SB / SR_QB), gi, b, u, ntg, nl;
    int lmax = 0, l0, l, k, j, *need, *bneed, *lq;
    double *tg, *acc, *st, *Pb, *ra, *rb, *cum, *xb;

    for (u = 0; u < nu; u++)
        if (L[u] > lmax)
            lmax = L[u];
    nl = (size_t)lmax + 2;
    ntg = ng * nl * 2 * SR_G;
    tg = malloc((ntg + ng * nb * 16 + 3 * nb * SR_QB + SR_LC * SR_SB + 4 * nl) * sizeof(double) +
                (ng * nb + 2 * nb) * sizeof(int));
    if (tg == NULL)
        return CTD_E_NOMEM;
    acc = tg + ntg;
    st = acc + ng * nb * 16;
    xb = st + 2 * nb * SR_QB;
    Pb = xb + nb * SR_QB;
    ra = Pb + SR_LC * SR_SB;
    rb = ra + nl;
    cum = rb + nl;
    need = (int *)(void *)(cum + 2 * nl);
    bneed = need + ng * nb;
    lq = bneed + nb;

    /* SR_G series interleaved per group, each value twice, zero beyond each
     * one's degree (adding an exact zero leaves a sum unchanged). */
    for (gi = 0; gi < ng; gi++)
        for (l = 0; l <= lmax; l++)
            for (k = 0; k < SR_G; k++) {
                size_t uu = gi * SR_G + (size_t)k, o = (gi * nl + (size_t)l) * 2 * SR_G;
                tg[o + 2 * (size_t)k] = tg[o + 2 * (size_t)k + 1] =
                    uu < nu && l <= L[uu] ? t[uu * ts + (size_t)l] : 0.0;
            }
    for (b = 0; b < nb; b++)
        bneed[b] = -1;
    for (gi = 0; gi < ng; gi++) {
        for (b = 0; b < nb; b++)
            need[gi * nb + b] = -1;
        for (k = 0; k < SR_G && gi * SR_G + (size_t)k < nu; k++) {
            size_t uu = gi * SR_G + (size_t)k;
            sr_degrees(t + uu * ts, L[uu], exact, sh, nq, nb, cum, lq);
            for (b = 0; b < nb; b++)
                if (lq[b] > need[gi * nb + b])
                    need[gi * nb + b] = lq[b];
        }
        for (b = 0; b < nb; b++)
            if (need[gi * nb + b] > bneed[b])
                bneed[b] = need[gi * nb + b];
    }
    for (l = 0; l <= lmax; l++) {
        ra[l] = (double)(2 * l + 1) / (double)(l + 1);
        rb[l] = (double)l / (double)(l + 1);
    }
    for (b = 0; b < nb * SR_QB; b++)
        xb[b] = b < nq ? x[b] : 0.0;
    for (b = 0; b < ng * nb * 16; b++)
        acc[b] = 0.0;

    /* Chunks of degrees outermost: the SR_LC-degree slice of tg stays in
     * cache while every block of samples advances its recurrence through it;
     * SR_SB independent recurrences at a time hide their latency. */
    for (l0 = 0; l0 <= lmax; l0 += SR_LC) {
        size_t sb;
        for (sb = 0; sb < nsb; sb++) {
            double *restrict s0 = st + sb * 2 * SR_SB, *restrict s1 = s0 + SR_SB;
            const double *restrict xs = xb + sb * SR_SB;
            int lend = -1;
            for (b = sb * (SR_SB / SR_QB); b < (sb + 1) * (SR_SB / SR_QB); b++)
                if (bneed[b] > lend)
                    lend = bneed[b];
            if (lend > l0 + SR_LC - 1)
                lend = l0 + SR_LC - 1;
            if (lend < l0)
                continue; /* these samples are done */
            /* Pb[(l - l0) SR_SB + j] = P_l(xs[j]), l = l0..lend; s0, s1 = P_{l-1}, P_l. */
            for (l = l0; l <= lend; l++) {
                double *restrict pr = Pb + (size_t)(l - l0) * SR_SB;
                if (l == 0) {
                    for (j = 0; j < SR_SB; j++)
                        pr[j] = s1[j] = 1.0;
                } else if (l == 1) {
                    for (j = 0; j < SR_SB; j++) {
                        s0[j] = s1[j];
                        pr[j] = s1[j] = xs[j];
                    }
                } else {
                    sr_step(ra[l - 1], rb[l - 1], xs, s0, s1, pr);
                }
            }
            for (b = sb * (SR_SB / SR_QB); b < (sb + 1) * (SR_SB / SR_QB); b++) {
                const double *pb = Pb + (b - sb * (SR_SB / SR_QB)) * SR_QB;
                if (bneed[b] < l0)
                    continue;
                for (gi = 0; gi < ng; gi++) {
                    int nd = need[gi * nb + b], le = nd < lend ? nd : lend;
                    if (le < l0)
                        continue;
                    sr_kernel(tg + (gi * nl + (size_t)l0) * 2 * SR_G, pb, SR_SB, le - l0 + 1,
                              acc + (gi * nb + b) * 16);
                }
            }
        }
    }
    for (u = 0; u < nu; u++) {
        size_t q;
        gi = u / SR_G;
        k = (int)(u % SR_G);
        for (q = 0; q < nq; q++)
            C[u * nq + q] = acc[(gi * nb + q / SR_QB) * 16 + (size_t)k * SR_QB + q % SR_QB];
    }
    free(tg);
    return CTD_OK;
}

/* Item (p, beta, c): all u of one row.  C_q = sum_l t_l P_l(cos theta_q),
 * t_l = (2l+1)/(4 pi) S_l D_l (series_at_samples), then the fit; a pure
 * function of the index. */
static int gen_cell_item(void *vctx, size_t i)
{
    conv_gen *g = vctx;
    size_t ic = i % g->n[2], ipb = i / g->n[2];
    size_t ip = ipb / g->n[1], ib = ipb % g->n[1], iu, nu = g->n[3];
    double p = g->ax[0][ip], beta = gen_beta(g, ip, ib), c = g->ax[2][ic];
    const double *d = g->dco + ipb * g->ls;
    double dscale = g->hp17 ? exp(log_norm(p)) / (beta * beta) : 1.0;
    double *t, *C;
    int rc = CTD_OK, deg = 0, *L;

    t = malloc(nu * (g->ls + CTD__CONV_NFIT) * sizeof(double) + nu * sizeof(int));
    if (t == NULL)
        return CTD_E_NOMEM;
    C = t + nu * g->ls;
    L = (int *)(void *)(C + nu * CTD__CONV_NFIT);
    for (iu = 0; iu < nu; iu++) {
        size_t is = ic * nu + iu;
        const double *s = g->sco + is * g->ls;
        double *tu = t + iu * g->ls;
        int l, Lu = g->hp17 ? HP17_L : product_degree(s, g->sl[is], d, g->dl[ipb]);
        if (Lu > g->lf)
            Lu = g->lf;
        if (Lu > deg)
            deg = Lu;
        for (l = 0; l <= Lu; l++)
            tu[l] = (double)(2 * l + 1) / (4.0 * PI) * s[l] * d[l];
        L[iu] = Lu;
    }
    rc = series_at_samples(nu, t, g->ls, L, !g->hp17, CTD__CONV_NFIT, g->ch, g->sh, C);
    for (iu = 0; iu < nu && rc == CTD_OK; iu++)
        rc = fit_from_samples(g->hp17, g->ax[3][iu], c, dscale, g->sh, C + iu * CTD__CONV_NFIT,
                              g->val + ((ipb * g->n[2] + ic) * nu + iu) * 3);
    g->celldeg[i] = deg;
    free(t);
    return rc;
}

static int rb_item(void *vctx, size_t k)
{
    rb_ctx *r = vctx;
    const conv_gen *g = r->g;
    enum { NL = HP17_L + 1 };
    double (*P)[NL], xs[RB_SUB], lt[RB_SUB], lx[RB_SUB], ss[RB_SUB], f[RB_SUB];
    double *acc = r->part + k * r->nf * NL;
    size_t q0 = k * RB_SEG, q1 = q0 + RB_SEG, qa, fi, iu, ic;
    int j, nj, l;

    if (q1 > HP17_NQ)
        q1 = HP17_NQ;
    P = malloc(RB_SUB * sizeof *P);
    if (P == NULL)
        return CTD_E_NOMEM;
    for (fi = 0; fi < r->nf * NL; fi++)
        acc[fi] = 0.0;
    for (qa = q0; qa < q1; qa += RB_SUB) {
        nj = (int)(q1 - qa < RB_SUB ? q1 - qa : RB_SUB);
        for (j = 0; j < nj; j++) {
            double d = (double)(qa + (size_t)j) / (double)HP17_NQ; /* 1 - x_q */
            double x = 1.0 - d, s = sqrt(d * (2.0 - d));
            xs[j] = x;
            ss[j] = s;
            lt[j] = s > 0.0 ? 2.0 * log(s / x) : -HUGE_VAL; /* ln tan^2 */
            lx[j] = log(x);
            ctd__legendre_all(x, HP17_L, P[j]);
        }
        /* D: N(p)/beta^2 exp(-(tan^2/beta^2)^p) / x^4 */
        for (fi = 0; fi < r->nd; fi++) {
            double p = g->ax[0][fi / g->n[1]], lb = r->dlogb[fi], nb = r->dnorm[fi];
            double *a = acc + fi * NL;
            for (j = 0; j < nj; j++) {
                double e = lt[j] == -HUGE_VAL ? 0.0 : exp(p * (lt[j] - lb));
                f[j] = e > 745.0 ? 0.0 : nb * exp(-e - 4.0 * lx[j]);
            }
            for (j = 0; j < nj; j++) {
                double fj = f[j];
                if (fj == 0.0)
                    continue;
                for (l = 0; l < NL; l++)
                    a[l] += fj * P[j][l];
            }
        }
        /* S: (1 + 4 u^2 s^2)^(-(c+1)/2) x^2 */
        for (iu = 0; iu < g->n[3]; iu++) {
            double u = g->ax[3][iu], lu[RB_SUB];
            for (j = 0; j < nj; j++)
                lu[j] = log1p(4.0 * u * u * ss[j] * ss[j]);
            for (ic = 0; ic < g->n[2]; ic++) {
                double ah = 0.5 * (g->ax[2][ic] + 1.0);
                double *a = acc + (r->nd + ic * g->n[3] + iu) * NL;
                for (j = 0; j < nj; j++)
                    f[j] = xs[j] * xs[j] * exp(-ah * lu[j]);
                for (j = 0; j < nj; j++) {
                    double fj = f[j];
                    for (l = 0; l < NL; l++)
                        a[l] += fj * P[j][l];
                }
            }
        }
    }
    free(P);
    return CTD_OK;
}

static int hp17_project_all(conv_gen *g, int threads, ctd_progress_fn progress, void *user)
{
    enum { NL = HP17_L + 1 };
    rb_ctx r;
    size_t nseg = (HP17_NQ + RB_SEG - 1) / RB_SEG, k, fi;
    int rc, l;

    r.g = g;
    r.nd = g->n[0] * g->n[1];
    r.ns = g->n[2] * g->n[3];
    r.nf = r.nd + r.ns;
    r.part = malloc(nseg * r.nf * NL * sizeof(double));
    r.dlogb = malloc(2 * r.nd * sizeof(double));
    if (r.part == NULL || r.dlogb == NULL) {
        free(r.part);
        free(r.dlogb);
        return CTD_E_NOMEM;
    }
    r.dnorm = r.dlogb + r.nd;
    for (fi = 0; fi < r.nd; fi++) {
        double p = g->ax[0][fi / g->n[1]], b = gen_beta(g, fi / g->n[1], fi % g->n[1]);
        r.dlogb[fi] = 2.0 * log(b);
        r.dnorm[fi] = exp(log_norm(p)) / (b * b);
    }
    rc = ctd__parallel_for(nseg, threads, rb_item, &r, progress, user,
                           "conv: HP17 Riemann projections");
    if (rc == CTD_OK) {
        for (fi = 0; fi < r.nf; fi++) {
            double *dst = fi < r.nd ? g->dco + fi * g->ls : g->sco + (fi - r.nd) * g->ls;
            for (l = 0; l < NL; l++) {
                double sum = 0.0;
                for (k = 0; k < nseg; k++)
                    sum += r.part[(k * r.nf + fi) * NL + (size_t)l];
                dst[l] = sum * (2.0 * PI / (double)HP17_NQ);
            }
            if (fi < r.nd)
                g->dl[fi] = HP17_L;
            else
                g->sl[fi - r.nd] = HP17_L;
        }
    }
    free(r.part);
    free(r.dlogb);
    return rc;
}

typedef struct err_ref {
    int hp17;
} err_ref;

static int conv_ref_point(void *vctx, const double *x, double *v)
{
    const err_ref *e = vctx;
    return ctd_conv_fit(x[0], x[1], x[2], x[3], e->hp17 ? "hp17" : "exact", &v[0], &v[1],
                        &v[2]);
}

static const double hp17_u[43] = {
    0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7,
    0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0,
    15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 50.0, 60.0, 70.0, 80.0, 90.0, 100.0};

/* Axis presets of the default and compact ranges (docs/conv.md). */
typedef struct conv_preset {
    ctd__axis_plan plan[4];
} conv_preset;

static void preset(const char *range, conv_preset *ps)
{
    int compact = range != NULL && strcmp(range, "compact") == 0;
    ctd__axis_plan p = {0.2, 5.0, 25, CTD_WARP_LINEAR, 0.0};
    ctd__axis_plan b = {0.002, 0.5, 20, CTD_WARP_LOG, 0.0};
    ctd__axis_plan c = {1.02, 3.02, 11, CTD_WARP_LINEAR, 0.0};
    ctd__axis_plan u = {0.0, 100.0, 32, CTD_WARP_LOG, 0.5};
    if (compact) {
        p.n = 13;
        b.n = 12;
        c.n = 6;
        u.n = 20;
    }
    ps->plan[0] = p;
    ps->plan[1] = b;
    ps->plan[2] = c;
    ps->plan[3] = u;
}

int ctd__gen_conv(const ctd_gen_opts *o, ctd_table **out)
{
    static const char *const names[4] = {"p", "beta", "c", "u"};
    static const char *const chans[3] = {"scale", "uprime", "resid"};
    conv_gen g;
    ctd_axis axes[4];
    ctd_table *t = NULL;
    const char *range;
    double maxabs[3];
    size_t npts = 0, k, ncell, nitems;
    int rc, hp17, a, maxd = 0, maxs = 0;
    err_ref er;

    if (o == NULL || out == NULL)
        return CTD_E_INVAL;
    *out = NULL;
    if ((rc = method_code(o->method, &hp17)) != CTD_OK)
        return rc;
    range = o->range != NULL ? o->range : "default";
    memset(&g, 0, sizeof g);
    memset(axes, 0, sizeof axes);
    g.hp17 = hp17;
    rc = CTD_E_NOMEM;
    if (strcmp(range, "hp17") == 0) {
        /* PHYSICS.md 4.1, ascending; overrides do not apply to a recipe. */
        g.rel = 1;
        g.n[0] = 25;
        g.n[1] = 10;
        g.n[2] = 11;
        g.n[3] = 43;
        for (a = 0; a < 4; a++)
            if ((g.ax[a] = malloc(g.n[a] * sizeof(double))) == NULL)
                goto done;
        for (k = 0; k < 25; k++)
            g.ax[0][k] = (double)(k + 1) / 5.0;
        for (k = 0; k < 10; k++)
            g.ax[1][k] = (double)(2 * k + 1) / 20.0;
        for (k = 0; k < 11; k++)
            g.ax[2][k] = (double)(102 + 20 * k) / 100.0;
        for (k = 0; k < 43; k++)
            g.ax[3][k] = hp17_u[k];
    } else {
        conv_preset ps;
        preset(range, &ps);
        for (a = 0; a < 4; a++) {
            ctd__plan_apply(&ps.plan[a], o, names[a]);
            g.n[a] = ps.plan[a].n;
            if ((g.ax[a] = malloc(g.n[a] * sizeof(double))) == NULL)
                goto done;
            if ((rc = ctd__plan_nodes(&ps.plan[a], g.ax[a])) != CTD_OK)
                goto done;
            axes[a].warp = ps.plan[a].warp;
            axes[a].warp_a = ps.plan[a].warp_a;
            axes[a].interp = ctd__plan_interp(o, names[a], 1);
            rc = CTD_E_NOMEM;
        }
        if (conv_args_ok(g.ax[0][0], g.ax[1][0], g.ax[2][0], g.ax[3][0]) != CTD_OK ||
            conv_args_ok(g.ax[0][g.n[0] - 1], g.ax[1][g.n[1] - 1], g.ax[2][g.n[2] - 1],
                         g.ax[3][g.n[3] - 1]) != CTD_OK) {
            rc = CTD_E_DOMAIN;
            goto done;
        }
    }
    for (a = 0; a < 4; a++) {
        axes[a].name = names[a];
        axes[a].unit = "1";
        axes[a].n = g.n[a];
        axes[a].nodes = g.ax[a];
        axes[a].clamp_lo = NAN;
        axes[a].clamp_hi = NAN;
        axes[a].rel_axis = 0;
    }
    if (g.rel) {
        axes[1].name = "beta_rel";
        axes[1].rel_axis = 0;
        axes[1].rel_n = 98;
        axes[1].rel_x = betamax_p;
        axes[1].rel_y = betamax_v;
        axes[3].clamp_lo = 0.05;
        axes[3].clamp_hi = 100.0;
    }
    if ((rc = ctd_table_create(&t, "conv", o->dtype, 4, axes, 3, chans)) != CTD_OK)
        goto done;
    rc = CTD_E_NOMEM;
    g.val = ctd_table_values(t);
    g.ls = (size_t)(hp17 ? HP17_L : LFIT) + 1;
    g.dco = malloc(g.n[0] * g.n[1] * g.ls * sizeof(double));
    g.sco = malloc(g.n[2] * g.n[3] * g.ls * sizeof(double));
    g.dl = calloc(g.n[0] * g.n[1], sizeof(int));
    g.sl = calloc(g.n[2] * g.n[3], sizeof(int));
    nitems = g.n[0] * g.n[1] * g.n[2];
    g.celldeg = calloc(nitems, sizeof(int));
    if (g.dco == NULL || g.sco == NULL || g.dl == NULL || g.sl == NULL || g.celldeg == NULL)
        goto done;
    if (hp17) {
        if ((rc = hp17_project_all(&g, o->threads, o->progress, o->progress_user)) != CTD_OK)
            goto done;
    } else {
        if ((rc = ctd__parallel_for(g.n[0] * g.n[1], o->threads, gen_d_item, &g, o->progress,
                                    o->progress_user, "conv: D projections")) != CTD_OK)
            goto done;
        if ((rc = ctd__parallel_for(g.n[3], o->threads, gen_s_item, &g, o->progress,
                                    o->progress_user, "conv: S projections")) != CTD_OK)
            goto done;
    }
    for (k = 0; k < g.n[0] * g.n[1]; k++)
        if (g.dl[k] > maxd)
            maxd = g.dl[k];
    for (k = 0; k < g.n[2] * g.n[3]; k++)
        if (g.sl[k] > maxs)
            maxs = g.sl[k];
    g.lf = maxd < maxs ? maxd : maxs;
    fit_abscissae(g.sh, g.ch);
    if ((rc = ctd__parallel_for(nitems, o->threads, gen_cell_item, &g, o->progress,
                                o->progress_user, "conv: convolution and fit")) != CTD_OK)
        goto done;
    for (k = 0; k < nitems; k++)
        if (g.celldeg[k] > g.maxdeg)
            g.maxdeg = g.celldeg[k];
    ncell = nitems * g.n[3];

    /* Metadata. */
    if ((rc = ctd__meta_common(t, o, range, hp17 ? "hp17" : "exact")) != CTD_OK)
        goto done;
    if (hp17)
        rc = ctd__meta_setf(t, "quadrature",
                            "left Riemann sum in x = cos theta, x_q = 1 - q/%d, q = 0..%d, "
                            "times 2 pi (PHYSICS.md 4.1); D includes N(p)/beta^2",
                            HP17_NQ, HP17_NQ - 1);
    else
        rc = ctd__meta_setf(t, "quadrature",
                            "composite 20-point Gauss-Legendre in theta, geometric towards 0 "
                            "below the lobe width, panels <= 6 pi/(L+1); degree doubled until "
                            "|f_l| < 1e-13 max|f_l| (cap %d); product truncated where the "
                            "tail sum of |(2l+1) S_l D_l| < 1e-14 C(0), and at each fit sample "
                            "where Bernstein's bound on that tail < 1e-14 C(0)",
                            LFIT);
    if (rc != CTD_OK)
        goto done;
    if (hp17)
        rc = ctd__meta_setf(t, "zonal_degrees", "0..%d", HP17_L);
    else
        rc = ctd__meta_setf(t, "zonal_degrees", "adaptive per cell, max %d (cap %d)",
                            g.maxdeg, LFIT);
    if (rc != CTD_OK)
        goto done;
    if ((rc = ctd__meta_setf(t, "fit",
                             "unweighted least squares of scale (1 + 4 uprime^2 sh^2)^(-(c+1)/2) "
                             "at sh = 1 - q/1000, q = 0..999; scale closed form, uprime in "
                             "[0, 1e5] by a 26-point log scan and Newton polish of the two best "
                             "minima%s; resid = max |fit - C| / max C",
                             hp17 ? "; u = 0: uprime = 0, scale = mean of the samples" : ""))
        != CTD_OK)
        goto done;
    if ((rc = ctd__meta_setf(t, "tolerance",
                             hp17 ? "recipe (no tolerance): degrees 0..99, 600000 Riemann steps"
                                  : "C at the fit samples to ~1e-12 of its peak; fit to ~1e-14 "
                                    "in uprime^2"))
        != CTD_OK)
        goto done;
    if ((rc = ctd__meta_setf(t, "cells", "%lu", (unsigned long)ncell)) != CTD_OK)
        goto done;
    if (g.rel && (rc = ctd_table_meta_set(t, "betamax",
                                          "HP17 betamax(p), 98 knots p = 0.15..5.00 "
                                          "(shared/betamax.tsv), in the beta_rel axis record"))
        != CTD_OK)
        goto done;
    er.hp17 = hp17;
    if ((rc = ctd__measure_error(t, conv_ref_point, &er, o->threads, hp17 ? 16 : 24, maxabs,
                                 NULL, &npts)) != CTD_OK)
        goto done;
    rc = ctd__meta_error(t, maxabs, npts,
                         hp17 ? "ctd_conv_fit(hp17) at sampled cell points"
                              : "ctd_conv_fit(exact) at sampled cell points");
done:
    for (a = 0; a < 4; a++)
        free(g.ax[a]);
    free(g.dco);
    free(g.sco);
    free(g.dl);
    free(g.sl);
    free(g.celldeg);
    if (rc != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    *out = t;
    return CTD_OK;
}
