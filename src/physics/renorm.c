/*
 * renorm.c - table "renorm": T = sigma_rel^2 / sigma_s^2 of the
 * K-correlation (ABC) spectrum: its direct evaluator ctd_sigma_rel2
 * (PHYSICS.md section 3).  The table's generator is src/generators/gen_renorm.c.
 *
 * With B = b/lambda, s = sin theta and k = (c-1)/2, T is the share of the
 * spectrum's mass on the unit disc of frequencies centred at (s, 0):
 *     T = (1/pi) int_0^pi f(R(phi)) dphi,   f(R) = 1 - (1 + B^2 R^2)^(-k),
 *     R(phi) = s cos(phi) + sqrt(1 - s^2 sin^2 phi),
 * the distance from the origin to the disc's edge along the ray at angle
 * phi.  f is evaluated as -expm1(-k log1p(B^2 R^2)), which keeps full
 * relative accuracy for small B R and for c near 1.
 *
 * Two facts shape the quadrature.  With d = sqrt(1 - s^2), the rays at phi
 * and pi - phi have R+ R- = d^2, where R+ = s|cos phi| + sqrt(d^2 + s^2
 * cos^2 phi) (the far side, no cancellation) and R- = d^2 / R+; so every
 * node gives two integrand values for one square root.  And the integrand,
 * continued to complex phi, is analytic except for the branch points of the
 * square root at phi = pi/2 +- i a, a = acosh(1/s) (the branch cuts of f
 * never come closer: they start at |Im phi| = asinh((1/B + B d^2)/(2s)) >= a,
 * with equality only when B d >= 1).  Hence:
 *  - for a >= A_SWITCH (s <= ~0.89) the periodic midpoint rule in phi, whose
 *    error decays like exp(-N a) with N points per period 2 pi;
 *  - for a < A_SWITCH (s -> 1, where a ~ sqrt(2(1-s)) -> 0 and the
 *    integrand grows a kink at phi = pi/2) the substitution
 *        phi = pi/2 - xi,  xi = a sinh(u),  u in [0, U],  U = asinh(pi/(2a)),
 *    which moves the singularities to u = +-i pi/2 whatever a is, followed
 *    by composite Gauss-Legendre in u (the panel count grows like ln(1/a)).
 *    Near the kink R+ ~ d e^u: the substitution is ray length on a log
 *    scale, which is also what resolves the transition of f at R ~ 1/B.
 *  - at s = 1 (d = 0) the back half vanishes, R = 2 sin(xi), and the nearest
 *    singularity is f's branch point at xi = i asinh(1/(2B)), used as a.
 *  - at s = 0 the closed form T = 1 - (1 + B^2)^(-k) (R = 1 everywhere);
 *    for (c+1) B^2 <= 1e-8 the series T = k B^2 [1 - (c+1)/2 B^2 (s^2 + 1/2)].
 * Point counts come from the a priori geometric convergence rates above
 * with a safety margin, checked against an independent reference in
 * tests/python/test_renorm_reference.py and against refined runs of this
 * code in tests/test_renorm.c.
 */
#include "physics/renorm.h"
#include "numerics/quad.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* ------------------------------------------------------------------ */
/* Gauss-Legendre rules on [-1, 1], built once                        */
/* ------------------------------------------------------------------ */

#define GL_NRULES 6
#define GL_MAXN 32
static const int gl_n[GL_NRULES] = {6, 8, 12, 16, 24, 32};
static double gl_x[GL_NRULES][GL_MAXN], gl_w[GL_NRULES][GL_MAXN];
static int gl_status = CTD_E_NOCONV;
static pthread_once_t gl_once = PTHREAD_ONCE_INIT;

static void gl_init(void)
{
    int r, rc = CTD_OK;
    for (r = 0; r < GL_NRULES && rc == CTD_OK; r++)
        rc = ctd__gauss_legendre((size_t)gl_n[r], gl_x[r], gl_w[r]);
    gl_status = rc;
}

/* ------------------------------------------------------------------ */
/* Direct evaluation                                                   */
/* ------------------------------------------------------------------ */

/* f(R) = 1 - (1 + (B R)^2)^(-k). */
static double f_ray(double br, double k)
{
    return -expm1(-k * log1p(br * br));
}

typedef struct sr_problem {
    double s, b, k, d2; /* sin theta, b/lambda, (c-1)/2, 1 - s^2 */
} sr_problem;

/* f(R+) + f(R-) for the pair of rays whose far-side length projects
 * q = s |cos phi| (= s sin xi) on the x axis. */
static double f_pair(const sr_problem *p, double q)
{
    double rp = q + sqrt(p->d2 + q * q);
    double rm = p->d2 / rp;
    return f_ray(p->b * rp, p->k) + f_ray(p->b * rm, p->k);
}

/* The exponent budget: log(1/tol) plus a margin for the constant of the
 * error bound.  Large k makes f steeper near its branch points, which the
 * margin in the number of points absorbs (calibrated, see the tests). */
static double budget(double tol, double k)
{
    return -log(tol) + 3.0 + 0.5 * log1p(k);
}

/* Periodic midpoint rule with 4m points per period (m pairs on [0, pi/2]). */
static double sr_midpoint(const sr_problem *p, double a, double tol)
{
    double K = budget(tol, p->k), sum = 0.0, h;
    int m = (int)ceil(K / (4.0 * a)), j;
    if (m < 2)
        m = 2;
    h = PI / (2.0 * (double)m);
    for (j = 0; j < m; j++)
        sum += f_pair(p, p->s * cos(((double)j + 0.5) * h));
    return sum / (2.0 * (double)m);
}

/* Bound on the work for arguments far outside B in [0.01, 1e4], c <= 200. */
#define MAX_PANELS 2000.0

/* sinh-mapped composite Gauss-Legendre on u in [0, U] (see the header). */
static double sr_sinh_gl(const sr_problem *p, double a, double tol)
{
    /* Half-width of the strip around the real u axis in which the
     * integrand stays bounded: pi/2 (the singularities) for small k; for
     * large k, (1 + y)^(-k) with y = (B R)^2 ~ e^(2u) stays below 1 in
     * modulus only while |arg y| <= pi/2, i.e. |Im u| <= pi/4.  In between,
     * |1 + y|^(-k) <= sin(2 b)^(-k) stays below ~1.5 with this choice. */
    double bstrip = 0.25 * PI * (1.0 + 1.0 / (1.0 + p->k));
    /* Inside the ellipse the integrand reaches O(1) near f's branch points
     * while T itself may be as small as ~ k B^2: the rule's relative error
     * carries the factor 1/T, estimated by T(s = 0) = f(B) (within ~2). */
    double t0 = f_ray(p->b, p->k);
    double K = budget(tol, p->k) + (t0 < 1.0 ? -log(t0) : 0.0);
    double U = asinh(0.5 * PI / a);
    double best_cost = HUGE_VAL, sum = 0.0, hp;
    int r, rbest = GL_NRULES - 1, panels = 1, q, j;

    /* At s = 1, B R = 2 B sin(a sinh u) ~ sinh(u) near u = 0, where
     * |1 + (B R)^2| = cos(b)^2 on Im u = b: keep cos(b)^(-2k) <= e. */
    if (p->d2 == 0.0) {
        double bk = acos(exp(-0.5 / p->k));
        if (bk < bstrip)
            bstrip = bk;
        K += 1.0;
    }

    /* An n-point rule on a panel of half-length L integrates a function
     * analytic inside the Bernstein ellipse through +-i bstrip (relative to
     * the panel centre) with error ~ rho^(-2n), rho = e^t, sinh t = bstrip/L.
     * Pick the rule and panel count with the fewest evaluations. */
    for (r = 0; r < GL_NRULES; r++) {
        double t = K / (2.0 * (double)gl_n[r]);
        double lmax = bstrip / sinh(t);
        double np = ceil(U / (2.0 * lmax));
        double cost;
        if (np < 1.0)
            np = 1.0;
        if (np > MAX_PANELS)
            np = MAX_PANELS; /* only far outside the documented domain */
        cost = np * (double)gl_n[r];
        if (cost < best_cost) {
            best_cost = cost;
            rbest = r;
            panels = (int)np;
        }
    }
    hp = U / (double)panels; /* panel length */
    for (q = 0; q < panels; q++) {
        double mid = ((double)q + 0.5) * hp, half = 0.5 * hp, ps = 0.0;
        for (j = 0; j < gl_n[rbest]; j++) {
            double u = mid + half * gl_x[rbest][j];
            double eu = exp(u), sh = 0.5 * (eu - 1.0 / eu), ch = 0.5 * (eu + 1.0 / eu);
            double xi = a * sh;
            ps += gl_w[rbest][j] * ch * f_pair(p, p->s * sin(xi));
        }
        sum += half * ps;
    }
    return a * sum / PI;
}

int ctd_sigma_rel2(double sin_theta, double b_over_lambda, double c,
                   double tol, double *out)
{
    sr_problem p;
    double s = sin_theta, a, v;

    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (isnan(s) || isnan(b_over_lambda) || isnan(c) || isnan(tol))
        return CTD_E_INVAL;
    if (!(s >= 0.0 && s <= 1.0) || !(b_over_lambda > 0.0) || !(c > 1.0) ||
        !isfinite(b_over_lambda) || !isfinite(c))
        return CTD_E_DOMAIN;
    if (!(tol >= 0.0) || tol >= 1.0)
        return CTD_E_INVAL;
    if (tol == 0.0)
        tol = 1e-12;
    if (tol < 1e-15)
        tol = 1e-15;
    p.s = s;
    p.b = b_over_lambda;
    p.k = 0.5 * (c - 1.0);
    p.d2 = (1.0 - s) * (1.0 + s);

    if (s == 0.0) {
        v = f_ray(p.b, p.k);
    } else if ((c + 1.0) * p.b * p.b <= 1e-8) {
        /* Tiny B: expanding (1 + x)^(-(c+1)/2) in the disc integral gives
         * T = k B^2 [1 - (c+1)/2 B^2 (s^2 + 1/2) + O(((c+1) B^2)^2)], the
         * neglected term below 1e-16 relative here. */
        v = p.k * p.b * p.b * (1.0 - 0.5 * (c + 1.0) * p.b * p.b * (s * s + 0.5));
    } else {
        if (s < 1.0) {
            /* a = acosh(1/s) = ln((1 + d)/s), written to keep s -> 1 exact. */
            a = log1p((1.0 - s + sqrt(p.d2)) / s);
        } else {
            a = asinh(0.5 / p.b);
        }
        /* At s = 1 the integrand has a kink at phi = pi/2: never midpoint. */
        if (a >= A_SWITCH && s < 1.0) {
            v = sr_midpoint(&p, a, tol);
        } else {
            pthread_once(&gl_once, gl_init);
            if (gl_status != CTD_OK)
                return CTD_E_NOCONV;
            v = sr_sinh_gl(&p, a, tol);
        }
    }
    if (!isfinite(v))
        return CTD_E_NOCONV;
    /* T is a mean of values in [0, 1]; rounding may not push it outside. */
    if (v < 0.0)
        v = 0.0;
    if (v > 1.0)
        v = 1.0;
    *out = v;
    return CTD_OK;
}

