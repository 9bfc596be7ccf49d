/*
 * make_golden.c - writes the golden file tests/golden/v1.0-small.ctd through
 * libctd.  Its contents are described in tests/golden/v1.0-small.txt; the
 * values are dyadic rationals given by closed forms, so every reader can
 * check them exactly without this program.
 *
 * Build and run (from the repository root, after `make`):
 *   cc -std=c99 -Isrc tests/tools/make_golden.c build/libctd.a -lm -lpthread \
 *      -o build/make_golden && build/make_golden tests/golden/v1.0-small.ctd
 */
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static ctd_axis axis(const char *name, const char *unit, int warp, double a, size_t n,
                     const double *nodes)
{
    ctd_axis ax = {0};
    memset(&ax, 0, sizeof ax);
    ax.name = name;
    ax.unit = unit;
    ax.warp = warp;
    ax.warp_a = a;
    ax.n = n;
    ax.nodes = nodes;
    ax.clamp_lo = NAN;
    ax.clamp_hi = NAN;
    ax.rel_axis = -1;
    return ax;
}

static int check(int rc, const char *what)
{
    if (rc != CTD_OK)
        fprintf(stderr, "make_golden: %s: %s\n", what, ctd_strerror(rc));
    return rc;
}

int main(int argc, char **argv)
{
    static const double p_g1[] = {0.25, 0.5, 1.0, 2.0, 4.0};
    double t_g1[] = {0.0, 0.5, 1.0, 3.0, 0.0};
    static const double p_cv[] = {0.5, 1.0, 2.0};
    static const double br_cv[] = {0.25, 0.5, 1.0};
    static const double kx[] = {0.5, 2.0}, ky[] = {0.2, 0.1};
    static const double c_cv[] = {1.5, 3.0};
    static const double u_cv[] = {0.0, 1.0, 4.0, 9.0};
    static const double k_one[] = {0.5};
    static const char *const ch_g1[] = {"g1"};
    static const char *const ch_cv[] = {"scale", "uprime"};
    static const char *const ch_one[] = {"x"};
    ctd_axis ax[4] = {{0}};
    ctd_table *t;
    ctd_file *f;
    double *v;
    size_t i, j, k, l, c;

    if (argc != 2) {
        fprintf(stderr, "usage: make_golden OUT.ctd\n");
        return 2;
    }
    t_g1[4] = INFINITY;
    f = ctd_file_new();
    if (f == NULL)
        return 1;

    /* Table "g1": f64, axes p (log warp) and t (rational warp, last node
     * +inf); value 1 - j/8 + i/64 at node (i, j). */
    ax[0] = axis("p", "1", CTD_WARP_LOG, 0.0, 5, p_g1);
    ax[1] = axis("t", "1", CTD_WARP_RATIONAL, 1.0, 5, t_g1);
    if (check(ctd_table_create(&t, "g1", CTD_F64, 2, ax, 1, ch_g1), "g1"))
        return 1;
    v = ctd_table_values(t);
    for (i = 0; i < 5; i++)
        for (j = 0; j < 5; j++)
            v[i * 5 + j] = 1.0 - (double)j / 8.0 + (double)i / 64.0;
    if (check(ctd_table_meta_set(t, "writer", "ctd tests/tools/make_golden.c"), "meta") ||
        check(ctd_table_meta_set(t, "command", "build/make_golden tests/golden/v1.0-small.ctd"),
              "meta") ||
        check(ctd_table_meta_set(t, "note", "values are 1 - j/8 + i/64 at node (i, j)"), "meta") ||
        check(ctd_table_meta_set(t, "utf8", "\xce\xb2 \xe2\x89\xa4 1 \xe2\x80\x94 \xe2\x9c\x93"),
              "meta") ||
        check(ctd_file_add(f, t), "add g1"))
        return 1;

    /* Table "conv": f32, rank 4, axis beta_rel relative to p through the
     * knots (0.5, 0.2), (2, 0.1); axis u clamped to [0.5, 8].  Stored value
     * i + j/4 + k/16 + l/64 + c/2 at node (i, j, k, l), channel c; channel 1
     * ("uprime") has the log encoding, so its value is exp(stored). */
    ax[0] = axis("p", "1", CTD_WARP_LINEAR, 0.0, 3, p_cv);
    ax[1] = axis("beta_rel", "1", CTD_WARP_LINEAR, 0.0, 3, br_cv);
    ax[1].rel_axis = 0;
    ax[1].rel_n = 2;
    ax[1].rel_x = kx;
    ax[1].rel_y = ky;
    ax[2] = axis("c", "1", CTD_WARP_RECIPROCAL, 0.0, 2, c_cv);
    ax[3] = axis("u", "1", CTD_WARP_POW, 0.5, 4, u_cv);
    ax[3].clamp_lo = 0.5;
    ax[3].clamp_hi = 8.0;
    if (check(ctd_table_create(&t, "conv", CTD_F32, 4, ax, 2, ch_cv), "conv") ||
        check(ctd_table_set_encoding(t, 1, CTD_ENC_LOG), "encoding"))
        return 1;
    v = ctd_table_values(t);
    for (i = 0; i < 3; i++)
        for (j = 0; j < 3; j++)
            for (k = 0; k < 2; k++)
                for (l = 0; l < 4; l++)
                    for (c = 0; c < 2; c++)
                        v[(((i * 3 + j) * 2 + k) * 4 + l) * 2 + c] =
                            (double)i + (double)j / 4.0 + (double)k / 16.0 +
                            (double)l / 64.0 + (double)c / 2.0;
    if (check(ctd_table_meta_set(t, "method", "closed form (golden file)"), "meta") ||
        check(ctd_table_meta_set(t, "writer", "ctd tests/tools/make_golden.c"), "meta") ||
        check(ctd_file_add(f, t), "add conv"))
        return 1;

    /* Table "const": f64, one axis with a single node, no metadata; its
     * channel has the log1m encoding: stored 0.5, value 1 - exp(-0.5). */
    ax[0] = axis("k", "um", CTD_WARP_EXPINVPOW, 20.0, 1, k_one);
    if (check(ctd_table_create(&t, "const", CTD_F64, 1, ax, 1, ch_one), "const") ||
        check(ctd_table_set_encoding(t, 0, CTD_ENC_LOG1M), "encoding"))
        return 1;
    ctd_table_values(t)[0] = 0.5;
    if (check(ctd_file_add(f, t), "add const"))
        return 1;

    if (check(ctd_file_write(f, argv[1], NULL, 0), argv[1]))
        return 1;
    ctd_file_free(f);
    return 0;
}
