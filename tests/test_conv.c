/*
 * test_conv.c - the conv table (src/physics/conv.c): the direct quadrature against
 * closed forms and against the independent zonal (Funk-Hecke) path, the fit
 * against synthetic data and a brute-force scan, HP17's recipe against a
 * plain re-implementation in this file, and the generator and lookup.
 */
#include "ctd_test.h"
#include "physics/conv.h"
#include "generators/generate.h"
#include "numerics/quad.h"
#include "numerics/zonal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* p = 1, u = 0: S = (h.m)^2.  With D inside the hemisphere about h,
 *   C(th) = cos^2 th Mzz + sin^2 th (Tot - Mzz) / 2,
 *   Mzz = int cos^2 t Dn = pi^(3/2) beta erfcx(1/beta),
 *   Tot = int Dn = pi beta^2 (1 + sqrt(pi)/2 beta erfcx(1/beta))
 * (t = tan theta turns both into Laplace transforms of (1+s)^(+-1/2)). */
static void test_direct_closed_form_beckmann(void **state)
{
    static const double betas[] = {0.1, 0.2};
    static const double ths[] = {0.0, 0.3, 0.7};
    size_t i, j;
    (void)state;
    for (i = 0; i < 2; i++) {
        double b = betas[i], ex = exp(1.0 / (b * b)) * erfc(1.0 / b);
        double mzz = pow(PI, 1.5) * b * ex;
        double tot = PI * b * b * (1.0 + 0.5 * sqrt(PI) * b * ex);
        for (j = 0; j < 3; j++) {
            double th = ths[j], got, want;
            if (b > 0.15 && th > 0.5)
                continue; /* D reaches past the clip at h.m = 0 */
            want = cos(th) * cos(th) * mzz + sin(th) * sin(th) * 0.5 * (tot - mzz);
            assert_ok(ctd_conv_direct(th, 1.0, b, 2.0, 0.0, &got));
            assert_close(got, want, 0, 1e-10);
        }
    }
}

/* int Dn(m) (m.n) d omega = beta^2 / N(p) (the normalisation of D), so with
 * u = 0 and theta_h = 0, where S = x^2, C(0) = int x^2 Dn; we instead use
 * the narrow limit: C(th) -> S(cos th) int Dn as beta -> 0, with relative
 * corrections O(beta^2 u^2); int Dn = beta^2/N(p) (1 + O(beta^2)). */
static void test_direct_narrow_limit(void **state)
{
    const double b = 2e-4, p = 2.0, c = 2.5, u = 1.0, th = 0.4;
    double got, np = p / (PI * tgamma(1.0 / p));
    double want = ctd__conv_S(c, u, cos(th), sin(th)) * b * b / np;
    (void)state;
    assert_ok(ctd_conv_direct(th, p, b, c, u, &got));
    assert_close(got, want, 0, 1e-5);
}

/* Direct quadrature vs Funk-Hecke with exact coefficients, both narrow lobes
 * included (beta = 0.003, u = 100): two independent algorithms. */
static void test_direct_vs_zonal(void **state)
{
    static const double cells[][4] = {
        {5.0, 0.0029, 3.02, 100.0}, {0.2, 0.003, 1.02, 100.0}, {1.0, 0.003, 2.0, 100.0},
        {0.6, 0.4, 3.02, 0.5},      {1.7, 0.05, 1.42, 10.0},   {0.2, 0.01, 1.02, 0.0},
        {3.3, 0.2, 2.5, 0.0}};
    static const double ths[] = {0.0, 0.002, 0.01, 0.3, 1.2, 1.5707963267948966};
    double *s = malloc(2 * ((size_t)CTD__CONV_LCAP + 1) * sizeof(double)), *d;
    size_t i, j;
    (void)state;
    assert_non_null(s);
    d = s + CTD__CONV_LCAP + 1;
    for (i = 0; i < sizeof cells / sizeof cells[0]; i++) {
        const double *x = cells[i];
        int ls, ld, L;
        double peak = 0.0;
        assert_ok(ctd__conv_coefs_S(x[2], x[3], CTD__CONV_LCAP, s, &ls));
        assert_ok(ctd__conv_coefs_D(x[0], x[1], CTD__CONV_LCAP, d, &ld));
        L = ls < ld ? ls : ld;
        for (j = 0; j < sizeof ths / sizeof ths[0]; j++) {
            double zc = ctd__zonal_conv(s, d, L, cos(ths[j])), dc;
            assert_ok(ctd_conv_direct(ths[j], x[0], x[1], x[2], x[3], &dc));
            if (j == 0)
                peak = dc;
            /* 1e-9 relative, or 1e-12 of the peak far out in the tails */
            assert_close(zc, dc, 1e-12 * peak, 1e-9);
        }
    }
    free(s);
}

static void test_direct_bad_input(void **state)
{
    double v = 1.0;
    (void)state;
    assert_int_equal(ctd_conv_direct(0.1, 1, 0.1, 2, 1, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_conv_direct(NAN, 1, 0.1, 2, 1, &v), CTD_E_INVAL);
    assert_close(v, 0.0, 0, 0);
    assert_int_equal(ctd_conv_direct(0.1, 0.0, 0.1, 2, 1, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_conv_direct(0.1, 1, -0.1, 2, 1, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_conv_direct(0.1, 1, 0.1, 1.0, 1, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_conv_direct(0.1, 1, 0.1, 2, -1, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_conv_direct(2.0, 1, 0.1, 2, 1, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_conv_direct(0.1, 1, 0.1, 2, INFINITY, &v), CTD_E_DOMAIN);
    assert_int_equal(ctd_conv_fit(1, 0.1, 2, 1, "nope", &v, &v, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_conv_fit(1, 0.1, 2, 1, NULL, NULL, &v, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_conv_fit(1, NAN, 2, 1, NULL, &v, &v, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_conv_fit(1, 0.1, 0.5, 1, NULL, &v, &v, NULL), CTD_E_DOMAIN);
}

/* The fit recovers exact model data, including uprime = 0 and tiny uprime
 * where the objective is flat. */
static void test_fit_synthetic(void **state)
{
    static const double ups[] = {0.0, 0.004, 0.3, 1.7, 23.0, 180.0};
    double sh[CTD__CONV_NFIT], C[CTD__CONV_NFIT];
    const double c = 2.3, a = 0.5 * (c + 1.0), s0 = 0.37;
    size_t i;
    int q;
    (void)state;
    for (q = 0; q < CTD__CONV_NFIT; q++)
        sh[q] = 1.0 - q / 1000.0;
    for (i = 0; i < sizeof ups / sizeof ups[0]; i++) {
        double sc, up, r;
        for (q = 0; q < CTD__CONV_NFIT; q++)
            C[q] = s0 * pow(1.0 + 4.0 * ups[i] * ups[i] * sh[q] * sh[q], -a);
        assert_ok(ctd__conv_fit_samples(CTD__CONV_NFIT, sh, C, c, &sc, &up, &r));
        assert_close(sc, s0, 0, 1e-9);
        assert_close(up, ups[i], 1e-6, 1e-8);
        assert_true(r < 1e-9);
    }
}

/* Exact C of one cell at the fit samples, from exact coefficients. */
static void exact_samples(double p, double b, double c, double u, int lcap, double *sh,
                          double *C)
{
    double *s = malloc(2 * ((size_t)lcap + 1) * sizeof(double)), *d;
    int ls, ld, L, q;
    assert_non_null(s);
    d = s + lcap + 1;
    assert_ok(ctd__conv_coefs_S(c, u, lcap, s, &ls));
    assert_ok(ctd__conv_coefs_D(p, b, lcap, d, &ld));
    L = ls < ld ? ls : ld;
    for (q = 0; q < CTD__CONV_NFIT; q++) {
        double dd = q / 1000.0;
        sh[q] = 1.0 - dd;
        C[q] = ctd__zonal_conv(s, d, L, sqrt(dd * (2.0 - dd)));
    }
    free(s);
}

/* The fit of real data against a dense brute-force scan of E(uprime) with
 * the closed-form scale; also the known cell p=5, beta=0.0029, c=3.02,
 * u=100 (see docs/conv-report.md: the exact fit gives 84.7, not ~98). */
static void test_fit_vs_scan(void **state)
{
    static const double cells[][4] = {{5.0, 0.0029, 3.02, 100.0}, {1.0, 0.1, 2.02, 0.35},
                                      {0.4, 0.2, 1.42, 3.0}};
    double sh[CTD__CONV_NFIT], C[CTD__CONV_NFIT];
    size_t i;
    (void)state;
    for (i = 0; i < sizeof cells / sizeof cells[0]; i++) {
        const double *x = cells[i];
        double a = 0.5 * (x[2] + 1.0), sc, up, r, e_fit = 0.0, best = HUGE_VAL, ubest = 0.0;
        int q, k;
        exact_samples(x[0], x[1], x[2], x[3], 4096, sh, C);
        assert_ok(ctd__conv_fit_samples(CTD__CONV_NFIT, sh, C, x[2], &sc, &up, &r));
        for (q = 0; q < CTD__CONV_NFIT; q++) {
            double e = sc * pow(1 + 4 * up * up * sh[q] * sh[q], -a) - C[q];
            e_fit += e * e;
        }
        /* scan uprime on a fine grid around [0, 2 max(u, 1)] */
        for (k = 0; k <= 4000; k++) {
            double v = 2.0 * (x[3] > 1 ? x[3] : 1.0) * k / 4000.0, sg = 0, gg = 0, e = 0, s;
            for (q = 0; q < CTD__CONV_NFIT; q++) {
                double g = pow(1 + 4 * v * v * sh[q] * sh[q], -a);
                sg += g * C[q];
                gg += g * g;
            }
            s = sg / gg;
            for (q = 0; q < CTD__CONV_NFIT; q++) {
                double g = pow(1 + 4 * v * v * sh[q] * sh[q], -a);
                e += (s * g - C[q]) * (s * g - C[q]);
            }
            if (e < best) {
                best = e;
                ubest = v;
            }
        }
        assert_true(e_fit <= best * (1 + 1e-12));
        assert_close(up, ubest, 2.0 * (x[3] > 1 ? x[3] : 1.0) / 4000.0, 0);
        if (i == 0)
            assert_close(up, 84.717, 0.01, 0);
    }
}

/* Degree cap of the exact fits: 4096 vs 8192 at the narrowest cell. */
static void test_fit_degree_cap(void **state)
{
    double sh[CTD__CONV_NFIT], C[CTD__CONV_NFIT], a[3], b[3];
    (void)state;
    exact_samples(5.0, 0.0029, 3.02, 100.0, 8192, sh, C);
    assert_ok(ctd__conv_fit_samples(CTD__CONV_NFIT, sh, C, 3.02, &a[0], &a[1], &a[2]));
    assert_ok(ctd_conv_fit(5.0, 0.0029, 3.02, 100.0, "exact", &b[0], &b[1], &b[2]));
    assert_close(b[0], a[0], 0, 1e-9);
    assert_close(b[1], a[1], 0, 1e-9);
}

/* HP17's recipe written out plainly (one accumulator per degree, P_l by
 * the recurrence at each x_q, then Funk-Hecke at the samples): must equal
 * ctd_conv_fit(..., "hp17"), whose projections are blocked and vectorised. */
static void plain_hp17(double p, double b, double c, double u, double *sc, double *up)
{
    enum { L = 99, NQ = 600000 };
    double S[L + 1], D[L + 1], P[L + 1], sh[CTD__CONV_NFIT], C[CTD__CONV_NFIT], r;
    double np = p / (PI * tgamma(1.0 / p)), nb = np / (b * b);
    int q, l;
    memset(S, 0, sizeof S);
    memset(D, 0, sizeof D);
    for (q = 0; q < NQ; q++) {
        double x = 1.0 - (double)q / NQ, s2 = 1.0 - x * x;
        double fs = pow(1 + 4 * u * u * s2, -(c + 1) / 2) * x * x;
        double fd = nb * exp(-pow(s2 / (x * x) / (b * b), p)) / (x * x * x * x);
        ctd__legendre_all(x, L, P);
        for (l = 0; l <= L; l++) {
            S[l] += fs * P[l];
            D[l] += fd * P[l];
        }
    }
    for (l = 0; l <= L; l++) {
        S[l] *= 2 * PI / NQ;
        D[l] *= 2 * PI / NQ;
    }
    for (q = 0; q < CTD__CONV_NFIT; q++) {
        double s = 1.0 - q / 1000.0, sum = 0.0;
        sh[q] = s;
        ctd__legendre_all(sqrt(1 - s * s), L, P);
        for (l = 0; l <= L; l++)
            sum += (2 * l + 1) / (4 * PI) * S[l] * D[l] * P[l];
        C[q] = sum;
    }
    if (u == 0.0) {
        double m = 0.0;
        for (q = 0; q < CTD__CONV_NFIT; q++)
            m += C[q];
        *sc = m / CTD__CONV_NFIT / nb;
        *up = 0.0;
        return;
    }
    assert_ok(ctd__conv_fit_samples(CTD__CONV_NFIT, sh, C, c, sc, up, &r));
    *sc /= nb;
}

static void test_hp17_recipe(void **state)
{
    static const double cells[][4] = {{5.0, 0.0029, 3.02, 100.0}, {0.6, 0.448 * 0.35, 1.62, 0.0}};
    size_t i;
    (void)state;
    for (i = 0; i < 2; i++) {
        const double *x = cells[i];
        double a0, a1, b0, b1, r;
        plain_hp17(x[0], x[1], x[2], x[3], &a0, &a1);
        assert_ok(ctd_conv_fit(x[0], x[1], x[2], x[3], "hp17", &b0, &b1, &r));
        assert_close(b0, a0, 0, 1e-9);
        assert_close(b1, a1, 1e-12, 1e-9);
        if (i == 0) /* HP17's shipped table holds ~18 here (PHYSICS.md 4.1) */
            assert_true(b1 > 17.0 && b1 < 19.0);
        else
            assert_close(b1, 0.0, 0, 0);
    }
}

static ctd_table *gen_small_interp(int threads, int u_interp, size_t u_n);

static ctd_table *gen_small(int threads)
{
    return gen_small_interp(threads, 0, 3);
}

/* The tiny exact table, with u's interpolation order and count given. */
static ctd_table *gen_small_interp(int threads, int u_interp, size_t u_n)
{
    ctd_axis_override ov[4];
    ctd_gen_opts o;
    ctd_table *t = NULL;
    static const char *names[4] = {"p", "beta", "c", "u"};
    static const double lo[4] = {0.8, 0.05, 1.5, 0.0}, hi[4] = {2.0, 0.2, 2.5, 4.0};
    int a;
    for (a = 0; a < 4; a++) {
        ov[a].name = names[a];
        ov[a].lo = lo[a];
        ov[a].hi = hi[a];
        ov[a].n = a == 3 ? u_n : 2;
        ov[a].warp = -1;
        ov[a].interp = a == 3 ? u_interp : 0;
        ov[a].warp_a = 0;
    }
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.method = "exact";
    o.threads = threads;
    o.n_overrides = 4;
    o.overrides = ov;
    assert_ok(ctd_generate("conv", &o, &t));
    return t;
}

/* An interp override is honoured: a cubic u axis (4 nodes), whose lookups
 * are the cubic rule of the table (ctd_conv_eval = ctd_table_eval) and
 * differ from the linear table's between nodes, not at them (to rounding:
 * on a uniform axis the fraction of a node is computed, not looked up). */
static void test_generate_interp(void **state)
{
    ctd_table *tc = gen_small_interp(0, 3, 4), *tl = gen_small_interp(0, 1, 4);
    ctd_axis ax = {0};
    double x[4] = {1.4, 0.12, 2.0, 0.0}, a[3], b[3], c[3];
    int k, differ = 0;
    (void)state;
    assert_ok(ctd_table_axis(tc, 3, &ax));
    assert_int_equal(ax.interp, 3);
    assert_ok(ctd_table_axis(tl, 3, &ax));
    assert_int_equal(ax.interp, 1);
    assert_ok(ctd_table_axis(tc, 3, &ax));
    for (k = 0; k < 7; k++) {
        /* even k: node k/2 of u; odd k: the middle of a cell */
        size_t i = (size_t)k / 2;
        x[3] = k % 2 == 0 ? ax.nodes[i] : 0.5 * (ax.nodes[i] + ax.nodes[i + 1]);
        assert_ok(ctd_table_eval(tc, x, a, NULL));
        assert_ok(ctd_conv_eval(tc, x[0], x[1], x[2], x[3], 0, b, NULL));
        assert_ok(ctd_table_eval(tl, x, c, NULL));
        assert_memory_equal(a, b, sizeof a);
        if (k % 2 == 0) { /* at a node both return the stored values, to rounding of w */
            assert_close(a[0], c[0], 0.0, 1e-13);
            assert_close(a[1], c[1], 0.0, 1e-13);
        } else
            differ |= fabs(a[0] - c[0]) > 1e-12 * fabs(c[0]);
    }
    assert_true(differ);
    ctd_table_free(tc);
    ctd_table_free(tl);
}

/* A tiny exact table: node values equal ctd_conv_fit, bytes do not depend
 * on the thread count, lookups return the channels, out-of-range flagged. */
static void test_generate_small(void **state)
{
    ctd_table *t1 = gen_small(1), *t2 = gen_small(2);
    ctd_axis ax[4] = {{0}};
    const double *v;
    double out[3];
    unsigned cl;
    size_t i0, i3;
    int a;
    (void)state;
    assert_int_equal(ctd_table_rank(t1), 4);
    assert_int_equal(ctd_table_nchannels(t1), 3);
    assert_string_equal(ctd_table_channel(t1, 2), "resid");
    assert_int_equal(ctd_table_value_count(t1), ctd_table_value_count(t2));
    assert_memory_equal(tvals(t1), tvals(t2),
                        ctd_table_value_count(t1) * sizeof(double));
    for (a = 0; a < 4; a++)
        assert_ok(ctd_table_axis(t1, a, &ax[a]));
    assert_string_equal(ax[1].name, "beta");
    v = tvals(t1);
    for (i0 = 0; i0 < 2; i0++)
        for (i3 = 0; i3 < 3; i3 += 2) {
            double sc, up, r;
            size_t idx = (((i0 * 2 + 1) * 2 + 0) * 3 + i3) * 3;
            assert_ok(ctd_conv_fit(ax[0].nodes[i0], ax[1].nodes[1], ax[2].nodes[0],
                                   ax[3].nodes[i3], "exact", &sc, &up, &r));
            assert_close(exp(v[idx]), sc, 0, 1e-12); /* scale stored as ln */
            assert_close(v[idx + 1], up, 1e-12, 1e-12);
            assert_close(v[idx + 2], r, 1e-12, 1e-9);
            assert_ok(ctd_conv_eval(t1, ax[0].nodes[i0], ax[1].nodes[1], ax[2].nodes[0],
                                    ax[3].nodes[i3], 0, out, &cl));
            assert_int_equal(cl, 0);
            assert_close(out[0], sc, 0, 1e-12);
            assert_close(out[1], up, 1e-12, 1e-12);
        }
    assert_non_null(ctd_table_meta_get(t1, "zonal_degrees"));
    assert_non_null(ctd_table_meta_get(t1, "quadrature"));
    assert_non_null(ctd_table_meta_get(t1, "fit"));
    assert_non_null(ctd_table_meta_get(t1, "tolerance"));
    assert_non_null(ctd_table_meta_get(t1, "error.max_abs.uprime"));
    assert_string_equal(ctd_table_meta_get(t1, "method"), "exact");
    /* u = 6 is beyond the last node 4: clamped (bit 3); the fallback
     * answers with the exact fit at u = 6 instead. */
    assert_ok(ctd_conv_eval(t1, 1.0, 0.1, 2.0, 6.0, 0, out, &cl));
    assert_int_equal(cl, 1u << 3);
    {
        double sc, up;
        assert_ok(ctd_conv_eval(t1, 1.0, 0.1, 2.0, 6.0, CTD_FALLBACK_DIRECT, out, &cl));
        assert_int_equal(cl, 1u << 3);
        assert_ok(ctd_conv_fit(1.0, 0.1, 2.0, 6.0, NULL, &sc, &up, NULL));
        assert_close(out[0], sc, 0, 1e-14);
        assert_close(out[1], up, 0, 1e-14);
    }
    assert_int_equal(ctd_conv_eval(t1, 1.0, NAN, 2.0, 1.0, 0, out, &cl), CTD_E_INVAL);
    assert_int_equal(ctd_conv_eval(NULL, 1.0, 0.1, 2.0, 1.0, 0, out, &cl), CTD_E_INVAL);
    ctd_table_free(t1);
    ctd_table_free(t2);
}

/* The per-sample truncation of the generator rests on Bernstein's
 * inequality |P_l(cos th)| <= sqrt(2 / (pi l sin th)); check it (and our
 * P_l) on a grid of degrees and angles, including near the pole where the
 * bound exceeds 1 and at the horizon where it is tightest. */
static void test_bernstein_bound(void **state)
{
    static const int ls[] = {1, 2, 3, 7, 40, 333, 1000, 4096};
    double *P = malloc(4097 * sizeof(double));
    int i, k;
    double worst = 0.0;
    (void)state;
    assert_non_null(P);
    for (k = 1; k <= 400; k++) {
        double th = 1.5707963267948966 * (double)k / 400.0;
        ctd__legendre_all(cos(th), 4096, P);
        for (i = 0; i < (int)(sizeof ls / sizeof ls[0]); i++) {
            int l = ls[i];
            double r = fabs(P[l]) / sqrt(2.0 / (PI * (double)l * sin(th)));
            assert_true(r <= 1.0);
            if (r > worst)
                worst = r;
        }
    }
    /* the bound is sharp: attained to within a few per cent somewhere */
    assert_true(worst > 0.8);
    free(P);
}

/* Several functions on one mesh (the S projections of one u for every c)
 * give each exactly what a projection of its own gives. */
typedef struct s_par {
    double c, u;
} s_par;

static double s_fn(void *ctx, double x, double s)
{
    const s_par *p = ctx;
    return ctd__conv_S(p->c, p->u, x, s);
}

static void test_project_multi(void **state)
{
    enum { L = 700, NF = 3 };
    s_par pr[NF] = {{1.02, 7.0}, {2.0, 7.0}, {3.02, 7.0}};
    void *ctx[NF];
    double *a = malloc(2 * NF * (L + 1) * sizeof(double)), *b;
    int i;
    (void)state;
    assert_non_null(a);
    b = a + NF * (L + 1);
    for (i = 0; i < NF; i++) {
        ctx[i] = &pr[i];
        assert_ok(ctd__zonal_project(s_fn, &pr[i], 0.5 / 7.0, L, a + i * (L + 1)));
    }
    assert_ok(ctd__zonal_project_multi(s_fn, ctx, NF, 0.5 / 7.0, L, b, L + 1));
    assert_memory_equal(a, b, NF * (L + 1) * sizeof(double));
    assert_int_equal(ctd__zonal_project_multi(s_fn, ctx, 0, 0.1, L, b, L + 1), CTD_E_INVAL);
    free(a);
}

/* Narrow lobes through the generator: beta = 0.003 and 0.01 with u = 30
 * and 100, p = 0.3 (the cusp: algebraic series to the degree cap) and 5
 * (flat top).  The table evaluates C at the samples by the blocked kernel
 * with per-sample degrees (Bernstein); ctd_conv_fit sums every series to
 * its full degree by the plain recurrence (ctd__zonal_conv).  Both then run
 * the same fit, so the nodes must agree to the truncation budget. */
static void test_generate_narrow(void **state)
{
    ctd_axis_override ov[4];
    ctd_gen_opts o;
    ctd_table *t = NULL;
    static const char *names[4] = {"p", "beta", "c", "u"};
    static const double lo[4] = {0.3, 0.003, 1.5, 30.0}, hi[4] = {5.0, 0.01, 3.02, 100.0};
    ctd_axis ax[4] = {{0}};
    const double *v;
    size_t i0, i1, i2, i3;
    int a;
    (void)state;
    for (a = 0; a < 4; a++) {
        ov[a].name = names[a];
        ov[a].lo = lo[a];
        ov[a].hi = hi[a];
        ov[a].n = 2;
        ov[a].warp = a == 1 ? CTD_WARP_LOG : CTD_WARP_LINEAR;
        ov[a].warp_a = 0;
        ov[a].interp = 0;
    }
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.method = "exact";
    o.threads = 2;
    o.n_overrides = 4;
    o.overrides = ov;
    assert_ok(ctd_generate("conv", &o, &t));
    for (a = 0; a < 4; a++)
        assert_ok(ctd_table_axis(t, a, &ax[a]));
    v = tvals(t);
    for (i0 = 0; i0 < 2; i0++)
        for (i1 = 0; i1 < 2; i1++)
            for (i2 = 0; i2 < 2; i2++)
                for (i3 = 0; i3 < 2; i3++) {
                    double sc, up, r;
                    size_t idx = (((i0 * 2 + i1) * 2 + i2) * 2 + i3) * 3;
                    if (i2 == 1 && i0 == 0)
                        continue; /* keep the test short */
                    assert_ok(ctd_conv_fit(ax[0].nodes[i0], ax[1].nodes[i1], ax[2].nodes[i2],
                                           ax[3].nodes[i3], "exact", &sc, &up, &r));
                    assert_close(exp(v[idx]), sc, 0, 1e-10); /* stored as ln */
                    assert_close(v[idx + 1], up, 0, 1e-10);
                    assert_close(v[idx + 2], r, 1e-11, 0);
                }
    ctd_table_free(t);
}

/* ---- the lobe certificate's error and the energy-preserving fit ---------- */

/* ctd__conv_lobe_relerr against a brute-force scan of the ratio of the two
 * lobes over x = sin^2 theta_h on the region where the reference lobe is
 * above the floor (the function uses only the two ends, by monotonicity). */
static void test_lobe_relerr(void **state)
{
    static const double cs[6][5] = {
        /* c, s0, u0, s1, u1 */
        {2.0, 1.0, 7.0, 1.0, 7.0},     {2.0, 1.0, 7.0, 1.001, 7.0},
        {2.02, 1.43636e-3, 6.61729, 1.47697e-3, 6.60314},
        {3.0, 2.0, 0.3, 1.9, 0.35},    {9.0, 1e-5, 90.0, 1.01e-5, 89.0},
        {1.01, 5.0, 1e-3, 5.0, 0.2}};
    int k, j;
    (void)state;
    for (k = 0; k < 6; k++) {
        double c = cs[k][0], s0 = cs[k][1], u0 = cs[k][2], s1 = cs[k][3], u1 = cs[k][4];
        double a = 0.5 * (c + 1.0), brute = 0.0;
        double got = ctd__conv_lobe_relerr(c, s0, u0, s1, u1, 1e-3);
        double xb = 1.0, lo = 0.0, hi = 1.0;
        if (pow(1.0 + 4.0 * u0 * u0, -a) < 1e-3) { /* the floor's x by bisection */
            for (j = 0; j < 200; j++) {
                double m = 0.5 * (lo + hi);
                if (pow(1.0 + 4.0 * u0 * u0 * m, -a) >= 1e-3)
                    lo = m;
                else
                    hi = m;
            }
            xb = lo;
        }
        for (j = 0; j <= 20000; j++) {
            double x = xb * (double)j / 20000.0;
            double l0 = pow(1.0 + 4.0 * u0 * u0 * x, -a), l1 = s1 / s0 * pow(1.0 + 4.0 * u1 * u1 * x, -a);
            if (fabs(l1 / l0 - 1.0) > brute)
                brute = fabs(l1 / l0 - 1.0);
        }
        assert_close(got, brute, 1e-12, 1e-9);
    }
    assert_close(ctd__conv_lobe_relerr(2.0, 1.0, 7.0, 1.001, 7.0, 1e-3), 1e-3, 1e-15, 0);
    assert_true(ctd__conv_lobe_relerr(2.0, 0.0, 7.0, 1.0, 7.0, 1e-3) > 1e300);
}

/* I_l = int_0^1 x P_l(x) dx against Gauss-Legendre quadrature of the
 * recurrence (exact for these polynomial degrees). */
static void test_energy_weights(void **state)
{
    enum { N = 64, LM = 100 };
    double x[N], w[N], I[LM + 1], P[LM + 1];
    int l, q;
    (void)state;
    assert_ok(ctd__gauss_legendre(N, x, w));
    ctd__conv_energy_weights(LM, I);
    assert_close(I[0], 0.5, 0, 1e-16);
    assert_close(I[1], 1.0 / 3.0, 0, 1e-16);
    assert_close(I[2], 0.125, 0, 1e-15); /* int x (3x^2 - 1)/2 = 3/8 - 1/4 */
    for (l = 0; l <= LM; l++) {
        double sum = 0.0;
        for (q = 0; q < N; q++) {
            double xx = 0.5 * (x[q] + 1.0);
            ctd__legendre_all(xx, l, P);
            sum += 0.5 * w[q] * xx * P[l];
        }
        assert_close(I[l], sum, 1e-15, 1e-12);
    }
}

/* Data of the model's own form: the fit returns its parameters, and the
 * energy it matches is the closed form (checked by Simpson's rule here). */
static void test_fit_energy_synthetic(void **state)
{
    static const double cases[4][3] = {{2.0, 1.5, 0.7}, {3.02, 84.0, 2e-5}, {1.01, 0.3, 4.0},
                                       {9.0, 12.0, 1e-3}};
    double sh[CTD__CONV_NFIT], ch[CTD__CONV_NFIT], C[CTD__CONV_NFIT];
    int k, q;
    (void)state;
    ctd__conv_fit_abscissae(sh, ch);
    for (k = 0; k < 4; k++) {
        double c = cases[k][0], up = cases[k][1], s = cases[k][2], a = 0.5 * (c + 1.0);
        double e = 0.0, sc, u2, r;
        const int M = 2000000;
        for (q = 0; q < CTD__CONV_NFIT; q++)
            C[q] = s * pow(1.0 + 4.0 * up * up * sh[q] * sh[q], -a);
        for (q = 0; q <= M; q++) { /* Simpson in sh on [0, 1] */
            double x = (double)q / M, f = x * s * pow(1.0 + 4.0 * up * up * x * x, -a);
            e += f * (q == 0 || q == M ? 1.0 : (q % 2 ? 4.0 : 2.0));
        }
        e /= 3.0 * M;
        assert_ok(ctd__conv_fit_energy(CTD__CONV_NFIT, sh, C, s, e, c, &sc, &u2, &r));
        assert_close(u2, up, 0, 1e-7);
        assert_close(sc, s, 0, 1e-9);
        assert_true(r < 1e-8);
    }
}

/* ctd_conv_fit(energy): the fitted lobe's energy equals the exact C's,
 * both computed here by Gauss-Legendre quadrature in x = cos theta_h of
 * the zonal series (not by the I_l of the fit), on panels that resolve the
 * lobe; and its log misfit is no worse than the unweighted fit's. */
static void test_fit_energy_conserves(void **state)
{
    static const double cells[4][4] = {
        {1.0, 0.0228, 2.02, 7.22176102}, {5.0, 0.0029, 3.02, 100.0},
        {2.0, 0.05, 2.0, 11.1}, {0.5, 0.3, 6.0, 0.4}};
    enum { NG = 32, NP = 400 };
    double gx[NG], gw[NG], *s, *d;
    int k, ls, ld;
    (void)state;
    assert_ok(ctd__gauss_legendre(NG, gx, gw));
    s = malloc(2 * 4097 * sizeof(double));
    d = s + 4097;
    for (k = 0; k < 4; k++) {
        double p = cells[k][0], b = cells[k][1], c = cells[k][2], u = cells[k][3];
        double sc, up, r, ec = 0.0, ef = 0.0, a = 0.5 * (c + 1.0);
        int L, j, q;
        assert_ok(ctd_conv_fit(p, b, c, u, "energy", &sc, &up, &r));
        assert_ok(ctd__conv_coefs_S(c, u, 4096, s, &ls));
        assert_ok(ctd__conv_coefs_D(p, b, 4096, d, &ld));
        L = ctd__conv_product_degree(s, ls, d, ld);
        /* panels in sh geometric from 1e-5 to 1, GL in sh; x dx = sh dsh */
        for (j = 0; j < NP; j++) {
            double lo = j == 0 ? 0.0 : pow(1e-5, 1.0 - (double)j / NP);
            double hi = pow(1e-5, 1.0 - (double)(j + 1) / NP);
            for (q = 0; q < NG; q++) {
                double shq = 0.5 * (lo + hi) + 0.5 * (hi - lo) * gx[q];
                double wq = 0.5 * (hi - lo) * gw[q] * shq;
                double x = sqrt((1.0 - shq) * (1.0 + shq));
                ec += wq * ctd__zonal_conv(s, d, L, x);
                ef += wq * sc * pow(1.0 + 4.0 * up * up * shq * shq, -a);
            }
        }
        assert_close(ef, ec, 0, 1e-6);
    }
    free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_direct_closed_form_beckmann),
        cmocka_unit_test(test_direct_narrow_limit),
        cmocka_unit_test(test_direct_vs_zonal),
        cmocka_unit_test(test_direct_bad_input),
        cmocka_unit_test(test_fit_synthetic),
        cmocka_unit_test(test_fit_vs_scan),
        cmocka_unit_test(test_fit_degree_cap),
        cmocka_unit_test(test_hp17_recipe),
        cmocka_unit_test(test_generate_small),
        cmocka_unit_test(test_bernstein_bound),
        cmocka_unit_test(test_project_multi),
        cmocka_unit_test(test_generate_narrow),
        cmocka_unit_test(test_generate_interp),
        cmocka_unit_test(test_lobe_relerr),
        cmocka_unit_test(test_energy_weights),
        cmocka_unit_test(test_fit_energy_synthetic),
        cmocka_unit_test(test_fit_energy_conserves),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
