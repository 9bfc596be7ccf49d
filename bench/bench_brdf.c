/*
 * bench_brdf.c - time of one two-scale BRDF evaluation (3 wavelengths,
 * all lobes, a nickel-like material with diffraction) with tables, through
 * ctd_brdf_eval and ctd_brdf_eval_batch.  Prints the median over repeats of
 * this thread's CPU time per evaluation (robust on a loaded machine).
 * Target: < 300 ns.  Usage: bench_brdf [file.ctd]  (a file with g1, renorm
 * and conv; default: small tables generated here, around the material; the
 * lookup cost does not depend on the table size).
 */
#define _POSIX_C_SOURCE 200809L
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NPAIR 100000
#define REPS 9

static double cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int main(int argc, char **argv)
{
    static const double wl[3] = {0.645, 0.526, 0.444};
    ctd_axis_override cv[4] = {{"p", 1.4, 1.6, 2, -1, 0.0}, {"beta", 0.1, 0.2, 2, -1, 0.0},
                               {"c", 2.4, 2.6, 2, -1, 0.0}, {"u", 0.0, 10.0, 8, -1, 0.0}};
    ctd_file *f = NULL;
    ctd_table *own[3] = {NULL, NULL, NULL};
    ctd_brdf_tables tabs;
    ctd_material m;
    double *wi = malloc(sizeof(double) * 3 * NPAIR), *wo = malloc(sizeof(double) * 3 * NPAIR);
    double *out = malloc(sizeof(double) * 3 * NPAIR), t1[REPS], tb[REPS], sink = 0.0;
    unsigned long long s = 88172645463325252ull;
    int i, r, rc;

    if (wi == NULL || wo == NULL || out == NULL)
        return 1;
    memset(&tabs, 0, sizeof tabs);
    tabs.size = sizeof tabs;
    if (argc > 1) {
        f = ctd_file_new();
        if ((rc = ctd_file_read(f, argv[1])) != CTD_OK) {
            fprintf(stderr, "%s: %s (%s)\n", argv[1], ctd_strerror(rc), ctd_file_detail(f));
            return 1;
        }
        tabs.g1 = ctd_file_get(f, "g1");
        tabs.renorm = ctd_file_get(f, "renorm");
        tabs.conv = ctd_file_get(f, "conv");
    } else {
        ctd_gen_opts o;
        ctd_gen_opts_init(&o);
        o.range = "compact";
        if ((rc = ctd_generate("g1", &o, &own[0])) != CTD_OK ||
            (rc = ctd_generate("renorm", &o, &own[1])) != CTD_OK)
            return fprintf(stderr, "generate: %s\n", ctd_strerror(rc)), 1;
        o.n_overrides = 4;
        o.overrides = cv;
        if ((rc = ctd_generate("conv", &o, &own[2])) != CTD_OK)
            return fprintf(stderr, "generate conv: %s\n", ctd_strerror(rc)), 1;
        tabs.g1 = own[0];
        tabs.renorm = own[1];
        tabs.conv = own[2];
    }
    if (tabs.g1 == NULL || tabs.renorm == NULL || tabs.conv == NULL)
        return fprintf(stderr, "need tables g1, renorm and conv\n"), 1;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = 0.15;
    m.p = 1.5;
    m.sigma_s = 0.02;
    m.b = 1.5;
    m.c = 2.5;
    m.eta = 1.98;
    m.k = 3.74;
    for (i = 0; i < 2 * NPAIR; i++) {
        double u[2], ct, st;
        int k;
        for (k = 0; k < 2; k++) {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            u[k] = (double)(s >> 11) / 9007199254740992.0;
        }
        ct = 0.05 + 0.95 * u[0];
        st = sqrt(1 - ct * ct);
        (i < NPAIR ? wi + 3 * i : wo + 3 * (i - NPAIR))[0] = st * cos(6.283185307 * u[1]);
        (i < NPAIR ? wi + 3 * i : wo + 3 * (i - NPAIR))[1] = st * sin(6.283185307 * u[1]);
        (i < NPAIR ? wi + 3 * i : wo + 3 * (i - NPAIR))[2] = ct;
    }
    for (r = 0; r < REPS; r++) {
        double t0 = cpu();
        for (i = 0; i < NPAIR; i++) {
            if (ctd_brdf_eval(&tabs, &m, wi + 3 * i, wo + 3 * i, 3, wl, CTD_LOBE_ALL, out, NULL))
                return 1;
            sink += out[0];
        }
        t1[r] = (cpu() - t0) / NPAIR;
        t0 = cpu();
        if (ctd_brdf_eval_batch(&tabs, &m, NPAIR, wi, wo, 3, wl, CTD_LOBE_ALL, out, NULL))
            return 1;
        tb[r] = (cpu() - t0) / NPAIR;
        sink += out[1];
    }
    qsort(t1, REPS, sizeof(double), cmp_double);
    qsort(tb, REPS, sizeof(double), cmp_double);
    printf("bench_brdf: %d pairs x %d repeats, 3 wavelengths, all lobes, tables %s\n", NPAIR,
           REPS, argc > 1 ? argv[1] : "(generated: compact g1, renorm; small conv)");
    printf("ctd_brdf_eval        median %.1f ns/eval  (min %.1f, max %.1f)  target < 300\n",
           t1[REPS / 2] * 1e9, t1[0] * 1e9, t1[REPS - 1] * 1e9);
    printf("ctd_brdf_eval_batch  median %.1f ns/eval  (min %.1f, max %.1f)\n", tb[REPS / 2] * 1e9,
           tb[0] * 1e9, tb[REPS - 1] * 1e9);
    printf("(checksum %.6g)\n", sink);
    ctd_file_free(f);
    for (i = 0; i < 3; i++)
        ctd_table_free(own[i]);
    free(wi);
    free(wo);
    free(out);
    return 0;
}
