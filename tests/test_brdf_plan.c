/*
 * test_brdf_plan.c - BRDF plans (ctd_brdf_plan_*, src/runtime/brdf.c) against the
 * plain per-call path ctd_brdf_eval, which looks every table up through the
 * typed lookups (ctd_g1_eval, ctd_renorm_eval, ctd_conv_eval): a plan
 * replaces those lookups by one-dimensional slices, so the two must agree to
 * rounding for linear tables, for tables with cubic axes (the limiter of
 * spec 7.2 included), for queries outside the tables' ranges (same clamp
 * bits), for spectral materials, every lobe subset and CTD_FALLBACK_DIRECT.
 * Also: the batch entry points, ownership of the copied inputs, and the
 * error statuses of plan creation.
 */
#include "ctd_test.h"
#include "runtime/table_impl.h" /* ctd__brdf_plan_quick */

#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define NW 3
static const double WL[NW] = {0.645, 0.526, 0.444};

static uint64_t rng_state = 0x2545F4914F6CDD1Dull;
static double rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

/* Two table sets: [0] multilinear, [1] cubic along every axis with >= 4
 * nodes (so slices must reproduce the Lagrange stencils and the limiter).
 * Small ranges around the test materials, so that some queries clamp. */
static ctd_table *TAB[2][3];
static ctd_brdf_tables SET[2];

static int setup(void **state)
{
    int k;
    (void)state;
    for (k = 0; k < 2; k++) {
        int interp = k == 0 ? 1 : 3;
        ctd_axis_override g1[2] = {{"p", 1.2, 1.8, 5, -1, 0.0, 0}, {"t", NAN, NAN, 0, -1, 0.0, 0}};
        ctd_axis_override rn[3] = {{"sin_theta", NAN, NAN, 12, -1, 0.0, 0},
                                   {"b", 1.0, 6.0, 6, -1, 0.0, 0},
                                   {"c", 2.2, 2.8, 4, -1, 0.0, 0}};
        ctd_axis_override cv[4] = {{"p", 1.5, 1.5, 1, -1, 0.0, 0},
                                   {"beta", 0.1, 0.25, 4, -1, 0.0, 0},
                                   {"c", 2.5, 2.5, 1, -1, 0.0, 0},
                                   {"u", 0.0, 6.0, 7, -1, 0.0, 0}};
        if (gen_compact_interp("g1", interp, 2, g1, &TAB[k][0]) != CTD_OK ||
            gen_compact_interp("renorm", interp, 3, rn, &TAB[k][1]) != CTD_OK ||
            gen_compact_interp("conv", interp, 4, cv, &TAB[k][2]) != CTD_OK)
            return -1;
        memset(&SET[k], 0, sizeof SET[k]);
        SET[k].size = sizeof SET[k];
        SET[k].g1 = TAB[k][0];
        SET[k].renorm = TAB[k][1];
        SET[k].conv = TAB[k][2];
    }
    return 0;
}

static int teardown(void **state)
{
    int k, i;
    (void)state;
    for (k = 0; k < 2; k++)
        for (i = 0; i < 3; i++)
            ctd_table_free(TAB[k][i]);
    return 0;
}

static ctd_material base(double beta, double p, double sigma_s, double b, double c)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = beta;
    m.p = p;
    m.sigma_s = sigma_s;
    m.b = b;
    m.c = c;
    m.eta = 1.98;
    m.k = 3.74;
    return m;
}

/* A direction with cos theta in [lo, 1], random azimuth. */
static void dir(double lo, double *v)
{
    double ct = lo + (1.0 - lo) * rnd(), st = sqrt(1.0 - ct * ct), ph = 2.0 * PI * rnd();
    v[0] = st * cos(ph);
    v[1] = st * sin(ph);
    v[2] = ct;
}

/* Pair n of a test's random directions: grazing (cos >= 0.002) for wi when
 * n % 5 == 0 and for wo when n % mo == 0, a mirror pair when n % 7 == 0,
 * and wo scaled to length 3.7 or 1e-3 for n % 11 == 3 or 5 (not unit). */
static void random_pair(int n, int mo, double *wi, double *wo)
{
    double sc = n % 11 == 3 ? 3.7 : (n % 11 == 5 ? 1e-3 : 1.0);
    int k;
    dir(n % 5 == 0 ? 0.002 : 0.05, wi);
    dir(n % mo == 0 ? 0.002 : 0.05, wo);
    if (n % 7 == 0) {
        wo[0] = -wi[0];
        wo[1] = -wi[1];
        wo[2] = wi[2];
    }
    for (k = 0; k < 3; k++)
        wo[k] *= sc;
}

/* Plan vs ctd_brdf_eval at npts random pairs: values to 1e-11 relative,
 * identical clamp bits; returns the union of the clamp bits seen. */
static unsigned compare(const ctd_brdf_tables *tabs, const ctd_material *m, unsigned lobes,
                        int npts)
{
    ctd_brdf_plan *plan = NULL;
    unsigned seen = 0;
    int n, j;
    assert_ok(ctd_brdf_plan_create(&plan, tabs, m, NW, WL, lobes));
    assert_int_equal(ctd_brdf_plan_wavelengths(plan), NW);
    for (n = 0; n < npts; n++) {
        double wi[3], wo[3], a[NW], b[NW];
        unsigned ca = 0, cb = 0;
        dir(n % 5 == 0 ? 0.002 : 0.05, wi);
        dir(0.05, wo);
        if (n % 7 == 0) { /* mirror direction: h = n, sin theta_h = 0 */
            wo[0] = -wi[0];
            wo[1] = -wi[1];
            wo[2] = wi[2];
        }
        assert_ok(ctd_brdf_eval(tabs, m, wi, wo, NW, WL, lobes, a, &ca));
        assert_ok(ctd_brdf_plan_eval(plan, wi, wo, b, &cb));
        assert_int_equal(ca, cb);
        seen |= ca;
        for (j = 0; j < NW; j++) {
            assert_close(b[j], a[j], 1e-300, 1e-11);
        }
    }
    ctd_brdf_plan_free(plan);
    return seen;
}

/* The premise of comparing a plan with ctd_brdf_eval: the typed lookups
 * it calls return what ctd_table_eval returns for the table (for a cubic
 * table, its cubic rule).  1 when they agree at random points in and
 * around the ranges. */
static int typed_match(int k, int verbose)
{
    int n, ok = 1;
    for (n = 0; n < 300; n++) {
        double x[4], v[CTD_MAX_CHANNELS], g, T, c3[3];
        x[0] = 1.1 + 0.8 * rnd();
        x[1] = 3.0 * rnd();
        assert_ok(ctd_table_eval(TAB[k][0], x, v, NULL));
        assert_ok(ctd_g1_eval(TAB[k][0], x[0], x[1], 0, &g, NULL));
        if (fabs(g - v[0]) > 1e-13) {
            if (verbose)
                print_message("set %d: ctd_g1_eval(p %.6g, t %.6g) = %.17g, ctd_table_eval %.17g\n",
                              k, x[0], x[1], g, v[0]);
            ok = 0;
            break;
        }
        x[0] = rnd();
        x[1] = 0.5 + 7.0 * rnd();
        x[2] = 2.1 + 0.8 * rnd();
        assert_ok(ctd_table_eval(TAB[k][1], x, v, NULL));
        assert_ok(ctd_renorm_eval(TAB[k][1], x[0], x[1], x[2], 0, &T, NULL));
        if (fabs(T - v[0]) > 1e-13) {
            if (verbose)
                print_message("set %d: ctd_renorm_eval(%.6g, %.6g, %.6g) = %.17g, "
                              "ctd_table_eval %.17g\n", k, x[0], x[1], x[2], T, v[0]);
            ok = 0;
            break;
        }
        x[0] = 1.5;
        x[1] = 0.05 + 0.3 * rnd();
        x[2] = 2.5;
        x[3] = 7.0 * rnd();
        assert_ok(ctd_table_eval(TAB[k][2], x, v, NULL));
        assert_ok(ctd_conv_eval(TAB[k][2], x[0], x[1], x[2], x[3], 0, c3, NULL));
        if (fabs(c3[0] - v[0]) > 1e-13 * fabs(v[0]) || fabs(c3[1] - v[1]) > 1e-13 * fabs(v[1])) {
            if (verbose)
                print_message("set %d: ctd_conv_eval disagrees with ctd_table_eval\n", k);
            ok = 0;
            break;
        }
    }
    return ok;
}

/* ---- a plan against the model written here with libm ------------------------ */

/* The BRDF of src/runtime/brdf.c's header comment computed the plain way, for the
 * lobes CTD_LOBE_ALL: normalisation by sqrt and division, the Fresnel
 * reflectance with two divisions, D with pow and exp, A_spec with exp and
 * 1 - A_spec with expm1, the conv lobe's power with pow, and
 * the typed lookups ctd_g1_eval, ctd_renorm_eval, ctd_conv_eval; phi as a
 * difference of atan2 azimuths.  A plan
 * replaces all of these (one-dimensional slices, fused divisions, its own
 * 1 - e^-x, skipped square roots); it must agree to rounding. */
static double ref_fresnel_real(double c, double eta, double k)
{
    double e = eta * eta - k * k, f4 = 4.0 * eta * eta * k * k;
    double c2 = c * c, s2 = 1.0 - c2, t0 = e - s2, a2b2 = sqrt(t0 * t0 + f4);
    double a = sqrt(fmax(0.0, 0.5 * (a2b2 + t0))), ac2 = 2.0 * a * c;
    double rs = (a2b2 + c2 - ac2) / (a2b2 + c2 + ac2);
    double t3 = c2 * a2b2 + s2 * s2, t4 = ac2 * s2;
    double rp = rs * (t3 - t4) / (t3 + t4);
    return 0.5 * (rs + rp);
}

static void ref_brdf(const ctd_brdf_tables *tabs, const ctd_material *m, const double *wi_raw,
                     const double *wo_raw, double *out)
{
    double wi[3], wo[3], li, lo, h[3], l, ch, sh2, cd, sd, si, so, g[2], ga, gb, lam = 0.0, G;
    double F, D = 0.0, ct, lnn, norm;
    int k, j;
    li = sqrt(wi_raw[0] * wi_raw[0] + wi_raw[1] * wi_raw[1] + wi_raw[2] * wi_raw[2]);
    lo = sqrt(wo_raw[0] * wo_raw[0] + wo_raw[1] * wo_raw[1] + wo_raw[2] * wo_raw[2]);
    for (k = 0; k < 3; k++) {
        wi[k] = wi_raw[k] / li;
        wo[k] = wo_raw[k] / lo;
    }
    for (j = 0; j < NW; j++)
        out[j] = 0.0;
    if (!(wi[2] > 0.0) || !(wo[2] > 0.0))
        return;
    for (k = 0; k < 3; k++)
        h[k] = wi[k] + wo[k];
    l = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
    ch = h[2] / l;
    sh2 = (h[0] * h[0] + h[1] * h[1]) / (l * l);
    cd = fmin(1.0, fmax(0.0, (wi[0] * h[0] + wi[1] * h[1] + wi[2] * h[2]) / l));
    sd = sqrt(fmax(0.0, 1.0 - cd * cd));
    si = sqrt(wi[0] * wi[0] + wi[1] * wi[1]);
    so = sqrt(wo[0] * wo[0] + wo[1] * wo[1]);
    for (k = 0; k < 2; k++) {
        double sn = k == 0 ? si : so, c = k == 0 ? wi[2] : wo[2], v;
        g[k] = 1.0;
        if (sn > 0.0) {
            assert_ok(ctd_g1_eval(tabs->g1, m->p, m->beta * sn / c, 0, &v, NULL));
            g[k] = fmin(1.0, fmax(0.0, v));
        }
    }
    ga = fmin(g[0], g[1]);
    gb = fmax(g[0], g[1]);
    if (gb < 1.0 && ga > 0.0) {
        /* phi from the azimuths themselves (well conditioned at 0 and pi) */
        double phi = fabs(remainder(atan2(wi[1], wi[0]) - atan2(wo[1], wo[0]), 2.0 * PI));
        lam = 4.41 * phi / (4.41 * phi + 1.0);
    }
    G = ga > 0.0 ? 1.0 / (1.0 + (1.0 / ga - 1.0) + lam * (1.0 / gb - 1.0)) : 0.0;
    F = ref_fresnel_real(cd, m->eta, m->k);
    assert_ok(ctd_epd_log_norm(m->p, &lnn));
    norm = exp(lnn) / (m->beta * m->beta);
    if (ch >= 1e-3) {
        double y = pow(sh2 / (ch * ch) / (m->beta * m->beta), m->p);
        D = norm * exp(-y) / pow(ch, 4.0);
    }
    ct = D * G / (4.0 * wi[2] * wo[2]);
    for (j = 0; j < NW; j++) {
        double B = m->b / WL[j], T, x = 4.0 * PI * m->sigma_s / WL[j], e, r[3], C = 0.0, v;
        assert_ok(ctd_renorm_eval(tabs->renorm, sd, B, m->c, 0, &T, NULL));
        e = x * x * cd * cd * T;
        if (G > 0.0 && T > 0.0) {
            assert_ok(ctd_conv_eval(tabs->conv, m->p, m->beta, m->c, B * cd, 0, r, NULL));
            C = r[0] * pow(1.0 + 4.0 * r[1] * r[1] * sh2, -0.5 * (m->c + 1.0));
        }
        v = exp(-e) * F * ct;
        if (C > 0.0)
            v += -expm1(-e) * F * G * C * norm * B * B * (m->c - 1.0) / (2.0 * PI) / T;
        out[j] = v > 0.0 ? v : 0.0;
    }
}

/* Worst relative difference, plan against ref_brdf, at npts random pairs
 * (grazing to 0.002, mirror pairs h = n, inputs scaled off unit length). */
static double against_reference(const ctd_brdf_tables *tabs, const ctd_material *m, int npts)
{
    ctd_brdf_plan *plan = NULL;
    double worst = 0.0;
    int n, j;
    assert_ok(ctd_brdf_plan_create(&plan, tabs, m, NW, WL, CTD_LOBE_ALL));
    for (n = 0; n < npts; n++) {
        double wi[3], wo[3], a[NW], b[NW];
        random_pair(n, 3, wi, wo);
        ref_brdf(tabs, m, wi, wo, a);
        assert_ok(ctd_brdf_plan_eval(plan, wi, wo, b, NULL));
        for (j = 0; j < NW; j++) {
            double d = fabs(b[j] - a[j]);
            assert_true(isfinite(b[j]) && b[j] >= 0.0);
            if (d > 1e-300 && d > worst * fabs(a[j])) {
                worst = d / fabs(a[j]);
                if (getenv("CTD_TEST_VERBOSE") != NULL)
                    print_message("  %.3g at wi %.17g %.17g %.17g wo %.17g %.17g %.17g wl %d: "
                                  "%.17g vs %.17g\n", worst, wi[0], wi[1], wi[2], wo[0], wo[1],
                                  wo[2], j, b[j], a[j]);
            }
        }
    }
    ctd_brdf_plan_free(plan);
    return worst;
}

#define REF_TOL 1e-13

static void test_plan_matches_libm_reference(void **state)
{
    static const char *files[2] = {"ctd-default.ctd", "ctd-compact.ctd"};
    const char *dir_env = getenv("CTD_TEST_DIR");
    ctd_material m[6];
    int k, i, f;
    (void)state;
    m[0] = base(0.15, 1.5, 0.02, 1.5, 2.5);  /* the bench's nickel */
    m[1] = base(0.12, 1.5, 0.03, 2.5, 2.5);
    m[2] = base(0.2, 1.5, 0.01, 1.2, 2.5);
    /* the powers the plans spell out (committed tables: inside their ranges) */
    m[3] = base(0.15, 1.0, 0.02, 1.5, 2.5);
    m[4] = base(0.2, 2.0, 0.03, 2.0, 2.2);
    m[5] = base(0.1, 0.5, 0.02, 1.5, 2.8);
    for (k = 0; k < 2; k++)
        for (i = 0; i < 3; i++) {
            double w = against_reference(&SET[k], &m[i], 400);
            print_message("generated set %d, material %d: worst relative difference %.3g\n", k,
                          i, w);
            assert_true(w <= REF_TOL);
        }
    /* more wavelengths than one block of the plan's phases (4) */
    {
        static const double wl9[9] = {0.40, 0.44, 0.48, 0.52, 0.56, 0.60, 0.64, 0.68, 0.72};
        ctd_brdf_plan *plan = NULL;
        int n, j;
        assert_ok(ctd_brdf_plan_create(&plan, &SET[1], &m[0], 9, wl9, CTD_LOBE_ALL));
        for (n = 0; n < 200; n++) {
            double wi[3], wo[3], a[9], b[9];
            dir(0.01, wi);
            dir(0.01, wo);
            assert_ok(ctd_brdf_eval(&SET[1], &m[0], wi, wo, 9, wl9, CTD_LOBE_ALL, a, NULL));
            assert_ok(ctd_brdf_plan_eval(plan, wi, wo, b, NULL));
            for (j = 0; j < 9; j++)
                assert_close(b[j], a[j], 1e-300, 1e-11);
        }
        ctd_brdf_plan_free(plan);
    }
    /* the committed tables, when the source tree is there */
    for (f = 0; f < 2; f++) {
        char path[1024];
        ctd_file *cf = ctd_file_new();
        ctd_brdf_tables t;
        snprintf(path, sizeof path, "%s/../tables/%s", dir_env && *dir_env ? dir_env : "tests",
                 files[f]);
        assert_non_null(cf);
        if (ctd_file_read(cf, path) != CTD_OK) {
            print_message("%s not readable: skipped\n", path);
            ctd_file_free(cf);
            continue;
        }
        memset(&t, 0, sizeof t);
        t.size = sizeof t;
        t.g1 = ctd_file_get(cf, "g1");
        t.renorm = ctd_file_get(cf, "renorm");
        t.conv = ctd_file_get(cf, "conv");
        assert_true(t.g1 != NULL && t.renorm != NULL && t.conv != NULL);
        for (i = 0; i < 6; i++) {
            double w = against_reference(&t, &m[i], i < 3 ? 1500 : 800);
            print_message("%s, material %d: worst relative difference %.3g\n", files[f], i, w);
            assert_true(w <= REF_TOL);
        }
        ctd_file_free(cf);
    }
}

static void test_typed_lookups_match_table_eval(void **state)
{
    (void)state;
    assert_true(typed_match(0, 1));
    assert_true(typed_match(1, 1));
}

static void test_plan_matches_eval(void **state)
{
    /* nickel-like inside every table range; plastic; rough and smooth;
     * p = 1 and p = 2 (the special-cased powers); b/lambda and beta beyond
     * the tables' ranges, so that renorm, conv and g1 clamp. */
    ctd_material mats[6];
    unsigned lobes[5] = {CTD_LOBE_ALL, CTD_LOBE_SPECULAR, CTD_LOBE_DIFFRACTION,
                         CTD_LOBE_SPECULAR | CTD_LOBE_DIFFUSE, CTD_LOBE_DIFFUSE};
    unsigned seen[2] = {0, 0};
    int k, im, il;
    (void)state;
    mats[0] = base(0.15, 1.5, 0.02, 1.5, 2.5);
    mats[1] = base(0.2, 1.5, 0.01, 2.0, 2.5);
    mats[1].eta = 1.5;
    mats[1].k = 0.0;
    mats[1].albedo = 0.8;
    mats[2] = base(0.12, 1.3, 0.05, 1.2, 2.3);
    mats[3] = base(0.22, 1.7, 0.03, 1.8, 2.7);
    mats[4] = base(0.3, 2.0, 0.04, 0.3, 3.5);   /* clamps: beta, p, b/lambda, c */
    mats[5] = base(0.05, 1.0, 0.02, 4.0, 2.5);  /* clamps: beta, p, b/lambda */
    for (k = 0; k < 2; k++) {
        if (!typed_match(k, 0)) {
            /* ctd_brdf_eval is then no reference for this set; the failure
             * is reported by test_typed_lookups_match_table_eval. */
            print_message("set %d skipped: typed lookups differ from ctd_table_eval\n", k);
            continue;
        }
        for (im = 0; im < 6; im++)
            for (il = 0; il < 5; il++)
                seen[k] |= compare(&SET[k], &mats[im], lobes[il], il == 0 ? 120 : 25);
        /* Every table clamped somewhere. */
        assert_int_equal(seen[k], CTD_BRDF_G1 | CTD_BRDF_RENORM | CTD_BRDF_CONV);
    }
    assert_true(typed_match(0, 0)); /* the linear set is always compared */
}

static void test_plan_spectral(void **state)
{
    double eta[NW] = {1.98, 1.76, 1.66}, k[NW] = {3.74, 3.29, 2.87}, alb[NW] = {0.2, 0.5, 0.7};
    ctd_material m = base(0.17, 1.45, 0.03, 1.6, 2.45);
    int s;
    (void)state;
    m.eta_wl = eta;
    m.k_wl = k;
    for (s = 0; s < 2; s++)
        if (typed_match(s, 0))
            compare(&SET[s], &m, CTD_LOBE_ALL, 60);
    m.eta_wl = NULL;
    m.k = 0.0;
    m.eta = 1.45;
    m.albedo_wl = alb;
    for (s = 0; s < 2; s++)
        if (typed_match(s, 0))
            compare(&SET[s], &m, CTD_LOBE_ALL, 60);
}

/* With CTD_FALLBACK_DIRECT a clamped lookup is answered by the direct
 * evaluator in both paths: same values to rounding.  Only g1 and renorm
 * clamp here (conv's direct fit costs too much for a unit test). */
static void test_plan_fallback_direct(void **state)
{
    ctd_brdf_tables t = SET[typed_match(1, 0) ? 1 : 0];
    ctd_material m = base(0.15, 1.9, 0.02, 0.5, 2.5); /* p beyond g1's nodes, B below renorm's */
    (void)state;
    t.flags = CTD_FALLBACK_DIRECT;
    t.conv = NULL;
    t.direct = ctd_direct_evaluators();
    assert_int_equal(compare(&t, &m, CTD_LOBE_SPECULAR, 12), CTD_BRDF_G1 | CTD_BRDF_RENORM);
}

/* No tables: both paths call the same direct evaluators. */
static void test_plan_no_tables(void **state)
{
    ctd_material m = base(0.15, 1.5, 0.02, 1.5, 2.5);
    ctd_brdf_tables d = {sizeof d, NULL, NULL, NULL, 0, NULL, NULL};
    (void)state;
    d.direct = ctd_direct_evaluators();
    assert_int_equal(compare(&d, &m, CTD_LOBE_SPECULAR, 6), 0);
    m.sigma_s = 0.0;
    assert_int_equal(compare(&d, &m, CTD_LOBE_ALL, 6), 0);
}

/* A table a lobe needs is an error unless direct evaluators are given;
 * CTD_FALLBACK_DIRECT needs them too.  Lobes that need no table (the
 * diffuse base; diffraction with sigma_s = 0) need none. */
static void test_plan_missing_table(void **state)
{
    ctd_material m = base(0.15, 1.5, 0.02, 1.5, 2.5);
    ctd_brdf_tables t = SET[0];
    ctd_brdf_plan *plan = NULL;
    const double wi[3] = {0.3, 0.1, 0.9}, wo[3] = {-0.2, 0.0, 0.95};
    double out[NW];
    int j;
    (void)state;
    assert_int_equal(ctd_brdf_plan_create(&plan, NULL, &m, NW, WL, CTD_LOBE_ALL), CTD_E_NOTFOUND);
    assert_null(plan);
    t.conv = NULL;
    assert_int_equal(ctd_brdf_plan_create(&plan, &t, &m, NW, WL, CTD_LOBE_ALL), CTD_E_NOTFOUND);
    assert_int_equal(ctd_brdf_eval(&t, &m, wi, wo, NW, WL, CTD_LOBE_ALL, out, NULL),
                     CTD_E_NOTFOUND);
    for (j = 0; j < NW; j++)
        assert_true(out[j] == 0.0);
    assert_ok(ctd_brdf_plan_create(&plan, &t, &m, NW, WL, CTD_LOBE_SPECULAR));
    ctd_brdf_plan_free(plan);
    plan = NULL;
    t.renorm = NULL;
    assert_int_equal(ctd_brdf_plan_create(&plan, &t, &m, NW, WL, CTD_LOBE_SPECULAR),
                     CTD_E_NOTFOUND);
    m.sigma_s = 0.0; /* no renorm, no conv needed */
    assert_ok(ctd_brdf_plan_create(&plan, &t, &m, NW, WL, CTD_LOBE_ALL));
    ctd_brdf_plan_free(plan);
    plan = NULL;
    t = SET[0];
    t.flags = CTD_FALLBACK_DIRECT;
    assert_int_equal(ctd_brdf_plan_create(&plan, &t, &m, NW, WL, CTD_LOBE_ALL), CTD_E_INVAL);
    m.albedo = 0.5;
    assert_ok(ctd_brdf_plan_create(&plan, NULL, &m, NW, WL, CTD_LOBE_DIFFUSE));
    ctd_brdf_plan_free(plan);
}

/* Batch forms: ctd_brdf_eval_batch (which plans internally) and
 * ctd_brdf_plan_eval_batch give the per-point plan values exactly, and
 * zeros with CTD_E_INVAL for a zero direction, after every point. */
static void test_batch(void **state)
{
    enum { N = 64 };
    ctd_material m = base(0.15, 1.5, 0.02, 1.5, 2.5);
    ctd_brdf_plan *plan = NULL;
    double wi[3 * N], wo[3 * N], a[NW * N], b[NW * N], one[NW];
    unsigned ca[N], cb[N], c1;
    int i, j;
    (void)state;
    for (i = 0; i < N; i++) {
        dir(0.01, wi + 3 * i);
        dir(0.01, wo + 3 * i);
    }
    wo[3 * 5 + 2] = -0.3; /* below the horizon: zeros, OK */
    assert_ok(ctd_brdf_plan_create(&plan, &SET[0], &m, NW, WL, CTD_LOBE_ALL));
    assert_ok(ctd_brdf_plan_eval_batch(plan, N, wi, wo, a, ca));
    assert_ok(ctd_brdf_eval_batch(&SET[0], &m, N, wi, wo, NW, WL, CTD_LOBE_ALL, b, cb));
    for (i = 0; i < N; i++) {
        assert_ok(ctd_brdf_plan_eval(plan, wi + 3 * i, wo + 3 * i, one, &c1));
        assert_int_equal(ca[i], c1);
        assert_int_equal(cb[i], c1);
        for (j = 0; j < NW; j++) {
            assert_true(a[NW * i + j] == one[j]);
            assert_true(b[NW * i + j] == one[j]);
        }
    }
    for (j = 0; j < NW; j++)
        assert_true(a[NW * 5 + j] == 0.0);
    assert_true(a[0] > 0.0);
    wi[3 * 9] = wi[3 * 9 + 1] = wi[3 * 9 + 2] = 0.0;
    assert_int_equal(ctd_brdf_plan_eval_batch(plan, N, wi, wo, a, ca), CTD_E_INVAL);
    for (j = 0; j < NW; j++)
        assert_true(a[NW * 9 + j] == 0.0);
    assert_true(a[NW * 10] > 0.0);   /* points after the failure are evaluated */
    assert_int_equal(ctd_brdf_plan_eval_batch(plan, 0, NULL, NULL, NULL, NULL), CTD_OK);
    ctd_brdf_plan_free(plan);
}

/* The plan copies the wavelengths and spectral arrays it is given. */
static void test_plan_owns_inputs(void **state)
{
    double wl[NW], eta[NW] = {1.9, 1.8, 1.7}, wi[3] = {0.3, 0.1, 0.9}, wo[3] = {-0.2, 0.3, 0.8};
    double a[NW], b[NW];
    ctd_material m = base(0.15, 1.5, 0.02, 1.5, 2.5);
    ctd_brdf_plan *plan = NULL;
    int j;
    (void)state;
    memcpy(wl, WL, sizeof wl);
    m.eta_wl = eta;
    assert_ok(ctd_brdf_plan_create(&plan, &SET[0], &m, NW, wl, CTD_LOBE_ALL));
    assert_ok(ctd_brdf_plan_eval(plan, wi, wo, a, NULL));
    for (j = 0; j < NW; j++) {
        wl[j] = 0.9;
        eta[j] = 0.3;
    }
    m.beta = 0.5;
    assert_ok(ctd_brdf_plan_eval(plan, wi, wo, b, NULL));
    for (j = 0; j < NW; j++)
        assert_true(a[j] == b[j]);
    ctd_brdf_plan_free(plan);
}

static void test_plan_errors(void **state)
{
    ctd_material m = base(0.15, 1.5, 0.02, 1.5, 2.5), bad = m;
    ctd_brdf_tables wrong = SET[0];
    ctd_brdf_plan *plan = (ctd_brdf_plan *)&m; /* must be reset to NULL */
    double badwl[NW] = {0.5, -1.0, 0.4}, out[NW] = {1, 1, 1}, z[3] = {0, 0, 1};
    double wi[3] = {0.3, 0.1, 0.9}, wo[3] = {-0.2, 0.3, 0.8};
    unsigned cl = 7;
    (void)state;
    bad.beta = NAN;
    assert_int_equal(ctd_brdf_plan_create(&plan, &SET[0], &bad, NW, WL, CTD_LOBE_ALL),
                     CTD_E_INVAL);
    assert_null(plan);
    assert_int_equal(ctd_brdf_plan_create(&plan, &SET[0], &m, NW, badwl, CTD_LOBE_ALL),
                     CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_create(&plan, &SET[0], &m, 0, WL, CTD_LOBE_ALL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_create(&plan, &SET[0], &m, NW, WL, 8u), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_create(NULL, &SET[0], &m, NW, WL, CTD_LOBE_ALL), CTD_E_INVAL);
    /* A renorm table passed as g1: the status ctd_brdf_eval gives. */
    wrong.g1 = TAB[0][1];
    assert_int_equal(ctd_brdf_plan_create(&plan, &wrong, &m, NW, WL, CTD_LOBE_ALL),
                     ctd_brdf_eval(&wrong, &m, wi, wo, NW, WL, CTD_LOBE_ALL, out, NULL));
    assert_int_equal(ctd_brdf_eval(&wrong, &m, wi, wo, NW, WL, CTD_LOBE_ALL, out, NULL),
                     CTD_E_INVAL);
    assert_null(plan);
    /* ... but is not looked at when no lobe needs g1. */
    assert_ok(ctd_brdf_plan_create(&plan, &wrong, &m, NW, WL, CTD_LOBE_DIFFUSE));
    assert_int_equal(ctd_brdf_plan_eval(plan, z, NULL, out, &cl), CTD_E_INVAL);
    assert_int_equal(cl, 0);
    assert_true(out[0] == 0.0 && out[2] == 0.0);
    assert_int_equal(ctd_brdf_plan_eval(NULL, z, z, out, NULL), CTD_E_INVAL);
    ctd_brdf_plan_free(plan);
    ctd_brdf_plan_free(NULL);
    assert_int_equal(ctd_brdf_plan_wavelengths(NULL), 0);
}

/* ---- the straight-line path of common plans ----------------------------------- */

/* Direction pairs at the limits of the straight-line path (quick_core) and
 * at the pairs it leaves to the general one. */
static void special_pair(int k, double *wi, double *wo)
{
    double c;
    dir(0.05, wi);
    dir(0.05, wo);
    switch (k % 10) {
    case 0: /* wi along the normal: sin theta_i = 0 (general path) */
        wi[0] = wi[1] = 0.0;
        wi[2] = 1.0;
        break;
    case 1: /* both along the normal: h = n, theta_d = 0 */
        wi[0] = wi[1] = wo[0] = wo[1] = 0.0;
        wi[2] = wo[2] = 1.0;
        break;
    case 2: /* mirror pair: h = n, tan theta_h = 0 */
        wo[0] = -wi[0];
        wo[1] = -wi[1];
        wo[2] = wi[2];
        break;
    case 3: /* both grazing, nearly opposite azimuths: cos theta_h small */
        c = 1e-3;
        wi[0] = sqrt(1.0 - c * c);
        wi[1] = 0.0;
        wi[2] = c;
        wo[0] = -0.999;
        wo[1] = sqrt(1.0 - 0.999 * 0.999 - 4.0 * c * c);
        wo[2] = 2.0 * c;
        break;
    case 4: /* wi at 1e-12 from the horizon: G1 ~ 0 */
        c = 1e-12;
        wi[0] = sqrt(1.0 - c * c) * 0.6;
        wi[1] = sqrt(1.0 - c * c) * 0.8;
        wi[2] = c;
        break;
    case 5: /* opposite azimuths in the plane: phi = pi */
        wi[0] = 0.8;
        wi[1] = 0.0;
        wi[2] = 0.6;
        wo[0] = -0.28;
        wo[1] = 0.0;
        wo[2] = 0.96;
        break;
    case 6: /* retro-reflection: wo = wi, phi = 0, theta_d = 0 */
        memcpy(wo, wi, sizeof(double) * 3);
        break;
    case 7: /* unit to 3e-9 only: the square-root-free normalisation */
        wi[0] *= 1.0 + 3e-9;
        wi[1] *= 1.0 + 3e-9;
        wi[2] *= 1.0 + 3e-9;
        wo[0] *= 1.0 - 2e-9;
        break;
    case 8: /* h = n at grazing: wi, wo opposite at cos = 0.05 */
        c = 0.05;
        wi[0] = sqrt(1.0 - c * c);
        wi[1] = 0.0;
        wi[2] = c;
        wo[0] = -wi[0];
        wo[1] = 0.0;
        wo[2] = c;
        break;
    default: /* cos theta_i = 1e-200: below the straight-line path's range */
        wi[0] = 1.0;
        wi[1] = 0.0;
        wi[2] = 1e-200;
        break;
    }
}

/* A plan of nw wavelengths against the first nw wavelengths of a plan of
 * nw + 4 (the same wavelengths twice), which runs the general plan path
 * (eval_one, wl_fast): the same formulas by other algebra, so the same
 * values to rounding and the same clamp bits, at random pairs
 * (grazing to 0.002, mirror pairs, inputs off unit length) and at
 * special_pair's.  "To rounding" is 1e-12 relative plus the conditioning of
 * the specular tail e^-y, y = (tan^2 theta_h / beta^2)^p: a few ulps of y
 * times y (y reaches 746, where D is 1e-324).  Returns
 * ctd__brdf_plan_quick of the first plan. */
static int quick_vs_general(const ctd_brdf_tables *tabs, const ctd_material *m, unsigned lobes,
                            size_t nw, int npts)
{
    static const double wl4[4] = {0.645, 0.526, 0.444, 0.58};
    double wl[8];
    ctd_brdf_plan *pq = NULL, *pg = NULL;
    size_t j;
    int n, k, quick;
    for (j = 0; j < nw + 4; j++)
        wl[j] = wl4[j % nw];
    assert_ok(ctd_brdf_plan_create(&pq, tabs, m, nw, wl, lobes));
    assert_ok(ctd_brdf_plan_create(&pg, tabs, m, nw + 4, wl, lobes));
    quick = ctd__brdf_plan_quick(pq);
    assert_true(quick == 0 || quick == (int)nw);
    assert_int_equal(ctd__brdf_plan_quick(pg), 0);
    for (n = 0; n < npts; n++) {
        double wi[3], wo[3], a[8], b[8];
        double y, tol;
        unsigned ca = 0, cb = 0;
        if (n % 3 == 1)
            special_pair(n / 3, wi, wo);
        else
            random_pair(n, 4, wi, wo);
        assert_ok(ctd_brdf_plan_eval(pq, wi, wo, a, &ca));
        assert_ok(ctd_brdf_plan_eval(pg, wi, wo, b, &cb));
        {
            double li = sqrt(wi[0] * wi[0] + wi[1] * wi[1] + wi[2] * wi[2]);
            double lo = sqrt(wo[0] * wo[0] + wo[1] * wo[1] + wo[2] * wo[2]);
            double h[3], t2;
            for (k = 0; k < 3; k++)
                h[k] = wi[k] / li + wo[k] / lo;
            t2 = (h[0] * h[0] + h[1] * h[1]) / (h[2] * h[2]) / (m->beta * m->beta);
            y = h[2] > 0.0 ? pow(t2, m->p) : 0.0;
            tol = 1e-12 + 1e-14 * (y < 746.0 ? y : 746.0);
        }
        if (ca != cb || getenv("CTD_TEST_VERBOSE") != NULL)
            for (j = 0; j < nw; j++)
                if (ca != cb || fabs(a[j] - b[j]) > tol * fabs(b[j]))
                    print_message("  pair %d wi %.17g %.17g %.17g wo %.17g %.17g %.17g: %.17g vs "
                                  "%.17g, bits %u vs %u\n", n, wi[0], wi[1], wi[2], wo[0], wo[1],
                                  wo[2], a[j], b[j], ca, cb);
        assert_int_equal(ca, cb);
        for (j = 0; j < nw; j++) {
            assert_true(isfinite(a[j]) && a[j] >= 0.0);
            assert_close(a[j], b[j], 1e-300, tol);
        }
    }
    ctd_brdf_plan_free(pq);
    ctd_brdf_plan_free(pg);
    return quick;
}

/* Every material kind and lobe subset the straight-line path takes (and the
 * ones it does not), on the generated sets and the committed tables: the
 * general shapes p = 1.5, the spelled-out powers p = 1, 2, 1/2, sigma_s = 0
 * (no renorm), a dielectric with a diffuse base, clamping materials; 1 to 4
 * wavelengths. */
static void test_plan_quick_matches_general(void **state)
{
    static const char *files[2] = {"ctd-default.ctd", "ctd-compact.ctd"};
    unsigned lobes[5] = {CTD_LOBE_ALL, CTD_LOBE_SPECULAR, CTD_LOBE_DIFFRACTION,
                         CTD_LOBE_SPECULAR | CTD_LOBE_DIFFUSE, CTD_LOBE_DIFFUSE};
    const char *dir_env = getenv("CTD_TEST_DIR");
    ctd_material mats[7];
    ctd_brdf_tables sets[4];
    ctd_file *cf[2] = {NULL, NULL};
    int nsets = 2, k, im, il, f, used = 0;
    size_t nw;
    (void)state;
    mats[0] = base(0.15, 1.5, 0.02, 1.5, 2.5);
    mats[1] = base(0.15, 1.0, 0.02, 1.5, 2.5);
    mats[2] = base(0.2, 2.0, 0.03, 2.0, 2.5);
    mats[3] = base(0.12, 0.5, 0.02, 1.5, 2.5);
    mats[4] = base(0.15, 1.5, 0.0, 1.5, 2.5);
    mats[5] = base(0.2, 1.5, 0.01, 2.0, 2.5);
    mats[5].eta = 1.5;
    mats[5].k = 0.0;
    mats[5].albedo = 0.8;
    mats[6] = base(0.3, 2.0, 0.04, 0.3, 3.5); /* clamps: beta, p, b/lambda, c */
    sets[0] = SET[0];
    sets[1] = SET[1];
    for (f = 0; f < 2; f++) {
        char path[1024];
        snprintf(path, sizeof path, "%s/../tables/%s", dir_env && *dir_env ? dir_env : "tests",
                 files[f]);
        cf[f] = ctd_file_new();
        assert_non_null(cf[f]);
        if (ctd_file_read(cf[f], path) != CTD_OK) {
            print_message("%s not readable: skipped\n", path);
            continue;
        }
        memset(&sets[nsets], 0, sizeof sets[nsets]);
        sets[nsets].size = sizeof sets[nsets];
        sets[nsets].g1 = ctd_file_get(cf[f], "g1");
        sets[nsets].renorm = ctd_file_get(cf[f], "renorm");
        sets[nsets].conv = ctd_file_get(cf[f], "conv");
        assert_true(sets[nsets].g1 && sets[nsets].renorm && sets[nsets].conv);
        nsets++;
    }
    for (k = 0; k < nsets; k++) {
        int q;
        for (im = 0; im < 7; im++)
            for (il = 0; il < 5; il++) {
                q = quick_vs_general(&sets[k], &mats[im], lobes[il], 3, il == 0 ? 90 : 30);
                if (lobes[il] == CTD_LOBE_DIFFUSE)
                    assert_int_equal(q, 0); /* no G: the general path */
                used += q > 0;
            }
        for (nw = 1; nw <= 4; nw++) {
            q = quick_vs_general(&sets[k], &mats[0], CTD_LOBE_ALL, nw, 60);
            /* every set takes the path: the generated ones (ln scale on
             * linear, resp. cubic axes) and the committed files (ln scale,
             * cubic axes with pad nodes) */
            assert_int_equal(q, (int)nw);
        }
    }
    print_message("%d of %d (set, material, lobes) plans took the straight-line path\n", used,
                  nsets * 7 * 5);
    for (f = 0; f < 2; f++)
        ctd_file_free(cf[f]);
}

/* ---- conv slices of the shipped tables' layout, the limiter acting ---------- */

/* A cubic axis of a test table: name, warp (a), n nodes, clamp range. */
static void cubic_axis(ctd_axis *ax, const char *name, int warp, double wa, int n,
                       const double *nodes, double lo, double hi)
{
    ax->size = sizeof *ax;
    ax->name = name;
    ax->unit = "1";
    ax->warp = warp;
    ax->warp_a = wa;
    ax->n = (size_t)n;
    ax->nodes = nodes;
    ax->clamp_lo = lo;
    ax->clamp_hi = hi;
    ax->rel_axis = -1;
    ax->interp = 3;
}

/* The c nodes of the spiky tables: n uniform in ln(c + 0.9) from c = 1.05
 * to 4, the ends set exactly. */
static void spiky_c_nodes(double *x, int n)
{
    int k;
    for (k = 0; k < n; k++)
        x[k] = -0.9 + exp(log(1.05 + 0.9) + k * (log(4.0 + 0.9) - log(1.05 + 0.9)) / (n - 1));
    x[0] = 1.05;
    x[n - 1] = 4.0;
}

/* A conv table of the shipped tables' layout (every axis cubic, p warped
 * by the reciprocal, beta and c by logs, u by log:0.5 uniformly; nodes
 * beyond the clamp range on every axis; scale stored as its ln), with
 * values that make the limiter of spec 7.2 act along u: nearly flat in p,
 * beta and c, with spikes at single u nodes (ln scale +2 at node 3, -1.5 at
 * node 7, uprime x3 at node 5), so that the cubic through a spike
 * undershoots (overshoots) its neighbours' range in the cells two nodes
 * away, which the limiter cuts.  f64, values arbitrary but finite and
 * positive where they must be.  along = 2: the spikes at c nodes instead
 * (ln scale +2 at node 2, uprime x3 at node 3), for the lanes that read
 * conv pre-summed over c (CTD_PLAN_LANES), whose limiter range is formed
 * from each c stencil's minimum and maximum. */
static ctd_table *spiky_conv(int along)
{
    static const char *const ch[3] = {"scale", "uprime", "resid"};
    enum { NP = 6, NB = 6, NC = 5, NU = 12 };
    static const int nn[4] = {NP, NB, NC, NU};
    double nodes[4][NU], *v;
    ctd_axis ax[4];
    ctd_table *t = NULL;
    int d, k, ip, ib, ic, iu;
    memset(ax, 0, sizeof ax);
    for (k = 0; k < NP; k++) /* -1/p uniform from p = 0.6 to 4 */
        nodes[0][k] = -1.0 / (-1.0 / 0.6 + k * (1.0 / 0.6 - 1.0 / 4.0) / (NP - 1));
    for (k = 0; k < NB; k++)
        nodes[1][k] = exp(log(0.03) + k * (log(0.6) - log(0.03)) / (NB - 1));
    spiky_c_nodes(nodes[2], NC);
    nodes[0][0] = 0.6;
    nodes[0][NP - 1] = 4.0;
    for (k = 0; k < NU; k++) /* log(u + 0.5) uniform from u = 0 */
        nodes[3][k] = exp(log(0.5) + k * 0.22) - 0.5;
    nodes[3][0] = 0.0;
    for (d = 0; d < 4; d++) {
        static const char *const names[4] = {"p", "beta", "c", "u"};
        static const int warp[4] = {CTD_WARP_RECIPROCAL, CTD_WARP_LOG, CTD_WARP_LOG, CTD_WARP_LOG};
        static const double wa[4] = {0.0, 0.0, -0.9, 0.5};
        static const double lo[4] = {0.7, 0.05, 1.2, 0.0}, hi[4] = {3.0, 0.4, 3.5, 3.0};
        cubic_axis(&ax[d], names[d], warp[d], wa[d], nn[d], nodes[d], lo[d], hi[d]);
    }
    assert_ok(ctd_table_create(&t, "conv", CTD_F64, 4, ax, 3, ch));
    assert_ok(ctd_table_set_encoding(t, 0, CTD_ENC_LOG));
    v = ctd_table_values(t);
    assert_non_null(v);
    for (ip = 0; ip < NP; ip++)
        for (ib = 0; ib < NB; ib++)
            for (ic = 0; ic < NC; ic++)
                for (iu = 0; iu < NU; iu++) {
                    double *x = v + 3 * (size_t)(((ip * NB + ib) * NC + ic) * NU + iu);
                    double base_v = 0.02 * sin(1.3 * ip + 0.7 * ib + 0.4 * ic);
                    if (along == 2) {
                        base_v = 0.02 * sin(1.3 * ip + 0.7 * ib + 0.4 * iu + 0.9 * ic);
                        x[0] = base_v + (ic == 2 ? 2.0 : 0.0);
                        x[1] = (0.8 + 0.01 * (ip + ib + iu)) * (ic == 3 ? 3.0 : 1.0);
                    } else {
                        x[0] = base_v + (iu == 3 ? 2.0 : iu == 7 ? -1.5 : 0.0);
                        x[1] = (0.8 + 0.01 * (ip + ib + ic)) * (iu == 5 ? 3.0 : 1.0);
                    }
                    x[2] = 0.01;
                }
    return t;
}

/* Lanes with their own beta, p and c (every third keeping the plan's c;
 * with flags CTD_PLAN_LANES, which the plan is made with, two in three
 * keep it, and own_wl gives each lane its own wavelengths, wl[j] times 0.8
 * to 1.2) on a plan of nw wavelengths wl over tables t against
 * ctd_brdf_eval, 1e-12 relative, identical clamp bits and statuses. */
static void lanes_vs_eval(const ctd_brdf_tables *t, const ctd_material *m, size_t nw,
                          const double *wl, unsigned flags, int own_wl)
{
    enum { NL = 300, NWL = 8 };
    static double lwi[3][NL], lwo[3][NL], lbeta[NL], lp[NL], lc[NL], lout[NL * NWL];
    static double lwl[NL * NWL];
    static int lst[NL];
    static unsigned lcl[NL];
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_lanes L;
    size_t j;
    int n, d;
    assert_true(nw <= NWL);
    memset(&L, 0, sizeof L);
    L.size = sizeof L;
    L.n = NL;
    L.dtype = CTD_F64;
    for (n = 0; n < NL; n++) {
        double wi[3], wo[3];
        random_pair(n, 4, wi, wo);
        for (d = 0; d < 3; d++) {
            lwi[d][n] = wi[d];
            lwo[d][n] = wo[d];
        }
        lbeta[n] = n % 3 == 0 ? m->beta : 0.04 + 0.4 * rnd();
        lp[n] = n % 3 == 1 ? m->p : 1.1 + 0.8 * rnd();
        lc[n] = (flags != 0 ? n % 3 != 2 : n % 3 == 2) ? m->c : 1.1 + 2.5 * rnd();
        for (j = 0; j < nw; j++)
            lwl[n * nw + j] = own_wl ? wl[j] * (0.8 + 0.4 * rnd()) : wl[j];
    }
    for (d = 0; d < 3; d++) {
        L.wi[d] = lwi[d];
        L.wo[d] = lwo[d];
    }
    L.beta = lbeta;
    L.p = lp;
    L.c = lc;
    L.wavelength = own_wl ? lwl : NULL;
    assert_ok(ctd_brdf_plan_create(&plan, t, m, nw, wl, CTD_LOBE_ALL | flags));
    assert_ok(ctd_brdf_plan_eval_lanes(plan, &L, lout, lst, lcl));
    for (n = 0; n < NL; n++) {
        ctd_material mi = *m;
        double wi[3], wo[3], ref[NWL];
        unsigned cr = 0;
        for (d = 0; d < 3; d++) {
            wi[d] = lwi[d][n];
            wo[d] = lwo[d][n];
        }
        mi.beta = lbeta[n];
        mi.p = lp[n];
        mi.c = lc[n];
        assert_int_equal(lst[n], CTD_OK);
        assert_ok(ctd_brdf_eval(t, &mi, wi, wo, nw, lwl + n * nw, CTD_LOBE_ALL, ref, &cr));
        assert_int_equal(lcl[n], cr);
        for (j = 0; j < nw; j++)
            assert_close(lout[n * nw + j], ref[j], 1e-300, 1e-12);
    }
    ctd_brdf_plan_free(plan);
}

/* Plans on spiky_conv: the straight-line path against the general one and
 * against ctd_brdf_eval (the typed lookups, ctd_conv_lookup's own cubic
 * rule and limiter), 1e-12 relative with identical clamp bits, at random
 * pairs (u = b/lambda cos theta_d sweeps the spikes and clamps beyond 3)
 * for materials inside the table and clamping on p, beta and c; and
 * per-lane materials (ctd_brdf_plan_eval_lanes: beta, p, c per lane, the
 * table read at each lane's coordinates, the wavelengths' u stencils
 * together) against ctd_brdf_eval, with 3 wavelengths and with 8 from 0.3
 * to 30 um, whose stencils spread over more nodes than are formed at once
 * (the lookup per wavelength then). */
static void test_plan_conv_limiter(void **state)
{
    static const double wide[8] = {0.3, 0.6, 1.2, 2.4, 4.8, 9.6, 19.2, 30.0};
    ctd_table *cv = spiky_conv(3);
    ctd_brdf_tables t = SET[1];
    ctd_material mats[4];
    ctd_brdf_plan *plan = NULL;
    unsigned seen = 0;
    int im, n, j;
    (void)state;
    t.conv = cv;
    mats[0] = base(0.15, 1.5, 0.02, 1.5, 2.5);
    mats[1] = base(0.1, 1.3, 0.03, 2.2, 2.3);
    mats[2] = base(0.25, 1.7, 0.02, 1.0, 2.7);
    mats[3] = base(0.45, 1.5, 0.03, 1.5, 3.8); /* clamps beta and c */
    for (im = 0; im < 4; im++) {
        assert_int_equal(quick_vs_general(&t, &mats[im], CTD_LOBE_ALL, NW, 300), NW);
        assert_int_equal(quick_vs_general(&t, &mats[im], CTD_LOBE_DIFFRACTION, 2, 100), 2);
        assert_ok(ctd_brdf_plan_create(&plan, &t, &mats[im], NW, WL, CTD_LOBE_ALL));
        for (n = 0; n < 400; n++) {
            double wi[3], wo[3], a[NW], b[NW];
            unsigned ca = 0, cb = 0;
            random_pair(n, 4, wi, wo);
            assert_ok(ctd_brdf_eval(&t, &mats[im], wi, wo, NW, WL, CTD_LOBE_ALL, a, &ca));
            assert_ok(ctd_brdf_plan_eval(plan, wi, wo, b, &cb));
            assert_int_equal(ca, cb);
            seen |= ca;
            for (j = 0; j < NW; j++)
                assert_close(b[j], a[j], 1e-300, 1e-12);
        }
        ctd_brdf_plan_free(plan);
        plan = NULL;
    }
    assert_true((seen & CTD_BRDF_CONV) != 0);
    lanes_vs_eval(&t, &mats[0], NW, WL, 0, 0);
    lanes_vs_eval(&t, &mats[0], 8, wide, 0, 0);
    lanes_vs_eval(&t, &mats[0], NW, WL, CTD_PLAN_LANES, 0);
    lanes_vs_eval(&t, &mats[0], 8, wide, CTD_PLAN_LANES, 1);
    ctd_table_free(cv);
}

/* A renorm table (sin_theta warped by x^2, b and c by logs, all cubic,
 * f64) nearly flat but for a spike along c (T + 0.4 at c node 2), so that
 * the cubic along c leaves its stencil's range in the cells next to the
 * spike's neighbours and the limiter cuts it. */
static ctd_table *spiky_renorm(void)
{
    static const char *const ch[1] = {"sigma_rel2"};
    enum { NS = 9, NB = 7, NC = 5 };
    static const int nn[3] = {NS, NB, NC};
    double nodes[3][NS], *v;
    ctd_axis ax[3];
    ctd_table *t = NULL;
    int d, k, is, ib, ic;
    memset(ax, 0, sizeof ax);
    for (k = 0; k < NS; k++) /* sin^2 uniform */
        nodes[0][k] = sqrt((double)k / (NS - 1));
    for (k = 0; k < NB; k++)
        nodes[1][k] = exp(log(0.5) + k * (log(12.0) - log(0.5)) / (NB - 1));
    spiky_c_nodes(nodes[2], NC);
    nodes[0][0] = 0.0;
    nodes[0][NS - 1] = 1.0;
    for (d = 0; d < 3; d++) {
        static const char *const names[3] = {"sin_theta", "b", "c"};
        static const int warp[3] = {CTD_WARP_POW, CTD_WARP_LOG, CTD_WARP_LOG};
        static const double wa[3] = {2.0, 0.0, -0.9};
        static const double lo[3] = {0.0, 0.5, 1.05}, hi[3] = {1.0, 12.0, 4.0};
        cubic_axis(&ax[d], names[d], warp[d], wa[d], nn[d], nodes[d], lo[d], hi[d]);
    }
    assert_ok(ctd_table_create(&t, "renorm", CTD_F64, 3, ax, 1, ch));
    v = ctd_table_values(t);
    assert_non_null(v);
    for (is = 0; is < NS; is++)
        for (ib = 0; ib < NB; ib++)
            for (ic = 0; ic < NC; ic++)
                v[(is * NB + ib) * NC + ic] =
                    0.5 + 0.05 * sin(1.1 * is + 0.9 * ib + 0.7 * ic) + (ic == 2 ? 0.4 : 0.0);
    return t;
}

/* Lanes on plans made with CTD_PLAN_LANES (conv and renorm pre-summed
 * over c at the plan's c) against ctd_brdf_eval, 1e-12 relative, identical
 * clamp bits: conv and renorm with spikes along c, materials whose c sits
 * where the limiter cuts the cubic along c (1.3: the first cell, two nodes
 * from the spike; 3.3: the last) or between (2.5), lanes with their own
 * beta, p and wavelengths; a wrong weight or limiter range in the
 * pre-summed arrays shows here. */
static void test_lanes_presum_limiter(void **state)
{
    ctd_table *cv = spiky_conv(2), *rn = spiky_renorm();
    ctd_brdf_tables t = SET[1];
    static const double cs[3] = {1.3, 3.3, 2.5};
    int k;
    (void)state;
    t.conv = cv;
    t.renorm = rn;
    for (k = 0; k < 3; k++) {
        ctd_material m = base(0.15, 1.5, 0.02, 1.5, cs[k]);
        lanes_vs_eval(&t, &m, NW, WL, CTD_PLAN_LANES, 0);
        lanes_vs_eval(&t, &m, NW, WL, CTD_PLAN_LANES, 1);
        lanes_vs_eval(&t, &m, NW, WL, 0, 1);
    }
    ctd_table_free(cv);
    ctd_table_free(rn);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_typed_lookups_match_table_eval),
        cmocka_unit_test(test_plan_matches_eval),
        cmocka_unit_test(test_plan_matches_libm_reference),
        cmocka_unit_test(test_plan_quick_matches_general),
        cmocka_unit_test(test_plan_conv_limiter),
        cmocka_unit_test(test_lanes_presum_limiter),
        cmocka_unit_test(test_plan_spectral),
        cmocka_unit_test(test_plan_fallback_direct),
        cmocka_unit_test(test_plan_missing_table),
        cmocka_unit_test(test_plan_no_tables),
        cmocka_unit_test(test_batch),
        cmocka_unit_test(test_plan_owns_inputs),
        cmocka_unit_test(test_plan_errors),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
