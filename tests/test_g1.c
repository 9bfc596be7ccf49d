/*
 * test_g1.c - Smith G1 of the EPD (src/physics/g1.c): Lambda against the p = 1
 * closed form and its asymptotic series, the PHYSICS.md reference table,
 * independent high-precision values, the t -> inf asymptotics, bad input;
 * the g1 generator (hp17 nodes, relative default/compact layouts, tol mode,
 * overrides, thread-count independence) and ctd_g1_eval.
 */
#include "ctd_test.h"

#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* p = 1: Lambda = exp(-nu^2)/(2 nu sqrt(pi)) - erfc(nu)/2, nu = 1/t. */
static double lambda_beckmann(double t)
{
    double nu = 1.0 / t;
    return exp(-nu * nu) / (2.0 * nu * sqrt(PI)) - 0.5 * erfc(nu);
}

/* Same for large nu from erfc's asymptotic series, no cancellation:
 * Lambda = exp(-nu^2)/(2 nu sqrt(pi)) * sum_{k>=1} (-1)^(k+1) (2k-1)!! / (2 nu^2)^k */
static double lambda_beckmann_series(double t)
{
    double nu = 1.0 / t, x = 1.0 / (2.0 * nu * nu), term = 1.0, s = 0.0;
    int k;
    for (k = 1; k <= 12; k++) {
        term *= (2.0 * k - 1.0) * x;
        s += (k % 2 ? 1.0 : -1.0) * term;
    }
    return exp(-nu * nu) / (2.0 * nu * sqrt(PI)) * s;
}

static void test_beckmann(void **state)
{
    static const double ts[] = {0.31, 0.5, 0.77, 1.0, 1.4, 3.0, 10.0, 97.0, 1234.5, 9.9e6};
    static const double small[] = {0.05, 0.031, 0.08, 0.1};
    size_t i;
    double v, g;
    (void)state;
    for (i = 0; i < sizeof ts / sizeof ts[0]; i++) {
        assert_ok(ctd_g1_lambda(ts[i], 1.0, &v));
        assert_close(v, lambda_beckmann(ts[i]), 0, 2e-13);
        assert_ok(ctd_g1_direct(ts[i], 1.0, &g));
        assert_close(g, 1.0 / (1.0 + lambda_beckmann(ts[i])), 0, 2e-13);
    }
    for (i = 0; i < sizeof small / sizeof small[0]; i++) {
        assert_ok(ctd_g1_lambda(small[i], 1.0, &v));
        assert_close(v, lambda_beckmann_series(small[i]), 0, 5e-13);
    }
}

/* PHYSICS.md section 5 (printed with 7 to 10 digits).  Its entry
 * Lambda(0.5, p = 5) = 4.3e-455 is below the double range (and two
 * independent mpmath evaluations give 6.254e-455): we return 0. */
static void test_physics_table(void **state)
{
    static const double ts[4] = {0.5, 1.0, 2.0, 10.0};
    static const double ps[5] = {0.2, 0.5, 1.0, 2.0, 5.0};
    static const double ref[4][5] = {
        {11.92605516, 0.05812694111, 2.445056787e-4, 1.050254333e-11, 0.0},
        {24.32692486, 0.2786892124, 0.02512727083, 0.002826910177, 2.0190148e-4},
        {49.14093056, 0.8496290667, 0.1996412284, 0.09802577293, 0.07576314591},
        {247.6836909, 5.882066746, 2.349110475, 1.733209446, 1.607179142}};
    int i, j;
    double v;
    (void)state;
    for (i = 0; i < 4; i++)
        for (j = 0; j < 5; j++) {
            assert_ok(ctd_g1_lambda(ts[i], ps[j], &v));
            if (ref[i][j] == 0.0)
                assert_close(v, 0.0, 0, 0);
            else if (i == 1 && j == 4) /* printed with 8 digits */
                assert_close(v, ref[i][j], 0, 3e-8);
            else
                assert_close(v, ref[i][j], 0, 1e-9);
        }
}

/* Independent values: mpmath at 30 digits of the polar integral
 * (2k/mu) int_mu^inf exp(-r^2p) r (sqrt(r^2-mu^2) - mu acos(mu/r)) dr by
 * tanh-sinh on breakpoints (docs/g1.md, "reference values"). */
static void test_mpmath_values(void **state)
{
    static const struct {
        double t, p, lam;
    } ref[] = {
        {0.05, 0.05, 1156816116897.1700494},
        {1.3, 0.05, 30077219039338.920642},
        {900000.0, 0.05, 20822690104158059733.0},
        {0.45, 0.07, 97219466.417393456876},
        {11, 0.07, 2376475857.4807282682},
        {0.001, 0.13, 1.1669203671890318078},
        {1.0, 0.13, 1522.1747990670336289},
        {4000.0, 0.13, 6090697.5410021030782},
        {0.2, 0.3, 0.23556566620622135084},
        {3.7, 0.3, 9.6881636294136355536},
        {30000000.0, 0.3, 82494615.86768266051},
        {0.9, 0.77, 0.043096751775528980417},
        {150, 0.77, 51.581404729241784364},
        {1.3, 1.0, 0.064606947298307919176},
        {900000.0, 1.0, 253884.81259680376778},
        {0.45, 1.6, 8.6808038484678640012e-10},
        {11, 1.6, 2.0677676436291019046},
        {1.0, 2.9, 0.00094131076550996266718},
        {4000.0, 2.9, 843.7739801679029256},
        {3.7, 4.1, 0.35830990544711203359},
        {30000000.0, 4.1, 6239827.2904641166964},
        {0.9, 5.0, 6.0261041549463059814e-6},
        {150, 5.0, 30.615629427135614131},
    };
    size_t i;
    double v;
    (void)state;
    for (i = 0; i < sizeof ref / sizeof ref[0]; i++) {
        assert_ok(ctd_g1_lambda(ref[i].t, ref[i].p, &v));
        assert_close(v, ref[i].lam, 0, 1e-12);
    }
}

static double m1(double p)
{
    return exp(lgamma(1.5 / p) - lgamma(1.0 / p)) / PI;
}

static void test_asymptotics(void **state)
{
    static const double ps[] = {0.05, 0.11, 0.5, 1.0, 2.2, 5.0};
    size_t i;
    double v, g, prev;
    (void)state;
    for (i = 0; i < sizeof ps / sizeof ps[0]; i++) {
        double p = ps[i], n, p20, t;
        /* t -> inf: Lambda = t M1 - 1/2 + P2(0)/(2t) + o(1/t) */
        assert_ok(ctd_epd_norm(p, &n));
        p20 = 2.0 * n * tgamma(1.0 + 0.5 / p);
        for (t = 1e5; t <= 1e12; t *= 31.0) {
            assert_ok(ctd_g1_lambda(t, p, &v));
            assert_close(v, t * m1(p) - 0.5 + p20 / (2.0 * t), 0, 2e-13);
        }
        /* continuity across the switch to the asymptotic form at t = 1e8 */
        {
            double a, b;
            assert_ok(ctd_g1_lambda(nextafter(1e8, 0.0), p, &a));
            assert_ok(ctd_g1_lambda(1e8, p, &b));
            assert_close(a, b, 0, 1e-13);
        }
        /* t -> 0: Lambda vanishes faster than any power, G1 -> 1 */
        assert_ok(ctd_g1_lambda(1e-30, p, &v));
        assert_true(v < 1e-200 || p < 0.1);
        assert_ok(ctd_g1_direct(0.0, p, &g));
        assert_close(g, 1.0, 0, 0);
        /* monotone in t, G1 in [0, 1] */
        prev = 0.0;
        for (t = 1e-3; t < 1e10; t *= 1.9) {
            assert_ok(ctd_g1_lambda(t, p, &v));
            assert_true(v >= prev);
            prev = v;
            assert_ok(ctd_g1_direct(t, p, &g));
            assert_true(g >= 0.0 && g <= 1.0);
            assert_close(g, 1.0 / (1.0 + v), 0, 1e-14);
        }
        /* huge finite t: G1 ~ 1/(t M1), no overflow; Lambda overflows */
        assert_ok(ctd_g1_direct(1e300, p, &g));
        assert_close(g, 1e-300 / m1(p), 1e-322, 1e-12); /* denormal at p = 0.05 */
        assert_ok(ctd_g1_direct(HUGE_VAL, p, &g));
        assert_close(g, 0.0, 0, 0);
        assert_int_equal(ctd_g1_lambda(HUGE_VAL, p, &v), CTD_E_DOMAIN);
        assert_close(v, 0.0, 0, 0);
    }
    assert_int_equal(ctd_g1_lambda(1e300, 0.05, &v), CTD_E_DOMAIN);
    assert_ok(ctd_g1_lambda(5e-324, 0.05, &v));
    assert_close(v, 0.0, 0, 0);
}

static void test_bad_input(void **state)
{
    double v = 1.0;
    (void)state;
    assert_int_equal(ctd_g1_lambda(NAN, 1.0, &v), CTD_E_INVAL);
    assert_close(v, 0.0, 0, 0);
    v = 1.0;
    assert_int_equal(ctd_g1_direct(-1.0, 1.0, &v), CTD_E_INVAL);
    assert_close(v, 0.0, 0, 0);
    assert_int_equal(ctd_g1_direct(1.0, 0.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd_g1_direct(1.0, -2.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd_g1_direct(1.0, NAN, &v), CTD_E_INVAL);
    assert_int_equal(ctd_g1_lambda(1.0, 0.049, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_g1_direct(1.0, 5.01, &v), CTD_E_DOMAIN);
    assert_close(v, 0.0, 0, 0);
    assert_int_equal(ctd_g1_direct(1.0, 1.0, NULL), CTD_E_INVAL);
    assert_ok(ctd_g1_direct(1.0, 0.05, &v));
    assert_ok(ctd_g1_direct(1.0, 5.0, &v));
}

/* ---- generator ---- */

static double meta_num(const ctd_table *t, const char *key)
{
    const char *s = ctd_table_meta_get(t, key);
    assert_non_null(s);
    return strtod(s, NULL);
}

static void test_gen_hp17(void **state)
{
    ctd_table *t = gen_table("g1", "hp17", 2, 0.0, 0, NULL);
    ctd_axis ap = {0}, at = {0};
    const double *v = tvals(t);
    size_t r, s;
    (void)state;
    assert_string_equal(ctd_table_id(t), "g1");
    assert_int_equal(ctd_table_rank(t), 2);
    assert_int_equal(ctd_table_nchannels(t), 1);
    assert_string_equal(ctd_table_channel(t, 0), "g1");
    assert_ok(ctd_table_axis(t, 0, &ap));
    assert_ok(ctd_table_axis(t, 1, &at));
    assert_string_equal(ap.name, "p");
    assert_string_equal(at.name, "t");
    assert_int_equal(ap.n, 100);
    assert_int_equal(at.n, 1000);
    assert_int_equal(ap.warp, CTD_WARP_RECIPROCAL);
    assert_int_equal(at.warp, CTD_WARP_EXPINVPOW);
    assert_close(at.warp_a, 20.0, 0, 0);
    assert_int_equal(at.rel_n, 0);
    for (r = 0; r < 100; r++)
        assert_close(ap.nodes[r], 5.0 / (100.0 - (double)r), 0, 0);
    for (s = 1; s < 1000; s++) /* node 999 - s holds column s */
        assert_close(at.nodes[999 - s], pow(-log1p(-(double)s / 1000.0), -20.0), 0,
                     1e-13);
    assert_true(isinf(at.nodes[999]));
    for (r = 0; r < 100; r += 11) {
        double g;
        assert_close(v[r * 1000 + 999], 0.0, 0, 0);
        for (s = 0; s < 999; s += 97) {
            assert_ok(ctd_g1_direct(at.nodes[s], ap.nodes[r], &g));
            assert_close(v[r * 1000 + s], g, 0, 0);
        }
    }
    /* the recorded error is measured, large for HP17's layout */
    assert_true(meta_num(t, "error.max_abs.g1") > 1e-4);
    assert_true(meta_num(t, "error.points") > 5e4);
    assert_non_null(ctd_table_meta_get(t, "error.method"));
    assert_non_null(ctd_table_meta_get(t, "quadrature"));
    /* lookups: t = 0 is below the first node (1.6e-17): clamped */
    {
        double g;
        unsigned cl;
        assert_ok(ctd_g1_eval(t, 1.0, 0.0, 0, &g, &cl));
        assert_int_equal(cl, 2u);
        assert_close(g, 1.0, 1e-15, 0);
        assert_ok(ctd_g1_eval(t, 1.0, 0.0, CTD_FALLBACK_DIRECT, &g, &cl));
        assert_int_equal(cl, 2u);
        assert_close(g, 1.0, 0, 0);
        assert_ok(ctd_g1_eval(t, 0.5, HUGE_VAL, 0, &g, &cl));
        assert_int_equal(cl, 0u);
        assert_close(g, 0.0, 0, 0);
    }
    ctd_table_free(t);
}

static int encode_equal(ctd_table *a, ctd_table *b)
{
    ctd_file *fa = ctd_file_new(), *fb = ctd_file_new();
    void *ba = NULL, *bb = NULL;
    size_t la = 0, lb = 0;
    int eq;
    assert_ok(ctd_file_add(fa, a));
    assert_ok(ctd_file_add(fb, b));
    assert_ok(ctd_file_encode(fa, &ba, &la));
    assert_ok(ctd_file_encode(fb, &bb, &lb));
    eq = la == lb && memcmp(ba, bb, la) == 0;
    free(ba);
    free(bb);
    ctd_file_free(fa);
    ctd_file_free(fb);
    return eq;
}

static void test_gen_compact(void **state)
{
    ctd_table *t1 = gen_table("g1", "compact", 1, 0.0, 0, NULL), *t2 = gen_table("g1", "compact", 2, 0.0, 0, NULL);
    ctd_axis at = {0};
    double err;
    unsigned long long seed = 7;
    int k;
    (void)state;
    err = meta_num(t1, "error.max_abs.g1");
    assert_true(err > 0.0 && err <= 1e-4);
    assert_close(meta_num(t1, "tolerance"), 1e-4, 0, 1e-12);
    assert_ok(ctd_table_axis(t1, 1, &at));
    assert_true(at.rel_n > 0);
    assert_int_equal(at.rel_axis, 0);
    assert_int_equal(at.warp, CTD_WARP_RATIONAL);
    assert_true(isinf(at.nodes[at.n - 1]));
    assert_close(at.nodes[0], 0.0, 0, 0);
    /* random points, not the measured cell centres: within twice the
     * recorded maximum (a sampled maximum, not a bound) */
    for (k = 0; k < 300; k++) {
        double u1, u2, p, t, g, d;
        unsigned cl;
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        u1 = (double)(seed >> 11) / 9007199254740992.0;
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        u2 = (double)(seed >> 11) / 9007199254740992.0;
        p = 0.05 * pow(100.0, u1);
        t = pow(10.0, -15.0 + 20.0 * u2);
        assert_ok(ctd_g1_eval(t1, p, t, 0, &g, &cl));
        assert_int_equal(cl, 0u);
        assert_ok(ctd_g1_direct(t, p, &d));
        assert_close(g, d, 2.0 * err, 0);
    }
    /* out of range p: clamped; with fallback the direct evaluator decides */
    {
        double g;
        unsigned cl;
        assert_ok(ctd_g1_eval(t1, 7.0, 1.0, 0, &g, &cl));
        assert_int_equal(cl, 1u);
        assert_int_equal(ctd_g1_eval(t1, 7.0, 1.0, CTD_FALLBACK_DIRECT, &g, &cl), CTD_E_DOMAIN);
        assert_close(g, 0.0, 0, 0);
        assert_int_equal(ctd_g1_eval(t1, NAN, 1.0, 0, &g, &cl), CTD_E_INVAL);
        assert_int_equal(ctd_g1_eval(NULL, 1.0, 1.0, 0, &g, &cl), CTD_E_INVAL);
    }
    /* a table that is not g1 is refused */
    {
        double n0[2] = {0.05, 5.0}, n1[2] = {0.0, 1.0}, g;
        const char *ch[1] = {"g1"};
        ctd_axis ax[2] = {{0}};
        ctd_table *other = NULL;
        memset(ax, 0, sizeof ax);
        ax[0].name = "p";
        ax[0].unit = "1";
        ax[0].n = 2;
        ax[0].nodes = n0;
        ax[0].clamp_lo = ax[0].clamp_hi = NAN;
        ax[1] = ax[0];
        ax[1].name = "t";
        ax[1].nodes = n1;
        assert_ok(ctd_table_create(&other, "renorm", CTD_F64, 2, ax, 1, ch));
        assert_int_equal(ctd_g1_eval(other, 1.0, 0.5, 0, &g, NULL), CTD_E_INVAL);
        ctd_table_free(other);
    }
    /* bytes independent of the thread count (the files take ownership) */
    assert_true(encode_equal(t1, t2));
}

static void test_gen_tol_and_overrides(void **state)
{
    ctd_axis_override ov[2];
    ctd_table *t;
    ctd_axis ap = {0}, at = {0};
    ctd_gen_opts o;
    (void)state;
    /* tol mode: compact misses 4e-5, so the counts grow until it is met */
    t = gen_table("g1", "compact", 0, 4e-5, 0, NULL);
    assert_true(meta_num(t, "error.max_abs.g1") <= 4e-5);
    assert_close(meta_num(t, "tolerance"), 4e-5, 0, 1e-12);
    assert_ok(ctd_table_axis(t, 0, &ap));
    assert_true(ap.n > 38);
    ctd_table_free(t);
    /* per-axis overrides on the default layout */
    memset(ov, 0, sizeof ov);
    ov[0].name = "p";
    ov[0].lo = 0.5;
    ov[0].hi = 2.0;
    ov[0].n = 9;
    ov[0].warp = -1;
    ov[1].name = "t";
    ov[1].lo = NAN;
    ov[1].hi = NAN;
    ov[1].n = 17;
    ov[1].warp = -1;
    t = gen_table("g1", "default", 2, 0.0, 2, ov);
    assert_ok(ctd_table_axis(t, 0, &ap));
    assert_ok(ctd_table_axis(t, 1, &at));
    assert_int_equal(ap.n, 9);
    assert_int_equal(at.n, 17);
    assert_close(ap.nodes[0], 0.5, 0, 0);
    assert_close(ap.nodes[8], 2.0, 0, 0);
    assert_int_equal(ap.warp, CTD_WARP_RATIONAL); /* the preset warp, kept */
    assert_true(meta_num(t, "error.max_abs.g1") > 0.0);
    ctd_table_free(t);
    /* outside the direct evaluator's p range */
    ov[0].lo = 0.01;
    ctd_gen_opts_init(&o);
    o.n_overrides = 1;
    o.overrides = ov;
    t = NULL;
    assert_int_equal(ctd_generate("g1", &o, &t), CTD_E_DOMAIN);
    assert_null(t);
    o.n_overrides = 0;
    o.method = "hp17-cpp";
    assert_int_equal(ctd_generate("g1", &o, &t), CTD_E_UNSUPPORTED);
}

/* CTD_GEN_PLAN: the axes, nodes, channels and size of the generated table,
 * zero values, no error measured; the lists of ctd_gen_axes/methods. */
static void test_gen_plan(void **state)
{
    static const char *const cases[][2] = {{"g1", "compact"}, {"renorm", "compact"},
                                           {"g1", "hp17"}};
    const char *const *ax;
    char why[200];
    size_t c, i;
    (void)state;
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        ctd_gen_opts o;
        ctd_table *real = NULL, *plan = NULL;
        int d;
        ctd_gen_opts_init(&o);
        o.range = cases[c][1];
        o.dtype = CTD_F32;
        assert_ok(ctd_generate(cases[c][0], &o, &real));
        o.flags = CTD_GEN_PLAN;
        assert_ok(ctd_generate(cases[c][0], &o, &plan));
        assert_int_equal(ctd_table_rank(plan), ctd_table_rank(real));
        assert_int_equal(ctd_table_nchannels(plan), ctd_table_nchannels(real));
        assert_int_equal(ctd_table_dtype(plan), ctd_table_dtype(real));
        assert_int_equal(ctd_table_value_count(plan), ctd_table_value_count(real));
        for (d = 0; d < ctd_table_rank(real); d++) {
            ctd_axis a = {0}, b = {0};
            assert_ok(ctd_table_axis(real, d, &a));
            assert_ok(ctd_table_axis(plan, d, &b));
            assert_string_equal(a.name, b.name);
            assert_int_equal(a.n, b.n);
            assert_int_equal(a.warp, b.warp);
            assert_int_equal(a.interp, b.interp);
            assert_memory_equal(a.nodes, b.nodes, a.n * sizeof(double));
        }
        assert_non_null(ctd_table_meta_get(plan, "plan"));
        assert_null(ctd_table_meta_get(real, "plan"));
        assert_null(ctd_table_meta_get(plan, "error.points"));
        assert_non_null(ctd_table_meta_get(real, "error.points"));
        assert_string_equal(ctd_table_meta_get(plan, "preset.target"),
                            ctd_table_meta_get(real, "preset.target"));
        ctd_table_free(real);
        ctd_table_free(plan);
    }
    {
        ctd_gen_opts o;
        ctd_table *t = NULL;
        ctd_gen_opts_init(&o);
        o.flags = 2;
        o.detail = why;
        o.detail_size = sizeof why;
        assert_int_equal(ctd_generate("g1", &o, &t), CTD_E_INVAL);
        assert_null(t);
        assert_non_null(strstr(why, "flags"));
    }
    /* the one list of axes and methods, which ctd_generate checks */
    for (c = 0; ctd_gen_tables()[c] != NULL; c++) {
        const char *id = ctd_gen_tables()[c];
        assert_non_null(ctd_gen_axes(id));
        assert_non_null(ctd_gen_methods(id));
        assert_non_null(ctd_gen_methods(id)[0]);
    }
    assert_int_equal(c, 4);
    assert_string_equal(ctd_gen_tables()[3], "lobe");
    assert_string_equal(ctd_gen_axes("lobe")[4], "q");
    assert_string_equal(ctd_gen_methods("lobe")[0], "exact");
    ax = ctd_gen_axes("renorm");
    assert_string_equal(ax[0], "sin_theta");
    assert_string_equal(ax[1], "b");
    assert_string_equal(ax[2], "c");
    assert_null(ax[3]);
    assert_string_equal(ctd_gen_methods("conv")[0], "energy"); /* the default */
    assert_null(ctd_gen_axes("brdf"));
    assert_null(ctd_gen_methods(NULL));
    for (ax = ctd_gen_axes("g1"), i = 0; ax[i] != NULL; i++) {
        ctd_axis_override ov = {NULL, NAN, NAN, 0, -1, 0.0, 0};
        ctd_gen_opts o;
        ctd_table *t = NULL;
        ov.name = ax[i];
        ctd_gen_opts_init(&o);
        o.n_overrides = 1;
        o.overrides = &ov;
        o.flags = CTD_GEN_PLAN;
        assert_ok(ctd_generate("g1", &o, &t));
        ctd_table_free(t);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_beckmann),
        cmocka_unit_test(test_physics_table),
        cmocka_unit_test(test_mpmath_values),
        cmocka_unit_test(test_asymptotics),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_gen_hp17),
        cmocka_unit_test(test_gen_compact),
        cmocka_unit_test(test_gen_tol_and_overrides),
        cmocka_unit_test(test_gen_plan),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
