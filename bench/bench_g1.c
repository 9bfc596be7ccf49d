/*
 * bench_g1.c - speed of the g1 direct evaluation, of generating the hp17
 * layout, and of lookups from the default and compact tables.  Prints the
 * median of repeated runs.  Usage: bench_g1 [threads]  (default 2).
 *
 * bench_g1 --sweep RANGE NP NT [threads] generates table g1 of RANGE with
 * NP p nodes and NT t nodes and prints its measured interpolation error
 * (how the presets in src/physics/g1.c were chosen; docs/g1.md).
 * bench_g1 --lookup RANGE only times lookups (for a profiler:
 * perf record build/bench/bench_g1 --lookup compact).
 */
#define _POSIX_C_SOURCE 200809L
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Wall clock (for multi-threaded generation) and this thread's CPU time
 * (for single-threaded loops: robust against a loaded machine). */
static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double pcpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* splitmix64 -> [0, 1) */
static double rnd(unsigned long long *s)
{
    unsigned long long z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

#define NQ 4096
#define REPS 7

static int sweep(int argc, char **argv)
{
    ctd_gen_opts o;
    ctd_axis_override ov[2];
    ctd_table *t = NULL;
    double t0;
    int rc;
    if (argc < 5) {
        fprintf(stderr, "usage: bench_g1 --sweep RANGE NP NT [threads]\n");
        return 2;
    }
    memset(ov, 0, sizeof ov);
    ov[0].name = "p";
    ov[1].name = "t";
    ov[0].lo = ov[0].hi = ov[1].lo = ov[1].hi = NAN;
    ov[0].warp = ov[1].warp = -1;
    ov[0].n = (size_t)atoi(argv[3]);
    ov[1].n = (size_t)atoi(argv[4]);
    ctd_gen_opts_init(&o);
    o.range = argv[2];
    o.threads = argc > 5 ? atoi(argv[5]) : 2;
    o.n_overrides = 2;
    o.overrides = ov;
    t0 = now();
    if ((rc = ctd_generate("g1", &o, &t)) != CTD_OK) {
        fprintf(stderr, "generation failed: %s\n", ctd_strerror(rc));
        return 1;
    }
    printf("g1 %s %s x %s: %lu values, max abs error %s at %s (%s points), %.2f s\n", argv[2],
           argv[3], argv[4], (unsigned long)ctd_table_value_count(t),
           ctd_table_meta_get(t, "error.max_abs.g1"), ctd_table_meta_get(t, "error.worst"),
           ctd_table_meta_get(t, "error.points"), now() - t0);
    ctd_table_free(t);
    return 0;
}

int main(int argc, char **argv)
{
    int threads;
    double ps[NQ], ts[NQ], times[REPS], sink = 0.0;
    unsigned long long seed = 12345;
    int i, r;
    const char *ranges[2];

    ranges[0] = "default";
    ranges[1] = "compact";
    if (argc > 1 && strcmp(argv[1], "--sweep") == 0)
        return sweep(argc, argv);
    if (argc > 2 && strcmp(argv[1], "--lookup") == 0) {
        ranges[0] = argv[2];
        ranges[1] = NULL;
        threads = 2;
    } else {
        threads = argc > 1 ? atoi(argv[1]) : 2;
    }

    if (ranges[1] == NULL)
        goto lookups;
    /* Calibration of the machine: one libm exp, and a lookup from an
     * all-linear 100 x 100 table (the floor set by ctd_table_eval). */
    for (i = 0; i < NQ; i++)
        ps[i] = rnd(&seed);
    for (r = 0; r < REPS; r++) {
        double t0 = cpu();
        int k;
        for (k = 0; k < 200; k++)
            for (i = 0; i < NQ; i++)
                sink += exp(ps[i] + (double)k * 1e-3);
        times[r] = (cpu() - t0) / (200.0 * NQ);
    }
    printf("calibration: libm exp median %.1f ns\n", median(times, REPS) * 1e9);
    {
        double n0[100], x[2], v;
        const char *ch[1] = {"c"};
        ctd_axis ax[2] = {{0}};
        ctd_table *lt = NULL;
        memset(ax, 0, sizeof ax);
        for (i = 0; i < 100; i++)
            n0[i] = (double)i;
        ax[0].name = "a";
        ax[0].unit = "1";
        ax[0].warp = CTD_WARP_LINEAR;
        ax[0].n = 100;
        ax[0].nodes = n0;
        ax[0].clamp_lo = ax[0].clamp_hi = NAN;
        ax[1] = ax[0];
        ax[1].name = "b";
        if (ctd_table_create(&lt, "lin", CTD_F64, 2, ax, 1, ch) == CTD_OK) {
            for (r = 0; r < REPS; r++) {
                double t0 = cpu();
                int k;
                for (k = 0; k < 100; k++)
                    for (i = 0; i < NQ; i++) {
                        x[0] = 99.0 * ps[i];
                        x[1] = 99.0 * ps[(i + 1) % NQ];
                        ctd_table_eval(lt, x, &v, NULL);
                        sink += v;
                    }
                times[r] = (cpu() - t0) / (100.0 * NQ);
            }
            printf("calibration: ctd_table_eval on a linear 100 x 100 table median %.1f ns\n",
                   median(times, REPS) * 1e9);
            ctd_table_free(lt);
        }
    }

    /* Direct evaluation on random (p, t): p log-uniform in [0.05, 5],
     * t log-uniform in [1e-3, 1e9] (covers the quadrature, small-t and
     * asymptotic branches). */
    for (i = 0; i < NQ; i++) {
        ps[i] = 0.05 * exp(rnd(&seed) * log(100.0));
        ts[i] = 1e-3 * exp(rnd(&seed) * log(1e12));
    }
    for (r = 0; r < REPS; r++) {
        double t0 = cpu();
        for (i = 0; i < 1024; i++) {
            double v;
            ctd_g1_direct(ts[i], ps[i], &v);
            sink += v;
        }
        times[r] = (cpu() - t0) / 1024.0;
    }
    printf("g1 direct, random p in [0.05,5], t in [1e-3,1e9]: median %.2f us/eval\n",
           median(times, REPS) * 1e6);
    /* the quadrature branch only: t in [0.3, 1e7] */
    for (r = 0; r < REPS; r++) {
        double t0 = cpu();
        for (i = 0; i < 1024; i++) {
            double v, t = 0.3 * exp(log(1e7 / 0.3) * (double)i / 1024.0);
            ctd_g1_direct(t, ps[i], &v);
            sink += v;
        }
        times[r] = (cpu() - t0) / 1024.0;
    }
    printf("g1 direct, quadrature branch (t in [0.3,1e7]):    median %.2f us/eval\n",
           median(times, REPS) * 1e6);

    /* hp17 layout generation (values + error measurement) */
    for (r = 0; r < 3; r++) {
        ctd_gen_opts o;
        ctd_table *t = NULL;
        double t0, c0 = pcpu();
        ctd_gen_opts_init(&o);
        o.range = "hp17";
        o.threads = threads;
        t0 = now();
        if (ctd_generate("g1", &o, &t) != CTD_OK) {
            fprintf(stderr, "hp17 generation failed\n");
            return 1;
        }
        times[r] = now() - t0;
        times[3 + r] = pcpu() - c0;
        if (r == 0)
            printf("hp17 table: max abs interpolation error %s (%s points)\n",
                   ctd_table_meta_get(t, "error.max_abs.g1"), ctd_table_meta_get(t, "error.points"));
        ctd_table_free(t);
    }
    printf("hp17 generation incl. error measurement (2e5 direct evaluations), %d threads: "
           "median wall %.3f s, CPU %.3f s\n", threads, median(times, 3), median(times + 3, 3));

lookups:
    for (i = 0; i < NQ; i++) { /* the same kind of points as above */
        ps[i] = 0.05 * exp(rnd(&seed) * log(100.0));
        ts[i] = 1e-3 * exp(rnd(&seed) * log(1e12));
    }
    for (i = 0; i < 2 && ranges[i] != NULL; i++) {
        ctd_gen_opts o;
        ctd_table *t = NULL;
        double t0;
        ctd_gen_opts_init(&o);
        o.range = ranges[i];
        o.threads = threads;
        t0 = now();
        if (ctd_generate("g1", &o, &t) != CTD_OK) {
            fprintf(stderr, "%s generation failed\n", ranges[i]);
            return 1;
        }
        printf("%s table: %lu values, generated in %.2f s, max abs error %s\n", ranges[i],
               (unsigned long)ctd_table_value_count(t), now() - t0,
               ctd_table_meta_get(t, "error.max_abs.g1"));
        for (r = 0; r < REPS; r++) {
            int k, rep;
            double t1 = cpu();
            for (rep = 0; rep < 100; rep++)
                for (k = 0; k < NQ; k++) {
                    double v;
                    ctd_g1_eval(t, ps[k], ts[k], 0, &v, NULL);
                    sink += v;
                }
            times[r] = (cpu() - t1) / (100.0 * NQ);
        }
        printf("%s table lookup (ctd_g1_eval): median %.1f ns\n", ranges[i],
               median(times, REPS) * 1e9);
        ctd_table_free(t);
    }
    if (sink == 42.0)
        printf("\n");
    return 0;
}
