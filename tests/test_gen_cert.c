/*
 * test_gen_cert.c - ctd_gen_opts.cert_points, the number of points of a
 * generated table's error certificate: the count recorded (error.points)
 * is the one used, the numbers are sane, a subset of the preset's points
 * gives a smaller or equal maximum, the values do not change, the bytes do
 * not depend on the threads, a count out of range is refused with a
 * reason, and a caller of the struct before the field gets the preset.
 */
#include "ctd_test.h"

#include <stddef.h>

/* Tiny grids, linear in every axis (cubic needs four nodes): a conv
 * certificate point is an exact fit (~0.1 s), a lobe point ~0.2 s. */
static const ctd_axis_override conv_ov[4] = {{"p", 0.5, 3.0, 2, -1, 0.0, 1},
                                             {"beta", 0.05, 0.5, 2, -1, 0.0, 1},
                                             {"c", 1.5, 3.2, 2, -1, 0.0, 1},
                                             {"u", 0.0, 12.0, 2, -1, 0.0, 1}};
static const ctd_axis_override lobe_ov[5] = {{"p", 0.5, 3.0, 2, -1, 0.0, 1},
                                             {"beta", 0.05, 0.5, 2, -1, 0.0, 1},
                                             {"c", 1.5, 3.2, 2, -1, 0.0, 1},
                                             {"u", 0.0, 12.0, 2, -1, 0.0, 1},
                                             {"q", NAN, NAN, 8, -1, 0.0, 0}};
static const ctd_axis_override g1_ov[2] = {{"p", 0.5, 3.0, 20, -1, 0.0, 0},
                                           {"t", NAN, NAN, 40, -1, 0.0, 0}};
static const ctd_axis_override renorm_ov[3] = {{"sin_theta", NAN, NAN, 8, -1, 0.0, 0},
                                               {"b", 0.5, 8.0, 6, -1, 0.0, 0},
                                               {"c", 1.5, 3.2, 4, -1, 0.0, 0}};

static ctd_table *gen(const char *id, const ctd_axis_override *ov, size_t nov, size_t points,
                      int threads)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    char why[256] = "";
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.n_overrides = nov;
    o.overrides = ov;
    o.threads = threads;
    o.cert_points = points;
    o.detail = why;
    o.detail_size = sizeof why;
    if (ctd_generate(id, &o, &t) != CTD_OK) {
        print_error("ctd_generate(%s, cert_points %zu): %s\n", id, points, why);
        fail();
    }
    return t;
}

static double meta_num(const ctd_table *t, const char *key)
{
    const char *v = ctd_table_meta_get(t, key);
    char *end;
    double x;
    if (v == NULL) {
        print_error("no metadata %s\n", key);
        fail();
    }
    x = strtod(v, &end);
    if (end == v || !isfinite(x)) {
        print_error("metadata %s = \"%s\" is not a finite number\n", key, v);
        fail();
    }
    return x;
}

/* max, p99 and median of error.<name>: finite, ordered, non-negative. */
static double stat_sane(const ctd_table *t, const char *name)
{
    char k[64];
    double mx, p99, med;
    snprintf(k, sizeof k, "error.%s.max", name);
    mx = meta_num(t, k);
    snprintf(k, sizeof k, "error.%s.p99", name);
    p99 = meta_num(t, k);
    snprintf(k, sizeof k, "error.%s.median", name);
    med = meta_num(t, k);
    assert_true(med >= 0.0 && med <= p99 && p99 <= mx);
    return mx;
}

static int same_values(const ctd_table *a, const ctd_table *b)
{
    size_t n = ctd_table_value_count(a), i;
    if (n != ctd_table_value_count(b))
        return 0;
    for (i = 0; i < n; i++) {
        double x = tval(a, i), y = tval(b, i);
        if (memcmp(&x, &y, sizeof x) != 0)
            return 0;
    }
    return 1;
}

static int same_meta(const ctd_table *a, const ctd_table *b)
{
    size_t i;
    if (ctd_table_meta_count(a) != ctd_table_meta_count(b))
        return 0;
    for (i = 0; i < ctd_table_meta_count(a); i++) {
        const char *ka, *va, *kb, *vb;
        if (ctd_table_meta_at(a, i, &ka, &va) != CTD_OK ||
            ctd_table_meta_at(b, i, &kb, &vb) != CTD_OK || strcmp(ka, kb) != 0 ||
            strcmp(va, vb) != 0)
            return 0;
    }
    return 1;
}

/* conv's lobe certificate: point k depends on k alone, so 16 points are
 * the first 16 of the preset's 32 (two per node of this 16-node grid) and
 * their maximum cannot exceed the preset's; the values are the same. */
static void test_conv_cert_points(void **state)
{
    ctd_table *pre, *t1, *t2;
    const char *m;
    (void)state;
    pre = gen("conv", conv_ov, 4, 0, 0);
    t1 = gen("conv", conv_ov, 4, 16, 1);
    t2 = gen("conv", conv_ov, 4, 16, 2);
    assert_int_equal((int)meta_num(pre, "error.points"), 32);
    assert_int_equal((int)meta_num(t1, "error.points"), 16);
    m = ctd_table_meta_get(t1, "error.method");
    assert_non_null(m);
    assert_non_null(strstr(m, "at 16 points"));
    assert_true(stat_sane(t1, "lobe_rel") <= stat_sane(pre, "lobe_rel"));
    assert_true(meta_num(t1, "error.max_abs.uprime") <= meta_num(pre, "error.max_abs.uprime"));
    assert_true(same_values(pre, t1));
    /* the threads change nothing */
    assert_true(same_values(t1, t2));
    assert_true(same_meta(t1, t2));
    ctd_table_free(pre);
    ctd_table_free(t1);
    ctd_table_free(t2);
}

/* The lobe table's certificate: the preset on this grid is the minimum 16. */
static void test_lobe_cert_points(void **state)
{
    ctd_table *t;
    (void)state;
    t = gen("lobe", lobe_ov, 5, 17, 0);
    assert_int_equal((int)meta_num(t, "error.points"), 17);
    assert_non_null(strstr(ctd_table_meta_get(t, "error.method"), "at 17 points"));
    stat_sane(t, "lobe_rel");
    stat_sane(t, "form_rel");
    stat_sane(t, "interp_rel");
    stat_sane(t, "energy_rel");
    ctd_table_free(t);
}

/* Generates id with cert_points n: error.points must be want and the
 * recorded maximum error (metadata key) finite and positive. */
static void check_points(const char *id, const ctd_axis_override *ov, size_t nov, size_t n,
                         int want, const char *key)
{
    ctd_table *t = gen(id, ov, nov, n, 0);
    assert_int_equal((int)meta_num(t, "error.points"), want);
    assert_true(meta_num(t, key) > 0.0);
    ctd_table_free(t);
}

/* g1 and renorm measure at most cert_points cells (all 741 and 105 cell
 * centres by preset): 16 seeded cells when set, every centre when the
 * count exceeds the cells. */
static void test_g1_renorm_cert_points(void **state)
{
    (void)state;
    check_points("g1", g1_ov, 2, 0, 19 * 39, "error.max_abs.g1");
    check_points("g1", g1_ov, 2, 16, 16, "error.max_abs.g1");
    check_points("g1", g1_ov, 2, 5000, 19 * 39, "error.max_abs.g1");
    check_points("renorm", renorm_ov, 3, 0, 7 * 5 * 3, "error.max_abs.sigma_rel2");
    check_points("renorm", renorm_ov, 3, 16, 16, "error.max_abs.sigma_rel2");
}

/* A count out of range: CTD_E_INVAL, no table, a sentence naming the
 * field; with CTD_GEN_PLAN too. */
static void test_cert_points_rejected(void **state)
{
    static const size_t bad[] = {1, 15, 1000001, (size_t)-1};
    static const char *const ids[] = {"g1", "renorm", "conv", "lobe"};
    size_t i;
    int k;
    (void)state;
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++)
        for (k = 0; k < 4; k++) {
            ctd_gen_opts o;
            ctd_table *t = (ctd_table *)&o; /* must come back NULL */
            char why[256] = "";
            ctd_gen_opts_init(&o);
            o.cert_points = bad[i];
            o.flags = i % 2 ? CTD_GEN_PLAN : 0u;
            o.detail = why;
            o.detail_size = sizeof why;
            assert_int_equal(ctd_generate(ids[k], &o, &t), CTD_E_INVAL);
            assert_null(t);
            assert_non_null(strstr(why, "cert_points = "));
            assert_non_null(strstr(why, "16 to 1000000"));
        }
}

/* A caller built before the field (a smaller opts->size) gets the preset,
 * whatever lies beyond its struct. */
static void test_cert_points_old_size(void **state)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    (void)state;
    ctd_gen_opts_init(&o);
    o.size = offsetof(ctd_gen_opts, cert_points);
    o.range = "compact";
    o.n_overrides = 2;
    o.overrides = g1_ov;
    o.cert_points = 3; /* out of range, but not the caller's */
    assert_ok(ctd_generate("g1", &o, &t));
    assert_int_equal((int)meta_num(t, "error.points"), 19 * 39);
    ctd_table_free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cert_points_rejected),
        cmocka_unit_test(test_cert_points_old_size),
        cmocka_unit_test(test_g1_renorm_cert_points),
        cmocka_unit_test(test_conv_cert_points),
        cmocka_unit_test(test_lobe_cert_points),
    };
    test_filter_from_env();
    return cmocka_run_group_tests(tests, NULL, NULL);
}
