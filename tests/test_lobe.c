/*
 * test_lobe.c - table "lobe" (src/runtime/lobe.c, its generator in
 * src/generators/gen_conv.c): the mesh coordinate's closed form and limits,
 * a small generated table against the independent direct quadrature
 * (ctd_conv_direct) at its nodes and against its own certificate between
 * them, and the BRDF with the table: the stateless path, plans (slice) and
 * lanes agree to rounding, the clamp bits, bad tables.
 */
#include "ctd_test.h"
#include "runtime/lobe.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HALF_PI 1.57079632679489661923

static unsigned long long rng = 0x5DEECE66DULL;
static double rnd(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

/* q(0) = 0, q(pi/2) = 1, increasing, and the closed form of lobe.h written
 * out again here; domain errors. */
static void test_mesh(void **state)
{
    int k, i;
    (void)state;
    for (k = 0; k < 200; k++) {
        double p = 0.2 + 4.8 * rnd(), beta = exp(log(0.002) + rnd() * log(250.0));
        double c = 1.01 + 6.0 * rnd(), u = k % 7 == 0 ? 0.0 : 100.0 * rnd() * rnd();
        double q0, q1, prev = -1.0;
        /* the formula of lobe.h, independently */
        double wd = beta * pow(log(2.0), 1.0 / (2.0 * p)), s = 0.5 / fmax(u, 1e-9);
        double ws = s * sqrt(pow(2.0, 2.0 / (c + 1.0)) - 1.0), w = hypot(wd, ws);
        double te = atan(beta), we = hypot(te / (2.0 * p), s), fh, t, q;
        w = w * HALF_PI / hypot(w, HALF_PI);
#define F(x)                                                                                 \
    (log(1.0 + (x) / w) + 0.4 * (log(1.0 + HALF_PI / 0.01) - log(1.0 + (HALF_PI - (x)) / 0.01)) + \
     0.6 * (((x) >= te ? 1.0 : -1.0) * log(1.0 + fabs((x) - te) / we) + log(1.0 + te / we)))
        fh = F(HALF_PI);
        assert_ok(ctd_lobe_q(p, beta, c, u, 0.0, &q0));
        assert_ok(ctd_lobe_q(p, beta, c, u, HALF_PI, &q1));
        assert_true(q0 >= 0.0 && q0 <= 1e-15);
        assert_close(q1, 1.0, 1e-15, 0);
        for (i = 0; i <= 50; i++) {
            t = HALF_PI * i / 50.0;
            assert_ok(ctd_lobe_q(p, beta, c, u, t, &q));
            assert_true(q >= prev);
            assert_close(q, F(t) / fh, 1e-12, 0);
            prev = q;
        }
#undef F
    }
    {
        double q;
        assert_int_equal(ctd_lobe_q(1.0, 0.1, 2.0, 1.0, -0.1, &q), CTD_E_DOMAIN);
        assert_int_equal(ctd_lobe_q(1.0, 0.1, 2.0, 1.0, 1.6, &q), CTD_E_DOMAIN);
        assert_int_equal(ctd_lobe_q(1.0, 0.1, 1.0, 1.0, 0.5, &q), CTD_E_DOMAIN);
        assert_int_equal(ctd_lobe_q(1.0, NAN, 2.0, 1.0, 0.5, &q), CTD_E_DOMAIN);
        assert_int_equal(ctd_lobe_q(1.0, 0.1, 2.0, -1.0, 0.5, &q), CTD_E_DOMAIN);
        assert_int_equal(ctd_lobe_q(1.0, 0.1, 2.0, 1.0, 0.5, NULL), CTD_E_INVAL);
    }
}

/* A small lobe table: p 4 nodes (+ pads), beta and c 2, u 4 (+ pads), q 48. */
static ctd_table *small_lobe(int threads, int dtype)
{
    static const char *const names[4] = {"p", "beta", "c", "u"};
    static const double lo[4] = {0.9, 0.06, 1.8, 0.5}, hi[4] = {1.6, 0.12, 2.6, 6.0};
    ctd_axis_override ov[4];
    ctd_gen_opts o;
    ctd_table *t = NULL;
    int a;
    memset(ov, 0, sizeof ov);
    for (a = 0; a < 4; a++) {
        ov[a].name = names[a];
        ov[a].lo = lo[a];
        ov[a].hi = hi[a];
        ov[a].n = a == 0 || a == 3 ? 4 : 2;
        ov[a].warp = -1;
    }
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.threads = threads;
    o.dtype = dtype;
    o.n_overrides = 4;
    o.overrides = ov;
    assert_ok(ctd_generate("lobe", &o, &t));
    return t;
}

static ctd_table *lobe_tab;

static int setup(void **state)
{
    (void)state;
    lobe_tab = small_lobe(0, CTD_F64);
    return lobe_tab == NULL;
}

static int teardown(void **state)
{
    (void)state;
    ctd_table_free(lobe_tab);
    return 0;
}

/* Threads do not change the bytes; the layout and metadata. */
static void test_generate(void **state)
{
    ctd_table *t1 = small_lobe(1, CTD_F64), *t = lobe_tab;
    ctd_axis ax = {0};
    (void)state;
    assert_int_equal(ctd_table_rank(t), 5);
    assert_int_equal(ctd_table_nchannels(t), 1);
    assert_string_equal(ctd_table_channel(t, 0), "ln_lobe");
    assert_ok(ctd_table_axis(t, 4, &ax));
    assert_string_equal(ax.name, "q");
    assert_int_equal(ax.n, 48);
    assert_int_equal(ctd_table_value_count(t), ctd_table_value_count(t1));
    assert_memory_equal(tvals(t), tvals(t1), ctd_table_value_count(t) * sizeof(double));
    assert_string_equal(ctd_table_meta_get(t, "method"), "exact");
    assert_non_null(ctd_table_meta_get(t, "form"));
    assert_non_null(ctd_table_meta_get(t, "error.lobe_rel.max"));
    assert_non_null(ctd_table_meta_get(t, "error.interp_rel.max"));
    assert_non_null(ctd_table_meta_get(t, "error.form_rel.max"));
    assert_non_null(ctd_table_meta_get(t, "error.energy_rel.max"));
    ctd_table_free(t1);
}

/* At nodes of (p, beta, c, u) only q is interpolated: the lobe there is the
 * form, which must agree with the direct quadrature of the convolution
 * (ctd_conv_direct, independent of the zonal series the generator used)
 * within 2% wherever C >= 1e-3 C(0) (the form's bound, docs/conv.md), and
 * at the q nodes themselves to 1e-6 (f64 values, series to ~1e-12). */
static void test_nodes_vs_direct(void **state)
{
    const ctd_table *t = lobe_tab;
    ctd_axis ax[4] = {{0}};
    int d, k, n = 0;
    (void)state;
    for (d = 0; d < 4; d++)
        assert_ok(ctd_table_axis(t, d, &ax[d]));
    for (k = 0; k < 6; k++) {
        double x[4], c0, lnn, th, got, ex, q;
        unsigned cl;
        int i;
        for (d = 0; d < 4; d++) {
            size_t lo = 0, hi = ax[d].n - 1;
            /* nodes inside the clamp range (not the pads) */
            while (ax[d].nodes[lo] < ax[d].clamp_lo)
                lo++;
            while (ax[d].nodes[hi] > ax[d].clamp_hi)
                hi--;
            x[d] = ax[d].nodes[lo + (size_t)(rnd() * (double)(hi - lo + 1)) % (hi - lo + 1)];
        }
        assert_ok(ctd_epd_log_norm(x[0], &lnn));
        lnn -= 2.0 * log(x[1]);
        assert_ok(ctd_conv_direct(0.0, x[0], x[1], x[2], x[3], &c0));
        for (i = 0; i < 8; i++) {
            ctd__lobe_pbc kc;
            ctd__lobe_mesh m;
            ctd__lobe_pbc_make(&kc, x[0], x[1], x[2]);
            ctd__lobe_mesh_make(&m, &kc, x[3]);
            if (i < 3) {
                /* a q node */
                th = ctd__lobe_theta(&m, (double)(5 + 13 * i) / 47.0);
            } else {
                th = HALF_PI * rnd() * rnd();
            }
            assert_ok(ctd_conv_direct(th, x[0], x[1], x[2], x[3], &ex));
            if (!(ex >= 1e-3 * c0))
                continue;
            assert_ok(ctd_lobe_lookup(t, x[0], x[1], x[2], x[3], th, &got, &cl));
            assert_int_equal(cl, 0);
            assert_ok(ctd_lobe_q(x[0], x[1], x[2], x[3], th, &q));
            ex *= exp(lnn);
            assert_close(got, ex, 0, i < 3 ? 1e-6 : 2e-2);
            n++;
        }
    }
    assert_true(n >= 20);
}

/* Between nodes, at random in-range points: the table's error against the
 * direct quadrature stays within its certificate's maximum (measured at
 * other points, against the zonal series) plus the quadratures' 1e-6. */
static void test_between_vs_certificate(void **state)
{
    const ctd_table *t = lobe_tab;
    double cmax = atof(ctd_table_meta_get(t, "error.lobe_rel.max")), worst = 0.0;
    ctd_axis ax[4] = {{0}};
    int d, k;
    (void)state;
    assert_true(cmax > 0.0 && cmax < 0.2);
    for (d = 0; d < 4; d++)
        assert_ok(ctd_table_axis(t, d, &ax[d]));
    for (k = 0; k < 6; k++) {
        double x[4], c0, lnn;
        int i;
        for (d = 0; d < 4; d++)
            x[d] = ax[d].clamp_lo + (ax[d].clamp_hi - ax[d].clamp_lo) * rnd();
        assert_ok(ctd_epd_log_norm(x[0], &lnn));
        lnn -= 2.0 * log(x[1]);
        assert_ok(ctd_conv_direct(0.0, x[0], x[1], x[2], x[3], &c0));
        for (i = 0; i < 6; i++) {
            double th = HALF_PI * rnd() * rnd(), ex, got;
            assert_ok(ctd_conv_direct(th, x[0], x[1], x[2], x[3], &ex));
            if (!(ex >= 1e-3 * c0))
                continue;
            assert_ok(ctd_lobe_lookup(t, x[0], x[1], x[2], x[3], th, &got, NULL));
            worst = fmax(worst, fabs(got / (ex * exp(lnn)) - 1.0));
        }
    }
    assert_true(worst <= 1.5 * cmax + 1e-6);
}

/* ctd_lobe_lookup (the table's cubic rule written out, rows of 4 float32
 * q values read in place) against the general rank-5 ctd_table_eval at the
 * same mesh coordinate, float64 and float32 tables, at random points inside
 * and beyond the axes (clamped): 1e-12 relative. */
static void test_lookup_vs_table_eval(void **state)
{
    ctd_table *tabs[2];
    int it, k, d;
    (void)state;
    tabs[0] = lobe_tab;
    tabs[1] = small_lobe(0, CTD_F32);
    for (it = 0; it < 2; it++) {
        const ctd_table *t = tabs[it];
        for (k = 0; k < 400; k++) {
            double x[5], v, lo[4], hi[4], tv;
            unsigned cl, tcl = 0;
            double th = HALF_PI * rnd();
            for (d = 0; d < 4; d++) {
                ctd_axis a = {0};
                assert_ok(ctd_table_axis(t, d, &a));
                lo[d] = a.clamp_lo;
                hi[d] = a.clamp_hi;
                /* 10% of the points beyond each end */
                x[d] = lo[d] + (hi[d] - lo[d]) * (1.2 * rnd() - 0.1);
            }
            if (x[3] < 0.0)
                x[3] = 0.0;
            assert_ok(ctd_lobe_lookup(t, x[0], x[1], x[2], x[3], th, &v, &cl));
            for (d = 0; d < 4; d++) {
                unsigned bit = x[d] < lo[d] || x[d] > hi[d] ? 1u << d : 0u;
                assert_int_equal(cl & (1u << d), bit);
                x[d] = x[d] < lo[d] ? lo[d] : x[d] > hi[d] ? hi[d] : x[d];
            }
            assert_ok(ctd_lobe_q(x[0], x[1], x[2], x[3], th, &x[4]));
            assert_ok(ctd_table_eval(t, x, &tv, &tcl));
            assert_int_equal(tcl, 0u);
            assert_close(v, exp(tv), 1e-300, 1e-12);
        }
    }
    ctd_table_free(tabs[1]);
}

/* Clamping, NaN, bad tables. */
static void test_lookup_edges(void **state)
{
    const ctd_table *t = lobe_tab;
    double v, w;
    unsigned cl;
    ctd_table *other;
    static const double xn[2] = {0.0, 1.0};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 2, xn);
    static const char *const ch[1] = {"v"};
    (void)state;
    assert_ok(ctd_lobe_lookup(t, 1.2, 0.08, 2.2, 1e3, 0.1, &v, &cl));
    assert_int_equal(cl, 1u << 3);
    assert_ok(ctd_lobe_lookup(t, 1.2, 0.08, 2.2, 6.0, 0.1, &w, NULL));
    assert_true(v == w);
    assert_ok(ctd_lobe_lookup(t, NAN, 0.08, 2.2, 1.0, 2.0, &v, &cl));
    assert_int_equal(cl, 1u | 1u << 4);
    assert_true(isfinite(v) && v > 0.0);
    assert_ok(ctd_lobe_lookup(t, 1.2, 0.08, 2.2, 1.0, NAN, &v, &cl));
    assert_int_equal(cl, 1u << 4);
    assert_int_equal(ctd_lobe_lookup(NULL, 1.2, 0.08, 2.2, 1.0, 0.1, &v, &cl), CTD_E_INVAL);
    assert_true(v == 0.0);
    assert_int_equal(ctd_lobe_lookup(t, 1.2, 0.08, 2.2, 1.0, 0.1, NULL, &cl), CTD_E_INVAL);
    assert_ok(ctd_table_create(&other, "conv", CTD_F64, 1, &ax, 1, ch));
    assert_int_equal(ctd_lobe_lookup(other, 1.2, 0.08, 2.2, 1.0, 0.1, &v, &cl), CTD_E_INVAL);
    ctd_table_free(other);
}

/* A dielectric with diffraction inside the small tables' ranges, c
 * uniform in [c0, c0 + dc]. */
static ctd_material lobe_material(double c0, double dc)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = 0.06 + 0.06 * rnd();
    m.p = 0.9 + 0.7 * rnd();
    m.sigma_s = 0.05;
    m.b = 1.0 + 2.0 * rnd();
    m.c = c0 + dc * rnd();
    m.eta = 1.5;
    return m;
}

#define NL 4
#define WL3 {0.45, 0.55, 0.65}

/* NL lanes, lane i with directions d[0..2][i] (wi) and d[3..5][i] (wo) and
 * its own beta, p, c (lb, lp, lc; NULL: the material's), on a plan for m
 * made with lobes | flags, against ctd_brdf_eval with the lane's material:
 * 1e-11 relative and the same clamp bits (into lcl). */
static void lanes_vs_eval(const ctd_brdf_tables *tb, const ctd_material *m, unsigned flags,
                          double d[6][NL], const double *lb, const double *lp, const double *lc,
                          unsigned *lcl)
{
    static const double wl[3] = WL3;
    ctd_brdf_plan *pl;
    ctd_brdf_lanes ln;
    double al[3 * NL], a2[3];
    int i, j, st[NL];
    memset(&ln, 0, sizeof ln);
    ln.size = sizeof ln;
    ln.n = NL;
    ln.dtype = CTD_F64;
    for (j = 0; j < 3; j++) {
        ln.wi[j] = d[j];
        ln.wo[j] = d[3 + j];
    }
    ln.beta = lb;
    ln.p = lp;
    ln.c = lc;
    assert_ok(ctd_brdf_plan_create(&pl, tb, m, 3, wl, CTD_LOBE_ALL | flags));
    assert_ok(ctd_brdf_plan_eval_lanes(pl, &ln, al, st, lcl));
    for (i = 0; i < NL; i++) {
        ctd_material mi = *m;
        double wi[3], wo[3];
        unsigned ecl;
        assert_int_equal(st[i], CTD_OK);
        mi.beta = lb != NULL ? lb[i] : m->beta;
        mi.p = lp != NULL ? lp[i] : m->p;
        mi.c = lc != NULL ? lc[i] : m->c;
        for (j = 0; j < 3; j++) {
            wi[j] = d[j][i];
            wo[j] = d[3 + j][i];
        }
        assert_ok(ctd_brdf_eval(tb, &mi, wi, wo, 3, wl, CTD_LOBE_ALL, a2, &ecl));
        for (j = 0; j < 3; j++)
            assert_close(al[3 * i + j], a2[j], 1e-300, 1e-11);
        assert_int_equal(lcl[i], ecl);
    }
    ctd_brdf_plan_free(pl);
}

/* The BRDF with the lobe table: ctd_brdf_eval (typed lookups), plans (the
 * (u, q) slice) and lanes (own beta, p: the typed lookups again) agree to
 * rounding, with their clamp bits; without the lobe table the value is the
 * fitted form's. */
static void test_brdf(void **state)
{
    const char *dir_env = getenv("CTD_TEST_DIR");
    char path[1024];
    ctd_file *cf = ctd_file_new();
    const ctd_table *conv;
    ctd_brdf_tables tb, tf;
    int k, differ = 0;
    (void)state;
    /* g1, renorm and conv of the committed compact set */
    snprintf(path, sizeof path, "%s/../tables/ctd-compact.ctd",
             dir_env && *dir_env ? dir_env : "tests");
    assert_non_null(cf);
    assert_ok(ctd_file_read(cf, path));
    conv = ctd_file_get(cf, "conv");
    memset(&tb, 0, sizeof tb);
    tb.size = sizeof tb;
    tb.g1 = ctd_file_get(cf, "g1");
    tb.renorm = ctd_file_get(cf, "renorm");
    tb.conv = conv;
    tb.lobe = lobe_tab;
    tf = tb;
    tf.lobe = NULL;
    for (k = 0; k < 40; k++) {
        ctd_material m;
        ctd_brdf_plan *pl;
        double wl[3] = WL3, wi[3], wo[3], a0[3], a1[3], a2[3], fit[3];
        double ti = 1.3 * rnd(), to = 1.3 * rnd(), ph = 3.1 * rnd();
        double d[6][NL], lb[NL], lp[NL], lc[NL];
        unsigned cl, lcl[NL];
        int i, j;
        m = lobe_material(1.8, 0.8);
        wi[0] = sin(ti);
        wi[1] = 0.0;
        wi[2] = cos(ti);
        wo[0] = sin(to) * cos(ph);
        wo[1] = sin(to) * sin(ph);
        wo[2] = cos(to);
        assert_ok(ctd_brdf_eval(&tb, &m, wi, wo, 3, wl, CTD_LOBE_DIFFRACTION, a0, &cl));
        assert_ok(ctd_brdf_eval(&tf, &m, wi, wo, 3, wl, CTD_LOBE_DIFFRACTION, fit, NULL));
        assert_ok(ctd_brdf_plan_create(&pl, &tb, &m, 3, wl, CTD_LOBE_ALL));
        assert_ok(ctd_brdf_plan_eval(pl, wi, wo, a1, NULL));
        assert_ok(ctd_brdf_eval(&tb, &m, wi, wo, 3, wl, CTD_LOBE_ALL, a2, NULL));
        for (j = 0; j < 3; j++) {
            assert_true(isfinite(a0[j]) && a0[j] >= 0.0);
            assert_close(a1[j], a2[j], 1e-300, 1e-11);
            if (fabs(a0[j] - fit[j]) > 1e-3 * a0[j])
                differ++;
        }
        /* lanes: own beta and p; own beta beyond the lobe table's range
         * (clamped); own c; the plan's material.  On plans made with
         * CTD_PLAN_LANES (odd k) the lanes that keep c read the lobe slice
         * pre-summed over c, the others the table */
        for (i = 0; i < NL; i++) {
            for (j = 0; j < 3; j++) {
                d[j][i] = wi[j];
                d[3 + j][i] = wo[j];
            }
            lb[i] = m.beta;
            lp[i] = m.p;
            lc[i] = m.c;
        }
        lb[0] = m.beta * 1.1;
        lp[0] = m.p * 0.95;
        lb[1] = 0.2;
        lc[2] = m.c + 0.1;
        lanes_vs_eval(&tb, &m, k % 2 ? CTD_PLAN_LANES : 0u, d, lb, lp, lc, lcl);
        assert_true(lcl[1] & CTD_BRDF_CONV); /* beta beyond the lobe table's range */
        ctd_brdf_plan_free(pl);
    }
    assert_true(differ > 20); /* the lobe table is what was used */
    /* a table of another kind in the lobe slot */
    {
        ctd_material m;
        double wl = 0.5, wi[3] = {0.3, 0.0, 0.95}, wo[3] = {-0.3, 0.1, 0.95}, out;
        memset(&m, 0, sizeof m);
        m.size = sizeof m;
        m.beta = 0.1;
        m.p = 1.0;
        m.sigma_s = 0.05;
        m.b = 2.0;
        m.c = 2.0;
        m.eta = 1.5;
        tb.lobe = conv;
        assert_int_equal(ctd_brdf_eval(&tb, &m, wi, wo, 1, &wl, CTD_LOBE_ALL, &out, NULL),
                         CTD_E_INVAL);
    }
    ctd_file_free(cf);
}

static void spiky_axis(ctd_axis *ax, const char *name, int warp, double wa, size_t n,
                       const double *nodes, double lo, double hi, int interp)
{
    memset(ax, 0, sizeof *ax);
    ax->size = sizeof *ax;
    ax->name = name;
    ax->unit = "1";
    ax->warp = warp;
    ax->warp_a = wa;
    ax->n = n;
    ax->nodes = nodes;
    ax->clamp_lo = lo;
    ax->clamp_hi = hi;
    ax->rel_axis = -1;
    ax->interp = interp;
}

/* A lobe table of the shipped layout (every axis cubic; p uniform in -1/p,
 * beta in ln beta, c in ln(c - 0.9), u in ln(u + 0.5) from 0, q uniform;
 * nodes beyond the clamp range), nearly flat, with spikes where the
 * limiter cuts the cubic: along q every 7th node, along c node 2; u and q
 * linear when interp_uq is 1. */
static ctd_table *spiky_lobe(int interp_uq)
{
    enum { NP = 6, NB = 5, NC = 5, NU = 9, NQ = 48 };
    static const char *const ch[1] = {CTD__LOBE_CHANNEL};
    static double nodes[5][NQ];
    ctd_axis ax[5];
    ctd_table *t = NULL;
    double *v;
    size_t i, n;
    int k;
    for (k = 0; k < NP; k++)
        nodes[0][k] = -1.0 / (-1.0 / 0.7 + k * (1.0 / 0.7 - 1.0 / 2.5) / (NP - 1));
    nodes[0][0] = 0.7;
    nodes[0][NP - 1] = 2.5;
    for (k = 0; k < NB; k++)
        nodes[1][k] = exp(log(0.03) + k * (log(0.3) - log(0.03)) / (NB - 1));
    for (k = 0; k < NC; k++)
        nodes[2][k] = 0.9 + exp(log(1.2 - 0.9) + k * (log(3.5 - 0.9) - log(1.2 - 0.9)) / (NC - 1));
    for (k = 0; k < NU; k++)
        nodes[3][k] = exp(log(0.5) + k * 0.4) - 0.5;
    nodes[3][0] = 0.0;
    for (k = 0; k < NQ; k++)
        nodes[4][k] = (double)k / (NQ - 1);
    spiky_axis(&ax[0], "p", CTD_WARP_RECIPROCAL, 0.0, NP, nodes[0], 0.9, 2.0, 3);
    spiky_axis(&ax[1], "beta", CTD_WARP_LOG, 0.0, NB, nodes[1], 0.05, 0.2, 3);
    spiky_axis(&ax[2], "c", CTD_WARP_LOG, -0.9, NC, nodes[2], 1.5, 3.0, 3);
    spiky_axis(&ax[3], "u", CTD_WARP_LOG, 0.5, NU, nodes[3], 0.0, 8.0, interp_uq);
    spiky_axis(&ax[4], "q", CTD_WARP_LINEAR, 0.0, NQ, nodes[4], 0.0, 1.0, interp_uq);
    assert_ok(ctd_table_create(&t, "lobe", CTD_F64, 5, ax, 1, ch));
    v = ctd_table_values(t);
    assert_non_null(v);
    n = ctd_table_value_count(t);
    for (i = 0; i < n; i++) {
        size_t iq = i % NQ, ic = i / (NQ * NU) % NC;
        v[i] = -2.0 + 0.05 * sin(0.37 * (double)i) + (iq % 7 == 3 ? 3.0 : 0.0) +
               (ic == 2 ? 2.0 : 0.0);
    }
    return t;
}

/* Lanes on spiky_lobe, cubic and with u and q linear: the plan's material
 * (the plan's slice) and texture lanes (own beta and p) on plans made with
 * CTD_PLAN_LANES (for the cubic table: the slice pre-summed over c, the
 * limiter's range from its per-position minima and maxima) and without (the
 * table) against ctd_brdf_eval, 1e-11 relative with the same clamp bits,
 * for plans with c inside the table and clamped. */
static void test_lanes_limiter(void **state)
{
    const char *dir_env = getenv("CTD_TEST_DIR");
    char path[1024];
    ctd_file *cf = ctd_file_new();
    ctd_table *sp[2];
    ctd_brdf_tables tb;
    size_t i;
    int k;
    (void)state;
    snprintf(path, sizeof path, "%s/../tables/ctd-compact.ctd",
             dir_env && *dir_env ? dir_env : "tests");
    assert_non_null(cf);
    assert_ok(ctd_file_read(cf, path));
    memset(&tb, 0, sizeof tb);
    tb.size = sizeof tb;
    tb.g1 = ctd_file_get(cf, "g1");
    tb.renorm = ctd_file_get(cf, "renorm");
    tb.conv = ctd_file_get(cf, "conv");
    sp[0] = spiky_lobe(3);
    sp[1] = spiky_lobe(1);
    for (k = 0; k < 48; k++) {
        ctd_material m;
        double d[6][NL], lb[NL], lp[NL];
        unsigned lcl[NL];
        tb.lobe = sp[k / 24];
        m = lobe_material(1.5, 1.5);
        if (k % 6 == 5)
            m.c = 3.2; /* beyond the table's c: clamped */
        for (i = 0; i < NL; i++) {
            double ti = 1.3 * rnd(), to = 1.3 * rnd(), ph = 3.1 * rnd();
            d[0][i] = sin(ti), d[1][i] = 0.0, d[2][i] = cos(ti);
            d[3][i] = sin(to) * cos(ph), d[4][i] = sin(to) * sin(ph), d[5][i] = cos(to);
            lb[i] = i == 0 ? m.beta : 0.04 + 0.2 * rnd();
            lp[i] = i == 0 ? m.p : 0.8 + 1.4 * rnd();
        }
        lanes_vs_eval(&tb, &m, k % 2 ? CTD_PLAN_LANES : 0u, d, lb, lp, NULL, lcl);
    }
    ctd_table_free(sp[0]);
    ctd_table_free(sp[1]);
    ctd_file_free(cf);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mesh),
        cmocka_unit_test(test_generate),
        cmocka_unit_test(test_nodes_vs_direct),
        cmocka_unit_test(test_between_vs_certificate),
        cmocka_unit_test(test_lookup_vs_table_eval),
        cmocka_unit_test(test_lookup_edges),
        cmocka_unit_test(test_brdf),
        cmocka_unit_test(test_lanes_limiter),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
