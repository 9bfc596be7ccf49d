/*
 * bench_lookup_file.c - thread CPU time per typed lookup (ctd_g1_lookup,
 * ctd_renorm_lookup, ctd_conv_lookup) of the tables of one file, at the same
 * seeded random points for every build, median of 7 runs of N lookups.
 *
 *     build/bench/bench_lookup_file [FILE [N]]   (default tables/ctd-default.ctd, 2000000)
 *
 * It compiles against any libctd from 0.2 on, so two builds can be compared on
 * one file, in turn, in one run:
 *
 *     cc -O2 -std=c99 -I$OLD/src bench/bench_lookup_file.c $OLD/build/libctd.a -lm -lpthread -o old
 *     for r in 1 2 3; do ./old FILE; build/bench/bench_lookup_file FILE; done
 *
 * The checksums printed must agree between builds (same values); for
 * instruction counts, run it under valgrind --tool=callgrind
 * --toggle-collect=ctd_g1_lookup (or _renorm_, _conv_).
 */
#define _POSIX_C_SOURCE 200809L
#include "ctd.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static unsigned long long rng_state;

static double rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}

static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One run of n lookups of table kind k (0 g1, 1 renorm, 2 conv) at points in
 * every preset's range; returns ns per lookup, adds the values to *sum. */
static double run(const ctd_table *t, int k, long n, double *sum)
{
    double o[3] = {0, 0, 0}, acc = 0.0, t0;
    unsigned cl;
    long i;
    rng_state = 88172645463325252ULL;
    t0 = cpu();
    for (i = 0; i < n; i++) {
        if (k == 0) {
            double p = 0.1 + 4.8 * rnd();
            ctd_g1_lookup(t, p, 3.0 * rnd(), o, &cl);
            acc += o[0];
        } else if (k == 1) {
            double s = 0.99 * rnd(), b = 0.2 + 50.0 * rnd();
            ctd_renorm_lookup(t, s, b, 1.1 + 1.9 * rnd(), o, &cl);
            acc += o[0];
        } else {
            double p = 0.3 + 2.5 * rnd(), beta = 0.005 + 0.1 * rnd(), c = 1.1 + 1.9 * rnd();
            ctd_conv_lookup(t, p, beta, c, 50.0 * rnd(), o, &cl);
            acc += o[0] + o[1];
        }
    }
    *sum = acc;
    return (cpu() - t0) * 1e9 / (double)n;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    static const char *const ids[3] = {"g1", "renorm", "conv"};
    const char *path = argc > 1 ? argv[1] : "tables/ctd-default.ctd";
    long n = argc > 2 ? atol(argv[2]) : 2000000;
    ctd_file *f = ctd_file_new();
    int k, r;
    if (f == NULL || n <= 0 || ctd_file_read(f, path) != CTD_OK) {
        fprintf(stderr, "bench_lookup_file: cannot read %s (%s)\n", path,
                f ? ctd_file_detail(f) : "out of memory");
        ctd_file_free(f);
        return 1;
    }
    printf("%s, libctd %s, %ld lookups per run, median of 7 runs (thread CPU time)\n", path,
           ctd_version(), n);
    for (k = 0; k < 3; k++) {
        const ctd_table *t = ctd_file_get(f, ids[k]);
        double ns[7], sum = 0.0;
        if (t == NULL)
            continue;
        for (r = 0; r < 7; r++)
            ns[r] = run(t, k, n, &sum);
        qsort(ns, 7, sizeof ns[0], cmp);
        printf("  ctd_%s_lookup %8.1f ns  (min %6.1f, max %6.1f)  checksum %.10g\n", ids[k], ns[3],
               ns[0], ns[6], sum);
    }
    ctd_file_free(f);
    return 0;
}
