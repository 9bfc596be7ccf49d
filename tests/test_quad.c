/*
 * test_quad.c - the quadrature toolkit (src/numerics/quad.c) against exact
 * integrals: Gauss-Legendre nodes/weights against closed forms and
 * polynomial exactness, adaptive Gauss-Kronrod on finite and infinite
 * ranges, tanh-sinh and exp-sinh on endpoint singularities and tails.
 */
#include "ctd_test.h"
#include "numerics/quad.h"

#include <stdlib.h>

static void test_gl_closed_form(void **state)
{
    double x[5], w[5];
    double a = sqrt(5.0 - 2.0 * sqrt(10.0 / 7.0)) / 3.0;
    double b = sqrt(5.0 + 2.0 * sqrt(10.0 / 7.0)) / 3.0;
    (void)state;
    assert_ok(ctd__gauss_legendre(5, x, w));
    assert_close(x[0], -b, 1e-16, 0);
    assert_close(x[1], -a, 1e-16, 0);
    assert_close(x[2], 0.0, 1e-300, 0);
    assert_close(x[3], a, 1e-16, 0);
    assert_close(x[4], b, 1e-16, 0);
    assert_close(w[2], 128.0 / 225.0, 0, 1e-15);
    assert_close(w[1], (322.0 + 13.0 * sqrt(70.0)) / 900.0, 0, 1e-15);
    assert_close(w[0], (322.0 - 13.0 * sqrt(70.0)) / 900.0, 0, 1e-15);
    assert_ok(ctd__gauss_legendre(1, x, w));
    assert_close(x[0], 0.0, 0, 0);
    assert_close(w[0], 2.0, 0, 0);
    assert_int_equal(ctd__gauss_legendre(0, x, w), CTD_E_INVAL);
    assert_int_equal(ctd__gauss_legendre(3, NULL, w), CTD_E_INVAL);
}

/* An n-point rule integrates x^k exactly for k <= 2n - 1. */
static void test_gl_exactness(void **state)
{
    static const size_t ns[] = {2, 3, 7, 16, 33, 100, 1000, 2500};
    size_t m;
    (void)state;
    for (m = 0; m < sizeof ns / sizeof ns[0]; m++) {
        size_t n = ns[m], i, k;
        double *x = malloc(n * sizeof *x), *w = malloc(n * sizeof *w);
        assert_non_null(x);
        assert_non_null(w);
        assert_ok(ctd__gauss_legendre(n, x, w));
        for (i = 1; i < n; i++)
            assert_true(x[i] > x[i - 1]);
        for (i = 0; i < n; i++) {
            assert_close(x[i], -x[n - 1 - i], 0, 0);
            assert_true(w[i] > 0.0);
        }
        for (k = 0; k <= 2 * n - 1 && k <= 40; k += 2) {
            double s = 0.0;
            for (i = 0; i < n; i++)
                s += w[i] * pow(x[i], (double)k);
            assert_close(s, 2.0 / ((double)k + 1.0), 1e-15, 1e-14 + 1e-17 * (double)n);
        }
        /* smooth non-polynomial: int cos(20 x) = sin(20)/10 */
        if (n >= 33) {
            double s = 0.0;
            for (i = 0; i < n; i++)
                s += w[i] * cos(20.0 * x[i]);
            assert_close(s, sin(20.0) / 10.0, 2e-15 + 1e-17 * (double)n, 0);
        }
        free(x);
        free(w);
    }
}

static double f_exp(void *c, double x) { (void)c; return exp(x); }
static double f_gauss(void *c, double x) { (void)c; return exp(-x * x); }
static double f_lorentz(void *c, double x) { (void)c; return 1.0 / (1.0 + x * x); }
static double f_log(void *c, double x) { (void)c; return log(x); }
static double f_nan(void *c, double x) { (void)c; return x > 0.5 ? NAN : 1.0; }
static double f_inv_x(void *c, double x) { (void)c; return 1.0 / x; }
static double f_osc(void *c, double x) { (void)c; return cos(200.0 * x) * exp(-x); }

static void test_gk(void **state)
{
    double r;
    ctd__quad_stat st;
    (void)state;
    assert_ok(ctd__quad_gk(f_exp, NULL, 0.0, 1.0, 0.0, 1e-13, &r, &st));
    assert_close(r, exp(1.0) - 1.0, 0, 1e-14);
    assert_int_equal(st.evals, 15);
    assert_ok(ctd__quad_gk(f_gauss, NULL, 0.0, HUGE_VAL, 0.0, 1e-12, &r, &st));
    assert_close(r, 0.5 * sqrt(3.14159265358979323846), 0, 1e-13);
    assert_ok(ctd__quad_gk(f_lorentz, NULL, -HUGE_VAL, HUGE_VAL, 0.0, 1e-12, &r, &st));
    assert_close(r, 3.14159265358979323846, 0, 1e-13);
    assert_ok(ctd__quad_gk(f_lorentz, NULL, -HUGE_VAL, 1.0, 0.0, 1e-12, &r, &st));
    assert_close(r, 0.75 * 3.14159265358979323846, 0, 1e-13);
    /* log singularity at 0: bisection copes */
    assert_ok(ctd__quad_gk(f_log, NULL, 0.0, 1.0, 0.0, 1e-10, &r, &st));
    assert_close(r, -1.0, 0, 1e-10);
    assert_true(st.levels > 1);
    /* oscillatory: int_0^3 cos(200x) e^-x = Re[(1 - e^{-(1-200i)3}) / (1 - 200i)] */
    {
        double re = 1.0 - exp(-3.0) * cos(600.0), im = -exp(-3.0) * sin(600.0);
        /* (re + i im) / (1 - 200 i) */
        double want = (re * 1.0 - im * 200.0) / (1.0 + 40000.0);
        assert_ok(ctd__quad_gk(f_osc, NULL, 0.0, 3.0, 1e-14, 1e-12, &r, &st));
        assert_close(r, want, 1e-15, 1e-11);
    }
    assert_int_equal(ctd__quad_gk(f_nan, NULL, 0.0, 1.0, 0.0, 1e-10, &r, &st), CTD_E_DOMAIN);
    assert_close(r, 0.0, 0, 0);
    assert_int_equal(ctd__quad_gk(f_exp, NULL, 1.0, 1.0, 0.0, 1e-10, &r, NULL), CTD_E_INVAL);
    assert_int_equal(ctd__quad_gk(f_exp, NULL, 0.0, 1.0, 0.0, 0.0, &r, NULL), CTD_E_INVAL);
    assert_int_equal(ctd__quad_gk(NULL, NULL, 0.0, 1.0, 0.0, 1e-9, &r, NULL), CTD_E_INVAL);
    assert_ok(ctd__quad_gk(f_lorentz, NULL, 0.0, 1.0, 0.0, 1e-12, &r, NULL));
    assert_close(r, 0.25 * 3.14159265358979323846, 0, 1e-13);
    /* 1/x on (0, 1] diverges: the intervals run out, best estimate kept */
    assert_int_equal(ctd__quad_gk(f_inv_x, NULL, 0.0, 1.0, 0.0, 1e-10, &r, NULL), CTD_E_NOCONV);
    assert_true(r > 10.0);
}

static double f_inv_sqrt_de(void *c, double x, double d)
{
    /* 1/sqrt(x (1/2 - x)) on [0, 1/2], both factors from the exact d */
    (void)c; (void)x;
    return d >= 0.0 ? 1.0 / sqrt(d * (0.5 - d)) : 1.0 / sqrt(-d * (0.5 + d));
}

/* (1 - x)^(-0.9) on [0, 1]: needs the exact distance d = x - 1 near 1. */
static double f_right_sing(void *c, double x, double d)
{
    (void)c;
    return d < 0.0 ? pow(-d, -0.9) : pow(1.0 - x, -0.9);
}

static double f_x_inv_sqrt(void *c, double x, double d)
{
    (void)c; (void)d;
    return 1.0 / sqrt(x);
}

static double f_log_de(void *c, double x, double d)
{
    (void)c; (void)d;
    return log(x);
}

static double f_semicircle(void *c, double x, double d)
{
    (void)c; (void)x;
    /* sqrt(1 - x^2) = sqrt(|d| (2 - |d|)) */
    return sqrt(fabs(d) * (2.0 - fabs(d)));
}

static double f_gamma_de(void *c, double x, double d)
{
    double a = *(const double *)c;
    (void)d;
    return pow(x, a - 1.0) * exp(-x);
}

static double f_lorentz_de(void *c, double x, double d)
{
    (void)c; (void)d;
    return 1.0 / (1.0 + x * x);
}

static double f_shift(void *c, double x, double d)
{
    (void)c; (void)x;
    return exp(-d) / sqrt(d); /* on [2, inf) in terms of d = x - 2 */
}

static void test_tanh_sinh(void **state)
{
    double r;
    ctd__quad_stat st;
    (void)state;
    assert_ok(ctd__quad_tanh_sinh(f_x_inv_sqrt, NULL, 0.0, 1.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, 2.0, 0, 1e-14);
    assert_ok(ctd__quad_tanh_sinh(f_right_sing, NULL, 0.0, 1.0, 0.0, 1e-12, 0, &r, &st));
    assert_close(r, 10.0, 0, 1e-12);
    assert_ok(ctd__quad_tanh_sinh(f_log_de, NULL, 0.0, 1.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, -1.0, 0, 1e-14);
    assert_ok(ctd__quad_tanh_sinh(f_semicircle, NULL, -1.0, 1.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, 0.5 * 3.14159265358979323846, 0, 1e-14);
    assert_true(st.evals > 0 && st.evals < 400);
    assert_ok(ctd__quad_tanh_sinh(f_inv_sqrt_de, NULL, 0.0, 0.5, 0.0, 1e-12, 0, &r, &st));
    assert_close(r, 3.14159265358979323846, 0, 1e-12);
    assert_int_equal(ctd__quad_tanh_sinh(f_log_de, NULL, 1.0, 0.0, 0.0, 1e-9, 0, &r, NULL),
                     CTD_E_INVAL);
    assert_int_equal(ctd__quad_tanh_sinh(f_log_de, NULL, 0.0, HUGE_VAL, 0.0, 1e-9, 0, &r, NULL),
                     CTD_E_INVAL);
}

static void test_exp_sinh(void **state)
{
    double r, a;
    ctd__quad_stat st;
    (void)state;
    a = 3.5;
    assert_ok(ctd__quad_exp_sinh(f_gamma_de, &a, 0.0, 1.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, tgamma(3.5), 0, 1e-14);
    a = 0.5; /* x^-1/2 endpoint singularity */
    assert_ok(ctd__quad_exp_sinh(f_gamma_de, &a, 0.0, 1.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, sqrt(3.14159265358979323846), 0, 1e-14);
    a = 30.0; /* bulk far from the scale: still converges */
    assert_ok(ctd__quad_exp_sinh(f_gamma_de, &a, 0.0, 30.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, tgamma(30.0), 0, 1e-13);
    /* algebraic decay */
    assert_ok(ctd__quad_exp_sinh(f_lorentz_de, NULL, 0.0, 1.0, 0.0, 1e-12, 0, &r, &st));
    assert_close(r, 0.5 * 3.14159265358979323846, 0, 1e-12);
    assert_ok(ctd__quad_exp_sinh(f_shift, NULL, 2.0, 1.0, 0.0, 1e-13, 0, &r, &st));
    assert_close(r, sqrt(3.14159265358979323846), 0, 1e-14);
    assert_int_equal(ctd__quad_exp_sinh(f_shift, NULL, 0.0, 0.0, 0.0, 1e-9, 0, &r, NULL),
                     CTD_E_INVAL);
    assert_int_equal(ctd__quad_exp_sinh(f_shift, NULL, NAN, 1.0, 0.0, 1e-9, 0, &r, NULL),
                     CTD_E_INVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gl_closed_form),
        cmocka_unit_test(test_gl_exactness),
        cmocka_unit_test(test_gk),
        cmocka_unit_test(test_tanh_sinh),
        cmocka_unit_test(test_exp_sinh),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
