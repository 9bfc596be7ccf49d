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
#include "bench_util.h"
#include "ctd.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* One run of n lookups of table kind k (0 g1, 1 renorm, 2 conv) at points in
 * every preset's range; returns ns per lookup, adds the values to *sum. */
static double run(const ctd_table *t, int k, long n, double *sum)
{
    double o[3] = {0, 0, 0}, acc = 0.0, t0;
    unsigned cl;
    long i;
    uint64_t rng_state = 88172645463325252ULL;
    t0 = bench_cpu();
    for (i = 0; i < n; i++) {
        if (k == 0) {
            double p = 0.1 + 4.8 * bench_rnd(&rng_state);
            ctd_g1_lookup(t, p, 3.0 * bench_rnd(&rng_state), o, &cl);
            acc += o[0];
        } else if (k == 1) {
            double s = 0.99 * bench_rnd(&rng_state), b = 0.2 + 50.0 * bench_rnd(&rng_state);
            ctd_renorm_lookup(t, s, b, 1.1 + 1.9 * bench_rnd(&rng_state), o, &cl);
            acc += o[0];
        } else {
            double p = 0.3 + 2.5 * bench_rnd(&rng_state), beta = 0.005 + 0.1 * bench_rnd(&rng_state), c = 1.1 + 1.9 * bench_rnd(&rng_state);
            ctd_conv_lookup(t, p, beta, c, 50.0 * bench_rnd(&rng_state), o, &cl);
            acc += o[0] + o[1];
        }
    }
    *sum = acc;
    return (bench_cpu() - t0) * 1e9 / (double)n;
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
        qsort(ns, 7, sizeof ns[0], bench_cmp_double);
        printf("  ctd_%s_lookup %8.1f ns  (min %6.1f, max %6.1f)  checksum %.10g\n", ids[k], ns[3],
               ns[0], ns[6], sum);
    }
    ctd_file_free(f);
    return 0;
}
