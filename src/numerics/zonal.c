/*
 * zonal.c - Legendre polynomials, zonal projections and the Funk-Hecke
 * convolution of zonal functions on the sphere.
 *
 * Legendre: P_0 = 1, P_1 = x,
 *     P_{l+1}(x) = ((2l+1) x P_l(x) - l P_{l-1}(x)) / (l+1).
 * For |x| <= 1 the recurrence has no minimal solution that P_l could lose
 * itself in, so forward evaluation is stable: the absolute error grows only
 * like a small multiple of l * eps (tests/test_zonal.c checks P_l(+-1) and
 * the closed form of P_l(0) up to degree 8192, and orthogonality under
 * Gauss-Legendre up to degree 1500).
 *
 * Projection: for a zonal f, f_l = 2 pi int_0^1 f(x) P_l(x) dx
 *     = 2 pi int_0^{pi/2} f(cos t) P_l(cos t) sin t dt.
 * The integral in t is done by 20-point Gauss-Legendre panels, for a peak
 * of angular width w: geometric panels w0 2^-k (k = 1..40, w0 = min(w/8,
 * hmax)) towards t = 0 resolve even a cusp such as exp(-(t/beta)^(2p)) with
 * p < 1; panels of width w/8 cover [w0, 4w], where a flat-topped peak
 * (p = 5: exp(-(t/beta)^10)) has its shoulder; beyond, the panels double in
 * width until they reach hmax = min(pi/16, 6 pi/(lmax+1)).  On a panel of
 * width hmax P_lmax(cos t) makes at most 1.5 oscillations, which GL-20
 * integrates to ~1e-21 relative (its error for e^{ikt} on a panel of
 * half-width 1 is ~ k^40 / 40!, k = 3 pi / 2 here).
 *
 * Funk-Hecke: for zonal a and b on the sphere,
 *     (a*b)(x) = int a(h.m) b(m.n) d omega_m
 *              = sum_l (2l+1)/(4 pi) a_l b_l P_l(x),   x = h.n.
 */
#include "numerics/zonal.h"
#include "numerics/quad.h" /* ctd__gauss_legendre */

#include <math.h>
#include <stdlib.h>

#define ZN_GL 20     /* Gauss-Legendre order per panel */
#define ZN_GEO 40    /* geometric panels towards t = 0 */
#define ZN_BLK 8     /* nodes advanced together through the recurrence */

void ctd__legendre_all(double x, int lmax, double *p)
{
    int l;
    p[0] = 1.0;
    if (lmax < 1)
        return;
    p[1] = x;
    for (l = 1; l < lmax; l++)
        p[l + 1] = ((double)(2 * l + 1) * x * p[l] - (double)l * p[l - 1]) /
                   (double)(l + 1);
}

/* coef[f cs + l] += sum_k w[f ws + k] P_l(x[k]), l = 0..lmax, f < nf, over
 * n nodes (n a multiple of ZN_BLK; padding nodes have w = 0): nf functions
 * sampled at the same nodes share the recurrence, which is most of the work
 * for one function.  The recurrence state of every node is kept in p0/p1
 * (2n scratch doubles) and advanced ch degrees at a time (ch = ZN_CH for one
 * function, ZN_CHM for several), so the per-degree partial sums
 * acc[nf][ch][ZN_BLK] stay in L1 and the node lanes are independent (the
 * inner loops vectorise).  For each (f, l) the sum runs over the nodes in
 * the same order whatever ch and nf are, so one function's coefficients do
 * not depend on which others are projected with it. */
#define ZN_CH 64
#define ZN_CHM 16
#define ZN_MAXF 16 /* functions per pass of project_nodes */

/* One function: the partial sums of ZN_CH degrees in acc[ZN_CH][ZN_BLK]. */
static void project_one(const double *x, const double *w, size_t n, int lmax,
                        const double *ra, const double *rb, double *p0, double *p1,
                        double *coef)
{
    double acc[ZN_CH][ZN_BLK];
    size_t k;
    int l0, l, j;
    for (l0 = 1; l0 < lmax; l0 += ZN_CH) {
        int lend = l0 + ZN_CH < lmax ? l0 + ZN_CH : lmax;
        for (l = 0; l < lend - l0; l++)
            for (j = 0; j < ZN_BLK; j++)
                acc[l][j] = 0.0;
        for (k = 0; k < n; k += ZN_BLK) {
            double a0[ZN_BLK], a1[ZN_BLK], xs[ZN_BLK], ws[ZN_BLK];
            for (j = 0; j < ZN_BLK; j++) {
                a0[j] = p0[k + j];
                a1[j] = p1[k + j];
                xs[j] = x[k + j];
                ws[j] = w[k + j];
            }
            for (l = l0; l < lend; l++) {
                double a = ra[l], b = rb[l];
                double *out = acc[l - l0];
                for (j = 0; j < ZN_BLK; j++) {
                    double p2 = a * xs[j] * a1[j] - b * a0[j];
                    a0[j] = a1[j];
                    a1[j] = p2;
                    out[j] += ws[j] * p2;
                }
            }
            for (j = 0; j < ZN_BLK; j++) {
                p0[k + j] = a0[j];
                p1[k + j] = a1[j];
            }
        }
        for (l = l0; l < lend; l++) {
            double sum = 0.0;
            for (j = 0; j < ZN_BLK; j++)
                sum += acc[l - l0][j];
            coef[l + 1] += sum;
        }
    }
}

/* nf <= ZN_MAXF functions: acc[nf][ZN_CHM][ZN_BLK] in accb; the weights of
 * the current nodes are copied to a local block so that the compiler sees
 * no aliasing and keeps the inner loops in vector registers. */
static void project_many(const double *x, const double *w, size_t ws, size_t nf, size_t n,
                         int lmax, const double *ra, const double *rb, double *p0,
                         double *p1, double *accb, double *coef, size_t cs)
{
    size_t k, f;
    int l0, l, j;
    for (l0 = 1; l0 < lmax; l0 += ZN_CHM) {
        int lend = l0 + ZN_CHM < lmax ? l0 + ZN_CHM : lmax;
        for (k = 0; k < nf * (size_t)ZN_CHM * ZN_BLK; k++)
            accb[k] = 0.0;
        for (k = 0; k < n; k += ZN_BLK) {
            double a0[ZN_BLK], a1[ZN_BLK], xs[ZN_BLK], pc[ZN_CHM][ZN_BLK];
            double wl[ZN_MAXF][ZN_BLK];
            for (j = 0; j < ZN_BLK; j++) {
                a0[j] = p0[k + j];
                a1[j] = p1[k + j];
                xs[j] = x[k + j];
            }
            for (f = 0; f < nf; f++)
                for (j = 0; j < ZN_BLK; j++)
                    wl[f][j] = w[f * ws + k + (size_t)j];
            for (l = l0; l < lend; l++) {
                double a = ra[l], b = rb[l];
                for (j = 0; j < ZN_BLK; j++) {
                    double p2 = a * xs[j] * a1[j] - b * a0[j];
                    a0[j] = a1[j];
                    a1[j] = p2;
                    pc[l - l0][j] = p2;
                }
            }
            for (f = 0; f < nf; f++) {
                double *out = accb + f * (size_t)ZN_CHM * ZN_BLK;
                for (l = 0; l < lend - l0; l++)
                    for (j = 0; j < ZN_BLK; j++)
                        out[l * ZN_BLK + j] += wl[f][j] * pc[l][j];
            }
            for (j = 0; j < ZN_BLK; j++) {
                p0[k + j] = a0[j];
                p1[k + j] = a1[j];
            }
        }
        for (f = 0; f < nf; f++)
            for (l = l0; l < lend; l++) {
                const double *acc = accb + (f * (size_t)ZN_CHM + (size_t)(l - l0)) * ZN_BLK;
                double sum = 0.0;
                for (j = 0; j < ZN_BLK; j++)
                    sum += acc[j];
                coef[f * cs + (size_t)l + 1] += sum;
            }
    }
}

/* coef[f cs + l] += sum_k w[f ws + k] P_l(x[k]), l = 0..lmax, f < nf, over
 * n nodes (n a multiple of ZN_BLK; padding nodes have w = 0).  Functions
 * sampled at the same nodes share the recurrence, which is most of the work
 * for one function.  The recurrence state of every node is kept in p0/p1
 * (2n scratch doubles) and advanced a chunk of degrees at a time, so the
 * per-degree partial sums stay in L1 and the node lanes are independent
 * (the inner loops vectorise).  For each (f, l) the sum runs over the nodes
 * in the same order whatever the chunk and nf, so one function's
 * coefficients do not depend on which others are projected with it. */
static void project_nodes(const double *x, const double *w, size_t ws, size_t nf, size_t n,
                          int lmax, const double *ra, const double *rb, double *p0,
                          double *p1, double *accb, double *coef, size_t cs)
{
    size_t k, f;
    for (f = 0; f < nf; f++) {
        const double *wf = w + f * ws;
        double s0 = 0.0, s1 = 0.0;
        for (k = 0; k < n; k++) {
            s0 += wf[k];
            s1 += wf[k] * x[k];
        }
        coef[f * cs] += s0;
        if (lmax >= 1)
            coef[f * cs + 1] += s1;
    }
    for (f = 0; f < nf; f += ZN_MAXF) {
        size_t m = nf - f < ZN_MAXF ? nf - f : ZN_MAXF;
        for (k = 0; k < n; k++) {
            p0[k] = 1.0;
            p1[k] = x[k];
        }
        if (m == 1)
            project_one(x, w + f * ws, n, lmax, ra, rb, p0, p1, coef + f * cs);
        else
            project_many(x, w + f * ws, ws, m, n, lmax, ra, rb, p0, p1, accb, coef + f * cs, cs);
    }
}

/* Work arrays for up to cap nodes and nf functions: x, w[nf][cap], p0, p1,
 * ra, rb of degree lmax, and the partial sums of project_nodes. */
typedef struct zwork {
    double *x, *w, *p0, *p1, *ra, *rb, *acc;
    size_t n, cap, nf;
} zwork;

static int zwork_init(zwork *z, size_t cap, size_t nf, int lmax)
{
    int l;
    size_t nl = (size_t)lmax + 1, na = ZN_MAXF * ZN_CHM * ZN_BLK;
    cap = (cap + ZN_BLK - 1) / ZN_BLK * ZN_BLK;
    z->x = malloc(((3 + nf) * cap + 2 * nl + na) * sizeof(double));
    if (z->x == NULL)
        return CTD_E_NOMEM;
    z->w = z->x + cap;
    z->p0 = z->w + nf * cap;
    z->p1 = z->p0 + cap;
    z->ra = z->p1 + cap;
    z->rb = z->ra + nl;
    z->acc = z->rb + nl;
    z->n = 0;
    z->cap = cap;
    z->nf = nf;
    for (l = 0; l <= lmax; l++) {
        z->ra[l] = (double)(2 * l + 1) / (double)(l + 1);
        z->rb[l] = (double)l / (double)(l + 1);
    }
    return CTD_OK;
}

/* Projects the buffered nodes (nodes where every function is zero were
 * never buffered) into coef (function f at coef + f cs). */
static void zwork_flush(zwork *z, int lmax, double *coef, size_t cs)
{
    size_t f;
    while (z->n % ZN_BLK != 0) {
        z->x[z->n] = 0.0;
        for (f = 0; f < z->nf; f++)
            z->w[f * z->cap + z->n] = 0.0;
        z->n++;
    }
    if (z->n > 0)
        project_nodes(z->x, z->w, z->cap, z->nf, z->n, lmax, z->ra, z->rb, z->p0, z->p1,
                      z->acc, coef, cs);
    z->n = 0;
}

int ctd__zonal_project(ctd__zonal_fn f, void *ctx, double width, int lmax,
                       double *coef)
{
    return ctd__zonal_project_multi(f, &ctx, 1, width, lmax, coef, 0);
}

int ctd__zonal_project_multi(ctd__zonal_fn f, void *const *ctx, size_t nf, double width,
                             int lmax, double *coef, size_t cs)
{
    const double half_pi = 1.57079632679489661923;
    double glx[ZN_GL], glw[ZN_GL];
    double *edges, hmax, w, w0;
    zwork z;
    size_t ne = 0, cap, k;
    size_t fi;
    int rc, j, l;

    if (f == NULL || ctx == NULL || coef == NULL || lmax < 0 || !(width > 0.0) || nf == 0)
        return CTD_E_INVAL;
    if ((rc = ctd__gauss_legendre(ZN_GL, glx, glw)) != CTD_OK)
        return rc;
    hmax = 6.0 * 3.14159265358979323846 / (double)(lmax + 1);
    if (hmax > half_pi / 8.0)
        hmax = half_pi / 8.0;
    w = width < half_pi / 2.0 ? width : half_pi / 2.0;
    w0 = w / 8.0 < hmax ? w / 8.0 : hmax;
    cap = ZN_GEO + 64 + 32 + (size_t)(half_pi / hmax) + 8;
    for (k = 0; w0 * ldexp(1.0, (int)k) < half_pi; k++)
        cap++;
    edges = malloc(cap * sizeof(double));
    if (edges == NULL)
        return CTD_E_NOMEM;
    /* Panel edges: 0, w0 2^-40 .. w0 geometric, w/8 steps to 4w, then
     * doubling steps capped at hmax, up to pi/2. */
    edges[ne++] = 0.0;
    for (k = ZN_GEO; k >= 1; k--)
        edges[ne++] = ldexp(w0, -(int)k);
    edges[ne++] = w0;
    while (edges[ne - 1] < half_pi && ne < cap) {
        double t = edges[ne - 1], step = t < hmax ? t : hmax, nt;
        if (t < 4.0 * w && step > w / 8.0)
            step = w / 8.0;
        nt = t + step;
        if (nt > half_pi || half_pi - nt < 0.25 * step)
            nt = half_pi;
        edges[ne++] = nt;
    }
    if (edges[ne - 1] < half_pi) {
        free(edges);
        return CTD_E_NOMEM; /* cannot happen: cap bounds the panel count */
    }
    if ((rc = zwork_init(&z, (ne - 1) * ZN_GL, nf, lmax)) != CTD_OK) {
        free(edges);
        return rc;
    }
    for (k = 0; k + 1 < ne; k++) {
        double a = edges[k], b = edges[k + 1];
        double c = 0.5 * (a + b), h = 0.5 * (b - a);
        for (j = 0; j < ZN_GL; j++) {
            double t = c + h * glx[j];
            double x = cos(t), s = sin(t);
            int any = 0;
            for (fi = 0; fi < nf; fi++) {
                double v = f(ctx[fi], x, s);
                if (!isfinite(v)) {
                    free(edges);
                    free(z.x);
                    return CTD_E_DOMAIN;
                }
                z.w[fi * z.cap + z.n] = v * s * h * glw[j];
                any |= v != 0.0;
            }
            if (any) {
                z.x[z.n] = x;
                z.n++;
            }
        }
    }
    for (fi = 0; fi < nf; fi++)
        for (l = 0; l <= lmax; l++)
            coef[fi * cs + (size_t)l] = 0.0;
    zwork_flush(&z, lmax, coef, cs);
    for (fi = 0; fi < nf; fi++)
        for (l = 0; l <= lmax; l++)
            coef[fi * cs + (size_t)l] *= 2.0 * 3.14159265358979323846;
    free(edges);
    free(z.x);
    return CTD_OK;
}

#define ZN_SEG 32768 /* Riemann nodes buffered per projection pass */

int ctd__zonal_project_riemann(ctd__zonal_fn f, void *ctx, size_t nq, int lmax,
                               double *coef)
{
    double inv;
    zwork z;
    size_t q;
    int rc, l;

    if (f == NULL || coef == NULL || lmax < 0 || nq == 0)
        return CTD_E_INVAL;
    inv = 1.0 / (double)nq;
    if ((rc = zwork_init(&z, ZN_SEG, 1, lmax)) != CTD_OK)
        return rc;
    for (l = 0; l <= lmax; l++)
        coef[l] = 0.0;
    for (q = 0; q < nq; q++) {
        double d = (double)q * inv; /* 1 - x_q */
        double x = 1.0 - d, s = sqrt(d * (2.0 - d));
        double v = f(ctx, x, s);
        if (!isfinite(v)) {
            free(z.x);
            return CTD_E_DOMAIN;
        }
        if (v != 0.0) {
            z.x[z.n] = x;
            z.w[z.n] = v;
            if (++z.n == z.cap)
                zwork_flush(&z, lmax, coef, 0);
        }
    }
    zwork_flush(&z, lmax, coef, 0);
    for (l = 0; l <= lmax; l++)
        coef[l] *= 2.0 * 3.14159265358979323846 * inv;
    free(z.x);
    return CTD_OK;
}

double ctd__zonal_conv(const double *a, const double *b, int lmax, double x)
{
    double p0 = 1.0, p1 = x, sum;
    int l;
    sum = a[0] * b[0];
    if (lmax >= 1)
        sum += 3.0 * a[1] * b[1] * x;
    for (l = 1; l < lmax; l++) {
        double p2 = ((double)(2 * l + 1) * x * p1 - (double)l * p0) / (double)(l + 1);
        p0 = p1;
        p1 = p2;
        sum += (double)(2 * l + 3) * a[l + 1] * b[l + 1] * p2;
    }
    return sum / (4.0 * 3.14159265358979323846);
}
