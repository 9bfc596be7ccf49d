/*
 * test_brdf.c - the two-scale BRDF (src/runtime/brdf.c) against independent
 * computations: Fresnel by complex arithmetic, p = 1 against a Beckmann
 * Cook-Torrance written here from the closed forms (erf Lambda), exact
 * reciprocity, energy by quadrature over the outgoing hemisphere (albedo <= 1,
 * diffraction lobe ~ (1 - A_spec) Q G), table-based against direct results
 * within the tables' recorded errors, and finiteness at grazing angles,
 * h = n and wi = -wo.
 */
#include "ctd_test.h"

#include <complex.h>
#include <stdlib.h>
#include <string.h>

#include "numerics/quad.h" /* ctd__gauss_legendre */

#define PI 3.14159265358979323846
#define NW 3
static const double WL[NW] = {0.645, 0.526, 0.444};

/* ---- independent references ------------------------------------------- */

/* Fresnel from the complex amplitude coefficients, n cos theta_t =
 * sqrt(n^2 - sin^2 theta). */
static double ref_fresnel(double c, double eta, double k)
{
    double complex n = eta + k * I;
    double complex nct = csqrt(n * n - (1.0 - c * c));
    double complex rs = (c - nct) / (c + nct);
    double complex rp = (n * n * c - nct) / (n * n * c + nct);
    double as = cabs(rs), ap = cabs(rp);
    return 0.5 * (as * as + ap * ap);
}

/* Beckmann Smith Lambda, closed form at nu = cot(theta) / alpha. */
static double ref_lambda_beckmann(double cos_t, double alpha)
{
    double s = sqrt(1.0 - cos_t * cos_t), nu;
    if (s == 0.0)
        return 0.0;
    nu = cos_t / (s * alpha);
    return 0.5 * (erf(nu) - 1.0) + exp(-nu * nu) / (2.0 * nu * sqrt(PI));
}

static void sph(double theta, double phi, double *v)
{
    v[0] = sin(theta) * cos(phi);
    v[1] = sin(theta) * sin(phi);
    v[2] = cos(theta);
}

/* Beckmann Cook-Torrance with HP17's height-correlated combination of the
 * two Lambdas, built from angles rather than vectors. */
static double ref_ct_beckmann(double alpha, double eta, double k, double ti, double pi_,
                              double to, double po)
{
    double wi[3], wo[3], h[3], l, ch, cd, th, D, li, lo, phi, lam, G;
    sph(ti, pi_, wi);
    sph(to, po, wo);
    h[0] = wi[0] + wo[0];
    h[1] = wi[1] + wo[1];
    h[2] = wi[2] + wo[2];
    l = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    ch = h[2] / l;
    cd = (wi[0] * h[0] + wi[1] * h[1] + wi[2] * h[2]) / l;
    th = acos(ch);
    D = exp(-pow(tan(th) / alpha, 2.0)) / (PI * alpha * alpha * pow(ch, 4.0));
    li = ref_lambda_beckmann(cos(ti), alpha);
    lo = ref_lambda_beckmann(cos(to), alpha);
    phi = fabs(remainder(pi_ - po, 2.0 * PI));
    lam = 4.41 * phi / (4.41 * phi + 1.0);
    G = 1.0 / (1.0 + fmax(li, lo) + lam * fmin(li, lo));
    return ref_fresnel(cd, eta, k) * D * G / (4.0 * cos(ti) * cos(to));
}

/* ---- helpers ------------------------------------------------------------- */

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static double rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static ctd_material nickel(void)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = 0.15;
    m.p = 1.5;
    m.sigma_s = 0.02;
    m.b = 1.2;
    m.c = 2.5;
    m.eta = 1.98;
    m.k = 3.74;
    return m;
}

static ctd_material plastic(void)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = 0.2;
    m.p = 1.5;
    m.sigma_s = 0.01;
    m.b = 3.0;
    m.c = 2.5;
    m.eta = 1.5;
    m.albedo = 0.8;
    return m;
}

/* Small tables around the test materials (p = 1.5, c = 2.5, beta in
 * [0.15, 0.2], b / lambda up to 3 / 0.444 = 6.8), generated once for the
 * group: the direct convolution costs ~15 ms a call, far too slow for
 * quadratures, and a full conv table takes minutes. */
static ctd_brdf_tables TABS;
/* No tables, every term from the direct evaluators. */
static ctd_brdf_tables DIRECT;
static ctd_table *T_G1, *T_RENORM, *T_CONV;

static int setup_tables(void **state)
{
    ctd_gen_opts o;
    ctd_axis_override cv[4] = {{"p", 1.5, 1.5, 1, -1, 0.0, 0},
                               {"beta", 0.15, 0.2, 2, -1, 0.0, 0},
                               {"c", 2.5, 2.5, 1, -1, 0.0, 0},
                               {"u", 0.0, 7.0, 6, -1, 0.0, 0}};
    ctd_axis_override rn[3] = {{"sin_theta", NAN, NAN, 24, -1, 0.0, 0},
                               {"b", 1.5, 7.0, 8, -1, 0.0, 0},
                               {"c", 2.4, 2.6, 2, -1, 0.0, 0}};
    ctd_axis_override g1[2] = {{"p", 1.4, 1.6, 3, -1, 0.0, 0}, {"t", NAN, NAN, 0, -1, 0.0, 0}};
    (void)state;
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.n_overrides = 4;
    o.overrides = cv;
    if (ctd_generate("conv", &o, &T_CONV) != CTD_OK)
        return -1;
    o.n_overrides = 3;
    o.overrides = rn;
    if (ctd_generate("renorm", &o, &T_RENORM) != CTD_OK)
        return -1;
    o.n_overrides = 2;
    o.overrides = g1;
    if (ctd_generate("g1", &o, &T_G1) != CTD_OK)
        return -1;
    memset(&DIRECT, 0, sizeof DIRECT);
    DIRECT.size = sizeof DIRECT;
    DIRECT.direct = ctd_direct_evaluators();
    memset(&TABS, 0, sizeof TABS);
    TABS.size = sizeof TABS;
    TABS.g1 = T_G1;
    TABS.renorm = T_RENORM;
    TABS.conv = T_CONV;
    return 0;
}

static int teardown_tables(void **state)
{
    (void)state;
    ctd_table_free(T_G1);
    ctd_table_free(T_RENORM);
    ctd_table_free(T_CONV);
    return 0;
}

/* The recorded maximum interpolation error of a channel (metadata). */
static double recorded(const ctd_table *t, const char *channel)
{
    char key[64];
    const char *v;
    snprintf(key, sizeof key, "error.max_abs.%s", channel);
    v = ctd_table_meta_get(t, key);
    assert_non_null(v);
    return strtod(v, NULL);
}

/* ---- tests ----------------------------------------------------------------- */

static void test_fresnel(void **state)
{
    static const double ior[][2] = {{1.98, 3.74}, {0.18, 3.42}, {1.5, 0.0}, {1.33, 0.0},
                                    {0.7, 0.0}, {2.9, 0.3}};
    size_t i;
    int j;
    double f;
    (void)state;
    for (i = 0; i < sizeof ior / sizeof ior[0]; i++) {
        double n = ior[i][0], k = ior[i][1];
        /* normal incidence: ((n-1)^2 + k^2) / ((n+1)^2 + k^2) */
        assert_ok(ctd_fresnel(1.0, n, k, &f));
        assert_close(f, ((n - 1) * (n - 1) + k * k) / ((n + 1) * (n + 1) + k * k), 1e-15, 1e-13);
        for (j = 0; j <= 40; j++) {
            double c = j == 0 ? 1e-9 : (double)j / 40.0;
            assert_ok(ctd_fresnel(c, n, k, &f));
            assert_close(f, ref_fresnel(c, n, k), 1e-13, 1e-12);
        }
        assert_ok(ctd_fresnel(0.0, n, k, &f));
        assert_close(f, 1.0, 0.0, 0.0);
    }
    assert_int_equal(ctd_fresnel(0.5, -1.0, 0.0, &f), CTD_E_INVAL);
    assert_int_equal(ctd_fresnel(NAN, 1.5, 0.0, &f), CTD_E_INVAL);
}

/* p = 1, sigma_s = 0: the model is a Beckmann Cook-Torrance lobe. */
static void test_beckmann(void **state)
{
    ctd_material m;
    int n;
    (void)state;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.p = 1.0;
    m.eta = 1.98;
    m.k = 3.74;
    for (n = 0; n < 300; n++) {
        double ti = acos(0.02 + 0.98 * rnd()), to = acos(0.02 + 0.98 * rnd());
        double pi_ = 2 * PI * rnd(), po = 2 * PI * rnd(), wi[3], wo[3], got[NW], want;
        int j;
        m.beta = 0.05 + 0.6 * rnd();
        sph(ti, pi_, wi);
        sph(to, po, wo);
        assert_ok(ctd_brdf_eval(&DIRECT, &m, wi, wo, NW, WL, CTD_LOBE_ALL, got, NULL));
        want = ref_ct_beckmann(m.beta, m.eta, m.k, ti, pi_, to, po);
        for (j = 0; j < NW; j++)
            assert_close(got[j], want, 1e-300, 1e-9);
    }
}

static void test_reciprocity(void **state)
{
    ctd_material mats[2];
    int im, n;
    (void)state;
    mats[0] = nickel();
    mats[1] = plastic();
    for (im = 0; im < 2; im++)
        for (n = 0; n < 200; n++) {
            const ctd_brdf_tables *tabs = n < 4 ? &DIRECT : &TABS; /* a few direct */
            double wi[3], wo[3], a[NW], b[NW];
            int j;
            sph(acos(0.05 + 0.95 * rnd()), 2 * PI * rnd(), wi);
            sph(acos(0.05 + 0.95 * rnd()), 2 * PI * rnd(), wo);
            assert_ok(ctd_brdf_eval(tabs, &mats[im], wi, wo, NW, WL, CTD_LOBE_ALL, a, NULL));
            assert_ok(ctd_brdf_eval(tabs, &mats[im], wo, wi, NW, WL, CTD_LOBE_ALL, b, NULL));
            for (j = 0; j < NW; j++) {
                assert_true(a[j] > 0.0);
                assert_close(a[j], b[j], 0.0, 1e-12);
            }
        }
}

/* Grazing angles, h = n, wi = -wo, below the horizon, unnormalised input. */
static void test_edge_cases(void **state)
{
    static const double cz[] = {0.0, 1e-300, 1e-160, 1e-20, 1e-12, 1e-6, 1e-3};
    ctd_material mats[3];
    int im;
    size_t a, b;
    double out[NW];
    (void)state;
    mats[0] = nickel();
    mats[1] = plastic();
    mats[2] = nickel();
    mats[2].p = 0.2;
    mats[2].beta = 0.01;
    mats[2].sigma_s = 0.0;
    for (im = 0; im < 4; im++) {
        /* im 3: nickel with every direct evaluator, on fewer angles */
        const ctd_material *m = &mats[im < 3 ? im : 0];
        const ctd_brdf_tables *T = im < 2 ? &TABS : &DIRECT;
        size_t a0 = im < 3 ? 0 : 5, na = sizeof cz / sizeof cz[0];
        double z[3] = {0, 0, 1}, mz[3] = {0, 0, -1}, big[3] = {0, 3e200, 4e200};
        double tiny[3] = {3e-300, 0, 4e-300}, below[3] = {0.6, 0, -0.8};
        int j;
        /* h = n: normal incidence and any mirror pair */
        assert_ok(ctd_brdf_eval(T, m, z, z, NW, WL, CTD_LOBE_ALL, out, NULL));
        for (j = 0; j < NW; j++)
            assert_true(isfinite(out[j]) && out[j] > 0.0);
        assert_ok(ctd_brdf_eval(T, m, z, mz, NW, WL, CTD_LOBE_ALL, out, NULL));
        for (j = 0; j < NW; j++)
            assert_true(out[j] == 0.0);
        assert_ok(ctd_brdf_eval(T, m, below, z, NW, WL, CTD_LOBE_ALL, out, NULL));
        for (j = 0; j < NW; j++)
            assert_true(out[j] == 0.0);
        assert_ok(ctd_brdf_eval(T, m, big, tiny, NW, WL, CTD_LOBE_ALL, out, NULL));
        for (j = 0; j < NW; j++)
            assert_true(isfinite(out[j]) && out[j] >= 0.0);
        for (a = a0; a < na; a++)
            for (b = a0; b < na; b++) {
                double wi[3], wo[3], mir[3];
                wi[0] = sqrt(1 - cz[a] * cz[a]);
                wi[1] = 0;
                wi[2] = cz[a];
                wo[0] = -0.6 * sqrt(1 - cz[b] * cz[b]);
                wo[1] = 0.8 * sqrt(1 - cz[b] * cz[b]);
                wo[2] = cz[b];
                mir[0] = -wi[0];
                mir[1] = -wi[1];
                mir[2] = wi[2];
                assert_ok(ctd_brdf_eval(T, m, wi, wo, NW, WL, CTD_LOBE_ALL, out, NULL));
                for (j = 0; j < NW; j++)
                    assert_true(isfinite(out[j]) && out[j] >= 0.0);
                /* the mirror direction: h = n exactly, grazing on both sides */
                assert_ok(ctd_brdf_eval(T, m, wi, mir, NW, WL, CTD_LOBE_ALL, out, NULL));
                for (j = 0; j < NW; j++)
                    assert_true(isfinite(out[j]) && out[j] >= 0.0);
                /* wi = -wo */
                mir[0] = -wi[0];
                mir[1] = -wi[1];
                mir[2] = -wi[2];
                assert_ok(ctd_brdf_eval(T, m, wi, mir, NW, WL, CTD_LOBE_ALL, out, NULL));
                for (j = 0; j < NW; j++)
                    assert_true(out[j] == 0.0);
            }
    }
}

static void test_invalid(void **state)
{
    ctd_material m = nickel();
    double z[3] = {0, 0, 1}, zero[3] = {0, 0, 0}, nanv[3] = {NAN, 0, 1}, out[NW];
    double badwl[NW] = {0.5, -1.0, 0.4};
    (void)state;
    assert_int_equal(ctd_brdf_eval(&DIRECT, &m, zero, z, NW, WL, CTD_LOBE_ALL, out, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_eval(&DIRECT, &m, nanv, z, NW, WL, CTD_LOBE_ALL, out, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_eval(&DIRECT, &m, z, z, NW, badwl, CTD_LOBE_ALL, out, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_eval(&DIRECT, &m, z, z, NW, WL, 8u, out, NULL), CTD_E_INVAL);
    assert_true(out[0] == 0.0 && out[1] == 0.0 && out[2] == 0.0);
    m.c = 1.0;
    assert_int_equal(ctd_material_check(&m, 0), CTD_E_INVAL);
    m = nickel();
    m.beta = NAN;
    assert_int_equal(ctd_brdf_eval(&DIRECT, &m, z, z, NW, WL, CTD_LOBE_ALL, out, NULL), CTD_E_INVAL);
    m = nickel();
    m.size = 8;
    assert_int_equal(ctd_material_check(&m, 0), CTD_E_INVAL);
    m = plastic();
    m.albedo = 1.5;
    assert_int_equal(ctd_material_check(&m, 0), CTD_E_INVAL);
    /* sigma_s == 0 needs neither b nor c */
    m = nickel();
    m.sigma_s = 0.0;
    m.b = 0.0;
    m.c = 0.0;
    assert_ok(ctd_material_check(&m, 0));
}

/* ctd_material_problem names the field ctd_material_check rejects, and
 * says nothing exactly when the check passes. */
static void test_material_problem(void **state)
{
    static const struct {
        size_t off;
        double bad;
        const char *field;
    } cases[] = {
        {offsetof(ctd_material, beta), 0.0, "beta"},
        {offsetof(ctd_material, beta), -0.2, "beta"},
        {offsetof(ctd_material, beta), INFINITY, "beta"},
        {offsetof(ctd_material, p), NAN, "p"},
        {offsetof(ctd_material, sigma_s), -1e-3, "sigma_s"},
        {offsetof(ctd_material, b), 0.0, "b"},
        {offsetof(ctd_material, c), 1.0, "c"},
        {offsetof(ctd_material, c), NAN, "c"},
        {offsetof(ctd_material, q_scale), -1.0, "q_scale"},
        {offsetof(ctd_material, eta), 0.0, "eta"},
        {offsetof(ctd_material, k), -0.5, "k"},
        {offsetof(ctd_material, albedo), 1.5, "albedo"},
    };
    double eta_wl[NW] = {1.5, -1.0, 1.4};
    ctd_material m;
    size_t i;
    const char *why;
    (void)state;
    m = nickel();
    assert_null(ctd_material_problem(&m, NW));
    m = plastic();
    assert_null(ctd_material_problem(&m, NW));
    for (i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        m = nickel();
        memcpy((char *)&m + cases[i].off, &cases[i].bad, sizeof(double));
        assert_int_equal(ctd_material_check(&m, 0), CTD_E_INVAL);
        why = ctd_material_problem(&m, 0);
        assert_non_null(why);
        /* the sentence starts with the field's name, then a space */
        assert_int_equal(strncmp(why, cases[i].field, strlen(cases[i].field)), 0);
        assert_true(why[strlen(cases[i].field)] == ' ');
    }
    /* per-wavelength arrays: only the first nw entries count */
    m = nickel();
    m.eta_wl = eta_wl;
    assert_int_equal(ctd_material_check(&m, 1), CTD_OK);
    assert_null(ctd_material_problem(&m, 1));
    assert_int_equal(ctd_material_check(&m, NW), CTD_E_INVAL);
    why = ctd_material_problem(&m, NW);
    assert_non_null(why);
    assert_non_null(strstr(why, "eta_wl"));
    m = nickel();
    m.size = 8;
    assert_non_null(strstr(ctd_material_problem(&m, 0), "size"));
    assert_non_null(strstr(ctd_material_problem(NULL, 0), "NULL"));
}

/* Directional albedo a(wi) = integral of rho cos theta_o over the outgoing
 * hemisphere: Gauss-Legendre in mu = cos theta_o (nodes from
 * ctd__gauss_legendre mapped to [0, 1]) times the midpoint rule in phi. */
#define NMU 96
#define NPHI 96
static void albedo(const ctd_brdf_tables *tabs, const ctd_material *m, double theta_i,
                   unsigned lobes, double a[NW])
{
    static double x[NMU], w[NMU];
    double *wo = malloc(sizeof(double) * 3 * NMU * NPHI);
    double *wi = malloc(sizeof(double) * 3 * NMU * NPHI);
    double *rho = malloc(sizeof(double) * NW * NMU * NPHI);
    size_t i, j, q;
    int l;
    assert_non_null(wo);
    assert_non_null(wi);
    assert_non_null(rho);
    assert_ok(ctd__gauss_legendre(NMU, x, w));
    for (i = 0; i < NMU; i++)
        for (j = 0; j < NPHI; j++) {
            double mu = 0.5 * (x[i] + 1.0), st = sqrt(1.0 - mu * mu);
            double ph = 2.0 * PI * ((double)j + 0.5) / NPHI;
            q = i * NPHI + j;
            wo[3 * q] = st * cos(ph);
            wo[3 * q + 1] = st * sin(ph);
            wo[3 * q + 2] = mu;
            sph(theta_i, 0.0, wi + 3 * q);
        }
    assert_ok(ctd_brdf_eval_batch(tabs, m, NMU * NPHI, wi, wo, NW, WL, lobes, rho, NULL));
    for (l = 0; l < NW; l++)
        a[l] = 0.0;
    for (i = 0; i < NMU; i++)
        for (j = 0; j < NPHI; j++) {
            double mu = 0.5 * (x[i] + 1.0), dw = 0.5 * w[i] * 2.0 * PI / NPHI;
            for (l = 0; l < NW; l++)
                a[l] += rho[(i * NPHI + j) * NW + (size_t)l] * mu * dw;
        }
    free(wo);
    free(wi);
    free(rho);
}

/* (1 - A_spec) F G at the mirror configuration of theta_i, from the direct
 * evaluators and the Fresnel reference. */
static double mirror_energy(const ctd_material *m, double theta_i, double lambda)
{
    double ci = cos(theta_i), si = sin(theta_i), T, L, x, G;
    assert_ok(ctd_sigma_rel2(si, m->b / lambda, m->c, 0.0, &T));
    assert_ok(ctd_g1_lambda(m->beta * si / ci, m->p, &L));
    x = 4.0 * PI * m->sigma_s * ci / lambda;
    G = 1.0 / (1.0 + L + 4.41 * PI / (4.41 * PI + 1.0) * L);
    return -expm1(-x * x * T) * ref_fresnel(ci, m->eta, m->k) * G;
}

static void test_albedo(void **state)
{
    static const double angles[] = {0.0, 0.5, 1.0, 1.3};
    ctd_material mats[3];
    size_t ia;
    int im, l;
    (void)state;
    mats[0] = nickel();
    mats[1] = plastic();
    mats[2] = nickel();
    mats[2].p = 0.5;                /* heavy tails, no table: direct G1 */
    mats[2].beta = 0.1;
    mats[2].sigma_s = 0.0;
    for (im = 0; im < 3; im++)
        for (ia = 0; ia < sizeof angles / sizeof angles[0]; ia++) {
            double a[NW];
            albedo(im < 2 ? &TABS : &DIRECT, &mats[im], angles[ia], CTD_LOBE_ALL, a);
            for (l = 0; l < NW; l++) {
                print_message("material %d theta_i %.2f lambda %.3f: albedo %.4f\n", im,
                              angles[ia], WL[l], a[l]);
                assert_true(a[l] > 0.3 && a[l] <= 1.0);
            }
        }
}

/* The quadrature itself: a smooth Beckmann lobe without diffraction carries
 * about F(cos theta_i) (the Smith G removes a little). */
static void test_specular_energy(void **state)
{
    ctd_material m = nickel();
    double a[NW];
    int l;
    (void)state;
    m.p = 1.0;
    m.beta = 0.1;
    m.sigma_s = 0.0;
    albedo(&DIRECT, &m, 0.5, CTD_LOBE_ALL, a);
    for (l = 0; l < NW; l++)
        assert_close(a[l], ref_fresnel(cos(0.5), m.eta, m.k), 0.0, 0.01);
}

/* The diffraction lobe carries about the energy the specular lobe loses,
 * (1 - A_spec) Q G with Q = F (q_scale 1), and twice that with q_scale 2. */
static void test_diffraction_energy(void **state)
{
    static const double angles[] = {0.2, 0.7};
    ctd_material m = nickel();
    size_t ia;
    int l;
    (void)state;
    m.beta = 0.15;
    m.sigma_s = 0.05;
    m.b = 3.0;
    m.c = 2.5;
    for (ia = 0; ia < sizeof angles / sizeof angles[0]; ia++) {
        double a[NW], a2[NW];
        albedo(&TABS, &m, angles[ia], CTD_LOBE_DIFFRACTION, a);
        m.q_scale = 2.0;
        albedo(&TABS, &m, angles[ia], CTD_LOBE_DIFFRACTION, a2);
        m.q_scale = 0.0;
        for (l = 0; l < NW; l++) {
            double want = mirror_energy(&m, angles[ia], WL[l]);
            print_message("theta_i %.2f lambda %.3f: diffraction %.5f, (1-A) F G %.5f\n",
                          angles[ia], WL[l], a[l], want);
            /* "about": the rough base (beta 0.15) spreads the lobe, the fitted
             * lobe shape misses C by up to ~8 % of its peak, and A_spec, F, G
             * vary over the lobe; measured deviations are 1 - 15 %. */
            assert_close(a[l], want, 0.0, 0.2);
            assert_close(a2[l], 2.0 * a[l], 0.0, 1e-12);
        }
    }
}

/* Table-based against direct, lobe by lobe, within a bound built from the
 * tables' recorded interpolation errors (error.max_abs.* metadata; twice
 * them, since they are maxima measured at sample points, not proofs):
 *   specular:    rel err <= |dA/A| + |dG/G|,  dA/A = a dT,  a = (4 pi sigma cos_d / lambda)^2,
 *                dG/G <= G (dG1_i / G1_i^2 + dG1_o / G1_o^2)
 *   diffraction: additionally dT/T from K, and the conv lobe's error
 *                dC <= (resid + e_resid) scale + e_scale + scale (c+1) 4 u' sh^2 e_u' / (1 + 4 u'^2 sh^2),
 *                where resid is the fit misfit (relative to the peak) the table records. */
static void test_tables_vs_direct(void **state)
{
    ctd_material m = nickel();
    double e_g1 = 2 * recorded(T_G1, "g1"), e_t = 2 * recorded(T_RENORM, "sigma_rel2");
    double e_s = 2 * recorded(T_CONV, "scale"), e_u = 2 * recorded(T_CONV, "uprime");
    double e_r = 2 * recorded(T_CONV, "resid");
    int n, l;
    (void)state;
    m.beta = 0.17;                     /* between the conv table's beta nodes */
    m.sigma_s = 0.04;
    for (n = 0; n < 8; n++) {
        double ti = acos(0.2 + 0.8 * rnd()), to = acos(0.2 + 0.8 * rnd()), po = 2 * PI * rnd();
        double wi[3], wo[3], h[3], hl, cd, sd, sh, ch, g1i, g1o, li, lo, G, st[NW], sdir[NW];
        double dt[NW], ddir[NW];
        sph(ti, 0.0, wi);
        sph(to, po, wo);
        assert_ok(ctd_brdf_eval(&TABS, &m, wi, wo, NW, WL, CTD_LOBE_SPECULAR, st, NULL));
        assert_ok(ctd_brdf_eval(&DIRECT, &m, wi, wo, NW, WL, CTD_LOBE_SPECULAR, sdir, NULL));
        assert_ok(ctd_brdf_eval(&TABS, &m, wi, wo, NW, WL, CTD_LOBE_DIFFRACTION, dt, NULL));
        assert_ok(ctd_brdf_eval(&DIRECT, &m, wi, wo, NW, WL, CTD_LOBE_DIFFRACTION, ddir, NULL));
        h[0] = wi[0] + wo[0];
        h[1] = wi[1] + wo[1];
        h[2] = wi[2] + wo[2];
        hl = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
        cd = (wi[0] * h[0] + wi[1] * h[1] + wi[2] * h[2]) / hl;
        sd = sqrt(1 - cd * cd);
        ch = h[2] / hl;
        sh = sqrt(1 - ch * ch);
        assert_ok(ctd_g1_direct(m.beta * tan(ti), m.p, &g1i));
        assert_ok(ctd_g1_direct(m.beta * tan(to), m.p, &g1o));
        li = 1 / g1i - 1;
        lo = 1 / g1o - 1;
        G = 1.0 / (1.0 + fmax(li, lo) + fmin(li, lo)); /* lam <= 1: an upper bound */
        for (l = 0; l < NW; l++) {
            double T, a, tol_s, r[3], C, tol_c, x = 4 * PI * m.sigma_s * cd / WL[l];
            double B = m.b / WL[l];
            assert_ok(ctd_sigma_rel2(sd, B, m.c, 0.0, &T));
            a = x * x;
            tol_s = a * e_t + G * (e_g1 / (g1i * g1i) + e_g1 / (g1o * g1o)) + 1e-12;
            assert_close(st[l], sdir[l], 1e-300, tol_s);
            assert_ok(ctd_conv_eval(T_CONV, m.p, m.beta, m.c, B * cd, 0, r, NULL));
            assert_ok(ctd_conv_direct(atan2(sh, ch), m.p, m.beta, m.c, B * cd, &C));
            tol_c = (r[2] + e_r) * r[0] + e_s +
                    r[0] * (m.c + 1) * 4 * r[1] * sh * sh * e_u / (1 + 4 * r[1] * r[1] * sh * sh);
            /* ddir / C is the rest of the term; its own table error is tol_s + dT/T */
            assert_close(dt[l], ddir[l], 2 * (ddir[l] / C) * tol_c,
                         2 * (tol_s + e_t / T) + 1e-12);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_fresnel),
        cmocka_unit_test(test_beckmann),
        cmocka_unit_test(test_reciprocity),
        cmocka_unit_test(test_edge_cases),
        cmocka_unit_test(test_invalid),
        cmocka_unit_test(test_material_problem),
        cmocka_unit_test(test_specular_energy),
        cmocka_unit_test(test_albedo),
        cmocka_unit_test(test_diffraction_energy),
        cmocka_unit_test(test_tables_vs_direct),
    };
    return cmocka_run_group_tests(tests, setup_tables, teardown_tables);
}
