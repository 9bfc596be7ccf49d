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
double ctd__conv_log_norm(double p)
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

double ctd__conv_zs_fn(void *ctx, double x, double s)
{
    const ctd__conv_fn_par *f = ctx;
    return f->scale * ctd__conv_S(f->a, f->b, x, s);
}

static double zd_fn(void *ctx, double x, double s)
{
    const ctd__conv_fn_par *f = ctx;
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
int ctd__conv_coefs_adaptive_multi(ctd__zonal_fn fn, void *const *ctx, size_t nf, double width,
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

double ctd__conv_width_S(double u)
{
    return u > 0.0 ? 0.5 / u : 1.0;
}

int ctd__conv_coefs_S(double c, double u, int lcap, double *coef, int *lused)
{
    ctd__conv_fn_par f;
    if (coef == NULL || lused == NULL || lcap < 1 || !(c > 1.0) || !(u >= 0.0))
        return CTD_E_INVAL;
    f.a = c;
    f.b = u;
    f.scale = 1.0;
    return coefs_adaptive(ctd__conv_zs_fn, &f, ctd__conv_width_S(u), lcap, coef, lused);
}

int ctd__conv_coefs_D(double p, double beta, int lcap, double *coef, int *lused)
{
    ctd__conv_fn_par f;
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
int ctd__conv_product_degree(const double *s, int ls, const double *d, int ld)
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
        L = ctd__conv_product_degree(s, ls, d, ld);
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
double ctd__conv_lobe_relerr(double c, double s0, double u0, double s1, double u1,
                             double floor)
{
    double a = 0.5 * (c + 1.0), xmax = 1.0, e0, e1, lr;
    if (!(s0 > 0.0))
        return s1 == s0 ? 0.0 : HUGE_VAL;
    if (!(s1 > 0.0))
        return 1.0;
    if (u0 > 0.0) {
        /* (1 + 4 u0^2 x)^(-a) >= floor  <=>  x <= (floor^(-1/a) - 1) / (4 u0^2) */
        double xm = expm1(-log(floor) / a) / (4.0 * u0 * u0);
        if (xm < xmax)
            xmax = xm;
    }
    lr = log(s1 / s0);
    e0 = fabs(expm1(lr));
    e1 = fabs(expm1(lr - a * (log1p(4.0 * u1 * u1 * xmax) - log1p(4.0 * u0 * u0 * xmax))));
    return e0 > e1 ? e0 : e1;
}

/* ------------------------------------------------------------------ */
/* The energy-preserving fit (method "energy")                         */
/* ------------------------------------------------------------------ */

/* I_l = int_0^1 x P_l(x) dx, l = 0..L (x = cos theta_h, so x dx is the
 * measure sin theta_h cos theta_h d theta_h = sh d sh).  From
 * x P_l = ((l+1) P_{l+1} + l P_{l-1}) / (2l+1) and
 * J_n = int_0^1 P_n = (P_{n-1}(0) - P_{n+1}(0)) / (2n+1) (n >= 1), J_0 = 1,
 * with P_n(0) = 0 for odd n and P_n(0) = -(n-1)/n P_{n-2}(0). */
void ctd__conv_energy_weights(int L, double *I)
{
    double pm = 1.0, p0 = 0.0, pp; /* P_{n-1}(0), P_n(0), P_{n+1}(0) at n = 1 */
    double jm = 1.0, j0, jp;       /* J_{l-1}, J_l, J_{l+1} */
    int l;
    if (L < 0 || I == NULL)
        return;
    /* J_1 = (P_0(0) - P_2(0)) / 3 = (1 + 1/2) / 3 = 1/2 */
    pp = -0.5;
    j0 = (pm - pp) / 3.0;
    I[0] = 0.5;
    for (l = 1; l <= L; l++) {
        /* advance n = l -> l + 1: P_{l+2}(0) = -(l+1)/(l+2) P_l(0) */
        double pn = -(double)(l + 1) / (double)(l + 2) * p0;
        pm = p0;
        p0 = pp;
        pp = pn;
        jp = (pm - pp) / (double)(2 * l + 3);
        I[l] = ((double)(l + 1) * jp + (double)l * jm) / (double)(2 * l + 1);
        jm = j0;
        j0 = jp;
    }
}

/* int_0^1 s (1 + 4 v s^2)^(-a) ds = -expm1((1 - a) ln(1 + 4 v)) / (8 v (a - 1)),
 * a > 1; 1/2 at v = 0. */
static double lobe_energy(double v, double a)
{
    double l;
    if (!(v > 1e-12))
        return 0.5 - 0.5 * a * 2.0 * v; /* 1/2 - a v + O(v^2) */
    l = log1p(4.0 * v);
    return -expm1((1.0 - a) * l) / (8.0 * v * (a - 1.0));
}

typedef struct efit {
    size_t n, stride;  /* samples used: 0, stride, 2 stride, ... and n - 1 */
    const double *s2, *lc, *w; /* sh^2, ln C, weights (0 outside the region) */
    double a, ec;              /* (c+1)/2, energy of C */
} efit;

/* Weighted squared log misfit at lv = ln v, with the scale the energy sets;
 * *ls receives ln scale. */
static double efit_obj(const efit *f, double lv, double *ls)
{
    double v = exp(lv), l0 = log(f->ec / lobe_energy(v, f->a)), e = 0.0;
    size_t q;
    for (q = 0; q < f->n; q += f->stride) {
        double r;
        if (f->w[q] == 0.0)
            continue;
        r = l0 - f->a * log1p(4.0 * v * f->s2[q]) - f->lc[q];
        e += f->w[q] * r * r;
    }
    if (f->stride > 1 && (f->n - 1) % f->stride != 0 && f->w[f->n - 1] != 0.0) {
        double r = l0 - f->a * log1p(4.0 * v * f->s2[f->n - 1]) - f->lc[f->n - 1];
        e += f->w[f->n - 1] * r * r; /* theta_h = 0 is always in */
    }
    if (ls != NULL)
        *ls = l0;
    return e;
}

/* Brent's minimisation (golden section with parabolic steps) of efit_obj
 * on [lo, hi] in ln v, to |dx| <= tol. */
static double efit_brent(const efit *f, double lo, double hi, double x, double tol)
{
    const double cg = 0.3819660112501051;
    double a = lo, b = hi, v = x, w = x, fx = efit_obj(f, x, NULL), fv = fx, fw = fx;
    double d = 0.0, e = 0.0;
    int it;
    for (it = 0; it < 200; it++) {
        double m = 0.5 * (a + b), t1 = tol + 1e-15 * fabs(x), t2 = 2.0 * t1, u, fu;
        if (fabs(x - m) <= t2 - 0.5 * (b - a))
            break;
        if (fabs(e) > t1) {
            double r = (x - w) * (fx - fv), q = (x - v) * (fx - fw), p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if (q > 0.0)
                p = -p;
            q = fabs(q);
            r = e;
            e = d;
            if (fabs(p) < fabs(0.5 * q * r) && p > q * (a - x) && p < q * (b - x)) {
                d = p / q;
                u = x + d;
                if (u - a < t2 || b - u < t2)
                    d = x < m ? t1 : -t1;
            } else {
                e = (x < m ? b : a) - x;
                d = cg * e;
            }
        } else {
            e = (x < m ? b : a) - x;
            d = cg * e;
        }
        u = fabs(d) >= t1 ? x + d : x + (d > 0.0 ? t1 : -t1);
        fu = efit_obj(f, u, NULL);
        if (fu <= fx) {
            if (u < x)
                b = x;
            else
                a = x;
            v = w; fv = fw;
            w = x; fw = fx;
            x = u; fx = fu;
        } else {
            if (u < x)
                a = u;
            else
                b = u;
            if (fu <= fw || w == x) {
                v = w; fv = fw;
                w = u; fw = fu;
            } else if (fu <= fv || v == x || v == w) {
                v = u; fv = fu;
            }
        }
    }
    return x;
}

#define EFIT_NGRID 33

int ctd__conv_fit_energy(size_t n, const double *sh, const double *C, double c0, double ec,
                         double c, double *scale, double *uprime, double *resid)
{
    double *s2, *lc, *w, lo, hi, best, eb = HUGE_VAL, ls, cmax = c0, r = 0.0;
    double lv[EFIT_NGRID];
    efit f;
    size_t q;
    int k, kb = 0;

    if (scale) *scale = 0.0;
    if (uprime) *uprime = 0.0;
    if (resid) *resid = 0.0;
    if (n < 1 || sh == NULL || C == NULL || !(c > 1.0) || scale == NULL || uprime == NULL ||
        !(c0 > 0.0) || !(ec > 0.0) || !isfinite(c0) || !isfinite(ec))
        return CTD_E_INVAL;
    s2 = malloc(3 * (n + 1) * sizeof(double));
    if (s2 == NULL)
        return CTD_E_NOMEM;
    lc = s2 + n + 1;
    w = lc + n + 1;
    /* the samples and theta_h = 0; weight 1 where C >= 1e-2 C(0), tapering
     * to 0 at 1e-3 C(0) by the quintic smoothstep of t = log10(C / (1e-3
     * C(0))), so that the objective, and the fit, are twice continuously
     * differentiable in the parameters (samples enter and leave smoothly) */
    for (q = 0; q <= n; q++) {
        double cq = q < n ? C[q] : c0, sq = q < n ? sh[q] : 0.0, t;
        if (!isfinite(cq) || !isfinite(sq)) {
            free(s2);
            return CTD_E_INVAL;
        }
        if (cq > cmax)
            cmax = cq;
        s2[q] = sq * sq;
        t = cq > 0.0 ? log10(cq / (EFIT_FLOOR * c0)) : 0.0;
        t = t > 1.0 ? 1.0 : (t > 0.0 ? t : 0.0);
        w[q] = t * t * t * (10.0 + t * (6.0 * t - 15.0)); /* C^2 in t */
        lc[q] = cq > 0.0 ? log(cq) : 0.0;
    }
    f.n = n + 1;
    f.s2 = s2;
    f.lc = lc;
    f.w = w;
    f.a = 0.5 * (c + 1.0);
    f.ec = ec;
    /* the scan on every 8th sample when more than 256 carry weight */
    f.stride = 1;
    {
        size_t nw = 0;
        for (q = 0; q <= n; q++)
            nw += w[q] > 0.0;
        if (nw > 256)
            f.stride = 8;
    }
    /* uprime on a log grid 10^(-3 + k/4), k = 0..32 (1e-3 .. 1e5), then
     * Brent between the neighbours of the best grid point */
    for (k = 0; k < EFIT_NGRID; k++) {
        double e;
        lv[k] = 2.0 * log(10.0) * (-3.0 + 0.25 * (double)k);
        e = efit_obj(&f, lv[k], NULL);
        if (e < eb) {
            eb = e;
            kb = k;
        }
    }
    lo = lv[kb > 0 ? kb - 1 : 0];
    hi = lv[kb < EFIT_NGRID - 1 ? kb + 1 : EFIT_NGRID - 1];
    if (f.stride > 1) { /* polish on the subset, then on every sample */
        best = efit_brent(&f, lo, hi, lv[kb], 1e-4);
        f.stride = 1;
        best = efit_brent(&f, lo, hi, best, 1e-10);
    } else {
        best = efit_brent(&f, lo, hi, lv[kb], 1e-10);
    }
    efit_obj(&f, best, &ls);
    *scale = exp(ls);
    *uprime = exp(0.5 * best);
    if (resid != NULL) {
        for (q = 0; q <= n; q++) {
            double cq = q < n ? C[q] : c0;
            double e = fabs(*scale * exp(-f.a * log1p(4.0 * exp(best) * s2[q])) - cq);
            if (e > r)
                r = e;
        }
        *resid = cmax > 0.0 ? r / cmax : 0.0;
    }
    free(s2);
    return isfinite(*scale) && isfinite(*uprime) ? CTD_OK : CTD_E_NOCONV;
}

/* betamax(p) of HP17 (PHYSICS.md 4.1), the 98 knots of /work/shared/betamax.tsv
 * (ctd/shared/betamax.tsv), p ascending 0.15 .. 5.00 step 0.05. */
const double ctd__conv_betamax_p[98] = {
    0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50, 0.55, 0.60, 0.65, 0.70,
    0.75, 0.80, 0.85, 0.90, 0.95, 1.00, 1.05, 1.10, 1.15, 1.20, 1.25, 1.30,
    1.35, 1.40, 1.45, 1.50, 1.55, 1.60, 1.65, 1.70, 1.75, 1.80, 1.85, 1.90,
    1.95, 2.00, 2.05, 2.10, 2.15, 2.20, 2.25, 2.30, 2.35, 2.40, 2.45, 2.50,
    2.55, 2.60, 2.65, 2.70, 2.75, 2.80, 2.85, 2.90, 2.95, 3.00, 3.05, 3.10,
    3.15, 3.20, 3.25, 3.30, 3.35, 3.40, 3.45, 3.50, 3.55, 3.60, 3.65, 3.70,
    3.75, 3.80, 3.85, 3.90, 3.95, 4.00, 4.05, 4.10, 4.15, 4.20, 4.25, 4.30,
    4.35, 4.40, 4.45, 4.50, 4.55, 4.60, 4.65, 4.70, 4.75, 4.80, 4.85, 4.90,
    4.95, 5.00};
const double ctd__conv_betamax_v[98] = {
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
double ctd__conv_betamax_at(double p)
{
    size_t j;
    if (p <= ctd__conv_betamax_p[0])
        return ctd__conv_betamax_v[0];
    if (p >= ctd__conv_betamax_p[97])
        return ctd__conv_betamax_v[97];
    for (j = 0; j + 1 < 98 && ctd__conv_betamax_p[j + 1] < p; j++)
        ;
    if (p == ctd__conv_betamax_p[j + 1])
        return ctd__conv_betamax_v[j + 1];
    return ctd__conv_betamax_v[j] + (ctd__conv_betamax_v[j + 1] - ctd__conv_betamax_v[j]) * (p - ctd__conv_betamax_p[j]) /
                              (ctd__conv_betamax_p[j + 1] - ctd__conv_betamax_p[j]);
}

/* ------------------------------------------------------------------ */
/* One cell: C at the fit samples, then the fit                        */
/* ------------------------------------------------------------------ */



void ctd__conv_fit_abscissae(double *sh, double *ch)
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
int ctd__conv_fit_from_samples(int hp17, double u, double c, double dscale,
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

int ctd__conv_args_ok(double p, double beta, double c, double u)
{
    if (isnan(p) || isnan(beta) || isnan(c) || isnan(u))
        return CTD_E_INVAL;
    if (!(p >= 0.1 && p <= 10.0) || !(beta >= 1e-4 && beta <= 2.0) ||
        !(c > 1.0 && c <= 10.0) || !(u >= 0.0 && u <= 1000.0))
        return CTD_E_DOMAIN;
    return CTD_OK;
}

int ctd__conv_method_code(const char *method, int *code)
{
    if (method == NULL || strcmp(method, "exact") == 0)
        *code = CTD__CONV_EXACT;
    else if (strcmp(method, "hp17") == 0)
        *code = CTD__CONV_HP17;
    else if (strcmp(method, "energy") == 0)
        *code = CTD__CONV_ENERGY;
    else
        return CTD_E_INVAL;
    return CTD_OK;
}

/* The projections of one (p, beta) and one (c, u) by either method. */
int ctd__conv_project_D(int hp17, double p, double beta, double *coef, int *lused)
{
    if (hp17) {
        ctd__conv_fn_par f;
        f.a = p;
        f.b = beta;
        f.scale = exp(ctd__conv_log_norm(p)) / (beta * beta);
        *lused = HP17_L;
        return ctd__zonal_project_riemann(zd_fn, &f, HP17_NQ, HP17_L, coef);
    }
    return ctd__conv_coefs_D(p, beta, LFIT, coef, lused);
}

int ctd__conv_project_S(int hp17, double c, double u, double *coef, int *lused)
{
    if (hp17) {
        ctd__conv_fn_par f;
        f.a = c;
        f.b = u;
        f.scale = 1.0;
        *lused = HP17_L;
        return ctd__zonal_project_riemann(ctd__conv_zs_fn, &f, HP17_NQ, HP17_L, coef);
    }
    return ctd__conv_coefs_S(c, u, LFIT, coef, lused);
}

int ctd_conv_fit(double p, double beta, double c, double u, const char *method,
                 double *scale, double *uprime, double *resid)
{
    double sh[CTD__CONV_NFIT], ch[CTD__CONV_NFIT], C[CTD__CONV_NFIT], out[3];
    double *s, *d, *iw, dscale;
    int code, hp17, rc, ls = 0, ld = 0, L, q;

    if (scale != NULL)
        *scale = 0.0;
    if (uprime != NULL)
        *uprime = 0.0;
    if (resid != NULL)
        *resid = 0.0;
    if (scale == NULL || uprime == NULL)
        return CTD_E_INVAL;
    if ((rc = ctd__conv_method_code(method, &code)) != CTD_OK)
        return rc;
    hp17 = code == CTD__CONV_HP17;
    if ((rc = ctd__conv_args_ok(p, beta, c, u)) != CTD_OK)
        return rc;
    s = malloc(3 * ((size_t)LFIT + 1) * sizeof(double));
    if (s == NULL)
        return CTD_E_NOMEM;
    d = s + LFIT + 1;
    iw = d + LFIT + 1;
    rc = ctd__conv_project_S(hp17, c, u, s, &ls);
    if (rc == CTD_OK)
        rc = ctd__conv_project_D(hp17, p, beta, d, &ld);
    if (rc == CTD_OK) {
        L = hp17 ? HP17_L : ctd__conv_product_degree(s, ls, d, ld);
        ctd__conv_fit_abscissae(sh, ch);
        for (q = 0; q < CTD__CONV_NFIT; q++)
            C[q] = ctd__zonal_conv(s, d, L, ch[q]);
        if (code == CTD__CONV_ENERGY) {
            double c0 = 0.0, ec = 0.0;
            int l;
            ctd__conv_energy_weights(L, iw);
            for (l = 0; l <= L; l++) {
                double t = (double)(2 * l + 1) / (4.0 * PI) * s[l] * d[l];
                c0 += t;
                ec += t * iw[l];
            }
            rc = ctd__conv_fit_energy(CTD__CONV_NFIT, sh, C, c0, ec, c, &out[0], &out[1],
                                      &out[2]);
        } else {
            dscale = hp17 ? exp(ctd__conv_log_norm(p)) / (beta * beta) : 1.0;
            rc = ctd__conv_fit_from_samples(hp17, u, c, dscale, sh, C, out);
        }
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
