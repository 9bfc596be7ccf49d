/*
 * test_cli_scene.c - the scene file parser and the parameter box a scene
 * needs (src/cli/scene.c): values, units and ranges; the box computed by
 * hand from PHYSICS.md (B = b/lambda, u = B cos theta_d in [0, max B]);
 * table selection (no renorm/conv without diffraction); and every error
 * reported with its line and field.
 */
#include "ctd_test.h"

#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"

static const char good[] =
    "# two metals and a plastic\n"
    "[scene]\n"
    "wavelengths = 645nm, 526 nm, 0.444um\n"
    "\n"
    "[material alu]\n"
    "beta = 0.10 .. 0.16   # textured\n"
    "p = 1.0\n"
    "sigma_s = 0.012\n"
    "b = 0.9 .. 1.4\n"
    "c = 2.2\n"
    "eta = 1.44, 0.96, 0.62\n"
    "k = 7.7 6.4 5.3\n"
    "[material cu]\n"
    "beta = 0.05\n"
    "p = 1.6\n"
    "sigma_s = 6nm\n"
    "b = 500nm\n"
    "c = 2.8\n"
    "eta = 0.27, 0.68, 1.22\n"
    "k = 3.61, 2.63, 2.29\n"
    "[material plastic]\n"
    "beta = 0.22\n"
    "p = 0.3\n"
    "sigma_s = 0\n"
    "eta = 1.5\n";

static void test_parse_values(void **state)
{
    ctdcli_scene sc;
    char err[256];
    (void)state;
    assert_int_equal(ctdcli_scene_parse(good, strlen(good), "good", &sc, err, sizeof err), 0);
    assert_int_equal(sc.n_wl, 3);
    assert_close(sc.wl[0], 0.645, 1e-15, 0.0);
    assert_close(sc.wl[1], 0.526, 1e-15, 0.0);
    assert_close(sc.wl[2], 0.444, 1e-15, 0.0);
    assert_int_equal(sc.n_mat, 3);
    assert_string_equal(sc.mat[0].name, "alu");
    assert_int_equal(sc.mat[0].line, 5);
    assert_close(sc.mat[0].beta[0], 0.10, 0.0, 0.0);
    assert_close(sc.mat[0].beta[1], 0.16, 0.0, 0.0);
    assert_close(sc.mat[0].b[1], 1.4, 0.0, 0.0);
    assert_int_equal(sc.mat[0].n_k, 3);
    assert_close(sc.mat[0].k[2], 5.3, 0.0, 0.0);
    assert_close(sc.mat[1].sigma_s[0], 0.006, 1e-15, 0.0);
    assert_close(sc.mat[1].b[0], 0.5, 1e-15, 0.0);
    assert_int_equal(sc.mat[2].n_eta, 1);
    assert_close(sc.mat[2].sigma_s[1], 0.0, 0.0, 0.0);
    ctdcli_scene_free(&sc);
}

static void test_ranges(void **state)
{
    ctdcli_scene sc;
    ctdcli_scene_ranges r;
    ctdcli_axis_opt ov[8];
    char err[256];
    size_t n;
    (void)state;
    assert_int_equal(ctdcli_scene_parse(good, strlen(good), "good", &sc, err, sizeof err), 0);
    assert_int_equal(ctdcli_scene_ranges_of(&sc, &r), 0);
    assert_true(r.need_g1 && r.need_renorm && r.need_conv);
    assert_int_equal(r.n_diffracting, 2);
    /* g1: p over all three materials; conv: only the diffracting two. */
    assert_close(r.g1_p[0], 0.3, 0.0, 0.0);
    assert_close(r.g1_p[1], 1.6, 0.0, 0.0);
    assert_close(r.conv_p[0], 1.0, 0.0, 0.0);
    assert_close(r.conv_p[1], 1.6, 0.0, 0.0);
    assert_close(r.conv_beta[0], 0.05, 0.0, 0.0);
    assert_close(r.conv_beta[1], 0.16, 0.0, 0.0);
    /* B = b / lambda: smallest b (0.5) at the longest lambda (0.645),
     * largest b (1.4) at the shortest (0.444). */
    assert_close(r.renorm_b[0], 0.5 / 0.645, 1e-15, 0.0);
    assert_close(r.renorm_b[1], 1.4 / 0.444, 1e-15, 0.0);
    assert_close(r.renorm_c[0], 2.2, 0.0, 0.0);
    assert_close(r.renorm_c[1], 2.8, 0.0, 0.0);
    assert_close(r.renorm_sin[0], 0.0, 0.0, 0.0);
    assert_close(r.renorm_sin[1], 1.0, 0.0, 0.0);
    /* u = B cos theta_d: 0 at grazing incidence up to max B at normal. */
    assert_close(r.conv_u[0], 0.0, 0.0, 0.0);
    assert_close(r.conv_u[1], 1.4 / 0.444, 1e-15, 0.0);

    n = ctdcli_scene_overrides(&r, "conv", ov, 8);
    assert_int_equal(n, 4);
    assert_string_equal(ov[1].name, "beta");
    assert_string_equal(ov[1].table, "conv");
    assert_int_equal(ov[1].n, 0);
    assert_int_equal(ov[1].warp, -1);
    n = ctdcli_scene_overrides(&r, "renorm", ov, 8);
    assert_int_equal(n, 3);
    assert_string_equal(ov[0].name, "sin_theta");
    n = ctdcli_scene_overrides(&r, "g1", ov, 8);
    assert_int_equal(n, 1);
    assert_string_equal(ov[0].name, "p");
    assert_int_equal(ctdcli_scene_overrides(&r, "nope", ov, 8), 0);
    ctdcli_scene_free(&sc);
}

static void test_no_diffraction(void **state)
{
    static const char text[] = "[material a]\nbeta = 0.2\np = 2\nsigma_s = 0\nalbedo = 0.5\n"
                               "[material b]\nbeta = 0.3\np = 2\nsigma_s = 0\neta = 1.5\n";
    ctdcli_scene sc;
    ctdcli_scene_ranges r;
    ctdcli_axis_opt ov[8];
    char err[256];
    (void)state;
    /* No wavelengths are needed when nothing diffracts and nothing is spectral. */
    assert_int_equal(ctdcli_scene_parse(text, strlen(text), "nd", &sc, err, sizeof err), 0);
    assert_int_equal(ctdcli_scene_ranges_of(&sc, &r), 0);
    assert_true(r.need_g1);
    assert_false(r.need_renorm);
    assert_false(r.need_conv);
    assert_int_equal(ctdcli_scene_overrides(&r, "renorm", ov, 8), 0);
    assert_int_equal(ctdcli_scene_overrides(&r, "conv", ov, 8), 0);
    /* A single p gives a single node. */
    assert_int_equal(ctdcli_scene_overrides(&r, "g1", ov, 8), 1);
    assert_close(ov[0].lo, 2.0, 0.0, 0.0);
    assert_close(ov[0].hi, 2.0, 0.0, 0.0);
    assert_int_equal(ov[0].n, 1);
    ctdcli_scene_free(&sc);
}

/* Each bad text must fail with "name:LINE: field 'FIELD'" in the message. */
static void expect_error(const char *text, int line, const char *field)
{
    ctdcli_scene sc;
    char err[512], want[64];
    int rc = ctdcli_scene_parse(text, strlen(text), "bad.scene", &sc, err, sizeof err);
    if (rc == 0) {
        print_error("accepted: %s\n", text);
        ctdcli_scene_free(&sc);
        fail();
    }
    assert_int_equal(sc.n_mat, 0);
    snprintf(want, sizeof want, "bad.scene:%d:", line);
    if (strncmp(err, want, strlen(want)) != 0) {
        print_error("want prefix '%s', got '%s'\n", want, err);
        fail();
    }
    if (field != NULL) {
        snprintf(want, sizeof want, "field '%s'", field);
        if (strstr(err, want) == NULL) {
            print_error("want '%s' in '%s'\n", want, err);
            fail();
        }
    }
}

#define MAT "[material m]\nbeta = 0.1\np = 1\n"

static void test_errors(void **state)
{
    (void)state;
    expect_error("", 1, NULL);                                   /* no material */
    expect_error("beta = 1\n", 1, "beta");                      /* outside a section */
    expect_error("[scene]\nwavelength = 0.5\n", 2, "wavelength");
    expect_error("[scene]\nwavelengths = 5000\n" MAT "sigma_s=0\neta=1.5\n", 2, "wavelengths");
    expect_error("[scene]\nwavelengths = 0.5\nwavelengths = 0.6\n", 3, "wavelengths");
    expect_error("[scene\n", 1, NULL);
    expect_error("[materia x]\n", 1, NULL);
    expect_error("[material]\n", 1, NULL);
    expect_error("[material a b]\n", 1, "name");
    expect_error(MAT "sigma_s = 0\neta = 1.5\n[material m]\n", 6, "name");
    expect_error(MAT "sigma_s = 0\neta = 1.5\nroughness = 3\n", 6, "roughness");
    expect_error(MAT "beta = 0.2\n", 4, "beta");                 /* twice */
    expect_error("[material m]\nbeta = 0\n", 2, "beta");
    expect_error("[material m]\nbeta = -0.1\n", 2, "beta");
    expect_error("[material m]\nbeta = 0.3 .. 0.2\n", 2, "beta");
    expect_error("[material m]\nbeta = abc\n", 2, "beta");
    expect_error("[material m]\nbeta = 0.1nm\n", 2, "beta");     /* no unit allowed */
    expect_error("[material m]\np = 7\n", 2, "p");
    expect_error("[material m]\np = 0.01 .. 1\n", 2, "p");
    expect_error(MAT "sigma_s = -1\n", 4, "sigma_s");
    expect_error(MAT "sigma_s = 0\nb = 0\n", 5, "b");
    expect_error(MAT "sigma_s = 0\nc = 1\n", 5, "c");
    expect_error(MAT "sigma_s = 0\neta = 0\n", 5, "eta");
    expect_error(MAT "sigma_s = 0\neta = 1.5\nk = -1\n", 6, "k");
    expect_error(MAT "sigma_s = 0\nalbedo = 1.5\n", 5, "albedo");
    expect_error(MAT "sigma_s = 0\n", 1, "eta");                 /* reported at the header */
    expect_error("[material m]\nbeta = 0.1\nsigma_s = 0\neta = 1.5\n", 1, "p");
    expect_error(MAT "sigma_s = 0.01\nc = 2\neta = 1.5\n", 1, "b");
    expect_error(MAT "sigma_s = 0.01\nb = 1\neta = 1.5\n", 1, "c");
    expect_error(MAT "sigma_s = 0\neta = 1.5\nalbedo = 0.5\n", 6, "albedo");
    expect_error(MAT "sigma_s = 0\nk = 1\nalbedo = 0.5\n", 6, "albedo");
    /* Diffraction needs wavelengths. */
    expect_error(MAT "sigma_s = 0.01\nb = 1\nc = 2\neta = 1.5\n", 1, "wavelengths");
    /* Spectral lists must match the wavelength count. */
    expect_error("[scene]\nwavelengths = 0.6 0.5 0.4\n" MAT "sigma_s = 0\neta = 1.5, 1.4\n", 7,
                 "eta");
    expect_error("key without equals\n", 1, NULL);
    expect_error("[material m]\n = 3\n", 2, NULL);
    expect_error("[material m]\nbeta =\n", 2, "beta");
}

/* Mutated scene texts (fixed-seed byte flips, truncations, insertions)
 * must either parse or fail with a "bad.scene:LINE:" message; never crash
 * or leak (run under make asan). */
static void test_mutations(void **state)
{
    uint64_t seed = 0x5EED5CE7Eull;
    char buf[sizeof good + 64];
    int k;
    (void)state;
    for (k = 0; k < 3000; k++) {
        ctdcli_scene sc;
        char err[512];
        size_t len = sizeof good - 1, i, nmut;
        memcpy(buf, good, len);
        seed = seed * 6364136223846793005ull + 1442695040888963407ull;
        nmut = 1 + (size_t)(seed >> 60);
        for (i = 0; i < nmut; i++) {
            size_t pos;
            seed = seed * 6364136223846793005ull + 1442695040888963407ull;
            pos = (size_t)(seed >> 33) % len;
            switch ((seed >> 20) % 4) {
            case 0: buf[pos] = (char)(seed >> 8); break;           /* any byte, NUL too */
            case 1: len = pos; break;                               /* truncate */
            case 2: buf[pos] = "=.,[]#\n 0e-"[(seed >> 12) % 12]; break;
            default: buf[pos] = '\n'; break;
            }
            if (len == 0)
                break;
        }
        if (ctdcli_scene_parse(buf, len, "bad.scene", &sc, err, sizeof err) == 0) {
            assert_true(sc.n_mat > 0);
            ctdcli_scene_free(&sc);
        } else {
            assert_int_equal(sc.n_mat, 0);
            assert_true(strncmp(err, "bad.scene:", 10) == 0);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_values),
        cmocka_unit_test(test_ranges),
        cmocka_unit_test(test_no_diffraction),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_mutations),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
