/*
 * test_format.c - tests of the file format core (src/runtime/format.c): round trips
 * of several f32/f64 tables in one file, deterministic and byte-identical
 * re-encoding, atomic writes, caller limits, every hostile file of
 * tests/hostile (MANIFEST.tsv: file, expected code, what it breaks) and the
 * golden files of tests/golden with their documented contents.
 *
 * Data files are found under $CTD_TEST_DIR (default "tests", i.e. the tests
 * run from the repository root as `make test` does).
 */
#include "ctd_test.h"
#include "runtime/table_impl.h" /* ctd__crc32 */

#include <dirent.h>
#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- helpers ------------------------------------------------------------ */

static const char *test_dir(void)
{
    const char *d = getenv("CTD_TEST_DIR");
    return d && *d ? d : "tests";
}

static unsigned char *slurp(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    unsigned char *buf;
    long n;
    if (fp == NULL)
        return NULL;
    fseek(fp, 0, SEEK_END);
    n = ftell(fp);
    fseek(fp, 0, SEEK_SET);
    buf = malloc(n > 0 ? (size_t)n : 1);
    if (buf != NULL && n > 0 && fread(buf, 1, (size_t)n, fp) != (size_t)n) {
        free(buf);
        buf = NULL;
    }
    fclose(fp);
    *len = (size_t)(n > 0 ? n : 0);
    return buf;
}

/* CRC-32 of zlib, bit by bit (independent of format.c's table version). */
static uint32_t crc32_bits(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        for (k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static uint64_t get64(const unsigned char *p)
{
    uint64_t v = 0;
    int i;
    for (i = 7; i >= 0; i--)
        v = (v << 8) | p[i];
    return v;
}

static void put32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

static void put64(unsigned char *p, uint64_t v)
{
    put32(p, (uint32_t)v);
    put32(p + 4, (uint32_t)(v >> 32));
}

/* Recomputes every CRC of an encoded file (spec sections 3 and 4). */
static void fix_crcs(unsigned char *b)
{
    uint32_t count = (uint32_t)b[24] | (uint32_t)b[25] << 8 | (uint32_t)b[26] << 16 |
                     (uint32_t)b[27] << 24;
    uint32_t i;
    for (i = 0; i < count; i++) {
        unsigned char *e = b + 64 + 48 * i;
        put32(e + 32, crc32_bits(b + get64(e), (size_t)get64(e + 8)));
        put32(e + 36, crc32_bits(b + get64(e + 16), (size_t)get64(e + 24)));
    }
    put32(b + 44, crc32_bits(b + 64, 48 * (size_t)count));
    put32(b + 60, crc32_bits(b, 60));
}

static uint64_t rng = 12345;
static double urand(void)
{
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

/* A file of three tables: rank 4 f32 with a relative axis and an inner
 * clamp, rank 2 f64 with a +inf node, rank 1 f64 with one node. */
static ctd_file *make_file(void)
{
    static const double p[] = {0.1, 0.5, 1.0, 5.0};
    static const double br[] = {0.0, 0.5, 1.0};
    static const double c[] = {1.01, 2.0, 11.0};
    static const double u[] = {0.0, 0.1, 1.0, 10.0, 100.0};
    static const double kx[] = {0.1, 1.0, 5.0}, ky[] = {0.9, 0.4, 0.05};
    static const double one[] = {3.0};
    static const char *const ch2[] = {"scale", "uprime"};
    static const char *const ch1[] = {"g1"};
    static const char *const chx[] = {"x"};
    double t_nodes[] = {0.0, 0.01, 0.3, 2.0, 0.0};
    ctd_axis ax[4] = {{0}};
    ctd_table *t;
    ctd_file *f = ctd_file_new();
    size_t i;
    t_nodes[4] = INFINITY;
    if (f == NULL)
        return NULL;
    ax[0] = axis_of("p", CTD_WARP_LOG, 0.0, 4, p);
    ax[1] = axis_of("beta_rel", CTD_WARP_POW, 0.5, 3, br);
    ax[1].rel_axis = 0;
    ax[1].rel_n = 3;
    ax[1].rel_x = kx;
    ax[1].rel_y = ky;
    ax[2] = axis_of("c", CTD_WARP_RECIPROCAL, 1.0, 3, c);
    ax[3] = axis_of("u", CTD_WARP_LOG, 1.0, 5, u);
    ax[3].unit = "um";
    ax[3].clamp_lo = 0.05;
    ax[3].clamp_hi = 50.0;
    if (ctd_table_create(&t, "conv", CTD_F32, 4, ax, 2, ch2) != CTD_OK ||
        ctd_table_set_encoding(t, 1, CTD_ENC_LOG) != CTD_OK)
        return NULL;
    for (i = 0; i < ctd_table_value_count(t); i++)
        ctd_table_values(t)[i] = 10.0 * urand() - 5.0; /* not float-representable */
    ctd_table_meta_set(t, "method", "exact");
    ctd_table_meta_set(t, "error.max_abs.scale", "1.5e-06");
    ctd_table_meta_set(t, "command", "ctdgen conv --range default");
    if (ctd_file_add(f, t) != CTD_OK)
        return NULL;
    ax[0] = axis_of("p", CTD_WARP_LINEAR, 0.0, 4, p);
    ax[1] = axis_of("t", CTD_WARP_EXPINVPOW, 20.0, 5, t_nodes);
    if (ctd_table_create(&t, "g1", CTD_F64, 2, ax, 1, ch1) != CTD_OK ||
        ctd_table_set_encoding(t, 0, CTD_ENC_LOG1M) != CTD_OK)
        return NULL;
    for (i = 0; i < ctd_table_value_count(t); i++)
        ctd_table_values(t)[i] = urand();
    ctd_table_meta_set(t, "writer", "test_format");
    if (ctd_file_add(f, t) != CTD_OK)
        return NULL;
    ax[0] = axis_of("s", CTD_WARP_LINEAR, 0.0, 1, one);
    if (ctd_table_create(&t, "tiny", CTD_F64, 1, ax, 1, chx) != CTD_OK)
        return NULL;
    ctd_table_values(t)[0] = -1e-300;
    if (ctd_file_add(f, t) != CTD_OK)
        return NULL;
    return f;
}

/* Asserts that two tables are equal in every field; values of an f32
 * table a (in memory, doubles) compare to b after rounding to float. */
static void assert_same_table(const ctd_table *a, const ctd_table *b)
{
    int d, c;
    size_t i;
    assert_string_equal(ctd_table_id(a), ctd_table_id(b));
    assert_int_equal(ctd_table_dtype(a), ctd_table_dtype(b));
    assert_int_equal(ctd_table_rank(a), ctd_table_rank(b));
    assert_int_equal(ctd_table_nchannels(a), ctd_table_nchannels(b));
    for (c = 0; c < ctd_table_nchannels(a); c++) {
        assert_string_equal(ctd_table_channel(a, c), ctd_table_channel(b, c));
        assert_int_equal(ctd_table_encoding(a, c), ctd_table_encoding(b, c));
    }
    for (d = 0; d < ctd_table_rank(a); d++) {
        ctd_axis x = {0}, y = {0};
        assert_ok(ctd_table_axis(a, d, &x));
        assert_ok(ctd_table_axis(b, d, &y));
        assert_string_equal(x.name, y.name);
        assert_string_equal(x.unit, y.unit);
        assert_int_equal(x.warp, y.warp);
        assert_memory_equal(&x.warp_a, &y.warp_a, sizeof(double));
        assert_int_equal(x.n, y.n);
        assert_memory_equal(x.nodes, y.nodes, x.n * sizeof(double));
        assert_memory_equal(&x.clamp_lo, &y.clamp_lo, sizeof(double));
        assert_memory_equal(&x.clamp_hi, &y.clamp_hi, sizeof(double));
        assert_int_equal(x.rel_axis, y.rel_axis);
        assert_int_equal(x.interp, y.interp);
        assert_int_equal(x.rel_n, y.rel_n);
        if (x.rel_n) {
            assert_memory_equal(x.rel_x, y.rel_x, x.rel_n * sizeof(double));
            assert_memory_equal(x.rel_y, y.rel_y, x.rel_n * sizeof(double));
        }
    }
    assert_int_equal(ctd_table_value_count(a), ctd_table_value_count(b));
    for (i = 0; i < ctd_table_value_count(a); i++) {
        double va = tval(a, i), vb = tval(b, i);
        if (ctd_table_dtype(a) == CTD_F32)
            va = (double)(float)va;
        assert_memory_equal(&va, &vb, sizeof va);
    }
    assert_int_equal(ctd_table_meta_count(a), ctd_table_meta_count(b));
    for (i = 0; i < ctd_table_meta_count(a); i++) {
        const char *ka, *kb, *xa, *xb;
        assert_ok(ctd_table_meta_at(a, i, &ka, &xa));
        assert_ok(ctd_table_meta_at(b, i, &kb, &xb));
        assert_string_equal(ka, kb);
        assert_string_equal(xa, xb);
    }
}

/* ---- round trips ------------------------------------------------------------ */

static void test_round_trip(void **state)
{
    ctd_file *f = make_file(), *g = ctd_file_new(), *h = ctd_file_new();
    void *b1, *b2, *b3;
    size_t n1, n2, n3, i;
    (void)state;
    assert_non_null(f);
    assert_ok(ctd_file_encode(f, &b1, &n1));
    assert_ok(ctd_file_encode(f, &b2, &n2)); /* deterministic */
    assert_int_equal(n1, n2);
    assert_memory_equal(b1, b2, n1);
    assert_int_equal(n1 % 64, 8); /* ends right after the 1-value f64 payload: no padding */
    assert_ok(ctd_file_read_mem(g, b1, n1));
    assert_string_equal(ctd_file_detail(g), "");
    assert_int_equal(ctd_file_count(g), 3);
    for (i = 0; i < 3; i++)
        assert_same_table(ctd_file_at(f, i), ctd_file_at(g, i));
    assert_null(ctd_file_at(g, 3));
    assert_ptr_equal(ctd_file_get(g, "g1"), ctd_file_at(g, 1));
    assert_null(ctd_file_get(g, "renorm"));
    /* Re-encoding what was read gives the same bytes. */
    assert_ok(ctd_file_encode(g, &b3, &n3));
    assert_int_equal(n3, n1);
    assert_memory_equal(b3, b1, n1);
    /* And lookups agree (the f32 table through its rounded values). */
    {
        double x[4] = {0.7, 0.2, 3.0, 4.0}, o1[2], o2[2];
        unsigned c1, c2;
        assert_ok(ctd_table_eval(ctd_file_at(g, 0), x, o1, &c1));
        assert_ok(ctd_file_read_mem(h, b3, n3));
        assert_ok(ctd_table_eval(ctd_file_at(h, 0), x, o2, &c2));
        assert_memory_equal(o1, o2, sizeof o1);
        assert_int_equal(c1, c2);
    }
    /* The header fields of spec section 3. */
    {
        const unsigned char *b = b1;
        assert_memory_equal(b, "\x89" "CTD\r\n\x1a\n", 8);
        assert_int_equal(b[8] | b[9] << 8, CTD_FORMAT_MAJOR);
        assert_int_equal(b[10] | b[11] << 8, 0); /* no cubic axis: written as 1.0 */
        assert_int_equal(get64(b + 16), n1);
        assert_int_equal(b[24], 3);
        for (i = 0; i < 3; i++) {
            assert_int_equal(get64(b + 64 + 48 * i) % 64, 0);
            assert_int_equal(get64(b + 64 + 48 * i + 16) % 64, 0);
        }
        assert_int_equal(crc32_bits(b, 60),
                         (uint32_t)b[60] | (uint32_t)b[61] << 8 | (uint32_t)b[62] << 16 |
                             (uint32_t)b[63] << 24);
    }
    free(b1);
    free(b2);
    free(b3);
    ctd_file_free(f);
    ctd_file_free(g);
    ctd_file_free(h);
}

/* Adding a table with an existing id replaces it; the file encodes the new one. */
static void test_add_replace(void **state)
{
    static const double n[] = {0.0, 1.0};
    static const char *const ch[] = {"v"};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 2, n);
    ctd_file *f = ctd_file_new();
    ctd_table *t, *tnan, *t32;
    void *b;
    size_t len;
    (void)state;
    assert_int_equal(ctd_file_encode(f, &b, &len), CTD_E_INVAL); /* empty file */
    assert_null(b);
    assert_ok(ctd_table_create(&t, "a", CTD_F64, 1, &ax, 1, ch));
    ctd_table_values(t)[1] = 1.0;
    assert_ok(ctd_file_add(f, t));
    assert_ok(ctd_table_create(&t, "a", CTD_F64, 1, &ax, 1, ch));
    ctd_table_values(t)[1] = 2.0;
    assert_ok(ctd_file_add(f, t));
    assert_int_equal(ctd_file_count(f), 1);
    assert_true(tval(ctd_file_get(f, "a"), 1) == 2.0);
    assert_int_equal(ctd_file_add(f, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_file_add(NULL, NULL), CTD_E_INVAL);
    /* Values that are not finite (or overflow f32) are refused by the writer. */
    assert_ok(ctd_table_create(&t, "nan", CTD_F64, 1, &ax, 1, ch));
    ctd_table_values(t)[0] = NAN;
    tnan = t;
    assert_ok(ctd_file_add(f, t));
    assert_int_equal(ctd_file_encode(f, &b, &len), CTD_E_VALUE);
    assert_ptr_equal(ctd_file_get(f, "nan"), tnan); /* the file owns it now */
    ctd_table_values(tnan)[0] = 0.0;
    assert_ok(ctd_table_create(&t, "big32", CTD_F32, 1, &ax, 1, ch));
    ctd_table_values(t)[0] = 1e300;
    t32 = t;
    assert_ok(ctd_file_add(f, t));
    assert_int_equal(ctd_file_encode(f, &b, &len), CTD_E_VALUE);
    assert_int_equal(ctd_file_write(f, "/tmp/ctd-test-never-written.ctd", NULL, 0), CTD_E_VALUE);
    assert_int_equal(access("/tmp/ctd-test-never-written.ctd", F_OK), -1);
    ctd_table_values(t32)[0] = 3.0e38;
    assert_ok(ctd_file_encode(f, &b, &len));
    free(b);
    ctd_file_free(f);
    ctd_file_free(NULL);
}

/* Files of a later minor version (1.x) are read; major 2 is not. */
static void test_minor_version(void **state)
{
    ctd_file *f = make_file(), *g = ctd_file_new();
    unsigned char *b;
    void *vb;
    size_t n;
    (void)state;
    assert_ok(ctd_file_encode(f, &vb, &n));
    b = vb;
    b[10] = 7; /* minor 7 */
    fix_crcs(b);
    assert_ok(ctd_file_read_mem(g, b, n));
    assert_int_equal(ctd_file_count(g), 3);
    b[8] = 2;
    fix_crcs(b);
    assert_int_equal(ctd_file_read_mem(g, b, n), CTD_E_VERSION);
    free(b);
    ctd_file_free(f);
    ctd_file_free(g);
}


/* ---- cubic axes (format 1.1) ------------------------------------------------ */

/* Increasing cubics in the warped coordinate, so that every tensor-product
 * sum of them is monotone in each coordinate and the stencil limiter (spec
 * 7.3) can never be active: a lookup must then reproduce them exactly. */
static double cub_a(double w) { return 0.3 + w + 0.5 * w * w + 0.2 * w * w * w; } /* w >= -1 */
static double cub_b(double w) { return 2.0 - 0.1 * w + 0.25 * w * w * w; }        /* w >= 0.2 */
static double cub_c(double w) { return 1.0 + w + w * w * w / 3.0; }               /* any w */

/* Table over (p log, t pow 0.5, u linear) with p and t cubic, u linear:
 * f = cub_a(w_p) cub_b(w_t) + cub_c(w_p) (1 + 0.5 u) + cub_b(w_t), a cubic
 * in w_p and w_t and linear in u, monotone in each. */
static double cubic_poly(double p, double t, double u)
{
    double wp = log(p), wt = sqrt(t);
    return cub_a(wp) * cub_b(wt) + cub_c(wp) * (1.0 + 0.5 * u) + cub_b(wt);
}

static ctd_table *make_cubic_table(int dtype, int interp_p)
{
    /* Non-uniform in every warped coordinate (a shifted stencil at both ends). */
    static const double p[] = {0.5, 0.6, 0.9, 1.3, 1.4, 2.2, 3.0};
    static const double t[] = {0.25, 0.36, 0.81, 1.0, 1.69, 2.25};
    static const double u[] = {0.0, 0.5, 2.0, 3.0};
    static const char *const ch[] = {"f", "g"};
    ctd_axis ax[3] = {{0}};
    ctd_table *tb = NULL;
    size_t i, j, k;
    double *v;
    ax[0] = axis_of("p", CTD_WARP_LOG, 0.0, 7, p);
    ax[0].interp = interp_p;
    ax[1] = axis_of("t", CTD_WARP_POW, 0.5, 6, t);
    ax[1].interp = 3;
    ax[2] = axis_of("u", CTD_WARP_LINEAR, 0.0, 4, u);
    ax[2].interp = 1;
    assert_ok(ctd_table_create(&tb, "cubic", dtype, 3, ax, 2, ch));
    v = ctd_table_values(tb);
    for (i = 0; i < 7; i++)
        for (j = 0; j < 6; j++)
            for (k = 0; k < 4; k++) {
                size_t o = ((i * 6 + j) * 4 + k) * 2;
                v[o] = cubic_poly(p[i], t[j], u[k]);
                v[o + 1] = -v[o];
            }
    return tb;
}

static void test_cubic_exact(void **state)
{
    ctd_table *tb = make_cubic_table(CTD_F64, 3);
    ctd_axis a = {0};
    int i;
    (void)state;
    assert_ok(ctd_table_axis(tb, 0, &a));
    assert_int_equal(a.interp, 3);
    assert_ok(ctd_table_axis(tb, 2, &a));
    assert_int_equal(a.interp, 1);
    rng = 777;
    for (i = 0; i < 2000; i++) {
        double x[3], out[2], want;
        unsigned fl = 99;
        x[0] = 0.5 * pow(6.0, urand());
        x[1] = 0.25 + 2.0 * urand();
        x[2] = 3.0 * urand();
        if (i < 3) /* the range ends */
            x[0] = i == 0 ? 0.5 : 3.0, x[1] = i == 1 ? 0.25 : 2.25, x[2] = i == 2 ? 3.0 : 0.0;
        want = cubic_poly(x[0], x[1], x[2]);
        assert_ok(ctd_table_eval(tb, x, out, &fl));
        assert_int_equal(fl, 0);
        assert_close(out[0], want, 0, 1e-13);
        assert_close(out[1], -want, 0, 1e-13);
    }
    /* Exactly the stored value at a node. */
    {
        static const double x[3] = {1.3, 1.0, 2.0};
        double out[2];
        assert_ok(ctd_table_eval(tb, x, out, NULL));
        assert_true(out[0] == tval(tb, ((3 * 6 + 3) * 4 + 2) * 2));
    }
    ctd_table_free(tb);

    /* Control: the same data with p linear is not exact (1e-3 level). */
    tb = make_cubic_table(CTD_F64, 1);
    {
        double x[3] = {0.75, 0.5, 1.0}, out[2];
        assert_ok(ctd_table_eval(tb, x, out, NULL));
        assert_true(fabs(out[0] - cubic_poly(x[0], x[1], x[2])) > 1e-4);
    }
    ctd_table_free(tb);
}

/* Clamping, flags and NaN as for multilinear tables; batch and columns
 * agree with single lookups. */
static void test_cubic_clamp_nan(void **state)
{
    ctd_table *tb = make_cubic_table(CTD_F64, 3);
    double x[3] = {10.0, 0.1, 1.0}, y[3] = {3.0, 0.25, 1.0}, out[2], ref[2];
    double cols0[2] = {10.0, NAN}, cols1[2] = {0.1, 1.0}, cols2[2] = {1.0, 1.0};
    const double *cols[3] = {cols0, cols1, cols2};
    double bo[4];
    unsigned fl = 0, bf[2];
    (void)state;
    assert_ok(ctd_table_eval(tb, x, out, &fl));
    assert_int_equal(fl, 3u);
    assert_ok(ctd_table_eval(tb, y, ref, NULL));
    assert_true(out[0] == ref[0] && out[1] == ref[1]);
    x[0] = NAN;
    assert_int_equal(ctd_table_eval(tb, x, out, &fl), CTD_E_INVAL);
    assert_int_equal(fl, CTD_CLAMP_INVALID);
    assert_true(out[0] == 0.0 && out[1] == 0.0);
    assert_int_equal(ctd_table_eval_columns(tb, 2, cols, bo, bf), CTD_E_INVAL);
    assert_int_equal(bf[0], 3u);
    assert_int_equal(bf[1], CTD_CLAMP_INVALID);
    assert_true(bo[0] == ref[0] && bo[2] == 0.0);
    ctd_table_free(tb);
}

/* The limiter: a spike next to zeros makes the cubic undershoot; the
 * lookup stays in [min, max] of its stencil, and is unchanged where the
 * cubic does not overshoot.  A cubic axis with n < 4 is linear. */
static void test_cubic_limiter(void **state)
{
    static const double x[] = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0};
    static const double x3[] = {0.0, 1.0, 3.0};
    static const char *const ch[] = {"v"};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 6, x);
    ctd_table *tb = NULL, *lin = NULL;
    double *v, q, out;
    int i;
    (void)state;
    ax.interp = 3;
    assert_ok(ctd_table_create(&tb, "spike", CTD_F64, 1, &ax, 1, ch));
    v = ctd_table_values(tb);
    memset(v, 0, 6 * sizeof *v);
    v[2] = 1.0;
    /* Cell [3, 4], stencil 2..5 = (1, 0, 0, 0): the unlimited cubic is
     * L_2(w) = -(w-3)(w-4)(w-5)/6 < 0 at w = 3.5: limited to 0. */
    q = 3.5;
    assert_ok(ctd_table_eval(tb, &q, &out, NULL));
    assert_true(-(q - 3) * (q - 4) * (q - 5) / 6.0 < 0.0);
    assert_true(out == 0.0);
    /* Cell [1, 2], stencil 0..3 = (0, 0, 1, 0): L_2 = w(w-1)(w-3)/(2*1*(-1))
     * is positive inside (1, 2) and below 1: the limiter is inactive. */
    q = 1.4;
    assert_ok(ctd_table_eval(tb, &q, &out, NULL));
    assert_close(out, q * (q - 1) * (q - 3) / -2.0, 1e-15, 0);
    for (i = 0; i <= 500; i++) {
        q = 5.0 * i / 500.0;
        assert_ok(ctd_table_eval(tb, &q, &out, NULL));
        assert_true(out >= 0.0 && out <= 1.0);
    }
    ctd_table_free(tb);
    /* Encoded channel: LOG1M values stay >= 0 so the decoded T stays in [0, 1). */
    assert_ok(ctd_table_create(&tb, "spike", CTD_F64, 1, &ax, 1, ch));
    assert_ok(ctd_table_set_encoding(tb, 0, CTD_ENC_LOG1M));
    v = ctd_table_values(tb);
    memset(v, 0, 6 * sizeof *v);
    v[2] = 5.0;
    q = 3.5;
    assert_ok(ctd_table_eval(tb, &q, &out, NULL));
    assert_true(out == 0.0);
    ctd_table_free(tb);
    /* n = 3 with the cubic flag: the linear rule, bit for bit. */
    ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 3, x3);
    ax.interp = 3;
    assert_ok(ctd_table_create(&tb, "n3", CTD_F64, 1, &ax, 1, ch));
    ax.interp = 0;
    assert_ok(ctd_table_create(&lin, "n3", CTD_F64, 1, &ax, 1, ch));
    for (i = 0; i < 3; i++)
        ctd_table_values(tb)[i] = ctd_table_values(lin)[i] = 1.0 / (1.0 + i * i);
    for (i = 0; i <= 30; i++) {
        double o2;
        q = 0.1 * i;
        assert_ok(ctd_table_eval(tb, &q, &out, NULL));
        assert_ok(ctd_table_eval(lin, &q, &o2, NULL));
        assert_true(out == o2);
    }
    ctd_table_free(tb);
    ctd_table_free(lin);
    /* Bad interpolation orders are rejected at creation. */
    ax.interp = 2;
    assert_int_equal(ctd_table_create(&tb, "bad", CTD_F64, 1, &ax, 1, ch), CTD_E_FORMAT);
    ax.interp = -1;
    assert_int_equal(ctd_table_create(&tb, "bad", CTD_F64, 1, &ax, 1, ch), CTD_E_FORMAT);
}

/* Offset of the flags byte of axis `axis` in the single-table file of
 * make_cubic_table, found by walking the descriptor (spec 5.2, 5.3). */
static size_t axis_flags_offset(const unsigned char *b, int axis)
{
    size_t pos = (size_t)get64(b + 64), n;
    int i, a, nch = b[pos + 2] | b[pos + 3] << 8;
    pos += 16;
    pos += 2 + (size_t)(b[pos] | b[pos + 1] << 8); /* id */
    for (i = 0; i < nch; i++)
        pos += 2 + (size_t)(b[pos] | b[pos + 1] << 8) + 1;
    for (a = 0;; a++) {
        pos += 2 + (size_t)(b[pos] | b[pos + 1] << 8); /* name */
        pos += 2 + (size_t)(b[pos] | b[pos + 1] << 8); /* unit */
        if (a == axis)
            return pos + 1;
        n = (size_t)b[pos + 4] | (size_t)b[pos + 5] << 8;
        pos += 32 + 8 * n; /* no relative axes here */
    }
}

/* g encodes to the n bytes at vb. */
static void assert_reencodes(const ctd_file *g, const void *vb, size_t n)
{
    void *vb2;
    size_t n2;
    assert_ok(ctd_file_encode(g, &vb2, &n2));
    assert_int_equal(n, n2);
    assert_memory_equal(vb, vb2, n);
    free(vb2);
}

static void test_cubic_round_trip(void **state)
{
    ctd_file *f = ctd_file_new(), *g = ctd_file_new();
    ctd_table *tb = make_cubic_table(CTD_F32, 3);
    unsigned char *b;
    void *vb;
    size_t n, off;
    (void)state;
    assert_ok(ctd_file_add(f, tb));
    assert_ok(ctd_file_encode(f, &vb, &n));
    b = vb;
    assert_int_equal(b[10] | b[11] << 8, 1); /* a cubic axis: minor 1 */
    assert_int_equal(b[axis_flags_offset(b, 0)], 2);
    assert_int_equal(b[axis_flags_offset(b, 1)], 2);
    assert_int_equal(b[axis_flags_offset(b, 2)], 0);
    assert_ok(ctd_file_read_mem(g, b, n));
    assert_same_table(ctd_file_at(f, 0), ctd_file_at(g, 0));
    {
        /* Lookups of the decoded table equal those of the original. */
        double x[3] = {0.77, 1.3, 2.5}, o1[2], o2[2];
        assert_ok(ctd_table_eval(ctd_file_at(g, 0), x, o2, NULL));
        assert_ok(ctd_table_eval(ctd_file_at(f, 0), x, o1, NULL));
        assert_close(o2[0], o1[0], 0, 1e-6); /* f32 rounding of the payload */
    }
    /* Re-encoding the decoded file gives the same bytes. */
    assert_reencodes(g, vb, n);
    /* A cubic axis in a file that claims minor 0 is inconsistent. */
    b[10] = 0;
    fix_crcs(b);
    assert_int_equal(ctd_file_read_mem(g, b, n), CTD_E_FORMAT);
    assert_non_null(strstr(ctd_file_detail(g), "minor"));
    /* Unknown flag bits are rejected whatever the minor. */
    b[10] = 1;
    off = axis_flags_offset(b, 2);
    b[off] = 4;
    fix_crcs(b);
    assert_int_equal(ctd_file_read_mem(g, b, n), CTD_E_FORMAT);
    b[off] = 0;
    fix_crcs(b);
    assert_ok(ctd_file_read_mem(g, b, n));
    free(b);
    ctd_file_free(f);
    /* Without cubic axes the writer keeps minor 0. */
    f = make_file();
    assert_ok(ctd_file_encode(f, &vb, &n));
    b = vb;
    assert_int_equal(b[10] | b[11] << 8, 0);
    free(b);
    ctd_file_free(f);
    ctd_file_free(g);
}

/* ---- rank 5 (format 1.2) ------------------------------------------------------ */

/* Rank 5 over (p log, t pow 0.5, u linear, r log, q linear), cubic on the
 * axes of cubic[] (else linear).  f = cubic_poly(p, t, u) (1 + q) +
 * cub_c(ln r) (2 + u): monotone in each warped coordinate (cubic_poly > 0,
 * the factors increasing), cubic in those of p, t and r, linear in u and q,
 * so that a lookup reproduces it exactly wherever the axes that carry a
 * cubic dependence are cubic. */
static double rank5_fn(const double *x)
{
    return cubic_poly(x[0], x[1], x[2]) * (1.0 + x[4]) + cub_c(log(x[3])) * (2.0 + x[2]);
}

static ctd_table *make_rank5(int dtype, int cubic)
{
    static const double p[] = {0.5, 0.6, 0.9, 1.3, 2.2, 3.0};
    static const double t[] = {0.25, 0.36, 0.81, 1.0, 2.25};
    static const double u[] = {0.0, 1.0, 3.0};
    static const double r[] = {0.5, 1.0, 1.5, 2.5, 4.0};
    static const double q[] = {0.0, 0.5, 1.0};
    static const char *const ch[] = {"f"};
    const double *nd[5] = {p, t, u, r, q};
    size_t n[5] = {6, 5, 3, 5, 3}, idx[5] = {0}, k, total = 6 * 5 * 3 * 5 * 3;
    ctd_axis ax[5] = {{0}};
    ctd_table *tb = NULL;
    double *v;
    int d;
    ax[0] = axis_of("p", CTD_WARP_LOG, 0.0, 6, p);
    ax[1] = axis_of("t", CTD_WARP_POW, 0.5, 5, t);
    ax[2] = axis_of("u", CTD_WARP_LINEAR, 0.0, 3, u);
    ax[3] = axis_of("r", CTD_WARP_LOG, 0.0, 5, r);
    ax[4] = axis_of("q", CTD_WARP_LINEAR, 0.0, 3, q);
    for (d = 0; d < 5; d++)
        ax[d].interp = cubic && n[d] >= 4 ? 3 : 1;
    assert_ok(ctd_table_create(&tb, "rank5", dtype, 5, ax, 1, ch));
    v = ctd_table_values(tb);
    for (k = 0; k < total; k++) {
        double x[5];
        for (d = 0; d < 5; d++)
            x[d] = nd[d][idx[d]];
        v[k] = rank5_fn(x);
        for (d = 4; d >= 0 && ++idx[d] == n[d]; d--)
            idx[d] = 0;
    }
    return tb;
}

/* Lookups at rank 5: multilinear interpolation reproduces a function that
 * is linear in each warped coordinate of a linear axis between nodes only at
 * the nodes, so the linear table is checked at nodes and against the
 * multilinear rule on one cell written out; the cubic table reproduces
 * rank5_fn everywhere. */
static void test_rank5_lookups(void **state)
{
    ctd_table *lin = make_rank5(CTD_F64, 0), *cub = make_rank5(CTD_F64, 1);
    int i, d;
    (void)state;
    assert_int_equal(ctd_table_rank(cub), 5);
    rng = 4242;
    for (i = 0; i < 2000; i++) {
        double x[5], out, want;
        unsigned fl = 99;
        x[0] = 0.5 * pow(6.0, urand());
        x[1] = 0.25 + 2.0 * urand();
        x[2] = 3.0 * urand();
        x[3] = 0.5 * pow(8.0, urand());
        x[4] = urand();
        want = rank5_fn(x);
        assert_ok(ctd_table_eval(cub, x, &out, &fl));
        assert_int_equal(fl, 0);
        assert_close(out, want, 0, 1e-12);
    }
    {
        /* The multilinear rule on the cell at the nodes' lower corner
         * (p 0.9..1.3, t 0.36..0.81, u 1..3, r 1..1.5, q 0..0.5): the
         * weighted sum of its 32 corners. */
        static const double lo[5] = {0.9, 0.36, 1.0, 1.0, 0.0}, hi[5] = {1.3, 0.81, 3.0, 1.5, 0.5};
        double x[5] = {1.1, 0.5, 1.7, 1.2, 0.3}, s[5], want = 0.0, out;
        int corner;
        for (d = 0; d < 5; d++) {
            double w0 = d == 0 || d == 3 ? log(lo[d]) : d == 1 ? sqrt(lo[d]) : lo[d];
            double w1 = d == 0 || d == 3 ? log(hi[d]) : d == 1 ? sqrt(hi[d]) : hi[d];
            double w = d == 0 || d == 3 ? log(x[d]) : d == 1 ? sqrt(x[d]) : x[d];
            s[d] = (w - w0) / (w1 - w0);
        }
        for (corner = 0; corner < 32; corner++) {
            double c[5], wgt = 1.0;
            for (d = 0; d < 5; d++) {
                int bit = corner >> d & 1;
                c[d] = bit ? hi[d] : lo[d];
                wgt *= bit ? s[d] : 1.0 - s[d];
            }
            want += wgt * rank5_fn(c);
        }
        assert_ok(ctd_table_eval(lin, x, &out, NULL));
        assert_close(out, want, 0, 1e-13);
        /* a node */
        x[0] = 1.3, x[1] = 0.81, x[2] = 3.0, x[3] = 1.5, x[4] = 0.5;
        assert_ok(ctd_table_eval(lin, x, &out, NULL));
        assert_close(out, rank5_fn(x), 0, 1e-14);
        /* clamping reports bit 4 */
        {
            unsigned fl = 0;
            x[4] = 2.0;
            assert_ok(ctd_table_eval(lin, x, &out, &fl));
            assert_int_equal(fl, 1u << 4);
        }
    }
    ctd_table_free(lin);
    ctd_table_free(cub);
}

/* A file holding a rank-5 table is written as 1.2 and read back the same; a
 * rank-5 table in a file that claims 1.1 is rejected. */
static void test_rank5_round_trip(void **state)
{
    ctd_file *f = ctd_file_new(), *g = ctd_file_new();
    unsigned char *b;
    void *vb;
    size_t n;
    (void)state;
    assert_ok(ctd_file_add(f, make_rank5(CTD_F32, 1)));
    assert_ok(ctd_file_encode(f, &vb, &n));
    b = vb;
    assert_int_equal(b[10] | b[11] << 8, 2);
    assert_ok(ctd_file_read_mem(g, b, n));
    assert_same_table(ctd_file_at(f, 0), ctd_file_at(g, 0));
    assert_reencodes(g, vb, n);
    b[10] = 1;
    fix_crcs(b);
    assert_int_equal(ctd_file_read_mem(g, b, n), CTD_E_FORMAT);
    assert_non_null(strstr(ctd_file_detail(g), "rank 5"));
    assert_non_null(strstr(ctd_file_detail(g), "1.2"));
    free(b);
    ctd_file_free(f);
    ctd_file_free(g);
}

/* ---- writing ------------------------------------------------------------------- */

static int count_entries(const char *dir, const char *prefix)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    if (d == NULL)
        return -1;
    while ((e = readdir(d)) != NULL)
        if (strncmp(e->d_name, prefix, strlen(prefix)) == 0)
            n++;
    closedir(d);
    return n;
}

static void test_write_atomic(void **state)
{
    char dir[] = "/tmp/ctd-test-XXXXXX";
    char path[256], missing[256], sub[256];
    ctd_file *f = make_file(), *g = ctd_file_new();
    unsigned char *disk;
    void *mem;
    size_t n, nmem;
    (void)state;
    assert_non_null(mkdtemp(dir));
    /* Write then read. */
    snprintf(path, sizeof path, "%s/t.ctd", dir);
    assert_ok(ctd_file_write(f, path, NULL, 0));
    assert_ok(ctd_file_read(g, path));
    assert_int_equal(ctd_file_count(g), 3);
    assert_same_table(ctd_file_at(f, 0), ctd_file_at(g, 0));
    disk = slurp(path, &n);
    assert_ok(ctd_file_encode(f, &mem, &nmem));
    assert_int_equal(n, nmem);
    assert_memory_equal(disk, mem, n);
    free(disk);
    /* Overwriting replaces the file; nothing but t.ctd is left behind. */
    assert_ok(ctd_file_write(g, path, NULL, 0));
    assert_int_equal(count_entries(dir, "t.ctd"), 1);
    disk = slurp(path, &n);
    assert_int_equal(n, nmem);
    assert_memory_equal(disk, mem, n);
    free(disk);
    /* Into a missing directory: fails, creates nothing. */
    snprintf(missing, sizeof missing, "%s/no/such/dir/t.ctd", dir);
    assert_int_equal(ctd_file_write(f, missing, NULL, 0), CTD_E_IO);
    snprintf(sub, sizeof sub, "%s/no", dir);
    assert_int_equal(access(sub, F_OK), -1);
    assert_int_equal(count_entries(dir, ""), 3); /* ".", "..", "t.ctd" */
    /* Onto a directory: the rename fails, the temporary is removed. */
    snprintf(sub, sizeof sub, "%s/adir", dir);
    assert_int_equal(mkdir(sub, 0700), 0);
    assert_int_equal(ctd_file_write(f, sub, NULL, 0), CTD_E_IO);
    assert_int_equal(count_entries(dir, "adir"), 1); /* no "adir.tmp.*" */
    assert_int_equal(count_entries(sub, ""), 2);
    rmdir(sub);
    /* Bad arguments. */
    assert_int_equal(ctd_file_write(f, "", NULL, 0), CTD_E_INVAL);
    assert_int_equal(ctd_file_write(f, NULL, NULL, 0), CTD_E_INVAL);
    assert_int_equal(ctd_file_write(NULL, path, NULL, 0), CTD_E_INVAL);
    /* Reading: a missing file and a directory are I/O errors with a detail. */
    assert_int_equal(ctd_file_read(g, missing), CTD_E_IO);
    assert_true(strlen(ctd_file_detail(g)) > 0);
    assert_int_equal(ctd_file_read(g, dir), CTD_E_IO);
    unlink(path);
    assert_int_equal(rmdir(dir), 0);
    free(mem);
    ctd_file_free(f);
    ctd_file_free(g);
}

/* ---- limits ----------------------------------------------------------------------- */

/* A failed write says which path, which step and the system's reason; the
 * file gets 0666 less the umask, as a plain create would. */
static void test_write_detail_mode(void **state)
{
    char dir[] = "/tmp/ctd-test-XXXXXX";
    char path[256], bad[256], why[256];
    ctd_file *f = make_file();
    struct stat st;
    mode_t old;
    (void)state;
    assert_non_null(mkdtemp(dir));
    snprintf(bad, sizeof bad, "%s/nonexistent/a.ctd", dir);
    why[0] = 'x';
    assert_int_equal(ctd_file_write(f, bad, why, sizeof why), CTD_E_IO);
    assert_non_null(strstr(why, bad));
    assert_non_null(strstr(why, "nonexistent'"));           /* the directory */
    assert_non_null(strstr(why, strerror(ENOENT)));          /* the reason    */
    assert_int_equal(ctd_file_write(f, bad, why, 8), CTD_E_IO); /* truncated, terminated */
    assert_int_equal(strlen(why), 7);
    assert_int_equal(ctd_file_write(f, "", why, sizeof why), CTD_E_INVAL);
    assert_true(why[0] != '\0');
    old = umask(027);
    snprintf(path, sizeof path, "%s/m.ctd", dir);
    assert_ok(ctd_file_write(f, path, why, sizeof why));
    assert_string_equal(why, "");
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0640);
    umask(old);
    unlink(path);
    rmdir(dir);
    ctd_file_free(f);
}

/* Several threads writing at once (different paths, and the same file
 * object to one path each) get complete files, no stray temporaries. */
typedef struct writer_arg {
    const ctd_file *f;
    char path[256];
    int rc;
} writer_arg;

static void *writer_main(void *v)
{
    writer_arg *a = v;
    int k;
    a->rc = CTD_OK;
    for (k = 0; k < 20 && a->rc == CTD_OK; k++)
        a->rc = ctd_file_write(a->f, a->path, NULL, 0);
    return NULL;
}

static void test_write_threads(void **state)
{
    enum { NT = 6 };
    char dir[] = "/tmp/ctd-test-XXXXXX";
    ctd_file *f = make_file(), *g = ctd_file_new();
    pthread_t th[NT];
    writer_arg arg[NT];
    void *mem;
    unsigned char *disk;
    size_t nmem, n;
    int i;
    (void)state;
    assert_non_null(mkdtemp(dir));
    assert_ok(ctd_file_encode(f, &mem, &nmem));
    for (i = 0; i < NT; i++) {
        arg[i].f = f;
        /* two threads per path: concurrent renames onto one name */
        snprintf(arg[i].path, sizeof arg[i].path, "%s/t%d.ctd", dir, i / 2);
        assert_int_equal(pthread_create(&th[i], NULL, writer_main, &arg[i]), 0);
    }
    for (i = 0; i < NT; i++) {
        assert_int_equal(pthread_join(th[i], NULL), 0);
        assert_ok(arg[i].rc);
    }
    for (i = 0; i < NT / 2; i++) {
        disk = slurp(arg[2 * i].path, &n);
        assert_int_equal(n, nmem);
        assert_memory_equal(disk, mem, n);
        free(disk);
        assert_ok(ctd_file_read(g, arg[2 * i].path));
        unlink(arg[2 * i].path);
    }
    assert_int_equal(count_entries(dir, ""), 2); /* ".", "..": no temporaries */
    rmdir(dir);
    free(mem);
    ctd_file_free(g);
    ctd_file_free(f);
}

/* The CRC table is data written out in the source: it equals the table
 * computed from the polynomial, and the CRC of the check string is the
 * standard one (zlib.crc32(b"123456789") = 0xCBF43926). */
static void test_crc_table(void **state)
{
    unsigned char b[1];
    uint32_t i, k;
    (void)state;
    for (i = 0; i < 256; i++) {
        uint32_t c = i, want, got;
        for (k = 0; k < 8; k++)
            c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        /* one byte b from the initial register 0xffffffff:
         * crc(b) = ~(table[0xff ^ b] ^ 0x00ffffff), so b = 0xff ^ i reads entry i */
        b[0] = (unsigned char)(0xFFu ^ i);
        want = (c ^ 0x00FFFFFFu) ^ 0xFFFFFFFFu;
        got = ctd__crc32(b, 1);
        assert_int_equal(got, want);
    }
    assert_int_equal(ctd__crc32((const unsigned char *)"123456789", 9), 0xCBF43926u);
    assert_int_equal(ctd__crc32(NULL, 0), 0u);
}

static void test_limits(void **state)
{
    char path[512];
    ctd_file *f = ctd_file_new();
    ctd_limits lim;
    unsigned char *b;
    size_t n;
    (void)state;
    snprintf(path, sizeof path, "%s/golden/v1.0-small.ctd", test_dir());
    b = slurp(path, &n);
    assert_non_null(b);
    memset(&lim, 0, sizeof lim);
    lim.size = sizeof lim;
    lim.max_file_bytes = n - 1;
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_int_equal(ctd_file_read_mem(f, b, n), CTD_E_LIMIT);
    assert_int_equal(ctd_file_read(f, path), CTD_E_LIMIT);
    assert_int_equal(ctd_file_count(f), 0);
    lim.max_file_bytes = n;
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_ok(ctd_file_read_mem(f, b, n));
    lim.max_tables = 2; /* the golden file has 3 */
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_int_equal(ctd_file_read_mem(f, b, n), CTD_E_LIMIT);
    assert_true(strlen(ctd_file_detail(f)) > 0);
    lim.max_tables = 3;
    lim.max_values = 143; /* conv has 144 */
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_int_equal(ctd_file_read_mem(f, b, n), CTD_E_LIMIT);
    lim.max_values = 144;
    lim.max_meta = 3; /* g1 has 4 entries */
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_int_equal(ctd_file_read_mem(f, b, n), CTD_E_LIMIT);
    lim.max_meta = 4;
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_ok(ctd_file_read_mem(f, b, n));
    assert_int_equal(ctd_file_count(f), 3);
    /* Zero fields mean the defaults again. */
    memset(&lim, 0, sizeof lim);
    lim.size = sizeof lim;
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_ok(ctd_file_read_mem(f, b, n));
    /* An older, shorter struct (only size and max_file_bytes) is accepted. */
    lim.max_file_bytes = 100;
    lim.size = offsetof(ctd_limits, max_tables);
    assert_ok(ctd_file_set_limits(f, &lim));
    assert_int_equal(ctd_file_read_mem(f, b, n), CTD_E_LIMIT);
    lim.size = sizeof lim + 8;
    assert_int_equal(ctd_file_set_limits(f, &lim), CTD_E_INVAL);
    lim.size = 0;
    assert_int_equal(ctd_file_set_limits(f, &lim), CTD_E_INVAL);
    assert_int_equal(ctd_file_set_limits(f, NULL), CTD_E_INVAL);
    assert_int_equal(ctd_file_set_limits(NULL, &lim), CTD_E_INVAL);
    /* Reads of nothing. */
    assert_int_equal(ctd_file_read_mem(f, b, 0), CTD_E_TRUNCATED);
    assert_int_equal(ctd_file_read_mem(f, NULL, 5), CTD_E_INVAL);
    assert_int_equal(ctd_file_read_mem(NULL, b, n), CTD_E_INVAL);
    free(b);
    ctd_file_free(f);
}

/* A shape whose product overflows 64 bits (4 axes of 2^15 nodes, 16
 * channels = 2^64 values) is rejected as a limit before anything of that
 * size is allocated.  Too big (1 MiB of nodes) for tests/hostile, so the file
 * is built here, byte by byte from the spec. */
static void test_shape_overflow(void **state)
{
    const size_t nn = (size_t)1 << 15;
    size_t dsize = 16 + 2 + 1;       /* head, id "x" */
    size_t off, total, d, c, i;
    unsigned char *b, *p;
    ctd_file *f = ctd_file_new();
    int rc;
    (void)state;
    dsize += 16 * (2 + 3 + 1);       /* 16 channels: name "c?z" and an encoding byte */
    dsize += 4 * (2 + 1 + 2 + 1 + 32 + 8 * nn);
    total = 128 + dsize + 64 + 64;
    b = calloc(total, 1);
    assert_non_null(b);
    p = b + 128;
    p[0] = CTD_F64;
    p[1] = 4;
    p[2] = 16;
    put64(p + 8, 0); /* value_count: 2^64 does not fit; never reached */
    p += 16;
    p[0] = 1; p[1] = 0; p[2] = 'x'; p += 3;
    for (c = 0; c < 16; c++) {
        p[0] = 3; p[1] = 0; p[2] = 'c'; p[3] = (unsigned char)('a' + c); p[4] = 'z';
        p[5] = CTD_ENC_IDENTITY;
        p += 6;
    }
    for (d = 0; d < 4; d++) {
        p[0] = 1; p[1] = 0; p[2] = (unsigned char)('p' + d);
        p[3] = 1; p[4] = 0; p[5] = '1';
        p += 6;
        p[0] = 0; /* linear */
        p[1] = 0;
        put32(p + 4, (uint32_t)nn);
        put64(p + 24, 0); /* clamp_hi set below */
        {
            double hi = (double)(nn - 1);
            uint64_t u;
            memcpy(&u, &hi, sizeof u);
            put64(p + 24, u);
        }
        p += 32;
        for (i = 0; i < nn; i++, p += 8) {
            double x = (double)i;
            uint64_t u;
            memcpy(&u, &x, sizeof u);
            put64(p, u);
        }
    }
    dsize = (size_t)(p - (b + 128));
    off = (128 + dsize + 63) / 64 * 64;
    total = off; /* payload of size 0 at the end */
    memcpy(b, "\x89" "CTD\r\n\x1a\n", 8);
    b[8] = 1;
    b[12] = 64;
    put64(b + 16, total);
    b[24] = 1;
    b[32] = 64;
    b[40] = 48;
    put64(b + 64, 128);
    put64(b + 72, dsize);
    put64(b + 80, off);
    put64(b + 88, 0);
    fix_crcs(b);
    rc = ctd_file_read_mem(f, b, total);
    if (rc != CTD_E_LIMIT)
        print_error("read: %s (%s)\n", ctd_strerror(rc), ctd_file_detail(f));
    assert_int_equal(rc, CTD_E_LIMIT);
    free(b);
    ctd_file_free(f);
}

/* A failed read leaves the handle empty, even if it held tables before. */
static void test_failed_read_clears(void **state)
{
    ctd_file *f = make_file(), *g = ctd_file_new();
    unsigned char *b;
    void *vb;
    size_t n;
    (void)state;
    assert_ok(ctd_file_encode(f, &vb, &n));
    b = vb;
    assert_ok(ctd_file_read_mem(g, b, n));
    assert_int_equal(ctd_file_count(g), 3);
    b[n - 1] ^= 1; /* payload CRC */
    assert_int_equal(ctd_file_read_mem(g, b, n), CTD_E_CRC);
    assert_true(strlen(ctd_file_detail(g)) > 0);
    /* ctd.h: "On error the handle holds no tables". */
    assert_int_equal(ctd_file_count(g), 0);
    assert_null(ctd_file_get(g, "g1"));
    free(b);
    ctd_file_free(f);
    ctd_file_free(g);
}

/* A valid file whose axis has the lookup range [0, 0] inside nodes [-1, 1]
 * must keep that range (spec 5.3): 0/0 is the in-memory "unset" convention of
 * ctd_axis, not of the format. */
static void test_clamp_zero_range(void **state)
{
    static const double n[] = {-1.0, 1.0};
    static const char *const ch[] = {"v"};
    ctd_axis ax = axis_of("x", CTD_WARP_LINEAR, 0.0, 2, n), got;
    const double mark = 0.123456789;
    ctd_file *f = ctd_file_new(), *g = ctd_file_new();
    ctd_table *t;
    unsigned char *b;
    void *vb;
    size_t len, i, hits = 0;
    (void)state;
    ax.clamp_lo = 0.0;
    ax.clamp_hi = mark;
    assert_ok(ctd_table_create(&t, "z", CTD_F64, 1, &ax, 1, ch));
    assert_ok(ctd_file_add(f, t));
    assert_ok(ctd_file_encode(f, &vb, &len));
    b = vb;
    for (i = 128; i + 8 <= len; i++) {
        uint64_t u;
        double x;
        u = get64(b + i);
        memcpy(&x, &u, sizeof x);
        if (x == mark) {
            put64(b + i, 0); /* clamp_hi = 0.0 */
            hits++;
        }
    }
    assert_int_equal(hits, 1);
    fix_crcs(b);
    assert_ok(ctd_file_read_mem(g, b, len));
    assert_ok(ctd_table_axis(ctd_file_at(g, 0), 0, &got));
    assert_true(got.clamp_lo == 0.0);
    assert_true(got.clamp_hi == 0.0);
    {
        void *b2;
        size_t len2;
        assert_ok(ctd_file_encode(g, &b2, &len2));
        assert_int_equal(len2, len);
        assert_memory_equal(b2, b, len);
        free(b2);
    }
    free(b);
    ctd_file_free(f);
    ctd_file_free(g);
}

/* ---- hostile files ---------------------------------------------------------------- */

static const char *const CODE_NAMES[] = {
    "CTD_OK", "CTD_E_INVAL", "CTD_E_NOMEM", "CTD_E_IO", "CTD_E_TRUNCATED", "CTD_E_MAGIC",
    "CTD_E_VERSION", "CTD_E_CRC", "CTD_E_FORMAT", "CTD_E_LIMIT", "CTD_E_NODES",
    "CTD_E_NOTFOUND", "CTD_E_DOMAIN", "CTD_E_UNSUPPORTED", "CTD_E_NOCONV", "CTD_E_VALUE"};

static int code_of(const char *name)
{
    int i;
    for (i = 0; i < 16; i++)
        if (strcmp(CODE_NAMES[i], name) == 0)
            return -i;
    return 1;
}

static const char *name_of(int rc)
{
    return rc <= 0 && rc > -16 ? CODE_NAMES[-rc] : "?";
}

static void test_hostile(void **state)
{
    char path[1024], line[2048];
    FILE *man;
    int nfiles = 0, bad = 0, listed_ok;
    ctd_file *f = NULL, *prev = NULL;
    DIR *dir;
    struct dirent *e;
    (void)state;
    snprintf(path, sizeof path, "%s/hostile/MANIFEST.tsv", test_dir());
    man = fopen(path, "r");
    assert_non_null(man);
    while (fgets(line, sizeof line, man) != NULL) {
        char *file, *code, *what, *save = NULL;
        unsigned char *buf;
        size_t len;
        int want, rc1, rc2;
        if (line[0] == '#' || line[0] == '\n')
            continue;
        file = strtok_r(line, "\t", &save);
        code = strtok_r(NULL, "\t", &save);
        what = strtok_r(NULL, "\n", &save);
        assert_non_null(file);
        assert_non_null(code);
        want = code_of(code);
        assert_true(want < 0);
        snprintf(path, sizeof path, "%s/hostile/%s", test_dir(), file);
        buf = slurp(path, &len);
        assert_non_null(buf);
        /* Through the path and through memory (fresh handles: what a failed
         * read does to earlier contents is test_failed_read_clears): the
         * same code, a detail, and no tables. */
        ctd_file_free(f);
        ctd_file_free(prev);
        f = ctd_file_new();
        prev = ctd_file_new();
        rc1 = ctd_file_read(f, path);
        rc2 = ctd_file_read_mem(prev, buf, len);
        if (rc1 != want || rc2 != want) {
            print_error("%s: got %s / %s, want %s (%s) -- %s\n", file, name_of(rc1),
                        name_of(rc2), code, what ? what : "", ctd_file_detail(f));
            bad++;
        } else if (ctd_file_detail(f)[0] == '\0' || ctd_file_detail(prev)[0] == '\0' ||
                   ctd_file_count(f) != 0 || ctd_file_count(prev) != 0) {
            print_error("%s: rejected without a detail, or tables left\n", file);
            bad++;
        }
        free(buf);
        nfiles++;
    }
    fclose(man);
    /* Every .ctd file in the folder is in the manifest. */
    snprintf(path, sizeof path, "%s/hostile", test_dir());
    dir = opendir(path);
    assert_non_null(dir);
    listed_ok = 1;
    while ((e = readdir(dir)) != NULL) {
        size_t l = strlen(e->d_name);
        if (l > 4 && strcmp(e->d_name + l - 4, ".ctd") == 0) {
            char key[600];
            int found = 0;
            snprintf(path, sizeof path, "%s/hostile/MANIFEST.tsv", test_dir());
            man = fopen(path, "r");
            snprintf(key, sizeof key, "%s\t", e->d_name);
            while (fgets(line, sizeof line, man) != NULL)
                if (strncmp(line, key, strlen(key)) == 0)
                    found = 1;
            fclose(man);
            if (!found) {
                print_error("%s is not in MANIFEST.tsv\n", e->d_name);
                listed_ok = 0;
            }
        }
    }
    closedir(dir);
    print_message("hostile: %d files, %d rejected with another code\n", nfiles, bad);
    assert_true(nfiles >= 100);
    assert_true(listed_ok);
    assert_int_equal(bad, 0);
    ctd_file_free(f);
    ctd_file_free(prev);
}

/* The detail of a rejection names the structure, field and byte offset
 * (spec section 10 SHOULD); offsets here are computed from the golden file. */
static void expect_detail(const char *file, int code, const char *needle)
{
    char path[1024];
    ctd_file *f = ctd_file_new();
    int rc;
    snprintf(path, sizeof path, "%s/hostile/%s", test_dir(), file);
    rc = ctd_file_read(f, path);
    if (rc != code || strstr(ctd_file_detail(f), needle) == NULL) {
        print_error("%s: %s '%s', want %s and '%s' in the detail\n", file, name_of(rc),
                    ctd_file_detail(f), name_of(code), needle);
        fail();
    }
    ctd_file_free(f);
}

static void test_details(void **state)
{
    char path[512], needle[64];
    unsigned char *gold;
    size_t n;
    (void)state;
    snprintf(path, sizeof path, "%s/golden/v1.0-small.ctd", test_dir());
    gold = slurp(path, &n);
    assert_non_null(gold);
    expect_detail("crc-header.ctd", CTD_E_CRC, "0x3c");
    expect_detail("crc-directory.ctd", CTD_E_CRC, "0x2c");
    expect_detail("version-major-2.ctd", CTD_E_VERSION, "0x8");
    expect_detail("nodes-nan.ctd", CTD_E_NODES, "(p)");
    expect_detail("axis-zero-nodes.ctd", CTD_E_FORMAT, "(c)");
    /* value 143 of table 1 (f32): payload_offset + 4 * 143 */
    snprintf(needle, sizeof needle, "0x%lx",
             (unsigned long)(get64(gold + 64 + 48 + 16) + 4 * 143));
    expect_detail("value-nan-f32.ctd", CTD_E_VALUE, needle);
    /* dtype of table 0 sits at its descriptor_offset */
    snprintf(needle, sizeof needle, "0x%lx", (unsigned long)get64(gold + 64));
    expect_detail("dtype-3.ctd", CTD_E_FORMAT, needle);
    free(gold);
}

/* ---- golden files -------------------------------------------------------------------- */

/* tests/golden/v1.0-small.ctd holds what v1.0-small.txt says. */
static void test_golden_small(void **state)
{
    char path[512];
    ctd_file *f = ctd_file_new();
    const ctd_table *t;
    ctd_axis ax = {0};
    unsigned char *b;
    void *re;
    size_t n, nre, i, j, k, l, c;
    const double *v;
    (void)state;
    snprintf(path, sizeof path, "%s/golden/v1.0-small.ctd", test_dir());
    b = slurp(path, &n);
    assert_non_null(b);
    assert_int_equal(n, 2056);
    assert_ok(ctd_file_read(f, path));
    assert_int_equal(ctd_file_count(f), 3);

    t = ctd_file_at(f, 0);
    assert_string_equal(ctd_table_id(t), "g1");
    assert_int_equal(ctd_table_dtype(t), CTD_F64);
    assert_int_equal(ctd_table_rank(t), 2);
    assert_string_equal(ctd_table_channel(t, 0), "g1");
    assert_int_equal(ctd_table_encoding(t, 0), CTD_ENC_IDENTITY);
    assert_ok(ctd_table_axis(t, 0, &ax));
    assert_string_equal(ax.name, "p");
    assert_int_equal(ax.warp, CTD_WARP_LOG);
    assert_int_equal(ax.n, 5);
    assert_true(ax.nodes[0] == 0.25 && ax.nodes[4] == 4.0);
    assert_ok(ctd_table_axis(t, 1, &ax));
    assert_string_equal(ax.name, "t");
    assert_int_equal(ax.warp, CTD_WARP_RATIONAL);
    assert_true(ax.warp_a == 1.0 && ax.nodes[3] == 3.0 && isinf(ax.nodes[4]));
    assert_true(isinf(ax.clamp_hi));
    v = tvals(t);
    for (i = 0; i < 5; i++)
        for (j = 0; j < 5; j++)
            assert_true(v[i * 5 + j] == 1.0 - (double)j / 8.0 + (double)i / 64.0);
    assert_int_equal(ctd_table_meta_count(t), 4);
    assert_string_equal(ctd_table_meta_get(t, "note"), "values are 1 - j/8 + i/64 at node (i, j)");
    assert_string_equal(ctd_table_meta_get(t, "utf8"),
                        "\xce\xb2 \xe2\x89\xa4 1 \xe2\x80\x94 \xe2\x9c\x93");
    assert_string_equal(ctd_table_meta_get(t, "writer"), "ctd tests/tools/make_golden.c");
    {
        /* The value is bilinear in (ln p, t/(t+1)): at p = 1/sqrt(2)... use
         * p = 2^-1.5 (halfway between nodes 0.25 and 0.5 in ln p; i = 0.5)
         * and t = 2 (w = 2/3, between w(1) = 1/2 and w(3) = 3/4: j = 2 + 2/3). */
        double x[2] = {pow(2.0, -1.5), 2.0}, got;
        unsigned cl;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        assert_close(got, 1.0 - (2.0 + 2.0 / 3.0) / 8.0 + 0.5 / 64.0, 1e-15, 0);
        x[1] = INFINITY;
        assert_ok(ctd_table_eval(t, x, &got, &cl));
        assert_int_equal(cl, 0);
        assert_close(got, 1.0 - 4.0 / 8.0 + 0.5 / 64.0, 1e-15, 0);
    }

    t = ctd_file_at(f, 1);
    assert_string_equal(ctd_table_id(t), "conv");
    assert_int_equal(ctd_table_dtype(t), CTD_F32);
    assert_int_equal(ctd_table_rank(t), 4);
    assert_int_equal(ctd_table_nchannels(t), 2);
    assert_string_equal(ctd_table_channel(t, 1), "uprime");
    assert_int_equal(ctd_table_encoding(t, 0), CTD_ENC_IDENTITY);
    assert_int_equal(ctd_table_encoding(t, 1), CTD_ENC_LOG);
    assert_ok(ctd_table_axis(t, 1, &ax));
    assert_string_equal(ax.name, "beta_rel");
    assert_int_equal(ax.rel_axis, 0);
    assert_int_equal(ax.rel_n, 2);
    assert_true(ax.rel_x[0] == 0.5 && ax.rel_x[1] == 2.0);
    assert_true(ax.rel_y[0] == 0.2 && ax.rel_y[1] == 0.1);
    assert_ok(ctd_table_axis(t, 2, &ax));
    assert_int_equal(ax.warp, CTD_WARP_RECIPROCAL);
    assert_ok(ctd_table_axis(t, 3, &ax));
    assert_int_equal(ax.warp, CTD_WARP_POW);
    assert_true(ax.warp_a == 0.5 && ax.clamp_lo == 0.5 && ax.clamp_hi == 8.0);
    v = tvals(t);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            for (k = 0; k < 2; k++)
                for (l = 0; l < 4; l++)
                    for (c = 0; c < 2; c++)
                        assert_true(v[(((i * 3 + j) * 2 + k) * 4 + l) * 2 + c] ==
                                    (double)i + (double)j / 4.0 + (double)k / 16.0 +
                                        (double)l / 64.0 + (double)c / 2.0);
    {
        /* p = 1.25: f(p) = 0.2 - 0.1 (0.75 / 1.5) = 0.15; beta = 0.75 f = 0.1125
         * is beta_rel = 0.75 (j = 1.5); c = 2: w = -1/2 between -2/3 and -1/3
         * (k = 0.5); u = 0.1 is below the clamp 0.5: w = sqrt(0.5) (l = sqrt 0.5). */
        double x[4] = {1.25, 0.1125, 2.0, 0.1}, got[2];
        unsigned cl;
        double want = 1.25 + 1.5 / 4.0 + 0.5 / 16.0 + sqrt(0.5) / 64.0;
        assert_ok(ctd_table_eval(t, x, got, &cl));
        assert_int_equal(cl, 8);
        assert_close(got[0], want, 1e-12, 0);
        /* uprime is log-encoded: the stored values interpolate, then exp. */
        assert_close(got[1], exp(want + 0.5), 0, 1e-12);
    }

    t = ctd_file_at(f, 2);
    assert_string_equal(ctd_table_id(t), "const");
    assert_int_equal(ctd_table_meta_count(t), 0);
    assert_ok(ctd_table_axis(t, 0, &ax));
    assert_string_equal(ax.unit, "um");
    assert_int_equal(ax.warp, CTD_WARP_EXPINVPOW);
    assert_true(ax.warp_a == 20.0 && ax.n == 1 && ax.nodes[0] == 0.5);
    assert_int_equal(ctd_table_encoding(t, 0), CTD_ENC_LOG1M);
    assert_true(tval(t, 0) == 0.5);
    {
        double x = 0.5, got;
        assert_ok(ctd_table_eval(t, &x, &got, NULL));
        assert_close(got, 1.0 - exp(-0.5), 0, 1e-15);
    }

    assert_ok(ctd_file_encode(f, &re, &nre));
    assert_int_equal(nre, n);
    assert_memory_equal(re, b, n);
    free(re);
    free(b);
    ctd_file_free(f);
}

/* The file of the spec's annotated hex dump is exactly what libctd writes
 * for that table (spec section 12). */
static void test_golden_dump(void **state)
{
    static const double nodes[] = {0.0, 0.5, 1.0};
    static const char *const ch[] = {"v"};
    char path[512];
    ctd_axis ax = axis_of("s", CTD_WARP_LINEAR, 0.0, 3, nodes);
    ctd_file *f = ctd_file_new(), *g = ctd_file_new();
    ctd_table *t;
    unsigned char *b;
    void *mine;
    size_t n, nmine;
    (void)state;
    snprintf(path, sizeof path, "%s/golden/v1.0-dump.ctd", test_dir());
    b = slurp(path, &n);
    if (b == NULL) {
        print_message("no %s yet; skipped\n", path);
        ctd_file_free(f);
        ctd_file_free(g);
        skip();
    }
    assert_int_equal(n, 268);
    assert_ok(ctd_table_create(&t, "demo", CTD_F32, 1, &ax, 1, ch));
    ctd_table_values(t)[0] = 1.0;
    ctd_table_values(t)[1] = 0.5;
    ctd_table_values(t)[2] = 0.25;
    /* the spec's annotated example file was written by libctd 0.1.0 */
    assert_ok(ctd_table_meta_set(t, "writer", "libctd 0.1.0"));
    assert_ok(ctd_file_add(f, t));
    assert_ok(ctd_file_encode(f, &mine, &nmine));
    assert_int_equal(nmine, n);
    assert_memory_equal(mine, b, n);
    assert_ok(ctd_file_read_mem(g, b, n));
    assert_same_table(ctd_file_at(f, 0), ctd_file_at(g, 0));
    free(mine);
    free(b);
    ctd_file_free(f);
    ctd_file_free(g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_add_replace),
        cmocka_unit_test(test_minor_version),
        cmocka_unit_test(test_cubic_exact),
        cmocka_unit_test(test_cubic_clamp_nan),
        cmocka_unit_test(test_cubic_limiter),
        cmocka_unit_test(test_cubic_round_trip),
        cmocka_unit_test(test_rank5_lookups),
        cmocka_unit_test(test_rank5_round_trip),
        cmocka_unit_test(test_write_atomic),
        cmocka_unit_test(test_write_detail_mode),
        cmocka_unit_test(test_write_threads),
        cmocka_unit_test(test_crc_table),
        cmocka_unit_test(test_limits),
        cmocka_unit_test(test_shape_overflow),
        cmocka_unit_test(test_failed_read_clears),
        cmocka_unit_test(test_clamp_zero_range),
        cmocka_unit_test(test_hostile),
        cmocka_unit_test(test_details),
        cmocka_unit_test(test_golden_small),
        cmocka_unit_test(test_golden_dump),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
