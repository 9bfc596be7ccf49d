/*
 * bench_core.c - cost of the table core's lookups (src/runtime/table.c), independent
 * of any physics.
 *
 * Builds tables of rank 1..4 with the sizes ctd actually uses (g1: 1000 t
 * nodes and 100 x 1000; renorm: 100^3; conv: 25 x 10 x 11 x 43 with three
 * channels), on three kinds of axes:
 *   uniform  - nodes equally spaced in x (linear warp): the cell is computed;
 *   warped   - nodes equally spaced in w(x) = ln(x + 1): computed, plus a log;
 *   irregular- nodes with no spacing rule: the cell is found by bisection;
 *   relative - (rank 4 only) axis 1 stored relative to a piecewise-linear
 *              function of axis 0, as conv's beta / betamax(p).
 * and both element types (f32 rounds the stored values; lookups always run in
 * double, so the two should cost the same - this measures that claim).
 *
 * The values are a linear function of the warped coordinates, which a
 * multilinear lookup reproduces exactly inside the table, so every timed run
 * also checks its results (max |lookup - exact| is printed; f32 tables are
 * checked against the rounded node values, which is the same function up to
 * 6e-8 relative).
 *
 * It ends with "floor" lines: the same lookups written inline without the
 * library's checks, at the shapes of the range presets (read from plan-only
 * generations, so they follow the presets), and the memory's rate.
 *
 * Each case is timed R times (default 11; env CTD_BENCH_REPS) over a fixed
 * set of 2^15 seeded query points, once through ctd_table_eval point by point
 * ("single") and once through ctd_table_eval_batch ("batch").  Two access
 * patterns: "random" draws points uniformly over the whole table (a table of
 * 8 MB then misses the caches on nearly every lookup: the worst case), "local"
 * draws them in a box of 1/16 of every axis range around the middle (what a
 * renderer sees from neighbouring pixels on one material).  Printed: the
 * median ns per lookup, and the spread as (min..max) over the R runs.
 * Timing: CLOCK_THREAD_CPUTIME_ID (thread CPU time; see now_s).
 */
#include "ctd.h"

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NPTS (1u << 15)
#define MAXREPS 101

/* CPU time of this thread: the lookups are single-threaded, and on a shared
 * machine wall time mostly measures the other processes. */
static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static unsigned long long rng_state = 0x1234abcd5678ef01ull;
static double urand(void) /* xorshift64*, uniform in [0, 1) */
{
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (double)((rng_state * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

enum kind { K_UNIFORM, K_WARPED, K_IRREGULAR, K_RELATIVE };
static const char *kind_name[] = {"uniform", "warped", "irregular", "relative"};

/* Interpolation coordinate of node positions, as the library defines it. */
static double wcoord(enum kind k, double x)
{
    return k == K_WARPED ? log(x + 1.0) : x;
}

typedef struct bcase {
    int rank, nch;
    size_t n[4];
} bcase;

static double median_of(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Knots of the relative axis: f(x0) = 0.5 + x0 / (n0 - 1) on axis 0's range. */
static double rel_f(double x0, double hi0)
{
    return 0.5 + x0 / hi0;
}

static int run_case(const bcase *bc, enum kind kind, int dtype, int local, int reps)
{
    ctd_axis ax[4] = {{0}};
    double *nodes[4] = {NULL, NULL, NULL, NULL};
    double relx[2], rely[2];
    double coef[4] = {1.0, -0.75, 0.5, 0.25};
    static const char *chn[3] = {"a", "b", "c"};
    static const char *names[4] = {"x0", "x1", "x2", "x3"};
    ctd_table *t = NULL;
    double *coords = NULL, *exact = NULL, *out = NULL;
    double ts[MAXREPS], tb[MAXREPS];
    double maxerr = 0.0, sink = 0.0;
    size_t nvals, i, k;
    int d, r, rc = 1;

    memset(ax, 0, sizeof ax);
    for (d = 0; d < bc->rank; d++) {
        size_t n = bc->n[d];
        nodes[d] = malloc(n * sizeof(double));
        if (nodes[d] == NULL)
            goto done;
        for (i = 0; i < n; i++) {
            double x = (double)i;
            if (kind == K_WARPED)
                x = exp(5.0 * (double)i / (double)(n - 1)) - 1.0; /* w = ln(x+1) uniform */
            else if (kind == K_IRREGULAR)
                x = (double)i + 0.3 * sin(1.7 * (double)i);        /* no spacing rule */
            nodes[d][i] = x;
        }
        ax[d].name = names[d];
        ax[d].unit = "1";
        ax[d].warp = kind == K_WARPED ? CTD_WARP_LOG : CTD_WARP_LINEAR;
        ax[d].warp_a = kind == K_WARPED ? 1.0 : 0.0;
        ax[d].n = n;
        ax[d].nodes = nodes[d];
        ax[d].clamp_lo = NAN;
        ax[d].clamp_hi = NAN;
    }
    if (kind == K_RELATIVE) {
        relx[0] = 0.0;
        relx[1] = nodes[0][bc->n[0] - 1];
        rely[0] = rel_f(relx[0], relx[1]);
        rely[1] = rel_f(relx[1], relx[1]);
        ax[1].rel_axis = 0;
        ax[1].rel_n = 2;
        ax[1].rel_x = relx;
        ax[1].rel_y = rely;
    }
    if (ctd_table_create(&t, "bench", dtype, bc->rank, ax, bc->nch, chn) != CTD_OK) {
        fprintf(stderr, "bench_core: ctd_table_create failed\n");
        goto done;
    }
    /* value(node) = sum_d coef_d w_d + ch, a multilinear-exact function.  f32
     * values are rounded here as a file would store them. */
    {
        double *v = ctd_table_values(t);
        size_t idx[4] = {0, 0, 0, 0};
        nvals = ctd_table_value_count(t) / (size_t)bc->nch;
        for (k = 0; k < nvals; k++) {
            double s = 0.0;
            int c;
            for (d = 0; d < bc->rank; d++)
                s += coef[d] * wcoord(kind, nodes[d][idx[d]]);
            for (c = 0; c < bc->nch; c++) {
                double val = s + (double)c;
                v[k * (size_t)bc->nch + (size_t)c] = dtype == CTD_F32 ? (double)(float)val : val;
            }
            for (d = bc->rank - 1; d >= 0; d--) {
                if (++idx[d] < bc->n[d])
                    break;
                idx[d] = 0;
            }
        }
    }
    coords = malloc(NPTS * (size_t)bc->rank * sizeof(double));
    exact = malloc(NPTS * (size_t)bc->nch * sizeof(double));
    out = malloc(NPTS * (size_t)bc->nch * sizeof(double));
    if (coords == NULL || exact == NULL || out == NULL)
        goto done;
    for (k = 0; k < NPTS; k++) {
        double s = 0.0;
        int c;
        for (d = 0; d < bc->rank; d++) {
            double lo = nodes[d][0], hi = nodes[d][bc->n[d] - 1];
            double x = local ? lo + (hi - lo) * (0.5 + (urand() - 0.5) / 16.0)
                             : lo + (hi - lo) * urand();
            double xs = x;
            if (kind == K_RELATIVE && d == 1) {
                /* absolute coordinate whose stored (relative) value is x */
                xs = x;
                x = x * rel_f(coords[k * (size_t)bc->rank], relx[1]);
            }
            coords[k * (size_t)bc->rank + (size_t)d] = x;
            s += coef[d] * wcoord(kind, xs);
        }
        for (c = 0; c < bc->nch; c++)
            exact[k * (size_t)bc->nch + (size_t)c] = s + (double)c;
    }

    for (r = 0; r < reps; r++) {
        double t0 = now_s(), t1, t2;
        for (k = 0; k < NPTS; k++) {
            unsigned cl;
            ctd_table_eval(t, coords + k * (size_t)bc->rank, out + k * (size_t)bc->nch, &cl);
        }
        t1 = now_s();
        sink += out[0];
        ctd_table_eval_batch(t, NPTS, coords, out, NULL);
        t2 = now_s();
        sink += out[NPTS - 1];
        ts[r] = (t1 - t0) * 1e9 / NPTS;
        tb[r] = (t2 - t1) * 1e9 / NPTS;
    }
    for (k = 0; k < NPTS * (size_t)bc->nch; k++) {
        double e = fabs(out[k] - exact[k]);
        if (e > maxerr)
            maxerr = e;
    }
    {
        double smin, smax, bmin, bmax, sm, bm;
        char shape[64];
        int pos = 0;
        for (d = 0; d < bc->rank; d++)
            pos += snprintf(shape + pos, sizeof shape - (size_t)pos, "%s%zu", d ? "x" : "",
                            bc->n[d]);
        sm = median_of(ts, reps);
        smin = ts[0];
        smax = ts[reps - 1];
        bm = median_of(tb, reps);
        bmin = tb[0];
        bmax = tb[reps - 1];
        printf("%-4d %-12s %-2d %-9s %-3s %-6s %8.2f (%6.2f..%6.2f) %8.2f (%6.2f..%6.2f)  %.1e\n",
               bc->rank, shape, bc->nch, kind_name[kind], dtype == CTD_F32 ? "f32" : "f64",
               local ? "local" : "random",
               sm, smin, smax, bm, bmin, bmax, maxerr);
    }
    /* f32 rounding of values ~1e3 is ~6e-5 absolute; anything larger is a bug. */
    rc = maxerr <= (dtype == CTD_F32 ? 1e-3 : 1e-9) && isfinite(sink) ? 0 : 1;
    if (rc)
        fprintf(stderr, "bench_core: lookup check failed (max err %g)\n", maxerr);
done:
    for (d = 0; d < 4; d++)
        free(nodes[d]);
    free(coords);
    free(exact);
    free(out);
    ctd_table_free(t);
    return rc;
}

/* The floor of this machine for a g1-like lookup: a bilinear lookup over an
 * np x nt array written inline with no checks at all (no clamping, NaN or
 * flag handling, no relative axis): p's cell from w = p/(p + 0.2), t's cell
 * from w = t/(t + 1), one division each.  Any lookup with the library's
 * guarantees costs more; this says what a target below it would mean here. */
static double bare_floor(size_t np, size_t nt, int reps)
{
    double *v = malloc(np * nt * sizeof *v), *pp = malloc(NPTS * sizeof *pp);
    double *tt = malloc(NPTS * sizeof *tt), runs[MAXREPS], med, sum = 0.0;
    double w0 = 0.05 / 0.25, dw = (5.0 / 5.2 - w0) / (double)(np - 1);
    size_t i;
    int r;
    if (v == NULL || pp == NULL || tt == NULL) {
        free(v);
        free(pp);
        free(tt);
        return NAN;
    }
    for (i = 0; i < np * nt; i++)
        v[i] = urand();
    for (i = 0; i < NPTS; i++) {
        pp[i] = 0.05 + 4.95 * urand();
        tt[i] = pow(10.0, -3.0 + 12.0 * urand());
    }
    for (r = 0; r < reps; r++) {
        double t0 = now_s();
        int k;
        for (k = 0; k < 8; k++)
            for (i = 0; i < NPTS; i++) {
                double p = pp[i], t = tt[i];
                double g = (p / (p + 0.2) - w0) / dw, h = t / (t + 1.0) * (double)(nt - 1);
                size_t a = (size_t)g, b = (size_t)h;
                double s0, s1;
                const double *c;
                a = a > np - 2 ? np - 2 : a;
                b = b > nt - 2 ? nt - 2 : b;
                s0 = g - (double)a;
                s1 = h - (double)b;
                c = v + a * nt + b;
                sum += (1.0 - s0) * ((1.0 - s1) * c[0] + s1 * c[1]) +
                       s0 * ((1.0 - s1) * c[nt] + s1 * c[nt + 1]);
            }
        runs[r] = (now_s() - t0) / (8.0 * NPTS) * 1e9;
    }
    med = median_of(runs, reps);
    printf("# floor: bare inline bilinear, %zu x %zu f64, no checks: %.2f ns (checksum %.6g)\n",
           np, nt, med, sum);
    free(v);
    free(pp);
    free(tt);
    return med;
}

/* The same floor for rank 3 (one channel) and rank 4 (three channels, as
 * conv): multilinear over an array of the given shape, coordinates already
 * in cell units (no warp, no clamping, no checks). */
static double bare_floor_nd(int rank, const size_t *shape, int nch, int reps)
{
    size_t tot = (size_t)nch, st[4], co[8], i;
    double *v, *q, runs[MAXREPS], med, sum = 0.0;
    int d, r;
    for (d = rank - 1; d >= 0; d--) {
        st[d] = tot;
        tot *= shape[d];
    }
    v = malloc(tot * sizeof *v);
    q = malloc((size_t)rank * NPTS * sizeof *q);
    if (v == NULL || q == NULL) {
        free(v);
        free(q);
        return NAN;
    }
    for (i = 0; i < 8; i++) /* corner offsets over the first three axes */
        co[i] = (i & 1 ? st[0] : 0) + (i & 2 ? st[1] : 0) + (i & 4 && rank > 2 ? st[2] : 0);
    for (i = 0; i < tot; i++)
        v[i] = urand();
    for (i = 0; i < (size_t)rank * NPTS; i++)
        q[i] = urand() * (double)(shape[i % (size_t)rank] - 1) * 0.999999;
    for (r = 0; r < reps; r++) {
        double t0 = now_s();
        int k;
        for (k = 0; k < 8; k++)
            for (i = 0; i < NPTS; i++) {
                const double *x = q + (size_t)rank * i;
                double f[4];
                size_t base = 0;
                int c;
                for (d = 0; d < rank; d++) {
                    size_t j = (size_t)x[d];
                    f[d] = x[d] - (double)j;
                    base += j * st[d];
                }
                for (c = 0; c < nch; c++) {
                    const double *b = v + base + c;
                    double a0, a1, a2, a3;
                    if (rank == 3) {
                        a0 = b[0] + f[2] * (b[st[2]] - b[0]);
                        a1 = b[st[1]] + f[2] * (b[st[1] + st[2]] - b[st[1]]);
                        a2 = b[st[0]] + f[2] * (b[st[0] + st[2]] - b[st[0]]);
                        a3 = b[st[0] + st[1]] + f[2] * (b[st[0] + st[1] + st[2]] - b[st[0] + st[1]]);
                        a0 += f[1] * (a1 - a0);
                        a2 += f[1] * (a3 - a2);
                        sum += a0 + f[0] * (a2 - a0);
                    } else {
                        double e[8];
                        unsigned m;
                        for (m = 0; m < 8; m++)
                            e[m] = b[co[m]] + f[3] * (b[co[m] + st[3]] - b[co[m]]);
                        for (m = 0; m < 4; m++)
                            e[m] += f[2] * (e[m + 4] - e[m]);
                        a0 = e[0] + f[1] * (e[2] - e[0]);
                        a1 = e[1] + f[1] * (e[3] - e[1]);
                        sum += a0 + f[0] * (a1 - a0);
                    }
                }
            }
        runs[r] = (now_s() - t0) / (8.0 * NPTS) * 1e9;
    }
    med = median_of(runs, reps);
    printf("# floor: bare inline multilinear, rank %d", rank);
    for (d = 0; d < rank; d++)
        printf("%s%zu", d ? "x" : " ", shape[d]);
    printf(" x %d ch f64, no warps or checks: %.2f ns (checksum %.6g)\n", nch, med, sum);
    free(v);
    free(q);
    return med;
}

/* The floor for a cubic rank-3 lookup (renorm's presets): the 4 x 4 x 4
 * tensor product over an array of the given shape, coordinates already in
 * cell units, uniform Lagrange weights (no warp, search, limiter, decoding
 * or checks). */
static double bare_floor_cubic3(const size_t *shape, int reps)
{
    size_t tot = shape[0] * shape[1] * shape[2], s0 = shape[1] * shape[2], s1 = shape[2], i;
    double *v = malloc(tot * sizeof *v), *q = malloc(3 * NPTS * sizeof *q);
    double runs[MAXREPS], med, sum = 0.0;
    int r;
    if (v == NULL || q == NULL) {
        free(v);
        free(q);
        return NAN;
    }
    for (i = 0; i < tot; i++)
        v[i] = urand();
    for (i = 0; i < 3 * NPTS; i++)
        q[i] = urand() * (double)(shape[i % 3] - 1) * 0.999999;
    for (r = 0; r < reps; r++) {
        double t0 = now_s();
        int k;
        for (k = 0; k < 4; k++)
            for (i = 0; i < NPTS; i++) {
                double wt[3][4], acc = 0.0;
                size_t base = 0;
                int d, a, b;
                for (d = 0; d < 3; d++) {
                    double x = q[3 * i + (size_t)d], u, u1, u2, u3;
                    size_t j = (size_t)x;
                    j = j > 0 ? j - 1 : 0;
                    j = j < shape[d] - 4 ? j : shape[d] - 4;
                    u = x - (double)j;
                    u1 = u - 1.0;
                    u2 = u - 2.0;
                    u3 = u - 3.0;
                    wt[d][0] = -(u1 * u2 * u3) * (1.0 / 6.0);
                    wt[d][1] = u * u2 * u3 * 0.5;
                    wt[d][2] = -(u * u1 * u3) * 0.5;
                    wt[d][3] = u * u1 * u2 * (1.0 / 6.0);
                    base += j * (d == 0 ? s0 : d == 1 ? s1 : 1);
                }
                for (a = 0; a < 4; a++) {
                    double a1 = 0.0;
                    for (b = 0; b < 4; b++) {
                        const double *row = v + base + (size_t)a * s0 + (size_t)b * s1;
                        a1 += wt[1][b] * (wt[2][0] * row[0] + wt[2][1] * row[1] +
                                          wt[2][2] * row[2] + wt[2][3] * row[3]);
                    }
                    acc += wt[0][a] * a1;
                }
                sum += acc;
            }
        runs[r] = (now_s() - t0) / (4.0 * NPTS) * 1e9;
    }
    med = median_of(runs, reps);
    printf("# floor: bare inline cubic, rank 3 %zux%zux%zu x 1 ch f64 (%.1f MB), no warps, "
           "searches, limiter or checks: %.2f ns (checksum %.6g)\n", shape[0], shape[1],
           shape[2], (double)tot * 8e-6, med, sum);
    free(v);
    free(q);
    return med;
}

/* The memory floor: random 64-byte cache lines read from a 32 MB array
 * (bigger than the 8 MB L3 here, like the default renorm table's 26.5 MB),
 * 16 addresses prefetched ahead and then summed, so that the misses
 * overlap as in the library's staged batch.  Reported as lines per second
 * of wall time on 1 and 2 threads, and as the cubic lookups per second it
 * allows at 16 lines each (one per row of a 4 x 4 x 4 stencil; a row
 * straddling two lines needs more). */
#define LINES_N ((size_t)1 << 19)
#define LINES_READS 4000000L
typedef struct lines_arg {
    const double *v;
    uint64_t seed;
    double sum;
} lines_arg;

static void *lines_run(void *p)
{
    lines_arg *a = p;
    uint64_t s = a->seed;
    double acc = 0.0;
    long i;
    int q;
    for (i = 0; i < LINES_READS; i += 16) {
        size_t ix[16];
        for (q = 0; q < 16; q++) {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ix[q] = (size_t)(s >> 20) % LINES_N * 8;
#if defined(__GNUC__)
            __builtin_prefetch(a->v + ix[q]);
#endif
        }
        for (q = 0; q < 16; q++)
            acc += a->v[ix[q]];
    }
    a->sum = acc;
    return NULL;
}

static double wall_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void memory_floor(int reps)
{
    double *v = malloc(LINES_N * 64), runs[MAXREPS], sum = 0.0;
    size_t i;
    int th, r, k;
    if (v == NULL)
        return;
    for (i = 0; i < LINES_N * 8; i++)
        v[i] = 1.0;
    for (th = 1; th <= 2; th++) {
        double med;
        for (r = 0; r < reps; r++) {
            pthread_t tid[2];
            lines_arg a[2];
            int started = 0;
            double t0 = wall_s();
            for (k = 0; k < th; k++) {
                a[k].v = v;
                a[k].seed = 0x9e3779b97f4a7c15ull * (uint64_t)(2 * r + k + 1);
            }
            /* the second thread first, then the first in this one */
            if (th > 1)
                started = pthread_create(&tid[0], NULL, lines_run, &a[1]) == 0;
            if (th > 1 && !started)
                lines_run(&a[1]);
            lines_run(&a[0]);
            if (started)
                pthread_join(tid[0], NULL);
            runs[r] = (double)(th * LINES_READS) / (wall_s() - t0);
            for (k = 0; k < th; k++)
                sum += a[k].sum;
        }
        med = median_of(runs, reps);
        printf("# floor: memory, random 64-byte lines from a 32 MB array, %d thread%s: %.3g lines/s "
               "(wall), %.3g cubic lookups/s at 16 lines each (checksum %.6g)\n", th,
               th > 1 ? "s" : " ", med, med / 16.0, sum);
    }
    free(v);
}

/* The node counts of table id's range preset, from a plan-only generation
 * (CTD_GEN_PLAN: no value computed), so that the floors follow the presets.
 * 0, or 1 after saying why. */
static int preset_shape(const char *id, const char *range, int rank, size_t *shape)
{
    ctd_gen_opts o;
    ctd_table *t = NULL;
    char why[256] = "";
    int d, rc;
    ctd_gen_opts_init(&o);
    o.range = range;
    o.flags = CTD_GEN_PLAN;
    o.detail = why;
    o.detail_size = sizeof why;
    rc = ctd_generate(id, &o, &t);
    if (rc != CTD_OK || ctd_table_rank(t) != rank) {
        fprintf(stderr, "bench_core: the %s %s preset: %s\n", id, range,
                rc != CTD_OK ? why : "unexpected rank");
        ctd_table_free(t);
        return 1;
    }
    for (d = 0; d < rank; d++) {
        ctd_axis ax = {0};
        ctd_table_axis(t, d, &ax);
        shape[d] = ax.n;
    }
    ctd_table_free(t);
    return 0;
}

int main(void)
{
    static const bcase cases[] = {
        {1, 1, {1000, 0, 0, 0}},      /* a g1 t column          */
        {2, 1, {100, 1000, 0, 0}},    /* g1, hp17 layout        */
        {3, 1, {100, 100, 100, 0}},   /* renorm, hp17 layout    */
        {4, 3, {25, 10, 11, 43}},     /* conv, hp17 layout      */
    };
    const char *env = getenv("CTD_BENCH_REPS");
    int reps = env ? atoi(env) : 11;
    int fail = 0;
    size_t c;
    if (reps < 1)
        reps = 1;
    if (reps > MAXREPS)
        reps = MAXREPS;
    printf("# bench_core: CPU ns per lookup, median (min..max) of %d runs over %u points\n",
           reps, NPTS);
    printf("# %-2s %-12s %-2s %-9s %-3s %-6s %26s %26s  %s\n", "rank", "shape", "ch", "axes", "dt",
           "access", "single ns", "batch ns", "check");
    for (c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int k, dt, loc;
        int nk = cases[c].rank == 4 ? 4 : 3;
        for (k = 0; k < nk; k++)
            for (dt = CTD_F32; dt <= CTD_F64; dt++)
                for (loc = 0; loc <= 1; loc++)
                    fail |= run_case(&cases[c], (enum kind)k, dt, loc, reps);
    }
    {
        /* The floors at the presets' shapes: bilinear at g1 compact's and
         * default's, multilinear at the linear layouts of renorm and conv
         * (hp17), cubic at renorm compact's and default's. */
        size_t g1c[4], g1d[4], rn[4], cv[4], c3c[4], c3d[4];
        if (preset_shape("g1", "compact", 2, g1c) != 0 ||
            preset_shape("g1", "default", 2, g1d) != 0 ||
            preset_shape("renorm", "hp17", 3, rn) != 0 ||
            preset_shape("conv", "hp17", 4, cv) != 0 ||
            preset_shape("renorm", "compact", 3, c3c) != 0 ||
            preset_shape("renorm", "default", 3, c3d) != 0)
            return 1;
        bare_floor(g1c[0], g1c[1], reps);
        bare_floor(g1d[0], g1d[1], reps);
        bare_floor_nd(3, rn, 1, reps);
        bare_floor_nd(4, cv, 3, reps);
        bare_floor_cubic3(c3c, reps);
        bare_floor_cubic3(c3d, reps);
    }
    memory_floor(reps < 5 ? reps : 5);
    return fail;
}
