/*
 * conv_shape_probe.c - measures the form of table "lobe" (docs/lobe.md) with
 * other node counts and grids: ln C(theta_h) of the exact convolution at K nodes
 * uniform in a mesh coordinate q in [0, 1], read back by 4-point Lagrange
 * interpolation in q (what a cubic table axis does).
 *
 * The mesh coordinate is the lobe table's (src/runtime/lobe.h),
 * q = F(theta_h) / F(pi/2) with the density
 *   F'(t) = 1/(w + t) + kh/(wh + pi/2 - t) + ke/(we + |t - te|),
 * one term per feature of C, each a closed form of (p, beta, c, u), so that
 * node values are smooth in the parameters:
 *   - the peak at theta_h = 0, of half-width w = sqrt(wd^2 + ws^2), wd =
 *     beta (ln 2)^(1/(2p)) (D's) and ws = sqrt(2^(2/(c+1)) - 1)/(2u) (S's);
 *   - the horizon, where C falls like cos^2 (S's x^2 factor) to a floor:
 *     scale wh = 0.01, weight kh = 0.4;
 *   - D's edge at te = atan(beta), sharp for large p: width
 *     we = sqrt((te/(2p))^2 + 1/(2u)^2), weight ke = 0.6.
 *
 * Two measurements, errors as max |L/C - 1| over 901 theta_h where the exact
 * C >= 1e-3 C(0) (C by Funk-Hecke from the exact zonal coefficients):
 *   repr N K     the form at N random in-range points (p 0.2-5 in 1/p, beta
 *                0.002-0.5 in ln, c 1.01-7 in ln(c - 0.9), u 0-100 in
 *                ln(u + 0.5)) against the exact C, and the relative error
 *                of its energy int L sin cos dtheta_h over the hemisphere;
 *   interp N K   the same, with the node values interpolated (cubic per axis,
 *                in the warped coordinates) from the cells of the grid of the
 *                conv table in tables/ctd-default.ctd; prints the
 *                interpolation error (against the form at the point itself),
 *                the form's own error and the total;
 *   interp N K nP nB nC nU   the same on grids of that many nodes uniform in
 *                each warped coordinate over the range above (plus pads).
 *
 *   make build/bench/conv_shape_probe     (make bench builds and runs it too)
 *   build/bench/conv_shape_probe repr 300 48
 *   build/bench/conv_shape_probe interp 80 48 tables/ctd-default.ctd
 *   build/bench/conv_shape_probe interp 80 48 30 36 17 37
 * Without arguments it runs `repr 100 48` (about 15 s).
 *
 * It links libctd's internal physics (src/physics/conv.h).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ctd.h"
#include "physics/conv.h"
#include "runtime/axis.h"
#include "runtime/lobe.h"

#define HALF_PI 1.57079632679489661923
#define LCOEF (LFIT + 1)
#define KMAX 128
#define NTH 901
#define MAXN 64


static unsigned long long rng = 0x9E3779B97F4A7C15ULL;
static double rnd(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (double)(rng >> 11) * (1.0 / 9007199254740992.0);
}

/* C(theta_h) by Funk-Hecke from the zonal coefficients of S and D
 * (ctd__zonal_conv), to the degree ctd__conv_product_degree chooses */
typedef struct series {
    const double *sc, *dc;
    int L;
    double c0, ln_norm; /* C(0); ln N(p)/beta^2 */
} series;

static double series_at(const series *s, double th)
{
    return ctd__zonal_conv(s->sc, s->dc, s->L, cos(th));
}

static void series_make(series *s, double p, double beta, const double *sc, int ls,
                        const double *dc, int ld)
{
    s->sc = sc;
    s->dc = dc;
    s->L = ctd__conv_product_degree(sc, ls, dc, ld);
    s->c0 = series_at(s, 0.0);
    s->ln_norm = ctd__conv_log_norm(p) - 2.0 * log(beta);
}

/* The mesh of one (p, beta, c, u): the lobe table's (src/runtime/lobe.h). */
typedef ctd__lobe_mesh mesh;

static void mesh_make(mesh *m, double p, double beta, double c, double u)
{
    ctd__lobe_pbc k;
    ctd__lobe_pbc_make(&k, p, beta, c);
    ctd__lobe_mesh_make(m, &k, u);
}

static double mesh_q(const mesh *m, double th) { return ctd__lobe_q(m, th); }

static double mesh_theta(const mesh *m, double q) { return ctd__lobe_theta(m, q); }

/* ln of the normalised lobe C N(p)/beta^2 at the K nodes, C floored at
 * FLOOR C(0) (the series is exact to ~1e-14 C(0); below the floor the
 * values would only make the interpolation ring) */
#define FLOOR CTD__LOBE_FLOOR
static void nodes_of(const series *s, const mesh *m, int K, double *v)
{
    int k;
    for (k = 0; k < K; k++)
        v[k] = log(fmax(series_at(s, mesh_theta(m, (double)k / (K - 1))), FLOOR * s->c0)) +
               s->ln_norm;
}

static double form_at(const mesh *m, const double *v, int K, double th)
{
    return exp(ctd__lagrange4_at(v, (size_t)K, mesh_q(m, th) * (K - 1)));
}

static double theta_grid(int q)
{
    if (q == 0)
        return 0.0;
    if (q < 300)
        return 1e-6 * pow(0.3 / 1e-6, (q - 1) / 298.0);
    return 0.3 + (HALF_PI - 0.3) * (q - 300) / 600.0;
}

/* max |A/C - 1| (A from values va) and |A/B - 1| (B from vb, may be NULL)
 * where C >= 1e-3 C(0) */
static void errors(const series *s, const mesh *m, int K, const double *va, const double *vb,
                   double *e_exact, double *e_form)
{
    int q;
    *e_exact = *e_form = 0.0;
    for (q = 0; q < NTH; q++) {
        double th = theta_grid(q), C = series_at(s, th), a;
        if (!(C >= 1e-3 * s->c0))
            continue;
        a = form_at(m, va, K, th);
        *e_exact = fmax(*e_exact, fabs(a / (C * exp(s->ln_norm)) - 1.0));
        if (vb != NULL)
            *e_form = fmax(*e_form, fabs(a / form_at(m, vb, K, th) - 1.0));
    }
}

/* |int L sin cos / int C sin cos - 1| over [0, pi/2] (trapezoid on 4000
 * theta_h uniform in q, where the lobe's nodes are) */
static double energy_err(const series *s, const mesh *m, int K, const double *v)
{
    double el = 0.0, ec = 0.0, tp = 0.0, fl = 0.0, fc = 0.0;
    int q;
    for (q = 0; q <= 4000; q++) {
        double t = mesh_theta(m, q / 4000.0), w = sin(t) * cos(t);
        double l = form_at(m, v, K, t) * w, c = series_at(s, t) * exp(s->ln_norm) * w;
        if (q > 0) {
            el += 0.5 * (t - tp) * (l + fl);
            ec += 0.5 * (t - tp) * (c + fc);
        }
        tp = t;
        fl = l;
        fc = c;
    }
    return fabs(el / ec - 1.0);
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void summary(const char *what, double *e, int n)
{
    qsort(e, (size_t)n, sizeof *e, cmp);
    printf("%-14s n %d  median %.2e  p90 %.2e  p99 %.2e  max %.2e\n", what, n, e[n / 2],
           e[(n * 9) / 10], e[(n * 99) / 100], e[n - 1]);
}

/* warped coordinates of the table axes (increasing) */
static double warp(int d, double x)
{
    switch (d) {
    case 0: return -1.0 / x;
    case 1: return log(x);
    case 2: return log(x - 0.9);
    default: return log(x + 0.5);
    }
}

static double unwarp(int d, double y)
{
    switch (d) {
    case 0: return -1.0 / y;
    case 1: return exp(y);
    case 2: return exp(y) + 0.9;
    default: return exp(y) - 0.5;
    }
}

static const double LO[4] = {0.2, 0.002, 1.01, 0.0}, HI[4] = {5.0, 0.5, 7.0, 100.0};

static void random_point(double *X)
{
    int d;
    for (d = 0; d < 4; d++)
        X[d] = unwarp(d, warp(d, LO[d]) + (warp(d, HI[d]) - warp(d, LO[d])) * rnd());
}

static series ser;
static double sco[LCOEF], dco[LCOEF];

static int exact_at(const double *X, series *s)
{
    int ls, ld;
    if (ctd__conv_project_S(0, X[2], X[3], sco, &ls) != CTD_OK ||
        ctd__conv_project_D(0, X[0], X[1], dco, &ld) != CTD_OK)
        return 1;
    series_make(s, X[0], X[1], sco, ls, dco, ld);
    return 0;
}

static int run_repr(int n, int K)
{
    double *e = malloc(sizeof(double) * (size_t)n * 2), *en = e + n, v[KMAX], X[4], dummy;
    int i;
    for (i = 0; i < n; i++) {
        mesh m;
        random_point(X);
        if (exact_at(X, &ser))
            return 1;
        mesh_make(&m, X[0], X[1], X[2], X[3]);
        nodes_of(&ser, &m, K, v);
        errors(&ser, &m, K, v, NULL, &e[i], &dummy);
        en[i] = energy_err(&ser, &m, K, v);
        if (e[i] > 0.02)
            printf("p %.4f beta %.5f c %.3f u %8.3f: %.2e\n", X[0], X[1], X[2], X[3], e[i]);
    }
    printf("form, K %d:\n", K);
    summary("vs exact", e, n);
    summary("energy", en, n);
    free(e);
    return 0;
}

/* the default conv table's nodes, and per-node projections (cached) */
static int nn[4];
static double nodes[4][MAXN], gw[4][MAXN];
static double *scache[MAXN][MAXN], *dcache[MAXN][MAXN];
static int sl[MAXN][MAXN], dl[MAXN][MAXN];

static const double *proj(int which, int i, int j)
{
    double **slot = which ? &dcache[i][j] : &scache[i][j];
    int *deg = which ? &dl[i][j] : &sl[i][j];
    if (*slot == NULL) {
        *slot = malloc(sizeof(double) * LCOEF);
        if (*slot == NULL ||
            (which ? ctd__conv_project_D(0, nodes[0][i], nodes[1][j], *slot, deg)
                   : ctd__conv_project_S(0, nodes[2][i], nodes[3][j], *slot, deg)) != CTD_OK) {
            fprintf(stderr, "projection failed\n");
            exit(1);
        }
    }
    return *slot;
}

static void stencil(int d, double y, int *j0, double wt[4])
{
    int j = 0, a, e, f;
    while (j < nn[d] - 2 && gw[d][j + 1] <= y)
        j++;
    a = j - 1 < 0 ? 0 : j - 1;
    if (a > nn[d] - 4)
        a = nn[d] - 4;
    *j0 = a;
    for (e = 0; e < 4; e++) {
        double w = 1.0;
        for (f = 0; f < 4; f++)
            if (f != e)
                w *= (y - gw[d][a + f]) / (gw[d][a + e] - gw[d][a + f]);
        wt[e] = w;
    }
}

/* n nodes uniform in the warped coordinate over [LO, HI] of axis d, plus a
 * pad node beyond each end where the direct evaluator's domain allows it
 * (p and beta below, beta, c (up to 10) and u above), as the shipped
 * layouts have */
static int uniform_axis(int d, int n)
{
    double a = warp(d, LO[d]), b = warp(d, HI[d]), h;
    int k, lo_pad = d <= 1, hi_pad;
    if (n < 4 || n + 2 > MAXN)
        return 1;
    h = (b - a) / (n - 1);
    hi_pad = d == 1 || d == 3 || (d == 2 && unwarp(2, b + h) <= 10.0);
    nn[d] = 0;
    for (k = lo_pad ? -1 : 0; k < n + hi_pad; k++) {
        gw[d][nn[d]] = a + h * k;
        nodes[d][nn[d]] = unwarp(d, gw[d][nn[d]]);
        nn[d]++;
    }
    return 0;
}

static int grid_from_file(const char *path)
{
    ctd_file *file = ctd_file_new();
    const ctd_table *cv;
    int d;
    if (file == NULL || ctd_file_read(file, path) != CTD_OK ||
        (cv = ctd_file_get(file, "conv")) == NULL || ctd_table_rank(cv) != 4) {
        fprintf(stderr, "%s: cannot read its conv table\n", path);
        ctd_file_free(file);
        return 1;
    }
    for (d = 0; d < 4; d++) {
        ctd_axis a;
        size_t k;
        memset(&a, 0, sizeof a);
        a.size = sizeof a;
        ctd_table_axis(cv, d, &a);
        if (a.n > MAXN) {
            ctd_file_free(file);
            return 1;
        }
        nn[d] = (int)a.n;
        for (k = 0; k < a.n; k++) {
            nodes[d][k] = a.nodes[k];
            gw[d][k] = warp(d, a.nodes[k]);
        }
    }
    ctd_file_free(file);
    return 0;
}

static int run_interp(int n, int K, const char *what)
{
    double *ei = malloc(sizeof(double) * (size_t)n * 3), *ef = ei + n, *et = ei + 2 * n;
    int i, d;
    for (i = 0; i < n; i++) {
        double X[4], wt[4][4], acc[KMAX] = {0}, v[KMAX], vx[KMAX], dummy;
        int j0[4], a, b, c, e, k;
        mesh mx;
        random_point(X);
        for (d = 0; d < 4; d++)
            stencil(d, warp(d, X[d]), &j0[d], wt[d]);
        for (a = 0; a < 4; a++)
            for (b = 0; b < 4; b++)
                for (c = 0; c < 4; c++)
                    for (e = 0; e < 4; e++) {
                        int ip = j0[0] + a, ib = j0[1] + b, ic = j0[2] + c, iu = j0[3] + e;
                        double W = wt[0][a] * wt[1][b] * wt[2][c] * wt[3][e];
                        const double *s = proj(0, ic, iu), *dd = proj(1, ip, ib);
                        mesh m;
                        series_make(&ser, nodes[0][ip], nodes[1][ib], s, sl[ic][iu], dd,
                                    dl[ip][ib]);
                        mesh_make(&m, nodes[0][ip], nodes[1][ib], nodes[2][ic], nodes[3][iu]);
                        nodes_of(&ser, &m, K, v);
                        for (k = 0; k < K; k++)
                            acc[k] += W * v[k];
                    }
        if (exact_at(X, &ser))
            return 1;
        mesh_make(&mx, X[0], X[1], X[2], X[3]);
        nodes_of(&ser, &mx, K, vx);
        errors(&ser, &mx, K, acc, vx, &et[i], &ei[i]);
        errors(&ser, &mx, K, vx, NULL, &ef[i], &dummy);
        printf("p %.4f beta %.5f c %.3f u %8.3f: interpolation %.2e  form %.2e  total %.2e\n",
               X[0], X[1], X[2], X[3], ei[i], ef[i], et[i]);
        fflush(stdout);
    }
    printf("K %d, grid %s (%d x %d x %d x %d nodes):\n", K, what, nn[0], nn[1], nn[2], nn[3]);
    summary("interpolation", ei, n);
    summary("form", ef, n);
    summary("total", et, n);
    free(ei);
    return 0;
}

int main(int argc, char **argv)
{
    int n = argc > 2 ? atoi(argv[2]) : 0, K = argc > 3 ? atoi(argv[3]) : 0;
    if (argc == 1)
        return run_repr(100, 48);
    if (argc < 4 || n < 1 || K < 4 || K > KMAX ||
        (strcmp(argv[1], "repr") != 0 && strcmp(argv[1], "interp") != 0)) {
        fprintf(stderr, "usage: %s repr N K | interp N K [file.ctd | nP nB nC nU]\n", argv[0]);
        return 2;
    }
    if (strcmp(argv[1], "repr") == 0)
        return run_repr(n, K);
    if (argc == 8) {
        int d;
        for (d = 0; d < 4; d++)
            if (uniform_axis(d, atoi(argv[4 + d]))) {
                fprintf(stderr, "axis %d: 2..%d nodes\n", d, MAXN - 2);
                return 2;
            }
        return run_interp(n, K, "uniform");
    }
    if (grid_from_file(argc > 4 ? argv[4] : "tables/ctd-default.ctd"))
        return 1;
    return run_interp(n, K, argc > 4 ? argv[4] : "tables/ctd-default.ctd");
}
