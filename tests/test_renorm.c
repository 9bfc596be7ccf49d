/*
 * test_renorm.c - ctd_sigma_rel2, ctd_renorm_eval and the renorm generator.
 *
 * Independent checks of the direct evaluator:
 *  - PHYSICS.md 5 reference values;
 *  - s = 0 closed form T = 1 - (1 + B^2)^(-k), k = (c-1)/2;
 *  - c = 3 closed form for every s: (1 + B^2 |g|^2)^(-2) is the area element
 *    of the unit sphere under stereographic projection of z = B g (times
 *    1/4), discs map to spherical caps, so T = sin^2(alpha/2) with the cap's
 *    angular radius alpha = atan(B(1+s)) + atan(B(1-s));
 *  - small-B expansion T = k B^2 [1 - (c+1)/2 B^2 (s^2 + 1/2)] + O(B^6);
 *  - the shell (radial) form T = f(B(1-s)) + (1/pi) int_{1-s}^{1+s} f'(r)
 *    theta(r) dr, theta(r) = acos((r^2 + s^2 - 1)/(2 r s)), a different
 *    reduction of the disc integral, by brute-force composite Simpson.
 */
#include "ctd_test.h"

#include <stdlib.h>
#include <string.h>

static const double PI = 3.14159265358979323846;

static double direct(double s, double b, double c, double tol)
{
    double v = -1.0;
    int rc = ctd_sigma_rel2(s, b, c, tol, &v);
    if (rc != CTD_OK) {
        print_error("ctd_sigma_rel2(%.17g, %.17g, %.17g) = %d\n", s, b, c, rc);
        fail();
    }
    return v;
}

/* Deterministic uniform in [0, 1). */
static double urand(uint64_t *st)
{
    uint64_t z = (*st += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static void test_reference_values(void **state)
{
    (void)state;
    assert_close(direct(0, 1, 2, 0), 0.292893218813, 0, 1e-11);
    assert_close(direct(0.5, 1, 2, 0), 0.260553122232, 0, 1e-11);
    assert_close(direct(0.5, 10, 1.5, 0), 0.655314542343, 0, 1e-11);
    assert_close(direct(0.9, 100, 3, 0), 0.997249856143, 0, 1e-11);
    assert_close(direct(0.3, 0.1, 5, 0), 0.0196521477187, 0, 1e-11);
    assert_close(direct(0.99, 1000, 1.01, 0), 0.0480805259344, 0, 1e-11);
}

static void test_s0_closed_form(void **state)
{
    static const double bs[] = {0.01, 0.37, 1.0, 13.0, 1e4};
    static const double cs[] = {1.0 + 1e-9, 1.001, 2.5, 60.0, 200.0};
    size_t i, j;
    (void)state;
    for (i = 0; i < 5; i++)
        for (j = 0; j < 5; j++) {
            double k = 0.5 * (cs[j] - 1.0), L = log1p(bs[i] * bs[i]);
            /* -expm1(-k L) by its series when k L is tiny, else directly. */
            double want = k * L < 1e-6 ? k * L * (1.0 - 0.5 * k * L) : 1.0 - exp(-k * L);
            assert_close(direct(0.0, bs[i], cs[j], 0), want, 0, 1e-12);
        }
}

/* T at c = 3 from the stereographic cap (header comment). */
static double cap_c3(double s, double b)
{
    double alpha = atan(b * (1.0 + s)) + atan(b * (1.0 - s));
    double h = sin(0.5 * alpha);
    return h * h;
}

static void test_c3_closed_form(void **state)
{
    uint64_t st = 11;
    int i;
    (void)state;
    for (i = 0; i < 400; i++) {
        double r = urand(&st), s;
        double b = pow(10.0, -2.0 + 6.0 * urand(&st));
        if (r < 0.4)
            s = urand(&st);
        else if (r < 0.9)
            s = 1.0 - pow(10.0, -15.0 * urand(&st)); /* the hard corner */
        else
            s = 1.0;
        assert_close(direct(s, b, 3.0, 0), cap_c3(s, b), 0, 2e-12);
    }
    /* s = 1: T = (1 - 1/sqrt(1 + 4 B^2))/2 -> 1/2. */
    assert_close(direct(1.0, 1e4, 3.0, 0), 0.5 - 0.5 / sqrt(1.0 + 4e8), 0, 1e-12);
}

static void test_small_b_expansion(void **state)
{
    static const double ss[] = {0.0, 0.31, 0.77, 0.95, 0.999999, 1.0};
    static const double cs[] = {1.001, 1.7, 7.0, 150.0};
    size_t i, j;
    (void)state;
    for (i = 0; i < 6; i++)
        for (j = 0; j < 4; j++) {
            double b = 1e-3, c = cs[j], k = 0.5 * (c - 1.0), s = ss[i];
            double want = k * b * b * (1.0 - 0.5 * (c + 1.0) * b * b * (s * s + 0.5));
            /* Neglected O(B^4) relative terms: ~ (c+1)^2 B^4 ~ 2e-8 at c = 150. */
            assert_close(direct(s, b, c, 0), want, 0, 1e-12 + 1.2 * (c + 1) * (c + 1) * 1e-12);
        }
}

/* Shell form by composite Simpson in t, r = 1 - s cos t (smooth ends). */
static double shell_form(double s, double b, double c)
{
    const int n = 20000; /* even */
    double k = 0.5 * (c - 1.0), sum = 0.0, h = PI / n;
    double r0 = b * (1.0 - s);
    int i;
    for (i = 0; i <= n; i++) {
        double t = i * h, r = 1.0 - s * cos(t), g;
        double x = (r * r + s * s - 1.0) / (2.0 * r * s);
        double th = x >= 1.0 ? 0.0 : x <= -1.0 ? PI : acos(x);
        double fp = 2.0 * k * b * b * r * pow(1.0 + b * b * r * r, -k - 1.0);
        g = fp * th * s * sin(t);
        sum += (i == 0 || i == n ? 1.0 : (i % 2 ? 4.0 : 2.0)) * g;
    }
    return -expm1(-k * log1p(r0 * r0)) + sum * h / 3.0 / PI;
}

static void test_shell_form(void **state)
{
    static const double pts[][3] = {
        {0.13, 0.6, 1.3}, {0.42, 2.2, 1.05}, {0.66, 0.07, 9.0}, {0.81, 5.5, 2.2},
        {0.93, 1.9, 4.4}, {0.71, 17.0, 1.6}, {0.25, 33.0, 1.2}, {0.97, 0.9, 20.0},
    };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof pts / sizeof pts[0]; i++)
        assert_close(direct(pts[i][0], pts[i][1], pts[i][2], 0),
                     shell_form(pts[i][0], pts[i][1], pts[i][2]), 0, 1e-10);
}

/* A much finer run of the evaluator agrees over the whole stated domain. */
static void test_refined_self_consistency(void **state)
{
    uint64_t st = 5;
    int i;
    (void)state;
    for (i = 0; i < 600; i++) {
        double r = urand(&st), s;
        double b = pow(10.0, -2.0 + 6.0 * urand(&st));
        double c = 1.0 + pow(10.0, -3.0 + 5.3 * urand(&st));
        if (r < 0.4)
            s = urand(&st);
        else if (r < 0.9)
            s = 1.0 - pow(10.0, -15.0 * urand(&st));
        else
            s = 1.0;
        assert_close(direct(s, b, c, 0), direct(s, b, c, 1e-15), 0, 2e-12);
        assert_close(direct(s, b, c, 1e-6), direct(s, b, c, 1e-15), 0, 1e-6);
    }
}

static void test_continuity(void **state)
{
    double sw = 1.0 / cosh(0.5); /* where the rule switches */
    (void)state;
    assert_close(direct(nextafter(sw, 0.0), 3.0, 1.4, 0), direct(nextafter(sw, 1.0), 3.0, 1.4, 0),
                 0, 2e-12);
    assert_close(direct(nextafter(1.0, 0.0), 250.0, 80.0, 0), direct(1.0, 250.0, 80.0, 0), 0, 1e-6);
    assert_close(direct(1e-300, 2.0, 2.0, 0), direct(0.0, 2.0, 2.0, 0), 0, 1e-15);
    /* Tiny B switches to the series at (c+1) B^2 = 1e-8. */
    {
        /* T ~ B^2 here, so scale the lower side by ((1+e)/(1-e))^2. */
        double b = sqrt(1e-8 / 3.0), e = 1e-9, r = (1 + e) / (1 - e);
        assert_close(direct(0.6, b * (1 - e), 2.0, 0) * r * r, direct(0.6, b * (1 + e), 2.0, 0), 0,
                     1e-12);
        assert_close(direct(1.0, b * (1 - e), 2.0, 0) * r * r, direct(1.0, b * (1 + e), 2.0, 0), 0,
                     1e-12);
    }
}

static void test_bad_input(void **state)
{
    double v = 7.0;
    (void)state;
    assert_int_equal(ctd_sigma_rel2(NAN, 1, 2, 0, &v), CTD_E_INVAL);
    assert_true(v == 0.0);
    v = 7.0;
    assert_int_equal(ctd_sigma_rel2(0.5, NAN, 2, 0, &v), CTD_E_INVAL);
    assert_true(v == 0.0);
    assert_int_equal(ctd_sigma_rel2(0.5, 1, NAN, 0, &v), CTD_E_INVAL);
    assert_int_equal(ctd_sigma_rel2(-0.1, 1, 2, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(1.0000001, 1, 2, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(0.5, 0.0, 2, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(0.5, -1.0, 2, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(0.5, INFINITY, 2, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(0.5, 1, 1.0, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(0.5, 1, 0.5, 0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_sigma_rel2(0.5, 1, 2, -1.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd_sigma_rel2(0.5, 1, 2, 0, NULL), CTD_E_INVAL);
    assert_true(v == 0.0);
}

/* ---- tables ------------------------------------------------------------ */

static void axis(const ctd_table *t, int i, ctd_axis *a)
{
    assert_ok(ctd_table_axis(t, i, a));
}

static void test_hp17_nodes(void **state)
{
    ctd_table *t = gen_table("renorm", "hp17", 0, 0, 0, NULL);
    ctd_axis s = {0}, b = {0}, c = {0};
    const double *v = tvals(t);
    uint64_t st = 3;
    int i;
    (void)state;
    assert_string_equal(ctd_table_id(t), "renorm");
    assert_int_equal(ctd_table_rank(t), 3);
    assert_string_equal(ctd_table_channel(t, 0), "sigma_rel2");
    axis(t, 0, &s);
    axis(t, 1, &b);
    axis(t, 2, &c);
    assert_string_equal(s.name, "sin_theta");
    assert_string_equal(b.name, "b");
    assert_string_equal(c.name, "c");
    assert_int_equal(s.n, 100);
    assert_int_equal(b.n, 100);
    assert_int_equal(c.n, 100);
    assert_int_equal(b.warp, CTD_WARP_RECIPROCAL);
    assert_close(b.warp_a, 10.0, 0, 0);
    assert_int_equal(c.warp, CTD_WARP_RECIPROCAL);
    for (i = 0; i < 100; i++) {
        int kb = 99 - i;
        assert_close(s.nodes[i], i / 100.0, 0, 1e-15);
        assert_close(b.nodes[i], 10.0 * (100 - kb) / (kb + 1.0), 0, 1e-15);
        assert_close(c.nodes[i], 101.0 / (100 - i), 0, 1e-15);
    }
    for (i = 0; i < 300; i++) {
        size_t is = (size_t)(urand(&st) * 100), ib = (size_t)(urand(&st) * 100),
               ic = (size_t)(urand(&st) * 100);
        double got = v[(is * 100 + ib) * 100 + ic];
        assert_close(got, direct(s.nodes[is], b.nodes[ib], c.nodes[ic], 1e-15), 0, 1e-12);
    }
    assert_non_null(ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
    assert_non_null(ctd_table_meta_get(t, "quadrature"));
    assert_non_null(ctd_table_meta_get(t, "tolerance"));
    ctd_table_free(t);
}

static void test_compact(void **state)
{
    ctd_table *t = gen_table("renorm", "compact", 0, 0, 0, NULL), *t1;
    ctd_axis a[3] = {{0}};
    uint64_t st = 9;
    double emax = 0.0, recorded;
    size_t n = 1, i;
    int d;
    (void)state;
    for (d = 0; d < 3; d++) {
        axis(t, d, &a[d]);
        n *= a[d].n;
    }
    /* The f64 preset holds the nodes of the f32 one, whose payload is at
     * most 1/50 of HP17's 8.9 MB header (178 kB): the dtype does not change
     * the nodes, so both meet the 1e-5 target. */
    assert_int_equal(n, 48 * 44 * 21);
    assert_true(n * 4 <= 178000);
    assert_int_equal(a[0].interp, 3);
    assert_int_equal(a[1].interp, 3);
    assert_int_equal(a[2].interp, 3);
    assert_close(a[0].nodes[0], 0.0, 0, 0);
    assert_close(a[0].nodes[a[0].n - 1], 1.0, 0, 0);
    assert_close(a[1].nodes[0], 0.05, 0, 0);
    assert_close(a[2].nodes[a[2].n - 1], 3.1, 0, 0);
    /* Stored as v = -ln(1 - T) (docs/renorm.md: halves the error at this size). */
    assert_int_equal(ctd_table_encoding(t, 0), CTD_ENC_LOG1M);
    recorded = atof(ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
    /* The measured error of the preset (48 x 44 x 21, cubic) is 9.27e-6 in
     * f64 (docs/renorm.md); the target is 1e-5, and the metadata says so. */
    assert_true(recorded <= 1e-5);
    assert_true(strncmp(ctd_table_meta_get(t, "error.target"), "1.000e-05", 9) == 0);
    /* Interpolation error at random interior points, against the direct
     * evaluator; it must not exceed what the metadata claims by much (the
     * recorded value is a max over a finite sample). */
    for (i = 0; i < 3000; i++) {
        double s = urand(&st), b = 0.05 * pow(6000.0, urand(&st)),
               c = 1.01 + 2.09 * urand(&st), got;
        unsigned bits = 1;
        assert_ok(ctd_renorm_eval(t, s, b, c, 0, &got, &bits));
        assert_int_equal(bits, 0);
        if (fabs(got - direct(s, b, c, 0)) > emax)
            emax = fabs(got - direct(s, b, c, 0));
    }
    assert_true(recorded > 0.0);
    assert_true(emax <= 2.0 * recorded);
    assert_true(emax <= 1e-5);
    /* Exact at the nodes: the stored v decodes to T, and lookups there
     * return it. */
    {
        size_t is = 5, ib = 7, ic = 3;
        double v = tval(t, ((is * a[1].n) + ib) * a[2].n + ic), got;
        double want = direct(a[0].nodes[is], a[1].nodes[ib], a[2].nodes[ic], 0);
        assert_close(v, -log1p(-want), 0, 1e-12);
        assert_close(-expm1(-v), want, 0, 1e-12);
        assert_ok(ctd_renorm_eval(t, a[0].nodes[is], a[1].nodes[ib], a[2].nodes[ic], 0, &got,
                                  NULL));
        assert_close(got, want, 0, 1e-12);
        /* Near saturation (T ~ 1 - 1e-6 at s = 0, B = 300, c = 3.1) the
         * decoded value keeps its absolute accuracy. */
        assert_ok(ctd_renorm_eval(t, 0.0, a[1].nodes[a[1].n - 1], 3.1, 0, &got, NULL));
        assert_close(got, direct(0.0, a[1].nodes[a[1].n - 1], 3.1, 0), 1e-13, 0);
    }
    /* Bytes independent of the thread count. */
    t1 = gen_table("renorm", "compact", 1, 0, 0, NULL);
    assert_memory_equal(tvals(t), tvals(t1), n * sizeof(double));
    ctd_table_free(t1);
    ctd_table_free(t);
}

static void test_eval_clamp_fallback(void **state)
{
    ctd_table *t = gen_table("renorm", "compact", 0, 0, 0, NULL);
    double v, w;
    unsigned bits;
    (void)state;
    /* c = 10 is outside [1.01, 3.1]: clamped (bit 2) unless falling back. */
    assert_ok(ctd_renorm_eval(t, 0.4, 2.0, 10.0, 0, &v, &bits));
    assert_int_equal(bits, 4u);
    assert_ok(ctd_renorm_eval(t, 0.4, 2.0, 3.1, 0, &w, NULL));
    assert_close(v, w, 0, 1e-15);
    assert_ok(ctd_renorm_eval(t, 0.4, 2.0, 10.0, CTD_FALLBACK_DIRECT, &v, &bits));
    assert_int_equal(bits, 4u);
    assert_close(v, direct(0.4, 2.0, 10.0, 0), 0, 1e-15);
    /* B below the range, bit 1. */
    assert_ok(ctd_renorm_eval(t, 0.4, 0.001, 2.0, CTD_FALLBACK_DIRECT, &v, &bits));
    assert_int_equal(bits, 2u);
    assert_close(v, direct(0.4, 0.001, 2.0, 0), 0, 1e-15);
    /* In range: the table value, no flag. */
    assert_ok(ctd_renorm_eval(t, 0.4, 2.0, 2.0, CTD_FALLBACK_DIRECT, &v, &bits));
    assert_int_equal(bits, 0u);
    assert_close(v, direct(0.4, 2.0, 2.0, 0), 2e-2, 0);
    /* Bad input. */
    assert_int_equal(ctd_renorm_eval(t, NAN, 2.0, 2.0, 0, &v, &bits), CTD_E_INVAL);
    assert_true(v == 0.0);
    assert_int_equal(ctd_renorm_eval(NULL, 0.4, 2.0, 2.0, 0, &v, &bits), CTD_E_INVAL);
    assert_int_equal(ctd_renorm_eval(t, 0.4, 2.0, 2.0, 0, NULL, &bits), CTD_E_INVAL);
    {
        /* A rank-3 table that is not "renorm". */
        static const double nodes[2] = {0.0, 1.0};
        static const char *const ch[1] = {"x"};
        ctd_axis ax[3] = {{0}};
        ctd_table *o = NULL;
        int d;
        memset(ax, 0, sizeof ax);
        for (d = 0; d < 3; d++) {
            ax[d].name = d == 0 ? "p" : d == 1 ? "q" : "r";
            ax[d].unit = "1";
            ax[d].n = 2;
            ax[d].nodes = nodes;
            ax[d].clamp_lo = ax[d].clamp_hi = NAN;
            ax[d].rel_axis = -1;
        }
        assert_ok(ctd_table_create(&o, "other", CTD_F64, 3, ax, 1, ch));
        assert_int_equal(ctd_renorm_eval(o, 0.4, 0.5, 0.5, 0, &v, &bits), CTD_E_INVAL);
        ctd_table_free(o);
    }
    /* s > 1 with fallback: clamped, and the direct evaluator refuses it. */
    assert_int_equal(ctd_renorm_eval(t, 1.5, 2.0, 2.0, CTD_FALLBACK_DIRECT, &v, &bits),
                     CTD_E_DOMAIN);
    assert_int_equal(bits, 1u);
    assert_true(v == 0.0);
    ctd_table_free(t);
}

static void test_overrides_and_tol(void **state)
{
    ctd_axis_override ov[3];
    ctd_table *t;
    ctd_axis a = {0};
    const char *e;
    (void)state;
    memset(ov, 0, sizeof ov);
    ov[0].name = "b";
    ov[0].lo = 0.5;
    ov[0].hi = 50.0;
    ov[0].n = 9;
    ov[0].warp = CTD_WARP_LOG;
    ov[0].warp_a = 0.0;
    ov[1].name = "c";
    ov[1].lo = NAN;
    ov[1].hi = NAN;
    ov[1].n = 5;
    ov[1].warp = -1;
    ov[2].name = "sin_theta";
    ov[2].lo = NAN;
    ov[2].hi = 0.9;
    ov[2].n = 12;
    ov[2].warp = CTD_WARP_LINEAR;
    t = gen_table("renorm", "compact", 0, 0, 3, ov);
    axis(t, 1, &a);
    assert_int_equal(a.n, 9);
    assert_int_equal(a.warp, CTD_WARP_LOG);
    assert_close(a.nodes[0], 0.5, 0, 0);
    assert_close(a.nodes[8], 50.0, 0, 1e-15);
    assert_close(a.nodes[4], 5.0, 0, 1e-13); /* geometric mean: uniform in ln b */
    axis(t, 2, &a);
    assert_int_equal(a.n, 5);
    assert_close(a.nodes[4], 3.1, 0, 0);
    axis(t, 0, &a);
    assert_int_equal(a.n, 12);
    assert_close(a.nodes[11], 0.9, 0, 0);
    assert_close(a.nodes[1], 0.9 / 11, 0, 1e-15);
    ctd_table_free(t);

    /* A tolerance refines the counts until the measured error meets it. */
    ov[0].lo = NAN;
    ov[0].hi = NAN;
    ov[0].n = 6;
    ov[0].warp = -1;
    ov[1].n = 4;
    ov[2].hi = NAN;
    ov[2].n = 8;
    ov[2].warp = -1;
    t = gen_table("renorm", "compact", 0, 3e-3, 3, ov);
    e = ctd_table_meta_get(t, "error.max_abs.sigma_rel2");
    assert_non_null(e);
    assert_true(atof(e) <= 3e-3);
    assert_close(atof(ctd_table_meta_get(t, "tolerance")), 3e-3, 0, 1e-12);
    axis(t, 1, &a);
    assert_true(a.n > 6);
    ctd_table_free(t);
}

/* The warps of the third pass (issue 4).  With LOG1M, v = -ln(1 - T) at
 * s = 0 is k ln(1 + B^2), k = (c-1)/2: exactly bilinear in the LOG1PSQ
 * (a = 1) coordinate w = ln(1 + B^2) and in linear c.  A table with one
 * sin_theta node (s = 0), a coarse b axis in that warp and a linear c axis
 * must therefore reproduce the closed form everywhere between its nodes, to
 * rounding; any other warp of b or c (or a wrong decode) leaves errors of
 * order 1e-2 at these counts.  Also checks NEGLOG node placement. */
static void test_new_warps(void **state)
{
    ctd_axis_override ov[3];
    ctd_table *t;
    ctd_axis a = {0};
    uint64_t st = 0x4e455757ull;
    double worst = 0.0;
    int i;
    (void)state;
    memset(ov, 0, sizeof ov);
    ov[0].name = "sin_theta";
    ov[0].lo = 0.0;
    ov[0].hi = 0.0;
    ov[0].n = 1;
    ov[0].warp = -1;
    ov[1].name = "b";
    ov[1].lo = 0.05;
    ov[1].hi = 300.0;
    ov[1].n = 5;
    ov[1].warp = CTD_WARP_LOG1PSQ;
    ov[1].warp_a = 1.0;
    ov[1].interp = 1; /* the property is about linear interpolation */
    ov[2].name = "c";
    ov[2].lo = NAN;
    ov[2].hi = NAN;
    ov[2].n = 2;
    ov[2].warp = CTD_WARP_LINEAR;
    t = gen_table("renorm", "compact", 1, 0, 3, ov);
    assert_int_equal(ctd_table_encoding(t, 0), CTD_ENC_LOG1M);
    for (i = 0; i < 300; i++) {
        double b = 0.05 * pow(6000.0, urand(&st)), c = 1.01 + 2.09 * urand(&st), v = -1;
        double want = -expm1(-0.5 * (c - 1.0) * log1p(b * b));
        unsigned clamp = 99;
        assert_ok(ctd_renorm_eval(t, 0.0, b, c, 0, &v, &clamp));
        assert_int_equal(clamp, 0);
        if (fabs(v - want) > worst)
            worst = fabs(v - want);
    }
    assert_true(worst < 1e-12);
    ctd_table_free(t);

    /* Control: the same counts with b on the log warp are far from exact. */
    ov[1].warp = CTD_WARP_LOG;
    ov[1].warp_a = 0.0;
    t = gen_table("renorm", "compact", 1, 0, 3, ov);
    assert_true(atof(ctd_table_meta_get(t, "error.max_abs.sigma_rel2")) > 1e-3);
    ctd_table_free(t);

    /* NEGLOG on sin_theta, a = 1 + 1e-8: nodes uniform in -ln(a - s), the
     * last one s = 1, so half the nodes sit within sqrt(1e-8 (1 + 1e-8))
     * of 1 (the geometric mean of a - 0 and a - 1). */
    memset(ov, 0, sizeof ov);
    ov[0].name = "sin_theta";
    ov[0].lo = NAN;
    ov[0].hi = NAN;
    ov[0].n = 9;
    ov[0].warp = CTD_WARP_NEGLOG;
    ov[0].warp_a = 1.0 + 1e-8;
    ov[1].name = "b";
    ov[1].lo = 0.1;
    ov[1].hi = 10.0;
    ov[1].n = 3;
    ov[1].warp = -1;
    ov[2].name = "c";
    ov[2].lo = NAN;
    ov[2].hi = NAN;
    ov[2].n = 2;
    ov[2].warp = -1;
    t = gen_table("renorm", "compact", 1, 0, 3, ov);
    axis(t, 0, &a);
    assert_int_equal(a.warp, CTD_WARP_NEGLOG);
    assert_int_equal(a.n, 9);
    assert_close(a.nodes[0], 0.0, 1e-15, 0);
    assert_close(a.nodes[8], 1.0, 1e-15, 0);
    assert_close(1.0 + 1e-8 - a.nodes[4], sqrt(1e-8 * (1.0 + 1e-8)), 0, 1e-6);
    for (i = 0; i < 9; i++) { /* at the nodes the table is the exact value */
        double v = -1;
        assert_ok(ctd_renorm_eval(t, a.nodes[i], 10.0, 3.1, 0, &v, NULL));
        assert_close(v, direct(a.nodes[i], 10.0, 3.1, 1e-13), 1e-11, 0);
    }
    ctd_table_free(t);
}

static void test_f32(void **state)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    const double *v;
    size_t i;
    (void)state;
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.dtype = CTD_F32;
    assert_ok(ctd_generate("renorm", &o, &t));
    v = tvals(t);
    /* Stored v = -ln(1 - T) is rounded to float; it decodes into [0, 1]. */
    for (i = 0; i < ctd_table_value_count(t); i++) {
        assert_true(v[i] == (double)(float)v[i]);
        assert_true(v[i] >= 0.0 && -expm1(-v[i]) <= 1.0);
    }
    /* Float rounding of v (relative 6e-8, v <= ~12 here) moves T by at most
     * 6e-8 v (1 - T) <= 3e-8.  The f32 preset has twice the values of the
     * f64 one (48 x 44 x 21 = 44,352: 177,408 bytes, within 1/50 of HP17's
     * 8.9 MB) and meets issue 4's 1e-5 between the nodes: measured 9.26e-6
     * at the cell centres. */
    assert_true(ctd_table_value_count(t) * 4 <= 178000);
    assert_true(atof(ctd_table_meta_get(t, "error.max_abs.sigma_rel2")) <= 1e-5);
    /* An independent check at points the generator never measured: random
     * points (not cell centres), 40 % of them with 1 - s log-uniform in
     * [1e-9, 1e-1], 10 % at s = 1, and the corners of the b and c ranges. */
    {
        uint64_t st = 77;
        double emax = 0.0;
        for (i = 0; i < 4000; i++) {
            double u = urand(&st), s, b, c, got;
            if (i % 10 == 0)
                s = 1.0;
            else if (u < 0.45)
                s = 1.0 - pow(10.0, -1.0 - 8.0 * urand(&st));
            else
                s = urand(&st);
            b = i % 7 == 0 ? (i % 2 ? 0.05 : 300.0) : 0.05 * pow(6000.0, urand(&st));
            c = i % 5 == 0 ? (i % 3 ? 3.1 : 1.01) : 1.01 + 2.09 * urand(&st);
            assert_ok(ctd_renorm_eval(t, s, b, c, 0, &got, NULL));
            if (fabs(got - direct(s, b, c, 0)) > emax)
                emax = fabs(got - direct(s, b, c, 0));
        }
        if (getenv("CTD_TEST_VERBOSE") != NULL)
            fprintf(stderr, "compact f32: random check max %.3e\n", emax);
        assert_true(emax <= 1e-5);
    }
    ctd_table_free(t);
    o.method = "hp17";
    assert_int_equal(ctd_generate("renorm", &o, &t), CTD_E_UNSUPPORTED);
}

/* ctd_axis_override.interp: 1 forces linear, 3 cubic, 0 keeps the
 * preset's; anything else is an invalid request.  Cubic beats linear on the
 * same nodes by orders of magnitude (compact f64: 2.6e-5 against ~1e-3). */
static void test_interp_override(void **state)
{
    ctd_axis_override ov[3];
    ctd_gen_opts o;
    ctd_table *t = NULL;
    ctd_axis a = {0};
    double e1, e3;
    int d;
    (void)state;
    memset(ov, 0, sizeof ov);
    for (d = 0; d < 3; d++) {
        ov[d].name = d == 0 ? "sin_theta" : d == 1 ? "b" : "c";
        ov[d].lo = ov[d].hi = NAN;
        ov[d].warp = -1;
        ov[d].interp = 1;
    }
    t = gen_table("renorm", "compact", 0, 0, 3, ov);
    for (d = 0; d < 3; d++) {
        axis(t, d, &a);
        assert_int_equal(a.interp, 1);
    }
    e1 = atof(ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
    ctd_table_free(t);
    t = gen_table("renorm", "compact", 0, 0, 0, NULL);
    e3 = atof(ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
    ctd_table_free(t);
    assert_true(e1 > 10.0 * e3);
    ov[0].interp = 3;
    ov[1].interp = 0;
    ov[2].interp = 1;
    t = gen_table("renorm", "hp17", 0, 0, 3, ov);
    axis(t, 0, &a);
    assert_int_equal(a.interp, 3);
    axis(t, 1, &a);
    assert_int_equal(a.interp, 1); /* hp17 preset: linear */
    ctd_table_free(t);
    ov[2].interp = 2;
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.n_overrides = 3;
    o.overrides = ov;
    t = NULL;
    assert_int_equal(ctd_generate("renorm", &o, &t), CTD_E_INVAL);
    assert_null(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_reference_values),
        cmocka_unit_test(test_s0_closed_form),
        cmocka_unit_test(test_c3_closed_form),
        cmocka_unit_test(test_small_b_expansion),
        cmocka_unit_test(test_shell_form),
        cmocka_unit_test(test_refined_self_consistency),
        cmocka_unit_test(test_continuity),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_hp17_nodes),
        cmocka_unit_test(test_compact),
        cmocka_unit_test(test_eval_clamp_fallback),
        cmocka_unit_test(test_overrides_and_tol),
        cmocka_unit_test(test_new_warps),
        cmocka_unit_test(test_f32),
        cmocka_unit_test(test_interp_override),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
