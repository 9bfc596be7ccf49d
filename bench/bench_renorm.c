/*
 * bench_renorm.c - speed of table renorm: generation of the hp17 grid
 * (10^6 exact values) on 1 and 2 threads, lookups in the hp17, default and
 * compact tables (cubic, format 1.1; default and compact also in f32, held
 * as float) next to linear tables on the same
 * nodes, one point at a time (ctd_renorm_eval) and as a batch
 * (ctd_table_eval_batch: staged kernels for cubic tables), the error of each table (recorded, and an independent random
 * check), and the direct evaluator ctd_sigma_rel2 at tol 1e-6 and 1e-12
 * (random points of the HP17 domain, and the hard corner s -> 1).  Every
 * number is the median of repeated runs; "cpu" is process CPU time for
 * generation (all threads) and thread CPU time for lookups and direct
 * evaluation, which a busy machine inflates far less than wall time.  Usage:
 * bench_renorm [reps]; bench_renorm reps warps instead prints the warp study
 * of issue 4's third pass (3-D errors of presets with the LOG1PSQ, NEGLOG
 * and linear warps, and the node counts each axis needs alone).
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

/* CPU time of the calling thread: lookups and direct evaluation. */
static double tcpu(void)
{
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double last_cpu;

static int gen_dtype = CTD_F64;

static ctd_table *generate(const char *range, int threads, double *seconds)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    double t0, c0;
    int rc;
    ctd_gen_opts_init(&o);
    o.range = range;
    o.threads = threads;
    o.dtype = gen_dtype;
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
 * reciprocal-uniform in [1.01, 101] (HP17's spacing), or the corner; or
 * (corner = 2) the compact range: s uniform in [0, 1], b log-uniform in
 * [0.05, 300], c uniform in [1.01, 3.1]. */
static void make_points(int corner)
{
    size_t i;
    for (i = 0; i < NPTS; i++) {
        if (corner == 2) {
            pts[i][0] = urand();
            pts[i][1] = 0.05 * pow(6000.0, urand());
            pts[i][2] = 1.01 + 2.09 * urand();
            continue;
        }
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
        double t0 = now(), c0 = tcpu(), v;
        size_t i;
        for (i = 0; i < NPTS; i++) {
            ctd_renorm_eval(t, pts[i][0], pts[i][1], pts[i][2], 0, &v, NULL);
            acc += v;
        }
        r[k] = (now() - t0) / NPTS * 1e9;
        rc[k] = (tcpu() - c0) / NPTS * 1e9;
    }
    sink = acc;
    med_cpu = median(rc, reps);
    return median(r, reps);
}

/* ctd_table_eval_batch over the same points (staged kernels for cubic
 * tables): thread CPU time per point. */
static double batch_ns(const ctd_table *t, int reps)
{
    static double out[NPTS];
    double rc[64], acc = 0.0;
    int k;
    size_t i;
    for (k = 0; k < reps; k++) {
        double c0 = tcpu();
        ctd_table_eval_batch(t, NPTS, &pts[0][0], out, NULL);
        rc[k] = (tcpu() - c0) / NPTS * 1e9;
        for (i = 0; i < NPTS; i += 97)
            acc += out[i];
    }
    sink = acc;
    return median(rc, reps);
}

/* The points pts sorted by their cell of table t (the last node <= x on
 * each axis, axis 0 slowest): the order of a renderer whose queries are
 * coherent.  The values do not depend on the order; the time may. */
static size_t cell_key[NPTS], cell_ord[NPTS];
static int by_cell_key(const void *a, const void *b)
{
    size_t ka = cell_key[*(const size_t *)a], kb = cell_key[*(const size_t *)b];
    return ka < kb ? -1 : ka > kb;
}
static void sort_points_by_cell(const ctd_table *t)
{
    static double tmp[NPTS][3];
    size_t i;
    int d;
    for (i = 0; i < NPTS; i++) {
        size_t key = 0;
        for (d = 0; d < 3; d++) {
            ctd_axis a = {0};
            size_t lo = 0, hi;
            ctd_table_axis(t, d, &a);
            hi = a.n - 1;
            while (hi - lo > 1) {
                size_t mid = lo + (hi - lo) / 2;
                if (a.nodes[mid] <= pts[i][d])
                    lo = mid;
                else
                    hi = mid;
            }
            key = key * a.n + lo;
        }
        cell_key[i] = key;
        cell_ord[i] = i;
    }
    qsort(cell_ord, NPTS, sizeof cell_ord[0], by_cell_key);
    memcpy(tmp, pts, sizeof pts);
    for (i = 0; i < NPTS; i++)
        memcpy(pts[i], tmp[cell_ord[i]], sizeof pts[i]);
}

static double direct_us(double tol, int reps, size_t n)
{
    double r[64], rc[64], acc = 0.0;
    int k;
    for (k = 0; k < reps; k++) {
        double t0 = now(), c0 = tcpu(), v;
        size_t i;
        for (i = 0; i < n; i++) {
            ctd_sigma_rel2(pts[i][0], pts[i][1], pts[i][2], tol, &v);
            acc += v;
        }
        r[k] = (now() - t0) / (double)n * 1e6;
        rc[k] = (tcpu() - c0) / (double)n * 1e6;
    }
    sink = acc;
    med_cpu = median(rc, reps);
    return median(r, reps);
}

/* ---- warp study (bench_renorm REPS warps) ------------------------------ */

/* The warps of enum ctd_warp used below, with their inverses (the bench
 * uses the public API only, so it carries its own copies). */
static double warp_f(int w, double a, double x)
{
    switch (w) {
    case CTD_WARP_LOG: return log(x + a);
    case CTD_WARP_POW: return pow(x, a);
    case CTD_WARP_LOG1PSQ: return log1p((x / a) * (x / a));
    case CTD_WARP_NEGLOG: return -log(a - x);
    default: return x;
    }
}

static double warp_inv(int w, double a, double y)
{
    switch (w) {
    case CTD_WARP_LOG: return exp(y) - a;
    case CTD_WARP_POW: return pow(y, 1.0 / a);
    case CTD_WARP_LOG1PSQ: return a * sqrt(expm1(y));
    case CTD_WARP_NEGLOG: return a - exp(-y);
    default: return y;
    }
}

/* Node counts one axis needs, alone, for a maximum interpolation error tol:
 * along the axis, linear interpolation in the warped coordinate w with
 * spacing h errs by h^2/8 |v_ww| in the stored value v, i.e. by
 * g(w) h^2 with g = |dT/dv| |v_ww| / 8 in T (dT/dv = 1 - T for LOG1M).
 * With g the maximum over many (other-axis) points, uniform nodes need
 * (w1 - w0) sqrt(max g / tol) cells and optimally placed (equidistributed)
 * nodes int sqrt(g / tol) dw.  Any tensor grid needs at least these counts
 * on that axis, whatever it does on the others. */
#define ST_OTHERS 48
static void axis_study(const char *table, int ax, int warp, double a, double lo, double hi,
                       const double dom[3][2], int log1m, double tol, int nf)
{
    static double v[4096], g[4096];
    double w0 = warp_f(warp, a, lo), w1 = warp_f(warp, a, hi), h = (w1 - w0) / (nf - 1);
    double gmax = 0.0, neq = 0.0, xmax = lo;
    uint64_t keep = rng;
    int i, m;
    rng = 777; /* the same other-axis points for every warp */
    for (i = 1; i < nf - 1; i++)
        g[i] = 0.0;
    for (m = 0; m < ST_OTHERS; m++) {
        double q[3];
        /* s: half uniform, half 1 - s log-uniform down to 1e-8 (capped at
         * the axis range); b log-uniform; c half uniform, half c - 1
         * log-uniform. */
        double u = urand(), sl = dom[0][1] >= 1.0 ? 1e-8 : 1.0 - dom[0][1];
        q[0] = m % 2 ? dom[0][0] + (dom[0][1] - dom[0][0]) * u : 1.0 - pow(sl, u);
        if (q[0] < dom[0][0])
            q[0] = dom[0][0];
        q[1] = dom[1][0] * pow(dom[1][1] / dom[1][0], urand());
        u = urand();
        q[2] = m % 4 < 2 ? dom[2][0] + (dom[2][1] - dom[2][0]) * u
                         : 1.0 + (dom[2][0] - 1.0) * pow((dom[2][1] - 1.0) / (dom[2][0] - 1.0), u);
        for (i = 0; i < nf; i++) {
            double x = i == 0 ? lo : i == nf - 1 ? hi : warp_inv(warp, a, w0 + h * i), t;
            q[ax] = x;
            ctd_sigma_rel2(q[0], q[1], q[2], 1e-12, &t);
            v[i] = log1m ? -log1p(-(t < 1.0 - 1e-16 ? t : 1.0 - 1e-16)) : t;
        }
        for (i = 1; i < nf - 1; i++) {
            double d2 = fabs(v[i + 1] - 2.0 * v[i] + v[i - 1]) / (h * h) / 8.0;
            if (log1m)
                d2 *= exp(-v[i]);
            if (d2 > g[i])
                g[i] = d2;
        }
    }
    for (i = 1; i < nf - 1; i++) {
        neq += sqrt(g[i] / tol) * h;
        if (g[i] > gmax) {
            gmax = g[i];
            xmax = warp_inv(warp, a, w0 + h * i);
        }
    }
    rng = keep;
    printf("  %-10s %-9s %-8s a=%-11.10g: uniform nodes %7.0f, optimal nodes %5.0f "
           "(max curvature at %.6g)\n", table, ax == 0 ? "sin_theta" : ax == 1 ? "b" : "c",
           warp == CTD_WARP_LOG ? "LOG" : warp == CTD_WARP_POW ? "POW" :
           warp == CTD_WARP_LOG1PSQ ? "LOG1PSQ" : warp == CTD_WARP_NEGLOG ? "NEGLOG" : "LINEAR",
           a, (w1 - w0) * sqrt(gmax / tol), neq, xmax);
}

/* A preset with some axes overridden (NULL name = keep). */
static void variant(const char *range, const char *label, const ctd_axis_override *ov3)
{
    ctd_axis_override ov[3];
    ctd_gen_opts o;
    ctd_table *t = NULL;
    size_t n = 0;
    int d, rc;
    for (d = 0; d < 3; d++)
        if (ov3[d].name != NULL)
            ov[n++] = ov3[d];
    ctd_gen_opts_init(&o);
    o.range = range;
    o.overrides = ov;
    o.n_overrides = n;
    rc = ctd_generate("renorm", &o, &t);
    if (rc == CTD_OK)
        printf("  %-7s %-44s %8zu values: max abs error %s\n", range, label,
               ctd_table_value_count(t), ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
    else
        printf("  %-7s %-44s: %s\n", range, label, ctd_strerror(rc));
    ctd_table_free(t);
}

static ctd_axis_override ovr(const char *name, size_t n, int warp, double a)
{
    ctd_axis_override o;
    o.name = name;
    o.lo = o.hi = NAN;
    o.n = n;
    o.warp = warp;
    o.warp_a = a;
    o.interp = 0;
    return o;
}

static void warp_study(void)
{
    static const double dc[3][2] = {{0.0, 1.0}, {0.05, 300.0}, {1.01, 3.1}};
    static const double dd[3][2] = {{0.0, 0.99}, {0.1, 1000.0}, {1.01, 101.0}};
    const ctd_axis_override keep = {NULL, NAN, NAN, 0, -1, 0.0, 0};
    ctd_axis_override v[3];
    int e;
    printf("warp study: 3-D tables, nodes uniform in the overriding warp\n");
    v[0] = v[1] = v[2] = keep;
    variant("compact", "preset", v);
    v[1] = ovr("b", 39, CTD_WARP_LOG1PSQ, 1.0);
    variant("compact", "b LOG1PSQ a=1", v);
    v[1] = ovr("b", 39, CTD_WARP_LOG1PSQ, 0.5);
    variant("compact", "b LOG1PSQ a=0.5", v);
    v[1] = keep;
    v[0] = ovr("sin_theta", 32, CTD_WARP_NEGLOG, 1.0 + 1e-8);
    variant("compact", "sin_theta NEGLOG a=1+1e-8", v);
    v[0] = ovr("sin_theta", 32, CTD_WARP_NEGLOG, 1.0 + 1e-5);
    variant("compact", "sin_theta NEGLOG a=1+1e-5", v);
    v[0] = keep;
    v[2] = ovr("c", 16, CTD_WARP_LINEAR, 0.0);
    variant("compact", "c linear", v);
    v[0] = ovr("sin_theta", 48, -1, 0.0);
    v[1] = ovr("b", 52, CTD_WARP_LOG1PSQ, 1.0);
    v[2] = ovr("c", 8, CTD_WARP_LINEAR, 0.0);
    variant("compact", "48 s, b 52 LOG1PSQ a=1, c 8 linear", v);
    v[0] = v[1] = v[2] = keep;
    variant("default", "preset", v);
    v[1] = ovr("b", 128, CTD_WARP_LOG1PSQ, 1.0);
    variant("default", "b LOG1PSQ a=1", v);
    v[1] = keep;
    v[0] = ovr("sin_theta", 80, CTD_WARP_NEGLOG, 1.0);
    variant("default", "sin_theta NEGLOG a=1", v);
    v[0] = keep;
    v[2] = ovr("c", 96, CTD_WARP_LINEAR, 0.0);
    variant("default", "c linear", v);
    v[0] = ovr("sin_theta", 128, -1, 0.0);
    v[1] = ovr("b", 204, -1, 0.0);
    v[2] = ovr("c", 153, -1, 0.0);
    variant("default", "preset warps, counts x1.6 (32 MB in f64)", v);

    printf("warp study: node counts each axis needs alone (48 other-axis points)\n");
    for (e = 1; e >= 0; e--) {
        const char *tc = e ? "compact" : "compact-id";
        axis_study(tc, 0, CTD_WARP_POW, 2.0, 0.0, 1.0, dc, e, 1e-5, 4000);
        axis_study(tc, 0, CTD_WARP_NEGLOG, 1.0 + 1e-8, 0.0, 1.0, dc, e, 1e-5, 3000);
        axis_study(tc, 1, CTD_WARP_LOG, 0.0, 0.05, 300.0, dc, e, 1e-5, 1500);
        axis_study(tc, 1, CTD_WARP_LOG1PSQ, 1.0, 0.05, 300.0, dc, e, 1e-5, 1500);
        axis_study(tc, 1, CTD_WARP_LOG1PSQ, 0.5, 0.05, 300.0, dc, e, 1e-5, 1500);
        axis_study(tc, 2, CTD_WARP_LINEAR, 0.0, 1.01, 3.1, dc, e, 1e-5, 300);
        axis_study(tc, 2, CTD_WARP_LOG, -0.5, 1.01, 3.1, dc, e, 1e-5, 300);
        axis_study(tc, 2, CTD_WARP_LOG, -1.0, 1.01, 3.1, dc, e, 1e-5, 300);
    }
    for (e = 0; e <= 1; e++) {
        const char *td = e ? "dflt-l1m" : "default";
        axis_study(td, 0, CTD_WARP_POW, 2.0, 0.0, 0.99, dd, e, 1e-6, 3000);
        axis_study(td, 0, CTD_WARP_NEGLOG, 1.0, 0.0, 0.99, dd, e, 1e-6, 3000);
        axis_study(td, 1, CTD_WARP_LOG, 0.0, 0.1, 1000.0, dd, e, 1e-6, 1500);
        axis_study(td, 1, CTD_WARP_LOG1PSQ, 1.0, 0.1, 1000.0, dd, e, 1e-6, 1500);
        axis_study(td, 2, CTD_WARP_LINEAR, 0.0, 1.01, 101.0, dd, e, 1e-6, 800);
        axis_study(td, 2, CTD_WARP_LOG, -1.0, 1.01, 101.0, dd, e, 1e-6, 800);
    }
}

/* The same table (nodes, values, encoding) with every axis linear. */
static ctd_table *linear_copy(const ctd_table *t)
{
    ctd_axis ax[3] = {{0}};
    const char *ch[1] = {"sigma_rel2"};
    ctd_table *l = NULL;
    int d;
    for (d = 0; d < 3; d++) {
        ctd_table_axis(t, d, &ax[d]);
        ax[d].interp = 1;
    }
    if (ctd_table_create(&l, "renorm", ctd_table_dtype(t), 3, ax, 1, ch) != CTD_OK) {
        fprintf(stderr, "linear_copy failed\n");
        exit(1);
    }
    ctd_table_set_encoding(l, 0, ctd_table_encoding(t, 0));
    /* (t may hold float: f32; l, being filled, holds double) */
    ctd_table_values_copy(t, 0, ctd_table_value_count(t), ctd_table_values(l));
    return l;
}

/* Independent error check at n random points of a table's range (not the
 * generator's cell centres): 35 % s uniform, 45 % 1 - s log-uniform from
 * 1e-1 down to the range's end (1e-9 when it reaches s = 1), 10 % at the
 * upper s end, 10 % at s = 0; b log-uniform; c half uniform, half c - 1
 * log-uniform; 1 point in 7 at a b end, 1 in 5 at a c end. */
static double random_check(const ctd_table *t, size_t n)
{
    ctd_axis a[3] = {{0}};
    double emax = 0.0;
    uint64_t keep = rng;
    size_t i;
    int d;
    for (d = 0; d < 3; d++)
        ctd_table_axis(t, d, &a[d]);
    rng = 4242;
    for (i = 0; i < n; i++) {
        double s0 = a[0].nodes[0], s1 = a[0].nodes[a[0].n - 1];
        double b0 = a[1].nodes[0], b1 = a[1].nodes[a[1].n - 1];
        double c0 = a[2].nodes[0], c1 = a[2].nodes[a[2].n - 1];
        double u = urand(), s, b, c, got, want;
        double lo = s1 >= 1.0 ? 1e-9 : 1.0 - s1;
        if (u < 0.35)
            s = s0 + (s1 - s0) * urand();
        else if (u < 0.8)
            s = 1.0 - lo * pow(0.1 / lo, urand());
        else
            s = u < 0.9 ? s1 : s0;
        if (s < s0)
            s = s0;
        if (s > s1)
            s = s1;
        b = i % 7 == 0 ? (i % 2 ? b0 : b1) : b0 * pow(b1 / b0, urand());
        u = urand();
        c = i % 5 == 0 ? (i % 3 ? c1 : c0)
                       : i % 2 ? c0 + (c1 - c0) * u
                               : 1.0 + (c0 - 1.0) * pow((c1 - 1.0) / (c0 - 1.0), u);
        ctd_renorm_eval(t, s, b, c, 0, &got, NULL);
        ctd_sigma_rel2(s, b, c, 1e-12, &want);
        if (fabs(got - want) > emax)
            emax = fabs(got - want);
    }
    rng = keep;
    return emax;
}

int main(int argc, char **argv)
{
    int reps = argc > 1 ? atoi(argv[1]) : 5, k, th;
    /* the presets in f64, compact and default also in f32 (held as float) */
    const char *ranges[5] = {"hp17", "default", "compact", "compact", "default"};
    ctd_table *tab[5];
    double gen[5], r[64];

    if (reps < 1 || reps > 63)
        reps = 5;
    if (argc > 2 && strcmp(argv[2], "warps") == 0) {
        warp_study();
        return 0;
    }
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
    for (k = 0; k < 5; k++) {
        gen_dtype = k >= 3 ? CTD_F32 : CTD_F64;
        tab[k] = generate(ranges[k], 0, &gen[k]);
        printf("generate %-7s %s (%zu values, %zu bytes, all CPUs): %.3f s wall, %.3f s cpu, "
               "max abs error %s recorded, %.3e random check (200,000 points)\n",
               ranges[k], k >= 3 ? "f32" : "f64", ctd_table_value_count(tab[k]),
               ctd_table_value_count(tab[k]) * (k >= 3 ? 4 : 8), gen[k], last_cpu,
               ctd_table_meta_get(tab[k], "error.max_abs.sigma_rel2"),
               random_check(tab[k], 200000));
    }
    gen_dtype = CTD_F64;
    for (k = 0; k < 5; k++) {
        ctd_table *lin = linear_copy(tab[k]);
        double w, wc, wl, wlc;
        int compact = k == 2 || k == 3;
        make_points(compact ? 2 : 0);
        w = lookup_ns(tab[k], reps);
        wc = med_cpu;
        wl = lookup_ns(lin, reps);
        wlc = med_cpu;
        printf("lookup %-7s %s: %s %.1f ns wall, %.1f ns cpu; same nodes linear %.1f ns wall, "
               "%.1f ns cpu, error %.3e (random points of the %s range)\n", ranges[k],
               k >= 3 ? "f32" : "f64", k == 0 ? "linear (preset)" : "cubic", w, wc, wl, wlc,
               random_check(lin, 20000), compact ? "compact" : "HP17");
        printf("batch  %-7s %s: %s %.1f ns cpu per point (ctd_table_eval_batch, the same "
               "points); same nodes linear %.1f ns\n", ranges[k], k >= 3 ? "f32" : "f64",
               k == 0 ? "linear (preset)" : "cubic", batch_ns(tab[k], reps),
               batch_ns(lin, reps));
        if (k == 1 || k == 4) {
            /* the default table (26.5 MB in f64, 13.3 MB in f32, beyond the
             * caches): random order waits on memory; the same points in
             * cell order */
            double sc, sl;
            sort_points_by_cell(tab[k]);
            sc = batch_ns(tab[k], reps);
            sl = batch_ns(lin, reps);
            printf("batch  %-7s %s: cubic %.1f ns cpu per point, the same points in the order "
                   "of their cells; same nodes linear %.1f ns\n", ranges[k],
                   k >= 3 ? "f32" : "f64", sc, sl);
        }
        ctd_table_free(lin);
    }
    make_points(0);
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
    /* Error against size: the compact f64 preset's counts scaled by f on
     * every axis (cubic error ~ f^-4, size ~ f^3). */
    for (k = 0; k < 3; k++) {
        static const double f[3] = {1.0, 1.5, 2.0};
        ctd_axis_override ov[3];
        ctd_gen_opts o;
        ctd_table *t = NULL;
        int d;
        ctd_gen_opts_init(&o);
        o.range = "compact";
        for (d = 0; d < 3; d++) {
            ctd_axis a = {0};
            ctd_table_axis(tab[2], d, &a);
            ov[d].name = a.name;
            ov[d].lo = ov[d].hi = NAN;
            ov[d].n = (size_t)ceil((double)(a.n - 1) * f[k]) + 1;
            ov[d].warp = -1;
            ov[d].warp_a = 0.0;
            ov[d].interp = 0;
        }
        o.overrides = ov;
        o.n_overrides = 3;
        if (ctd_generate("renorm", &o, &t) == CTD_OK)
            printf("compact f64 x%.1f per axis (%zu x %zu x %zu = %zu values): max abs error %s\n",
                   f[k], ov[0].n, ov[1].n, ov[2].n, ctd_table_value_count(t),
                   ctd_table_meta_get(t, "error.max_abs.sigma_rel2"));
        ctd_table_free(t);
    }
    for (k = 0; k < 5; k++)
        ctd_table_free(tab[k]);
    return 0;
}
