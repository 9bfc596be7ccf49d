/*
 * bench_lanes_sample.c - the per-lane routines a renderer's wavefront calls
 * at each bounce (ctd_brdf_plan_eval_pdf_lanes, ctd_brdf_plan_sample_lanes)
 * beside ctd_brdf_plan_eval_lanes, on NL float32 lanes (the layout the
 * Mitsuba plugin hands over: separate component arrays), one thread: CPU
 * time per lane, median over REPS repeats (CTD_BENCH_REPS, default 9), for
 * the materials of bench/bench_mitsuba.py (a Beckmann conductor with eta and
 * k per RGB wavelength, the nickel-like metal and the plastic).
 *
 * Usage: bench_lanes_sample [file.ctd [material routine]]  (default
 * tables/ctd-default.ctd).  With a material (0, 1, 2) and a routine
 * (eval, eval_pdf, sample) it runs that routine once and prints nothing:
 * the form to count instructions with
 *   valgrind --tool=callgrind --toggle-collect=ctd_brdf_plan_<routine>_lanes \
 *       build/bench/bench_lanes_sample tables/ctd-default.ctd 0 <routine>
 * (instructions per lane: the total over NL).
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NL 20000
#define NW 3
#define MAXREPS 64

static const double WL[NW] = {0.645, 0.526, 0.444};
static const double ETA[NW] = {1.98, 1.76, 1.66}, KK[NW] = {3.74, 3.29, 2.87};
static float wi[3][NL], wo[3][NL], u[3][NL], ow[3][NL];
static double out[NL * NW], pdf[NL], w[NL * NW];

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static const char *const NAMES[3] = {"Beckmann 0.15, RGB eta, k", "nickel-like, all lobes",
                                     "plastic, all lobes"};

static ctd_material material(int k)
{
    ctd_material m;
    memset(&m, 0, sizeof m);
    m.size = sizeof m;
    m.beta = k == 2 ? 0.2 : 0.15;
    m.p = k == 0 ? 1.0 : 1.5;
    if (k > 0) {
        m.sigma_s = k == 1 ? 0.03 : 0.012;
        m.b = k == 1 ? 1.5 : 2.5;
        m.c = 2.5;
    }
    if (k == 2) {
        m.eta = 1.5;
        m.albedo = 0.5;
    } else {
        m.eta = 1.0;
        m.eta_wl = ETA;
        m.k_wl = KK;
    }
    return m;
}

/* One call of routine r (0 eval, 1 eval_pdf, 2 sample) over the lanes. */
static void run(const ctd_brdf_plan *pl, const ctd_brdf_lanes *L, int r)
{
    const void *uu[3] = {u[0], u[1], u[2]};
    void *oo[3] = {ow[0], ow[1], ow[2]};
    if (r == 0)
        ctd_brdf_plan_eval_lanes(pl, L, out, NULL, NULL);
    else if (r == 1)
        ctd_brdf_plan_eval_pdf_lanes(pl, L, NULL, out, pdf, NULL);
    else
        ctd_brdf_plan_sample_lanes(pl, L, NULL, uu, oo, pdf, w, NULL, NULL);
}

int main(int argc, char **argv)
{
    static const char *const RN[3] = {"eval", "eval_pdf", "sample"};
    const char *path = argc > 1 ? argv[1] : "tables/ctd-default.ctd";
    const char *env = getenv("CTD_BENCH_REPS");
    ctd_file *f = ctd_file_new();
    ctd_brdf_tables T;
    ctd_brdf_lanes L;
    int reps = env ? atoi(env) : 9, i, d, k, r, only_m = -1, only_r = -1;
    if (reps < 1 || reps > MAXREPS)
        reps = 9;
    if (argc > 3) {
        only_m = atoi(argv[2]);
        for (r = 0; r < 3; r++)
            if (strcmp(argv[3], RN[r]) == 0)
                only_r = r;
        if (only_m < 0 || only_m > 2 || only_r < 0) {
            fprintf(stderr, "usage: %s [file.ctd [0|1|2 eval|eval_pdf|sample]]\n", argv[0]);
            return 2;
        }
    }
    if (f == NULL || ctd_file_read(f, path) != CTD_OK) {
        fprintf(stderr, "%s: %s\n", path, f ? ctd_file_detail(f) : "out of memory");
        return 1;
    }
    memset(&T, 0, sizeof T);
    T.size = sizeof T;
    T.g1 = ctd_file_get(f, "g1");
    T.renorm = ctd_file_get(f, "renorm");
    T.conv = ctd_file_get(f, "conv");
    for (i = 0; i < NL; i++) {
        /* upper-hemisphere unit directions, float32-rounded, and u in [0, 1) */
        double a[3], b[3], na = 0.0, nb = 0.0;
        for (d = 0; d < 3; d++) {
            a[d] = 2.0 * bench_rnd(&rng_state) - 1.0;
            b[d] = 2.0 * bench_rnd(&rng_state) - 1.0;
        }
        a[2] = fabs(a[2]) + 1e-3;
        b[2] = fabs(b[2]) + 1e-3;
        for (d = 0; d < 3; d++) {
            na += a[d] * a[d];
            nb += b[d] * b[d];
        }
        for (d = 0; d < 3; d++) {
            wi[d][i] = (float)(a[d] / sqrt(na));
            wo[d][i] = (float)(b[d] / sqrt(nb));
            u[d][i] = (float)bench_rnd(&rng_state);
        }
    }
    memset(&L, 0, sizeof L);
    L.size = sizeof L;
    L.n = NL;
    L.dtype = CTD_F32;
    for (d = 0; d < 3; d++) {
        L.wi[d] = wi[d];
        L.wo[d] = wo[d];
    }
    if (only_m < 0)
        printf("CPU ns per float32 lane, one thread, %d lanes, median of %d repeats\n", NL,
               reps);
    for (k = 0; k < 3; k++) {
        ctd_material m = material(k);
        ctd_brdf_plan *pl = NULL;
        double t[3][MAXREPS];
        if (only_m >= 0 && k != only_m)
            continue;
        if (ctd_brdf_plan_create(&pl, &T, &m, NW, WL, CTD_LOBE_ALL | CTD_PLAN_SAMPLING)) {
            fprintf(stderr, "plan of %s failed\n", NAMES[k]);
            return 1;
        }
        if (only_m >= 0) {
            run(pl, &L, only_r);
            ctd_brdf_plan_free(pl);
            break;
        }
        for (r = 0; r < 3; r++)
            run(pl, &L, r); /* warm */
        for (i = 0; i < reps; i++)
            for (r = 0; r < 3; r++) { /* the three alternated */
                double c = bench_cpu();
                run(pl, &L, r);
                t[r][i] = (bench_cpu() - c) / NL * 1e9;
            }
        printf("%-28s", NAMES[k]);
        for (r = 0; r < 3; r++) {
            qsort(t[r], (size_t)reps, sizeof(double), bench_cmp_double);
            printf("  %s %6.0f", RN[r], t[r][reps / 2]);
        }
        printf("\n");
        ctd_brdf_plan_free(pl);
    }
    ctd_file_free(f);
    return 0;
}
