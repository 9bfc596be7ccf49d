/*
 * test_brdf_lanes.c - per-lane BRDF evaluation (ctd_brdf_plan_eval_lanes,
 * src/runtime/brdf.c) against a loop of single evaluations (ctd_brdf_eval
 * with each lane's material and wavelengths): random materials where
 * textures vary beta, p, sigma_s and albedo, where every field varies, per
 * lane wavelengths, an array of materials with an index per lane, float32
 * and float64 component arrays with strides; bad lanes (NaN, zero and
 * infinite vectors, directions below the horizon, out-of-domain parameters,
 * bad indices and wavelengths) give zeros and their status while the good
 * lanes keep their values; bad arguments.
 */
#include "ctd_test.h"
#include "fixtures/lanes_tables.h"

#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define NL 400 /* lanes per test */
#define NWMAX 4

static const double WL[NWMAX] = {0.645, 0.526, 0.444, 0.58};

/* Every test starts from a seed of its own name (test_seed), so that its
 * points do not depend on the tests before it. */
static uint64_t rng_state;
static int reseed(void **state)
{
    rng_state = test_seed(0x9E3779B97F4A7C15ull, (const char *)*state);
    return 0;
}
static double rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}
static double uni(double lo, double hi) { return lo + (hi - lo) * rnd(); }

/* [0]: generated, linear axes; [1]: generated, cubic axes (the sets of
 * fixtures/lanes_tables.h); [2]: the committed default file when
 * readable. */
static ctd_file *FILES[3];
static ctd_brdf_tables SET[3];
static int NSET = 2;
static char BIN_DIR[1024] = ".";

static int setup(void **state)
{
    const char *dir = getenv("CTD_TEST_DIR");
    char path[1024];
    int k;
    (void)state;
    for (k = 0; k < 2; k++)
        if (lanes_tables_load(BIN_DIR, k == 0 ? 1 : 3, &SET[k], &FILES[k]) != CTD_OK)
            return -1;
    snprintf(path, sizeof path, "%s/../tables/ctd-default.ctd", dir && *dir ? dir : "tests");
    FILES[2] = ctd_file_new();
    if (FILES[2] != NULL && ctd_file_read(FILES[2], path) == CTD_OK) {
        memset(&SET[2], 0, sizeof SET[2]);
        SET[2].size = sizeof SET[2];
        SET[2].g1 = ctd_file_get(FILES[2], "g1");
        SET[2].renorm = ctd_file_get(FILES[2], "renorm");
        SET[2].conv = ctd_file_get(FILES[2], "conv");
        NSET = 3;
    } else {
        print_message("%s not readable: skipped\n", path);
    }
    return 0;
}

static int teardown(void **state)
{
    int k;
    (void)state;
    for (k = 0; k < 3; k++)
        ctd_file_free(FILES[k]);
    return 0;
}

static ctd_material base(void)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = 0.15;
    m.p = 1.5;
    m.sigma_s = 0.02;
    m.b = 1.5;
    m.c = 2.5;
    m.eta = 1.98;
    m.k = 3.74;
    return m;
}

/* The lanes' inputs, as separate arrays (doubles; float copies for F32). */
typedef struct soa {
    double wi[3][NL], wo[3][NL];
    float fwi[3][NL], fwo[3][NL];
    double beta[NL], p[NL], sigma_s[NL], b[NL], c[NL], eta[NL], k[NL], albedo[NL];
    double wl[NL * NWMAX];
} soa;

/* Which fields vary per lane. */
enum { V_BETA = 1, V_P = 2, V_SIGMA = 4, V_B = 8, V_C = 16, V_ETA = 32, V_K = 64, V_ALB = 128,
       V_WL = 256, V_TEXTURE = V_BETA | V_P | V_SIGMA | V_ALB, V_ALL = 255 };

static void dir(double lo, double *x, double *y, double *z)
{
    double ct = lo + (1.0 - lo) * rnd(), st = sqrt(1.0 - ct * ct), ph = 2.0 * PI * rnd();
    *x = st * cos(ph);
    *y = st * sin(ph);
    *z = ct;
}

static void fill(soa *a, const ctd_material *m, size_t nw)
{
    size_t i, j;
    for (i = 0; i < NL; i++) {
        int d;
        dir(i % 7 == 0 ? 0.002 : 0.05, &a->wi[0][i], &a->wi[1][i], &a->wi[2][i]);
        dir(0.05, &a->wo[0][i], &a->wo[1][i], &a->wo[2][i]);
        if (i % 5 == 3) /* off unit length: normalised by the call */
            for (d = 0; d < 3; d++)
                a->wo[d][i] *= 2.5;
        if (i % 11 == 4) { /* mirror pair */
            a->wo[0][i] = -a->wi[0][i];
            a->wo[1][i] = -a->wi[1][i];
            a->wo[2][i] = a->wi[2][i];
        }
        for (d = 0; d < 3; d++) {
            a->fwi[d][i] = (float)a->wi[d][i];
            a->fwo[d][i] = (float)a->wo[d][i];
        }
        /* every third lane keeps the base value of some fields, so that
         * lanes that keep the plan's slices are mixed with lanes that do not */
        a->beta[i] = i % 3 == 0 ? m->beta : uni(0.05, 0.5);
        a->p[i] = i % 3 == 1 ? m->p : uni(0.4, 3.2);
        a->sigma_s[i] = i % 13 == 0 ? 0.0 : uni(0.0, 0.05);
        a->b[i] = i % 3 == 2 ? m->b : uni(0.4, 4.0);
        a->c[i] = i % 3 == 0 ? m->c : uni(1.4, 3.4);
        a->eta[i] = uni(1.2, 2.5);
        a->k[i] = i % 2 ? 0.0 : uni(0.0, 4.0);
        a->albedo[i] = uni(0.0, 1.0);
        for (j = 0; j < nw; j++)
            a->wl[i * nw + j] = i % 4 == 0 ? WL[j] : uni(0.38, 0.78);
    }
}

/* The lanes struct for fields `vary` of a. */
static ctd_brdf_lanes make_lanes(soa *a, unsigned vary, int f32)
{
    ctd_brdf_lanes L;
    int d;
    memset(&L, 0, sizeof L);
    L.size = sizeof L;
    L.n = NL;
    L.dtype = f32 ? CTD_F32 : CTD_F64;
    for (d = 0; d < 3; d++) {
        L.wi[d] = f32 ? (const void *)a->fwi[d] : (const void *)a->wi[d];
        L.wo[d] = f32 ? (const void *)a->fwo[d] : (const void *)a->wo[d];
    }
    L.beta = vary & V_BETA ? a->beta : NULL;
    L.p = vary & V_P ? a->p : NULL;
    L.sigma_s = vary & V_SIGMA ? a->sigma_s : NULL;
    L.b = vary & V_B ? a->b : NULL;
    L.c = vary & V_C ? a->c : NULL;
    L.eta = vary & V_ETA ? a->eta : NULL;
    L.k = vary & V_K ? a->k : NULL;
    L.albedo = vary & V_ALB ? a->albedo : NULL;
    L.wavelength = vary & V_WL ? a->wl : NULL;
    return L;
}

/* Lane i's material and wavelengths, as the caller of ctd_brdf_eval would
 * spell them. */
static ctd_material lane_material(const soa *a, const ctd_material *m, unsigned vary, size_t i)
{
    ctd_material r = *m;
    if (vary & V_BETA)
        r.beta = a->beta[i];
    if (vary & V_P)
        r.p = a->p[i];
    if (vary & V_SIGMA)
        r.sigma_s = a->sigma_s[i];
    if (vary & V_B)
        r.b = a->b[i];
    if (vary & V_C)
        r.c = a->c[i];
    if (vary & V_ETA) {
        r.eta = a->eta[i];
        r.eta_wl = NULL;
    }
    if (vary & V_K) {
        r.k = a->k[i];
        r.k_wl = NULL;
    }
    if (vary & V_ALB) {
        r.albedo = a->albedo[i];
        r.albedo_wl = NULL;
    }
    return r;
}

static void lane_dirs(const soa *a, int f32, size_t i, double *wi, double *wo)
{
    int d;
    for (d = 0; d < 3; d++) {
        wi[d] = f32 ? (double)a->fwi[d][i] : a->wi[d][i];
        wo[d] = f32 ? (double)a->fwo[d][i] : a->wo[d][i];
    }
}

/* Every lane against ctd_brdf_eval, on a plan made with lobes (and
 * CTD_PLAN_LANES or not: the lanes read conv and renorm pre-summed over c
 * or from the tables); returns the worst relative difference. */
static double check_lanes(const ctd_brdf_tables *tabs, const ctd_material *m, unsigned lobes,
                          size_t nw, unsigned vary, int f32)
{
    const unsigned lane_lobes = lobes & CTD_LOBE_ALL;
    static soa a;
    static double out[NL * NWMAX];
    static int st[NL];
    static unsigned cl[NL];
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_lanes L;
    double worst = 0.0;
    size_t i, j;
    fill(&a, m, nw);
    assert_ok(ctd_brdf_plan_create(&plan, tabs, m, nw, WL, lobes));
    lobes = lane_lobes;
    L = make_lanes(&a, vary, f32);
    assert_ok(ctd_brdf_plan_eval_lanes(plan, &L, out, st, cl));
    for (i = 0; i < NL; i++) {
        ctd_material mi = lane_material(&a, m, vary, i);
        double wi[3], wo[3], ref[NWMAX];
        unsigned cr = 0;
        lane_dirs(&a, f32, i, wi, wo);
        assert_int_equal(st[i], CTD_OK);
        assert_ok(ctd_brdf_eval(tabs, &mi, wi, wo, nw, vary & V_WL ? a.wl + i * nw : WL, lobes,
                                ref, &cr));
        assert_int_equal(cl[i], cr);
        for (j = 0; j < nw; j++) {
            double g = out[i * nw + j], r = ref[j];
            assert_true(isfinite(g) && g >= 0.0);
            if (fabs(g - r) > 1e-300)
                worst = fmax(worst, fabs(g - r) / fabs(r));
            assert_close(g, r, 1e-300, 1e-12);
        }
    }
    ctd_brdf_plan_free(plan);
    return worst;
}

static void test_lanes_match_single(void **state)
{
    static const unsigned vary[] = {0, V_TEXTURE, V_ALL, V_WL, V_TEXTURE | V_WL, V_ALL | V_WL,
                                    V_BETA, V_P, V_C, V_B | V_WL};
    static const unsigned lobes[] = {CTD_LOBE_ALL, CTD_LOBE_SPECULAR, CTD_LOBE_DIFFRACTION,
                                     CTD_LOBE_DIFFUSE | CTD_LOBE_SPECULAR};
    ctd_material m = base(), plastic = base();
    size_t iv, il, nw;
    int k, f32;
    (void)state;
    plastic.eta = 1.5;
    plastic.k = 0.0;
    plastic.albedo = 0.6;
    for (k = 0; k < NSET; k++)
        for (iv = 0; iv < sizeof vary / sizeof vary[0]; iv++)
            for (f32 = 0; f32 < 2; f32++) {
                /* float32 directions on plans with the pre-summed tables */
                double w = check_lanes(&SET[k], &m, CTD_LOBE_ALL | (f32 ? CTD_PLAN_LANES : 0u),
                                       3, vary[iv], f32);
                if (getenv("CTD_TEST_VERBOSE") != NULL)
                    print_message("set %d vary %#x f32 %d: worst %.3g\n", k, vary[iv], f32, w);
            }
    for (k = 0; k < NSET; k++)
        for (il = 0; il < sizeof lobes / sizeof lobes[0]; il++)
            for (nw = 1; nw <= NWMAX; nw++) {
                check_lanes(&SET[k], &plastic, lobes[il] | (nw % 2 ? CTD_PLAN_LANES : 0u), nw,
                            V_TEXTURE | V_WL, 0);
                check_lanes(&SET[k], &m, lobes[il] | (nw % 2 ? 0u : CTD_PLAN_LANES), nw, V_ALL,
                            1);
            }
}

/* Spectral materials in an array, one index per lane, with strides. */
static void test_lanes_material_index(void **state)
{
    static double wi[2][3 * NL], wo[2][3 * NL], out[NL * 3], tex[2 * NL];
    static uint32_t idx[NL];
    static int st[NL];
    double eta_wl[3] = {1.6, 1.7, 1.8}, k_wl[3] = {3.0, 3.2, 3.4}, alb_wl[3] = {0.2, 0.5, 0.9};
    ctd_material mats[3];
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_lanes L;
    size_t i, j;
    int d, k;
    (void)state;
    mats[0] = base();
    mats[1] = base();
    mats[1].eta_wl = eta_wl;
    mats[1].k_wl = k_wl;
    mats[1].beta = 0.3;
    mats[1].p = 0.8;
    mats[2] = base();
    mats[2].eta = 1.4;
    mats[2].k = 0.0;
    mats[2].albedo_wl = alb_wl;
    mats[2].sigma_s = 0.0;
    mats[2].size = offsetof(ctd_material, q_scale); /* an older caller's struct */
    for (k = 0; k < NSET; k++) {
        memset(&L, 0, sizeof L);
        L.size = sizeof L;
        L.n = NL;
        L.dtype = CTD_F64;
        L.dir_stride = 3; /* rows of (x, y, z): the component arrays interleaved */
        for (d = 0; d < 3; d++) {
            L.wi[d] = wi[0] + d;
            L.wo[d] = wo[0] + d;
        }
        L.materials = mats;
        L.n_materials = 3;
        L.material = idx;
        L.beta = tex;
        L.param_stride = 2;
        for (i = 0; i < NL; i++) {
            dir(0.02, &wi[0][3 * i], &wi[0][3 * i + 1], &wi[0][3 * i + 2]);
            dir(0.02, &wo[0][3 * i], &wo[0][3 * i + 1], &wo[0][3 * i + 2]);
            idx[i] = (uint32_t)(rnd() * 3.0);
            tex[2 * i] = uni(0.05, 0.4);
            tex[2 * i + 1] = NAN; /* never read: the stride skips it */
        }
        assert_ok(ctd_brdf_plan_create(&plan, &SET[k], &mats[0], 3, WL, CTD_LOBE_ALL));
        assert_ok(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL));
        for (i = 0; i < NL; i++) {
            ctd_material mi;
            double ref[3];
            memset(&mi, 0, sizeof mi);
            memcpy(&mi, &mats[idx[i]], mats[idx[i]].size);
            mi.size = sizeof mi;
            mi.beta = tex[2 * i];
            assert_ok(ctd_brdf_eval(&SET[k], &mi, wi[0] + 3 * i, wo[0] + 3 * i, 3, WL,
                                    CTD_LOBE_ALL, ref, NULL));
            for (j = 0; j < 3; j++)
                assert_close(out[3 * i + j], ref[j], 1e-300, 1e-12);
        }
        ctd_brdf_plan_free(plan);
        plan = NULL;
    }
}

/* Bad lanes get zeros and their status; the good lanes their values. */
static void test_lanes_bad(void **state)
{
    static soa a;
    static double out[NL * 3], ref[NL * 3];
    static int st[NL], st_ref[NL];
    static unsigned cl[NL];
    static uint32_t idx[NL];
    ctd_material m = base(), mats[2];
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_lanes L;
    size_t i, j;
    int expect[NL], nbad = 0;
    (void)state;
    fill(&a, &m, 3);
    assert_ok(ctd_brdf_plan_create(&plan, &SET[0], &m, 3, WL, CTD_LOBE_ALL));
    mats[0] = m;
    mats[1] = m;
    mats[1].beta = 0.25;
    for (i = 0; i < NL; i++)
        idx[i] = (uint32_t)(i % 2);
    L = make_lanes(&a, V_ALL | V_WL, 0);
    L.materials = mats;
    L.n_materials = 2;
    L.material = idx;
    assert_ok(ctd_brdf_plan_eval_lanes(plan, &L, ref, st_ref, NULL));
    for (i = 0; i < NL; i++) {
        int e = CTD_OK;
        switch (i % 17) {
        case 1: a.wi[0][i] = NAN; e = CTD_LANE_BAD_DIRECTION; break;
        case 2: a.wo[0][i] = a.wo[1][i] = a.wo[2][i] = 0.0; e = CTD_LANE_BAD_DIRECTION; break;
        case 3: a.wi[2][i] = HUGE_VAL; e = CTD_LANE_BAD_DIRECTION; break;
        case 4: a.wo[2][i] = -a.wo[2][i]; break; /* below the horizon: 0, OK */
        case 5: a.beta[i] = 0.0; e = CTD_LANE_BAD_MATERIAL; break;
        case 6: a.p[i] = NAN; e = CTD_LANE_BAD_MATERIAL; break;
        case 7: a.albedo[i] = 1.5; e = CTD_LANE_BAD_MATERIAL; break;
        case 8: a.sigma_s[i] = 0.01; a.c[i] = 1.0; e = CTD_LANE_BAD_MATERIAL; break;
        case 9: a.k[i] = -1.0; e = CTD_LANE_BAD_MATERIAL; break;
        case 10: a.wl[3 * i + 1] = -0.5; e = CTD_LANE_BAD_MATERIAL; break;
        case 11: idx[i] = 7; e = CTD_LANE_BAD_MATERIAL; break;
        case 12: a.eta[i] = HUGE_VAL; e = CTD_LANE_BAD_MATERIAL; break;
        default: break;
        }
        expect[i] = e;
        nbad += e != CTD_OK;
    }
    assert_true(nbad > 0);
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, out, st, cl), CTD_LANE_BAD_DIRECTION);
    for (i = 0; i < NL; i++) {
        assert_int_equal(st[i], expect[i]);
        for (j = 0; j < 3; j++) {
            assert_true(isfinite(out[3 * i + j]));
            if (expect[i] != CTD_OK || i % 17 == 4)
                assert_true(out[3 * i + j] == 0.0);
            else
                assert_true(out[3 * i + j] == ref[3 * i + j]);
        }
        if (i % 17 == 4)
            assert_int_equal(cl[i], CTD_BRDF_HORIZON);
        if (expect[i] != CTD_OK)
            assert_int_equal(cl[i], 0);
    }
    ctd_brdf_plan_free(plan);
}

static void test_lanes_args(void **state)
{
    static soa a;
    double out[NL * 3];
    int st[NL];
    ctd_material m = base();
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_lanes L;
    (void)state;
    fill(&a, &m, 3);
    assert_ok(ctd_brdf_plan_create(&plan, &SET[0], &m, 3, WL, CTD_LOBE_ALL));
    L = make_lanes(&a, 0, 0);
    assert_int_equal(ctd_brdf_plan_eval_lanes(NULL, &L, out, st, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, NULL, out, st, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, NULL, st, NULL), CTD_E_INVAL);
    L.size = sizeof L - 1;
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL), CTD_E_INVAL);
    L = make_lanes(&a, 0, 0);
    L.dtype = 7;
    out[0] = 1.0;
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL), CTD_E_INVAL);
    assert_true(out[0] == 0.0 && st[0] == CTD_E_INVAL);
    L = make_lanes(&a, 0, 0);
    L.wo[2] = NULL;
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL), CTD_E_INVAL);
    L = make_lanes(&a, 0, 0);
    L.n = 0;
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL), CTD_OK);
    L = make_lanes(&a, 0, 0);
    L.materials = &m;
    L.n_materials = 1; /* one material per lane, but fewer than n */
    assert_int_equal(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL), CTD_E_INVAL);
    ctd_brdf_plan_free(plan);
    plan = NULL;
    /* CTD_PLAN_LANES beside the sampling tables: the lanes' values of a plan
     * without it; an unknown bit beside it is refused */
    {
        static double o2[NL * 3];
        ctd_brdf_plan *p2 = NULL;
        size_t i;
        assert_ok(ctd_brdf_plan_create(&plan, &SET[1], &m, 3, WL, CTD_LOBE_ALL));
        assert_ok(ctd_brdf_plan_create(&p2, &SET[1], &m, 3, WL,
                                       CTD_LOBE_ALL | CTD_PLAN_SAMPLING | CTD_PLAN_LANES));
        L = make_lanes(&a, V_TEXTURE | V_WL, 0);
        assert_ok(ctd_brdf_plan_eval_lanes(plan, &L, out, st, NULL));
        assert_ok(ctd_brdf_plan_eval_lanes(p2, &L, o2, st, NULL));
        for (i = 0; i < NL * 3; i++)
            assert_close(o2[i], out[i], 1e-300, 1e-12);
        ctd_brdf_plan_free(p2);
        p2 = NULL;
        assert_int_equal(ctd_brdf_plan_create(&p2, &SET[1], &m, 3, WL,
                                              CTD_LOBE_ALL | CTD_PLAN_LANES | 0x400u),
                         CTD_E_INVAL);
        assert_null(p2);
        ctd_brdf_plan_free(plan);
    }
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        SEEDED_TEST(test_lanes_match_single, reseed),
        SEEDED_TEST(test_lanes_material_index, reseed),
        SEEDED_TEST(test_lanes_bad, reseed),
        SEEDED_TEST(test_lanes_args, reseed),
    };
    (void)argc;
    lanes_dir_of(argv[0], BIN_DIR, sizeof BIN_DIR);
    test_filter_from_env();
    return cmocka_run_group_tests(tests, setup, teardown);
}
