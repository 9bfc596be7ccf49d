/*
 * bench_conv.c - speed of table conv.
 *
 *   build/bench/bench_conv [lookup] [hp17] [exact] [fit] [threads]
 *
 * lookup: median over 7 runs of ns per ctd_conv_eval (1e6 pseudo-random
 *         points in a small exact table; the lookup cost does not depend on
 *         the grid size beyond the axis searches).  Timed with the calling
 *         thread's CPU clock, so a loaded machine does not inflate it.
 * hp17:   wall time of `--method hp17 --range hp17` (one run: it is long).
 * exact:  wall time of `--method exact --range hp17` (one run).
 * fit:    thread CPU time per call of the 1000-sample fit
 *         (ctd__conv_fit_samples) on exact C of six cells, median of 7 x 50.
 * Both print process CPU time, split by generator stage (the progress
 * callback marks where each stage starts; the last one runs to the end).
 * Also prints the peak resident set size.  Default: lookup only.
 */
#define _POSIX_C_SOURCE 200809L
#include "physics/conv.h"
#include "ctd.h"
#include "numerics/zonal.h"

#include <math.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static void bench_lookup(int threads)
{
    ctd_axis_override ov[4];
    static const char *names[4] = {"p", "beta", "c", "u"};
    static const double lo[4] = {0.4, 0.01, 1.02, 0.0}, hi[4] = {4.0, 0.3, 3.02, 100.0};
    static const size_t n[4] = {4, 4, 3, 12};
    ctd_gen_opts o;
    ctd_table *t;
    double runs[7], sink = 0.0, *pts;
    const size_t N = 1000000;
    size_t i;
    int a, r, rc;
    unsigned long long s = 12345;

    for (a = 0; a < 4; a++) {
        ov[a].name = names[a];
        ov[a].lo = lo[a];
        ov[a].hi = hi[a];
        ov[a].n = n[a];
        ov[a].warp = -1;
        ov[a].interp = 0;
        ov[a].warp_a = 0.0;
    }
    ctd_gen_opts_init(&o);
    o.range = "compact";
    o.threads = threads;
    o.n_overrides = 4;
    o.overrides = ov;
    if ((rc = ctd_generate("conv", &o, &t)) != CTD_OK) {
        printf("lookup: generate failed: %s\n", ctd_strerror(rc));
        return;
    }
    pts = malloc(4 * N * sizeof(double));
    if (pts == NULL)
        return;
    for (i = 0; i < 4 * N; i++) {
        double u01;
        s = s * 6364136223846793005ull + 1442695040888963407ull;
        u01 = (double)(s >> 11) / 9007199254740992.0;
        a = (int)(i % 4);
        pts[i] = lo[a] + (hi[a] - lo[a]) * u01;
    }
    for (r = 0; r < 7; r++) {
        double t0 = cpu_now(), out[3];
        for (i = 0; i < N; i++) {
            ctd_conv_eval(t, pts[4 * i], pts[4 * i + 1], pts[4 * i + 2], pts[4 * i + 3], 0, out,
                          NULL);
            sink += out[1];
        }
        runs[r] = (cpu_now() - t0) / (double)N * 1e9;
    }
    qsort(runs, 7, sizeof runs[0], cmp);
    {
        /* the same points through ctd_table_eval alone: the share of the
         * generic multilinear lookup in the cost above */
        double raw[7];
        for (r = 0; r < 7; r++) {
            double t0 = cpu_now(), out[3];
            for (i = 0; i < N; i++) {
                ctd_table_eval(t, pts + 4 * i, out, NULL);
                sink += out[1];
            }
            raw[r] = (cpu_now() - t0) / (double)N * 1e9;
        }
        qsort(raw, 7, sizeof raw[0], cmp);
        printf("lookup: ctd_table_eval median %.1f ns (thread CPU time)\n", raw[3]);
    }
    printf("lookup: ctd_conv_eval median %.1f ns (thread CPU time) (min %.1f, max %.1f) over 7 x %lu points "
           "(checksum %.6g)\n",
           runs[3], runs[0], runs[6], (unsigned long)N, sink);
    free(pts);
    ctd_table_free(t);
}

static double proc_cpu(void)
{
    struct timespec pc;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &pc);
    return (double)pc.tv_sec + 1e-9 * (double)pc.tv_nsec;
}

/* Per-stage process CPU time, from the progress callback (which runs on the
 * calling thread): a stage ends when the next one reports. */
typedef struct stage_log {
    const char *name[16];
    double cpu0[16], wall0[16];
    int n;
} stage_log;

static void on_progress(void *user, const char *stage, double fraction)
{
    stage_log *s = user;
    (void)fraction;
    if (stage == NULL || (s->n > 0 && strcmp(s->name[s->n - 1], stage) == 0) || s->n >= 15)
        return;
    s->name[s->n] = stage;
    s->cpu0[s->n] = proc_cpu();
    s->wall0[s->n] = now();
    s->n++;
}

static void bench_gen(const char *method, int threads)
{
    stage_log sl;
    ctd_gen_opts o;
    ctd_table *t = NULL;
    double t0;
    int rc;
    ctd_gen_opts_init(&o);
    o.range = "hp17";
    o.method = method;
    o.threads = threads;
    sl.n = 0;
    o.progress = on_progress;
    o.progress_user = &sl;
    {
        double c0 = proc_cpu(), c1, t1;
        int k;
        t0 = now();
        rc = ctd_generate("conv", &o, &t);
        c1 = proc_cpu();
        t1 = now();
        printf("generate conv --method %s --range hp17, threads %d: %s, %.1f s wall, "
               "%.1f s CPU\n", method, threads, ctd_strerror(rc), t1 - t0, c1 - c0);
        for (k = 0; k < sl.n; k++)
            printf("  stage %-40s %6.1f s CPU %6.1f s wall\n", sl.name[k],
                   (k + 1 < sl.n ? sl.cpu0[k + 1] : c1) - sl.cpu0[k],
                   (k + 1 < sl.n ? sl.wall0[k + 1] : t1) - sl.wall0[k]);
    }
    if (rc == CTD_OK)
        printf("  zonal_degrees: %s\n  error.max_abs.uprime: %s\n",
               ctd_table_meta_get(t, "zonal_degrees"),
               ctd_table_meta_get(t, "error.max_abs.uprime"));
    ctd_table_free(t);
}

static void bench_fit(void)
{
    static const double cells[6][4] = {{5.0, 0.0029, 3.02, 100.0}, {1.0, 0.05, 2.0, 1.0},
                                       {0.4, 0.1, 1.5, 0.2},       {2.0, 0.2, 3.0, 10.0},
                                       {0.2, 0.01, 1.02, 0.05},    {1.4, 0.02, 1.22, 30.0}};
    double *s = malloc(2 * 4097 * sizeof(double)), *d, sh[CTD__CONV_NFIT], ch[CTD__CONV_NFIT];
    double *C = malloc(6 * CTD__CONV_NFIT * sizeof(double)), runs[7], sink = 0.0;
    int i, q, r, k;
    if (s == NULL || C == NULL) {
        free(s);
        free(C);
        return;
    }
    d = s + 4097;
    for (q = 0; q < CTD__CONV_NFIT; q++) {
        double dd = (double)q / CTD__CONV_NFIT;
        sh[q] = 1.0 - dd;
        ch[q] = sqrt(dd * (2.0 - dd));
    }
    for (i = 0; i < 6; i++) {
        int ls, ld;
        if (ctd__conv_coefs_S(cells[i][2], cells[i][3], 4096, s, &ls) != CTD_OK ||
            ctd__conv_coefs_D(cells[i][0], cells[i][1], 4096, d, &ld) != CTD_OK)
            return;
        for (q = 0; q < CTD__CONV_NFIT; q++)
            C[i * CTD__CONV_NFIT + q] = ctd__zonal_conv(s, d, ls < ld ? ls : ld, ch[q]);
    }
    for (r = 0; r < 7; r++) {
        double t0 = cpu_now();
        for (k = 0; k < 50; k++)
            for (i = 0; i < 6; i++) {
                double sc, up, re;
                ctd__conv_fit_samples(CTD__CONV_NFIT, sh, C + i * CTD__CONV_NFIT, cells[i][2], &sc,
                                      &up, &re);
                sink += up;
            }
        runs[r] = (cpu_now() - t0) / 300.0 * 1e6;
    }
    qsort(runs, 7, sizeof runs[0], cmp);
    printf("fit: ctd__conv_fit_samples median %.1f us per call (thread CPU time; min %.1f, "
           "max %.1f; checksum %.6g)\n",
           runs[3], runs[0], runs[6], sink);
    free(s);
    free(C);
}

int main(int argc, char **argv)
{
    int i, threads = 2, any = 0;
    struct rusage ru;
    for (i = 1; i < argc; i++)
        if (argv[i][0] >= '0' && argv[i][0] <= '9')
            threads = atoi(argv[i]);
    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "lookup") == 0)
            bench_lookup(threads), any = 1;
        else if (strcmp(argv[i], "hp17") == 0)
            bench_gen("hp17", threads), any = 1;
        else if (strcmp(argv[i], "exact") == 0)
            bench_gen("exact", threads), any = 1;
        else if (strcmp(argv[i], "fit") == 0)
            bench_fit(), any = 1;
    }
    if (!any)
        bench_lookup(threads);
    if (getrusage(RUSAGE_SELF, &ru) == 0)
        printf("peak RSS %.1f MiB\n", (double)ru.ru_maxrss / 1024.0);
    return 0;
}
