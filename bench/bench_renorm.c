/*
 * bench_renorm.c - speed of table renorm: generation of the hp17 grid
 * (10^6 exact values) on 1 and 2 threads, lookups in the hp17, default and
 * compact tables, and the direct evaluator ctd_sigma_rel2 at tol 1e-6 and
 * 1e-12 (random points of the HP17 domain, and the hard corner s -> 1).
 * Every number is the median of repeated runs; "cpu" is process CPU time,
 * which a busy machine inflates far less than wall time.  Usage:
 * bench_renorm [reps]
 */
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* CPU time of this process (all threads): on a loaded machine wall time
 * overstates the cost, CPU time does not (it still includes cache effects). */
static double cpu(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static uint64_t rng = 12345;
static double urand(void)
{
    uint64_t z = (rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static double last_cpu;

static ctd_table *generate(const char *range, int threads, double *seconds)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    double t0, c0;
    int rc;
    ctd_gen_opts_init(&o);
    o.range = range;
    o.threads = threads;
    t0 = now();
    c0 = cpu();
    rc = ctd_generate("renorm", &o, &t);
    *seconds = now() - t0;
    last_cpu = cpu() - c0;
    if (rc != CTD_OK) {
        fprintf(stderr, "ctd_generate(renorm, %s): %s\n", range, ctd_strerror(rc));
        exit(1);
    }
    return t;
}

#define NPTS 200000

static double pts[NPTS][3];
static volatile double sink;

/* Points: s uniform in [0, 0.99], b log-uniform in [0.1, 1000], c
 * reciprocal-uniform in [1.01, 101] (HP17's spacing), or the corner. */
static void make_points(int corner)
{
    size_t i;
    for (i = 0; i < NPTS; i++) {
        pts[i][0] = corner ? 1.0 - pow(10.0, -2.0 - 10.0 * urand()) : 0.99 * urand();
        pts[i][1] = 0.1 * pow(1e4, urand());
        pts[i][2] = 1.0 / (1.0 / 1.01 - urand() * (1.0 / 1.01 - 1.0 / 101.0));
    }
}

static double med_cpu;

static double lookup_ns(const ctd_table *t, int reps)
{
    double r[64], rc[64], acc = 0.0;
    int k;
    for (k = 0; k < reps; k++) {
        double t0 = now(), c0 = cpu(), v;
        size_t i;
        for (i = 0; i < NPTS; i++) {
            ctd_renorm_eval(t, pts[i][0], pts[i][1], pts[i][2], 0, &v, NULL);
            acc += v;
        }
        r[k] = (now() - t0) / NPTS * 1e9;
        rc[k] = (cpu() - c0) / NPTS * 1e9;
    }
    sink = acc;
    med_cpu = median(rc, reps);
    return median(r, reps);
}

static double direct_us(double tol, int reps, size_t n)
{
    double r[64], rc[64], acc = 0.0;
    int k;
    for (k = 0; k < reps; k++) {
        double t0 = now(), c0 = cpu(), v;
        size_t i;
        for (i = 0; i < n; i++) {
            ctd_sigma_rel2(pts[i][0], pts[i][1], pts[i][2], tol, &v);
            acc += v;
        }
        r[k] = (now() - t0) / (double)n * 1e6;
        rc[k] = (cpu() - c0) / (double)n * 1e6;
    }
    sink = acc;
    med_cpu = median(rc, reps);
    return median(r, reps);
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 5, k, th;
    const char *ranges[3] = {"hp17", "default", "compact"};
    ctd_table *tab[3];
    double gen[3], r[64];

    if (reps < 1 || reps > 63)
        reps = 5;
    printf("bench_renorm: medians of %d runs\n", reps);
    for (th = 1; th <= 2; th++) {
        double rc[64];
        for (k = 0; k < reps; k++) {
            ctd_table *t = generate("hp17", th, &r[k]);
            rc[k] = last_cpu;
            ctd_table_free(t);
        }
        printf("generate hp17 (10^6 values, tol 1e-12), %d thread%s: %.3f s wall, "
               "%.3f s cpu\n", th, th > 1 ? "s" : "", median(r, reps), median(rc, reps));
    }
    for (k = 0; k < 3; k++) {
        tab[k] = generate(ranges[k], 0, &gen[k]);
        printf("generate %-7s (%zu values, all CPUs): %.3f s, max abs error %s\n", ranges[k],
               ctd_table_value_count(tab[k]), gen[k],
               ctd_table_meta_get(tab[k], "error.max_abs.sigma_rel2"));
    }
    make_points(0);
    for (k = 0; k < 3; k++) {
        double w = lookup_ns(tab[k], reps);
        printf("lookup %-7s: %.1f ns wall, %.1f ns cpu (random points of the HP17 domain)\n",
               ranges[k], w, med_cpu);
    }
    for (k = 0; k < 2; k++) {
        double tol = k ? 1e-12 : 1e-6, w = direct_us(tol, reps, NPTS / 10);
        printf("direct tol %-5g: %.3f us wall, %.3f us cpu (same points)\n", tol, w, med_cpu);
    }
    make_points(1);
    for (k = 0; k < 2; k++) {
        double tol = k ? 1e-12 : 1e-6, w = direct_us(tol, reps, NPTS / 20);
        printf("direct tol %-5g: %.3f us wall, %.3f us cpu (corner: 1 - s in [1e-12, 1e-2])\n",
               tol, w, med_cpu);
    }
    /* Error against size: the compact preset's counts scaled by f on every
     * axis (multilinear error ~ f^-2, size ~ f^3). */
    for (k = 0; k < 3; k++) {
        static const double f[3] = {1.0, 1.5, 2.0};
        ctd_axis_override ov[3];
        ctd_gen_opts o;
        ctd_table *t = NULL;
        int d;
        ctd_gen_opts_init(&o);
        o.range = "compact";
        for (d = 0; d < 3; d++) {
            ctd_axis a;
            ctd_table_axis(tab[2], d, &a);
            ov[d].name = a.name;
            ov[d].lo = ov[d].hi = NAN;
            ov[d].n = (size_t)ceil((double)(a.n - 1) * f[k]) + 1;
            ov[d].warp = -1;
            ov[d].warp_a = 0.0;
        }
        o.overrides = ov;
        o.n_overrides = 3;
        if (ctd_generate("renorm", &o, &t) == CTD_OK)
            printf("compact x%.1f per axis (%zu x %zu x %zu = %zu values): max abs error %s\n",
                   f[k], ov[0].n, ov[1].n, ov[2].n, ctd_table_value_count(t),
                   ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
        ctd_table_free(t);
    }
    for (k = 0; k < 3; k++)
        ctd_table_free(tab[k]);
    return 0;
}
