/*
 * ctd_test.h - shared helpers for the cmocka tests.
 * cmocka 1.1.5 has no assert_double_equal: assert_close() checks
 * |got - want| <= abs_tol + rel_tol * |want| and prints both on failure.
 */
#ifndef CTD_TEST_H
#define CTD_TEST_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "ctd.h"

#define assert_close(got, want, abs_tol, rel_tol)                                   \
    do {                                                                            \
        double g_ = (got), w_ = (want);                                             \
        double tol_ = (abs_tol) + (rel_tol) * fabs(w_);                             \
        if (!(fabs(g_ - w_) <= tol_)) {                                             \
            print_error("%s = %.17g, want %.17g (|diff| %.3g > tol %.3g)\n", #got, \
                        g_, w_, fabs(g_ - w_), tol_);                               \
            fail();                                                                 \
        }                                                                           \
    } while (0)

#define assert_ok(expr)                                                              \
    do {                                                                             \
        int rc_ = (expr);                                                            \
        if (rc_ != CTD_OK) {                                                         \
            print_error("%s returned %d (%s)\n", #expr, rc_, ctd_strerror(rc_));     \
            fail();                                                                  \
        }                                                                            \
    } while (0)

/* The seed of one test's random stream: the 64-bit FNV-1a hash of the
 * test's name, mixed with base by splitmix64's finaliser; never 0 (an
 * xorshift stream cannot start from 0).  A test reseeded from its own
 * name draws the same points whichever tests ran before it, alone or not. */
static inline uint64_t test_seed(uint64_t base, const char *name)
{
    uint64_t h = 0xCBF29CE484222325ull, z;
    for (; *name != '\0'; name++)
        h = (h ^ (unsigned char)*name) * 0x100000001B3ull;
    z = base + h * 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return z != 0 ? z : 0x9E3779B97F4A7C15ull;
}

/* An entry of a cmocka test list whose state is the test's name, for a
 * per-test set-up that reseeds the file's stream from it:
 *     static int reseed(void **state)
 *     { rng_state = test_seed(BASE, (const char *)*state); return 0; } */
#define SEEDED_TEST(f, setup) \
    cmocka_unit_test_prestate_setup_teardown(f, setup, NULL, (void *)(uintptr_t)#f)

/* With CTD_TEST_FILTER set (a glob of test names, "test_cubic*"), the next
 * cmocka_run_group_tests runs only the tests it matches. */
static inline void test_filter_from_env(void)
{
    const char *f = getenv("CTD_TEST_FILTER");
    if (f != NULL && *f != '\0')
        cmocka_set_test_filter(f);
}

/* Value i of a table as double, however the table holds its values (an
 * f32 table read or generated holds float: ctd_table_values_const() is
 * NULL for it). */
static inline double tval(const ctd_table *t, size_t i)
{
    double v = NAN;
    if (ctd_table_values_copy(t, i, 1, &v) != CTD_OK)
        fail();
    return v;
}

/* Every value of a table as double: a copy, valid until the fourth next
 * call (a ring of four, so that a test can compare two tables' values
 * without freeing anything). */
static inline const double *tvals(const ctd_table *t)
{
    static double *ring[4];
    static unsigned next;
    double **slot = &ring[next++ % 4u];
    size_t n = ctd_table_value_count(t);
    free(*slot);
    *slot = (double *)malloc((n ? n : 1) * sizeof(double));
    if (*slot == NULL || ctd_table_values_copy(t, 0, n, *slot) != CTD_OK)
        fail();
    return *slot;
}

/* An absolute axis of unit "1" whose clamp range is the node range. */
static inline ctd_axis axis_of(const char *name, int warp, double a, size_t n,
                               const double *nodes)
{
    ctd_axis ax = {0};
    memset(&ax, 0, sizeof ax);
    ax.name = name;
    ax.unit = "1";
    ax.warp = warp;
    ax.warp_a = a;
    ax.n = n;
    ax.nodes = nodes;
    ax.clamp_lo = NAN;
    ax.clamp_hi = NAN;
    ax.rel_axis = -1;
    return ax;
}

/* Generates table id with the given range, threads, tolerance and overrides;
 * fails the test unless that succeeds. */
static inline ctd_table *gen_table(const char *id, const char *range, int threads, double tol,
                                   size_t nov, const ctd_axis_override *ov)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    ctd_gen_opts_init(&o);
    o.range = range;
    o.threads = threads;
    o.tol = tol;
    o.n_overrides = nov;
    o.overrides = ov;
    assert_ok(ctd_generate(id, &o, &t));
    assert_non_null(t);
    return t;
}

/* Table id of the compact range with the overrides, every overridden axis
 * of interpolation order interp (1 or 3); a status, for group set-ups. */
static inline int gen_compact_interp(const char *id, int interp, size_t nov,
                                     ctd_axis_override *ov, ctd_table **out)
{
    ctd_gen_opts o;
    size_t i;
    for (i = 0; i < nov; i++)
        ov[i].interp = interp;
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.n_overrides = nov;
    o.overrides = ov;
    return ctd_generate(id, &o, out);
}

#endif
