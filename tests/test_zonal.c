/*
 * test_zonal.c - Legendre polynomials, zonal projections and Funk-Hecke
 * (src/numerics/zonal.c) against closed forms and independent computations.
 */
#include "ctd_test.h"
#include "generators/generate.h"
#include "numerics/quad.h"
#include "numerics/zonal.h"

#include <stdlib.h>

#define PI 3.14159265358979323846

/* Low degrees: the explicit polynomials. */
static void test_legendre_closed_forms(void **state)
{
    static const double xs[] = {-1.0, -0.73, -0.2, 0.0, 0.31, 0.5, 0.999, 1.0};
    double p[8];
    size_t i;
    (void)state;
    for (i = 0; i < sizeof xs / sizeof xs[0]; i++) {
        double x = xs[i], x2 = x * x;
        ctd__legendre_all(x, 7, p);
        assert_close(p[0], 1.0, 0, 0);
        assert_close(p[1], x, 0, 0);
        assert_close(p[2], 0.5 * (3 * x2 - 1), 1e-15, 0);
        assert_close(p[3], 0.5 * (5 * x2 * x - 3 * x), 1e-15, 0);
        assert_close(p[5], (63 * x2 * x2 * x - 70 * x2 * x + 15 * x) / 8, 1e-15, 0);
        assert_close(p[6], (231 * x2 * x2 * x2 - 315 * x2 * x2 + 105 * x2 - 5) / 16, 1e-15, 0);
    }
}

/* High degrees: P_l(1) = 1, P_l(-1) = (-1)^l, and at x = 0
 * P_{2k}(0) = (-1)^k Gamma(k + 1/2) / (sqrt(pi) Gamma(k + 1)). */
static void test_legendre_high_degree(void **state)
{
    const int L = 8192;
    double *p = malloc(((size_t)L + 1) * sizeof(double));
    int l;
    (void)state;
    assert_non_null(p);
    ctd__legendre_all(1.0, L, p);
    for (l = 0; l <= L; l += 97)
        assert_close(p[l], 1.0, 1e-12, 0);
    ctd__legendre_all(-1.0, L, p);
    for (l = 0; l <= L; l += 101)
        assert_close(p[l], (l % 2) ? -1.0 : 1.0, 1e-12, 0);
    ctd__legendre_all(0.0, L, p);
    for (l = 2; l <= L; l = l * 3 + 2) {
        int k = l / 2;
        double mag = exp(lgamma(k + 0.5) - lgamma(k + 1.0)) / sqrt(PI);
        if (l % 2) {
            assert_close(p[l], 0.0, 1e-14, 0);
            continue;
        }
        assert_close(p[l], (k % 2) ? -mag : mag, 0, 1e-11);
    }
    free(p);
}

/* Orthogonality int_{-1}^{1} P_l P_m dx = 2/(2l+1) delta_lm by the
 * Gauss-Legendre rule of quad.c (exact for l + m < 2n), up to degree 1500. */
static void test_legendre_orthogonality(void **state)
{
    const size_t n = 1600;
    const int L = 1500;
    static const int ls[] = {0, 1, 7, 100, 999, 1499, 1500};
    double *x = malloc(n * sizeof(double)), *w = malloc(n * sizeof(double));
    double *tab = malloc(n * ((size_t)L + 1) * sizeof(double));
    size_t k, i, j;
    (void)state;
    assert_non_null(x);
    assert_non_null(w);
    assert_non_null(tab);
    assert_ok(ctd__gauss_legendre(n, x, w));
    for (k = 0; k < n; k++)
        ctd__legendre_all(x[k], L, tab + k * ((size_t)L + 1));
    for (i = 0; i < sizeof ls / sizeof ls[0]; i++)
        for (j = 0; j < sizeof ls / sizeof ls[0]; j++) {
            double s = 0.0;
            for (k = 0; k < n; k++)
                s += w[k] * tab[k * ((size_t)L + 1) + (size_t)ls[i]] *
                     tab[k * ((size_t)L + 1) + (size_t)ls[j]];
            assert_close(s, i == j ? 2.0 / (2 * ls[i] + 1) : 0.0, 1e-13, 0);
        }
    free(x);
    free(w);
    free(tab);
}

static double fn_x2(void *ctx, double x, double s)
{
    (void)ctx;
    (void)s;
    return x * x;
}

/* f = x^2 on [0, 1]: f_l = 2 pi int_0^1 x^2 P_l; f_0 = 2pi/3, f_1 = pi/2,
 * f_2 = 4pi/15, f_4 = f_6 = 0 (x^2 H(x) has even part x^2/2), f_3 = 2pi/24,
 * f_5 = -2pi/192 (int_0^1 x^2 P_3 = 1/24, int_0^1 x^2 P_5 = -1/192). */
static void test_project_polynomial(void **state)
{
    double c[64];
    (void)state;
    assert_ok(ctd__zonal_project(fn_x2, NULL, 1.0, 63, c));
    assert_close(c[0], 2 * PI / 3, 1e-14, 0);
    assert_close(c[1], PI / 2, 1e-14, 0);
    assert_close(c[2], 4 * PI / 15, 1e-14, 0);
    assert_close(c[3], 2 * PI / 24, 1e-14, 0);
    assert_close(c[4], 0.0, 1e-14, 0);
    assert_close(c[5], -2 * PI / 192, 1e-14, 0);
    assert_close(c[6], 0.0, 1e-14, 0);
}

typedef struct vmf {
    double kappa;
} vmf;

/* exp(kappa (x - 1)), written with 1 - x = s^2 / (1 + x). */
static double fn_vmf(void *ctx, double x, double s)
{
    const vmf *v = ctx;
    return exp(-v->kappa * s * s / (1.0 + x));
}

/* A narrow lobe is rebuilt from its coefficients, sum (2l+1)/(4pi) f_l P_l(x),
 * and two of them convolve by Funk-Hecke to the closed form
 *   int e^{k1 (h.m - 1)} e^{k2 (m.n - 1)} dw = 4 pi e^{-k1-k2} sinh(R)/R,
 *   R = |k1 h + k2 n| = sqrt(k1^2 + k2^2 + 2 k1 k2 h.n)
 * (the lower hemisphere carries e^{-k} < 1e-80 of the mass). */
static void test_funk_hecke_vmf(void **state)
{
    const int L = 3000;
    vmf a = {4000.0}, b = {900.0};
    double *ca = malloc(((size_t)L + 1) * sizeof(double));
    double *cb = malloc(((size_t)L + 1) * sizeof(double));
    static const double th[] = {0.0, 0.004, 0.02, 0.05, 0.1};
    size_t i;
    (void)state;
    assert_non_null(ca);
    assert_non_null(cb);
    assert_ok(ctd__zonal_project(fn_vmf, &a, 1.0 / sqrt(a.kappa), L, ca));
    assert_ok(ctd__zonal_project(fn_vmf, &b, 1.0 / sqrt(b.kappa), L, cb));
    for (i = 0; i < sizeof th / sizeof th[0]; i++) {
        double x = cos(th[i]), s = sin(th[i]);
        double k1 = a.kappa, k2 = b.kappa;
        double R = sqrt(k1 * k1 + k2 * k2 + 2 * k1 * k2 * x);
        /* 4 pi e^{-k1-k2} sinh(R)/R = 2 pi e^{R-k1-k2} (1 - e^{-2R}) / R */
        double want = 2 * PI * exp(R - k1 - k2) * (1 - exp(-2 * R)) / R;
        double got = ctd__zonal_conv(ca, cb, L, x);
        assert_close(got, want, 1e-14 * 2 * PI / (k1 + k2), 1e-10);
        /* reconstruction of b itself: conv with the delta (coefficients 1) */
        {
            double *dl = malloc(((size_t)L + 1) * sizeof(double));
            int l;
            assert_non_null(dl);
            for (l = 0; l <= L; l++)
                dl[l] = 1.0;
            assert_close(ctd__zonal_conv(cb, dl, L, x), fn_vmf(&b, x, s), 1e-12, 1e-10);
            free(dl);
        }
    }
    free(ca);
    free(cb);
}

static double fn_one(void *ctx, double x, double s)
{
    (void)ctx;
    (void)x;
    (void)s;
    return 1.0;
}

/* The left Riemann sum: for f = 1, f_0 = 2 pi exactly and
 * f_1 = 2 pi / nq sum (1 - q/nq) = 2 pi (1 - (nq - 1) / (2 nq)). */
static void test_riemann(void **state)
{
    double c[3];
    (void)state;
    assert_ok(ctd__zonal_project_riemann(fn_one, NULL, 1000, 2, c));
    assert_close(c[0], 2 * PI, 1e-13, 0);
    assert_close(c[1], 2 * PI * (1.0 - 999.0 / 2000.0), 1e-13, 0);
    /* f_2 = 2pi/nq sum (3 x_q^2 - 1)/2 with sum x_q^2 = sum (1 - q/nq)^2 */
    {
        double s2 = 0.0;
        int q;
        for (q = 0; q < 1000; q++)
            s2 += (1.0 - q / 1000.0) * (1.0 - q / 1000.0);
        assert_close(c[2], 2 * PI / 1000.0 * (1.5 * s2 - 500.0), 1e-12, 0);
    }
    assert_int_equal(ctd__zonal_project_riemann(fn_one, NULL, 0, 2, c), CTD_E_INVAL);
    assert_int_equal(ctd__zonal_project(fn_one, NULL, 0.0, 2, c), CTD_E_INVAL);
    assert_int_equal(ctd__zonal_project(NULL, NULL, 1.0, 2, c), CTD_E_INVAL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_legendre_closed_forms),
        cmocka_unit_test(test_legendre_high_degree),
        cmocka_unit_test(test_legendre_orthogonality),
        cmocka_unit_test(test_project_polynomial),
        cmocka_unit_test(test_funk_hecke_vmf),
        cmocka_unit_test(test_riemann),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
