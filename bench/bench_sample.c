/*
 * bench_sample.c - importance sampling of BRDF plans (ctd_brdf_plan_sample,
 * _pdf, _albedo), three parts:
 *
 *  1. time per call of sample and pdf against eval on the same plan
 *     (nickel-like, 3 wavelengths, all lobes; target: sample <= 2 eval,
 *     pdf <= eval), eval at the pairs sample returned; and the time of
 *     ctd_brdf_plan_create with and without CTD_PLAN_SAMPLING.  Medians
 *     over REPS repeats (CTD_BENCH_REPS, default 9) of this thread's CPU
 *     time, with min and max;
 *  2. the relative variance Var[w] / E[w]^2 of the weight w = rho cos / pdf
 *     at fixed incidences (0, 45, 75, 85 degrees) for a sweep of materials,
 *     with ctd's sampling and with cosine sampling (w = pi rho), per
 *     wavelength (the largest of the three is shown, and the red one for
 *     the first material); target <= 0.3 for the conductors;
 *  3. a white-furnace figure: the directional albedo of all lobes over
 *     incidence for the same materials (ctd_brdf_plan_albedo), the
 *     diffraction lobe's share, and the Monte Carlo mean of the weight
 *     beside the table at a few incidences.
 *
 * Usage: bench_sample [file.ctd]  (default tables/ctd-default.ctd).
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PI 3.14159265358979323846
#define NW 3
#define NT 100000 /* calls per timed repeat */
#define MAXREPS 64

static const double WL[NW] = {0.645, 0.526, 0.444};
static int reps = 9;

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

typedef struct stat3 {
    double med, lo, hi;
} stat3;

static stat3 summarise(double *t, int n)
{
    stat3 s;
    qsort(t, (size_t)n, sizeof(double), bench_cmp_double);
    s.med = t[n / 2];
    s.lo = t[0];
    s.hi = t[n - 1];
    return s;
}

typedef struct mat {
    const char *name;
    double beta, p, sigma_s, b, c;
    int plastic;
} mat;

static const mat MATS[] = {
    {"nickel   beta 0.15 p 1.5 diffr", 0.15, 1.5, 0.03, 1.5, 2.5, 0},
    {"conductor beta 0.02 p 1  diffr", 0.02, 1.0, 0.03, 3.0, 2.5, 0},
    {"conductor beta 0.1  p 0.3 diffr", 0.1, 0.3, 0.03, 1.5, 2.5, 0},
    {"conductor beta 0.5  p 4  diffr", 0.5, 4.0, 0.03, 1.5, 2.5, 0},
    {"conductor beta 0.3  p 2        ", 0.3, 2.0, 0.0, 0.0, 0.0, 0},
    {"plastic  beta 0.1  p 2        ", 0.1, 2.0, 0.0, 0.0, 0.0, 1},
    {"plastic  beta 0.5  p 0.5 diffr", 0.5, 0.5, 0.1, 0.8, 2.0, 1},
};
#define NMATS (sizeof MATS / sizeof MATS[0])

static ctd_material material(const mat *x)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = x->beta;
    m.p = x->p;
    m.sigma_s = x->sigma_s;
    m.b = x->b;
    m.c = x->c;
    if (x->plastic) {
        m.eta = 1.5;
        m.albedo = 0.5;
    } else {
        m.eta = 1.98;
        m.k = 3.74;
    }
    return m;
}

static void wi_at(double deg, double *wi)
{
    double t = deg * PI / 180.0;
    wi[0] = sin(t);
    wi[1] = 0.0;
    wi[2] = cos(t);
}

/* ---- 1. time per call -------------------------------------------------------- */

static void timing(const ctd_brdf_tables *tabs)
{
    ctd_material m = material(&MATS[0]);
    ctd_brdf_plan *plan = NULL, *tmp = NULL;
    double *wi = malloc(sizeof(double) * 3 * NT), *u = malloc(sizeof(double) * 3 * NT);
    double *wo = malloc(sizeof(double) * 3 * NT), t[3][MAXREPS], tc[2][MAXREPS], sum[3] = {0};
    stat3 s[3], c[2];
    int r, k;
    size_t i;
    if (wi == NULL || u == NULL || wo == NULL ||
        ctd_brdf_plan_create(&plan, tabs, &m, NW, WL, CTD_LOBE_ALL | CTD_PLAN_SAMPLING) != CTD_OK) {
        printf("setup failed\n");
        exit(1);
    }
    for (i = 0; i < NT; i++) {
        double ct = bench_rnd(&rng_state), ph = 2 * PI * bench_rnd(&rng_state), st = sqrt(1 - ct * ct);
        wi[3 * i] = st * cos(ph);
        wi[3 * i + 1] = st * sin(ph);
        wi[3 * i + 2] = ct > 1e-9 ? ct : 1e-9;
        for (k = 0; k < 3; k++)
            u[3 * i + k] = bench_rnd(&rng_state);
    }
    for (r = 0; r < reps; r++) {
        double t0, out[NW], pdf;
        unsigned lobe;
        sum[0] = sum[1] = sum[2] = 0.0;
        t0 = bench_cpu();
        for (i = 0; i < NT; i++) {
            ctd_brdf_plan_sample(plan, wi + 3 * i, u + 3 * i, wo + 3 * i, &pdf, out, &lobe);
            sum[0] += out[0];
        }
        t[0][r] = (bench_cpu() - t0) / NT;
        /* lost draws (wo = 0): evaluate at the mirror direction instead */
        for (i = 0; i < NT; i++)
            if (!(wo[3 * i + 2] > 0.0)) {
                wo[3 * i] = -wi[3 * i];
                wo[3 * i + 1] = -wi[3 * i + 1];
                wo[3 * i + 2] = wi[3 * i + 2];
            }
        t0 = bench_cpu();
        for (i = 0; i < NT; i++) {
            ctd_brdf_plan_eval(plan, wi + 3 * i, wo + 3 * i, out, NULL);
            sum[1] += out[0];
        }
        t[1][r] = (bench_cpu() - t0) / NT;
        t0 = bench_cpu();
        for (i = 0; i < NT; i++) {
            ctd_brdf_plan_pdf(plan, wi + 3 * i, wo + 3 * i, &pdf);
            sum[2] += pdf;
        }
        t[2][r] = (bench_cpu() - t0) / NT;
    }
    for (k = 0; k < 3; k++)
        s[k] = summarise(t[k], reps);
    for (r = 0; r < reps; r++) {
        for (k = 0; k < 2; k++) {
            double t0 = bench_cpu();
            int n;
            for (n = 0; n < 20; n++) {
                ctd_brdf_plan_create(&tmp, tabs, &m, NW, WL,
                                     CTD_LOBE_ALL | (k ? CTD_PLAN_SAMPLING : 0u));
                ctd_brdf_plan_free(tmp);
            }
            tc[k][r] = (bench_cpu() - t0) / 20;
        }
    }
    c[0] = summarise(tc[0], reps);
    c[1] = summarise(tc[1], reps);
    printf("## time per call (nickel-like, 3 wavelengths, all lobes; %d repeats of %d calls, "
           "thread CPU time)\n", reps, NT);
    printf("  %-28s median %7.1f ns  (min %7.1f, max %7.1f)  checksum %.9g\n",
           "ctd_brdf_plan_eval", s[1].med * 1e9, s[1].lo * 1e9, s[1].hi * 1e9, sum[1]);
    printf("  %-28s median %7.1f ns  (min %7.1f, max %7.1f)  checksum %.9g  %.2f x eval\n",
           "ctd_brdf_plan_sample", s[0].med * 1e9, s[0].lo * 1e9, s[0].hi * 1e9, sum[0],
           s[0].med / s[1].med);
    printf("  %-28s median %7.1f ns  (min %7.1f, max %7.1f)  checksum %.9g  %.2f x eval\n",
           "ctd_brdf_plan_pdf", s[2].med * 1e9, s[2].lo * 1e9, s[2].hi * 1e9, sum[2],
           s[2].med / s[1].med);
    printf("  %-28s median %7.1f us  (min %7.1f, max %7.1f)\n", "plan_create",
           c[0].med * 1e6, c[0].lo * 1e6, c[0].hi * 1e6);
    printf("  %-28s median %7.1f us  (min %7.1f, max %7.1f)  %.1f x, +%.1f us\n",
           "plan_create | SAMPLING", c[1].med * 1e6, c[1].lo * 1e6, c[1].hi * 1e6,
           c[1].med / c[0].med, (c[1].med - c[0].med) * 1e6);
    ctd_brdf_plan_free(plan);
    free(wi);
    free(u);
    free(wo);
}

/* ---- 2. variance of the weight ----------------------------------------------- */

#define NV 200000

/* Relative variance of the weight per wavelength at incidence deg: ctd's
 * sampling (cosine = 0) or cosine sampling; rv[NW]. */
static void relvar(const ctd_brdf_plan *plan, double deg, int cosine, double *rv, double *mean)
{
    double wi[3], s1[NW] = {0}, s2[NW] = {0};
    long n;
    int j;
    wi_at(deg, wi);
    for (n = 0; n < NV; n++) {
        double u[3], wo[3], pdf, w[NW];
        u[0] = bench_rnd(&rng_state);
        u[1] = bench_rnd(&rng_state);
        u[2] = bench_rnd(&rng_state);
        if (cosine) {
            double r = sqrt(u[1]), ph = 2 * PI * u[2];
            wo[0] = r * cos(ph);
            wo[1] = r * sin(ph);
            wo[2] = sqrt(1 - u[1]);
            if (!(wo[2] > 0.0) || ctd_brdf_plan_eval(plan, wi, wo, w, NULL) != CTD_OK)
                w[0] = w[1] = w[2] = 0.0;
            for (j = 0; j < NW; j++)
                w[j] *= PI;
        } else if (ctd_brdf_plan_sample(plan, wi, u, wo, &pdf, w, NULL) != CTD_OK) {
            w[0] = w[1] = w[2] = 0.0;
        }
        for (j = 0; j < NW; j++) {
            s1[j] += w[j];
            s2[j] += w[j] * w[j];
        }
    }
    for (j = 0; j < NW; j++) {
        double m = s1[j] / NV, v = s2[j] / NV - m * m;
        mean[j] = m;
        rv[j] = m > 0.0 ? v / (m * m) : 0.0;
    }
}

static double max3(const double *v)
{
    return fmax(v[0], fmax(v[1], v[2]));
}

static void variance(const ctd_brdf_tables *tabs)
{
    static const double deg[4] = {0.0, 45.0, 75.0, 85.0};
    size_t im;
    int d;
    printf("\n## relative variance of the weight rho cos / pdf (%d draws per entry; the "
           "largest over the 3 wavelengths)\n", NV);
    printf("  %-32s %-7s %9s %9s %9s %9s\n", "material", "method", "0 deg", "45 deg", "75 deg",
           "85 deg");
    for (im = 0; im < NMATS; im++) {
        ctd_material m = material(&MATS[im]);
        ctd_brdf_plan *plan = NULL;
        double rv[2][4], red[2][4];
        int k;
        if (ctd_brdf_plan_create(&plan, tabs, &m, NW, WL, CTD_LOBE_ALL | CTD_PLAN_SAMPLING) !=
            CTD_OK) {
            printf("  %s: plan failed\n", MATS[im].name);
            continue;
        }
        for (k = 0; k < 2; k++)
            for (d = 0; d < 4; d++) {
                double v[NW], mean[NW];
                relvar(plan, deg[d], k, v, mean);
                rv[k][d] = max3(v);
                red[k][d] = v[0];
            }
        for (k = 0; k < 2; k++)
            printf("  %-32s %-7s %9.3f %9.3f %9.3f %9.3f\n", k ? "" : MATS[im].name,
                   k ? "cosine" : "ctd", rv[k][0], rv[k][1], rv[k][2], rv[k][3]);
        if (im == 0)
            for (k = 0; k < 2; k++)
                printf("  %-32s %-7s %9.3f %9.3f %9.3f %9.3f\n", "  (red only)",
                       k ? "cosine" : "ctd", red[k][0], red[k][1], red[k][2], red[k][3]);
        ctd_brdf_plan_free(plan);
    }
}

/* ---- 3. white furnace ---------------------------------------------------------- */

static void furnace(const ctd_brdf_tables *tabs)
{
    static const double deg[] = {0, 15, 30, 45, 60, 70, 75, 80, 85, 88, 89};
    const size_t nd = sizeof deg / sizeof deg[0];
    size_t im, d;
    printf("\n## white furnace: directional albedo of all lobes (ctd_brdf_plan_albedo), "
           "red / green / blue\n");
    printf("  %-32s", "material \\ incidence (deg)");
    for (d = 0; d < nd; d++)
        printf(" %14.0f", deg[d]);
    printf("\n");
    for (im = 0; im < NMATS; im++) {
        ctd_material m = material(&MATS[im]);
        ctd_brdf_plan *plan = NULL;
        if (ctd_brdf_plan_create(&plan, tabs, &m, NW, WL, CTD_LOBE_ALL | CTD_PLAN_SAMPLING) !=
            CTD_OK)
            continue;
        printf("  %-32s", MATS[im].name);
        for (d = 0; d < nd; d++) {
            double a[NW];
            ctd_brdf_plan_albedo(plan, cos(deg[d] * PI / 180.0), CTD_LOBE_ALL, a);
            printf(" %4.2f/%4.2f/%4.2f", a[0], a[1], a[2]);
        }
        printf("\n");
        if (MATS[im].sigma_s > 0.0) {
            printf("  %-32s", "  diffraction share");
            for (d = 0; d < nd; d++) {
                double a[NW], f[NW], c = cos(deg[d] * PI / 180.0);
                ctd_brdf_plan_albedo(plan, c, CTD_LOBE_ALL, a);
                ctd_brdf_plan_albedo(plan, c, CTD_LOBE_DIFFRACTION, f);
                printf(" %4.3f/ %5.3f", f[0] / a[0], f[2] / a[2]);
            }
            printf("   (red / blue)\n");
        }
        if (im == 0) {
            static const double dm[3] = {0.0, 75.0, 85.0};
            int k;
            printf("  %-32s", "  table vs Monte Carlo (red)");
            for (k = 0; k < 3; k++) {
                double rv[NW], mean[NW], a[NW];
                relvar(plan, dm[k], 0, rv, mean);
                ctd_brdf_plan_albedo(plan, cos(dm[k] * PI / 180.0), CTD_LOBE_ALL, a);
                printf("  %2.0f deg: %.4f vs %.4f +- %.4f", dm[k], a[0], mean[0],
                       mean[0] * sqrt(rv[0] / NV));
            }
            printf("\n");
        }
        ctd_brdf_plan_free(plan);
    }
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "tables/ctd-default.ctd";
    const char *env = getenv("CTD_BENCH_REPS");
    ctd_file *f = ctd_file_new();
    ctd_brdf_tables tabs;
    if (env != NULL && atoi(env) > 0)
        reps = atoi(env) < MAXREPS ? atoi(env) : MAXREPS;
    if (f == NULL || ctd_file_read(f, path) != CTD_OK) {
        printf("bench_sample: cannot read %s\n", path);
        return 1;
    }
    memset(&tabs, 0, sizeof tabs);
    tabs.size = sizeof tabs;
    tabs.g1 = ctd_file_get(f, "g1");
    tabs.renorm = ctd_file_get(f, "renorm");
    tabs.conv = ctd_file_get(f, "conv");
    printf("tables: %s\n\n", path);
    timing(&tabs);
    variance(&tabs);
    furnace(&tabs);
    ctd_file_free(f);
    return 0;
}
