/*
 * quad.c - libctd's numerical quadrature: fixed Gauss-Legendre rules,
 * adaptive Gauss-Kronrod and the double-exponential (tanh-sinh, exp-sinh)
 * rules declared in quad.h.
 *
 * Gauss-Legendre: the nodes are the zeros of P_n.  Each is found by Newton's
 * method on the three-term recurrence
 *     (k+1) P_{k+1}(x) = (2k+1) x P_k(x) - k P_{k-1}(x),
 *     P_n'(x) = n (x P_n(x) - P_{n-1}(x)) / (x^2 - 1),
 * started from Tricomi's approximation
 *     x_k ~ (1 - (n-1)/(8 n^3)) cos(pi (4k - 1) / (4n + 2)),
 * and the weights are w_k = 2 / ((1 - x_k^2) P_n'(x_k)^2).  Symmetry gives
 * the negative half exactly.  Near x = +-1 the Newton step is taken in
 * theta (x = cos theta) so that 1 - x^2 = sin^2 theta keeps full relative
 * precision for the weights of large n.  Cost O(n^2); n = 10^4 ~0.3 s.
 *
 * Gauss-Kronrod: the classical 15-point Kronrod extension of the 7-point
 * Gauss rule (QUADPACK's qk15 constants) with QUADPACK's error estimate,
 * globally adaptive: the interval with the largest estimate is bisected.
 *
 * Double exponential: with v = pi/2 sinh(u),
 *     tanh-sinh  x = c + m tanh(v),  dx = m (pi/2) cosh(u) / cosh(v)^2 du
 *     exp-sinh   x = a + s exp(v),   dx = s exp(v) (pi/2) cosh(u) du
 * and the trapezoidal rule in u, whose error decays like exp(-c/h) for
 * integrands analytic in a strip; each level halves h and adds only the
 * new (odd) nodes.  The distance to the endpoint is formed from the
 * transformation (m * 2 / (exp(2v) + 1) for tanh-sinh), never as x - a.
 */
#include "numerics/quad.h"

#include <float.h>
#include <math.h>
#include <pthread.h>

#define CTD_PI 3.14159265358979323846

/* ---- Gauss-Legendre --------------------------------------------------- */

/* P_n(z) and P_{n-1}(z) by the recurrence. */
static void legendre_pair(size_t n, double z, double *pn, double *pn1)
{
    double p0 = 1.0, p1 = z;
    size_t j;
    if (n == 0) {
        *pn = 1.0;
        *pn1 = 0.0;
        return;
    }
    for (j = 1; j < n; j++) {
        double p2 = ((2.0 * (double)j + 1.0) * z * p1 - (double)j * p0) / ((double)j + 1.0);
        p0 = p1;
        p1 = p2;
    }
    *pn = p1;
    *pn1 = p0;
}

int ctd__gauss_legendre(size_t n, double *x, double *w)
{
    size_t k, m;
    double dn = (double)n;
    if (n == 0 || x == NULL || w == NULL)
        return CTD_E_INVAL;
    if (n == 1) {
        x[0] = 0.0;
        w[0] = 2.0;
        return CTD_OK;
    }
    m = (n + 1) / 2;
    for (k = 1; k <= m; k++) {
        /* Work in theta: x = cos(theta), theta in (0, pi/2]. */
        double th = CTD_PI * (4.0 * (double)k - 1.0) / (4.0 * dn + 2.0);
        double z, s, pn, pn1, dp;
        int it;
        th = acos((1.0 - (dn - 1.0) / (8.0 * dn * dn * dn)) * cos(th));
        for (it = 0; it < 100; it++) {
            double dth;
            z = cos(th);
            s = sin(th);
            legendre_pair(n, z, &pn, &pn1);
            /* dP_n/dtheta = -sin(th) P_n'(x) = n (z P_n - P_{n-1}) / sin(th) */
            dp = dn * (z * pn - pn1) / s;
            dth = pn / dp;
            th -= dth;
            if (fabs(dth) <= 4e-17 * th)
                break;
        }
        z = cos(th);
        s = sin(th);
        legendre_pair(n, z, &pn, &pn1);
        /* w = 2 / ((1 - x^2) P_n'(x)^2) = 2 sin^2 / (dP/dtheta)^2 */
        dp = dn * (z * pn - pn1) / s;
        x[k - 1] = -z;
        x[n - k] = z;
        w[k - 1] = w[n - k] = 2.0 / (dp * dp);
    }
    if (n % 2 == 1)
        x[n / 2] = 0.0;
    return CTD_OK;
}

/* ---- Gauss-Kronrod ---------------------------------------------------- */

static const double xgk[8] = {
    0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
    0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
    0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
    0.207784955007898467600689403773245, 0.000000000000000000000000000000000};
static const double wgk[8] = {
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714};
static const double wg[4] = {
    0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
    0.381830050505118944950369775488975, 0.417959183673469387755102040816327};

/* Maps of infinite ranges onto u in (0, 1]. */
enum { MAP_NONE, MAP_UPPER, MAP_LOWER, MAP_BOTH };

typedef struct gk_fun {
    ctd__integrand f;
    void *ctx;
    int map;
    double a, b;
    size_t evals;
    int bad;
} gk_fun;

static double gk_eval(gk_fun *g, double x)
{
    double v, u, t;
    g->evals++;
    switch (g->map) {
    case MAP_UPPER: /* x = a + (1-u)/u, dx = du/u^2 */
        u = x;
        t = (1.0 - u) / u;
        v = g->f(g->ctx, g->a + t) / (u * u);
        break;
    case MAP_LOWER:
        u = x;
        t = (1.0 - u) / u;
        v = g->f(g->ctx, g->b - t) / (u * u);
        break;
    case MAP_BOTH:
        u = x;
        t = (1.0 - u) / u;
        v = (g->f(g->ctx, t) + g->f(g->ctx, -t)) / (u * u);
        g->evals++;
        break;
    default:
        v = g->f(g->ctx, x);
        break;
    }
    if (!isfinite(v)) {
        g->bad = 1;
        return 0.0;
    }
    return v;
}

/* One K15/G7 pair on [a, b]; returns K15, *err QUADPACK's estimate. */
static double gk15(gk_fun *g, double a, double b, double *err)
{
    double c = 0.5 * (a + b), hl = 0.5 * (b - a);
    double fc = gk_eval(g, c), fv1[7], fv2[7];
    double resk = fc * wgk[7], resg = fc * wg[3], resabs = fabs(resk), resasc, mean;
    int j;
    for (j = 0; j < 7; j++) {
        double dx = hl * xgk[j];
        fv1[j] = gk_eval(g, c - dx);
        fv2[j] = gk_eval(g, c + dx);
        resk += wgk[j] * (fv1[j] + fv2[j]);
        resabs += wgk[j] * (fabs(fv1[j]) + fabs(fv2[j]));
        if (j % 2 == 1)
            resg += wg[j / 2] * (fv1[j] + fv2[j]);
    }
    mean = 0.5 * resk;
    resasc = wgk[7] * fabs(fc - mean);
    for (j = 0; j < 7; j++)
        resasc += wgk[j] * (fabs(fv1[j] - mean) + fabs(fv2[j] - mean));
    resk *= hl;
    resg *= hl;
    resabs *= fabs(hl);
    resasc *= fabs(hl);
    *err = fabs(resk - resg);
    if (resasc != 0.0 && *err != 0.0) {
        double r = 200.0 * *err / resasc;
        *err = resasc * (r < 1.0 ? r * sqrt(r) : 1.0);
    }
    if (resabs > DBL_MIN / (50.0 * DBL_EPSILON)) {
        double floor_ = 50.0 * DBL_EPSILON * resabs;
        if (*err < floor_)
            *err = floor_;
    }
    return resk;
}

int ctd__quad_gk(ctd__integrand f, void *ctx, double a, double b,
                 double abs_tol, double rel_tol, double *result,
                 ctd__quad_stat *st)
{
    double lo[CTD__GK_MAX_INTERVALS], hi[CTD__GK_MAX_INTERVALS];
    double val[CTD__GK_MAX_INTERVALS], err[CTD__GK_MAX_INTERVALS];
    double total, etotal;
    gk_fun g;
    int n = 1, i, rc = CTD_OK;

    if (result != NULL)
        *result = 0.0;
    if (st != NULL) {
        st->abserr = 0.0;
        st->evals = 0;
        st->levels = 0;
    }
    if (f == NULL || result == NULL || isnan(a) || isnan(b) || !(a < b) ||
        !(abs_tol >= 0.0) || !(rel_tol >= 0.0) || (abs_tol == 0.0 && rel_tol == 0.0))
        return CTD_E_INVAL;
    g.f = f;
    g.ctx = ctx;
    g.a = a;
    g.b = b;
    g.evals = 0;
    g.bad = 0;
    if (isinf(a) && isinf(b))
        g.map = MAP_BOTH;
    else if (isinf(b))
        g.map = MAP_UPPER;
    else if (isinf(a))
        g.map = MAP_LOWER;
    else
        g.map = MAP_NONE;
    if (g.map != MAP_NONE) {
        lo[0] = 0.0;
        hi[0] = 1.0;
    } else {
        lo[0] = a;
        hi[0] = b;
    }
    val[0] = gk15(&g, lo[0], hi[0], &err[0]);
    total = val[0];
    etotal = err[0];
    /* Below ~50 ulp the K15 - G7 difference is rounding noise. */
    if (rel_tol < 50.0 * DBL_EPSILON)
        rel_tol = 50.0 * DBL_EPSILON;
    while (!g.bad && etotal > fmax(abs_tol, rel_tol * fabs(total))) {
        int worst = 0;
        double mid, e1, e2, v1, v2;
        if (n >= CTD__GK_MAX_INTERVALS) {
            rc = CTD_E_NOCONV;
            break;
        }
        for (i = 1; i < n; i++)
            if (err[i] > err[worst])
                worst = i;
        mid = 0.5 * (lo[worst] + hi[worst]);
        if (!(mid > lo[worst] && mid < hi[worst])) {
            rc = CTD_E_NOCONV; /* interval cannot be split further */
            break;
        }
        v1 = gk15(&g, lo[worst], mid, &e1);
        v2 = gk15(&g, mid, hi[worst], &e2);
        lo[n] = mid;
        hi[n] = hi[worst];
        val[n] = v2;
        err[n] = e2;
        hi[worst] = mid;
        val[worst] = v1;
        err[worst] = e1;
        n++;
        /* Re-sum from scratch: no drift from running updates. */
        total = 0.0;
        etotal = 0.0;
        for (i = 0; i < n; i++) {
            total += val[i];
            etotal += err[i];
        }
    }
    if (st != NULL) {
        st->abserr = etotal;
        st->evals = g.evals;
        st->levels = n;
    }
    if (g.bad)
        return CTD_E_DOMAIN;
    *result = total;
    return rc;
}

/* ---- double exponential ------------------------------------------------ */

#define DE_H0 0.5
#define DE_UMAX 6.5   /* pi/2 sinh(6.5) ~ 521: tanh-sinh distance ~ e^-1042 */
#define DE_TAB_LEVELS 8                            /* tabulated down to h0/2^8 */
#define DE_TAB_N 3329                              /* 6.5 * 512 + 1 */

/* Abscissa data at u = k * h0 / 2^DE_TAB_LEVELS, k = 0..DE_TAB_N-1, filled
 * once (pthread_once) so a rule costs only its integrand evaluations:
 *   ts_d = 2 e / (1 + e), ts_w = (pi/2) cosh u * 4 e / (1 + e)^2, e = exp(-2v)
 *   es_d[+-] = exp(+-v),  es_w[+-] = exp(+-v) (pi/2) cosh u              */
static double ts_d[DE_TAB_N], ts_w[DE_TAB_N];
static double es_dp[DE_TAB_N], es_wp[DE_TAB_N], es_dm[DE_TAB_N], es_wm[DE_TAB_N];
static pthread_once_t de_once = PTHREAD_ONCE_INIT;

static void de_init(void)
{
    int k;
    for (k = 0; k < DE_TAB_N; k++) {
        double u = (double)k * (DE_H0 / 256.0);
        double v = 0.5 * CTD_PI * sinh(u), ch = 0.5 * CTD_PI * cosh(u);
        double e = exp(-2.0 * v);
        ts_d[k] = 2.0 * e / (1.0 + e);
        ts_w[k] = ch * 4.0 * e / ((1.0 + e) * (1.0 + e));
        es_dp[k] = exp(v);
        es_wp[k] = es_dp[k] * ch;
        es_dm[k] = exp(-v);
        es_wm[k] = es_dm[k] * ch;
    }
}

typedef struct de_rule {
    int kind;        /* 0 tanh-sinh, 1 exp-sinh */
    ctd__integrand_de f;
    void *ctx;
    double a, b, m;  /* tanh-sinh: m half width; exp-sinh: m = scale */
    size_t evals;
    int bad;
} de_rule;

/* Weighted integrand at u = sign * k * h0 / 2^DE_TAB_LEVELS; 0 once the
 * distance to the endpoint underflows. */
static double de_term(de_rule *r, int k, int sign)
{
    double fx, wt;
    if (r->kind == 0) {
        double d = r->m * ts_d[k], x;
        if (!(d > 0.0))
            return 0.0;
        /* x may round to the endpoint; d stays exact, so a singular
         * integrand written in terms of d keeps its (large) contribution. */
        if (sign > 0) {
            x = r->b - d;
            fx = r->f(r->ctx, x, -d);
        } else {
            x = r->a + d;
            fx = r->f(r->ctx, x, d);
        }
        wt = r->m * ts_w[k];
    } else {
        double d = r->m * (sign > 0 ? es_dp[k] : es_dm[k]);
        if (!(d > 0.0) || !isfinite(d))
            return 0.0;
        fx = r->f(r->ctx, r->a + d, d);
        wt = r->m * (sign > 0 ? es_wp[k] : es_wm[k]);
        if (!isfinite(wt))
            return 0.0;
    }
    r->evals++;
    if (!isfinite(fx)) {
        r->bad = 1;
        return 0.0;
    }
    return fx * wt;
}

/* Sum of terms at k = k0, k0 + step, ... (table index) on one side until
 * the terms are negligible or the nodes leave the range. */
static double de_side(de_rule *r, int k0, int step, int sign, double ref)
{
    double s = 0.0;
    int small = 0, k;
    for (k = k0; k < DE_TAB_N; k += step) {
        double t = de_term(r, k, sign);
        s += t;
        if (fabs(t) <= 1e-17 * (fabs(ref) + fabs(s)) && k > 256) {
            if (++small >= 2)
                break;
        } else {
            small = 0;
        }
    }
    return s;
}

static int de_run(de_rule *r, double abs_tol, double rel_tol, int max_levels,
                  double *result, ctd__quad_stat *st)
{
    double h = DE_H0, sum, est, prev, err = HUGE_VAL;
    int level, rc = CTD_E_NOCONV, step = 1 << DE_TAB_LEVELS;
    pthread_once(&de_once, de_init);
    if (max_levels <= 0 || max_levels > DE_TAB_LEVELS)
        max_levels = DE_TAB_LEVELS;
    /* level 0: u = j h0 for all integers j */
    sum = de_term(r, 0, 1);
    sum += de_side(r, step, step, 1, sum);
    sum += de_side(r, step, step, -1, sum);
    est = h * sum;
    for (level = 1; level <= max_levels && !r->bad; level++) {
        double add;
        h *= 0.5;
        /* new nodes: odd multiples of the new h */
        add = de_side(r, step / 2, step, 1, sum);
        add += de_side(r, step / 2, step, -1, sum);
        step /= 2;
        sum += add;
        prev = est;
        est = h * sum;
        err = fabs(est - prev);
        if (err <= fmax(abs_tol, rel_tol * fabs(est)) && level >= 2) {
            rc = CTD_OK;
            break;
        }
    }
    if (st != NULL) {
        st->abserr = err;
        st->evals = r->evals;
        st->levels = level > max_levels ? max_levels : level;
    }
    if (r->bad)
        return CTD_E_DOMAIN;
    *result = est;
    return rc;
}

int ctd__quad_tanh_sinh(ctd__integrand_de f, void *ctx, double a, double b,
                        double abs_tol, double rel_tol, int max_levels,
                        double *result, ctd__quad_stat *st)
{
    de_rule r;
    if (result != NULL)
        *result = 0.0;
    if (st != NULL) {
        st->abserr = 0.0;
        st->evals = 0;
        st->levels = 0;
    }
    if (f == NULL || result == NULL || !isfinite(a) || !isfinite(b) || !(a < b) ||
        !(abs_tol >= 0.0) || !(rel_tol >= 0.0) || (abs_tol == 0.0 && rel_tol == 0.0))
        return CTD_E_INVAL;
    r.kind = 0;
    r.f = f;
    r.ctx = ctx;
    r.a = a;
    r.b = b;
    r.m = 0.5 * b - 0.5 * a;
    r.evals = 0;
    r.bad = 0;
    return de_run(&r, abs_tol, rel_tol, max_levels, result, st);
}

int ctd__quad_exp_sinh(ctd__integrand_de f, void *ctx, double a, double scale,
                       double abs_tol, double rel_tol, int max_levels,
                       double *result, ctd__quad_stat *st)
{
    de_rule r;
    if (result != NULL)
        *result = 0.0;
    if (st != NULL) {
        st->abserr = 0.0;
        st->evals = 0;
        st->levels = 0;
    }
    if (f == NULL || result == NULL || !isfinite(a) || !(scale > 0.0) || !isfinite(scale) ||
        !(abs_tol >= 0.0) || !(rel_tol >= 0.0) || (abs_tol == 0.0 && rel_tol == 0.0))
        return CTD_E_INVAL;
    r.kind = 1;
    r.f = f;
    r.ctx = ctx;
    r.a = a;
    r.b = HUGE_VAL;
    r.m = scale;
    r.evals = 0;
    r.bad = 0;
    return de_run(&r, abs_tol, rel_tol, max_levels, result, st);
}
