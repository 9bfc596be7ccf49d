/*
 * bench_brdf.c - time of one two-scale BRDF evaluation (3 wavelengths,
 * all lobes, a nickel-like material with diffraction) with tables, through
 * every entry point: ctd_brdf_eval (stateless: validates the material and
 * derives its constants on every call, then 2 g1 + 3 renorm + 3 conv typed
 * lookups), ctd_brdf_plan_eval (a plan: constants and one-dimensional table
 * slices made once), and the batch forms.  Target: < 300 ns.
 *
 * Then the budget:
 *  - the 8 typed lookups of a stateless evaluation alone, at the same
 *    arguments the BRDF passes them (t_i, t_o; sin theta_d, b/lambda_j, c;
 *    p, beta, c, u_j), so "stateless minus lookups" is everything else;
 *  - the plan path with parts switched off: diffuse only (normalisation,
 *    Fresnel; a plan without G runs the general specialisation of the
 *    model, not the straight-line one of the other lines, whose entry,
 *    normalisation and half vector took ~13 ns in a throw-away build of
 *    session 4 that stopped there), sigma_s = 0 specular
 *    (+ G1 twice, G, D), specular (+ renorm and A_spec per wavelength),
 *    diffraction (+ conv per wavelength), all.
 *
 * Per-lane evaluation (ctd_brdf_plan_eval_lanes) of the same pairs as
 * component arrays, with per-lane fields drawn around the material, as a
 * ratio to ctd_brdf_plan_eval; lines marked +L on plans made with
 * CTD_PLAN_LANES (conv and renorm pre-summed over c), the line before each
 * on a plan without; plan creation with and without it.
 * CTD_BENCH_LANE=k runs only ctd_brdf_plan_eval and the k-th lanes line
 * (from 0), for counting a line's instructions: CTD_BENCH_REPS=1
 * CTD_BENCH_LANE=3 valgrind --tool=callgrind
 * --toggle-collect=ctd_brdf_plan_eval_lanes bench_brdf FILE, over NPAIR
 * lanes (--toggle-collect=ctd_brdf_plan_eval: the plan's, over NPAIR pairs).
 * A file with a table "lobe" adds lines with it (the tabulated lobe in
 * place of conv's fitted form); CTD_BENCH_LOBE=1 uses it for every line;
 * CTD_BENCH_LOBE_LOOKUP=1 times ctd_lobe_lookup alone (NPAIR x 3 lookups
 * per repeat) and stops.
 *
 * Every figure is the median over REPS repeats (CTD_BENCH_REPS, default 9)
 * of this thread's CPU time per evaluation over NPAIR random direction
 * pairs (robust on a loaded machine), with min and max; checksums show the
 * work was done and that the paths agree.
 * Usage: bench_brdf [file.ctd]  (a file with g1, renorm and conv; default:
 * the compact g1 and renorm and a small conv generated here, around the
 * material; lookup cost does not depend much on table size).
 *        bench_brdf A.ctd B.ctd  ctd_brdf_plan_eval with the tables of A
 * and of B, alternated REPS x 4 times in one run (A, B, A, B, ...): the
 * medians and the median of the per-round ratios A/B, so that the load of
 * a shared machine falls on both alike.
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "ctd.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NPAIR 100000
#define NW 3
#define MAXREPS 64

static const double WL[NW] = {0.645, 0.526, 0.444};
static int reps = 9;
static double *wi, *wo, *out;

/* Per-lane inputs (ctd_brdf_plan_eval_lanes): the same direction pairs as
 * separate component arrays (float64 and float32), per-lane material
 * parameters drawn around the bench material (a texture), per-lane
 * wavelengths. */
enum { LV_NONE = 0, LV_TEXTURE = 1, LV_ALL = 2, LV_WL = 4 };
static double *cmp64[6], *lp[8], *lwl;
static float *cmp32[6];

typedef struct stat3 {
    double med, lo, hi, sum;
} stat3;

static stat3 summarise(double *t, double sum)
{
    stat3 s;
    qsort(t, (size_t)reps, sizeof(double), bench_cmp_double);
    s.med = t[reps / 2];
    s.lo = t[0];
    s.hi = t[reps - 1];
    s.sum = sum;
    return s;
}

static void line(const char *name, stat3 s, const char *note)
{
    printf("  %-34s median %7.1f ns  (min %7.1f, max %7.1f)  checksum %.9g%s\n", name,
           s.med * 1e9, s.lo * 1e9, s.hi * 1e9, s.sum, note);
}

/* What one repetition runs; returns a checksum of the outputs. */
enum { STATELESS, PLAN_ONE, BATCH, PLAN_BATCH };

static int run(int mode, const ctd_brdf_tables *tabs, const ctd_material *m, unsigned lobes,
               size_t nw, stat3 *res)
{
    double t[MAXREPS], sum = 0.0;
    ctd_brdf_plan *plan = NULL;
    int r, i;
    if (mode == PLAN_ONE || mode == PLAN_BATCH)
        if (ctd_brdf_plan_create(&plan, tabs, m, nw, WL, lobes) != CTD_OK)
            return 1;
    for (r = 0; r < reps; r++) {
        double t0 = bench_cpu();
        switch (mode) {
        case STATELESS:
            for (i = 0; i < NPAIR; i++)
                if (ctd_brdf_eval(tabs, m, wi + 3 * i, wo + 3 * i, nw, WL, lobes, out + nw * i,
                                  NULL) != CTD_OK)
                    return 1;
            break;
        case PLAN_ONE:
            for (i = 0; i < NPAIR; i++)
                if (ctd_brdf_plan_eval(plan, wi + 3 * i, wo + 3 * i, out + nw * i, NULL) != CTD_OK)
                    return 1;
            break;
        case BATCH:
            if (ctd_brdf_eval_batch(tabs, m, NPAIR, wi, wo, nw, WL, lobes, out, NULL) != CTD_OK)
                return 1;
            break;
        default:
            if (ctd_brdf_plan_eval_batch(plan, NPAIR, wi, wo, out, NULL) != CTD_OK)
                return 1;
            break;
        }
        t[r] = (bench_cpu() - t0) / NPAIR;
    }
    for (i = 0; i < NPAIR * (int)nw; i++)
        sum += out[i];
    ctd_brdf_plan_free(plan);
    *res = summarise(t, sum);
    return 0;
}

/* ctd_brdf_plan_eval_lanes over the NPAIR pairs as lanes: components f32
 * or f64, parameters varying per lane as `vary` says, on a plan made with
 * `flags` (CTD_PLAN_LANES or 0). */
static int run_lanes(const ctd_brdf_tables *tabs, const ctd_material *m, int f32, int vary,
                     unsigned flags, stat3 *res)
{
    double t[MAXREPS], sum = 0.0;
    ctd_brdf_plan *plan = NULL;
    ctd_brdf_lanes L;
    int r, i, d;
    if (ctd_brdf_plan_create(&plan, tabs, m, NW, WL, CTD_LOBE_ALL | flags) != CTD_OK)
        return 1;
    memset(&L, 0, sizeof L);
    L.size = sizeof L;
    L.n = NPAIR;
    L.dtype = f32 ? CTD_F32 : CTD_F64;
    for (d = 0; d < 3; d++) {
        L.wi[d] = f32 ? (const void *)cmp32[d] : (const void *)cmp64[d];
        L.wo[d] = f32 ? (const void *)cmp32[3 + d] : (const void *)cmp64[3 + d];
    }
    if (vary & (LV_TEXTURE | LV_ALL)) {
        L.beta = lp[0];
        L.p = lp[1];
        L.sigma_s = lp[2];
        L.albedo = lp[7];
    }
    if (vary & LV_ALL) {
        L.b = lp[3];
        L.c = lp[4];
        L.eta = lp[5];
        L.k = lp[6];
    }
    if (vary & LV_WL)
        L.wavelength = lwl;
    for (r = 0; r < reps; r++) {
        double t0 = bench_cpu();
        if (ctd_brdf_plan_eval_lanes(plan, &L, out, NULL, NULL) != CTD_OK)
            return 1;
        t[r] = (bench_cpu() - t0) / NPAIR;
    }
    for (i = 0; i < NPAIR * NW; i++)
        sum += out[i];
    ctd_brdf_plan_free(plan);
    *res = summarise(t, sum);
    return 0;
}

/* The typed lookups of a stateless evaluation, at its arguments. */
typedef struct lk_args {
    double ti, to, sd, u[NW];
    int has_ti, has_to;
} lk_args;

static stat3 lookups_only(const ctd_brdf_tables *tabs, const ctd_material *m,
                          const lk_args *a)
{
    double t[MAXREPS], sum = 0.0;
    int r, i, j;
    for (r = 0; r < reps; r++) {
        double t0 = bench_cpu();
        sum = 0.0;
        for (i = 0; i < NPAIR; i++) {
            double g, T, c[3];
            if (a[i].has_ti && ctd_g1_eval(tabs->g1, m->p, a[i].ti, 0, &g, NULL) == CTD_OK)
                sum += g;
            if (a[i].has_to && ctd_g1_eval(tabs->g1, m->p, a[i].to, 0, &g, NULL) == CTD_OK)
                sum += g;
            for (j = 0; j < NW; j++) {
                if (ctd_renorm_eval(tabs->renorm, a[i].sd, m->b / WL[j], m->c, 0, &T, NULL) ==
                    CTD_OK)
                    sum += T;
                if (ctd_conv_eval(tabs->conv, m->p, m->beta, m->c, a[i].u[j], 0, c, NULL) ==
                    CTD_OK)
                    sum += c[0];
            }
        }
        t[r] = (bench_cpu() - t0) / NPAIR;
    }
    return summarise(t, sum);
}

/* ctd_lobe_lookup at a stateless evaluation's (p, beta, c, u_j), theta_h
 * spread over [0, pi/2]: the time per lookup. */
static stat3 lobe_lookups_only(const ctd_table *lobe, const ctd_material *m, const lk_args *a)
{
    double t[MAXREPS], sum = 0.0;
    int r, i, j;
    for (r = 0; r < reps; r++) {
        double t0 = bench_cpu();
        sum = 0.0;
        for (i = 0; i < NPAIR; i++)
            for (j = 0; j < NW; j++) {
                double v, th = 1.5707963267948966 * fmod(0.6180339887498949 * (i * NW + j), 1.0);
                if (ctd_lobe_lookup(lobe, m->p, m->beta, m->c, a[i].u[j], th, &v, NULL) ==
                    CTD_OK)
                    sum += v;
            }
        t[r] = (bench_cpu() - t0) / (NPAIR * NW);
    }
    return summarise(t, sum);
}

/* The tables of file path into *tabs (the file kept open in *f). */
static int load_file(const char *path, ctd_file **f, ctd_brdf_tables *tabs)
{
    int rc;
    *f = ctd_file_new();
    if (*f == NULL)
        return 1;
    if ((rc = ctd_file_read(*f, path)) != CTD_OK) {
        fprintf(stderr, "%s: %s (%s)\n", path, ctd_strerror(rc), ctd_file_detail(*f));
        return 1;
    }
    memset(tabs, 0, sizeof *tabs);
    tabs->size = sizeof *tabs;
    tabs->g1 = ctd_file_get(*f, "g1");
    tabs->renorm = ctd_file_get(*f, "renorm");
    tabs->conv = ctd_file_get(*f, "conv");
    if (tabs->g1 == NULL || tabs->renorm == NULL || tabs->conv == NULL) {
        fprintf(stderr, "%s: need tables g1, renorm and conv\n", path);
        return 1;
    }
    return 0;
}

/* ctd_brdf_plan_eval with two table sets, alternated round by round. */
static int compare_files(const char *pa, const char *pb, const ctd_material *m)
{
    enum { ROUNDS = 4 * MAXREPS };
    static double t[2][ROUNDS], ratio[ROUNDS];
    ctd_file *f[2] = {NULL, NULL};
    ctd_brdf_tables tabs[2];
    ctd_brdf_plan *plan[2] = {NULL, NULL};
    double sum[2] = {0.0, 0.0};
    int nr = 4 * reps, r, k, i, bad = 0;
    for (k = 0; k < 2 && !bad; k++)
        bad = load_file(k == 0 ? pa : pb, &f[k], &tabs[k]) ||
              ctd_brdf_plan_create(&plan[k], &tabs[k], m, NW, WL, CTD_LOBE_ALL) != CTD_OK;
    for (r = 0; r < nr && !bad; r++)
        for (k = 0; k < 2; k++) {
            double t0 = bench_cpu();
            for (i = 0; i < NPAIR; i++)
                if (ctd_brdf_plan_eval(plan[k], wi + 3 * i, wo + 3 * i, out + NW * i, NULL) !=
                    CTD_OK)
                    bad = 1;
            t[k][r] = (bench_cpu() - t0) / NPAIR;
            if (r == 0)
                for (i = 0; i < NPAIR * NW; i++)
                    sum[k] += out[i];
        }
    if (!bad) {
        stat3 s[2], q;
        for (r = 0; r < nr; r++)
            ratio[r] = t[0][r] / t[1][r];
        reps = nr;
        printf("bench_brdf: ctd_brdf_plan_eval, %d pairs, %d alternating rounds, 3 wavelengths,\n"
               "  all lobes, nickel-like material with diffraction\n", NPAIR, nr);
        for (k = 0; k < 2; k++) {
            s[k] = summarise(t[k], sum[k]);
            line(k == 0 ? pa : pb, s[k], "");
        }
        q = summarise(ratio, 0.0);
        printf("  ratio A/B per round: median %.3f (min %.3f, max %.3f)\n", q.med, q.lo, q.hi);
    }
    for (k = 0; k < 2; k++) {
        ctd_brdf_plan_free(plan[k]);
        ctd_file_free(f[k]);
    }
    return bad;
}

static stat3 plan_create_time(const ctd_brdf_tables *tabs, const ctd_material *m,
                              unsigned flags)
{
    double t[MAXREPS];
    int r, k, nk = flags ? 20 : 200;
    for (r = 0; r < reps; r++) {
        double t0 = bench_cpu();
        for (k = 0; k < nk; k++) {
            ctd_brdf_plan *p = NULL;
            if (ctd_brdf_plan_create(&p, tabs, m, NW, WL, CTD_LOBE_ALL | flags) != CTD_OK)
                exit(1);
            ctd_brdf_plan_free(p);
        }
        t[r] = (bench_cpu() - t0) / nk;
    }
    return summarise(t, 0.0);
}

int main(int argc, char **argv)
{
    ctd_axis_override cv[4] = {{"p", 1.4, 1.6, 2, -1, 0.0, 0}, {"beta", 0.1, 0.2, 2, -1, 0.0, 0},
                               {"c", 2.4, 2.6, 2, -1, 0.0, 0}, {"u", 0.0, 10.0, 8, -1, 0.0, 0}};
    ctd_file *f = NULL;
    ctd_table *own[3] = {NULL, NULL, NULL};
    ctd_brdf_tables tabs;
    ctd_material m, m0;
    lk_args *la;
    stat3 s, st, sp;
    unsigned long long seed = 88172645463325252ull;
    const char *env = getenv("CTD_BENCH_REPS"), *lane_env = getenv("CTD_BENCH_LANE");
    int i, j, rc, only = lane_env != NULL ? atoi(lane_env) : -1;

    if (env != NULL && atoi(env) >= 1)
        reps = atoi(env) < MAXREPS ? atoi(env) : MAXREPS;
    wi = malloc(sizeof(double) * 3 * NPAIR);
    wo = malloc(sizeof(double) * 3 * NPAIR);
    out = malloc(sizeof(double) * NW * NPAIR);
    la = malloc(sizeof(lk_args) * NPAIR);
    if (wi == NULL || wo == NULL || out == NULL || la == NULL)
        return 1;
    for (i = 0; i < 6; i++) {
        cmp64[i] = malloc(sizeof(double) * NPAIR);
        cmp32[i] = malloc(sizeof(float) * NPAIR);
        if (cmp64[i] == NULL || cmp32[i] == NULL)
            return 1;
    }
    for (i = 0; i < 8; i++)
        if ((lp[i] = malloc(sizeof(double) * NPAIR)) == NULL)
            return 1;
    if ((lwl = malloc(sizeof(double) * NW * NPAIR)) == NULL)
        return 1;
    memset(&tabs, 0, sizeof tabs);
    tabs.size = sizeof tabs;
    if (argc > 1) {
        if (load_file(argv[1], &f, &tabs))
            return 1;
        if (getenv("CTD_BENCH_LOBE") != NULL)
            tabs.lobe = ctd_file_get(f, "lobe");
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
        double u[2], ct, sn, *v = i < NPAIR ? wi + 3 * i : wo + 3 * (i - NPAIR);
        int k;
        for (k = 0; k < 2; k++) {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            u[k] = (double)(seed >> 11) / 9007199254740992.0;
        }
        ct = 0.05 + 0.95 * u[0];
        sn = sqrt(1 - ct * ct);
        v[0] = sn * cos(6.283185307179586 * u[1]);
        v[1] = sn * sin(6.283185307179586 * u[1]);
        v[2] = ct;
    }
    if (argc > 2) {
        /* two files: the plan path alone, alternated */
        rc = compare_files(argv[1], argv[2], &m);
        ctd_file_free(f);
        return rc;
    }
    /* the same pairs as lanes; per-lane parameters around the material
     * (beta 0.1-0.2, p 1.4-1.6, sigma_s 0.01-0.03, albedo 0-0.2; b 1-2,
     * c 2.4-2.6, eta 1.9-2.1, k 3.5-4: inside the generated conv's range),
     * wavelengths 0.4-0.7 um */
    for (i = 0; i < NPAIR; i++) {
        double u[9];
        int k;
        for (k = 0; k < 3; k++) {
            cmp64[k][i] = wi[3 * i + k];
            cmp64[3 + k][i] = wo[3 * i + k];
            cmp32[k][i] = (float)wi[3 * i + k];
            cmp32[3 + k][i] = (float)wo[3 * i + k];
        }
        for (k = 0; k < 9; k++) {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            u[k] = (double)(seed >> 11) / 9007199254740992.0;
        }
        lp[0][i] = 0.1 + 0.1 * u[0];
        lp[1][i] = 1.4 + 0.2 * u[1];
        lp[2][i] = 0.01 + 0.02 * u[2];
        lp[3][i] = 1.0 + u[3];
        lp[4][i] = 2.4 + 0.2 * u[4];
        lp[5][i] = 1.9 + 0.2 * u[5];
        lp[6][i] = 3.5 + 0.5 * u[6];
        lp[7][i] = 0.2 * u[7];
        for (k = 0; k < NW; k++)
            lwl[NW * i + k] = 0.4 + 0.3 * u[8] + 0.01 * k;
    }
    /* the lookup arguments of each pair, as src/runtime/brdf.c forms them */
    for (i = 0; i < NPAIR; i++) {
        const double *a = wi + 3 * i, *b = wo + 3 * i;
        double h[3] = {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
        double hl = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]);
        double cd = (a[0] * h[0] + a[1] * h[1] + a[2] * h[2]) / hl;
        double si = sqrt(a[0] * a[0] + a[1] * a[1]), so = sqrt(b[0] * b[0] + b[1] * b[1]);
        la[i].has_ti = si > 0.0;
        la[i].has_to = so > 0.0;
        la[i].ti = m.beta * si / a[2];
        la[i].to = m.beta * so / b[2];
        la[i].sd = sqrt(fmax(0.0, 1.0 - cd * cd));
        for (j = 0; j < NW; j++)
            la[i].u[j] = m.b / WL[j] * cd;
    }

    if (getenv("CTD_BENCH_LOBE_LOOKUP") != NULL && f != NULL && ctd_file_get(f, "lobe") != NULL) {
        /* ctd_lobe_lookup alone (for callgrind: --toggle-collect=ctd_lobe_lookup) */
        st = lobe_lookups_only(ctd_file_get(f, "lobe"), &m, la);
        line("ctd_lobe_lookup (one)", st, "");
        goto done;
    }
    printf("bench_brdf: %d pairs x %d repeats (median of per-repeat CPU time per evaluation),\n"
           "  3 wavelengths, all lobes unless noted; nickel-like material with diffraction;\n"
           "  tables %s\n", NPAIR, reps,
           argc > 1 ? argv[1] : "generated: compact g1, renorm; small conv");
    printf("entry points (target < 300 ns):\n");
    st.med = 0.0;
    if (only < 0) {
        if (run(STATELESS, &tabs, &m, CTD_LOBE_ALL, NW, &st))
            return 1;
        line("ctd_brdf_eval (stateless)", st, "");
    }
    if (run(PLAN_ONE, &tabs, &m, CTD_LOBE_ALL, NW, &sp))
        return 1;
    line("ctd_brdf_plan_eval", sp, "");
    if (only >= 0)
        goto lanes;
    if (run(BATCH, &tabs, &m, CTD_LOBE_ALL, NW, &s))
        return 1;
    line("ctd_brdf_eval_batch (plans inside)", s, "");
    if (run(PLAN_BATCH, &tabs, &m, CTD_LOBE_ALL, NW, &s))
        return 1;
    line("ctd_brdf_plan_eval_batch", s, "");
    s = plan_create_time(&tabs, &m, 0);
    printf("  %-34s median %7.2f us  (min %7.2f, max %7.2f)\n", "ctd_brdf_plan_create + free",
           s.med * 1e6, s.lo * 1e6, s.hi * 1e6);
    s = plan_create_time(&tabs, &m, CTD_PLAN_LANES);
    printf("  %-34s median %7.2f us  (min %7.2f, max %7.2f)\n", "... with CTD_PLAN_LANES",
           s.med * 1e6, s.lo * 1e6, s.hi * 1e6);

    if (f != NULL && ctd_file_get(f, "lobe") != NULL) {
        /* the same with the file's table "lobe" (C tabulated over theta_h)
         * in place of conv's fitted form */
        ctd_brdf_tables tl = tabs;
        char note[32];
        tl.lobe = ctd_file_get(f, "lobe");
        printf("with table lobe (ratio to ctd_brdf_plan_eval above):\n");
        if (run(STATELESS, &tl, &m, CTD_LOBE_ALL, NW, &s))
            return 1;
        line("ctd_brdf_eval (stateless)", s, "");
        if (run(PLAN_ONE, &tl, &m, CTD_LOBE_ALL, NW, &s))
            return 1;
        snprintf(note, sizeof note, "  (%.2fx)", s.med / sp.med);
        line("ctd_brdf_plan_eval", s, note);
        s = plan_create_time(&tl, &m, 0);
        printf("  %-34s median %7.2f us  (min %7.2f, max %7.2f)\n", "ctd_brdf_plan_create + free",
               s.med * 1e6, s.lo * 1e6, s.hi * 1e6);
        s = plan_create_time(&tl, &m, CTD_PLAN_LANES);
        printf("  %-34s median %7.2f us  (min %7.2f, max %7.2f)\n", "... with CTD_PLAN_LANES",
               s.med * 1e6, s.lo * 1e6, s.hi * 1e6);
        s = lobe_lookups_only(tl.lobe, &m, la);
        line("ctd_lobe_lookup (one)", s, "");
    }

lanes:
    printf("per-lane evaluation (ctd_brdf_plan_eval_lanes; ratio to ctd_brdf_plan_eval above):\n");
    {
        /* plans with CTD_PLAN_LANES ("+L": conv and renorm pre-summed
         * over c) and without */
        static const struct {
            const char *name;
            int f32, vary;
            unsigned flags;
        } lv[] = {{"lanes, plan's material, f64", 0, LV_NONE, 0},
                  {"lanes, plan's material, f32", 1, LV_NONE, 0},
                  {"lanes, texture beta p sigma_s albedo", 1, LV_TEXTURE, 0},
                  {"+L lanes, texture", 1, LV_TEXTURE, CTD_PLAN_LANES},
                  {"lanes, every field per lane", 1, LV_ALL, 0},
                  {"+L lanes, every field per lane", 1, LV_ALL, CTD_PLAN_LANES},
                  {"lanes, wavelengths per lane", 1, LV_WL, 0},
                  {"+L lanes, wavelengths per lane", 1, LV_WL, CTD_PLAN_LANES},
                  {"lanes, texture + wavelengths", 1, LV_TEXTURE | LV_WL, 0},
                  {"+L lanes, texture + wavelengths", 1, LV_TEXTURE | LV_WL, CTD_PLAN_LANES}};
        size_t q;
        for (q = 0; q < sizeof lv / sizeof lv[0]; q++) {
            char note[32];
            if (only >= 0 && q != (size_t)only)
                continue;
            if (run_lanes(&tabs, &m, lv[q].f32, lv[q].vary, lv[q].flags, &s))
                return 1;
            snprintf(note, sizeof note, "  (%.2fx)", s.med / sp.med);
            line(lv[q].name, s, note);
        }
    }
    if (only >= 0)
        goto done;

    printf("budget of the stateless path:\n");
    s = lookups_only(&tabs, &m, la);
    line("its 8 typed lookups alone", s, "");
    printf("  %-34s median %7.1f ns\n", "everything else (difference)", (st.med - s.med) * 1e9);

    printf("budget of the plan path (ctd_brdf_plan_eval, parts switched off):\n");
    if (run(PLAN_ONE, &tabs, &m, CTD_LOBE_DIFFUSE, NW, &s))
        return 1;
    line("diffuse lobe of albedo 0 (normalise)", s, "");
    m0 = m;
    m0.sigma_s = 0.0;
    if (run(PLAN_ONE, &tabs, &m0, CTD_LOBE_SPECULAR, 1, &s))
        return 1;
    line("sigma_s=0 specular, 1 wl (+G1 x2, D)", s, "");
    if (run(PLAN_ONE, &tabs, &m, CTD_LOBE_SPECULAR, NW, &s))
        return 1;
    line("specular (+3 renorm, A_spec)", s, "");
    if (run(PLAN_ONE, &tabs, &m, CTD_LOBE_DIFFRACTION, NW, &s))
        return 1;
    line("diffraction (+3 conv, lobe shape)", s, "");
    line("all lobes", sp, "");

done:
    ctd_file_free(f);
    for (i = 0; i < 3; i++)
        ctd_table_free(own[i]);
    free(wi);
    free(wo);
    free(out);
    free(la);
    for (i = 0; i < 6; i++) {
        free(cmp64[i]);
        free(cmp32[i]);
    }
    for (i = 0; i < 8; i++)
        free(lp[i]);
    free(lwl);
    return 0;
}
