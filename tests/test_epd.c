/*
 * test_epd.c - the exponential power distribution (src/physics/epd.c): N(p) against
 * tgamma and the PHYSICS.md values, ln N without overflow for tiny p, the
 * normalisation of D over the hemisphere, and the slope marginal P2 against
 * the Beckmann closed form, its total mass and its second moment.
 */
#include "ctd_test.h"
#include "physics/epd.h"
#include "numerics/quad.h"

#include <float.h>

#define PI 3.14159265358979323846

static void test_norm_values(void **state)
{
    static const double ps[] = {0.05, 0.13, 0.3, 0.77, 1.0, 2.0, 3.3, 5.0, 40.0};
    size_t i;
    double v;
    (void)state;
    for (i = 0; i < sizeof ps / sizeof ps[0]; i++) {
        double p = ps[i];
        assert_ok(ctd_epd_norm(p, &v));
        assert_close(v, p / (PI * tgamma(1.0 / p)), 0, 1e-14);
        assert_ok(ctd_epd_log_norm(p, &v));
        assert_close(v, log(p / (PI * tgamma(1.0 / p))), 1e-14, 1e-14);
    }
    /* PHYSICS.md section 5 */
    assert_ok(ctd_epd_norm(1.0, &v));
    assert_close(v, 0.318309886, 5e-10, 0);
    assert_ok(ctd_epd_norm(2.0, &v));
    assert_close(v, 0.359174244, 5e-10, 0);
    assert_ok(ctd_epd_norm(0.5, &v));
    assert_close(v, 0.159154943, 5e-10, 0);
    assert_ok(ctd_epd_norm(5.0, &v));
    assert_close(v, 0.346679071, 5e-10, 0);
    /* large p: N -> 1/pi */
    assert_ok(ctd_epd_norm(1e12, &v));
    assert_close(v, 1.0 / PI, 0, 1e-11);
}

/* Stirling series for ln Gamma(z), z large: an independent path. */
static double lgamma_stirling(double z)
{
    double z2 = z * z;
    return (z - 0.5) * log(z) - z + 0.5 * log(2.0 * PI) + 1.0 / (12.0 * z) -
           1.0 / (360.0 * z * z2) + 1.0 / (1260.0 * z * z2 * z2);
}

static void test_log_norm_tiny_p(void **state)
{
    double v, n;
    (void)state;
    /* N(0.0195) is below the f32 range (about 1e-68) but fine in double */
    assert_ok(ctd_epd_log_norm(0.0195, &v));
    assert_close(v, log(0.0195) - log(PI) - lgamma_stirling(1.0 / 0.0195), 0, 1e-13);
    assert_ok(ctd_epd_norm(0.0195, &n));
    assert_true(n > 0.0 && n < FLT_MIN);
    assert_close(n, exp(v), 0, 1e-14);
    /* p = 1e-4: ln N ~ -8.2e4, finite; N itself underflows -> DOMAIN */
    assert_ok(ctd_epd_log_norm(1e-4, &v));
    assert_close(v, log(1e-4) - log(PI) - lgamma_stirling(1e4), 0, 1e-13);
    assert_int_equal(ctd_epd_norm(1e-4, &n), CTD_E_DOMAIN);
    assert_close(n, 0.0, 0, 0);
    /* bad input */
    assert_int_equal(ctd_epd_norm(0.0, &n), CTD_E_INVAL);
    assert_int_equal(ctd_epd_norm(-1.0, &n), CTD_E_INVAL);
    assert_int_equal(ctd_epd_norm(NAN, &n), CTD_E_INVAL);
    assert_close(n, 0.0, 0, 0);
    assert_int_equal(ctd_epd_log_norm(HUGE_VAL, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_epd_log_norm(1e-310, &v), CTD_E_DOMAIN);
    assert_close(v, 0.0, 0, 0);
    assert_int_equal(ctd_epd_norm(1.0, NULL), CTD_E_INVAL);
}

typedef struct ndf_ctx {
    double beta, p;
} ndf_ctx;

/* 2 pi D(theta) cos(theta) sin(theta) */
static double ndf_integrand(void *vctx, double th)
{
    const ndf_ctx *c = vctx;
    double d;
    if (ctd__epd_ndf(cos(th), c->beta, c->p, &d) != CTD_OK)
        return NAN;
    return 2.0 * PI * d * cos(th) * sin(th);
}

static void test_ndf_normalised(void **state)
{
    static const ndf_ctx cases[] = {{0.3, 0.5}, {0.1, 1.0}, {0.5, 2.0}, {0.2, 5.0}, {0.05, 0.7}};
    size_t i;
    double v, r;
    (void)state;
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        ndf_ctx c = cases[i];
        assert_ok(ctd__quad_gk(ndf_integrand, &c, 0.0, 0.5 * PI, 0.0, 1e-12, &r, NULL));
        assert_close(r, 1.0, 0, 1e-10);
    }
    /* p = 1 is Beckmann: D = exp(-tan^2/a^2) / (pi a^2 cos^4) */
    {
        double c = 0.8, a = 0.35, t2 = (1.0 - c * c) / (c * c);
        assert_ok(ctd__epd_ndf(c, a, 1.0, &v));
        assert_close(v, exp(-t2 / (a * a)) / (PI * a * a * c * c * c * c), 0, 1e-14);
    }
    assert_ok(ctd__epd_ndf(1.0, 0.2, 0.5, &v));
    assert_close(v, 0.5 / (PI * tgamma(2.0)) / 0.04, 0, 1e-14);
    assert_ok(ctd__epd_ndf(-0.5, 0.2, 0.5, &v));
    assert_close(v, 0.0, 0, 0);
    assert_ok(ctd__epd_ndf(1e-6, 0.2, 2.0, &v)); /* deep underflow, not NaN */
    assert_close(v, 0.0, 0, 0);
    assert_int_equal(ctd__epd_ndf(0.5, 0.0, 1.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd__epd_ndf(NAN, 0.1, 1.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd__epd_ndf(0.5, 0.1, -1.0, &v), CTD_E_INVAL);
}

static void test_p2_beckmann(void **state)
{
    static const double xs[] = {0.0, 1e-200, 1e-3, 0.3, 1.0, 1.7, 4.0, -2.5};
    size_t i;
    double v;
    (void)state;
    for (i = 0; i < sizeof xs / sizeof xs[0]; i++) {
        double x = xs[i];
        assert_ok(ctd__epd_p2(x, 1.0, &v));
        assert_close(v, exp(-x * x) / sqrt(PI), 1e-300, 1e-12);
    }
    assert_ok(ctd__epd_p2(1e4, 1.0, &v)); /* underflows to 0 */
    assert_close(v, 0.0, 0, 0);
    assert_ok(ctd__epd_p2_zero(0.25, &v));
    assert_close(v, 2.0 * (0.25 / (PI * tgamma(4.0))) * tgamma(3.0), 0, 1e-14);
    assert_int_equal(ctd__epd_p2(NAN, 1.0, &v), CTD_E_INVAL);
    assert_int_equal(ctd__epd_p2(1.0, 0.0, &v), CTD_E_INVAL);
}

typedef struct p2m_ctx {
    double p;
    int moment;
} p2m_ctx;

static double p2_moment(void *vctx, double x, double d)
{
    const p2m_ctx *c = vctx;
    double v;
    (void)d;
    if (ctd__epd_p2(x, c->p, &v) != CTD_OK)
        return NAN;
    return c->moment && v != 0.0 ? x * x * v : v; /* x^2 may overflow where v = 0 */
}

/* int_R P2 = 1 and int_R x^2 P2 = E|s|^2 / 2 = pi N Gamma(2/p) / (2 p). */
static void test_p2_moments(void **state)
{
    static const double ps[] = {0.3, 0.7, 2.0, 4.5};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof ps / sizeof ps[0]; i++) {
        p2m_ctx c;
        double r, n;
        c.p = ps[i];
        c.moment = 0;
        assert_ok(ctd__quad_exp_sinh(p2_moment, &c, 0.0, 1.0, 0.0, 1e-12, 0, &r, NULL));
        assert_close(2.0 * r, 1.0, 0, 1e-11);
        c.moment = 1;
        assert_ok(ctd__quad_exp_sinh(p2_moment, &c, 0.0, 1.0, 0.0, 1e-12, 0, &r, NULL));
        assert_ok(ctd_epd_norm(c.p, &n));
        assert_close(2.0 * r, PI * n * tgamma(2.0 / c.p) / (2.0 * c.p), 0, 1e-10);
    }
    /* PHYSICS.md: p = 0.2 has E|s|^2 = 15120 */
    {
        double n;
        assert_ok(ctd_epd_norm(0.2, &n));
        assert_close(PI * n * tgamma(10.0) / 0.2, 15120.0, 0, 1e-13);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_norm_values),
        cmocka_unit_test(test_log_norm_tiny_p),
        cmocka_unit_test(test_ndf_normalised),
        cmocka_unit_test(test_p2_beckmann),
        cmocka_unit_test(test_p2_moments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
