/*
 * test_sample_lanes.c - per-lane density and sampling on a sampling plan
 * (ctd_brdf_plan_eval_pdf_lanes, ctd_brdf_plan_sample_lanes,
 * src/runtime/sample.c): values against ctd_brdf_plan_eval_lanes,
 * ctd_brdf_plan_pdf and ctd_brdf_plan_sample, lane by lane, for float32
 * and float64 component arrays; inactive lanes left untouched; lanes with
 * their own beta and albedo sampled from the plan's proposal and weighted
 * by their own rho; bad lanes and bad arguments.  Plans with eta and k
 * per wavelength, whose rho the lanes routines take on the straight-line
 * path with the Fresnel factor split off (ctd__brdf_plan_eval_units), against
 * ctd_brdf_plan_eval_lanes and ctd_brdf_plan_sample (the general path) to
 * rounding.
 */
#include "ctd_test.h"
#include "fixtures/lanes_tables.h"
#include "runtime/brdf_impl.h" /* ctd__brdf_plan_split_fresnel */

#include <stdlib.h>
#include <string.h>

#define NL 300
#define NW 3

static const double WL[NW] = {0.645, 0.526, 0.444};
static ctd_file *FILE_SET; /* the linear set of fixtures/lanes_tables.h */
static ctd_brdf_tables SET;
static char BIN_DIR[1024] = ".";

/* Every test starts from a seed of its own name (test_seed), so that its
 * points do not depend on the tests before it. */
static uint64_t rng_state;
static int reseed(void **state)
{
    rng_state = test_seed(0x2545F4914F6CDD1Dull, (const char *)*state);
    return 0;
}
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
    return lanes_tables_load(BIN_DIR, 1, &SET, &FILE_SET) == CTD_OK ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    ctd_file_free(FILE_SET);
    return 0;
}

static ctd_material plastic(void)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = 0.2;
    m.p = 1.5;
    m.sigma_s = 0.02;
    m.b = 1.5;
    m.c = 2.5;
    m.eta = 1.5;
    m.albedo = 0.5;
    return m;
}

/* A nickel-like metal: eta and k per wavelength, with diffraction. */
static const double ETA_WL[NW] = {1.98, 1.76, 1.66}, K_WL[NW] = {3.74, 3.29, 2.87};
static ctd_material metal(void)
{
    ctd_material m = plastic();
    m.beta = 0.15;
    m.sigma_s = 0.03;
    m.eta = 1.0;
    m.eta_wl = ETA_WL;
    m.k_wl = K_WL;
    m.albedo = 0.0;
    return m;
}

/* A dielectric with eta per wavelength and a diffuse base (the split path's
 * diffuse term, with each wavelength's transmissions). */
static const double ETA_D[NW] = {1.45, 1.5, 1.56};
static ctd_material dielectric(void)
{
    ctd_material m = plastic();
    m.eta_wl = ETA_D;
    m.albedo = 0.6;
    return m;
}

/* The materials of the plan-material tests: (material, whether its rho takes
 * the split path). */
#define NMAT 3
static ctd_material material_of(int k)
{
    return k == 0 ? plastic() : k == 1 ? metal() : dielectric();
}

/* The relative tolerance of rho by other algebra (the straight-line path
 * against the general one): 1e-12 plus the conditioning of the specular
 * tail e^-y, y = (tan^2 theta_h / beta^2)^p, as in test_brdf_plan.c; 1e-14
 * for the same algorithm. */
static double rho_tol(const ctd_material *m, int split, const double *a, const double *b)
{
    double la, lb, h[3], y;
    int k;
    if (!split)
        return 1e-14;
    la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    for (k = 0; k < 3; k++)
        h[k] = a[k] / la + b[k] / lb;
    y = h[2] > 0.0 ? pow((h[0] * h[0] + h[1] * h[1]) / (h[2] * h[2]) / (m->beta * m->beta),
                         m->p)
                   : 0.0;
    return 1e-12 + 1e-14 * (y < 746.0 ? y : 746.0);
}

/* Directions (some grazing), uniform numbers, as doubles and floats. */
typedef struct soa {
    double wi[3][NL], wo[3][NL], u[3][NL];
    float fwi[3][NL], fwo[3][NL], fu[3][NL];
} soa;

static void fill(soa *s)
{
    int i, d;
    for (i = 0; i < NL; i++) {
        double a[3], b[3], na = 0.0, nb = 0.0;
        for (d = 0; d < 3; d++) {
            a[d] = rnd() * 2.0 - 1.0;
            b[d] = rnd() * 2.0 - 1.0;
        }
        a[2] = i % 7 == 0 ? 1e-3 * rnd() : 0.05 + rnd();
        b[2] = i % 11 == 0 ? -0.2 : rnd();
        for (d = 0; d < 3; d++) {
            na += a[d] * a[d];
            nb += b[d] * b[d];
        }
        for (d = 0; d < 3; d++) {
            /* float-exact values: the float32 lanes read the same numbers */
            s->fwi[d][i] = (float)(a[d] / sqrt(na));
            s->fwo[d][i] = (float)(b[d] / sqrt(nb));
            s->fu[d][i] = (float)rnd();
            s->wi[d][i] = s->fwi[d][i];
            s->wo[d][i] = s->fwo[d][i];
            s->u[d][i] = s->fu[d][i];
        }
    }
}

static void lanes_of(ctd_brdf_lanes *L, soa *s, int f32)
{
    int d;
    memset(L, 0, sizeof *L);
    L->size = sizeof *L;
    L->n = NL;
    L->dtype = f32 ? CTD_F32 : CTD_F64;
    for (d = 0; d < 3; d++) {
        L->wi[d] = f32 ? (const void *)s->fwi[d] : (const void *)s->wi[d];
        L->wo[d] = f32 ? (const void *)s->fwo[d] : (const void *)s->wo[d];
    }
}

static ctd_brdf_plan *sampling_plan(const ctd_material *m)
{
    ctd_brdf_plan *pl = NULL;
    assert_ok(ctd_brdf_plan_create(&pl, &SET, m, NW, WL, CTD_LOBE_ALL | CTD_PLAN_SAMPLING));
    return pl;
}

/* eval_pdf_lanes = eval_lanes and ctd_brdf_plan_pdf lane by lane (rho to
 * rounding on the split path); inactive lanes keep what their outputs
 * held; a lane without a direction is CTD_LANE_BAD_DIRECTION, zeros. */
static void test_eval_pdf_lanes(void **state)
{
    static soa s;
    static double out[NL * NW], ref[NL * NW], pdf[NL];
    static unsigned char act[NL];
    int st[NL], f32, i, j, k;
    (void)state;
    fill(&s);
    s.wi[1][9] = s.fwi[1][9] = NAN;
    for (i = 0; i < NL; i++)
        act[i] = (unsigned char)(i % 5 != 3 && !(i >= 64 && i < 128 && i % 2));
    for (k = 0; k < NMAT; k++) {
        ctd_material m = material_of(k);
        ctd_brdf_plan *pl = sampling_plan(&m);
        int split = ctd__brdf_plan_split_fresnel(pl);
        assert_int_equal(split, k == 1 || k == 2);
        for (f32 = 0; f32 < 2; f32++) {
            ctd_brdf_lanes L;
            int masked, rst[NL];
            lanes_of(&L, &s, f32);
            assert_int_equal(ctd_brdf_plan_eval_lanes(pl, &L, ref, rst, NULL),
                             CTD_LANE_BAD_DIRECTION);
            for (masked = 0; masked < 2; masked++) {
                int nz = 0;
                for (i = 0; i < NL; i++) {
                    pdf[i] = -7.0;
                    st[i] = 99;
                    for (j = 0; j < NW; j++)
                        out[i * NW + j] = -7.0;
                }
                assert_int_equal(
                    ctd_brdf_plan_eval_pdf_lanes(pl, &L, masked ? act : NULL, out, pdf, st),
                    masked && !act[9] ? CTD_OK : CTD_LANE_BAD_DIRECTION);
                for (i = 0; i < NL; i++) {
                    double a[3] = {s.wi[0][i], s.wi[1][i], s.wi[2][i]};
                    double b[3] = {s.wo[0][i], s.wo[1][i], s.wo[2][i]}, p, tol;
                    if (masked && !act[i]) {
                        assert_true(pdf[i] == -7.0 && st[i] == 99 && out[i * NW] == -7.0);
                        continue;
                    }
                    assert_int_equal(st[i], rst[i]);
                    if (i == 9) {
                        assert_int_equal(st[i], CTD_LANE_BAD_DIRECTION);
                        assert_true(pdf[i] == 0.0);
                        for (j = 0; j < NW; j++)
                            assert_true(out[i * NW + j] == 0.0);
                        continue;
                    }
                    assert_int_equal(st[i], CTD_OK);
                    assert_int_equal(ctd_brdf_plan_pdf(pl, a, b, &p),
                                     b[2] > 0.0 ? CTD_OK : CTD_E_DOMAIN);
                    assert_close(pdf[i], p, 0.0, 1e-14);
                    nz += p > 0.0;
                    tol = rho_tol(&m, split, a, b);
                    for (j = 0; j < NW; j++)
                        assert_close(out[i * NW + j], ref[i * NW + j], 1e-300, tol);
                }
                assert_true(nz > NL / 2);
            }
        }
        ctd_brdf_plan_free(pl);
    }
}

/* sample_lanes on the plan's own material = ctd_brdf_plan_sample (the
 * weight to rounding on the split path). */
static void test_sample_lanes_plan(void **state)
{
    static soa s;
    static double wo[3][NL], w[NL * NW], pdf[NL], wo0[3][NL], pdf0[NL];
    static float fwo[3][NL];
    unsigned lobe[NL], lobe0[NL];
    int st[NL], f32, i, j, d, k;
    (void)state;
    fill(&s);
    for (k = 0; k < NMAT; k++) {
        ctd_material m = material_of(k);
        ctd_brdf_plan *pl = sampling_plan(&m);
        int split = ctd__brdf_plan_split_fresnel(pl), drawn = 0;
        for (f32 = 0; f32 < 2; f32++) {
            ctd_brdf_lanes L;
            const void *u[3];
            void *o[3];
            lanes_of(&L, &s, f32);
            L.wo[0] = L.wo[1] = L.wo[2] = NULL; /* not read */
            for (d = 0; d < 3; d++) {
                u[d] = f32 ? (const void *)s.fu[d] : (const void *)s.u[d];
                o[d] = f32 ? (void *)fwo[d] : (void *)wo[d];
            }
            /* without weights: the same draws, densities and lobes */
            assert_ok(ctd_brdf_plan_sample_lanes(pl, &L, NULL, u, o, pdf, NULL, lobe, st));
            for (i = 0; i < NL; i++) {
                pdf0[i] = pdf[i];
                lobe0[i] = lobe[i];
                for (d = 0; d < 3; d++)
                    wo0[d][i] = f32 ? (double)fwo[d][i] : wo[d][i];
            }
            assert_ok(ctd_brdf_plan_sample_lanes(pl, &L, NULL, u, o, pdf, w, lobe, st));
            for (i = 0; i < NL; i++) {
                assert_true(pdf0[i] == pdf[i] && lobe0[i] == lobe[i]);
                for (d = 0; d < 3; d++)
                    assert_true(wo0[d][i] == (f32 ? (double)fwo[d][i] : wo[d][i]));
            }
            for (i = 0; i < NL; i++) {
                double a[3] = {s.wi[0][i], s.wi[1][i], s.wi[2][i]};
                double uu[3] = {s.u[0][i], s.u[1][i], s.u[2][i]}, rw[3], rp, rwt[NW], tol;
                unsigned rl;
                assert_int_equal(st[i], CTD_OK);
                assert_ok(ctd_brdf_plan_sample(pl, a, uu, rw, &rp, rwt, &rl));
                assert_close(pdf[i], rp, 0.0, 1e-13);
                assert_int_equal(lobe[i], rl);
                for (d = 0; d < 3; d++)
                    assert_close(f32 ? (double)fwo[d][i] : wo[d][i], rw[d], f32 ? 1e-7 : 1e-15,
                                 0.0);
                tol = rho_tol(&m, split, a, rw);
                for (j = 0; j < NW; j++)
                    assert_close(w[i * NW + j], rwt[j], 1e-300, tol > 1e-13 ? tol : 1e-13);
                drawn += rp > 0.0;
            }
        }
        assert_true(drawn > NL);
        ctd_brdf_plan_free(pl);
    }
}

/* Lanes with their own beta and albedo: drawn from the plan's proposal
 * (its pdf at wo), weighted by the lane's rho; a NaN wi, a u of 1 and a
 * bad beta give zeros and their status. */
static void test_sample_lanes_textured(void **state)
{
    static soa s;
    ctd_material m = plastic();
    ctd_brdf_plan *pl = sampling_plan(&m);
    static double wo[3][NL], w[NL * NW], pdf[NL], beta[NL], alb[NL], rho[NL * NW];
    static double pdf2[NL];
    unsigned lobe[NL];
    int st[NL], i, j, d, drawn = 0;
    ctd_brdf_lanes L, E;
    const void *u[3];
    void *o[3];
    (void)state;
    fill(&s);
    for (i = 0; i < NL; i++) {
        beta[i] = 0.1 + 0.3 * rnd();
        alb[i] = rnd();
    }
    beta[5] = -1.0;
    s.wi[0][6] = NAN;
    s.u[1][7] = 1.0;
    lanes_of(&L, &s, 0);
    L.beta = beta;
    L.albedo = alb;
    for (d = 0; d < 3; d++) {
        u[d] = s.u[d];
        o[d] = wo[d];
    }
    /* without weights the lanes' statuses are the same */
    assert_int_equal(ctd_brdf_plan_sample_lanes(pl, &L, NULL, u, o, pdf, NULL, lobe, st),
                     CTD_LANE_BAD_MATERIAL);
    assert_int_equal(st[5], CTD_LANE_BAD_MATERIAL);
    assert_int_equal(st[6], CTD_LANE_BAD_DIRECTION);
    assert_int_equal(ctd_brdf_plan_sample_lanes(pl, &L, NULL, u, o, pdf, w, lobe, st),
                     CTD_LANE_BAD_MATERIAL);
    assert_int_equal(st[5], CTD_LANE_BAD_MATERIAL);
    assert_int_equal(st[6], CTD_LANE_BAD_DIRECTION);
    assert_int_equal(st[7], CTD_LANE_BAD_DIRECTION);
    for (i = 5; i < 8; i++) {
        assert_true(pdf[i] == 0.0 && wo[2][i] == 0.0 && lobe[i] == 0);
        for (j = 0; j < NW; j++)
            assert_true(w[i * NW + j] == 0.0);
    }
    /* rho of each lane at its drawn wo, and the plan's pdf there */
    E = L;
    for (d = 0; d < 3; d++)
        E.wo[d] = wo[d];
    for (i = 0; i < NL; i++)
        if (!(pdf[i] > 0.0))
            wo[2][i] = 1.0; /* evaluated, not compared */
    ctd_brdf_plan_eval_pdf_lanes(pl, &E, NULL, rho, pdf2, NULL);
    for (i = 0; i < NL; i++) {
        if (i >= 5 && i < 8)
            continue;
        assert_int_equal(st[i], CTD_OK);
        if (!(pdf[i] > 0.0))
            continue;
        drawn++;
        assert_close(pdf[i], pdf2[i], 0.0, 1e-12);
        for (j = 0; j < NW; j++)
            assert_close(w[i * NW + j] * pdf[i], rho[i * NW + j] * wo[2][i], 1e-300, 1e-12);
    }
    assert_true(drawn > NL / 2);
    /* the lanes' own albedo shows: a lane's weight differs from the plan's */
    {
        double a[3] = {s.wi[0][0], s.wi[1][0], s.wi[2][0]};
        double b[3] = {wo[0][0], wo[1][0], wo[2][0]}, r[NW];
        assert_ok(ctd_brdf_plan_eval(pl, a, b, r, NULL));
        assert_true(fabs(r[0] * b[2] - w[0] * pdf[0]) > 1e-6 * r[0]);
    }
    ctd_brdf_plan_free(pl);
}

static void test_lanes_args(void **state)
{
    static soa s;
    ctd_material m = plastic();
    ctd_brdf_plan *pl = sampling_plan(&m), *ev = NULL;
    static double out[NL * NW], pdf[NL], wo[3][NL];
    int st[NL];
    ctd_brdf_lanes L;
    const void *u[3];
    void *o[3];
    int d;
    (void)state;
    fill(&s);
    assert_ok(ctd_brdf_plan_create(&ev, &SET, &m, NW, WL, CTD_LOBE_ALL));
    lanes_of(&L, &s, 0);
    for (d = 0; d < 3; d++) {
        u[d] = s.u[d];
        o[d] = wo[d];
    }
    out[0] = pdf[0] = 5.0;
    st[0] = 0;
    assert_int_equal(ctd_brdf_plan_eval_pdf_lanes(ev, &L, NULL, out, pdf, st), CTD_E_INVAL);
    assert_true(out[0] == 0.0 && pdf[0] == 0.0 && st[0] == CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_eval_pdf_lanes(NULL, &L, NULL, out, pdf, st), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_eval_pdf_lanes(pl, NULL, NULL, out, pdf, st), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_eval_pdf_lanes(pl, &L, NULL, NULL, pdf, st), CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_sample_lanes(pl, &L, NULL, NULL, o, pdf, out, NULL, st),
                     CTD_E_INVAL);
    assert_int_equal(ctd_brdf_plan_sample_lanes(ev, &L, NULL, u, o, pdf, out, NULL, st),
                     CTD_E_INVAL);
    L.dtype = 7;
    assert_int_equal(ctd_brdf_plan_sample_lanes(pl, &L, NULL, u, o, pdf, out, NULL, st),
                     CTD_E_INVAL);
    L.dtype = CTD_F64;
    L.size = 1;
    assert_int_equal(ctd_brdf_plan_eval_pdf_lanes(pl, &L, NULL, out, pdf, st), CTD_E_INVAL);
    L.size = sizeof L;
    L.wo[1] = NULL;
    assert_int_equal(ctd_brdf_plan_eval_pdf_lanes(pl, &L, NULL, out, pdf, st), CTD_E_INVAL);
    /* no lanes: nothing to do */
    L.n = 0;
    assert_ok(ctd_brdf_plan_sample_lanes(pl, &L, NULL, u, o, pdf, out, NULL, st));
    ctd_brdf_plan_free(pl);
    ctd_brdf_plan_free(ev);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        SEEDED_TEST(test_eval_pdf_lanes, reseed),
        SEEDED_TEST(test_sample_lanes_plan, reseed),
        SEEDED_TEST(test_sample_lanes_textured, reseed),
        SEEDED_TEST(test_lanes_args, reseed),
    };
    (void)argc;
    lanes_dir_of(argv[0], BIN_DIR, sizeof BIN_DIR);
    test_filter_from_env();
    return cmocka_run_group_tests(tests, setup, teardown);
}
