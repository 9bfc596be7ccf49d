/*
 * gen_renorm.c - the generator of table "renorm" (ctd__gen_renorm): T =
 * sigma_rel^2 / sigma_s^2 on a (sin_theta, b/lambda, c) grid from the direct
 * evaluator ctd_sigma_rel2 (src/physics/renorm.c), the axis layouts of the
 * presets (docs/renorm.md), the tolerance search and the measurement of
 * the table's interpolation error.
 */
#include "generators/generate.h"
#include "physics/renorm.h"
#include "runtime/table_impl.h" /* ctd__warp */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* How an axis places its nodes when no override replaces its warp. */
enum {
    LAY_WARP = 0, /* uniform in the warped coordinate (ctd__plan_nodes) */
    LAY_HP17,     /* HP17's exact node formulas (uniform in their warps) */
    LAY_ZETA,     /* sin_theta uniform in v = s^2 + lam zeta, see below */
    LAY_PLACE     /* uniform in a placement warp other than the axis's warp */
};

typedef struct axis_lay {
    const char *name;
    ctd__axis_plan plan;
    int layout;
    double zeta_top; /* LAY_ZETA with hi = 1: zeta where the uniform part ends */
    double lam;      /* LAY_ZETA: weight of zeta against s^2                 */
    double zeta_end; /* LAY_ZETA with hi = 1: tail nodes after zeta_top ... */
    double ratio;    /* ... reach zeta_end with steps growing by this factor */
    int place_warp;  /* LAY_PLACE: nodes uniform in this warp ...           */
    double place_a;  /* ... with this parameter                             */
    int interp;      /* 1 linear, 3 cubic (format 1.1)                      */
} axis_lay;

/* Quadrature tolerance of every stored value. */
#define GEN_TOL 1e-12
/* Largest table the tolerance search may build (values). */
#define GEN_MAX_VALUES ((size_t)1 << 26)

/* The sin_theta layout coordinate v(s) = s^2 + lam * zeta(s), zeta = -ln(1 - s^2):
 * T is smooth in s^2 in the bulk and in ln(1 - s) near s = 1 (its features
 * there sit at 1 - s ~ 1/(2 B^2)); v is uniform in s^2 for small s and in
 * ln(1 - s^2) near 1, with lam setting the share of nodes near grazing. */
static double v_of_s(double s, double lam) { return s * s - lam * log1p(-s * s); }

/* Inverse of v_of_s by bisection on w = s^2 in [0, 1) (v is increasing). */
static double s_of_v(double v, double lam)
{
    double lo = 0.0, hi = 1.0;
    int it;
    for (it = 0; it < 200 && hi - lo > 1e-17; it++) {
        double mid = 0.5 * (lo + hi);
        if (mid - lam * log1p(-mid) < v)
            lo = mid;
        else
            hi = mid;
    }
    return sqrt(0.5 * (lo + hi));
}

/* Number of tail nodes of a LAY_ZETA axis of n nodes ending at s = 1: the
 * fewest whose zeta steps, growing `ratio` times from the last step of the
 * uniform part, reach zeta_end (0 when there is no tail or too few nodes). */
static size_t tail_count(const axis_lay *a, double v0, double v1, size_t n)
{
    size_t t;
    if (!(a->zeta_end > a->zeta_top) || !(a->ratio > 1.0))
        return 0;
    for (t = 1; t <= 64 && n >= t + 5; t++) {
        size_t m = n - 1 - t, k;
        double dv = (v1 - v0) / (double)(m - 1);
        double sa = s_of_v(v1 - dv, a->lam), sb = s_of_v(v1, a->lam);
        double dz = log1p(-sa * sa) - log1p(-sb * sb), z = a->zeta_top;
        for (k = 0; k < t; k++) {
            dz *= a->ratio;
            z += dz;
        }
        if (z >= a->zeta_end)
            return z < 30.0 ? t : 0; /* s = sqrt(1 - e^-z) < 1 in binary64 */
    }
    return 0;
}

/* Nodes of one axis.  LAY_ZETA: uniform in v_of_s (above) on [lo, hi].  When
 * hi = 1 the last node is s = 1; the uniform part ends at zeta = zeta_top,
 * and tail nodes follow whose steps in zeta grow geometrically, the first
 * being `ratio` times the last uniform step, until zeta_end is reached (see
 * tail_count; finer axes get more tail nodes).  The axis's warp is POW 2, so
 * lookups interpolate in s^2 whatever the layout.  LAY_PLACE: nodes uniform
 * in (place_warp, place_a), while lookups interpolate in the axis's own warp:
 * node density and interpolation coordinate are chosen separately. */
static int axis_nodes(const axis_lay *a, int ax, double *x)
{
    const ctd__axis_plan *p = &a->plan;
    size_t i, n = p->n;
    if (a->layout == LAY_HP17 && n == 100) {
        for (i = 0; i < 100; i++) {
            double k = (double)i;
            if (ax == 0)
                x[i] = k / 100.0;                                /* ks = i   */
            else if (ax == 1)
                x[i] = 10.0 * (1.0 + k) / (100.0 - k);           /* kb = 99-i */
            else
                x[i] = 101.0 / (100.0 - k);                      /* kc = i   */
        }
        return CTD_OK;
    }
    if (a->layout == LAY_ZETA && n >= 2 && p->lo >= 0.0 && p->lo < p->hi && p->hi <= 1.0) {
        double lam = a->lam, v0 = v_of_s(p->lo, lam), v1;
        size_t m = n, tail = 0;
        if (p->hi >= 1.0) {
            /* Without a tail design the uniform part would end at s^2 = 1
             * - e^-0 and leave one cell to span the whole grazing range. */
            if (!(a->zeta_top > 0.0))
                return CTD_E_INVAL;
            v1 = 1.0 + lam * a->zeta_top;
            tail = tail_count(a, v0, v1, n);
            m = n - 1 - tail;
            x[n - 1] = 1.0;
        } else {
            v1 = v_of_s(p->hi, lam);
        }
        if (m < 2 || !(v1 > v0))
            return CTD_E_INVAL;
        for (i = 0; i < m; i++)
            x[i] = s_of_v(v0 + (v1 - v0) * (double)i / (double)(m - 1), lam);
        x[0] = p->lo;
        if (p->hi < 1.0)
            x[m - 1] = p->hi;
        if (tail > 0) {
            /* zeta steps dz r, dz r^2, ... after the last uniform step dz */
            double z = -log1p(-x[m - 1] * x[m - 1]);
            double dz = z + log1p(-x[m - 2] * x[m - 2]);
            for (i = 0; i < tail; i++) {
                dz *= a->ratio;
                z += dz;
                x[m + i] = sqrt(-expm1(-z));
            }
        }
        for (i = 1; i < n; i++)
            if (!(x[i] > x[i - 1]))
                return CTD_E_NODES;
        return CTD_OK;
    }
    if (a->layout == LAY_PLACE && n >= 2) {
        ctd__axis_plan q = *p;
        int rc;
        q.warp = a->place_warp;
        q.warp_a = a->place_a;
        rc = ctd__plan_nodes(&q, x);
        if (rc != CTD_E_DOMAIN)
            return rc;
        /* an overridden range outside the placement warp's domain */
    }
    return ctd__plan_nodes(p, x);
}

typedef struct gen_ctx {
    const double *x[3];
    size_t n[3];
    double *values;
} gen_ctx;

/* Item i: the row of values along c at (sin_theta[i / nb], b[i % nb]). */
static int gen_item(void *vctx, size_t i)
{
    gen_ctx *g = vctx;
    size_t is = i / g->n[1], ib = i % g->n[1], ic;
    double *row = g->values + i * g->n[2];
    for (ic = 0; ic < g->n[2]; ic++) {
        int rc = ctd_sigma_rel2(g->x[0][is], g->x[1][ib], g->x[2][ic], GEN_TOL, &row[ic]);
        if (rc != CTD_OK)
            return rc;
    }
    return CTD_OK;
}

static int exact_point(void *ctx, const double *coords, double *values)
{
    (void)ctx;
    return ctd_sigma_rel2(coords[0], coords[1], coords[2], GEN_TOL, values);
}

/* Builds and fills the table for the current plans. */
static int build(const axis_lay lay[3], int encoding, const ctd_gen_opts *o,
                 ctd_table **out)
{
    static const char *const units[3] = {"1", "1", "1"};
    static const char *const chan[1] = {"sigma_rel2"};
    ctd_axis ax[3] = {{0}};
    double *nodes[3] = {NULL, NULL, NULL};
    gen_ctx g;
    ctd_table *t = NULL;
    int d, rc = CTD_OK;

    *out = NULL;
    memset(ax, 0, sizeof ax);
    for (d = 0; d < 3 && rc == CTD_OK; d++) {
        if (lay[d].plan.n == 0 || lay[d].plan.n > GEN_MAX_VALUES) {
            rc = CTD_E_INVAL;
            break;
        }
        nodes[d] = malloc(lay[d].plan.n * sizeof(double));
        if (nodes[d] == NULL) {
            rc = CTD_E_NOMEM;
            break;
        }
        rc = axis_nodes(&lay[d], d, nodes[d]);
        ax[d].name = lay[d].name;
        ax[d].unit = units[d];
        ax[d].warp = lay[d].plan.warp;
        ax[d].warp_a = lay[d].plan.warp_a;
        ax[d].n = lay[d].plan.n;
        ax[d].nodes = nodes[d];
        ax[d].clamp_lo = NAN;
        ax[d].clamp_hi = NAN;
        ax[d].rel_axis = -1;
        ax[d].interp = lay[d].interp;
    }
    if (rc == CTD_OK && (nodes[0][0] < 0.0 || nodes[0][lay[0].plan.n - 1] > 1.0 ||
                         !(nodes[1][0] > 0.0) || !(nodes[2][0] > 1.0)))
        rc = CTD_E_DOMAIN;
    if (rc == CTD_OK && lay[0].plan.n * lay[1].plan.n * lay[2].plan.n > GEN_MAX_VALUES)
        rc = CTD_E_LIMIT;
    if (rc == CTD_OK)
        rc = ctd_table_create(&t, "renorm", o->dtype, 3, ax, 1, chan);
    if (rc == CTD_OK && !(o->flags & CTD_GEN_PLAN)) {
        g.x[0] = nodes[0];
        g.x[1] = nodes[1];
        g.x[2] = nodes[2];
        for (d = 0; d < 3; d++)
            g.n[d] = lay[d].plan.n;
        g.values = ctd_table_values(t);
        rc = ctd__parallel_for(g.n[0] * g.n[1], o->threads, gen_item, &g,
                               o->progress, o->progress_user, "renorm");
    }
    /* Encode in place: v = -ln(1 - T) for LOG1M.  An absolute error e in T
     * becomes e / (1 - T) in v and decodes back to e, so the decoded T keeps
     * the 1e-12 accuracy of the stored T; a T that rounds to 1 stores the
     * encoder's cap (decoding to 1). */
    if (rc == CTD_OK && encoding != CTD_ENC_IDENTITY) {
        size_t i, nv = ctd_table_value_count(t);
        double *v = ctd_table_values(t);
        rc = ctd_table_set_encoding(t, 0, encoding);
        for (i = 0; i < nv && rc == CTD_OK && !(o->flags & CTD_GEN_PLAN); i++)
            rc = ctd_encode_value(encoding, v[i], &v[i]);
    }
    for (d = 0; d < 3; d++)
        free(nodes[d]);
    if (rc != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    *out = t;
    return CTD_OK;
}

/* Error of the table's interpolation (linear or cubic) along axis d
 * alone: at the warped midpoint of a cell of axis d, the other coordinates
 * on nodes, against the exact value.  Deterministic (fixed seed); used to
 * split a tolerance between the axes. */
#define PROBES 4000
static int axis_error(const ctd_table *t, int d, double *err)
{
    ctd_axis a[3] = {{0}};
    uint64_t seed = 0x52454e4full + (uint64_t)d;
    size_t k, idx[3];
    int e, rc;
    *err = 0.0;
    for (e = 0; e < 3; e++)
        if ((rc = ctd_table_axis(t, e, &a[e])) != CTD_OK)
            return rc;
    if (a[d].n < 2)
        return CTD_OK;
    for (k = 0; k < PROBES; k++) {
        double x[3], w0, w1, ref, lin;
        for (e = 0; e < 3; e++) {
            size_t m = e == d ? a[e].n - 1 : a[e].n;
            idx[e] = (size_t)(ctd__splitmix64(&seed) % m);
            x[e] = a[e].nodes[idx[e]];
        }
        w0 = ctd__warp(a[d].warp, a[d].warp_a, a[d].nodes[idx[d]]);
        w1 = ctd__warp(a[d].warp, a[d].warp_a, a[d].nodes[idx[d] + 1]);
        x[d] = ctd__warp_inv(a[d].warp, a[d].warp_a, 0.5 * (w0 + w1));
        if ((rc = ctd_sigma_rel2(x[0], x[1], x[2], GEN_TOL, &ref)) != CTD_OK)
            return rc;
        if ((rc = ctd_table_eval(t, x, &lin, NULL)) != CTD_OK)
            return rc;
        if (fabs(lin - ref) > *err)
            *err = fabs(lin - ref);
    }
    return CTD_OK;
}

/* Presets.  hp17: HP17's nodes.  default: HP17's domain.  compact: the
 * range of real materials (docs/renorm.md), <= 1/50 of hp17's values. */
static void preset(const char *range, axis_lay lay[3], int *encoding, size_t *max_points,
                   double *target)
{
    *encoding = CTD_ENC_IDENTITY;
    *target = 0.0; /* hp17 reproduces HP17's grid and promises no error */
    memset(lay, 0, 3 * sizeof *lay);
    lay[0].name = "sin_theta";
    lay[1].name = "b";
    lay[2].name = "c";
    if (strcmp(range, "hp17") == 0) {
        lay[0].plan = (ctd__axis_plan){0.0, 0.99, 100, CTD_WARP_LINEAR, 0.0};
        lay[1].plan = (ctd__axis_plan){0.1, 1000.0, 100, CTD_WARP_RECIPROCAL, 10.0};
        lay[2].plan = (ctd__axis_plan){1.01, 101.0, 100, CTD_WARP_RECIPROCAL, 0.0};
        lay[0].layout = lay[1].layout = lay[2].layout = LAY_HP17;
        *max_points = 20000;
    } else if (strcmp(range, "compact") == 0) {
        /* T stored as v = -ln(1 - T) (LOG1M): at s = 0, v = (c-1)/2 ln(1 + B^2)
         * exactly, and for large B, v ~ (c-1) ln B - ln(mean R^-(c-1)).  Cubic
         * on every axis (format 1.1).  The payload budget is 1/50 of HP17's
         * 8.9 MB, 178,000 bytes: 44,352 values in f32 (measured 9.3e-6).  The
         * counts do not depend on the dtype: the 1e-5 target is a property
         * of the nodes, and f64 (355 kB) holds the same nodes, as 22,032
         * values in f64 missed it (2.6e-5).  The sweep that chose warps,
         * layouts and counts is in docs/renorm.md.
         * sin_theta: nodes uniform in s^2 + zeta up to zeta = 5.5
         * (1 - s = 2e-3), where the error of the diagonal feature
         * B (1 - s) ~ 1 peaks for B ~ 300; then nodes whose zeta steps grow
         * 1.6 times each until zeta >= 7.7 (4 of them at the preset counts,
         * the last below 1 at 1 - s = 2.1e-4 in f32), and s = 1: beyond, the
         * grazing corner is smooth enough in s^2 for one cubic cell.
         * b and c: the nodes are denser towards the low end (uniform in
         * LOG1PSQ a = 0.3 and in log(c - 0.8)) than the interpolation
         * coordinates (LOG1PSQ a = 0.5, log(c - 0.4)) would place them. */
        *encoding = CTD_ENC_LOG1M;
        lay[0].plan = (ctd__axis_plan){0.0, 1.0, 48, CTD_WARP_POW, 2.0};
        lay[0].layout = LAY_ZETA;
        lay[0].zeta_top = 5.5;
        lay[0].lam = 1.0;
        lay[0].zeta_end = 7.7;
        lay[0].ratio = 1.6;
        lay[1].plan = (ctd__axis_plan){0.05, 300.0, 44, CTD_WARP_LOG1PSQ, 0.5};
        lay[1].layout = LAY_PLACE;
        lay[1].place_warp = CTD_WARP_LOG1PSQ;
        lay[1].place_a = 0.3;
        lay[2].plan = (ctd__axis_plan){1.01, 3.1, 21, CTD_WARP_LOG, -0.4};
        lay[2].layout = LAY_PLACE;
        lay[2].place_warp = CTD_WARP_LOG;
        lay[2].place_a = -0.8;
        lay[0].interp = lay[1].interp = lay[2].interp = 3;
        *max_points = 100000;
        *target = 1e-5;
    } else {
        /* HP17's domain, extended to grazing (s = 1), at 1e-6, cubic:
         * 236 x 260 x 116 values (docs/renorm.md has sizes and the measured
         * error).  sin_theta uniform in s^2 + 2 zeta up to zeta = 9
         * (1 - s = 6e-5): the diagonal features B (1 - s) ~ 1 and
         * B^2 (1 - s) ~ 1/2 of B up to 1000 and c up to 101 need zeta steps
         * of about 0.04 up to there; then steps growing 1.3 times each up to
         * zeta >= 16 (1 - s ~ 6e-8), and s = 1.  b interpolated in ln b with
         * nodes uniform in ln(b - 0.08), denser where the large-c rows bend
         * (T ~ 1 - (1 + B^2)^(-k) at small B); c in ln(c - 0.9).  Linear
         * interpolation would need ~8e8 values for the same target. */
        lay[0].plan = (ctd__axis_plan){0.0, 1.0, 236, CTD_WARP_POW, 2.0};
        lay[0].layout = LAY_ZETA;
        lay[0].lam = 2.0;
        lay[0].zeta_top = 9.0;
        lay[0].zeta_end = 16.0;
        lay[0].ratio = 1.3;
        lay[1].plan = (ctd__axis_plan){0.1, 1000.0, 260, CTD_WARP_LOG, 0.0};
        lay[1].layout = LAY_PLACE;
        lay[1].place_warp = CTD_WARP_LOG;
        lay[1].place_a = -0.08;
        lay[2].plan = (ctd__axis_plan){1.01, 101.0, 116, CTD_WARP_LOG, -0.9};
        lay[0].interp = lay[1].interp = lay[2].interp = 3;
        *max_points = 100000;
        *target = 1e-6;
    }
}

int ctd__gen_renorm(const ctd_gen_opts *o, ctd_table **out)
{
    const char *range = o->range != NULL ? o->range : "default";
    axis_lay lay[3];
    size_t max_points, npts = 0;
    int encoding;
    double err = 0.0, worst[3] = {0.0, 0.0, 0.0}, target, tol;
    ctd_table *t = NULL;
    int d, iter, rc, user_grid = 0, plan = (o->flags & CTD_GEN_PLAN) != 0;

    if (out == NULL)
        return CTD_E_INVAL;
    *out = NULL;
    if (o->method != NULL && strcmp(o->method, "exact") != 0)
        return CTD_E_UNSUPPORTED;
    preset(range, lay, &encoding, &max_points, &target);
    for (d = 0; d < 3; d++) {
        const ctd_axis_override *ov = ctd__override(o, lay[d].name);
        if (ov == NULL)
            continue;
        if (ov->n > 0 || ov->warp >= 0 || ov->interp != 0)
            user_grid = 1;
        ctd__plan_apply(&lay[d].plan, o, lay[d].name);
        if (ov->interp != 0 && ov->interp != 1 && ov->interp != 3)
            return CTD_E_INVAL;
        if (ov->interp != 0)
            lay[d].interp = ov->interp;
        /* A new warp means nodes uniform in it; HP17's formulas only hold
         * for HP17's own range and count. */
        if (ov->warp >= 0 || (lay[d].layout == LAY_HP17 &&
                              (!isnan(ov->lo) || !isnan(ov->hi) || ov->n > 0)))
            lay[d].layout = LAY_WARP;
    }
    /* The error the table must meet: --tol, else the preset's target unless
     * overrides chose the grid (counts, warps, interpolation) themselves.
     * A preset or a narrowed range that misses it is refined like --tol. */
    tol = o->tol > 0.0 ? o->tol : user_grid ? 0.0 : target;
    for (iter = 0;; iter++) {
        double ed[3];
        size_t total = 1;
        if ((rc = build(lay, encoding, o, &t)) != CTD_OK)
            return rc;
        if (plan)
            break;
        rc = ctd__measure_error(t, exact_point, NULL, o->threads,
                                ctd__cert_points(o, max_points), &err, worst, &npts);
        if (rc != CTD_OK)
            break;
        if (!(tol > 0.0) || err <= tol)
            break;
        /* Refine: the error along an axis falls like h^2 (linear) or h^4
         * (cubic), so each axis gets its share tol/3 by scaling its cell
         * count with (error/share)^(1/2) or ^(1/4). */
        if (iter >= 6) {
            ctd__gen_say(o, "renorm: error %.3e still above the target %.3e after %d "
                            "refinements", err, tol, iter);
            rc = CTD_E_NOCONV;
            break;
        }
        for (d = 0; d < 3 && rc == CTD_OK; d++)
            rc = axis_error(t, d, &ed[d]);
        if (rc != CTD_OK)
            break;
        for (d = 0; d < 3; d++) {
            double f = pow(ed[d] / (tol / 3.0), lay[d].interp == 3 ? 0.25 : 0.5) * 1.1;
            size_t cells = lay[d].plan.n > 1 ? lay[d].plan.n - 1 : 1;
            if (ed[d] <= tol / 3.0)
                f = 1.15; /* cross terms: a little more everywhere */
            if (f > 16.0)
                f = 16.0;
            if (lay[d].plan.n > 1)
                lay[d].plan.n = (size_t)ceil((double)cells * f) + 1;
            if (lay[d].layout == LAY_HP17)
                lay[d].layout = LAY_WARP;
            total *= lay[d].plan.n;
        }
        if (total > GEN_MAX_VALUES) {
            ctd__gen_say(o, "renorm: meeting the target %.3e (error %.3e at %zu values) would "
                            "need more than 2^26 values", tol, err, ctd_table_value_count(t));
            rc = CTD_E_LIMIT;
            break;
        }
        ctd_table_free(t);
        t = NULL;
    }
    if (rc == CTD_OK)
        rc = ctd__meta_common(t, o, range, "exact");
    if (rc == CTD_OK)
        rc = ctd__meta_setf(t, "quadrature",
                            "1-D ray integral T = (1/pi) int_0^pi f(R(phi)) dphi; periodic "
                            "midpoint rule for acosh(1/s) >= %.2f, else sinh map phi = pi/2 - "
                            "a sinh(u) with composite Gauss-Legendre; s = 0 closed form; "
                            "(c+1) B^2 <= 1e-8 small-B series; "
                            "relative tolerance %.0e per value",
                            A_SWITCH, GEN_TOL);
    if (rc == CTD_OK)
        rc = ctd_table_meta_set(t, "encoding",
                                encoding == CTD_ENC_LOG1M
                                    ? "sigma_rel2 stored as v = -ln(1 - T) (LOG1M), "
                                      "interpolated in v"
                                    : "sigma_rel2 stored as T (identity)");
    if (rc == CTD_OK)
        rc = o->tol > 0.0 ? ctd__meta_setf(t, "tolerance", "%.3e", o->tol)
                          : ctd_table_meta_set(t, "tolerance", "none (preset counts)");
    if (rc == CTD_OK)
        rc = tol > 0.0 ? ctd__meta_setf(t, "error.target", "%.3e (%s)", tol,
                                        o->tol > 0.0 ? "tol" : "the preset's target")
                       : ctd_table_meta_set(t, "error.target",
                                            user_grid ? "none (the overrides set the grid)"
                                                      : "none (hp17 reproduces HP17's grid)");
    if (rc == CTD_OK)
        rc = target > 0.0 ? ctd__meta_setf(t, "preset.target", "%.3e", target)
                          : ctd_table_meta_set(t, "preset.target", "none");
    if (rc == CTD_OK && plan)
        rc = ctd__meta_plan(t);
    else if (rc == CTD_OK)
        rc = ctd__meta_error(t, &err, npts,
                             "max |table - ctd_sigma_rel2| between the nodes "
                             "(ctd__measure_error: warped cell centres, or seeded "
                             "random cells and offsets when there are more cells)");
    if (rc == CTD_OK && !plan)
        rc = ctd__meta_setf(t, "error.worst", "sin_theta=%.9g b=%.9g c=%.9g", worst[0],
                            worst[1], worst[2]);
    if (rc != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    *out = t;
    return CTD_OK;
}
