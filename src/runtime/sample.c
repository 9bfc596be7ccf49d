/*
 * sample.c - importance sampling, its density and the directional albedo of
 * a BRDF plan (ctd_brdf_plan_sample, _pdf, _albedo).  It owns the plan's
 * sampling tables (ctd__sampler), built by ctd_brdf_plan_create, and reads
 * the plan through the accessors of brdf_impl.h.  libm only.
 *
 * The proposal is a mixture over the plan's lobes k (specular, diffraction,
 * diffuse) with probabilities P_k(cos theta_i) taken from the lobes'
 * albedos, so that it follows the BRDF at every incidence:
 *
 *   pdf(wo) = sum_k P_k pdf_k(wo),   weight = rho(wi, wo) cos theta_o / pdf(wo).
 *
 * Specular lobe, from the EPD itself.  In unit-roughness slopes s (physical
 * slope / beta) the EPD is f(s) d^2s = N(p) exp(-|s|^(2p)) d^2s, and
 * x = |s|^(2p) follows a Gamma(1/p, 1) law (the density of |s| is
 * 2 pi N r exp(-r^(2p))).  The visible normals of wi have the density
 * f(s) (1 + t s_x)^+ G1(wi), t = beta tan theta_i, s_x the slope along wi's
 * azimuth, since (wi.m)/(cos theta_i cos theta_m) = 1 + t s_x.  The proposal
 * follows it without a two-dimensional table, as the mixture
 *   q(s) = alpha f(s) min(2, (1 + t s_x)^+)
 *        + (1 - alpha) f(s) s_x^+ / E[s_x^+],   alpha = G1(wi):
 *  - the first component draws s ~ f (x from Gamma(1/p), azimuth uniform)
 *    and keeps it with probability min(1, max(0, (1 + t s_x)/2)), else
 *    mirrors s_x: for f symmetric in s_x this gives exactly
 *    f(s) min(2, (1 + t s_x)^+), mass 1, no back-facing facet;
 *  - the second draws |s|^(2p) from Gamma(3/(2p)) (the density of |s| is
 *    then proportional to r^2 exp(-r^(2p))) and sin psi uniform in [-1, 1]
 *    (density cos psi / 2 over the facets facing wi), E[s_x^+] =
 *    Gamma(3/(2p)) / (pi Gamma(1/p)).
 * Since (1 + t s_x)^+ = min(2, .) + (t s_x - 1)^+ and the second part has
 * mass Lambda = 1/G1 - 1 ~ t E[s_x^+], q is close to the visible normals
 * (weight ~ G1(wo) F A_spec) at grazing incidence, where D cos sampling
 * has weights proportional to 1 + t s_x.  The half vector's density is
 * q(s) per unit slope area, D(m) cos theta_m M(m) per steradian (M = q/f),
 * and wo = 2 (wi.m) m - wi has pdf_spec(wo) = D(m) cos theta_m M / (4 wi.m).
 *
 * The inverse CDFs of the two Gamma laws are tables made with the plan: ln x
 * at NQ nodes uniform in w = ln(u / (1 - u)) over [-WQ, WQ] (u from
 * 3.8e-11 to 1 - 3.8e-11; linear in w beyond), each solved by Newton on
 * ln P(a, x) or ln Q(a, x) (series and continued fraction below) and
 * interpolated by cubic Hermite with the exact slopes dz/dw =
 * u (1 - u) / (x f_a(x)).  The interpolated quantile x was within 1.1e-4
 * (relative) of Newton's at 2000 points for a = 0.2 (p = 5), 1.4e-5 at
 * a = 2/3, 1.7e-6 at a = 20 (a throw-away harness calling icdf_eval and
 * gamma_quantile_ln, not a command in the repo); in the slope radius
 * |s| = x^(1/(2p)) that is 1.1e-5, far below what the chi-square tests of
 * tests/test_sample.c resolve.
 *
 * Diffraction lobe, from its fitted form.  With g = (wi + wo)_xy, the
 * frequency times lambda, sin theta_h = |g| / (2 cos theta_d) and
 * 4 uprime^2 sin^2 theta_h = (uprime / cos theta_d)^2 |g|^2, and
 * d^2g = cos theta_o dw_o: the lobe times cos theta_o is the power law
 * (1 + k^2 |g|^2)^(-(c+1)/2) in the plane of g, times factors that vary
 * slowly (G, F, 1 - A_spec, T, scale).  The proposal freezes
 * k = uprime(u = b/lambda cos theta_i) / cos theta_i (its value at the
 * mirror direction, where cos theta_d = cos theta_i; the geometric mean
 * over the wavelengths, at most b/lambda), draws the azimuth e of g
 * uniformly and |g| from the power law truncated at the edge R_e of the
 * disc |g - wi_xy| <= 1 (the hemisphere) in that azimuth: the radial CDF
 * 1 - (1 + k^2 r^2)^(-(c-1)/2), divided by its value F_e at R_e, inverts
 * in closed form, no draw leaves the hemisphere, and
 * pdf_diffr(wo) = (c-1)/(2 pi) k^2 (1 + k^2 |g|^2)^(-(c+1)/2) cos theta_o / F_e.
 * At oblique incidence the lobe moves away from the mirror direction (its
 * 1 - A_spec grows like cos^2 theta_d), so a share gamma = 1 - cos theta_i
 * of the diffraction lobe's probability goes to cosine sampling.
 *
 * Diffuse base: cosine sampling, pdf = cos theta_o / pi.
 *
 * Draws that leave the upper hemisphere (a facet that reflects wi below the
 * horizon) are the proposal's mass below the horizon: sample returns them
 * as pdf = 0, weight = 0 (the path ends), and the pdf integrates over the
 * hemisphere to 1 minus that mass.
 *
 * Tables over cos theta_i.  Every quantity the mixture needs at wi is a
 * function of c = cos theta_i alone, tabulated at NC nodes uniform in
 * s = sqrt(c) (dense at grazing incidence, where everything changes) and
 * interpolated linearly in s: the lobe probabilities, alpha = G1(wi), k.
 * sample and pdf interpolate the same values, so they agree exactly; the
 * interpolation only makes the proposal a little less close to the BRDF.
 *
 * Albedo.  a_k(c) = integral of rho_k cos theta_o over the hemisphere, per
 * wavelength, at the same nodes (node 0 at c = 1e-6), by product Gauss
 * rules in the variables of each lobe's proposal, where the integrand is
 * smooth and bounded:
 *  - specular: E_f[rho_spec cos theta_o 4 (wi.m) / (D(m) cos theta_m)] =
 *    E_f[F A_spec G (1 + t s_x)^+], QR Gauss-Legendre nodes in the
 *    Gamma(1/p) CDF times QA in the arc of slope azimuths whose reflection
 *    is above the horizon (the integrand vanishes at its ends with G1(wo));
 *  - diffraction: E[rho_diffr / p(g)] under its proposal, QA nodes in the
 *    azimuth over [0, pi] (symmetry) times QR in the truncated radial CDF;
 *  - diffuse: 2 pi integral of rho_diffuse(c, mu) mu dmu, QF nodes.
 * That is NC (2 QR QA + QF) = 2210 single-lobe evaluations for a plan with
 * all three lobes.  ctd_brdf_plan_albedo interpolates the table (cubic in
 * s, four nodes, clamped to >= 0).  Against a brute-force two-dimensional
 * quadrature of rho cos over wo (tests/test_sample.c) the error is at most
 * 3.3e-3 over the test's sweep (stated as 4e-3 in ctd.h).  The lobe
 * probabilities use the albedos averaged over the wavelengths, each lobe
 * with at least PFLOOR of the total, so that no lobe with rho > 0 has zero
 * probability.
 */
#include "ctd.h"
#include "runtime/brdf_impl.h"
#include "runtime/fastmath.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

#define NC 17        /* nodes in s = sqrt(cos theta_i), s = i / (NC - 1)   */
#define NQ 97        /* inverse-CDF nodes in w = logit(u) ...              */
#define WQ 24.0      /* ... over [-WQ, WQ]; linear beyond                  */
#define PFLOOR 0.02  /* minimum share of a lobe in the mixture             */
#define QR 10        /* albedo rules: Gauss nodes in a lobe's radial CDF,  */
#define QA 6         /* in the azimuth's arc above the horizon,            */
#define QF 10        /* in cos theta_o (diffuse)                           */

/* x when finite and > 0, else 0 */
static inline double fin_pos(double x)
{
    return x > 0.0 && x < HUGE_VAL ? x : 0.0;
}

/* Columns of a node's row in the mixture table. */
enum { R_PS, R_PD, R_GAMMA, R_ALPHA, R_K, R_N };

typedef struct icdf {
    double a;          /* shape of the Gamma law                          */
    double z[NQ];      /* ln x at w_i = -WQ + i h                         */
    double dz[NQ];     /* dz/dw there, times h (Hermite form)             */
} icdf;

struct ctd__sampler {
    size_t nw;
    double beta, p, inv2p, ce, ln_norm, eplus;
    int p1;                     /* p == 1: |s|^(2p) = |s|^2               */
    int spec, diffr, diffuse; /* the lobes of the mixture; cosine sampling
                                 (diffuse) also when the plan has no lobe
                                 that is not identically 0                */
    icdf gam1, gam3;            /* Gamma(1/p), Gamma(3/(2p))               */
    double row[NC][R_N];
    double *alb;                /* NC x 3 x nw albedos: lobe k = 0, 1, 2    */
};

/* ---- the regularised incomplete gamma function ---------------------------- */

/* ln P(a, x) and ln Q(a, x) for a > 0, x > 0, and lx = ln(x^a e^-x / Gamma(a)).
 * Below x = a + 1 the series P = x^a e^-x / Gamma(a) sum_n x^n / (a (a+1) ...
 * (a+n)); above, Q = x^a e^-x / Gamma(a) / (x + 1 - a - 1 (1 - a) / (x + 3 - a
 * - 2 (2 - a) / (x + 5 - a - ...))) by the modified Lentz method.  Both to a
 * few ulps of the sum; the other from log1p(-e^.) (the series side keeps
 * P <= P(a, a + 1) < 1, the fraction side Q < 1, so neither cancels). */
static void gamma_lpq(double a, double lga, double x, double *lp, double *lq, double *lx)
{
    double l = a * log(x) - x - lga;
    int n;
    *lx = l;
    if (x < a + 1.0) {
        double term = 1.0 / a, sum = term;
        for (n = 1; n < 1000; n++) {
            term *= x / (a + n);
            sum += term;
            if (term < sum * 1e-17)
                break;
        }
        *lp = l + log(sum);
        *lq = log1p(-exp(*lp));
    } else {
        const double tiny = 1e-300;
        double b = x + 1.0 - a, cc = 1.0 / tiny, d = 1.0 / b, h = d;
        for (n = 1; n < 1000; n++) {
            double an = -n * (n - a), del;
            b += 2.0;
            d = an * d + b;
            if (fabs(d) < tiny)
                d = tiny;
            cc = b + an / cc;
            if (fabs(cc) < tiny)
                cc = tiny;
            d = 1.0 / d;
            del = d * cc;
            h *= del;
            if (fabs(del - 1.0) < 4e-16) /* 2 ulps: 1e-16 may never be met */
                break;
        }
        *lq = l + log(h);
        *lp = log1p(-exp(*lq));
    }
}

/* ln x with P(a, x) = u, where lu = ln u, lv = ln(1 - u), by Newton in
 * z = ln x from z0 on ln P = lu (u <= 1/2) or ln Q = lv: d ln P / dz =
 * x f_a(x) / P, d ln Q / dz = -x f_a(x) / Q.  Steps limited to 2 (both are
 * monotone in z); 1e-13 in z.  *lx_out = ln(x^a e^-x / Gamma(a)) there. */
static double gamma_quantile_ln(double a, double lga, double lu, double lv, double z0,
                                double *lx_out)
{
    double z = z0, lx = 0.0;
    int it, lower = lu <= lv;
    for (it = 0; it < 100; it++) {
        double lp, lq, step;
        gamma_lpq(a, lga, exp(z), &lp, &lq, &lx);
        if (lower)
            step = (lp - lu) / exp(lx - lp);
        else
            step = -(lq - lv) / exp(lx - lq);
        if (!(step == step))
            break;
        if (step > 2.0)
            step = 2.0;
        if (step < -2.0)
            step = -2.0;
        z -= step;
        if (fabs(step) < 1e-13 * (1.0 + fabs(z)))
            break;
    }
    *lx_out = lx; /* at the last iterate but one: within 1e-13 of z */
    return z;
}

/* The table of ln x(u) for Gamma(a): solved at the nodes from the middle
 * outwards, each Newton started from the Hermite prediction z + dz of its
 * neighbour (one or two steps). */
static void icdf_build(icdf *t, double a)
{
    double lga = lgamma(a), h = 2.0 * WQ / (NQ - 1), z0;
    int i, mid = (NQ - 1) / 2, dir;
    t->a = a;
    /* the median: ~ a (1 - 1/(9a))^3 (Wilson-Hilferty), for small a from
     * P ~ x^a / Gamma(a + 1) */
    z0 = a > 0.5 ? log(a) + 3.0 * log(1.0 - 1.0 / (9.0 * a)) : (log(0.5) + lgamma(a + 1.0)) / a;
    for (dir = 1; dir >= -1; dir -= 2) {
        double zp = z0, dp = 0.0;
        for (i = dir == 1 ? mid : mid - 1; i >= 0 && i < NQ; i += dir) {
            double w = -WQ + h * i, lu = -log1p(exp(-w)), lv = -log1p(exp(w)), lx;
            zp = gamma_quantile_ln(a, lga, lu, lv, zp + dir * dp, &lx);
            t->z[i] = zp;
            /* dz/dw = u (1 - u) / (x f_a(x)) = e^(lu + lv - lx) */
            t->dz[i] = dp = h * exp(lu + lv - lx);
            if (dir == 1 && i == mid)
                z0 = zp - dp;
        }
    }
}

/* ln x at u in [0, 1): cubic Hermite in w = ln(u / (1 - u)) on the table,
 * linear beyond it (u below 3.8e-11 or above 1 - 3.8e-11), continuous and
 * increasing. */
static inline double icdf_eval(const icdf *t, double u)
{
    const double s = (NQ - 1) / (2.0 * WQ);
    double g, f, f2, f3;
    int i;
    if (!(u > 0.0))
        return t->z[0] - 40.0 * s * t->dz[0]; /* u = 0: w = -64 */
    g = (ctd__flog(u / (1.0 - u)) + WQ) * s;
    if (!(g > 0.0))
        return t->z[0] + g * t->dz[0];
    if (g >= NQ - 1)
        return t->z[NQ - 1] + (g - (NQ - 1)) * t->dz[NQ - 1];
    i = (int)g;
    f = g - i;
    f2 = f * f;
    f3 = f2 * f;
    return (2.0 * f3 - 3.0 * f2 + 1.0) * t->z[i] + (f3 - 2.0 * f2 + f) * t->dz[i] +
           (3.0 * f2 - 2.0 * f3) * t->z[i + 1] + (f3 - f2) * t->dz[i + 1];
}

/* ---- Gauss-Legendre ------------------------------------------------------- */

/* n nodes and weights of Gauss-Legendre on [0, 1]: Newton on P_n from the
 * Chebyshev-like start cos(pi (i + 3/4) / (n + 1/2)), P_n and P_n' by the
 * three-term recurrence; nodes to 1e-15. */
static void gauss01(int n, double *x, double *w)
{
    int i, j, it;
    for (i = 0; i < n; i++) {
        double t = cos(PI * (i + 0.75) / (n + 0.5)), p0, p1, dp = 1.0;
        for (it = 0; it < 100; it++) {
            double dt;
            p0 = 1.0;
            p1 = t;
            for (j = 2; j <= n; j++) {
                double p2 = ((2.0 * j - 1.0) * t * p1 - (j - 1.0) * p0) / j;
                p0 = p1;
                p1 = p2;
            }
            if (n == 1) {
                p1 = t;
                p0 = 1.0;
            }
            dp = n * (t * p1 - p0) / (t * t - 1.0);
            dt = p1 / dp;
            t -= dt;
            if (fabs(dt) < 1e-16)
                break;
        }
        x[i] = 0.5 * (1.0 - t);
        w[i] = 1.0 / ((1.0 - t * t) * dp * dp);
    }
}

/* ---- the proposal ----------------------------------------------------------- */

/* The mixture's row at cos theta_i = c: linear in s = sqrt(c). */
static inline void row_at(const ctd__sampler *m, double c, double r[R_N])
{
    double g = sqrt(c) * (NC - 1), f;
    int i, k;
    if (!(g > 0.0))
        g = 0.0;
    i = (int)g;
    if (i > NC - 2)
        i = NC - 2;
    f = g - i;
    for (k = 0; k < R_N; k++)
        r[k] = (1.0 - f) * m->row[i][k] + f * m->row[i + 1][k];
}

/* The slope frame of wi: unit azimuth (ex, ey) (any when sin theta_i = 0). */
typedef struct frame {
    double ci, si, ex, ey, t; /* t = beta tan theta_i */
} frame;

static inline void frame_of(const ctd__sampler *m, const double *wi, frame *f)
{
    double s2 = wi[0] * wi[0] + wi[1] * wi[1];
    f->ci = wi[2];
    f->si = sqrt(s2);
    if (f->si > 0.0) {
        f->ex = wi[0] / f->si;
        f->ey = wi[1] / f->si;
    } else {
        f->ex = 1.0;
        f->ey = 0.0;
    }
    f->t = m->beta * f->si / f->ci;
}

/* The diffraction proposal along the unit direction e of the g plane, with
 * d = e . wi_xy: the distance R_e = d + sqrt(d^2 + 1 - sin^2 theta_i) from
 * g = 0 to the edge of the disc |g - wi_xy| <= 1 of the hemisphere, and
 * the power law's mass F_e = 1 - (1 + k^2 R_e^2)^(-(c-1)/2) inside it. */
static inline double diffr_mass(const ctd__sampler *m, double k, double d, double si)
{
    double e2 = d * d + (1.0 - si) * (1.0 + si), R = d + sqrt(e2 > 0.0 ? e2 : 0.0);
    /* fastmath's 1 - e^-x and log: the rounding of 1 + k^2 R^2 costs
     * 1e-16 / (k R)^2 of F, consistently in sample and pdf */
    return ctd__fomexp(m->ce * ctd__flog(1.0 + k * k * R * R));
}

/* The specular proposal's density of wo (unit, above the horizon). */
/* The specular proposal's density of wo from its facet: unit slopes sx
 * (along wi's azimuth), x = |s|^(2p), cos theta_m = ch, cos theta_d = cd:
 * D(m) cos theta_m M / (4 cd), D cos theta_m = N/beta^2 e^-x / ch^3 (in
 * logs at tiny cosines). */
static inline double spec_density(const ctd__sampler *m, const frame *f, double alpha, double sx,
                                  double x, double ch, double cd)
{
    double a = 1.0 + f->t * sx, M, lnd;
    if (!(x < 745.0) || !(cd > 0.0))
        return 0.0;
    M = alpha * (a < 2.0 ? (a > 0.0 ? a : 0.0) : 2.0);
    if (sx > 0.0)
        M += (1.0 - alpha) * sx / m->eplus;
    if (!(M > 0.0))
        return 0.0;
    if (ch > 1e-3)
        return ctd__fexp(m->ln_norm - x) * M / (4.0 * cd * ch * ch * ch);
    lnd = m->ln_norm - x - 3.0 * log(ch) + log(M / (4.0 * cd));
    return lnd < 700.0 ? exp(lnd) : 0.0;
}

/* The specular proposal's density of wo (unit, above the horizon). */
static double pdf_spec(const ctd__sampler *m, const frame *f, double alpha, const double *wi,
                       const double *wo)
{
    double hx = wi[0] + wo[0], hy = wi[1] + wo[1], hz = wi[2] + wo[2];
    double l2 = hx * hx + hy * hy + hz * hz, il, sx, sy, r2;
    if (!(l2 > 1e-300) || !(hz > 0.0))
        return 0.0;
    il = 1.0 / sqrt(l2);
    /* unit slopes along and across wi's azimuth */
    sx = (hx * f->ex + hy * f->ey) / (hz * m->beta);
    sy = (hy * f->ex - hx * f->ey) / (hz * m->beta);
    r2 = sx * sx + sy * sy;
    return spec_density(m, f, alpha, sx,
                        m->p1 ? r2 : (r2 > 0.0 ? ctd__fexp(m->p * ctd__flog(r2)) : 0.0),
                        hz * il, (wi[0] * hx + wi[1] * hy + wi[2] * hz) * il);
}

/* The diffraction proposal's density of wo at |g|^2 = g2, F the power
 * law's mass in g's azimuth (diffr_mass). */
static inline double diffr_density(const ctd__sampler *m, double k, double g2, double F,
                                   double co)
{
    double k2 = k * k;
    if (!(F > 0.0))
        return 0.0;
    return m->ce / PI * k2 * ctd__fexp(-(m->ce + 1.0) * ctd__flog(1.0 + k2 * g2)) * co / F;
}

/* The diffraction proposal's density of wo: g = (wi + wo)_xy, azimuth
 * uniform, |g| from the power law truncated at the disc's edge in that
 * azimuth. */
static double pdf_diffr(const ctd__sampler *m, double k, const frame *f, const double *wi,
                        const double *wo)
{
    double gx = wi[0] + wo[0], gy = wi[1] + wo[1], g2 = gx * gx + gy * gy, d;
    d = g2 > 0.0 ? (gx * wi[0] + gy * wi[1]) / sqrt(g2) : 0.0;
    return diffr_density(m, k, g2, diffr_mass(m, k, d, f->si), wo[2]);
}

/* Components of the mixture. */
enum { C_SPEC, C_DIFFR, C_COS, C_NONE };

/* The mixture's density, with the row at wi already looked up; the density
 * of component `own` is q_own when own != C_NONE (what the draw already
 * computed), else from wo. */
static double pdf_mix(const ctd__sampler *m, const frame *f, const double *r, double k,
                      const double *wi, const double *wo, int own, double q_own)
{
    double pd = 0.0, pdiff = r[R_PD] * (1.0 - r[R_GAMMA]);
    if (r[R_PS] > 0.0)
        pd += r[R_PS] * (own == C_SPEC ? q_own : pdf_spec(m, f, r[R_ALPHA], wi, wo));
    if (pdiff > 0.0)
        pd += pdiff * (own == C_DIFFR ? q_own : pdf_diffr(m, k, f, wi, wo));
    /* cosine: the diffuse base's share and the diffraction lobe's gamma */
    pd += (1.0 - r[R_PS] - pdiff) * wo[2] / PI;
    return fin_pos(pd);
}

/* The largest double below 1: a rescaled uniform stays in [0, 1). */
#define BELOW1 0.99999999999999988898

/* Draws wo from the mixture; returns the lobe, with wo[2] = 0 when the draw
 * left the hemisphere. */
static unsigned draw(const ctd__sampler *m, const frame *f, const double *r, double k,
                     const double *wi, const double *u, double *wo, int *own, double *q_own)
{
    double u0 = u[0], u1 = u[1], u2 = u[2];
    wo[0] = wo[1] = wo[2] = 0.0;
    *own = C_NONE;
    *q_own = 0.0;
    if (u0 < r[R_PS]) {
        double alpha = r[R_ALPHA], sx, sy, rr, mx, my, il, cd, z;
        u0 = fmin(u0 / r[R_PS], BELOW1);
        if (u0 < alpha) {
            /* s ~ f, then kept with probability (1 + t s_x)/2 in [0, 1], else
             * mirrored in s_x */
            double psi = 2.0 * PI * u2, keep;
            u0 = fmin(u0 / alpha, BELOW1);
            z = icdf_eval(&m->gam1, u1);
            rr = ctd__fexp(z * m->inv2p);
            sx = rr * cos(psi);
            sy = rr * sin(psi);
            keep = 0.5 * (1.0 + f->t * sx);
            if (u0 >= keep)
                sx = -sx;
        } else {
            /* |s|^(2p) ~ Gamma(3/(2p)), sin psi uniform: f(s) s_x^+ / E[s_x^+] */
            double sn = 2.0 * u2 - 1.0;
            z = icdf_eval(&m->gam3, u1);
            rr = ctd__fexp(z * m->inv2p);
            sx = rr * sqrt((1.0 - sn) * (1.0 + sn));
            sy = rr * sn;
        }
        /* the facet's normal, from the slopes in wi's frame */
        mx = m->beta * (sx * f->ex - sy * f->ey);
        my = m->beta * (sx * f->ey + sy * f->ex);
        il = 1.0 / sqrt(mx * mx + my * my + 1.0);
        if (!(il > 0.0))
            return CTD_LOBE_SPECULAR;
        mx *= il;
        my *= il;
        cd = wi[0] * mx + wi[1] * my + wi[2] * il;
        if (cd > 0.0 && 2.0 * cd * il - wi[2] > 0.0) {
            wo[0] = 2.0 * cd * mx - wi[0];
            wo[1] = 2.0 * cd * my - wi[1];
            wo[2] = 2.0 * cd * il - wi[2];
            *own = C_SPEC; /* x = |s|^(2p) = e^z, cos theta_m = il */
            *q_own = spec_density(m, f, alpha, sx, ctd__fexp(z), il, cd);
        }
        return CTD_LOBE_SPECULAR;
    }
    if (u0 < r[R_PS] + r[R_PD] * (1.0 - r[R_GAMMA])) {
        /* azimuth uniform, |g| from 1 - (1 + k^2 |g|^2)^(-ce) = u1 F_e */
        double psi = 2.0 * PI * u2, ex = cos(psi), ey = sin(psi), v, R, ox, oy, o2, F;
        F = diffr_mass(m, k, ex * wi[0] + ey * wi[1], f->si);
        v = u1 * F;
        R = sqrt(expm1(-log1p(-v) / m->ce)) / k;
        ox = R * ex - wi[0];
        oy = R * ey - wi[1];
        o2 = ox * ox + oy * oy;
        if (o2 < 1.0) { /* always, up to rounding at the edge */
            wo[0] = ox;
            wo[1] = oy;
            wo[2] = sqrt(1.0 - o2);
            *own = C_DIFFR;
            *q_own = diffr_density(m, k, R * R, F, wo[2]);
        }
        return CTD_LOBE_DIFFRACTION;
    }
    {
        double rr = sqrt(u1), psi = 2.0 * PI * u2;
        wo[0] = rr * cos(psi);
        wo[1] = rr * sin(psi);
        wo[2] = sqrt(1.0 - u1);
        return u0 < r[R_PS] + r[R_PD] ? CTD_LOBE_DIFFRACTION : CTD_LOBE_DIFFUSE;
    }
}

/* ---- building the tables ---------------------------------------------------- */

/* The albedos of the plan's lobes at cos theta_i = c > 0 (out[3 nw]: lobe
 * 0 specular, 1 diffraction, 2 diffuse), by the rules of the header
 * comment; k is the diffraction proposal's k at c.  rho is scratch [nw]. */
typedef struct rules {
    double xr[QR], wr[QR], xa[QA], wa[QA], xf[QF], wf[QF];
} rules;

/* The azimuths psi in [0, pi] where a point at "radius" r of a lobe's
 * variables is above the horizon are those with cos psi > b: the arc
 * [0, acos b] (psi_max; 0 when b >= 1, pi when b <= -1).  Integrating over
 * that arc only, with Gauss-Legendre, leaves no discontinuity in psi (the
 * integrand goes to 0 at the arc's end with G1(wo)). */
static double arc_of(double b)
{
    return b >= 1.0 ? 0.0 : (b <= -1.0 ? PI : acos(b));
}

static int albedo_node(const ctd_brdf_plan *plan, const ctd__sampler *m, double c, double k,
                       const rules *q, double *out, double *rho)
{
    size_t nw = m->nw, j;
    double wi[3], si = sqrt((1.0 - c) * (1.0 + c));
    int a, b, rc;
    wi[0] = si;
    wi[1] = 0.0;
    wi[2] = c;
    memset(out, 0, sizeof(double) * 3 * nw);
    if (m->spec) {
        /* E_f[rho cos_o 4 (wi.m) / (D cos theta_m)] = E_f[F A G (1 + t s_x)]
         * over (Gamma CDF, azimuth).  With L^2 = 1 + beta^2 r^2, wo_z =
         * 2 (si beta s_x + c) / L^2 - c > 0 is s_x > c (beta^2 r^2 - 1) /
         * (2 si beta), which also makes the facet face wi. */
        for (a = 0; a < QR; a++) {
            double x = exp(icdf_eval(&m->gam1, q->xr[a])), rr = exp(log(x) * m->inv2p), pm;
            double br2 = m->beta * m->beta * rr * rr;
            if (si > 0.0)
                pm = arc_of(c * (br2 - 1.0) / (2.0 * si * m->beta * rr));
            else
                pm = br2 < 1.0 ? PI : 0.0;
            if (!(pm > 0.0) || x > 700.0)
                continue;
            for (b = 0; b < QA; b++) {
                double psi = pm * q->xa[b], sx = rr * cos(psi), sy = rr * sin(psi);
                double mx = m->beta * sx, my = m->beta * sy, il = 1.0 / sqrt(mx * mx + my * my + 1.0);
                double cd = (si * mx + c) * il, wo[3], dch, wt;
                wo[0] = 2.0 * cd * mx * il - si;
                wo[1] = 2.0 * cd * my * il;
                wo[2] = 2.0 * cd * il - c;
                if (!(cd > 0.0) || !(wo[2] > 0.0))
                    continue;
                if ((rc = ctd__brdf_plan_eval_lobes(plan, wi, wo, CTD_LOBE_SPECULAR, rho)) != CTD_OK)
                    return rc;
                /* D cos theta_m = N/beta^2 e^-x / cos^3 theta_m, cos theta_m = il */
                dch = exp(m->ln_norm - x) / (il * il * il);
                wt = q->wr[a] * q->wa[b] * (pm / PI) * 4.0 * wo[2] * cd / dch;
                for (j = 0; j < nw; j++)
                    out[j] += wt * rho[j];
            }
        }
    }
    if (m->diffr) {
        /* E[rho / p(g)] under the diffraction proposal: azimuth psi (from
         * wi_xy, over [0, pi] by symmetry), then |g| from the power law
         * truncated at the disc's edge in that azimuth (so every node is in
         * the hemisphere) */
        double k2 = k * k;
        for (b = 0; b < QA; b++) {
            double psi = PI * q->xa[b], ex = cos(psi), ey = sin(psi);
            double F = diffr_mass(m, k, ex * si, si);
            if (!(F > 0.0))
                continue;
            for (a = 0; a < QR; a++) {
                double v = q->xr[a] * F, R = sqrt(expm1(-log1p(-v) / m->ce)) / k, wo[3], o2, pg, wt;
                pg = m->ce / PI * k2 * exp(-(m->ce + 1.0) * log1p(k2 * R * R)) / F;
                wo[0] = R * ex - si;
                wo[1] = R * ey;
                o2 = wo[0] * wo[0] + wo[1] * wo[1];
                if (!(o2 < 1.0) || !(pg > 0.0))
                    continue;
                wo[2] = sqrt(1.0 - o2);
                if ((rc = ctd__brdf_plan_eval_lobes(plan, wi, wo, CTD_LOBE_DIFFRACTION, rho)) !=
                    CTD_OK)
                    return rc;
                wt = q->wr[a] * q->wa[b] / pg;
                for (j = 0; j < nw; j++)
                    out[nw + j] += wt * rho[j];
            }
        }
    }
    if (m->diffuse) {
        /* 2 pi integral of rho(c, mu) mu dmu */
        for (a = 0; a < QF; a++) {
            double mu = q->xf[a], wo[3], wt;
            wo[0] = sqrt((1.0 - mu) * (1.0 + mu));
            wo[1] = 0.0;
            wo[2] = mu;
            if ((rc = ctd__brdf_plan_eval_lobes(plan, wi, wo, CTD_LOBE_DIFFUSE, rho)) != CTD_OK)
                return rc;
            wt = 2.0 * PI * q->wf[a] * mu;
            for (j = 0; j < nw; j++)
                out[2 * nw + j] += wt * rho[j];
        }
    }
    for (j = 0; j < 3 * nw; j++)
        out[j] = fin_pos(out[j]);
    return CTD_OK;
}

static void sampler_free(ctd__sampler *smp)
{
    if (smp != NULL) {
        free(smp->alb);
        free(smp);
    }
}

static int sampler_build(const ctd_brdf_plan *plan, ctd__sampler **out)
{
    ctd__plan_info in;
    ctd__sampler *m;
    double *rho;
    rules qr;
    size_t nw, j;
    int i, rc = CTD_OK;

    *out = NULL;
    ctd__brdf_plan_info(plan, &in);
    nw = in.nw;
    m = calloc(1, sizeof *m);
    if (m == NULL)
        return CTD_E_NOMEM;
    m->alb = calloc(NC * 3 * nw + nw, sizeof(double));
    if (m->alb == NULL) {
        free(m);
        return CTD_E_NOMEM;
    }
    rho = m->alb + NC * 3 * nw;
    m->nw = nw;
    m->beta = in.beta;
    m->p = in.p;
    m->inv2p = 0.5 / in.p;
    m->p1 = in.p == 1.0;
    m->ce = 0.5 * (in.c - 1.0);
    m->ln_norm = in.ln_norm;
    m->spec = in.spec;
    m->diffr = in.diffr;
    m->diffuse = in.diffuse || (!in.spec && !in.diffr);
    if (m->spec) {
        m->eplus = exp(lgamma(1.5 / in.p) - lgamma(1.0 / in.p)) / PI;
        icdf_build(&m->gam1, 1.0 / in.p);
        icdf_build(&m->gam3, 1.5 / in.p);
    }
    gauss01(QR, qr.xr, qr.wr);
    gauss01(QA, qr.xa, qr.wa);
    gauss01(QF, qr.xf, qr.wf);
    for (i = 0; i < NC; i++) {
        double s = (double)i / (NC - 1), c = s * s, cc = c > 1e-4 ? c : 1e-4, k = 1.0;
        double A[3] = {0.0, 0.0, 0.0}, tot, *r = m->row[i], *al = m->alb + (size_t)i * 3 * nw;
        int q, nact = m->spec + m->diffr + m->diffuse;
        if (m->diffr) {
            double lk = 0.0;
            for (j = 0; j < nw; j++) {
                double B = ctd__brdf_plan_b_lambda(plan, j), up = ctd__brdf_plan_uprime(plan, B * cc);
                if (!(up >= 0.0))
                    up = B * cc; /* no conv table: the flat large scale's uprime = u */
                /* k = uprime / cos theta_d, at most b/lambda (uprime <= u; a u
                 * below the table's range must not make the proposal a spike) */
                up = up < B * cc ? up / cc : B;
                lk += log(up > 1e-3 ? up : 1e-3);
            }
            k = exp(lk / (double)nw);
        }
        r[R_K] = k;
        r[R_GAMMA] = m->diffr ? 1.0 - c : 0.0;
        r[R_ALPHA] = m->spec ? ctd__brdf_plan_g1(plan, c, sqrt((1.0 - c) * (1.0 + c))) : 1.0;
        /* node 0 (grazing incidence) at cos theta_i = 1e-6: the albedos'
         * limits there are not 0 (the specular lobe's tends to a constant) */
        if ((rc = albedo_node(plan, m, c > 1e-6 ? c : 1e-6, k, &qr, al, rho)) != CTD_OK)
            break;
        for (q = 0; q < 3; q++)
            for (j = 0; j < nw; j++)
                A[q] += al[(size_t)q * nw + j] / (double)nw;
        tot = A[0] + A[1] + A[2];
        if (!(tot > 0.0)) {
            A[0] = m->spec;
            A[1] = m->diffr;
            A[2] = m->diffuse;
            tot = nact;
        }
        /* shares with a floor: (A_k + PFLOOR tot) / (tot (1 + n PFLOOR)) */
        r[R_PS] = m->spec ? (A[0] + PFLOOR * tot) / (tot * (1.0 + nact * PFLOOR)) : 0.0;
        r[R_PD] = m->diffr ? (A[1] + PFLOOR * tot) / (tot * (1.0 + nact * PFLOOR)) : 0.0;
        if (!m->diffuse) {
            /* no rounding leak to a lobe that is not there */
            if (m->diffr)
                r[R_PD] = 1.0 - r[R_PS];
            else
                r[R_PS] = 1.0;
        }
    }
    if (rc != CTD_OK) {
        sampler_free(m);
        return rc;
    }
    *out = m;
    return CTD_OK;
}

/* The public plan constructor: the plan of brdf.c, and with
 * CTD_PLAN_SAMPLING its sampling and albedo tables, attached with their
 * destructor (ctd_brdf_plan_free, in brdf.c, calls it). */
int ctd_brdf_plan_create(ctd_brdf_plan **out, const ctd_brdf_tables *tables,
                         const ctd_material *m, size_t n_wavelengths,
                         const double *wavelengths_um, unsigned lobes)
{
    ctd__sampler *smp = NULL;
    int rc = ctd__brdf_plan_make(out, tables, m, n_wavelengths, wavelengths_um,
                                 lobes & ~CTD_PLAN_SAMPLING);
    if (rc != CTD_OK || !(lobes & CTD_PLAN_SAMPLING))
        return rc;
    if ((rc = sampler_build(*out, &smp)) != CTD_OK) {
        ctd_brdf_plan_free(*out);
        *out = NULL;
        return rc;
    }
    ctd__brdf_plan_attach(*out, smp, sampler_free);
    return CTD_OK;
}

/* ---- the public functions ----------------------------------------------------- */

/* Unit copy of a direction: 0 for NaN, infinite or zero vectors. */
static int unit_dir(const double *v, double *u)
{
    double mx, l, n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    int k;
    double e = n2 - 1.0;
    if (fabs(e) < 4e-6) {
        /* unit to 4e-6 (the common case, float32-rounded unit vectors
         * included): 1/|v| = 1 - e/2 + 3e^2/8, the rest (5/16 |e|^3 < 2e-17)
         * below half an ulp */
        l = 1.0 - e * (0.5 - 0.375 * e);
        for (k = 0; k < 3; k++)
            u[k] = v[k] * l;
        return 1;
    }
    if (!(isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2])))
        return 0;
    mx = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
    if (!(mx > 0.0))
        return 0;
    for (k = 0; k < 3; k++)
        u[k] = v[k] / mx;
    l = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (k = 0; k < 3; k++)
        u[k] /= l;
    return 1;
}

static int bad_u(const double *u)
{
    return !(u[0] >= 0.0 && u[0] < 1.0 && u[1] >= 0.0 && u[1] < 1.0 && u[2] >= 0.0 &&
             u[2] < 1.0);
}

/* The mixture's state at a unit wi above the horizon. */
typedef struct at_wi {
    frame f;
    double r[R_N], k;
} at_wi;

static void at_wi_of(const ctd__sampler *m, const double *wi, at_wi *w)
{
    frame_of(m, wi, &w->f);
    row_at(m, wi[2], w->r);
    w->k = w->r[R_PD] > 0.0 ? w->r[R_K] : 1.0;
}

int ctd_brdf_plan_sample(const ctd_brdf_plan *plan, const double wi[3], const double u[3],
                         double wo[3], double *pdf, double *weight, unsigned *lobe)
{
    const ctd__sampler *m = ctd__brdf_plan_sampler(plan);
    double a[3], pd, q_own, ipd;
    at_wi w;
    size_t j, nw;
    unsigned lb;
    int rc, own;
    if (wo != NULL)
        wo[0] = wo[1] = wo[2] = 0.0;
    if (pdf != NULL)
        *pdf = 0.0;
    if (lobe != NULL)
        *lobe = 0;
    nw = ctd_brdf_plan_wavelengths(plan);
    if (weight != NULL)
        for (j = 0; j < nw; j++)
            weight[j] = 0.0;
    if (m == NULL || wo == NULL || pdf == NULL || weight == NULL)
        return CTD_E_INVAL;
    if (wi == NULL || u == NULL || !unit_dir(wi, a) || bad_u(u))
        return CTD_E_INVAL;
    if (!(a[2] > 0.0))
        return CTD_E_DOMAIN;
    at_wi_of(m, a, &w);
    lb = draw(m, &w.f, w.r, w.k, a, u, wo, &own, &q_own);
    if (lobe != NULL)
        *lobe = lb;
    if (!(wo[2] > 0.0) || !unit_dir(wo, wo) || !(wo[2] > 0.0)) {
        wo[0] = wo[1] = wo[2] = 0.0;
        return CTD_OK; /* the proposal's mass below the horizon */
    }
    /* the drawn component's density from the draw's own variables, the
     * others from wo (unit to rounding, normalised as ctd_brdf_plan_pdf
     * would): ctd_brdf_plan_pdf's value to ~1e-15 */
    pd = pdf_mix(m, &w.f, w.r, w.k, a, wo, own, q_own);
    if (!(pd > 0.0))
        return CTD_OK;
    if ((rc = ctd_brdf_plan_eval(plan, a, wo, weight, NULL)) != CTD_OK) {
        for (j = 0; j < nw; j++)
            weight[j] = 0.0;
        return rc;
    }
    ipd = wo[2] / pd;
    for (j = 0; j < nw; j++)
        weight[j] = fin_pos(weight[j] * ipd);
    *pdf = pd;
    return CTD_OK;
}

int ctd_brdf_plan_pdf(const ctd_brdf_plan *plan, const double wi[3], const double wo[3],
                      double *pdf)
{
    const ctd__sampler *m = ctd__brdf_plan_sampler(plan);
    double a[3], b[3];
    at_wi w;
    if (pdf == NULL)
        return CTD_E_INVAL;
    *pdf = 0.0;
    if (m == NULL || wi == NULL || wo == NULL || !unit_dir(wi, a) || !unit_dir(wo, b))
        return CTD_E_INVAL;
    if (!(a[2] > 0.0) || !(b[2] > 0.0))
        return CTD_E_DOMAIN;
    at_wi_of(m, a, &w);
    *pdf = pdf_mix(m, &w.f, w.r, w.k, a, b, C_NONE, 0.0);
    return CTD_OK;
}

int ctd_brdf_plan_albedo(const ctd_brdf_plan *plan, double cos_theta_i, unsigned lobes,
                         double *out)
{
    const ctd__sampler *m = ctd__brdf_plan_sampler(plan);
    double g, wt[4];
    size_t j, nw;
    int i0, e, q;
    if (out == NULL)
        return CTD_E_INVAL;
    nw = ctd_brdf_plan_wavelengths(plan);
    for (j = 0; j < nw; j++)
        out[j] = 0.0;
    if (m == NULL)
        return CTD_E_INVAL;
    if ((lobes & ~CTD_LOBE_ALL) != 0 || !(cos_theta_i >= -1.0 && cos_theta_i <= 1.0))
        return CTD_E_INVAL;
    if (!(cos_theta_i > 0.0))
        return CTD_E_DOMAIN;
    /* four-node Lagrange in s = sqrt(c) on the uniform nodes */
    g = sqrt(cos_theta_i) * (NC - 1);
    i0 = (int)g - 1;
    if (i0 < 0)
        i0 = 0;
    if (i0 > NC - 4)
        i0 = NC - 4;
    for (e = 0; e < 4; e++) {
        double num = 1.0, den = 1.0;
        int f;
        for (f = 0; f < 4; f++)
            if (f != e) {
                num *= g - (i0 + f);
                den *= (double)(e - f);
            }
        wt[e] = num / den;
    }
    for (q = 0; q < 3; q++) {
        if (!(lobes & (1u << q)))
            continue;
        for (j = 0; j < nw; j++) {
            double v = 0.0;
            for (e = 0; e < 4; e++)
                v += wt[e] * m->alb[((size_t)(i0 + e) * 3 + (size_t)q) * nw + j];
            out[j] += v > 0.0 ? v : 0.0;
        }
    }
    for (j = 0; j < nw; j++)
        out[j] = fin_pos(out[j]);
    return CTD_OK;
}

int ctd_brdf_plan_sample_batch(const ctd_brdf_plan *plan, size_t n, const double *wi,
                               const double *u, double *wo, double *pdf, double *weight,
                               unsigned *lobe)
{
    size_t i, nw = ctd_brdf_plan_wavelengths(plan);
    int rc, first = CTD_OK;
    if (n == 0)
        return CTD_OK;
    if (nw == 0 || wi == NULL || u == NULL || wo == NULL || pdf == NULL || weight == NULL ||
        n > (size_t)-1 / (3 * nw))
        return CTD_E_INVAL;
    for (i = 0; i < n; i++) {
        rc = ctd_brdf_plan_sample(plan, wi + 3 * i, u + 3 * i, wo + 3 * i, pdf + i,
                                  weight + i * nw, lobe != NULL ? lobe + i : NULL);
        if (rc != CTD_OK && first == CTD_OK)
            first = rc;
    }
    return first;
}

int ctd_brdf_plan_pdf_batch(const ctd_brdf_plan *plan, size_t n, const double *wi,
                            const double *wo, double *pdf)
{
    size_t i;
    int rc, first = CTD_OK;
    if (n == 0)
        return CTD_OK;
    if (wi == NULL || wo == NULL || pdf == NULL || n > (size_t)-1 / 3)
        return CTD_E_INVAL;
    for (i = 0; i < n; i++) {
        rc = ctd_brdf_plan_pdf(plan, wi + 3 * i, wo + 3 * i, pdf + i);
        if (rc != CTD_OK && first == CTD_OK)
            first = rc;
    }
    return first;
}

int ctd_brdf_plan_albedo_batch(const ctd_brdf_plan *plan, size_t n, const double *cos_theta_i,
                               unsigned lobes, double *out)
{
    size_t i, nw = ctd_brdf_plan_wavelengths(plan);
    int rc, first = CTD_OK;
    if (n == 0)
        return CTD_OK;
    if (nw == 0 || cos_theta_i == NULL || out == NULL || n > (size_t)-1 / nw)
        return CTD_E_INVAL;
    for (i = 0; i < n; i++) {
        rc = ctd_brdf_plan_albedo(plan, cos_theta_i[i], lobes, out + i * nw);
        if (rc != CTD_OK && first == CTD_OK)
            first = rc;
    }
    return first;
}

/* ---- per-lane sampling and density (ctd_brdf_plan_sample_lanes, _eval_pdf_lanes) -- */

/* Lanes are done in blocks of LB: a block whose lanes are all active is
 * handed to ctd_brdf_plan_eval_lanes in place (its arrays at the block's
 * offset); otherwise its active lanes are gathered into float64 buffers
 * first, so that inactive lanes cost nothing (and are not written). */
#define LB 64

static inline double lane_rd(const void *a, int f32, size_t at)
{
    return f32 ? (double)((const float *)a)[at] : ((const double *)a)[at];
}

static inline void lane_wr(void *a, int f32, size_t at, double v)
{
    if (f32)
        ((float *)a)[at] = (float)v;
    else
        ((double *)a)[at] = v;
}

/* A block of the caller's lanes as a ctd_brdf_lanes of its own. */
typedef struct lane_block {
    ctd_brdf_lanes L;
    size_t m, idx[LB];          /* lanes of the block (caller's indices)   */
    int f32;                    /* the caller's directions are float32     */
    size_t ds;                  /* and their stride                        */
    double wi[3 * LB], wo[3 * LB], prm[8][LB];
    uint32_t mat[LB];
} lane_block;

/* The per-lane parameter arrays of ctd_brdf_lanes, in struct order. */
static const double **lane_param_field(ctd_brdf_lanes *L, int f)
{
    const double **p[8];
    p[0] = &L->beta;
    p[1] = &L->p;
    p[2] = &L->sigma_s;
    p[3] = &L->b;
    p[4] = &L->c;
    p[5] = &L->eta;
    p[6] = &L->k;
    p[7] = &L->albedo;
    return p[f];
}

/* Sets up block B over lanes idx[0 .. m-1] of `lanes` (increasing), with
 * their directions gathered into B->wi (and B->wo when gather_wo) as
 * float64 rows, their parameters, material indices and wavelengths
 * gathered, or, when the block is lanes i0 .. i0+m-1 of a caller's arrays
 * and direct is set, B->L pointing into those arrays. */
static void block_setup(lane_block *B, const ctd_brdf_lanes *lanes, size_t nw, int direct,
                        int gather_wo, double *wl_buf)
{
    const int f32 = lanes->dtype == CTD_F32;
    const size_t ds = lanes->dir_stride ? lanes->dir_stride : 1;
    const size_t ps = lanes->param_stride ? lanes->param_stride : 1;
    const size_t ws = lanes->wl_stride ? lanes->wl_stride : nw;
    const size_t sz = f32 ? sizeof(float) : sizeof(double), m = B->m;
    size_t q, d, j;
    int f;
    B->L = *lanes;
    B->L.n = m;
    B->f32 = f32;
    B->ds = ds;
    if (direct) {
        size_t i0 = B->idx[0];
        for (d = 0; d < 3; d++) {
            B->L.wi[d] = (const char *)lanes->wi[d] + i0 * ds * sz;
            if (lanes->wo[d] != NULL)
                B->L.wo[d] = (const char *)lanes->wo[d] + i0 * ds * sz;
        }
        for (f = 0; f < 8; f++) {
            const double **p = lane_param_field(&B->L, f);
            if (*p != NULL)
                *p += i0 * ps;
        }
        if (lanes->materials != NULL) {
            if (lanes->material != NULL)
                B->L.material = lanes->material + i0;
            else {
                B->L.materials = lanes->materials + i0;
                B->L.n_materials = lanes->n_materials - i0;
            }
        }
        if (lanes->wavelength != NULL)
            B->L.wavelength = lanes->wavelength + i0 * ws;
        return;
    }
    B->L.dtype = CTD_F64;
    B->L.dir_stride = 3;
    for (d = 0; d < 3; d++) {
        B->L.wi[d] = B->wi + d;
        B->L.wo[d] = B->wo + d;
    }
    for (q = 0; q < m; q++) {
        size_t i = B->idx[q];
        for (d = 0; d < 3; d++) {
            B->wi[3 * q + d] = lane_rd(lanes->wi[d], f32, i * ds);
            if (gather_wo)
                B->wo[3 * q + d] = lane_rd(lanes->wo[d], f32, i * ds);
        }
    }
    B->L.param_stride = 1;
    for (f = 0; f < 8; f++) {
        const double **p = lane_param_field(&B->L, f);
        if (*p != NULL) {
            for (q = 0; q < m; q++)
                B->prm[f][q] = (*p)[B->idx[q] * ps];
            *p = B->prm[f];
        }
    }
    if (lanes->materials != NULL) {
        for (q = 0; q < m; q++) {
            size_t k = lanes->material != NULL ? lanes->material[B->idx[q]] : B->idx[q];
            /* an index beyond n_materials stays one (a bad material) */
            B->mat[q] = k < lanes->n_materials ? (uint32_t)k : UINT32_MAX;
        }
        B->L.material = B->mat;
        if (B->L.n_materials > UINT32_MAX)
            B->L.n_materials = UINT32_MAX;
    }
    if (lanes->wavelength != NULL) {
        for (q = 0; q < m; q++)
            for (j = 0; j < nw; j++)
                wl_buf[q * nw + j] = lanes->wavelength[B->idx[q] * ws + j];
        B->L.wavelength = wl_buf;
        B->L.wl_stride = nw;
    }
}

/* The checks both lane functions share: CTD_E_INVAL for a NULL plan or
 * lanes, a wrong size or dtype, a plan without sampling tables, or NULL
 * wi components. */
static int lanes_bad(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes)
{
    size_t nw;
    if (plan == NULL || lanes == NULL || lanes->size != sizeof *lanes)
        return 1;
    nw = ctd_brdf_plan_wavelengths(plan);
    if (ctd__brdf_plan_sampler(plan) == NULL || nw == 0 || nw > 64 ||
        lanes->n > (size_t)-1 / (3 * nw) || (lanes->dtype != CTD_F32 && lanes->dtype != CTD_F64))
        return 1;
    if (lanes->wi[0] == NULL || lanes->wi[1] == NULL || lanes->wi[2] == NULL)
        return 1;
    if (lanes->materials != NULL && lanes->material == NULL && lanes->n_materials < lanes->n)
        return 1;
    return 0;
}

/* Whether any lane has a material field or wavelengths of its own (else
 * every lane is the plan's material: ctd__brdf_plan_eval_units). */
static int lanes_vary(const ctd_brdf_lanes *L)
{
    return L->materials != NULL || L->wavelength != NULL || L->beta != NULL || L->p != NULL ||
           L->sigma_s != NULL || L->b != NULL || L->c != NULL || L->eta != NULL ||
           L->k != NULL || L->albedo != NULL;
}

/* The next block of lanes from lane *next on: its active lanes (all when
 * active is NULL) in B->idx[0 .. B->m - 1]; returns whether every lane of
 * the block is active (so that the caller's arrays can be read in place). */
static int block_next(lane_block *B, size_t n, const unsigned char *active, size_t *next)
{
    size_t i0 = *next, e = n - i0 > LB ? i0 + LB : n, i, m = 0;
    for (i = i0; i < e; i++)
        if (active == NULL || active[i])
            B->idx[m++] = i;
    B->m = m;
    *next = e;
    return m == e - i0;
}

/* The outputs of a call refused with CTD_E_INVAL, zeroed where they can
 * be (status CTD_E_INVAL): rows (n x nw), pdf, status, and for sampling wo
 * (lanes' dtype) and lobe; all may be NULL. */
static void lanes_fail(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes, double *rows,
                       double *pdf, int *status, void *const wo[3], unsigned *lobe)
{
    size_t nw, q, j, d, ds;
    if (plan == NULL || lanes == NULL || lanes->size != sizeof *lanes ||
        (nw = ctd_brdf_plan_wavelengths(plan)) == 0 || lanes->n > (size_t)-1 / (3 * nw))
        return;
    ds = lanes->dir_stride ? lanes->dir_stride : 1;
    for (q = 0; q < lanes->n; q++) {
        for (j = 0; rows != NULL && j < nw; j++)
            rows[q * nw + j] = 0.0;
        for (d = 0; wo != NULL && d < 3; d++)
            if (wo[d] != NULL && (lanes->dtype == CTD_F32 || lanes->dtype == CTD_F64))
                lane_wr(wo[d], lanes->dtype == CTD_F32, q * ds, 0.0);
        if (pdf != NULL)
            pdf[q] = 0.0;
        if (lobe != NULL)
            lobe[q] = 0;
        if (status != NULL)
            status[q] = CTD_E_INVAL;
    }
}

int ctd_brdf_plan_eval_pdf_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes,
                                 const unsigned char *active, double *out, double *pdf,
                                 int *status)
{
    const ctd__sampler *smp;
    lane_block B;
    double obuf[LB * 64], wlb[LB * 64], ua[3 * LB], ub[3 * LB], ra[3 * LB], rb[3 * LB];
    int sbuf[LB], first = CTD_OK, varies;
    size_t nw, next = 0, q, j, d;

    if (lanes_bad(plan, lanes) || out == NULL || lanes->wo[0] == NULL ||
        lanes->wo[1] == NULL || lanes->wo[2] == NULL) {
        lanes_fail(plan, lanes, out, pdf, status, NULL, NULL);
        return CTD_E_INVAL;
    }
    smp = ctd__brdf_plan_sampler(plan);
    nw = ctd_brdf_plan_wavelengths(plan);
    varies = lanes_vary(lanes);
    while (next < lanes->n) {
        size_t i0 = next;
        int direct = block_next(&B, lanes->n, active, &next), rc;
        double *o;
        if (B.m == 0)
            continue;
        block_setup(&B, lanes, nw, direct, 1, wlb);
        /* the directions as float64 rows (rho's, for lanes of the plan's
         * own material: ctd__brdf_plan_eval_units) and their unit copies
         * (the pdf's); a lane without a unit copy is CTD_LANE_BAD_DIRECTION,
         * as ctd_brdf_plan_eval_lanes reports it */
        for (q = 0; q < B.m; q++) {
            size_t i = B.idx[q];
            double *vi = ra + 3 * q, *vo = rb + 3 * q;
            for (d = 0; d < 3; d++) {
                vi[d] = direct ? lane_rd(lanes->wi[d], B.f32, i * B.ds) : B.wi[3 * q + d];
                vo[d] = direct ? lane_rd(lanes->wo[d], B.f32, i * B.ds) : B.wo[3 * q + d];
            }
            sbuf[q] = unit_dir(vi, ua + 3 * q) && unit_dir(vo, ub + 3 * q)
                          ? CTD_OK
                          : CTD_LANE_BAD_DIRECTION;
            if (sbuf[q] != CTD_OK)
                for (d = 0; d < 3; d++) {
                    ua[3 * q + d] = ub[3 * q + d] = 0.0;
                    /* a stand-in pair, evaluated and zeroed */
                    vi[d] = vo[d] = d == 2 ? 1.0 : 0.0;
                }
        }
        if (varies) {
            o = direct ? out + i0 * nw : obuf;
            ctd_brdf_plan_eval_lanes(plan, &B.L, o, sbuf, NULL);
        } else {
            int st[LB];
            o = obuf;
            ctd__brdf_plan_eval_units(plan, B.m, ra, rb, obuf, st);
            for (q = 0; q < B.m; q++) {
                if (sbuf[q] == CTD_OK)
                    sbuf[q] = st[q];
                else
                    for (j = 0; j < nw; j++)
                        obuf[q * nw + j] = 0.0;
                if (sbuf[q] != CTD_OK)
                    ua[3 * q + 2] = ub[3 * q + 2] = 0.0;
            }
            direct = 0;
        }
        for (q = 0; q < B.m; q++) {
            size_t i = B.idx[q];
            const double *a = ua + 3 * q, *b = ub + 3 * q;
            rc = sbuf[q];
            if (rc != CTD_OK && first == CTD_OK)
                first = rc;
            if (!direct)
                for (j = 0; j < nw; j++)
                    out[i * nw + j] = o[q * nw + j];
            if (status != NULL)
                status[i] = rc;
            if (pdf != NULL) {
                double pd = 0.0;
                at_wi w;
                if (rc == CTD_OK && a[2] > 0.0 && b[2] > 0.0) {
                    at_wi_of(smp, a, &w);
                    pd = pdf_mix(smp, &w.f, w.r, w.k, a, b, C_NONE, 0.0);
                }
                pdf[i] = pd;
            }
        }
    }
    return first;
}

int ctd_brdf_plan_sample_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes,
                               const unsigned char *active, const void *const u[3],
                               void *const wo[3], double *pdf, double *weight, unsigned *lobe,
                               int *status)
{
    const ctd__sampler *smp;
    lane_block B;
    double obuf[LB * 64], wlb[LB * 64], pds[LB], ua[3 * LB];
    int sbuf[LB], own_st[LB], first = CTD_OK, varies;
    unsigned lbs[LB];
    size_t nw, next = 0, q, j, d;

    if (lanes_bad(plan, lanes) || u == NULL || wo == NULL || pdf == NULL || u[0] == NULL ||
        u[1] == NULL || u[2] == NULL || wo[0] == NULL || wo[1] == NULL || wo[2] == NULL) {
        lanes_fail(plan, lanes, weight, pdf, status, wo, lobe);
        return CTD_E_INVAL;
    }
    smp = ctd__brdf_plan_sampler(plan);
    nw = ctd_brdf_plan_wavelengths(plan);
    varies = lanes_vary(lanes);
    while (next < lanes->n) {
        size_t i;
        block_next(&B, lanes->n, active, &next);
        if (B.m == 0)
            continue;
        block_setup(&B, lanes, nw, 0, 0, wlb);
        /* the draws, from the plan's proposal */
        for (q = 0; q < B.m; q++) {
            double a[3], uu[3], *o = B.wo + 3 * q, q_own;
            at_wi w;
            int own;
            i = B.idx[q];
            for (d = 0; d < 3; d++)
                uu[d] = lane_rd(u[d], B.f32, i * B.ds);
            pds[q] = 0.0;
            lbs[q] = 0;
            o[0] = o[1] = 0.0;
            o[2] = 1.0; /* evaluated, not used, when nothing is drawn */
            /* rho's wi: the lane's, where something was drawn; else below
             * the horizon (rho = 0 at once) */
            ua[3 * q] = ua[3 * q + 1] = 0.0;
            ua[3 * q + 2] = -1.0;
            own_st[q] = CTD_OK;
            if (!unit_dir(B.wi + 3 * q, a) || bad_u(uu)) {
                own_st[q] = CTD_E_INVAL;
                continue;
            }
            if (!(a[2] > 0.0))
                continue; /* wi at or below the horizon: nothing drawn */
            at_wi_of(smp, a, &w);
            lbs[q] = draw(smp, &w.f, w.r, w.k, a, uu, o, &own, &q_own);
            if (!(o[2] > 0.0) || !unit_dir(o, o) || !(o[2] > 0.0)) {
                o[0] = o[1] = 0.0;
                o[2] = 1.0;
                continue; /* the proposal's mass below the horizon */
            }
            pds[q] = pdf_mix(smp, &w.f, w.r, w.k, a, o, own, q_own);
            for (d = 0; d < 3; d++)
                ua[3 * q + d] = B.wi[3 * q + d];
        }
        /* rho of each lane's own material at the drawn directions (without
         * weights, only the lanes' own materials' statuses: rho is not
         * needed, and a material is checked before anything is evaluated) */
        if (varies)
            ctd_brdf_plan_eval_lanes(plan, &B.L, obuf, sbuf, NULL);
        else if (weight != NULL)
            ctd__brdf_plan_eval_units(plan, B.m, ua, B.wo, obuf, sbuf);
        else
            for (q = 0; q < B.m; q++)
                sbuf[q] = CTD_OK;
        for (q = 0; q < B.m; q++) {
            double pd = pds[q], ipd, *o = B.wo + 3 * q;
            int st = own_st[q] != CTD_OK ? own_st[q] : sbuf[q];
            i = B.idx[q];
            if (st != CTD_OK || !(pd > 0.0)) {
                for (d = 0; d < 3; d++)
                    lane_wr(wo[d], B.f32, i * B.ds, 0.0);
                for (j = 0; weight != NULL && j < nw; j++)
                    weight[i * nw + j] = 0.0;
                pdf[i] = 0.0;
                if (st != CTD_OK && first == CTD_OK)
                    first = st;
            } else {
                ipd = o[2] / pd;
                for (d = 0; d < 3; d++)
                    lane_wr(wo[d], B.f32, i * B.ds, o[d]);
                for (j = 0; weight != NULL && j < nw; j++)
                    weight[i * nw + j] = fin_pos(obuf[q * nw + j] * ipd);
                pdf[i] = pd;
            }
            if (lobe != NULL)
                lobe[i] = st == CTD_OK ? lbs[q] : 0;
            if (status != NULL)
                status[i] = st;
        }
    }
    return first;
}
