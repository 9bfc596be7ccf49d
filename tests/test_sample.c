/*
 * test_sample.c - importance sampling, pdf and albedo of BRDF plans
 * (ctd_brdf_plan_sample, _pdf, _albedo; src/runtime/sample.c), with the
 * committed tables/ctd-default.ctd:
 *  - a chi-square goodness-of-fit test of sample() against pdf(), the way
 *    renderers test their BSDFs: a histogram of draws over the hemisphere
 *    against the pdf integrated over the same bins (adaptive Gauss), plus
 *    one bin for the draws that leave the hemisphere, for a sweep of
 *    materials (p 0.3 to 4, beta 0.02 to 0.5, with and without
 *    diffraction, conductor and plastic) and incidences up to 89 degrees;
 *  - the pdf integrates to at most 1 over the hemisphere;
 *  - the weight sample() returns is rho cos / pdf at the returned direction,
 *    and pdf > 0 wherever rho > 0;
 *  - the albedo table against an independent brute-force two-dimensional
 *    quadrature of rho cos (a midpoint grid over the half vector for the
 *    specular lobe, over the projected disc of wo for the others);
 *  - bad input: statuses and zeros, never NaN.
 * Fixed seeds: every run draws the same numbers.
 */
#include "ctd_test.h"

#include <stdlib.h>

#define PI 3.14159265358979323846
#define NW 3
static const double WL[NW] = {0.645, 0.526, 0.444};

static ctd_file *FILE_;
static ctd_brdf_tables TABS;

static uint64_t rng_state;
static double rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static int setup(void **state)
{
    (void)state;
    FILE_ = ctd_file_new();
    if (FILE_ == NULL || ctd_file_read(FILE_, "tables/ctd-default.ctd") != CTD_OK)
        return -1;
    memset(&TABS, 0, sizeof TABS);
    TABS.size = sizeof TABS;
    TABS.g1 = ctd_file_get(FILE_, "g1");
    TABS.renorm = ctd_file_get(FILE_, "renorm");
    TABS.conv = ctd_file_get(FILE_, "conv");
    return TABS.g1 && TABS.renorm && TABS.conv ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    ctd_file_free(FILE_);
    return 0;
}

typedef struct mat {
    double beta, p, sigma_s, b, c;
    int plastic;
} mat;

/* The sweep: nickel-like, heavy-tailed (p 0.3), flat-topped (p 4), narrow
 * and wide, with and without diffraction, conductors and plastics. */
static const mat MATS[] = {
    {0.15, 1.5, 0.03, 1.5, 2.5, 0}, {0.1, 0.3, 0.03, 1.5, 2.5, 0}, {0.5, 4.0, 0.03, 1.5, 2.5, 0},
    {0.02, 1.0, 0.03, 3.0, 2.5, 0}, {0.3, 2.0, 0.0, 0.0, 0.0, 0}, {0.1, 2.0, 0.0, 0.0, 0.0, 1},
    {0.5, 0.5, 0.1, 0.8, 2.0, 1},   {0.05, 1.2, 0.05, 0.5, 3.0, 1}};
#define NMATS (sizeof MATS / sizeof MATS[0])

static ctd_material material(const mat *x)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = x->beta;
    m.p = x->p;
    m.sigma_s = x->sigma_s;
    m.b = x->b;
    m.c = x->c;
    if (x->plastic) {
        m.eta = 1.5;
        m.albedo = 0.5;
    } else {
        m.eta = 1.98;
        m.k = 3.74;
    }
    return m;
}

static ctd_brdf_plan *plan_of(const mat *x, unsigned lobes)
{
    ctd_material m = material(x);
    ctd_brdf_plan *pl = NULL;
    assert_ok(ctd_brdf_plan_create(&pl, &TABS, &m, NW, WL, lobes | CTD_PLAN_SAMPLING));
    return pl;
}

static void wi_at(double deg, double *wi)
{
    double t = deg * PI / 180.0;
    /* an azimuth off the axes, so that nothing relies on wi_y = 0 */
    wi[0] = sin(t) * cos(0.7);
    wi[1] = sin(t) * sin(0.7);
    wi[2] = cos(t);
}

/* ---- the pdf over bins ------------------------------------------------------- */

/* Bins of the hemisphere in (x, phi), x = sqrt(1 - cos theta) (so that a
 * lobe at the pole spans several bins), phi in [0, 2 pi); d omega =
 * 2 x dx dphi. */
#define NX 32
#define NPHI 64

static double pdf_at(const ctd_brdf_plan *pl, const double *wi, double x, double phi)
{
    double mu = 1.0 - x * x, s = sqrt((1.0 - mu) * (1.0 + mu)), wo[3], p = 0.0;
    wo[0] = s * cos(phi);
    wo[1] = s * sin(phi);
    wo[2] = mu;
    if (!(mu > 0.0))
        return 0.0;
    assert_ok(ctd_brdf_plan_pdf(pl, wi, wo, &p));
    assert_true(p >= 0.0 && isfinite(p));
    return p * 2.0 * x;
}

/* 3 x 3 Gauss-Legendre of pdf over [x0, x1] x [p0, p1]. */
static double gl3(const ctd_brdf_plan *pl, const double *wi, double x0, double x1, double p0,
                  double p1)
{
    static const double t[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};
    static const double w[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
    double s = 0.0, xm = 0.5 * (x0 + x1), xr = 0.5 * (x1 - x0), pm = 0.5 * (p0 + p1),
           pr = 0.5 * (p1 - p0);
    int a, b;
    for (a = 0; a < 3; a++)
        for (b = 0; b < 3; b++)
            s += w[a] * w[b] * pdf_at(pl, wi, xm + xr * t[a], pm + pr * t[b]);
    return s * xr * pr;
}

/* Adaptive: the bin against its four quarters, split again where they
 * disagree by more than tol (absolute probability). */
static double integrate(const ctd_brdf_plan *pl, const double *wi, double x0, double x1,
                        double p0, double p1, double whole, double tol, int depth)
{
    double xm = 0.5 * (x0 + x1), pm = 0.5 * (p0 + p1);
    double q[4];
    q[0] = gl3(pl, wi, x0, xm, p0, pm);
    q[1] = gl3(pl, wi, xm, x1, p0, pm);
    q[2] = gl3(pl, wi, x0, xm, pm, p1);
    q[3] = gl3(pl, wi, xm, x1, pm, p1);
    if (depth >= 6 || fabs(q[0] + q[1] + q[2] + q[3] - whole) <= tol)
        return q[0] + q[1] + q[2] + q[3];
    return integrate(pl, wi, x0, xm, p0, pm, q[0], 0.5 * tol, depth + 1) +
           integrate(pl, wi, xm, x1, p0, pm, q[1], 0.5 * tol, depth + 1) +
           integrate(pl, wi, x0, xm, pm, p1, q[2], 0.5 * tol, depth + 1) +
           integrate(pl, wi, xm, x1, pm, p1, q[3], 0.5 * tol, depth + 1);
}

/* Expected probabilities of the NX x NPHI bins; returns their sum. */
static double bin_probs(const ctd_brdf_plan *pl, const double *wi, double *prob)
{
    double total = 0.0;
    int i, j;
    for (i = 0; i < NX; i++)
        for (j = 0; j < NPHI; j++) {
            double x0 = (double)i / NX, x1 = (double)(i + 1) / NX;
            double p0 = 2.0 * PI * j / NPHI, p1 = 2.0 * PI * (j + 1) / NPHI;
            double v = integrate(pl, wi, x0, x1, p0, p1, gl3(pl, wi, x0, x1, p0, p1), 2e-6, 0);
            prob[i * NPHI + j] = v;
            total += v;
        }
    return total;
}

static int bin_of(const double *wo)
{
    double x = sqrt(1.0 - wo[2]), phi = atan2(wo[1], wo[0]);
    int i, j;
    if (phi < 0.0)
        phi += 2.0 * PI;
    i = (int)(x * NX);
    j = (int)(phi / (2.0 * PI) * NPHI);
    i = i < 0 ? 0 : (i >= NX ? NX - 1 : i);
    j = j < 0 ? 0 : (j >= NPHI ? NPHI - 1 : j);
    return i * NPHI + j;
}

/* Upper tail of the chi-square law with k degrees of freedom at x, by the
 * Wilson-Hilferty cube-root normal approximation (within a few per cent of
 * the p-value for k >= 10, the test's range). */
static double chi2_pvalue(double x, double k)
{
    double z = (cbrt(x / k) - (1.0 - 2.0 / (9.0 * k))) / sqrt(2.0 / (9.0 * k));
    return 0.5 * erfc(z / sqrt(2.0));
}

/* Pearson chi-square of n draws against the bins (those expecting fewer
 * than 5 draws pooled into one), plus the "left the hemisphere" bin;
 * returns the p-value and reports the statistic. */
static double chi2_case(const ctd_brdf_plan *pl, const double *wi, long n, double *total_out,
                        double *stat, int *dof)
{
    static double prob[NX * NPHI];
    static long cnt[NX * NPHI];
    long lost = 0, i, pool_n = 0;
    double total, chi = 0.0, pool_e = 0.0, e_lost;
    int k, bins = 0;
    total = bin_probs(pl, wi, prob);
    *total_out = total;
    memset(cnt, 0, sizeof cnt);
    for (i = 0; i < n; i++) {
        double u[3], wo[3], pdf, w[NW];
        u[0] = rnd();
        u[1] = rnd();
        u[2] = rnd();
        assert_ok(ctd_brdf_plan_sample(pl, wi, u, wo, &pdf, w, NULL));
        if (pdf > 0.0)
            cnt[bin_of(wo)]++;
        else
            lost++;
    }
    for (k = 0; k < NX * NPHI; k++) {
        double e = prob[k] * (double)n;
        if (e < 5.0) {
            pool_e += e;
            pool_n += cnt[k];
            continue;
        }
        chi += ((double)cnt[k] - e) * ((double)cnt[k] - e) / e;
        bins++;
    }
    e_lost = (1.0 - total) * (double)n;
    pool_e += e_lost > 0.0 ? e_lost : 0.0;
    pool_n += lost;
    if (pool_e >= 5.0) {
        chi += ((double)pool_n - pool_e) * ((double)pool_n - pool_e) / pool_e;
        bins++;
    } else if (pool_n > 20) {
        chi += 1e9; /* draws where the pdf says there is nothing */
    }
    *stat = chi;
    *dof = bins - 1;
    return chi2_pvalue(chi, bins - 1);
}

/* Significance per case: with the ~30 cases below, about 0.5% for the whole
 * sweep (Sidak); the seeds are fixed, so a passing tree always passes. */
#define ALPHA 2e-4

static void test_chi2(void **state)
{
    static const double deg[] = {0.0, 40.0, 75.0, 89.0};
    size_t im;
    int id, worst_dof = 0;
    double worst = 1.0, worst_stat = 0.0;
    (void)state;
    rng_state = 0x9E3779B97F4A7C15ull;
    for (im = 0; im < NMATS; im++) {
        ctd_brdf_plan *pl = plan_of(&MATS[im], CTD_LOBE_ALL);
        for (id = 0; id < 4; id++) {
            double wi[3], total, stat, p;
            int dof;
            /* fewer incidences for the slowest cases; every material gets
             * normal and the most grazing one */
            if ((id == 1 && im % 2 == 1) || (id == 2 && im % 2 == 0 && im > 2))
                continue;
            wi_at(deg[id], wi);
            p = chi2_case(pl, wi, 50000, &total, &stat, &dof);
            if (p < worst) {
                worst = p;
                worst_stat = stat;
                worst_dof = dof;
            }
            if (!(p >= ALPHA) || !(total <= 1.0 + 1e-3)) {
                print_error("material %zu (beta %g p %g sigma_s %g plastic %d) at %g deg: "
                            "chi2 %.1f, dof %d, p-value %.3g; pdf integral %.6f\n",
                            im, MATS[im].beta, MATS[im].p, MATS[im].sigma_s, MATS[im].plastic,
                            deg[id], stat, dof, p, total);
                fail();
            }
        }
        ctd_brdf_plan_free(pl);
    }
    print_message("chi2: smallest p-value %.3g (chi2 %.1f, %d dof)\n", worst, worst_stat,
                  worst_dof);
}

/* Lobe subsets get their own mixtures (and the plan without diffraction or
 * diffuse draws none of them). */
static void test_chi2_lobes(void **state)
{
    static const unsigned lobes[] = {CTD_LOBE_SPECULAR, CTD_LOBE_DIFFRACTION, CTD_LOBE_DIFFUSE,
                                     CTD_LOBE_SPECULAR | CTD_LOBE_DIFFUSE};
    int k;
    (void)state;
    rng_state = 0x2545F4914F6CDD1Dull;
    for (k = 0; k < 4; k++) {
        const mat *x = &MATS[k == 1 ? 0 : 7];
        ctd_brdf_plan *pl = plan_of(x, lobes[k]);
        double wi[3], total, stat, p;
        int dof;
        wi_at(60.0, wi);
        p = chi2_case(pl, wi, 40000, &total, &stat, &dof);
        if (!(p >= ALPHA)) {
            print_error("lobes %u: chi2 %.1f, dof %d, p-value %.3g\n", lobes[k], stat, dof, p);
            fail();
        }
        ctd_brdf_plan_free(pl);
    }
}

/* weight = rho cos / pdf at the returned direction, pdf(sample) = pdf(),
 * the lobe bit is one of the plan's; pdf > 0 wherever rho > 0. */
static void test_weight_and_support(void **state)
{
    size_t im;
    (void)state;
    rng_state = 0x853C49E6748FEA9Bull;
    for (im = 0; im < NMATS; im++) {
        ctd_brdf_plan *pl = plan_of(&MATS[im], CTD_LOBE_ALL);
        int n;
        for (n = 0; n < 3000; n++) {
            double wi[3], wo[3], u[3], pdf, p2, w[NW], rho[NW], ct = n % 10 == 0 ? 0.001 : rnd();
            unsigned lobe = 0;
            int j;
            wi_at(acos(ct > 1e-6 ? ct : 1e-6) * 180.0 / PI, wi);
            u[0] = rnd();
            u[1] = rnd();
            u[2] = rnd();
            assert_ok(ctd_brdf_plan_sample(pl, wi, u, wo, &pdf, w, &lobe));
            assert_true(lobe == CTD_LOBE_SPECULAR || lobe == CTD_LOBE_DIFFRACTION ||
                        lobe == CTD_LOBE_DIFFUSE);
            if (pdf == 0.0) {
                assert_true(wo[0] == 0.0 && wo[1] == 0.0 && wo[2] == 0.0);
                for (j = 0; j < NW; j++)
                    assert_true(w[j] == 0.0);
                continue;
            }
            assert_close(wo[0] * wo[0] + wo[1] * wo[1] + wo[2] * wo[2], 1.0, 1e-12, 0.0);
            assert_ok(ctd_brdf_plan_pdf(pl, wi, wo, &p2));
            assert_close(p2, pdf, 0.0, 1e-10);
            assert_ok(ctd_brdf_plan_eval(pl, wi, wo, rho, NULL));
            for (j = 0; j < NW; j++)
                assert_close(w[j], rho[j] * wo[2] / pdf, 1e-300, 1e-12);
        }
        /* support: random pairs */
        for (n = 0; n < 20000; n++) {
            double wi[3], wo[3], rho[NW], pdf, c1 = rnd(), c2 = rnd(), f1 = 2 * PI * rnd(),
                                               f2 = 2 * PI * rnd();
            if (!(c1 > 0.0) || !(c2 > 0.0))
                continue;
            wi[0] = sqrt(1 - c1 * c1) * cos(f1);
            wi[1] = sqrt(1 - c1 * c1) * sin(f1);
            wi[2] = c1;
            wo[0] = sqrt(1 - c2 * c2) * cos(f2);
            wo[1] = sqrt(1 - c2 * c2) * sin(f2);
            wo[2] = c2;
            assert_ok(ctd_brdf_plan_eval(pl, wi, wo, rho, NULL));
            assert_ok(ctd_brdf_plan_pdf(pl, wi, wo, &pdf));
            if (rho[0] > 0.0 || rho[1] > 0.0 || rho[2] > 0.0) {
                if (!(pdf > 0.0)) {
                    print_error("material %zu: rho %g > 0 but pdf %g at cos %g, %g\n", im,
                                rho[0], pdf, c1, c2);
                    fail();
                }
            }
        }
        ctd_brdf_plan_free(pl);
    }
}

/* ---- albedo ------------------------------------------------------------------ */

/* Brute force: a midpoint grid of N x N over the half vector (theta_h =
 * atan(beta tau), tau = v / (1 - v)) for the specular lobe, over the
 * projected disc of wo (|wo_xy| = sin theta) for the others; azimuths over
 * [0, pi] (wi in the xz plane), doubled. */
static double brute(const ctd_brdf_plan *pl, double beta, double ci, unsigned lobe, int j, int N)
{
    double si = sqrt((1 - ci) * (1 + ci)), wi[3], S = 0, rho[NW];
    int a, b;
    wi[0] = si;
    wi[1] = 0.0;
    wi[2] = ci;
    for (a = 0; a < N; a++)
        for (b = 0; b < N; b++) {
            double wo[3], w, ph = PI * (b + 0.5) / N;
            if (lobe == CTD_LOBE_SPECULAR) {
                double v = (a + 0.5) / N, tau = v / (1 - v), th = atan(beta * tau), h[3], cd;
                h[0] = sin(th) * cos(ph);
                h[1] = sin(th) * sin(ph);
                h[2] = cos(th);
                cd = wi[0] * h[0] + wi[2] * h[2];
                if (cd <= 0)
                    continue;
                wo[0] = 2 * cd * h[0] - wi[0];
                wo[1] = 2 * cd * h[1] - wi[1];
                wo[2] = 2 * cd * h[2] - wi[2];
                if (wo[2] <= 0)
                    continue;
                /* rho cos_o d omega_o = rho cos_o 4 (wo.h) sin th dth dphi */
                w = 4 * cd * sin(th) * beta / (1 + beta * beta * tau * tau) / ((1 - v) * (1 - v)) *
                    (1.0 / N) * (PI / N) * 2 * wo[2];
            } else {
                double th = 0.5 * PI * (a + 0.5) / N;
                wo[0] = sin(th) * cos(ph);
                wo[1] = sin(th) * sin(ph);
                wo[2] = cos(th);
                /* rho cos_o d omega_o = rho r dr dphi on the disc, r = sin th */
                w = sin(th) * cos(th) * (0.5 * PI / N) * (PI / N) * 2;
            }
            assert_ok(ctd_brdf_plan_eval(pl, wi, wo, rho, NULL));
            S += rho[j] * w;
        }
    return S;
}

/* The error the tables are stated to have (ctd.h, docs/sampling.md). */
#define ALBEDO_TOL 4e-3

static void test_albedo_brute(void **state)
{
    static const double cis[] = {1.0, 0.9, 0.7071, 0.5, 0.2588, 0.0872, 0.0175};
    static const unsigned lobes[] = {CTD_LOBE_SPECULAR, CTD_LOBE_DIFFRACTION, CTD_LOBE_DIFFUSE};
    size_t im;
    double worst = 0.0;
    (void)state;
    for (im = 0; im < NMATS; im++) {
        ctd_brdf_plan *all = plan_of(&MATS[im], CTD_LOBE_ALL);
        int q;
        for (q = 0; q < 3; q++) {
            ctd_brdf_plan *one;
            ctd_material m = material(&MATS[im]);
            size_t d;
            assert_ok(ctd_brdf_plan_create(&one, &TABS, &m, NW, WL, lobes[q]));
            for (d = 0; d < sizeof cis / sizeof cis[0]; d += (im % 2 ? 2 : 1)) {
                double tab[NW], ref;
                int j = (int)(d % NW);
                assert_ok(ctd_brdf_plan_albedo(all, cis[d], lobes[q], tab));
                ref = brute(one, MATS[im].beta, cis[d], lobes[q], j, 120);
                if (fabs(tab[j] - ref) > worst)
                    worst = fabs(tab[j] - ref);
                if (!(fabs(tab[j] - ref) <= ALBEDO_TOL)) {
                    print_error("material %zu lobe %u cos %g wavelength %d: table %.6f, "
                                "brute force %.6f\n",
                                im, lobes[q], cis[d], j, tab[j], ref);
                    fail();
                }
            }
            ctd_brdf_plan_free(one);
        }
        ctd_brdf_plan_free(all);
    }
    print_message("albedo: largest |table - brute force| %.2e\n", worst);
}

/* Sums over lobes, energy, finiteness, and the Monte Carlo mean of the
 * weight (an estimate of the same albedo by the sampler). */
static void test_albedo_consistency(void **state)
{
    size_t im;
    (void)state;
    rng_state = 0xDA942042E4DD58B5ull;
    for (im = 0; im < NMATS; im++) {
        ctd_brdf_plan *pl = plan_of(&MATS[im], CTD_LOBE_ALL);
        int k;
        for (k = 0; k <= 20; k++) {
            double c = k == 0 ? 1e-9 : (double)k / 20, a[NW], s[NW], t[NW];
            int j, q;
            assert_ok(ctd_brdf_plan_albedo(pl, c, CTD_LOBE_ALL, a));
            for (j = 0; j < NW; j++)
                s[j] = 0.0;
            for (q = 0; q < 3; q++) {
                assert_ok(ctd_brdf_plan_albedo(pl, c, 1u << q, t));
                for (j = 0; j < NW; j++)
                    s[j] += t[j];
            }
            for (j = 0; j < NW; j++) {
                assert_close(a[j], s[j], 1e-15, 1e-12);
                assert_true(a[j] >= 0.0 && a[j] <= 1.0 + ALBEDO_TOL);
            }
        }
        {
            double wi[3], a[NW], sum[NW] = {0, 0, 0};
            long n, N = 40000;
            int j;
            wi_at(60.0, wi);
            assert_ok(ctd_brdf_plan_albedo(pl, wi[2], CTD_LOBE_ALL, a));
            for (n = 0; n < N; n++) {
                double u[3], wo[3], pdf, w[NW];
                u[0] = rnd();
                u[1] = rnd();
                u[2] = rnd();
                assert_ok(ctd_brdf_plan_sample(pl, wi, u, wo, &pdf, w, NULL));
                for (j = 0; j < NW; j++)
                    sum[j] += w[j];
            }
            /* relative variance <= 1 for these: 5 sigma is 0.025 a */
            for (j = 0; j < NW; j++)
                assert_close(sum[j] / (double)N, a[j], ALBEDO_TOL + 0.025 * a[j], 0.0);
        }
        ctd_brdf_plan_free(pl);
    }
}

/* ---- bad input ----------------------------------------------------------------- */

#define all_zero(v_, n_)                                                               \
    do {                                                                               \
        int k_;                                                                        \
        for (k_ = 0; k_ < (n_); k_++)                                                  \
            assert_true((v_)[k_] == 0.0);                                              \
    } while (0)

static void test_bad_input(void **state)
{
    ctd_brdf_plan *pl = plan_of(&MATS[0], CTD_LOBE_ALL), *plain = NULL;
    ctd_material m = material(&MATS[0]);
    const double good[3] = {0.3, 0.1, 0.9}, ok_u[3] = {0.2, 0.5, 0.7};
    const double nan3[3] = {NAN, 0.0, 1.0}, zero3[3] = {0.0, 0.0, 0.0}, inf3[3] = {INFINITY, 0, 1};
    const double below[3] = {0.3, 0.1, -0.2}, horizon[3] = {1.0, 0.0, 0.0};
    const double bad_u[4][3] = {{1.0, 0.5, 0.5}, {0.5, -0.1, 0.5}, {0.5, 0.5, NAN}, {0.5, 2.0, 0.5}};
    double wo[3], pdf, w[NW], out[NW];
    unsigned lobe;
    int k;
    (void)state;
#define SAMPLE_IS(rc_, wi_, u_)                                                         \
    do {                                                                                \
        wo[0] = wo[1] = wo[2] = pdf = 7.0;                                              \
        w[0] = w[1] = w[2] = 7.0;                                                       \
        lobe = 7;                                                                       \
        assert_int_equal(ctd_brdf_plan_sample(pl, wi_, u_, wo, &pdf, w, &lobe), rc_);   \
        all_zero(wo, 3);                                                                \
        all_zero(w, NW);                                                                \
        assert_true(pdf == 0.0 && lobe == 0);                                           \
    } while (0)
    SAMPLE_IS(CTD_E_INVAL, nan3, ok_u);
    SAMPLE_IS(CTD_E_INVAL, zero3, ok_u);
    SAMPLE_IS(CTD_E_INVAL, inf3, ok_u);
    SAMPLE_IS(CTD_E_INVAL, NULL, ok_u);
    SAMPLE_IS(CTD_E_INVAL, good, NULL);
    for (k = 0; k < 4; k++)
        SAMPLE_IS(CTD_E_INVAL, good, bad_u[k]);
    SAMPLE_IS(CTD_E_DOMAIN, below, ok_u);
    SAMPLE_IS(CTD_E_DOMAIN, horizon, ok_u);
    assert_int_equal(ctd_brdf_plan_sample(NULL, good, ok_u, wo, &pdf, w, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_sample(pl, good, ok_u, NULL, &pdf, w, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_sample(pl, good, ok_u, wo, NULL, w, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_sample(pl, good, ok_u, wo, &pdf, NULL, NULL), CTD_E_INVAL);
    /* good input, lobe may be NULL */
    assert_ok(ctd_brdf_plan_sample(pl, good, ok_u, wo, &pdf, w, NULL));
    assert_true(pdf > 0.0);
    /* u just below 1 everywhere */
    {
        const double hi[3] = {0.99999999999999989, 0.99999999999999989, 0.99999999999999989};
        const double lo[3] = {0.0, 0.0, 0.0};
        assert_ok(ctd_brdf_plan_sample(pl, good, hi, wo, &pdf, w, &lobe));
        assert_true(isfinite(pdf) && isfinite(w[0]) && isfinite(w[1]) && isfinite(w[2]));
        assert_ok(ctd_brdf_plan_sample(pl, good, lo, wo, &pdf, w, &lobe));
        assert_true(isfinite(pdf) && isfinite(w[0]) && isfinite(w[1]) && isfinite(w[2]));
    }

#define PDF_IS(rc_, a_, b_)                                                             \
    do {                                                                                \
        pdf = 7.0;                                                                      \
        assert_int_equal(ctd_brdf_plan_pdf(pl, a_, b_, &pdf), rc_);                     \
        assert_true(pdf == 0.0);                                                        \
    } while (0)
    PDF_IS(CTD_E_INVAL, nan3, good);
    PDF_IS(CTD_E_INVAL, good, nan3);
    PDF_IS(CTD_E_INVAL, good, zero3);
    PDF_IS(CTD_E_INVAL, NULL, good);
    PDF_IS(CTD_E_DOMAIN, below, good);
    PDF_IS(CTD_E_DOMAIN, good, below);
    PDF_IS(CTD_E_DOMAIN, good, horizon);
    assert_int_equal(ctd_brdf_plan_pdf(pl, good, good, NULL), CTD_E_INVAL);

    out[0] = out[1] = out[2] = 7.0;
    assert_int_equal(ctd_brdf_plan_albedo(pl, NAN, CTD_LOBE_ALL, out), CTD_E_INVAL);
    all_zero(out, NW);
    out[0] = 7.0;
    assert_int_equal(ctd_brdf_plan_albedo(pl, 1.5, CTD_LOBE_ALL, out), CTD_E_INVAL);
    all_zero(out, NW);
    out[0] = 7.0;
    assert_int_equal(ctd_brdf_plan_albedo(pl, 0.5, 8u, out), CTD_E_INVAL);
    all_zero(out, NW);
    out[0] = 7.0;
    assert_int_equal(ctd_brdf_plan_albedo(pl, -0.5, CTD_LOBE_ALL, out), CTD_E_DOMAIN);
    all_zero(out, NW);
    assert_int_equal(ctd_brdf_plan_albedo(pl, 0.5, CTD_LOBE_ALL, NULL), CTD_E_INVAL);
    assert_ok(ctd_brdf_plan_albedo(pl, 0.5, 0u, out)); /* no lobe: 0 */
    all_zero(out, NW);

    /* a plan made without CTD_PLAN_SAMPLING */
    assert_ok(ctd_brdf_plan_create(&plain, &TABS, &m, NW, WL, CTD_LOBE_ALL));
    assert_int_equal(ctd_brdf_plan_sample(plain, good, ok_u, wo, &pdf, w, &lobe), CTD_E_INVAL);
    all_zero(w, NW);
    assert_int_equal(ctd_brdf_plan_pdf(plain, good, good, &pdf), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_albedo(plain, 0.5, CTD_LOBE_ALL, out), CTD_E_INVAL);
    /* and evaluation on a sampling plan is the plain plan's */
    {
        double r1[NW], r2[NW];
        int j;
        assert_ok(ctd_brdf_plan_eval(plain, good, good, r1, NULL));
        assert_ok(ctd_brdf_plan_eval(pl, good, good, r2, NULL));
        for (j = 0; j < NW; j++)
            assert_true(r1[j] == r2[j]);
    }
    ctd_brdf_plan_free(plain);

    /* batches: every point done, first status returned */
    {
        double wis[9] = {0.3, 0.1, 0.9, NAN, 0, 1, 0.1, 0.2, -0.5}, us[9], wos[9], pdfs[3],
               ws[9], cs[3] = {0.5, 2.0, 0.25};
        unsigned lobes[3];
        for (k = 0; k < 9; k++)
            us[k] = 0.3;
        assert_int_equal(ctd_brdf_plan_sample_batch(pl, 3, wis, us, wos, pdfs, ws, lobes),
                         CTD_E_INVAL);
        assert_true(pdfs[0] > 0.0 && pdfs[1] == 0.0 && pdfs[2] == 0.0);
        assert_int_equal(ctd_brdf_plan_pdf_batch(pl, 3, wis, wis, pdfs), CTD_E_INVAL);
        assert_true(pdfs[0] > 0.0 && pdfs[1] == 0.0 && pdfs[2] == 0.0);
        assert_int_equal(ctd_brdf_plan_albedo_batch(pl, 3, cs, CTD_LOBE_ALL, ws), CTD_E_INVAL);
        assert_true(ws[0] > 0.0 && ws[3] == 0.0 && ws[6] > 0.0);
        assert_ok(ctd_brdf_plan_sample_batch(pl, 0, NULL, NULL, NULL, NULL, NULL, NULL));
    }
    ctd_brdf_plan_free(pl);
}

/* Grazing and degenerate directions: never NaN, draws above the horizon. */
static void test_extremes(void **state)
{
    size_t im;
    (void)state;
    rng_state = 0x5851F42D4C957F2Dull;
    for (im = 0; im < NMATS; im++) {
        ctd_brdf_plan *pl = plan_of(&MATS[im], CTD_LOBE_ALL);
        static const double cz[] = {1.0, 1e-3, 1e-6, 1e-12, 1e-300};
        size_t k;
        for (k = 0; k < sizeof cz / sizeof cz[0]; k++) {
            double wi[3], wo[3], pdf, w[NW], a[NW];
            int n, j;
            wi[0] = sqrt(1.0 - cz[k] * cz[k]);
            wi[1] = 0.0;
            wi[2] = cz[k];
            assert_ok(ctd_brdf_plan_albedo(pl, cz[k], CTD_LOBE_ALL, a));
            for (j = 0; j < NW; j++)
                assert_true(isfinite(a[j]) && a[j] >= 0.0);
            for (n = 0; n < 500; n++) {
                double u[3];
                u[0] = rnd();
                u[1] = n % 50 == 0 ? 0.0 : rnd();
                u[2] = rnd();
                assert_ok(ctd_brdf_plan_sample(pl, wi, u, wo, &pdf, w, NULL));
                assert_true(isfinite(pdf) && pdf >= 0.0);
                for (j = 0; j < NW; j++)
                    assert_true(isfinite(w[j]) && w[j] >= 0.0);
                if (pdf > 0.0)
                    assert_true(wo[2] > 0.0);
            }
        }
        ctd_brdf_plan_free(pl);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_extremes),
        cmocka_unit_test(test_weight_and_support),
        cmocka_unit_test(test_albedo_consistency),
        cmocka_unit_test(test_albedo_brute),
        cmocka_unit_test(test_chi2_lobes),
        cmocka_unit_test(test_chi2),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
