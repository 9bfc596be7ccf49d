/*
 * test_table.c - tests of the in-memory table (src/runtime/table.c): creation and
 * validation of a description, accessors, sorted metadata, the axis warps
 * and their inverses, and the multilinear lookup.
 *
 * The lookup is checked against what it must reproduce exactly (functions
 * that are multilinear in the warped coordinates, on ranks 1..5, with warped,
 * relative and 1-node axes) and against analytic functions with the known
 * bound of linear interpolation, |f - I f| <= h^2/8 max|f''| per axis (h the
 * cell width in the warped coordinate).  Warped coordinates are computed here
 * from their closed forms, independently of ctd__warp.
 */
#include "ctd_test.h"
#include "runtime/table_impl.h" /* internal: ctd__table_create, ctd__warp */

#include <float.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* ---- helpers ------------------------------------------------------------ */

static uint64_t rng_state; /* set by reseed before each test */

static double urand(void) /* xorshift64*, uniform in [0, 1) */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 0x2545F4914F6CDD1Dull) >> 11) * (1.0 / 9007199254740992.0);
}

/* Every test starts its stream from a seed of its own name (test_seed), so
 * that its points do not depend on the tests before it: a failure comes
 * back when the test runs alone (CTD_TEST_FILTER=test_warps, a glob of
 * test names, runs only those). */
#define RNG_BASE 0x9E3779B97F4A7C15ull
static int reseed(void **state)
{
    rng_state = test_seed(RNG_BASE, (const char *)*state);
    return 0;
}

/* The warps of ctd.h, written from their definitions. */
static double my_warp(int warp, double a, double x)
{
    switch (warp) {
    case CTD_WARP_LINEAR: return x;
    case CTD_WARP_LOG: return log(x + a);
    case CTD_WARP_RECIPROCAL: return -1.0 / (x + a);
    case CTD_WARP_RATIONAL: return isinf(x) ? 1.0 : x / (x + a);
    case CTD_WARP_EXPINVPOW: return x == 0.0 ? 0.0 : isinf(x) ? 1.0 : exp(-pow(x, -1.0 / a));
    case CTD_WARP_POW: return pow(x, a);
    case CTD_WARP_LOG1PSQ: return log1p((x / a) * (x / a));
    case CTD_WARP_NEGLOG: return -log(a - x);
    default: return NAN;
    }
}

static const char *const CH1[] = {"v"};
static const char *const CH3[] = {"a", "b", "c"};

/* ---- creation ------------------------------------------------------------ */

static void test_create_validation(void **state)
{
    static const double good[] = {0.0, 1.0, 2.0};
    static const double dup[] = {0.0, 1.0, 1.0};
    static const double down[] = {0.0, 2.0, 1.0};
    double nan_nodes[] = {0.0, 0.0, 2.0};
    double inf_last[] = {0.0, 1.0, 0.0};
    static const double neg[] = {-1.0, 0.0, 1.0};
    ctd_table *t = (ctd_table *)1;
    ctd_axis ax[CTD_MAX_RANK + 1] = {{0}};
    int i;
    (void)state;
    nan_nodes[1] = NAN;
    inf_last[2] = INFINITY;
    for (i = 0; i <= CTD_MAX_RANK; i++)
        ax[i] = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, good);

    assert_int_equal(ctd_table_create(NULL, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_INVAL);
    assert_int_equal(ctd_table_create(&t, NULL, CTD_F64, 1, ax, 1, CH1), CTD_E_INVAL);
    assert_null(t); /* *out cleared on failure */
    assert_int_equal(ctd_table_create(&t, "", CTD_F64, 1, ax, 1, CH1), CTD_E_INVAL);
    assert_int_equal(ctd_table_create(&t, "a b", CTD_F64, 1, ax, 1, CH1), CTD_E_INVAL);
    assert_int_equal(ctd_table_create(&t, "x", 3, 1, ax, 1, CH1), CTD_E_FORMAT);
    assert_int_equal(ctd_table_create(&t, "x", 0, 1, ax, 1, CH1), CTD_E_FORMAT);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 0, ax, 1, CH1), CTD_E_FORMAT);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, CTD_MAX_RANK + 1, ax, 1, CH1),
                     CTD_E_FORMAT);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, NULL, 1, CH1), CTD_E_FORMAT);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 0, CH1), CTD_E_FORMAT);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, CTD_MAX_CHANNELS + 1, CH1),
                     CTD_E_FORMAT);
    {
        static const char *const dupch[] = {"a", "a"};
        static const char *const badch[] = {"a", "b\n"};
        assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 2, dupch), CTD_E_FORMAT);
        assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 2, badch), CTD_E_INVAL);
    }
    /* Axis descriptions. */
    ax[0].name = NULL;
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_INVAL);
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, 0, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, dup);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, down);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, nan_nodes);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    /* +inf as last node only where the warp maps it to a finite value. */
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, inf_last);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_POW, 2.0, 3, inf_last);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_RATIONAL, 1.0, 3, inf_last);
    assert_ok(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1));
    ctd_table_free(t);
    ax[0] = axis_of("x", CTD_WARP_EXPINVPOW, 3.0, 3, inf_last);
    assert_ok(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1));
    ctd_table_free(t);
    /* Nodes outside the warp's domain. */
    ax[0] = axis_of("x", CTD_WARP_LOG, 0.5, 3, neg);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_LOG, 1.5, 3, neg);
    assert_ok(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1));
    ctd_table_free(t);
    ax[0] = axis_of("x", CTD_WARP_POW, 0.5, 3, neg);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    /* Bad warp ids / parameters. */
    ax[0] = axis_of("x", 8, 1.0, 3, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0] = axis_of("x", -1, 0.0, 3, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0] = axis_of("x", CTD_WARP_LOG1PSQ, 0.0, 3, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0] = axis_of("x", CTD_WARP_LOG1PSQ, 1.0, 3, neg); /* x >= 0 */
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_NEGLOG, 2.0, 3, good); /* x < a */
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_NODES);
    ax[0] = axis_of("x", CTD_WARP_NEGLOG, 2.5, 3, good);
    assert_ok(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1));
    ctd_table_free(t);
    ax[0] = axis_of("x", CTD_WARP_RATIONAL, -1.0, 3, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 1.0, 3, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0] = axis_of("x", CTD_WARP_POW, NAN, 3, good);
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    /* Clamp range must lie inside the node range. */
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, good);
    ax[0].clamp_lo = -0.5;
    ax[0].clamp_hi = 1.0;
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0].clamp_lo = 1.5;
    ax[0].clamp_hi = 1.0;
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    ax[0].clamp_lo = 0.5;
    ax[0].clamp_hi = 2.5;
    assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 1, ax, 1, CH1), CTD_E_FORMAT);
    /* Relative axes. */
    {
        static const double kx[] = {0.0, 1.0}, ky[] = {1.0, 2.0}, kbad[] = {1.0, 0.0};
        static const double kdown[] = {1.0, 0.0};
        ax[0] = axis_of("p", CTD_WARP_LINEAR, 0.0, 3, good);
        ax[1] = axis_of("r", CTD_WARP_LINEAR, 0.0, 3, good);
        ax[1].rel_n = 2;
        ax[1].rel_x = kx;
        ax[1].rel_y = ky;
        ax[1].rel_axis = 1; /* itself */
        assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 2, ax, 1, CH1), CTD_E_FORMAT);
        ax[1].rel_axis = 2; /* outside the rank */
        assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 2, ax, 1, CH1), CTD_E_FORMAT);
        ax[1].rel_axis = 0;
        ax[1].rel_y = kbad;
        assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 2, ax, 1, CH1), CTD_E_NODES);
        ax[1].rel_y = ky;
        ax[1].rel_x = kdown;
        assert_int_equal(ctd_table_create(&t, "x", CTD_F64, 2, ax, 1, CH1), CTD_E_NODES);
        ax[1].rel_x = kx;
        assert_ok(ctd_table_create(&t, "x", CTD_F64, 2, ax, 1, CH1));
        ctd_table_free(t);
    }
    ctd_table_free(NULL); /* accepts NULL */
}

/* Shapes whose product exceeds the value limit or overflows 64 bits are
 * rejected before anything of that size is allocated. */
static void test_create_limits(void **state)
{
    const size_t n = (size_t)1 << 16;
    double *nodes = malloc(n * sizeof *nodes);
    ctd_axis ax[4] = {{0}};
    ctd_table *t = NULL;
    size_t i;
    int d;
    (void)state;
    assert_non_null(nodes);
    for (i = 0; i < n; i++)
        nodes[i] = (double)i;
    for (d = 0; d < 4; d++)
        ax[d] = axis_of("x", CTD_WARP_LINEAR, 0.0, n, nodes);
    /* 2^64 values: the product overflows uint64. */
    assert_int_equal(ctd_table_create(&t, "big", CTD_F64, 4, ax, 1, CH1), CTD_E_LIMIT);
    assert_null(t);
    /* 2^32 values: above the default limit 2^31. */
    for (d = 0; d < 4; d++)
        ax[d].n = 256;
    assert_int_equal(ctd_table_create(&t, "big", CTD_F64, 4, ax, 1, CH1), CTD_E_LIMIT);
    /* The boundary, through the internal call with an explicit limit:
     * 10 x 10 nodes x 3 channels = 300 values. */
    ax[0].n = 10;
    ax[1].n = 10;
    assert_int_equal(ctd__table_create(&t, "x", CTD_F64, 2, ax, 3, CH3, 299, NULL, 0), CTD_E_LIMIT);
    assert_ok(ctd__table_create(&t, "x", CTD_F64, 2, ax, 3, CH3, 300, NULL, 0));
    assert_int_equal(ctd_table_value_count(t), 300);
    ctd_table_free(t);
    free(nodes);
}

/* ---- accessors ------------------------------------------------------------ */

static void test_accessors(void **state)
{
    static const double n0[] = {0.5, 1.0, 2.0, 4.0};
    static const double n1[] = {0.0, 1.0, 3.0};
    ctd_axis ax[2] = {{0}}, got = {0};
    ctd_table *t;
    const double *v;
    size_t i;
    (void)state;
    ax[0] = axis_of("p", CTD_WARP_LOG, 0.0, 4, n0);
    ax[0].unit = "um";
    ax[1] = axis_of("t", CTD_WARP_POW, 0.5, 3, n1);
    ax[1].clamp_lo = 0.0; /* both 0 means the node range */
    ax[1].clamp_hi = 0.0;
    assert_ok(ctd_table_create(&t, "tab", CTD_F32, 2, ax, 3, CH3));
    assert_string_equal(ctd_table_id(t), "tab");
    assert_int_equal(ctd_table_dtype(t), CTD_F32);
    assert_int_equal(ctd_table_rank(t), 2);
    assert_int_equal(ctd_table_nchannels(t), 3);
    assert_int_equal(ctd_table_value_count(t), 4 * 3 * 3);
    assert_string_equal(ctd_table_channel(t, 0), "a");
    assert_string_equal(ctd_table_channel(t, 2), "c");
    assert_null(ctd_table_channel(t, 3));
    assert_null(ctd_table_channel(t, -1));
    assert_int_equal(ctd_table_channel_index(t, "b"), 1);
    assert_int_equal(ctd_table_channel_index(t, "z"), CTD_E_NOTFOUND);
    assert_int_equal(ctd_table_channel_index(t, NULL), CTD_E_INVAL);
    v = ctd_table_values_const(t);
    assert_ptr_equal(v, ctd_table_values(t));
    for (i = 0; i < ctd_table_value_count(t); i++)
        assert_true(v[i] == 0.0);

    assert_ok(ctd_table_axis(t, 0, &got));
    assert_string_equal(got.name, "p");
    assert_string_equal(got.unit, "um");
    assert_int_equal(got.warp, CTD_WARP_LOG);
    assert_true(got.warp_a == 0.0);
    assert_int_equal(got.n, 4);
    assert_memory_equal(got.nodes, n0, sizeof n0);
    assert_ptr_not_equal(got.nodes, n0); /* copied */
    assert_true(got.clamp_lo == 0.5 && got.clamp_hi == 4.0);
    assert_int_equal(got.rel_n, 0);
    assert_int_equal(got.rel_axis, -1);
    assert_ok(ctd_table_axis(t, 1, &got));
    assert_true(got.warp_a == 0.5);
    assert_true(got.clamp_lo == 0.0 && got.clamp_hi == 3.0);
    assert_int_equal(ctd_table_axis(t, 2, &got), CTD_E_INVAL);
    assert_int_equal(ctd_table_axis(t, -1, &got), CTD_E_INVAL);
    assert_int_equal(ctd_table_axis(t, 0, NULL), CTD_E_INVAL);
    ctd_table_free(t);

    /* NULL handles. */
    assert_null(ctd_table_id(NULL));
    assert_int_equal(ctd_table_value_count(NULL), 0);
    assert_null(ctd_table_values(NULL));
    assert_int_equal(ctd_table_rank(NULL), CTD_E_INVAL);
    assert_int_equal(ctd_table_meta_count(NULL), 0);
    assert_null(ctd_table_meta_get(NULL, "a"));

    /* ctd_strerror names every pinned code and survives anything else. */
    for (i = 0; i <= 15; i++) {
        const char *s = ctd_strerror(-(int)i);
        assert_non_null(s);
        assert_true(strcmp(s, "unknown status") != 0);
    }
    assert_string_equal(ctd_strerror(-999), "unknown status");
    assert_string_equal(ctd_strerror(5), "unknown status");
    assert_string_equal(ctd_version(), CTD_VERSION_STRING);
}

/* ---- metadata --------------------------------------------------------------- */

static void test_metadata(void **state)
{
    static const double n0[] = {0.0, 1.0};
    static const char *const keys[] = {"zeta", "a.b", "Z", "a", "ab", "writer", "a.a", "0"};
    static const char *const sorted[] = {"0", "Z", "a", "a.a", "a.b", "ab", "writer", "zeta"};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 2, n0);
    ctd_table *t;
    const char *k, *v;
    char key[32];
    size_t i;
    int rc;
    (void)state;
    assert_ok(ctd_table_create(&t, "m", CTD_F64, 1, &ax, 1, CH1));
    assert_int_equal(ctd_table_meta_count(t), 0);
    for (i = 0; i < 8; i++) {
        char val[32];
        snprintf(val, sizeof val, "value of %s", keys[i]);
        assert_ok(ctd_table_meta_set(t, keys[i], val));
    }
    assert_int_equal(ctd_table_meta_count(t), 8);
    for (i = 0; i < 8; i++) {
        char val[32];
        assert_ok(ctd_table_meta_at(t, i, &k, &v));
        assert_string_equal(k, sorted[i]);
        snprintf(val, sizeof val, "value of %s", sorted[i]);
        assert_string_equal(v, val);
    }
    assert_int_equal(ctd_table_meta_at(t, 8, &k, &v), CTD_E_INVAL);
    /* Replace keeps the count and the order. */
    assert_ok(ctd_table_meta_set(t, "a.a", "new"));
    assert_int_equal(ctd_table_meta_count(t), 8);
    assert_string_equal(ctd_table_meta_get(t, "a.a"), "new");
    assert_ok(ctd_table_meta_at(t, 3, &k, &v));
    assert_string_equal(k, "a.a");
    assert_string_equal(v, "new");
    assert_null(ctd_table_meta_get(t, "absent"));
    assert_null(ctd_table_meta_get(t, "a.c"));
    /* Empty and multi-byte UTF-8 values are fine; keys are printable ASCII. */
    assert_ok(ctd_table_meta_set(t, "empty", ""));
    assert_string_equal(ctd_table_meta_get(t, "empty"), "");
    assert_ok(ctd_table_meta_set(t, "utf8", "\xce\xb2 = 0.1 \xe2\x80\x94 \xf0\x9f\x99\x82"));
    assert_int_equal(ctd_table_meta_set(t, "", "x"), CTD_E_INVAL);
    assert_int_equal(ctd_table_meta_set(t, "a b", "x"), CTD_E_INVAL);
    assert_int_equal(ctd_table_meta_set(t, "k\xce\xb2", "x"), CTD_E_INVAL);
    assert_int_equal(ctd_table_meta_set(t, "k", "\xc0\x80"), CTD_E_INVAL);     /* overlong NUL */
    assert_int_equal(ctd_table_meta_set(t, "k", "\xed\xa0\x80"), CTD_E_INVAL); /* surrogate */
    assert_int_equal(ctd_table_meta_set(t, "k", "\xce"), CTD_E_INVAL);         /* truncated */
    assert_int_equal(ctd_table_meta_set(t, "k", NULL), CTD_E_INVAL);
    assert_int_equal(ctd_table_meta_set(NULL, "k", "v"), CTD_E_INVAL);
    assert_int_equal(ctd_table_meta_count(t), 10);
    /* A key of 255 bytes is allowed, 256 is not. */
    {
        char longkey[257];
        memset(longkey, 'k', 256);
        longkey[256] = '\0';
        assert_int_equal(ctd_table_meta_set(t, longkey, "x"), CTD_E_INVAL);
        longkey[255] = '\0';
        assert_ok(ctd_table_meta_set(t, longkey, "x"));
    }
    ctd_table_free(t);

    /* The entry limit. */
    assert_ok(ctd_table_create(&t, "m", CTD_F64, 1, &ax, 1, CH1));
    for (i = 0; i < 4096; i++) {
        snprintf(key, sizeof key, "k%05lu", (unsigned long)(4095 - i));
        assert_ok(ctd_table_meta_set(t, key, "v"));
    }
    rc = ctd_table_meta_set(t, "one.more", "v");
    assert_int_equal(rc, CTD_E_LIMIT);
    assert_ok(ctd_table_meta_set(t, "k00007", "replaced")); /* replacing is still fine */
    for (i = 1; i < 4096; i++) {
        const char *k0;
        assert_ok(ctd_table_meta_at(t, i - 1, &k0, NULL));
        assert_ok(ctd_table_meta_at(t, i, &k, NULL));
        assert_true(strcmp(k0, k) < 0);
    }
    ctd_table_free(t);
}

/* ---- warps ---------------------------------------------------------------------- */

static void test_warps(void **state)
{
    static const struct { int warp; double a; double x[4]; } cases[] = {
        {CTD_WARP_LINEAR, 0.0, {-3.0, 0.0, 0.7, 1e6}},
        {CTD_WARP_LOG, 0.0, {1e-6, 0.5, 1.0, 1e5}},
        {CTD_WARP_LOG, 2.5, {-2.0, 0.0, 3.0, 40.0}},
        {CTD_WARP_RECIPROCAL, 0.1, {0.0, 0.3, 7.0, 1e4}},
        {CTD_WARP_RECIPROCAL, -1.0, {1.5, 2.0, 10.0, 1e3}},
        {CTD_WARP_RATIONAL, 0.7, {0.0, 0.01, 2.0, 1e5}},
        {CTD_WARP_EXPINVPOW, 20.0, {1e-3, 0.2, 1.0, 50.0}},
        {CTD_WARP_EXPINVPOW, 0.5, {0.05, 0.3, 1.0, 4.0}},
        {CTD_WARP_POW, 0.25, {0.0, 1e-4, 1.0, 81.0}},
        {CTD_WARP_POW, 3.0, {0.0, 0.5, 2.0, 10.0}},
        {CTD_WARP_POW, 2.0, {0.0, 0.5, 2.0, 10.0}},
        {CTD_WARP_POW, 0.5, {0.0, 0.5, 2.0, 10.0}},
        {CTD_WARP_LOG1PSQ, 0.3, {0.0, 0.01, 1.0, 30.0}},
        {CTD_WARP_NEGLOG, 1.0, {-5.0, 0.0, 0.9, 0.999}},
    };
    size_t c, i;
    (void)state;
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        for (i = 0; i < 4; i++) {
            double x = cases[c].x[i];
            double w = ctd__warp(cases[c].warp, cases[c].a, x);
            double back = ctd__warp_inv(cases[c].warp, cases[c].a, w);
            assert_close(w, my_warp(cases[c].warp, cases[c].a, x), 1e-300, 1e-14);
            assert_close(back, x, 1e-14, 1e-9);
        }
    }
    /* Closed-form values and the points at infinity. */
    assert_close(ctd__warp(CTD_WARP_RATIONAL, 2.0, 2.0), 0.5, 0, 1e-15);
    assert_true(ctd__warp(CTD_WARP_RATIONAL, 2.0, INFINITY) == 1.0);
    assert_true(isinf(ctd__warp_inv(CTD_WARP_RATIONAL, 2.0, 1.0)));
    assert_close(ctd__warp(CTD_WARP_EXPINVPOW, 2.0, 4.0), exp(-0.5), 0, 1e-15);
    assert_true(ctd__warp(CTD_WARP_EXPINVPOW, 2.0, 0.0) == 0.0);
    assert_true(ctd__warp(CTD_WARP_EXPINVPOW, 2.0, INFINITY) == 1.0);
    assert_true(ctd__warp_inv(CTD_WARP_EXPINVPOW, 2.0, 0.0) == 0.0);
    assert_true(isinf(ctd__warp_inv(CTD_WARP_EXPINVPOW, 2.0, 1.0)));
    assert_close(ctd__warp(CTD_WARP_RECIPROCAL, 1.0, 3.0), -0.25, 0, 1e-15);
    assert_close(ctd__warp(CTD_WARP_POW, 0.5, 9.0), 3.0, 0, 1e-15);
    assert_true(isnan(ctd__warp(99, 1.0, 1.0)));
    assert_true(isnan(ctd__warp_inv(99, 1.0, 1.0)));
    /* Each warp is strictly increasing on its domain. */
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++)
        for (i = 1; i < 4; i++)
            assert_true(ctd__warp(cases[c].warp, cases[c].a, cases[c].x[i]) >
                        ctd__warp(cases[c].warp, cases[c].a, cases[c].x[i - 1]));
}

/* ---- multilinear exactness ---------------------------------------------------------- */

/* A function multilinear in the warped coordinates w_d:
 *   f_ch(w) = sum over subsets S of axes of coef[ch][S] * prod_{d in S} w_d. */
typedef struct mlfun {
    int rank, nch;
    double coef[3][1 << CTD_MAX_RANK];
    int warp[CTD_MAX_RANK];
    double a[CTD_MAX_RANK];
} mlfun;

static void ml_eval(const mlfun *f, const double *w, double *out)
{
    int ch;
    unsigned s;
    for (ch = 0; ch < f->nch; ch++) {
        double sum = 0.0;
        for (s = 0; s < (1u << f->rank); s++) {
            double term = f->coef[ch][s];
            int d;
            for (d = 0; d < f->rank; d++)
                if (s & (1u << d))
                    term *= w[d];
            sum += term;
        }
        out[ch] = sum;
    }
}

/* Fills t's values from f at the nodes. */
static void fill_from(ctd_table *t, const mlfun *f, const double *const *nodes,
                      const size_t *n)
{
    double *v = ctd_table_values(t);
    size_t total = 1, k;
    int d;
    for (d = 0; d < f->rank; d++)
        total *= n[d];
    for (k = 0; k < total; k++) {
        size_t rem = k, idx[CTD_MAX_RANK];
        double w[CTD_MAX_RANK];
        for (d = f->rank - 1; d >= 0; d--) {
            idx[d] = rem % n[d];
            rem /= n[d];
        }
        for (d = 0; d < f->rank; d++)
            w[d] = my_warp(f->warp[d], f->a[d], nodes[d][idx[d]]);
        ml_eval(f, w, v + k * (size_t)f->nch);
    }
}

static void check_multilinear_rank(int rank)
{
    /* Per axis: a warp and nodes; axis 3 (when present) has a single node for
     * rank 4, and the warps cover every kind. */
    static const double nl[] = {-1.0, -0.3, 0.2, 1.5, 2.0};
    static const double nlog[] = {0.1, 0.25, 1.0, 3.0, 10.0, 30.0};
    static const double nrat[] = {0.0, 0.5, 2.0, 8.0, 0.0};
    static const double npow[] = {0.0, 0.1, 0.9, 2.5};
    static const double nrec[] = {0.2, 0.4, 1.1};
    static const double nexp[] = {0.5, 1.0, 2.0, 6.0};
    static const double none[] = {0.75};
    static const double nsq[] = {0.0, 0.2, 0.7, 2.0};
    static const double nneg[] = {-1.0, 0.5, 0.9, 0.99};
    double nratx[5];
    const double *nodes[CTD_MAX_RANK];
    size_t n[CTD_MAX_RANK];
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    mlfun f;
    ctd_table *t;
    int d, ch, trial, layout;
    memcpy(nratx, nrat, sizeof nratx);
    nratx[4] = INFINITY;

    for (layout = 0; layout < 3; layout++) {
        memset(&f, 0, sizeof f);
        f.rank = rank;
        f.nch = 3;
        for (d = 0; d < rank; d++) {
            int kind = (d + (layout == 2 ? 6 : layout * 3)) % 8;
            if (rank == 4 && d == 3 && layout == 1)
                kind = 8;
            switch (kind) {
            case 0: f.warp[d] = CTD_WARP_LINEAR; f.a[d] = 0.0; nodes[d] = nl; n[d] = 5; break;
            case 1: f.warp[d] = CTD_WARP_LOG; f.a[d] = 0.0; nodes[d] = nlog; n[d] = 6; break;
            case 2: f.warp[d] = CTD_WARP_RATIONAL; f.a[d] = 1.5; nodes[d] = nratx; n[d] = 5; break;
            case 3: f.warp[d] = CTD_WARP_POW; f.a[d] = 0.5; nodes[d] = npow; n[d] = 4; break;
            case 4: f.warp[d] = CTD_WARP_RECIPROCAL; f.a[d] = 0.05; nodes[d] = nrec; n[d] = 3; break;
            case 5: f.warp[d] = CTD_WARP_EXPINVPOW; f.a[d] = 2.0; nodes[d] = nexp; n[d] = 4; break;
            case 6: f.warp[d] = CTD_WARP_LOG1PSQ; f.a[d] = 0.5; nodes[d] = nsq; n[d] = 4; break;
            case 7: f.warp[d] = CTD_WARP_NEGLOG; f.a[d] = 1.0; nodes[d] = nneg; n[d] = 4; break;
            default: f.warp[d] = CTD_WARP_LINEAR; f.a[d] = 0.0; nodes[d] = none; n[d] = 1; break;
            }
            ax[d] = axis_of("x", f.warp[d], f.a[d], n[d], nodes[d]);
        }
        for (ch = 0; ch < 3; ch++) {
            unsigned s;
            for (s = 0; s < (1u << rank); s++)
                f.coef[ch][s] = 4.0 * urand() - 2.0;
        }
        /* Along a 1-node axis the function must be constant. */
        for (d = 0; d < rank; d++)
            if (n[d] == 1)
                for (ch = 0; ch < 3; ch++) {
                    unsigned s;
                    for (s = 0; s < (1u << rank); s++)
                        if (s & (1u << d))
                            f.coef[ch][s] = 0.0;
                }
        assert_ok(ctd_table_create(&t, "ml", CTD_F64, rank, ax, 3, CH3));
        fill_from(t, &f, nodes, n);
        for (trial = 0; trial < 400; trial++) {
            double x[CTD_MAX_RANK], w[CTD_MAX_RANK], want[3], got[3], scale = 0.0;
            unsigned clamped = 99;
            for (d = 0; d < rank; d++) {
                /* A point uniform in w between the end nodes (finite ones). */
                double lo = my_warp(f.warp[d], f.a[d], nodes[d][0]);
                double hi = my_warp(f.warp[d], f.a[d], nodes[d][n[d] - 1]);
                double ww = lo + (hi - lo) * urand();
                if (n[d] == 1) {
                    x[d] = nodes[d][0];
                } else {
                    switch (f.warp[d]) {
                    case CTD_WARP_LINEAR: x[d] = ww; break;
                    case CTD_WARP_LOG: x[d] = exp(ww) - f.a[d]; break;
                    case CTD_WARP_RATIONAL: x[d] = f.a[d] * ww / (1.0 - ww); break;
                    case CTD_WARP_POW: x[d] = pow(ww, 1.0 / f.a[d]); break;
                    case CTD_WARP_RECIPROCAL: x[d] = -1.0 / ww - f.a[d]; break;
                    case CTD_WARP_LOG1PSQ: x[d] = f.a[d] * sqrt(expm1(ww)); break;
                    case CTD_WARP_NEGLOG: x[d] = f.a[d] - exp(-ww); break;
                    default: x[d] = ww > 0.0 ? pow(-log(ww), -f.a[d]) : 0.0; break;
                    }
                    if (x[d] < nodes[d][0])
                        x[d] = nodes[d][0];
                }
                w[d] = my_warp(f.warp[d], f.a[d], x[d]);
            }
            ml_eval(&f, w, want);
            assert_ok(ctd_table_eval(t, x, got, &clamped));
            assert_int_equal(clamped, 0);
            for (ch = 0; ch < 3; ch++) {
                unsigned s;
                for (s = 0; s < (1u << rank); s++)
                    scale += fabs(f.coef[ch][s]);
            }
            /* Rounding grows with the size of the terms: scale by the |w| too. */
            for (d = 0; d < rank; d++)
                scale *= 1.0 + fabs(w[d]);
            for (ch = 0; ch < 3; ch++)
                assert_close(got[ch], want[ch], 1e-13 * scale, 0.0);
        }
        /* At every node the stored value comes back, to rounding: the lerp
         * v0 + s (v1 - v0) at s = 1 may differ from v1 by an ulp of the
         * corner values. */
        {
            const double *v = tvals(t);
            size_t k, total = ctd_table_value_count(t) / 3;
            double vmax = 0.0;
            for (k = 0; k < 3 * total; k++)
                vmax = fmax(vmax, fabs(v[k]));
            for (k = 0; k < total; k++) {
                size_t rem = k, idx[CTD_MAX_RANK];
                double x[CTD_MAX_RANK], got[3];
                unsigned cl;
                for (d = rank - 1; d >= 0; d--) {
                    idx[d] = rem % n[d];
                    rem /= n[d];
                }
                for (d = 0; d < rank; d++)
                    x[d] = nodes[d][idx[d]];
                assert_ok(ctd_table_eval(t, x, got, &cl));
                assert_int_equal(cl, 0);
                for (ch = 0; ch < 3; ch++)
                    assert_close(got[ch], v[3 * k + ch], 4.0 * rank * DBL_EPSILON * vmax, 0.0);
            }
        }
        ctd_table_free(t);
    }
}

static void test_multilinear_rank1(void **state) { (void)state; check_multilinear_rank(1); }
static void test_multilinear_rank2(void **state) { (void)state; check_multilinear_rank(2); }
static void test_multilinear_rank3(void **state) { (void)state; check_multilinear_rank(3); }
static void test_multilinear_rank4(void **state) { (void)state; check_multilinear_rank(4); }
static void test_multilinear_rank5(void **state) { (void)state; check_multilinear_rank(5); }

/* A 1-node axis: constant along it; any other coordinate is a clamp. */
static void test_one_node_axis(void **state)
{
    static const double n0[] = {2.0}, n1[] = {0.0, 1.0};
    ctd_axis ax[2] = {{0}};
    ctd_table *t;
    double x[2], out[1];
    unsigned cl;
    (void)state;
    ax[0] = axis_of("a", CTD_WARP_LOG, 0.0, 1, n0);
    ax[1] = axis_of("b", CTD_WARP_LINEAR, 0.0, 2, n1);
    assert_ok(ctd_table_create(&t, "one", CTD_F64, 2, ax, 1, CH1));
    ctd_table_values(t)[0] = 3.0;
    ctd_table_values(t)[1] = 5.0;
    x[0] = 2.0;
    x[1] = 0.25;
    assert_ok(ctd_table_eval(t, x, out, &cl));
    assert_int_equal(cl, 0);
    assert_close(out[0], 3.5, 0, 1e-15);
    x[0] = 7.0;
    assert_ok(ctd_table_eval(t, x, out, &cl));
    assert_int_equal(cl, 1);
    assert_close(out[0], 3.5, 0, 1e-15);
    x[0] = -7.0; /* outside the log warp's domain: still just clamped */
    assert_ok(ctd_table_eval(t, x, out, &cl));
    assert_int_equal(cl, 1);
    assert_close(out[0], 3.5, 0, 1e-15);
    ctd_table_free(t);
}

/* ---- analytic functions and the interpolation error bound ------------------------- */

/* Rank 1, nodes uneven in w = ln x: f(x) = sin(3 ln x) = g(w), g'' = -9 sin(3w).
 * On a cell of width h, |f - If| <= h^2/8 max|g''| <= 9 h^2 / 8.  The bound
 * must hold at every point, and be nearly attained at the cell centres of
 * the widest cell where |g''| is near its maximum. */
static void test_analytic_rank1(void **state)
{
    enum { N = 41 };
    double nodes[N];
    ctd_axis ax = {0};
    ctd_table *t;
    size_t i, k;
    double worst_ratio = 0.0;
    (void)state;
    for (i = 0; i < N; i++) {
        double s = (double)i / (N - 1);
        nodes[i] = exp(-2.0 + 4.0 * (s + 0.05 * sin(6.0 * s))); /* uneven in w */
    }
    ax = axis_of("x", CTD_WARP_LOG, 0.0, N, nodes);
    assert_ok(ctd_table_create(&t, "sin", CTD_F64, 1, &ax, 1, CH1));
    for (i = 0; i < N; i++)
        ctd_table_values(t)[i] = sin(3.0 * log(nodes[i]));
    for (i = 0; i + 1 < N; i++) {
        double w0 = log(nodes[i]), w1 = log(nodes[i + 1]), h = w1 - w0;
        /* Local bound: max |g''| on the cell (sin is bounded by 1; refine with
         * the cell maximum of |sin(3w)| sampled densely plus a margin). */
        double gmax = 0.0;
        for (k = 0; k <= 64; k++) {
            double s = fabs(sin(3.0 * (w0 + h * (double)k / 64.0)));
            if (s > gmax)
                gmax = s;
        }
        gmax = 9.0 * fmin(1.0, gmax + 1.5 * 3.0 * h / 64.0);
        for (k = 1; k < 16; k++) {
            double w = w0 + h * (double)k / 16.0, x = exp(w), got, err, bound;
            assert_ok(ctd_table_eval(t, &x, &got, NULL));
            err = fabs(got - sin(3.0 * w));
            bound = h * h / 8.0 * gmax;
            assert_true(err <= bound * (1.0 + 1e-9) + 1e-15);
            if (k == 8 && err / bound > worst_ratio)
                worst_ratio = err / bound;
        }
    }
    /* The bound is tight (the test could not pass with a much worse lookup). */
    assert_true(worst_ratio > 0.9);
    ctd_table_free(t);
}

/* Rank 3: f = sin(x) cos(2y) exp(z/2) on a linear, a pow (w = y^0.5, so f is
 * cos(2 w^2) in w) and a rational axis.  Bound: sum over axes of
 * h_d^2/8 max|d^2 f/dw_d^2| over the box. */
static double f3(double x, double y, double z) { return sin(x) * cos(2.0 * y) * exp(z / 2.0); }

static void test_analytic_rank3(void **state)
{
    enum { NX = 17, NY = 21, NZ = 13 };
    double nx[NX], ny[NY], nz[NZ];
    ctd_axis ax[3] = {{0}};
    ctd_table *t;
    double hx, hy, hz, bx, by, bz, bound, maxerr = 0.0;
    size_t i, j, k;
    int trial;
    (void)state;
    for (i = 0; i < NX; i++)
        nx[i] = -1.0 + 3.0 * (double)i / (NX - 1);
    for (j = 0; j < NY; j++) {
        double w = 1.2 * (double)j / (NY - 1); /* uniform in w = sqrt(y) */
        ny[j] = w * w;
    }
    for (k = 0; k < NZ; k++) {
        double w = 0.6 * (double)k / (NZ - 1); /* w = z/(z+1) */
        nz[k] = w / (1.0 - w);
    }
    ax[0] = axis_of("x", CTD_WARP_LINEAR, 0.0, NX, nx);
    ax[1] = axis_of("y", CTD_WARP_POW, 0.5, NY, ny);
    ax[2] = axis_of("z", CTD_WARP_RATIONAL, 1.0, NZ, nz);
    assert_ok(ctd_table_create(&t, "f3", CTD_F64, 3, ax, 1, CH1));
    for (i = 0; i < NX; i++)
        for (j = 0; j < NY; j++)
            for (k = 0; k < NZ; k++)
                ctd_table_values(t)[(i * NY + j) * NZ + k] = f3(nx[i], ny[j], nz[k]);
    hx = 3.0 / (NX - 1);
    hy = 1.2 / (NY - 1);
    hz = 0.6 / (NZ - 1);
    /* z = w/(1-w), z in [0, 1.5]: exp(z/2) <= exp(0.75).
     * d2/dx2: |sin x| <= 1 -> 1 * exp(0.75).
     * d2/dw2 cos(2 w^2) = -4 sin(2w^2) - 16 w^2 cos(2w^2): <= 4 + 16*1.44.
     * d2/dw2 exp(z(w)/2), z' = 1/(1-w)^2, z'' = 2/(1-w)^3:
     *   exp(z/2) (z'^2/4 + z''/2) <= exp(0.75) (1/(4*0.4^4) + 1/0.4^3). */
    bx = exp(0.75);
    by = (4.0 + 16.0 * 1.44) * exp(0.75);
    bz = exp(0.75) * (1.0 / (4.0 * pow(0.4, 4)) + 1.0 / pow(0.4, 3));
    bound = (hx * hx * bx + hy * hy * by + hz * hz * bz) / 8.0;
    for (trial = 0; trial < 3000; trial++) {
        double wy = 1.2 * urand(), wz = 0.6 * urand();
        double x[3], got;
        x[0] = -1.0 + 3.0 * urand();
        x[1] = wy * wy;
        x[2] = wz / (1.0 - wz);
        assert_ok(ctd_table_eval(t, x, &got, NULL));
        maxerr = fmax(maxerr, fabs(got - f3(x[0], x[1], x[2])));
    }
    assert_true(maxerr <= bound);
    assert_true(maxerr > 0.02 * bound); /* but it is a real interpolation */
    ctd_table_free(t);
}

/* ---- clamping ------------------------------------------------------------------------ */

static void test_clamp_flags(void **state)
{
    static const double n0[] = {0.0, 1.0, 2.0}, n1[] = {1.0, 2.0, 4.0}, n2[] = {-1.0, 1.0};
    ctd_axis ax[3] = {{0}};
    ctd_table *t;
    double *v;
    size_t i;
    (void)state;
    ax[0] = axis_of("a", CTD_WARP_LINEAR, 0.0, 3, n0);
    ax[1] = axis_of("b", CTD_WARP_LOG, 0.0, 3, n1);
    ax[2] = axis_of("c", CTD_WARP_LINEAR, 0.0, 2, n2);
    assert_ok(ctd_table_create(&t, "cl", CTD_F64, 3, ax, 1, CH1));
    v = ctd_table_values(t);
    for (i = 0; i < 18; i++)
        v[i] = (double)(i * i % 7) - 2.5;
    {
        /* Each axis below and above its range, alone and combined. */
        static const double lo[3] = {0.0, 1.0, -1.0}, hi[3] = {2.0, 4.0, 1.0};
        static const double in[3] = {0.6, 2.5, 0.2};
        unsigned mask;
        for (mask = 0; mask < 27; mask++) {
            double x[3], xc[3], got, want;
            unsigned cl, expect = 0, m = mask;
            int d;
            for (d = 0; d < 3; d++, m /= 3) {
                int side = (int)(m % 3);
                if (side == 0) {
                    x[d] = xc[d] = in[d];
                } else if (side == 1) {
                    x[d] = d == 1 ? 0.5 : lo[d] - 0.75;
                    xc[d] = lo[d];
                    expect |= 1u << d;
                } else {
                    x[d] = d == 2 ? INFINITY : hi[d] * 3.0;
                    xc[d] = hi[d];
                    expect |= 1u << d;
                }
            }
            assert_ok(ctd_table_eval(t, x, &got, &cl));
            assert_int_equal(cl, expect);
            assert_ok(ctd_table_eval(t, xc, &want, &cl));
            assert_int_equal(cl, 0);
            assert_true(got == want);
        }
    }
    {
        /* -inf and a log axis's out-of-domain values are clamped, not NaN. */
        double x[3] = {-INFINITY, -5.0, 0.0}, got;
        unsigned cl;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 3);
        assert_true(isfinite(got));
    }
    ctd_table_free(t);
}

/* u-style clamp: queries clamp to [clamp_lo, clamp_hi] strictly inside the
 * node range, the stored nodes outside it still define the interpolant. */
static void test_inner_clamp_range(void **state)
{
    static const double n0[] = {0.0, 1.0, 2.0, 3.0, 4.0};
    ctd_axis ax = axis_of("u", CTD_WARP_LINEAR, 0.0, 5, n0);
    ctd_table *t;
    double x, got;
    unsigned cl;
    size_t i;
    ctd_axis back = {0};
    (void)state;
    ax.clamp_lo = 0.5;
    ax.clamp_hi = 3.25;
    assert_ok(ctd_table_create(&t, "u", CTD_F64, 1, &ax, 1, CH1));
    for (i = 0; i < 5; i++)
        ctd_table_values(t)[i] = (double)(i * i); /* 0 1 4 9 16 */
    assert_ok(ctd_table_axis(t, 0, &back));
    assert_true(back.clamp_lo == 0.5 && back.clamp_hi == 3.25);
    x = 0.2;
    assert_ok(ctd_table_eval(t, &x, &got, &cl));
    assert_int_equal(cl, 1);
    assert_close(got, 0.5, 0, 1e-15);
    x = 0.0; /* a node, but outside the clamp range */
    assert_ok(ctd_table_eval(t, &x, &got, &cl));
    assert_int_equal(cl, 1);
    assert_close(got, 0.5, 0, 1e-15);
    x = 3.9;
    assert_ok(ctd_table_eval(t, &x, &got, &cl));
    assert_int_equal(cl, 1);
    assert_close(got, 9.0 + 0.25 * 7.0, 0, 1e-15);
    x = 3.25;
    assert_ok(ctd_table_eval(t, &x, &got, &cl));
    assert_int_equal(cl, 0);
    x = 2.5;
    assert_ok(ctd_table_eval(t, &x, &got, &cl));
    assert_int_equal(cl, 0);
    assert_close(got, 6.5, 0, 1e-15);
    ctd_table_free(t);
}

/* +inf is a valid query on an axis whose last node is +inf. */
static void test_infinite_node(void **state)
{
    static const double n1[] = {0.0, 1.0};
    double n0[] = {0.0, 1.0, 3.0, 0.0};
    ctd_axis ax[2] = {{0}};
    ctd_table *t;
    double x[2], got;
    unsigned cl;
    int warp;
    (void)state;
    n0[3] = INFINITY;
    for (warp = CTD_WARP_RATIONAL; warp <= CTD_WARP_EXPINVPOW; warp++) {
        double a = warp == CTD_WARP_RATIONAL ? 2.0 : 1.5;
        size_t i;
        ax[0] = axis_of("t", warp, a, 4, n0);
        ax[1] = axis_of("p", CTD_WARP_LINEAR, 0.0, 2, n1);
        assert_ok(ctd_table_create(&t, "inf", CTD_F64, 2, ax, 1, CH1));
        for (i = 0; i < 8; i++)
            ctd_table_values(t)[i] = (double)(i + 1); /* v[i][j] = 2i + j + 1 */
        x[0] = INFINITY;
        x[1] = 0.5;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        assert_close(got, 7.5, 0, 1e-15);
        /* A large finite t sits between the last two nodes, in w. */
        x[0] = 1e6;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        {
            double w2 = my_warp(warp, a, 3.0), wx = my_warp(warp, a, 1e6);
            double s = (wx - w2) / (1.0 - w2);
            assert_close(got, 5.5 + 2.0 * s, 0, 1e-12);
        }
        x[0] = -INFINITY;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 1);
        assert_close(got, 1.5, 0, 1e-15);
        ctd_table_free(t);
    }
    /* On an ordinary axis +inf is clamped to the last node. */
    ax[0] = axis_of("t", CTD_WARP_LINEAR, 0.0, 2, n1);
    assert_ok(ctd_table_create(&t, "lin", CTD_F64, 1, ax, 1, CH1));
    ctd_table_values(t)[0] = 1.0;
    ctd_table_values(t)[1] = 2.0;
    x[0] = INFINITY;
    assert_ok(ctd_table_eval(t, x, &got, &cl));
    assert_int_equal(cl, 1);
    assert_true(got == 2.0);
    ctd_table_free(t);
}

/* ---- NaN coordinates ---------------------------------------------------------------------- */

static void test_nan_coords(void **state)
{
    static const double n0[] = {0.0, 1.0}, n1[] = {0.0, 2.0};
    ctd_axis ax[2] = {{0}};
    ctd_table *t;
    double x[2], out[3] = {7, 7, 7};
    double pts[8], outs[12];
    unsigned cl = 0, cls[4];
    int d;
    (void)state;
    ax[0] = axis_of("a", CTD_WARP_LINEAR, 0.0, 2, n0);
    ax[1] = axis_of("b", CTD_WARP_LINEAR, 0.0, 2, n1);
    assert_ok(ctd_table_create(&t, "nan", CTD_F64, 2, ax, 3, CH3));
    {
        double *v = ctd_table_values(t);
        size_t i;
        for (i = 0; i < 12; i++)
            v[i] = 1.0 + (double)i;
    }
    for (d = 0; d < 2; d++) {
        x[0] = 0.5;
        x[1] = 0.5;
        x[d] = NAN;
        out[0] = out[1] = out[2] = 7.0;
        assert_int_equal(ctd_table_eval(t, x, out, &cl), CTD_E_INVAL);
        assert_int_equal(cl, CTD_CLAMP_INVALID);
        assert_true(out[0] == 0.0 && out[1] == 0.0 && out[2] == 0.0);
        assert_int_equal(ctd_table_eval(t, x, out, NULL), CTD_E_INVAL);
    }
    /* Batch: every point processed, bad ones zeroed and flagged. */
    pts[0] = 0.5; pts[1] = 1.0;
    pts[2] = NAN; pts[3] = 1.0;
    pts[4] = 2.0; pts[5] = 1.0;
    pts[6] = 0.0; pts[7] = NAN;
    memset(outs, 0x55, sizeof outs);
    assert_int_equal(ctd_table_eval_batch(t, 4, pts, outs, cls), CTD_E_INVAL);
    assert_int_equal(cls[0], 0);
    assert_int_equal(cls[1], CTD_CLAMP_INVALID);
    assert_int_equal(cls[2], 1);
    assert_int_equal(cls[3], CTD_CLAMP_INVALID);
    assert_ok(ctd_table_eval(t, pts, out, NULL));
    assert_memory_equal(outs, out, sizeof out);
    assert_true(outs[3] == 0.0 && outs[4] == 0.0 && outs[5] == 0.0);
    assert_ok(ctd_table_eval(t, pts + 4, out, NULL));
    assert_memory_equal(outs + 6, out, sizeof out);
    assert_true(outs[9] == 0.0 && outs[10] == 0.0 && outs[11] == 0.0);
    assert_int_equal(ctd_table_eval_batch(t, 4, pts, outs, NULL), CTD_E_INVAL);
    /* Bad arguments. */
    assert_int_equal(ctd_table_eval(NULL, x, out, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_table_eval(t, NULL, out, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_table_eval(t, x, NULL, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_table_eval_batch(NULL, 1, pts, outs, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_table_eval_batch(t, 1, NULL, outs, NULL), CTD_E_INVAL);
    assert_ok(ctd_table_eval_batch(t, 0, NULL, NULL, NULL));
    ctd_table_free(t);
}

/* ---- relative axes ------------------------------------------------------------------- */

/* beta_rel style: axis 1 stores r = beta / f(p), f piecewise linear through
 * knots; lookups take absolute beta.  The stored function is bilinear in
 * (p, r), so evaluating at beta = r f(p) must give it back exactly. */
static double my_rel(const double *kx, const double *ky, size_t n, double y)
{
    size_t j;
    if (y <= kx[0])
        return ky[0];
    if (y >= kx[n - 1])
        return ky[n - 1];
    for (j = 0; j + 1 < n; j++)
        if (y <= kx[j + 1])
            return ky[j] + (ky[j + 1] - ky[j]) * (y - kx[j]) / (kx[j + 1] - kx[j]);
    return ky[n - 1];
}

static void test_relative_axis(void **state)
{
    static const double np[] = {0.2, 0.5, 1.0, 2.0, 5.0};
    static const double nr[] = {0.0, 0.25, 0.6, 1.0};
    static const double kx[] = {0.3, 1.0, 1.5, 4.0};
    static const double ky[] = {0.9, 0.5, 0.45, 0.06};
    ctd_axis ax[2] = {{0}}, back = {0};
    ctd_table *t;
    double *v;
    size_t i, j;
    int trial;
    (void)state;
    ax[0] = axis_of("p", CTD_WARP_LOG, 0.0, 5, np);
    ax[1] = axis_of("beta_rel", CTD_WARP_LINEAR, 0.0, 4, nr);
    ax[1].rel_axis = 0;
    ax[1].rel_n = 4;
    ax[1].rel_x = kx;
    ax[1].rel_y = ky;
    assert_ok(ctd_table_create(&t, "conv", CTD_F64, 2, ax, 1, CH1));
    assert_ok(ctd_table_axis(t, 1, &back));
    assert_int_equal(back.rel_axis, 0);
    assert_int_equal(back.rel_n, 4);
    assert_memory_equal(back.rel_x, kx, sizeof kx);
    assert_memory_equal(back.rel_y, ky, sizeof ky);
    v = ctd_table_values(t);
    /* g(p, r) = 1 + 2 ln p - 3 r + 0.5 r ln p */
    for (i = 0; i < 5; i++)
        for (j = 0; j < 4; j++)
            v[i * 4 + j] = 1.0 + 2.0 * log(np[i]) - 3.0 * nr[j] + 0.5 * nr[j] * log(np[i]);
    for (trial = 0; trial < 500; trial++) {
        double p = exp(log(0.2) + (log(5.0) - log(0.2)) * urand());
        double r = urand();
        double x[2], got, want;
        unsigned cl;
        x[0] = p;
        x[1] = r * my_rel(kx, ky, 4, p); /* absolute beta */
        want = 1.0 + 2.0 * log(p) - 3.0 * r + 0.5 * r * log(p);
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        assert_close(got, want, 1e-12, 1e-12);
        /* beta above betamax(p): clamped to r = 1 on axis 1 only. */
        x[1] = 1.5 * my_rel(kx, ky, 4, p);
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 2);
        assert_close(got, 1.0 + 2.0 * log(p) - 3.0 + 0.5 * log(p), 1e-12, 1e-12);
    }
    {
        /* p below the first knot (0.2 < 0.3): f constant = 0.9. */
        double x[2] = {0.2, 0.45}, got;
        unsigned cl;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        assert_close(got, 1.0 + 2.0 * log(0.2) - 1.5 + 0.25 * log(0.2), 1e-12, 1e-12);
        /* p above the last knot but inside the axis (5 > 4): f = 0.06. */
        x[0] = 5.0;
        x[1] = 0.03;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        assert_close(got, 1.0 + 2.0 * log(5.0) - 1.5 + 0.25 * log(5.0), 1e-12, 1e-12);
        /* Knot interior: p = 1.25 halfway between knots 1.0 and 1.5. */
        x[0] = 1.25;
        x[1] = 0.475 * 0.6;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_close(got, 1.0 + 2.0 * log(1.25) - 1.8 + 0.3 * log(1.25), 1e-12, 1e-12);
        /* Infinite beta: clamped, finite. */
        x[1] = INFINITY;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 2);
        assert_true(isfinite(got));
    }
    ctd_table_free(t);
}

/* ---- batch and threads ------------------------------------------------------------- */

static ctd_table *make_rank4(void)
{
    static const double n0[] = {0.1, 0.3, 1.0, 3.0};
    static const double n1[] = {0.0, 0.5, 1.0, 2.0, 0.0};
    static const double n2[] = {1.5, 2.0, 4.0};
    static const double n3[] = {0.0, 0.01, 0.1, 1.0, 10.0, 100.0};
    static const double kx[] = {0.1, 3.0}, ky[] = {1.0, 0.5};
    double n1x[5];
    ctd_axis ax[4] = {{0}};
    ctd_table *t;
    size_t i;
    memcpy(n1x, n1, sizeof n1x);
    n1x[4] = INFINITY;
    ax[0] = axis_of("p", CTD_WARP_LOG, 0.0, 4, n0);
    ax[1] = axis_of("t", CTD_WARP_RATIONAL, 1.0, 5, n1x);
    ax[2] = axis_of("c", CTD_WARP_RECIPROCAL, 0.0, 3, n2);
    ax[3] = axis_of("u", CTD_WARP_POW, 0.25, 6, n3);
    ax[3].clamp_lo = 0.001;
    ax[3].clamp_hi = 50.0;
    ax[1].rel_axis = 0;
    ax[1].rel_n = 2;
    ax[1].rel_x = kx;
    ax[1].rel_y = ky;
    if (ctd_table_create(&t, "r4", CTD_F64, 4, ax, 3, CH3) != CTD_OK)
        return NULL;
    for (i = 0; i < ctd_table_value_count(t); i++)
        ctd_table_values(t)[i] = sin(0.37 * (double)i) + 0.01 * (double)i;
    return t;
}

#define NPTS 3000
static double g_pts[NPTS * 4];

static void make_points(void)
{
    size_t k;
    for (k = 0; k < NPTS; k++) {
        g_pts[4 * k + 0] = 0.05 + 3.2 * urand();
        g_pts[4 * k + 1] = k % 97 == 0 ? INFINITY : 3.0 * urand() * urand();
        g_pts[4 * k + 2] = 1.0 + 3.5 * urand();
        g_pts[4 * k + 3] = k % 13 == 0 ? 0.0 : pow(10.0, -3.5 + 6.0 * urand());
        if (k % 211 == 5)
            g_pts[4 * k + 2] = NAN;
    }
}

static void test_batch_equals_single(void **state)
{
    ctd_table *t = make_rank4();
    double *out = malloc(NPTS * 3 * sizeof *out);
    unsigned *cl = malloc(NPTS * sizeof *cl);
    size_t k;
    int rc, any_clamped = 0, any_bad = 0;
    (void)state;
    assert_non_null(t);
    assert_non_null(out);
    assert_non_null(cl);
    make_points();
    rc = ctd_table_eval_batch(t, NPTS, g_pts, out, cl);
    assert_int_equal(rc, CTD_E_INVAL); /* some points carry NaN */
    for (k = 0; k < NPTS; k++) {
        double one[3];
        unsigned c1;
        int r1 = ctd_table_eval(t, g_pts + 4 * k, one, &c1);
        assert_int_equal(c1, cl[k]);
        assert_memory_equal(one, out + 3 * k, sizeof one);
        assert_int_equal(r1, cl[k] == CTD_CLAMP_INVALID ? CTD_E_INVAL : CTD_OK);
        assert_true(isfinite(one[0]) && isfinite(one[1]) && isfinite(one[2]));
        any_clamped |= cl[k] != 0 && cl[k] != CTD_CLAMP_INVALID;
        any_bad |= cl[k] == CTD_CLAMP_INVALID;
    }
    assert_true(any_clamped && any_bad);
    free(out);
    free(cl);
    ctd_table_free(t);
}

static void test_columns_equal_batch(void **state)
{
    ctd_table *t = make_rank4();
    double *out = malloc(NPTS * 3 * sizeof *out), *out2 = malloc(NPTS * 3 * sizeof *out2);
    double *col[4];
    unsigned *cl = malloc(NPTS * sizeof *cl), *cl2 = malloc(NPTS * sizeof *cl2);
    const double *ccol[4];
    size_t k;
    int d;
    (void)state;
    assert_non_null(t);
    assert_true(out && out2 && cl && cl2);
    make_points();
    for (d = 0; d < 4; d++) {
        col[d] = malloc(NPTS * sizeof(double));
        assert_non_null(col[d]);
        for (k = 0; k < NPTS; k++)
            col[d][k] = g_pts[4 * k + (size_t)d];
        ccol[d] = col[d];
    }
    assert_int_equal(ctd_table_eval_batch(t, NPTS, g_pts, out, cl), CTD_E_INVAL);
    assert_int_equal(ctd_table_eval_columns(t, NPTS, ccol, out2, cl2), CTD_E_INVAL);
    assert_memory_equal(out, out2, NPTS * 3 * sizeof *out);
    assert_memory_equal(cl, cl2, NPTS * sizeof *cl);
    /* clamped may be NULL; a NULL column is refused */
    assert_int_equal(ctd_table_eval_columns(t, NPTS, ccol, out2, NULL), CTD_E_INVAL);
    assert_memory_equal(out, out2, NPTS * 3 * sizeof *out);
    ccol[2] = NULL;
    assert_int_equal(ctd_table_eval_columns(t, 4, ccol, out2, cl2), CTD_E_INVAL);
    assert_int_equal(ctd_table_eval_columns(t, 0, NULL, NULL, NULL), CTD_OK);
    for (d = 0; d < 4; d++)
        free(col[d]);
    free(out);
    free(out2);
    free(cl);
    free(cl2);
    ctd_table_free(t);
}

static ctd_table *copy_as(const ctd_table *t, const char *id);

/* The same table under another id: no typed kind, but the same kernel,
 * which is chosen by layout; then switched to the generic instance (LIN,
 * or CUBIC for a cubic table), to compare the kernel against it. */
static ctd_table *generic_copy(const ctd_table *t)
{
    ctd_table *c = copy_as(t, "generic");
    assert_int_equal(c->kind, CTD__KIND_NONE);
    assert_int_equal(c->kern, t->kern);
    c->kern = t->any_cubic ? CTD__KERN_CUBIC : CTD__KERN_LIN;
    return c;
}

/* ctd_g1_eval (and ctd_table_eval on the same table) take a hand-written
 * kernel on ctd's g1 layouts: it must agree bit for bit with the generic
 * lookup, flags and statuses included, also for points outside the range,
 * at infinity and NaN. */
static void test_typed_kernel_matches_generic(void **state)
{
    static const char *ranges[3] = {"compact", "hp17", "compact"};
    ctd_axis_override cub[1] = {{"t", NAN, NAN, 0, -1, 0.0, 3}};
    int r;
    (void)state;
    for (r = 0; r < 3; r++) {
        /* the third: compact with a cubic t axis, which no kernel takes */
        ctd_table *t = gen_table("g1", ranges[r], 0, 0.0, r == 2 ? 1 : 0, cub);
        ctd_table *g = generic_copy(t);
        uint64_t seed = 12345;
        int k, nclamp = 0;
        /* compact: every axis uniform, t relative to p */
        if (r == 0)
            assert_int_equal(t->kern, CTD__KERN_LIN_U);
        assert_int_equal(t->kern == CTD__KERN_CUBIC, r == 2);
        assert_int_equal(t->any_cubic, r == 2);
        for (k = 0; k < 20000; k++) {
            double x[2], a, b;
            unsigned ca = 7, cb = 9;
            int ra, rb;
            uint64_t z = (seed += 0x9E3779B97F4A7C15ull);
            double u1 = (double)(z >> 11) * 0x1.0p-53;
            z = (seed += 0x9E3779B97F4A7C15ull);
            double u2 = (double)((z ^ (z >> 29)) >> 11) * 0x1.0p-53;
            x[0] = -0.5 + 6.0 * u1;                /* p: beyond both ends */
            x[1] = pow(10.0, -16.0 + 30.0 * u2);   /* t: 1e-16 .. 1e14 */
            if (k % 97 == 0)
                x[1] = INFINITY;
            if (k % 89 == 0)
                x[1] = -x[1];
            if (k % 83 == 0)
                x[k % 2] = NAN;
            if (k % 79 == 0)
                x[0] = k % 2 ? 0.05 : 5.0;        /* the ends themselves */
            ra = ctd_table_eval(g, x, &a, &ca);
            rb = ctd_g1_eval(t, x[0], x[1], 0, &b, &cb);
            assert_int_equal(ra, rb);
            assert_int_equal(ca, cb);
            assert_memory_equal(&a, &b, sizeof a);
            rb = ctd_table_eval(t, x, &b, &cb);
            assert_int_equal(ra, rb);
            assert_int_equal(ca, cb);
            assert_memory_equal(&a, &b, sizeof a);
            assert_true(isfinite(b) && b >= 0.0 && b <= 1.0);
            nclamp += cb != 0;
        }
        assert_true(nclamp > 1000);
        ctd_table_free(t);
        ctd_table_free(g);
    }
}

/* renorm and conv kernels (the LIN_UABS instance) against the generic lookup of a
 * copy, bit for bit, on small tables with uniform linear-interpolated axes. */
static void test_uniform_kernels_match_generic(void **state)
{
    ctd_axis_override rn[3] = {{"sin_theta", 0.0, 0.99, 7, CTD_WARP_POW, 2.0, 1},
                               {"b", 0.2, 50.0, 6, CTD_WARP_LOG, 0.0, 1},
                               {"c", 1.5, 3.0, 4, CTD_WARP_LOG, -1.0, 1}};
    /* linear (interp 1): the conv presets are cubic, which the kernel does not take */
    ctd_axis_override cv[4] = {{"p", 1.0, 2.0, 2, -1, 0.0, 1},
                               {"beta", 0.15, 0.2, 2, -1, 0.0, 1},
                               {"c", 2.5, 3.0, 2, -1, 0.0, 1},
                               {"u", 0.0, 7.0, 5, -1, 0.0, 1}};
    int which;
    (void)state;
    for (which = 0; which < 2; which++) {
        ctd_table *t = which == 0 ? gen_table("renorm", "compact", 0, 0.0, 3, rn)
                                  : gen_table("conv", "compact", 0, 0.0, 4, cv);
        ctd_table *g = generic_copy(t);
        uint64_t seed = 777;
        int k, nbad = 0;
        assert_int_equal(t->kern, CTD__KERN_LIN_UABS);
        for (k = 0; k < 5000; k++) {
            double x[4], a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
            unsigned ca = 5, cb = 6;
            int d, ra, rb;
            for (d = 0; d < 4; d++) {
                uint64_t z = (seed += 0x9E3779B97F4A7C15ull);
                z = (z ^ (z >> 31)) * 0xBF58476D1CE4E5B9ull;
                x[d] = -1.0 + 8.0 * (double)(z >> 11) * 0x1.0p-53; /* beyond the ends */
            }
            x[1] = which == 0 ? pow(10.0, x[1] - 1.0) : 0.1 + 0.02 * x[1];
            if (k % 61 == 0)
                x[k % 3] = NAN;
            if (k % 67 == 0)
                x[(k + 1) % 3] = k % 2 ? INFINITY : -INFINITY;
            ra = ctd_table_eval(g, x, a, &ca);
            rb = which == 0 ? ctd_renorm_eval(t, x[0], x[1], x[2], 0, b, &cb)
                            : ctd_conv_eval(t, x[0], x[1], x[2], x[3], 0, b, &cb);
            assert_int_equal(ra, rb);
            assert_int_equal(ca, cb);
            assert_memory_equal(a, b, sizeof a);
            rb = ctd_table_eval(t, x, b, &cb);
            assert_int_equal(ra, rb);
            assert_int_equal(ca, cb);
            assert_memory_equal(a, b, sizeof a);
            nbad += ra != CTD_OK;
        }
        assert_true(nbad > 50);
        ctd_table_free(t);
        ctd_table_free(g);
    }
}

typedef struct worker {
    const ctd_table *t;
    double *out;
    unsigned *cl;
    int start;
} worker;

static void *work(void *arg)
{
    worker *w = arg;
    int rep;
    size_t k;
    for (rep = 0; rep < 4; rep++)
        for (k = 0; k < NPTS; k++) {
            size_t j = (k + (size_t)w->start * 977u) % NPTS; /* different orders */
            ctd_table_eval(w->t, g_pts + 4 * j, w->out + 3 * j, &w->cl[j]);
        }
    return NULL;
}

static void test_threads(void **state)
{
    enum { NT = 6 };
    ctd_table *t = make_rank4();
    double *ref = malloc(NPTS * 3 * sizeof *ref);
    unsigned *refc = malloc(NPTS * sizeof *refc);
    pthread_t th[NT];
    worker w[NT];
    int i;
    (void)state;
    assert_non_null(t);
    make_points();
    ctd_table_eval_batch(t, NPTS, g_pts, ref, refc);
    for (i = 0; i < NT; i++) {
        w[i].t = t;
        w[i].out = malloc(NPTS * 3 * sizeof(double));
        w[i].cl = malloc(NPTS * sizeof(unsigned));
        w[i].start = i;
        assert_non_null(w[i].out);
        assert_non_null(w[i].cl);
        assert_int_equal(pthread_create(&th[i], NULL, work, &w[i]), 0);
    }
    for (i = 0; i < NT; i++) {
        assert_int_equal(pthread_join(th[i], NULL), 0);
        assert_memory_equal(w[i].out, ref, NPTS * 3 * sizeof(double));
        assert_memory_equal(w[i].cl, refc, NPTS * sizeof(unsigned));
        free(w[i].out);
        free(w[i].cl);
    }
    free(ref);
    free(refc);
    ctd_table_free(t);
}

/* f32 tables hold their values as float once quantised (as double before:
 * ctd_table_values() then NULL); a value float cannot hold keeps them
 * double, rounded. */
static void test_quantize(void **state)
{
    static const double n0[] = {0.0, 1.0, 2.0};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, n0);
    ctd_table *t;
    double *v, out[3];
    (void)state;
    assert_ok(ctd_table_create(&t, "q", CTD_F32, 1, &ax, 1, CH1));
    v = ctd_table_values(t);
    assert_non_null(v);
    v[0] = 0.1;
    v[1] = 1.0 / 3.0;
    v[2] = -2.5;
    ctd__table_quantize(t);
    assert_int_equal(t->vf32, 1);
    assert_null(ctd_table_values(t));
    assert_null(ctd_table_values_const(t));
    assert_ok(ctd_table_values_copy(t, 0, 3, out));
    assert_true(out[0] == (double)0.1f);
    assert_true(out[1] == (double)(float)(1.0 / 3.0));
    assert_true(out[2] == -2.5);
    assert_int_equal(ctd_table_values_copy(t, 2, 2, out), CTD_E_INVAL);
    assert_int_equal(ctd_table_values_copy(t, 4, 0, out), CTD_E_INVAL);
    assert_ok(ctd_table_values_copy(t, 3, 0, NULL));
    ctd__table_quantize(t); /* again: nothing to do */
    assert_true(tval(t, 1) == (double)(float)(1.0 / 3.0));
    ctd_table_free(t);
    assert_ok(ctd_table_create(&t, "q", CTD_F32, 1, &ax, 1, CH1));
    v = ctd_table_values(t);
    v[0] = 0.1;
    v[1] = 1e300;
    ctd__table_quantize(t);
    assert_int_equal(t->vf32, 0);
    assert_true(ctd_table_values(t) == v && v[0] == (double)0.1f && v[1] == 1e300);
    ctd_table_free(t);
}

/* ---- f32 held as float; kernels by layout ------------------------------------- */

/* A copy of t under id, held as double (a table being filled is), with its
 * axes, channels, encodings and values. */
static ctd_table *copy_as(const ctd_table *t, const char *id)
{
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    const char *ch[CTD_MAX_CHANNELS];
    ctd_table *c = NULL;
    int d, k;
    for (d = 0; d < ctd_table_rank(t); d++)
        assert_ok(ctd_table_axis(t, d, &ax[d]));
    for (k = 0; k < ctd_table_nchannels(t); k++)
        ch[k] = ctd_table_channel(t, k);
    assert_ok(ctd_table_create(&c, id, ctd_table_dtype(t), ctd_table_rank(t), ax,
                               ctd_table_nchannels(t), ch));
    assert_ok(ctd_table_values_copy(t, 0, ctd_table_value_count(t), ctd_table_values(c)));
    for (k = 0; k < ctd_table_nchannels(t); k++)
        assert_ok(ctd_table_set_encoding(c, k, ctd_table_encoding(t, k)));
    assert_int_equal(c->vf32, 0);
    return c;
}

/* The typed lookup of t's kind (CTD_E_INVAL for a table of none). */
static int typed_of(const ctd_table *t, const char *kind, const double *x, double *out,
                    unsigned *cl)
{
    if (strcmp(kind, "g1") == 0)
        return ctd_g1_lookup(t, x[0], x[1], out, cl);
    if (strcmp(kind, "renorm") == 0)
        return ctd_renorm_lookup(t, x[0], x[1], x[2], out, cl);
    return ctd_conv_lookup(t, x[0], x[1], x[2], x[3], out, cl);
}

/* Table t (held as float) against its copy held as double under another id:
 * the copy gets t's kernel (chosen by layout, not id) and no typed kind;
 * single, batch, column and typed lookups agree bit for bit, flags and
 * statuses included, at points inside, outside, at infinity and NaN. */
static void check_held_as_float(const ctd_table *t, const char *kind)
{
    enum { NP = 3 * CTD__CUBIC3_BLOCK + 5 }; /* full and partial blocks */
    ctd_table *c = copy_as(t, "not-a-kind");
    int rank = ctd_table_rank(t), nch = ctd_table_nchannels(t), d, k, rep;
    uint64_t seed = 4242;
    assert_int_equal(t->vf32, 1);
    assert_null(ctd_table_values_const(t));
    assert_int_equal(c->kern, t->kern);
    assert_int_equal(c->kind, CTD__KIND_NONE);
    for (rep = 0; rep < 40; rep++) {
        double pts[NP * CTD_MAX_RANK], colv[CTD_MAX_RANK][NP];
        const double *cols[CTD_MAX_RANK];
        double oa[NP * CTD_MAX_CHANNELS], ob[NP * CTD_MAX_CHANNELS];
        unsigned fa[NP], fb[NP];
        for (k = 0; k < NP; k++)
            for (d = 0; d < rank; d++) {
                ctd_axis a;
                double lo, hi, u;
                uint64_t z = (seed += 0x9E3779B97F4A7C15ull);
                memset(&a, 0, sizeof a);
                z = (z ^ (z >> 31)) * 0xBF58476D1CE4E5B9ull;
                u = (double)(z >> 11) * 0x1.0p-53;
                assert_ok(ctd_table_axis(t, d, &a));
                lo = a.nodes[0];
                hi = isfinite(a.nodes[a.n - 1]) ? a.nodes[a.n - 1] : lo + 100.0;
                if (a.rel_n > 0) /* absolute: times the largest factor */
                    hi *= a.rel_y[a.rel_n - 1] > a.rel_y[0] ? a.rel_y[a.rel_n - 1] : a.rel_y[0];
                pts[k * rank + d] = lo - 0.1 * (hi - lo) + 1.2 * (hi - lo) * u;
                if ((k + 3 * rep + d) % 53 == 0)
                    pts[k * rank + d] = (k + d) % 2 ? INFINITY : -INFINITY;
                if ((k + 7 * rep + d) % 71 == 0)
                    pts[k * rank + d] = NAN;
                if ((k + rep) % 29 == 0)
                    pts[k * rank + d] = a.nodes[(size_t)(k + rep) % a.n]; /* at a node */
                colv[d][k] = pts[k * rank + d];
            }
        for (d = 0; d < rank; d++)
            cols[d] = colv[d];
        for (k = 0; k < NP; k++) {
            int ra = ctd_table_eval(t, pts + k * rank, oa, &fa[0]);
            int rb = ctd_table_eval(c, pts + k * rank, ob, &fb[0]);
            assert_int_equal(ra, rb);
            assert_int_equal(fa[0], fb[0]);
            assert_memory_equal(oa, ob, (size_t)nch * sizeof(double));
            if (kind != NULL) {
                double ta[3] = {0, 0, 0}, tb[3] = {0, 0, 0};
                ra = typed_of(t, kind, pts + k * rank, ta, &fa[0]);
                assert_int_equal(ra, rb); /* the typed lookup: the same kernel */
                assert_memory_equal(ta, oa, sizeof(double)); /* its first channel */
                assert_int_equal(typed_of(c, kind, pts + k * rank, tb, NULL), CTD_E_INVAL);
            }
        }
        k = ctd_table_eval_batch(t, NP, pts, oa, fa);
        assert_int_equal(k, ctd_table_eval_batch(c, NP, pts, ob, fb));
        assert_memory_equal(oa, ob, NP * (size_t)nch * sizeof(double));
        assert_memory_equal(fa, fb, sizeof fa);
        assert_int_equal(ctd_table_eval_columns(t, NP, cols, ob, fb), k);
        assert_memory_equal(oa, ob, NP * (size_t)nch * sizeof(double));
        assert_memory_equal(fa, fb, sizeof fa);
    }
    ctd_table_free(c);
}

/* f32 tables are held as float in memory (half the bytes) and look up the
 * same bits as when held as double: the committed tables (g1: LIN_U,
 * renorm: CUBIC3, conv) and generated f32 tables of the other kernels. */
static void test_f32_held_as_float(void **state)
{
    static const char *files[2] = {"ctd-default.ctd", "ctd-compact.ctd"};
    static const char *kinds[3] = {"g1", "renorm", "conv"};
    ctd_axis_override rn[3] = {{"sin_theta", 0.0, 0.99, 7, CTD_WARP_POW, 2.0, 1},
                               {"b", 0.2, 50.0, 6, CTD_WARP_LOG, 0.0, 1},
                               {"c", 1.5, 3.0, 4, CTD_WARP_LOG, -1.0, 1}};
    ctd_axis_override gc[1] = {{"t", NAN, NAN, 0, -1, 0.0, 3}};
    const char *dir_env = getenv("CTD_TEST_DIR");
    int f, k, seen = 0;
    (void)state;
    for (f = 0; f < 2; f++) {
        char path[1024];
        ctd_file *cf = ctd_file_new();
        snprintf(path, sizeof path, "%s/../tables/%s", dir_env && *dir_env ? dir_env : "tests",
                 files[f]);
        assert_non_null(cf);
        if (ctd_file_read(cf, path) != CTD_OK) {
            print_message("%s not readable: skipped\n", path);
            ctd_file_free(cf);
            continue;
        }
        for (k = 0; k < 3; k++) {
            const ctd_table *t = ctd_file_get(cf, kinds[k]);
            assert_non_null(t);
            seen |= 1 << t->kern;
            check_held_as_float(t, kinds[k]);
        }
        ctd_file_free(cf);
    }
    for (k = 0; k < 4; k++) {
        /* linear uniform renorm (LIN_UABS), hp17 g1 (relative, expinvpow),
         * g1 with a cubic t axis (CUBIC), hp17 renorm (LIN_UABS) */
        static const char *ids[4] = {"renorm", "g1", "g1", "renorm"};
        static const char *ranges[4] = {"compact", "hp17", "compact", "hp17"};
        ctd_gen_opts o;
        ctd_table *t = NULL;
        ctd_gen_opts_init(&o);
        o.range = ranges[k];
        o.dtype = CTD_F32;
        o.n_overrides = k == 0 ? 3 : k == 2 ? 1 : 0;
        o.overrides = k == 0 ? rn : gc;
        assert_ok(ctd_generate(ids[k], &o, &t));
        seen |= 1 << t->kern;
        check_held_as_float(t, ids[k]);
        ctd_table_free(t);
    }
    assert_true(seen & (1 << CTD__KERN_LIN_U));
    assert_true(seen & (1 << CTD__KERN_LIN_UABS));
    assert_true(seen & (1 << CTD__KERN_CUBIC3));
    assert_true(seen & (1 << CTD__KERN_CUBIC));
}

/* The kernel is chosen by layout: a table under any id with g1's layout
 * (uniform axes, t relative to p) runs LIN_U, with renorm's (three cubic
 * axes) CUBIC3, one non-uniform axis LIN; the id only decides whether the
 * typed lookups accept it. */
static void test_kernel_by_layout(void **state)
{
    static const double un[4] = {0.0, 1.0, 2.0, 3.0}, nu[4] = {0.0, 1.0, 3.0, 7.0};
    static const double kx[2] = {0.0, 3.0}, ky[2] = {1.0, 2.0};
    ctd_axis ax[3];
    ctd_table *t;
    int d;
    (void)state;
    for (d = 0; d < 3; d++)
        ax[d] = axis_of(d == 0 ? "x" : d == 1 ? "y" : "z", CTD_WARP_LINEAR, 0.0, 4, un);
    assert_ok(ctd_table_create(&t, "anything", CTD_F64, 3, ax, 1, CH1));
    assert_int_equal(t->kern, CTD__KERN_LIN_UABS);
    ctd_table_free(t);
    ax[1].nodes = nu;
    assert_ok(ctd_table_create(&t, "renorm", CTD_F64, 3, ax, 1, CH1));
    assert_int_equal(t->kern, CTD__KERN_LIN);
    assert_int_equal(t->kind, CTD__KIND_RENORM); /* the typed API's check, by id */
    ctd_table_free(t);
    ax[1].nodes = un;
    ax[1].rel_axis = 0;
    ax[1].rel_n = 2;
    ax[1].rel_x = kx;
    ax[1].rel_y = ky;
    assert_ok(ctd_table_create(&t, "anything", CTD_F64, 3, ax, 1, CH1));
    assert_int_equal(t->kern, CTD__KERN_LIN_U);
    ctd_table_free(t);
    ax[1].rel_n = 0;
    for (d = 0; d < 3; d++)
        ax[d].interp = 3;
    assert_ok(ctd_table_create(&t, "anything", CTD_F32, 3, ax, 1, CH1));
    assert_int_equal(t->kern, CTD__KERN_CUBIC3);
    ctd_table_free(t);
    ax[2].n = 3; /* a cubic axis of 3 nodes is linear: not CUBIC3 */
    assert_ok(ctd_table_create(&t, "anything", CTD_F32, 3, ax, 1, CH1));
    assert_int_equal(t->kern, CTD__KERN_CUBIC);
    ctd_table_free(t);
}

/* ---- cubic3: rank 3, every axis cubic ----------------------------------------- */

/* The cubic rule of spec 7.2 written from its definition, along axis d of a
 * table whose axes all have n >= 4 nodes: warped coordinate and nodes from
 * my_warp, the cell by bisection (shifted by shift cells, to try the
 * neighbours of a coordinate at a node), Lagrange weights with divisions.
 * The weights take the table's own warped nodes (checked here within 4 ulps
 * of my_warp's): libctd's log(1 + y) for LOG1PSQ above y = 1 and libm's
 * log1p differ by an ulp, and a cell 1000 times narrower than its
 * neighbours amplifies an ulp of a node into 1e-12 of the value, more than
 * the rounding the callers allow for.  Sets the stencil's first node j0,
 * the axis's node count n and the weights wt; returns sum_k |wt_k|. */
static double brute_axis(const ctd_table *t, int d, double x, int shift, size_t *j0, size_t *n,
                         double wt[4])
{
    ctd_axis ax = {0};
    double xc, w, wn[4];
    size_t lo_i = 0, hi_i, i, k, q;
    assert_ok(ctd_table_axis(t, d, &ax));
    *n = ax.n;
    xc = x < ax.clamp_lo ? ax.clamp_lo : x > ax.clamp_hi ? ax.clamp_hi : x;
    w = my_warp(ax.warp, ax.warp_a, xc);
    hi_i = ax.n - 1;
    while (hi_i - lo_i > 1) { /* the last node with w_i <= w */
        size_t mid = (lo_i + hi_i) / 2;
        if (my_warp(ax.warp, ax.warp_a, ax.nodes[mid]) <= w)
            lo_i = mid;
        else
            hi_i = mid;
    }
    i = lo_i;
    if (shift < 0 && i > 0)
        i--;
    if (shift > 0 && i < ax.n - 2)
        i++;
    *j0 = i == 0 ? 0 : i - 1;
    if (*j0 > ax.n - 4)
        *j0 = ax.n - 4;
    for (k = 0; k < 4; k++) {
        double wl = my_warp(ax.warp, ax.warp_a, ax.nodes[*j0 + k]);
        wn[k] = t->axes[d].wnodes[*j0 + k];
        assert_close(wn[k], wl, DBL_MIN, 4 * DBL_EPSILON);
    }
    for (k = 0; k < 4; k++) {
        double num = 1.0, den = 1.0;
        for (q = 0; q < 4; q++)
            if (q != k) {
                num *= w - wn[q];
                den *= wn[k] - wn[q];
            }
        wt[k] = num / den;
    }
    return fabs(wt[0]) + fabs(wt[1]) + fabs(wt[2]) + fabs(wt[3]);
}

/* The limiter to [lo, hi] (the stencil's values), then channel ch's decoding. */
static double brute_finish(const ctd_table *t, int ch, double sum, double lo, double hi)
{
    double r = sum < lo ? lo : sum > hi ? hi : sum;
    switch (ctd_table_encoding(t, ch)) {
    case CTD_ENC_LOG1M: return -expm1(-r);
    case CTD_ENC_LOG: return exp(r);
    default: return r;
    }
}

/* The rule for one channel of a rank-3 table, the limiter over all 64
 * stencil values; *wmag = prod_d sum_k |L_k|, how far rounding is amplified. */
static double brute_cubic3(const ctd_table *t, const double *x, int ch, const int *shift,
                           double *wmag)
{
    size_t j0[3], n[3], str[3];
    double wt[3][4], sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL, v;
    int d, a, b, c, nch = ctd_table_nchannels(t);
    const double *vals = tvals(t);
    *wmag = 1.0;
    for (d = 0; d < 3; d++)
        *wmag *= brute_axis(t, d, x[d], shift[d], &j0[d], &n[d], wt[d]);
    str[2] = (size_t)nch;
    str[1] = n[2] * str[2];
    str[0] = n[1] * str[1];
    for (a = 0; a < 4; a++)
        for (b = 0; b < 4; b++)
            for (c = 0; c < 4; c++) {
                v = vals[(j0[0] + a) * str[0] + (j0[1] + b) * str[1] + (j0[2] + c) * str[2] +
                         (size_t)ch];
                sum += wt[0][a] * wt[1][b] * wt[2][c] * v;
                lo = v < lo ? v : lo;
                hi = v > hi ? v : hi;
            }
    return brute_finish(t, ch, sum, lo, hi);
}

/* The same rule at rank 4 (every axis cubic), without cell shifts: for
 * points away from the nodes. */
static double brute_cubic4(const ctd_table *t, const double *x, int ch, double *wmag)
{
    size_t j0[4], n[4], str[4];
    double wt[4][4], sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL, v;
    int d, a, b, c, e, nch = ctd_table_nchannels(t);
    const double *vals = tvals(t);
    *wmag = 1.0;
    for (d = 0; d < 4; d++)
        *wmag *= brute_axis(t, d, x[d], 0, &j0[d], &n[d], wt[d]);
    str[3] = (size_t)nch;
    for (d = 2; d >= 0; d--)
        str[d] = n[d + 1] * str[d + 1];
    for (a = 0; a < 4; a++)
        for (b = 0; b < 4; b++)
            for (c = 0; c < 4; c++)
                for (e = 0; e < 4; e++) {
                    v = vals[(j0[0] + a) * str[0] + (j0[1] + b) * str[1] + (j0[2] + c) * str[2] +
                             (j0[3] + e) * str[3] + (size_t)ch];
                    sum += wt[0][a] * wt[1][b] * wt[2][c] * wt[3][e] * v;
                    lo = v < lo ? v : lo;
                    hi = v > hi ? v : hi;
                }
    return brute_finish(t, ch, sum, lo, hi);
}

/* Rank 4 with every axis cubic (the conv presets' layout) against
 * brute_cubic4: random tables of 1 to 3 channels (ln-encoded ones among
 * them), noise so that the limiter acts, points inside the range and
 * beyond it, none within 1e-9 (warped) of a node. */
/* The values of t: sin(step k) at flat index k, plus noise * urand() when
 * noise > 0 (so that the limiter acts at some points); returns their
 * largest magnitude. */
static double fill_wavy(ctd_table *t, double step, double noise)
{
    size_t k, nv = ctd_table_value_count(t);
    double vmax = 0.0;
    for (k = 0; k < nv; k++) {
        double v = sin(step * (double)k) + (noise > 0.0 ? noise * urand() : 0.0);
        ctd_table_values(t)[k] = v;
        vmax = fabs(v) > vmax ? fabs(v) : vmax;
    }
    return vmax;
}

static void test_cubic4_lookup(void **state)
{
    static const int warps[] = {CTD_WARP_LINEAR, CTD_WARP_LOG, CTD_WARP_RECIPROCAL};
    static const double wa[] = {0.0, 0.5, 0.0};
    static const char *const NAMES4[] = {"a", "b", "c"};
    int rep, limited = 0;
    (void)state;
    for (rep = 0; rep < 6; rep++) {
        double nodes[4][12], vmax = 0.0;
        ctd_axis ax[4] = {{0}};
        ctd_table *t;
        size_t k;
        int d, c, nch = 1 + rep % 3;
        for (d = 0; d < 4; d++) {
            int wi = (rep + d) % 3, uni = (rep + d) % 2 == 0;
            size_t nn = 4 + (size_t)(urand() * 8.0), i;
            nodes[d][0] = 0.2 + urand();
            for (i = 1; i < nn; i++)
                nodes[d][i] = nodes[d][i - 1] + (uni ? 0.25 : 0.05 + urand());
            ax[d] = axis_of(d == 0 ? "w" : d == 1 ? "x" : d == 2 ? "y" : "z", warps[wi], wa[wi],
                            nn, nodes[d]);
            ax[d].interp = 3;
        }
        assert_ok(ctd_table_create(&t, "c4", CTD_F64, 4, ax, nch, NAMES4));
        if (rep % 2 == 1)
            assert_ok(ctd_table_set_encoding(t, 0, CTD_ENC_LOG));
        vmax = fill_wavy(t, 0.013, rep % 3 == 0 ? 0.4 : 0.0);
        for (k = 0; k < 3000; k++) {
            double x[4], one[3], wm;
            unsigned f;
            for (d = 0; d < 4; d++) {
                const double *nd = nodes[d];
                size_t nn = ax[d].n, j;
                double span = nd[nn - 1] - nd[0];
                int near;
                do {
                    x[d] = nd[0] - 0.05 * span + 1.1 * span * urand();
                    near = 0;
                    for (j = 0; j < nn; j++)
                        near |= fabs(my_warp(ax[d].warp, ax[d].warp_a, x[d]) -
                                     my_warp(ax[d].warp, ax[d].warp_a, nd[j])) < 1e-9;
                } while (near);
            }
            assert_ok(ctd_table_eval(t, x, one, &f));
            for (c = 0; c < nch; c++) {
                double want = brute_cubic4(t, x, c, &wm);
                double tol = 64 * DBL_EPSILON * (vmax + 1.0) * wm *
                             (ctd_table_encoding(t, c) == CTD_ENC_LOG ? fabs(want) : 1.0);
                assert_close(one[c], want, tol, 0);
                limited += rep % 3 == 0 && (one[c] == 0.0 || fabs(one[c]) >= vmax - 0.5);
            }
        }
        ctd_table_free(t);
    }
    assert_true(limited > 0);
}

/* On a cell_exact axis (no check of the bucket's cell against the nodes)
 * the stencil's cell must hold w = warp(x) (ctd__warp: the lookup's
 * expressions, limited to the nodes) wherever rounding could make it wrong:
 * at the nodes, the bucket edges and up to ulps ulps around them. */
static void check_bucket_cells(const ctd__axis_impl *a, int ulps)
{
    size_t b, j, nn = a->n;
    for (b = 0; b <= a->cell_nb + nn; b++) {
        double x0 = b < nn ? a->nodes[b]
                           : ctd__warp_inv(a->warp, a->warp_a,
                                           a->wnodes[0] + (double)(b - nn) / a->cell_inv_bw);
        int e, q;
        for (e = -ulps; e <= ulps; e++) {
            double x = x0, w;
            ctd__stencil S;
            for (q = 0; q < (e < 0 ? -e : e); q++)
                x = nextafter(x, e < 0 ? -HUGE_VAL : HUGE_VAL);
            if (!(x >= a->nodes[0] && x <= a->nodes[nn - 1]))
                continue;
            w = ctd__warp(a->warp, a->warp_a, x);
            w = w < a->wnodes[0] ? a->wnodes[0] : w > a->wnodes[nn - 1] ? a->wnodes[nn - 1] : w;
            ctd__axis_stencil(a, x, &S);
            j = S.j0 + (size_t)S.cell;
            assert_true(a->wnodes[j] <= w);
            assert_true(w < a->wnodes[j + 1] || j == nn - 2);
        }
    }
}

/* Tables with every axis cubic (rank 3) take a lookup of their own
 * (src/runtime/cubic.c, ctd__eval_cubic3) and a staged batch.  Checked on random
 * tables, against brute_cubic3 at random points, at the nodes, one ulp
 * beside them and outside the range; the batch and the columns give the
 * single lookups' bits, for every length of a partial last block, NaN
 * points included. */
static void test_cubic3_lookup(void **state)
{
    enum { NP = 2000 };
    static const int warps[] = {CTD_WARP_LINEAR, CTD_WARP_LOG, CTD_WARP_POW, CTD_WARP_LOG1PSQ,
                                CTD_WARP_RECIPROCAL};
    static const double wa[] = {0.0, 0.3, 2.0, 0.5, 1.0};
    static const char *const CH2[] = {"v", "w"};
    int rep, any_exact = 0;
    (void)state;
    for (rep = 0; rep < 12; rep++) {
        double nodes[3][40], *pts = malloc(NP * 3 * sizeof(double));
        double *out = malloc(NP * 2 * sizeof(double)), *out2 = malloc(NP * 2 * sizeof(double));
        double *col[3];
        const double *ccol[3];
        unsigned *cl = malloc(NP * sizeof(unsigned)), *cl2 = malloc(NP * sizeof(unsigned));
        ctd_axis ax[3] = {{0}};
        ctd_table *t;
        size_t k, m;
        int d, nch = 1 + rep % 2, c, rc;
        double vmax = 0.0;
        assert_true(pts && out && out2 && cl && cl2);
        for (d = 0; d < 3; d++) {
            int wi = (rep + 2 * d) % 5;
            size_t nn = 4 + (size_t)(urand() * 30.0), i;
            /* uniform steps on some axes, random ones (some 1000 times
             * smaller than others) elsewhere */
            int uni = (rep + d) % 3 == 0;
            nodes[d][0] = 0.05 + urand();
            for (i = 1; i < nn; i++)
                nodes[d][i] = nodes[d][i - 1] +
                              (uni ? 0.25 : (urand() < 0.1 ? 1e-3 : 0.05 + urand()));
            ax[d] = axis_of(d == 0 ? "x" : d == 1 ? "y" : "z", warps[wi], wa[wi], nn, nodes[d]);
            ax[d].interp = 3;
        }
        assert_ok(ctd_table_create(&t, "c3", CTD_F64, 3, ax, nch, CH2));
        assert_int_equal(t->kern, CTD__KERN_CUBIC3);
        if (rep % 3 == 1)
            assert_ok(ctd_table_set_encoding(t, 0, CTD_ENC_LOG1M));
        vmax = fill_wavy(t, 0.01, rep % 4 == 0 ? 0.3 : 0.0);
        for (k = 0; k < NP; k++)
            for (d = 0; d < 3; d++) {
                const double *nd = nodes[d];
                size_t nn = ax[d].n, j = (size_t)(urand() * (double)nn);
                double span = nd[nn - 1] - nd[0], u = urand(), x;
                if (u < 0.2)
                    x = nd[j]; /* at a node */
                else if (u < 0.4)
                    x = nextafter(nd[j], u < 0.3 ? -INFINITY : INFINITY);
                else
                    x = nd[0] - 0.05 * span + 1.1 * span * urand();
                pts[3 * k + (size_t)d] = x;
            }
        for (k = 0; k < NP; k++) {
            double one[2];
            unsigned f;
            assert_ok(ctd_table_eval(t, pts + 3 * k, one, &f));
            for (c = 0; c < nch; c++) {
                /* Within rounding of a node the cell on either side is
                 * right (spec 7.1); they differ where the limiter acts. */
                int sh[3] = {0, 0, 0}, near[3], e, ok = 0;
                double wm, want = brute_cubic3(t, pts + 3 * k, c, sh, &wm), tol;
                /* rounding of the sums and of the warps (libm's log1p
                 * and pow here, not libctd's expressions): ulps of the
                 * largest value times the weights' magnitudes (spec 7.3) */
                tol = 64 * DBL_EPSILON * (vmax + 1.0) * wm;
                for (d = 0; d < 3; d++) {
                    size_t j;
                    near[d] = 0;
                    for (j = 0; j < ax[d].n; j++)
                        near[d] |= fabs(pts[3 * k + (size_t)d] - nodes[d][j]) <=
                                   4 * DBL_EPSILON * fabs(nodes[d][j]);
                }
                for (e = 0; e < 27 && !ok; e++) {
                    for (d = 0; d < 3; d++)
                        sh[d] = near[d] ? (e / (d == 0 ? 1 : d == 1 ? 3 : 9)) % 3 - 1 : 0;
                    ok = fabs(one[c] - brute_cubic3(t, pts + 3 * k, c, sh, &wm)) <= tol;
                }
                /* Where rounding of the warp matters (a cell much narrower
                 * than its neighbours amplifies it), agreement with the
                 * rule at a coordinate within 2 ulps of x on each axis. */
                for (e = 0; e < 27 * 27 && !ok; e++) {
                    double xq[3];
                    for (d = 0; d < 3; d++) {
                        int pd = (e / (d == 0 ? 1 : d == 1 ? 3 : 9)) % 3 - 1;
                        int sd = (e / (27 * (d == 0 ? 1 : d == 1 ? 3 : 9))) % 3 - 1;
                        double xv = pts[3 * k + (size_t)d];
                        if (pd != 0)
                            xv = nextafter(nextafter(xv, pd > 0 ? HUGE_VAL : -HUGE_VAL),
                                           pd > 0 ? HUGE_VAL : -HUGE_VAL);
                        xq[d] = xv;
                        sh[d] = near[d] ? sd : 0;
                    }
                    ok = fabs(one[c] - brute_cubic3(t, xq, c, sh, &wm)) <= tol;
                }
                /* Where the interpolant is steep (a cell 1000 times narrower
                 * than its neighbour in the stencil), the few ulps by which
                 * libctd's warp differs from libm's move the value by more
                 * than 2 ulps of x cover: allow 8 ulps of each coordinate
                 * times the slope there (central differences of the rule). */
                if (!ok) {
                    double tl = tol;
                    for (d = 0; d < 3; d++) {
                        double xp[3], xm[3], h = 1e-7 * fabs(pts[3 * k + (size_t)d]) + 1e-300;
                        int q;
                        for (q = 0; q < 3; q++)
                            xp[q] = xm[q] = pts[3 * k + (size_t)q];
                        xp[d] += h;
                        xm[d] -= h;
                        sh[0] = sh[1] = sh[2] = 0;
                        tl += 8 * DBL_EPSILON * fabs(pts[3 * k + (size_t)d]) *
                              fabs(brute_cubic3(t, xp, c, sh, &wm) -
                                   brute_cubic3(t, xm, c, sh, &wm)) / (2 * h);
                    }
                    ok = fabs(one[c] - want) <= tl;
                }
                if (!ok)
                    assert_close(one[c], want, tol, 0);
            }
        }
        pts[3 * 7 + 1] = NAN; /* a NaN point in a full block and in the tail */
        pts[3 * (NP - 2) + 2] = NAN;
        for (m = NP - 17; m <= NP; m++) { /* every tail length of a 16-point block */
            rc = ctd_table_eval_batch(t, m, pts, out, cl);
            assert_int_equal(rc, CTD_E_INVAL);
            for (k = 0; k < m; k++) {
                double one[2];
                unsigned f;
                int r1 = ctd_table_eval(t, pts + 3 * k, one, &f);
                assert_int_equal(cl[k], f);
                assert_int_equal(r1, f == CTD_CLAMP_INVALID ? CTD_E_INVAL : CTD_OK);
                assert_memory_equal(one, out + (size_t)nch * k, (size_t)nch * sizeof(double));
            }
        }
        for (d = 0; d < 3; d++) {
            col[d] = malloc(NP * sizeof(double));
            assert_non_null(col[d]);
            for (k = 0; k < NP; k++)
                col[d][k] = pts[3 * k + (size_t)d];
            ccol[d] = col[d];
        }
        assert_int_equal(ctd_table_eval_columns(t, NP - 3, ccol, out2, cl2), CTD_E_INVAL);
        assert_int_equal(ctd_table_eval_batch(t, NP - 3, pts, out, cl), CTD_E_INVAL);
        assert_memory_equal(out, out2, (NP - 3) * (size_t)nch * sizeof(double));
        assert_memory_equal(cl, cl2, (NP - 3) * sizeof(unsigned));
        /* cell_exact axes skip that check: their bucket's cell must be
         * right wherever rounding could make it wrong, at the nodes and
         * the bucket edges and a few ulps around them.  The stencil's cell
         * must hold w = warp(x) (ctd__warp: the lookup's expressions). */
        for (d = 0; d < 3; d++)
            if (t->axes[d].cell_exact) {
                any_exact = 1;
                check_bucket_cells(&t->axes[d], 4);
            }
        /* The bucket search in w guesses a cell that, on axes without
         * cell_exact, the weights check against the nodes; a wrong guess is
         * corrected.  Simulated by hiding the node inside every bucket (no
         * guess then steps past it) with the check on: the same values,
         * bit for bit. */
        for (d = 0; d < 3; d++) {
            ctd__axis_impl *a = &t->axes[d];
            size_t b, nb = a->cell_nb;
            int exact = a->cell_exact;
            double *keep;
            if (a->cell_next == NULL)
                continue;
            keep = malloc(nb * sizeof *keep);
            assert_non_null(keep);
            memcpy(keep, a->cell_next, nb * sizeof *keep);
            for (b = 0; b < nb; b++)
                a->cell_next[b] = HUGE_VAL;
            a->cell_exact = 0;
            assert_int_equal(ctd_table_eval_batch(t, NP, pts, out2, cl2), CTD_E_INVAL);
            a->cell_exact = exact;
            memcpy(a->cell_next, keep, nb * sizeof *keep);
            assert_int_equal(ctd_table_eval_batch(t, NP, pts, out, cl), CTD_E_INVAL);
            assert_memory_equal(out, out2, NP * (size_t)nch * sizeof(double));
            assert_memory_equal(cl, cl2, NP * sizeof(unsigned));
            free(keep);
        }
        for (d = 0; d < 3; d++)
            free(col[d]);
        free(pts);
        free(out);
        free(out2);
        free(cl);
        free(cl2);
        ctd_table_free(t);
    }
    assert_true(any_exact);
}

/* The cubic lookup's bucket search (cell_exact axes skip the check of the
 * cell against the nodes) on adversarial axes: nodes exactly on the edges
 * of the buckets a first count would make, so that the bucket count must
 * move them off (table.c cell_exact_count).  At the nodes, the bucket
 * edges and a few ulps around them, the stencil's cell holds w. */
static void test_cubic_bucket_edges(void **state)
{
    int rep, n_exact = 0;
    (void)state;
    for (rep = 0; rep < 200; rep++) {
        double nodes[40], span = 0.3 + 10.0 * urand(), lo = -5.0 + 10.0 * urand();
        size_t nn = 4 + (size_t)(urand() * 20.0), nb0 = 4 * nn, j;
        ctd_axis ax = {0};
        ctd_table *t;
        const ctd__axis_impl *a;
        /* nodes on edges lo + span q / nb0 (linear warp: w = x), q
         * increasing by 1..5, the last at q = nb0 (the range's end) */
        size_t q[40];
        q[0] = 0;
        for (j = 1; j < nn; j++)
            q[j] = q[j - 1] + 1 + (size_t)(urand() * 4.0);
        for (j = 0; j < nn; j++) {
            q[j] = q[j] * nb0 / q[nn - 1];
            if (j > 0 && q[j] <= q[j - 1])
                q[j] = q[j - 1] + 1;
        }
        if (q[nn - 1] != nb0)
            continue; /* rounding of the spread: skip this draw */
        for (j = 0; j < nn; j++)
            nodes[j] = lo + span * (double)q[j] / (double)nb0;
        ax = axis_of("x", CTD_WARP_LINEAR, 0.0, nn, nodes);
        ax.interp = 3;
        if (ctd_table_create(&t, "edges", CTD_F64, 1, &ax, 1, CH1) != CTD_OK)
            continue; /* nodes not increasing after rounding */
        a = &t->axes[0];
        if (a->uniform || !a->cell_exact) {
            ctd_table_free(t);
            continue;
        }
        n_exact++;
        check_bucket_cells(a, 6);
        ctd_table_free(t);
    }
    assert_true(n_exact > 50);
}

/* ---- channel encodings ------------------------------------------------------- */

static void test_encodings(void **state)
{
    static const double n0[] = {0.0, 1.0, 2.0};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, n0);
    ctd_table *t;
    double v, *vals, x, out[3];
    unsigned cl;
    size_t i;
    (void)state;
    /* ctd_encode_value: v = x, -ln(1 - x), ln x, with their domains. */
    assert_ok(ctd_encode_value(CTD_ENC_IDENTITY, -2.5, &v));
    assert_true(v == -2.5);
    assert_int_equal(ctd_encode_value(CTD_ENC_IDENTITY, INFINITY, &v), CTD_E_DOMAIN);
    assert_ok(ctd_encode_value(CTD_ENC_LOG1M, 0.3, &v));
    assert_close(v, -log(0.7), 0, 1e-15);
    assert_ok(ctd_encode_value(CTD_ENC_LOG1M, -3.0, &v));
    assert_close(v, -log(4.0), 0, 1e-15);
    assert_ok(ctd_encode_value(CTD_ENC_LOG1M, 1.0, &v)); /* saturated: the cap */
    assert_true(v == 40.0);
    assert_int_equal(ctd_encode_value(CTD_ENC_LOG1M, 1.5, &v), CTD_E_DOMAIN);
    assert_ok(ctd_encode_value(CTD_ENC_LOG, 8.0, &v));
    assert_close(v, 3.0 * log(2.0), 0, 1e-15);
    assert_int_equal(ctd_encode_value(CTD_ENC_LOG, 0.0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_encode_value(CTD_ENC_LOG, -1.0, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_encode_value(CTD_ENC_LOG, NAN, &v), CTD_E_INVAL);
    assert_int_equal(ctd_encode_value(3, 1.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd_encode_value(CTD_ENC_LOG, 1.0, NULL), CTD_E_INVAL);

    assert_ok(ctd_table_create(&t, "enc", CTD_F64, 1, &ax, 3, CH3));
    for (i = 0; i < 3; i++)
        assert_int_equal(ctd_table_encoding(t, (int)i), CTD_ENC_IDENTITY);
    assert_ok(ctd_table_set_encoding(t, 1, CTD_ENC_LOG1M));
    assert_ok(ctd_table_set_encoding(t, 2, CTD_ENC_LOG));
    assert_int_equal(ctd_table_set_encoding(t, 3, CTD_ENC_LOG), CTD_E_INVAL);
    assert_int_equal(ctd_table_set_encoding(t, -1, CTD_ENC_LOG), CTD_E_INVAL);
    assert_int_equal(ctd_table_set_encoding(t, 0, 3), CTD_E_INVAL);
    assert_int_equal(ctd_table_encoding(t, 3), CTD_E_INVAL);
    assert_int_equal(ctd_table_encoding(NULL, 0), CTD_E_INVAL);
    assert_int_equal(ctd_table_encoding(t, 1), CTD_ENC_LOG1M);
    /* Channel values a: 1, 3, 5 (identity); b: 1 - e^-y with y = 0.5, 2, 3.5
     * (log1m); c: 2, 8, 32 (log). */
    vals = ctd_table_values(t);
    for (i = 0; i < 3; i++) {
        double y = 0.5 + 1.5 * (double)i;
        vals[3 * i + 0] = 1.0 + 2.0 * (double)i;
        assert_ok(ctd_encode_value(CTD_ENC_LOG1M, -expm1(-y), &vals[3 * i + 1]));
        assert_ok(ctd_encode_value(CTD_ENC_LOG, pow(2.0, 1.0 + 2.0 * (double)i), &vals[3 * i + 2]));
    }
    for (i = 0; i < 3; i++) {
        /* At the nodes the decoded values come back (to rounding). */
        double y = 0.5 + 1.5 * (double)i;
        x = (double)i;
        assert_ok(ctd_table_eval(t, &x, out, &cl));
        assert_close(out[0], 1.0 + 2.0 * (double)i, 0, 4 * DBL_EPSILON);
        assert_close(out[1], -expm1(-y), 0, 4 * DBL_EPSILON);
        assert_close(out[2], pow(2.0, 1.0 + 2.0 * (double)i), 0, 8 * DBL_EPSILON);
    }
    /* Between nodes the stored values interpolate, then decode: log1m of a
     * linear y is exact for 1 - e^-y, log gives the geometric mean. */
    x = 0.25;
    assert_ok(ctd_table_eval(t, &x, out, &cl));
    assert_int_equal(cl, 0);
    assert_close(out[0], 1.5, 0, 1e-15);
    assert_close(out[1], -expm1(-(0.5 + 1.5 * 0.25)), 0, 1e-14);
    assert_close(out[2], pow(2.0, 1.5), 0, 1e-14);
    x = 1.7;
    assert_ok(ctd_table_eval(t, &x, out, &cl));
    assert_close(out[2], pow(2.0, 1.0 + 2.0 * 1.7), 0, 1e-13);
    /* A stored value whose decoding overflows still gives a finite result. */
    vals[2] = 800.0;
    vals[1] = -800.0;
    x = 0.0;
    assert_ok(ctd_table_eval(t, &x, out, &cl));
    assert_true(isfinite(out[1]) && isfinite(out[2]));
    ctd_table_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        SEEDED_TEST(test_create_validation, reseed),
        SEEDED_TEST(test_create_limits, reseed),
        SEEDED_TEST(test_accessors, reseed),
        SEEDED_TEST(test_metadata, reseed),
        SEEDED_TEST(test_warps, reseed),
        SEEDED_TEST(test_multilinear_rank1, reseed),
        SEEDED_TEST(test_multilinear_rank2, reseed),
        SEEDED_TEST(test_multilinear_rank3, reseed),
        SEEDED_TEST(test_multilinear_rank4, reseed),
        SEEDED_TEST(test_multilinear_rank5, reseed),
        SEEDED_TEST(test_one_node_axis, reseed),
        SEEDED_TEST(test_analytic_rank1, reseed),
        SEEDED_TEST(test_analytic_rank3, reseed),
        SEEDED_TEST(test_clamp_flags, reseed),
        SEEDED_TEST(test_inner_clamp_range, reseed),
        SEEDED_TEST(test_infinite_node, reseed),
        SEEDED_TEST(test_nan_coords, reseed),
        SEEDED_TEST(test_relative_axis, reseed),
        SEEDED_TEST(test_batch_equals_single, reseed),
        SEEDED_TEST(test_columns_equal_batch, reseed),
        SEEDED_TEST(test_typed_kernel_matches_generic, reseed),
        SEEDED_TEST(test_uniform_kernels_match_generic, reseed),
        SEEDED_TEST(test_threads, reseed),
        SEEDED_TEST(test_quantize, reseed),
        SEEDED_TEST(test_f32_held_as_float, reseed),
        SEEDED_TEST(test_kernel_by_layout, reseed),
        SEEDED_TEST(test_cubic3_lookup, reseed),
        SEEDED_TEST(test_cubic4_lookup, reseed),
        SEEDED_TEST(test_cubic_bucket_edges, reseed),
        SEEDED_TEST(test_encodings, reseed),
    };
    test_filter_from_env();
    return cmocka_run_group_tests(tests, NULL, NULL);
}
