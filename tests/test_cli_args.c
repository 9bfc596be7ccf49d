/*
 * test_cli_args.c - the option parsers of ctdgen (src/cli/args.c): numbers
 * with inf, counts, warps, --axis specs, shell quoting of the recorded
 * command, temporary names.
 */
#include "ctd_test.h"

#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"

static void test_parse_double(void **state)
{
    double x = 0.0;
    (void)state;
    assert_int_equal(ctdcli_parse_double("0.25", &x), 0);
    assert_close(x, 0.25, 0.0, 0.0);
    assert_int_equal(ctdcli_parse_double("-1e-3", &x), 0);
    assert_close(x, -1e-3, 0.0, 0.0);
    assert_int_equal(ctdcli_parse_double("inf", &x), 0);
    assert_true(isinf(x) && x > 0);
    assert_int_equal(ctdcli_parse_double("Infinity", &x), 0);
    assert_true(isinf(x) && x > 0);
    assert_int_equal(ctdcli_parse_double("-inf", &x), 0);
    assert_true(isinf(x) && x < 0);
    assert_int_equal(ctdcli_parse_double("nan", &x), -1);
    assert_int_equal(ctdcli_parse_double("", &x), -1);
    assert_int_equal(ctdcli_parse_double("1.5x", &x), -1);
    assert_int_equal(ctdcli_parse_double("1e999", &x), -1); /* overflow is not inf */
}

static void test_parse_size(void **state)
{
    size_t n = 0;
    (void)state;
    assert_int_equal(ctdcli_parse_size("200", &n), 0);
    assert_int_equal(n, 200);
    assert_int_equal(ctdcli_parse_size("0", &n), 0);
    assert_int_equal(n, 0);
    assert_int_equal(ctdcli_parse_size("-1", &n), -1);
    assert_int_equal(ctdcli_parse_size("+3", &n), -1);
    assert_int_equal(ctdcli_parse_size("3.0", &n), -1);
    assert_int_equal(ctdcli_parse_size("99999999999999999999999", &n), -1);
}

static void test_parse_warp(void **state)
{
    int w = -1;
    double a = -1.0;
    (void)state;
    assert_int_equal(ctdcli_parse_warp("linear", &w, &a), 0);
    assert_int_equal(w, CTD_WARP_LINEAR);
    assert_close(a, 0.0, 0.0, 0.0);
    assert_int_equal(ctdcli_parse_warp("rational:1", &w, &a), 0);
    assert_int_equal(w, CTD_WARP_RATIONAL);
    assert_close(a, 1.0, 0.0, 0.0);
    assert_int_equal(ctdcli_parse_warp("log:-1", &w, &a), 0);
    assert_int_equal(w, CTD_WARP_LOG);
    assert_close(a, -1.0, 0.0, 0.0);
    assert_int_equal(ctdcli_parse_warp("expinvpow:20", &w, &a), 0);
    assert_int_equal(w, CTD_WARP_EXPINVPOW);
    assert_int_equal(ctdcli_parse_warp("pow:0.5", &w, &a), 0);
    assert_int_equal(w, CTD_WARP_POW);
    assert_int_equal(ctdcli_parse_warp("reciprocal:10", &w, &a), 0);
    assert_int_equal(w, CTD_WARP_RECIPROCAL);
    /* Parameters are required where the warp has one, and in its domain. */
    assert_int_equal(ctdcli_parse_warp("rational", &w, &a), -1);
    assert_int_equal(ctdcli_parse_warp("rational:0", &w, &a), -1);
    assert_int_equal(ctdcli_parse_warp("pow:-2", &w, &a), -1);
    assert_int_equal(ctdcli_parse_warp("linear:1", &w, &a), -1);
    assert_int_equal(ctdcli_parse_warp("log:inf", &w, &a), -1);
    assert_int_equal(ctdcli_parse_warp("spline:1", &w, &a), -1);
    assert_string_equal(ctdexp_warp_name(CTD_WARP_EXPINVPOW), "expinvpow");
    assert_string_equal(ctdexp_warp_name(99), "unknown");
}

static void test_parse_axis(void **state)
{
    ctdcli_axis_opt o;
    char err[256];
    (void)state;
    assert_int_equal(ctdcli_parse_axis("t:lo=0,hi=inf,n=200,warp=rational:1", &o, err, sizeof err),
                     0);
    assert_string_equal(o.table, "");
    assert_string_equal(o.name, "t");
    assert_close(o.lo, 0.0, 0.0, 0.0);
    assert_true(isinf(o.hi));
    assert_int_equal(o.n, 200);
    assert_int_equal(o.warp, CTD_WARP_RATIONAL);
    assert_close(o.warp_a, 1.0, 0.0, 0.0);

    assert_int_equal(ctdcli_parse_axis("conv.p:n=30", &o, err, sizeof err), 0);
    assert_string_equal(o.table, "conv");
    assert_string_equal(o.name, "p");
    assert_int_equal(o.n, 30);
    assert_true(isnan(o.lo) && isnan(o.hi));
    assert_int_equal(o.warp, -1);

    assert_int_equal(ctdcli_parse_axis("c:lo=2,hi=2,n=1", &o, err, sizeof err), 0);
    assert_int_equal(o.interp, 0);
    assert_int_equal(ctdcli_parse_axis("renorm.b:interp=cubic,n=40", &o, err, sizeof err), 0);
    assert_int_equal(o.interp, 3);
    assert_int_equal(ctdcli_parse_axis("b:interp=linear", &o, err, sizeof err), 0);
    assert_int_equal(o.interp, 1);
    assert_int_equal(ctdcli_parse_axis("b:interp=quintic", &o, err, sizeof err), -1);
    assert_non_null(strstr(err, "interp"));

    /* Every kind of mistake is rejected with a reason. */
    err[0] = '\0';
    assert_int_equal(ctdcli_parse_axis("t", &o, err, sizeof err), -1);
    assert_true(strlen(err) > 0);
    assert_int_equal(ctdcli_parse_axis("t:", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:n=0", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:n=abc", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:lo=x", &o, err, sizeof err), -1);
    assert_non_null(strstr(err, "lo"));
    assert_int_equal(ctdcli_parse_axis("t:lo=2,hi=1", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:lo=1,hi=1,n=5", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:lo=inf", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:size=3", &o, err, sizeof err), -1);
    assert_non_null(strstr(err, "size"));
    assert_int_equal(ctdcli_parse_axis("t:n=3,", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("t:warp=bogus", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis("b-x:n=3", &o, err, sizeof err), -1);
    assert_int_equal(ctdcli_parse_axis(".t:n=3", &o, err, sizeof err), -1);
}

static void test_merge(void **state)
{
    ctdcli_axis_opt a, b;
    char err[128];
    (void)state;
    assert_int_equal(ctdcli_parse_axis("p:lo=0.5,hi=2", &a, err, sizeof err), 0);
    assert_int_equal(ctdcli_parse_axis("p:n=7,hi=3", &b, err, sizeof err), 0);
    ctdcli_axis_merge(&a, &b);
    assert_close(a.lo, 0.5, 0.0, 0.0);
    assert_close(a.hi, 3.0, 0.0, 0.0);
    assert_int_equal(a.n, 7);
    assert_int_equal(a.warp, -1);
}

static void test_quote(void **state)
{
    char *buf = NULL;
    size_t len = 0, cap = 0;
    (void)state;
    assert_int_equal(ctdcli_append_quoted(&buf, &len, &cap, "ctdgen"), 0);
    assert_int_equal(ctdcli_append(&buf, &len, &cap, " "), 0);
    assert_int_equal(ctdcli_append_quoted(&buf, &len, &cap, "--axis=t:lo=0,hi=inf"), 0);
    assert_int_equal(ctdcli_append(&buf, &len, &cap, " "), 0);
    assert_int_equal(ctdcli_append_quoted(&buf, &len, &cap, "my file.ctd"), 0);
    assert_int_equal(ctdcli_append(&buf, &len, &cap, " "), 0);
    assert_int_equal(ctdcli_append_quoted(&buf, &len, &cap, "it's"), 0);
    assert_int_equal(ctdcli_append(&buf, &len, &cap, " "), 0);
    assert_int_equal(ctdcli_append_quoted(&buf, &len, &cap, ""), 0);
    assert_string_equal(buf, "ctdgen --axis=t:lo=0,hi=inf 'my file.ctd' 'it'\\''s' ''");
    assert_int_equal(len, strlen(buf));
    free(buf);
}

static void test_temp_name(void **state)
{
    char *t;
    (void)state;
    t = ctdexp_temp_name("dir/sub/out.exr");
    assert_non_null(t);
    assert_true(strncmp(t, "dir/sub/.out.exr.tmp.", 21) == 0);
    free(t);
    t = ctdexp_temp_name("out.h5");
    assert_non_null(t);
    assert_true(strncmp(t, ".out.h5.tmp.", 12) == 0);
    free(t);
}

static void test_fmt_double(void **state)
{
    char b[32];
    (void)state;
    ctdexp_fmt_double(b, sizeof b, HUGE_VAL, 9);
    assert_string_equal(b, "inf");
    ctdexp_fmt_double(b, sizeof b, -HUGE_VAL, 9);
    assert_string_equal(b, "-inf");
    ctdexp_fmt_double(b, sizeof b, 0.1, 17);
    assert_string_equal(b, "0.10000000000000001");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_double), cmocka_unit_test(test_parse_size),
        cmocka_unit_test(test_parse_warp),   cmocka_unit_test(test_parse_axis),
        cmocka_unit_test(test_merge),        cmocka_unit_test(test_quote),
        cmocka_unit_test(test_temp_name),    cmocka_unit_test(test_fmt_double),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
