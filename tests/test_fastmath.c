/*
 * test_fastmath.c - the inline kernels of src/runtime/fastmath.h (ctd__fexp,
 * ctd__flog, ctd__fpow, ctd__fomexp) against an independent reference: the
 * x87 extended-precision libm (expl, logl, powl, expm1l: 64-bit
 * significands, so their rounding is 2^-11 ulp of a double), over random
 * arguments covering each function's whole domain, and at the special
 * values (0, -0, subnormals, the overflow / underflow edges, +-inf, NaN).
 * Errors are measured in ulps of the double nearest the reference.
 */
#include "ctd_test.h"

#include "runtime/fastmath.h"

#include <float.h>

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint64_t rnd64(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return rng_state;
}
static double rnd(void) { return (double)(rnd64() >> 11) * (1.0 / 9007199254740992.0); }

/* |got - want| in ulps of want rounded to double (want finite, nonzero). */
static double ulps(double got, long double want)
{
    double w = (double)want;
    int e;
    if (w == 0.0)
        return got == 0.0 ? 0.0 : HUGE_VAL;
    frexp(w, &e);
    /* ulp of a double in [2^(e-1), 2^e) is 2^(e-53), not below the subnormal step */
    if (e - 53 < -1074)
        e = -1074 + 53;
    return (double)(fabsl((long double)got - want) / ldexpl(1.0L, e - 53));
}

#define N_RANDOM 400000

static void test_exp(void **state)
{
    double worst = 0.0, x, at = 0.0;
    int i;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        double u;
        switch (i % 3) {
        case 0:
            x = -745.0 + 1454.7 * rnd(); /* the whole range of finite results */
            break;
        case 1:
            x = -2.0 + 4.0 * rnd();      /* where most BRDF arguments are */
            break;
        default:
            x = (rnd() < 0.5 ? -1.0 : 1.0) * ldexp(1.0, -(int)(60.0 * rnd())) * rnd();
        }
        u = ulps(ctd__fexp(x), expl((long double)x));
        if (u > worst) {
            worst = u;
            at = x;
        }
    }
    print_message("exp: worst %.3g ulp at %.17g\n", worst, at);
    assert_true(worst <= 1.5);
    assert_true(ctd__fexp(0.0) == 1.0);
    assert_true(ctd__fexp(-0.0) == 1.0);
    assert_true(ctd__fexp(5e-324) == 1.0);
    assert_true(ctd__fexp(-5e-324) == 1.0);
    assert_true(ctd__fexp(1.0) == exp(1.0) || ulps(ctd__fexp(1.0), expl(1.0L)) <= 1.0);
    assert_true(ctd__fexp(-HUGE_VAL) == 0.0);
    assert_true(isinf(ctd__fexp(HUGE_VAL)) && ctd__fexp(HUGE_VAL) > 0.0);
    assert_true(isnan(ctd__fexp(NAN)));
    assert_true(isinf(ctd__fexp(710.0)));
    assert_true(ctd__fexp(-746.0) == 0.0);
    /* the edges of the inline range and beyond (libm there) */
    for (x = 707.0; x < 709.78; x += 0.0137)
        assert_true(ulps(ctd__fexp(x), expl((long double)x)) <= 1.5);
    for (x = -707.0; x > -745.0; x -= 0.0137) {
        double r = ctd__fexp(x); /* subnormal results: libm's rounding */
        assert_true(fabs(r - exp(x)) <= 0.0 || ulps(r, expl((long double)x)) <= 1.5);
    }
}

static void test_log(void **state)
{
    double worst = 0.0, x, at = 0.0;
    int i;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        double u;
        switch (i % 3) {
        case 0: /* any positive finite double, subnormals included */
            do
                x = ctd__fm_double(rnd64() & 0x7fffffffffffffffull);
            while (!(x > 0.0) || !isfinite(x));
            break;
        case 1:
            x = 1e-3 + 10.0 * rnd();
            break;
        default: /* near 1, where ln x is small and relative error counts */
            x = 1.0 + (rnd() - 0.5) * ldexp(1.0, -(int)(50.0 * rnd()));
        }
        if (x == 1.0)
            continue;
        u = ulps(ctd__flog(x), logl((long double)x));
        if (u > worst) {
            worst = u;
            at = x;
        }
    }
    print_message("log: worst %.3g ulp at %.17g\n", worst, at);
    assert_true(worst <= 1.5);
    assert_true(ctd__flog(1.0) == 0.0);
    assert_true(ctd__flog(2.0) == log(2.0));
    assert_true(ulps(ctd__flog(0x1.6a09e667f3bcdp+0), logl(0x1.6a09e667f3bcdp+0L)) <= 1.0);
    assert_true(ulps(ctd__flog(0x1.6a09e667f3bccp+0), logl(0x1.6a09e667f3bccp+0L)) <= 1.0);
    assert_true(ulps(ctd__flog(DBL_MAX), logl((long double)DBL_MAX)) <= 1.0);
    assert_true(ulps(ctd__flog(DBL_MIN), logl((long double)DBL_MIN)) <= 1.0);
    assert_true(ulps(ctd__flog(5e-324), logl((long double)5e-324)) <= 1.0);
    assert_true(isinf(ctd__flog(0.0)) && ctd__flog(0.0) < 0.0);
    assert_true(isinf(ctd__flog(-0.0)) && ctd__flog(-0.0) < 0.0);
    assert_true(isnan(ctd__flog(-1.0)));
    assert_true(isnan(ctd__flog(-HUGE_VAL)));
    assert_true(isinf(ctd__flog(HUGE_VAL)) && ctd__flog(HUGE_VAL) > 0.0);
    assert_true(isnan(ctd__flog(NAN)));
}

static void test_pow(void **state)
{
    double worst = 0.0;
    int i;
    (void)state;
    for (i = 0; i < N_RANDOM / 2; i++) {
        double x = exp(-30.0 + 40.0 * rnd()), y = -6.0 + 12.0 * rnd();
        long double want = powl((long double)x, (long double)y);
        double u;
        if (!(fabsl(want) < (long double)DBL_MAX) || want < (long double)DBL_MIN)
            continue;
        /* e^(y ln x): the rounding of y ln x is amplified by |y ln x| */
        u = ulps(ctd__fpow(x, y), want) / (1.0 + fabs(y * log(x)));
        worst = u > worst ? u : worst;
    }
    print_message("x^y: worst %.3g ulp / (1 + |y ln x|)\n", worst);
    assert_true(worst <= 1.5);
    assert_true(ctd__fpow(1.0, 7.5) == 1.0);
    assert_true(ctd__fpow(3.0, 0.0) == 1.0);
    assert_true(ctd__fpow(1e-300, 5.0) == 0.0);          /* underflow: libm's 0 */
    assert_true(isinf(ctd__fpow(1e300, 5.0)));          /* overflow: libm's inf */
    assert_true(ctd__fpow(0.0, 1.5) == 0.0);            /* e^(1.5 (-inf)) */
    assert_true(isnan(ctd__fpow(NAN, 2.0)));
}

static void test_omexp(void **state)
{
    double worst = 0.0, at = 0.0, x;
    int i;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        double u;
        x = i % 2 ? 40.0 * rnd() : ldexp(rnd(), -(int)(1000.0 * rnd()));
        if (x == 0.0)
            continue;
        u = ulps(ctd__fomexp(x), -expm1l(-(long double)x));
        if (u > worst) {
            worst = u;
            at = x;
        }
    }
    print_message("1 - e^-x: worst %.3g ulp at %.17g\n", worst, at);
    assert_true(worst <= 2.0);
    /* both sides of the switch at ln 2 */
    for (x = 0.69; x < 0.697; x += 1e-5)
        assert_true(ulps(ctd__fomexp(x), -expm1l(-(long double)x)) <= 2.0);
    assert_true(ctd__fomexp(0.0) == 0.0);
    assert_true(ctd__fomexp(5e-324) == 5e-324);          /* 1 - e^-x = x below 2^-53 */
    assert_true(ctd__fomexp(1e-20) == 1e-20);
    /* above 38, e^-x < 2^-54 and the correctly rounded 1 - e^-x is 1: the
     * kernel returns 1 there without computing e^-x */
    for (x = 36.0; x < 60.0; x += 0.01)
        assert_true(ulps(ctd__fomexp(x), -expm1l(-(long double)x)) <= 2.0);
    for (x = 38.0; x < 60.0; x += 0.01)
        assert_true(ctd__fomexp(x) == (double)(-expm1l(-(long double)x)));
    assert_true(ctd__fomexp(nextafter(38.0, 0.0)) < 1.0 ||
                (double)(-expm1l(-(long double)nextafter(38.0, 0.0))) == 1.0);
    assert_true(ctd__fomexp(800.0) == 1.0);
    assert_true(ctd__fomexp(HUGE_VAL) == 1.0);
    assert_true(isnan(ctd__fomexp(NAN)));
}

/* The kernels without the range test and the libm fallback (for callers
 * that guarantee the range): the same accuracy over the whole range, and
 * the values of ctd__fexp / ctd__flog there. */
static void test_cores(void **state)
{
    double worst_e = 0.0, worst_l = 0.0;
    int i;
    (void)state;
    for (i = 0; i < N_RANDOM; i++) {
        double x = (2.0 * rnd() - 1.0) * 707.99, y = ldexp(0.5 + rnd(), (int)(2040.0 * rnd()) - 1020);
        double ue = ulps(ctd__fexp_core(x), expl((long double)x));
        double ul = ulps(ctd__flog_core(y), logl((long double)y));
        worst_e = ue > worst_e ? ue : worst_e;
        worst_l = ul > worst_l ? ul : worst_l;
        assert_true(ctd__fexp_core(x) == ctd__fexp(x));
        assert_true(ctd__flog_core(y) == ctd__flog(y));
    }
    print_message("cores: exp worst %.3g ulp, log worst %.3g ulp\n", worst_e, worst_l);
    assert_true(worst_e <= 1.5 && worst_l <= 1.5);
    assert_true(ctd__fexp_core(0.0) == 1.0);
    assert_true(ulps(ctd__fexp_core(-707.9), expl((long double)-707.9)) <= 1.5);
    assert_true(ulps(ctd__fexp_core(707.9), expl((long double)707.9)) <= 1.5);
    assert_true(ctd__flog_core(1.0) == 0.0);
    assert_true(ulps(ctd__flog_core(DBL_MIN), logl((long double)DBL_MIN)) <= 1.0);
    assert_true(ulps(ctd__flog_core(DBL_MAX), logl((long double)DBL_MAX)) <= 1.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exp),
        cmocka_unit_test(test_log),
        cmocka_unit_test(test_pow),
        cmocka_unit_test(test_omexp),
        cmocka_unit_test(test_cores),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
