/*
 * gen_g1.c - the generator of table "g1" (ctd__gen_g1): G1 of the EPD on a
 * (p, t = beta tan theta) grid from the direct evaluator of
 * src/physics/g1.c, the layouts of the presets (docs/g1.md) and the
 * measurement of the table's interpolation error.
 */
#include "generators/generate.h"
#include "physics/g1.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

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
    ctd_axis ax[2] = {{0}};
    double *pn = NULL, *tn = NULL, *kx = NULL, *ky = NULL, *fp = NULL;
    const char *chan[1] = {"g1"};
    ctd_table *t = NULL;
    g1_fill fill;
    size_t i;
    int rc;

    *out = NULL;
    if (L->p.n < 2 || L->t.n < 2) {
        ctd__gen_say(o, "axis %s: n = %zu: table g1 needs at least 2 nodes per axis",
                     L->p.n < 2 ? "p" : "t", L->p.n < 2 ? L->p.n : L->t.n);
        return CTD_E_LIMIT;
    }
    if (L->p.n > G1_MAX_VALUES / L->t.n) {
        ctd__gen_say(o, "%zu x %zu nodes: above the generator's limit of %u values", L->p.n,
                     L->t.n, G1_MAX_VALUES);
        return CTD_E_LIMIT;
    }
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
            ky[i] = exp(-ctd__g1_ln_m1(kx[i]));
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
    if (o->flags & CTD_GEN_PLAN)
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
    rc = ctd__measure_error(t, g1_point, NULL, o->threads, ctd__cert_points(o, G1_MAX_POINTS),
                            max_err, worst, npts);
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
    double err = 0.0, target, preset_target, tol, worst[2] = {0.0, 0.0};
    size_t npts = 0, i;
    int rc, iter, user_grid = 0, plan = (o->flags & CTD_GEN_PLAN) != 0;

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
    preset_target = strcmp(range, "compact") == 0 ? 1e-4 : strcmp(range, "hp17") == 0 ? 0.0 : 1e-6;
    target = o->tol > 0.0 ? o->tol : preset_target;
    /* The error to meet: --tol, else the preset's target unless overrides
     * chose the grid themselves (counts or warps); a miss refines. */
    for (i = 0; i < o->n_overrides; i++) {
        const ctd_axis_override *ov = ctd__override_at(o, i);
        if (ov->n > 0 || ov->warp >= 0 || ov->interp != 0)
            user_grid = 1;
    }
    tol = o->tol > 0.0 ? o->tol : user_grid ? 0.0 : target;
    for (iter = 0;; iter++) {
        double grow;
        if ((rc = g1_build(&L, o, &t, &err, worst, &npts)) != CTD_OK)
            return rc;
        if (plan || !(tol > 0.0) || err <= tol)
            break;
        if (iter >= 8) {
            ctd__gen_say(o, "g1: error %.3e still above the target %.3e after %d refinements",
                         err, tol, iter);
            ctd_table_free(t);
            return CTD_E_NOCONV;
        }
        /* bilinear error ~ h^2: grow both axes by sqrt(err/tol), a bit more */
        grow = 1.1 * sqrt(err / tol);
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
        (rc = tol > 0.0 ? ctd__meta_setf(t, "error.target", "%.3e (%s)", tol,
                                         o->tol > 0.0 ? "tol" : "the preset's target")
                        : ctd_table_meta_set(t, "error.target",
                                             user_grid ? "none (the overrides set the grid)"
                                                       : "none (hp17 reproduces HP17's grid)")) !=
            CTD_OK ||
        (rc = preset_target > 0.0 ? ctd__meta_setf(t, "preset.target", "%.3e", preset_target)
                                  : ctd_table_meta_set(t, "preset.target", "none")) != CTD_OK ||
        (rc = plan ? ctd__meta_plan(t)
                   : ctd__meta_error(t, &err, npts,
                                     "max |table - ctd_g1_direct| over the centre (in warped "
                                     "coordinates) of every cell, or a seeded sample of cells "
                                     "each displaced from its centre by up to 1/4 cell")) !=
            CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    if (!plan &&
        (rc = ctd__meta_setf(t, "error.worst", "p=%.6g t=%.6g", worst[0], worst[1])) != CTD_OK) {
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
