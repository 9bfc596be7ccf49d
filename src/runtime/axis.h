/*
 * axis.h - one axis of a table as every lookup sees it: the precomputed
 * struct (ctd__axis_impl, made by table.c when a table is created or
 * loaded) and the inline steps of a lookup along it, in the order a
 * lookup takes them:
 *
 *   clamp     x to [clamp_lo, clamp_hi] (spec 7.1), its flag bit;
 *   warp      w = w(x), the common warps inline (ctd__axis_warp);
 *   cell      i with w_i <= w < w_{i+1}: computed on axes uniform in w
 *             (ctd__uniform_cell), from buckets on the others
 *             (ctd__search_cell, ctd__bucket_cell), else by bisection;
 *   stencil   the nodes and weights of the interpolation along the axis
 *             (spec 7.2): 1 - s, s on a linear axis; the four-node
 *             Lagrange weights on a cubic one (ctd__lagrange4_uniform on
 *             uniform axes, reciprocal denominators lag_rden on the
 *             others), with the cell inside the stencil for the limiter.
 *
 * The multilinear kernels of table.c, the cubic ones of cubic.c and the
 * one-dimensional slices of brdf.c's plans all locate through these, so an
 * axis is located one way whichever path asks.  Everything here reads the
 * struct only: no allocation, no locks, thread safe.
 */
#ifndef CTD_AXIS_H
#define CTD_AXIS_H

#include "ctd.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define CTD__INLINE __attribute__((always_inline)) inline
#define CTD__NOINLINE __attribute__((noinline))
#define CTD__OUTLINE __attribute__((noinline, unused)) /* a header's rare path */
#define CTD__UNLIKELY(x) __builtin_expect(!!(x), 0)
#define CTD__LIKELY(x) __builtin_expect(!!(x), 1)
#else
#define CTD__INLINE inline
#define CTD__NOINLINE
#define CTD__OUTLINE
#define CTD__UNLIKELY(x) (x)
#define CTD__LIKELY(x) (x)
#endif

/* Warp w(x) of enum ctd_warp with parameter a, and its inverse (table.c).
 * Shared by the lookups and the generators. */
double ctd__warp(int warp, double a, double x);
double ctd__warp_inv(int warp, double a, double w);

/* How a warp is evaluated inline (ctd__warp_kind_of): the expressions of
 * ctd__warp for the warps ctd's tables use, so the same values; the rest
 * through ctd__warp itself. */
enum {
    CTD__W_LINEAR, CTD__W_LOG, CTD__W_RATIONAL, CTD__W_RECIPROCAL, CTD__W_SQUARE,
    CTD__W_LOG1PSQ, CTD__W_OTHER
};

typedef struct ctd__axis_impl {
    char *name, *unit;
    int warp;
    double warp_a;
    int wkind;       /* CTD__W_* of (warp, warp_a)                 */
    size_t n;
    double *nodes;   /* physical positions                       */
    double *wnodes;  /* w(nodes), the interpolation coordinates   */
    double clamp_lo, clamp_hi;
    int rel_axis;    /* -1 when absolute                          */
    size_t rel_n;
    double *rel_x, *rel_y;
    /* Knot search accelerator: bucket b of width 1/rel_inv_bw from rel_x[0]
     * starts in knot interval rel_bucket[b]; rel_nb buckets. */
    uint32_t *rel_bucket;
    size_t rel_nb;
    double rel_inv_bw;
    /* Knots uniform in rel_warp (rel_uniform = 1): the knot interval is
     * computed from u = warp(y), (u - rel_u0) * rel_inv_du; rel_share = 1
     * when that warp and range are those of the reference axis, so that its
     * warped coordinate is reused.  rel_slope[j] = dy/dx on interval j. */
    int rel_uniform, rel_share, rel_warp, rel_wkind;
    double rel_warp_a, rel_u0, rel_inv_du;
    double *rel_slope;
    /* Non-uniform axes (n >= 3): bucket b of width 1/cell_inv_bw in w from
     * wnodes[0] starts in cell cell_bucket[b]; cell_nb buckets (table.c).
     * cell_fine = 1 when no bucket is wider than the narrowest cell, so
     * that a bucket holds at most one node and the cell is its first cell
     * or the next. */
    uint32_t *cell_bucket;
    size_t cell_nb;
    double cell_inv_bw;
    double cell_bmax; /* cell_nb - 1, as a double */
    int cell_fine;
    /* Cubic axes with cell_fine: the warped node inside bucket b (+inf if
     * none), so that the cell of w is cell_bucket[b] + (w >= cell_next[b])
     * (ctd__bucket_cell); NULL otherwise. */
    double *cell_next;
    int cell_exact;  /* ... and no node near a bucket edge: the cell of w is
                        exactly that, unchecked (table.c cell_exact_count) */
    /* Cubic non-uniform axes: for the stencil starting at node j, its four
     * warped nodes w_j..w_{j+3} at lag_rden[8 j .. 8 j + 3] and their
     * reciprocal Lagrange denominators 1 / prod_{k != m} (w_m - w_k) at
     * lag_rden[8 j + 4 + m - j] (one cache line per stencil);
     * NULL otherwise. */
    double *lag_rden;
    int interp;      /* 1 linear, 3 cubic (format 1.1)            */
    int cubic;       /* interp 3 with n >= 4: Lagrange stencils    */
    int uniform;     /* wnodes equally spaced to 1e-12 of a step: direct cell index */
    double w0, inv_dw, gmax; /* gmax = n - 1 */
} ctd__axis_impl;

/* ---- warp ----------------------------------------------------------------- */

static inline int ctd__warp_kind_of(int warp, double a)
{
    switch (warp) {
    case CTD_WARP_LINEAR: return CTD__W_LINEAR;
    case CTD_WARP_LOG: return CTD__W_LOG;
    case CTD_WARP_RATIONAL: return CTD__W_RATIONAL;
    case CTD_WARP_RECIPROCAL: return CTD__W_RECIPROCAL;
    case CTD_WARP_POW: return a == 2.0 ? CTD__W_SQUARE : CTD__W_OTHER;
    case CTD_WARP_LOG1PSQ: return CTD__W_LOG1PSQ;
    default: return CTD__W_OTHER;
    }
}

/* w(x) for warp (warp, a) of kind kind (a constant where the caller loops
 * over one kind), x within the warp's domain (clamped). */
static CTD__INLINE double ctd__warp_k(int warp, double a, double x, const int kind)
{
    switch (kind) {
    case CTD__W_LINEAR:
        return x;
    case CTD__W_LOG:
        return log(x + a); /* x + a > 0 on the clamp range */
    case CTD__W_RATIONAL:
        return x < INFINITY ? x / (x + a) : 1.0;
    case CTD__W_RECIPROCAL:
        return -1.0 / (x + a);
    case CTD__W_SQUARE:
        return x * x;
    case CTD__W_LOG1PSQ: {
        /* ctd__warp's expression: log1p below y = 1, log(1 + y) above */
        double y = (x / a) * (x / a);
        return y < 1.0 ? log1p(y) : log(1.0 + y);
    }
    default:
        return ctd__warp(warp, a, x);
    }
}

/* The interpolation coordinate w(x) of a clamped x on axis a. */
static CTD__INLINE double ctd__axis_warp(const ctd__axis_impl *a, double x)
{
    return ctd__warp_k(a->warp, a->warp_a, x, a->wkind);
}

/* The same with the axis's warp kind known to the caller (== a->wkind). */
static CTD__INLINE double ctd__axis_warp_k(const ctd__axis_impl *a, double x, const int kind)
{
    return ctd__warp_k(a->warp, a->warp_a, x, kind);
}

/* w limited to the nodes' warped range: rounding of the warp never makes
 * the weights extrapolate. */
static CTD__INLINE double ctd__in_nodes(const ctd__axis_impl *a, double w)
{
    w = w < a->wnodes[0] ? a->wnodes[0] : w;
    return w > a->wnodes[a->n - 1] ? a->wnodes[a->n - 1] : w;
}

/* ---- clamp ---------------------------------------------------------------- */

/* A coordinate that is not NaN clamped to axis a, with bit set in *flags
 * when it was outside: the comparisons of the lookups, without branches. */
static CTD__INLINE double ctd__clamp_x(const ctd__axis_impl *a, double x, unsigned bit,
                                       unsigned *flags)
{
    unsigned out = (unsigned)(x < a->clamp_lo) | (unsigned)(x > a->clamp_hi);
    *flags |= bit & (0u - out);
    x = x < a->clamp_lo ? a->clamp_lo : x;
    return x > a->clamp_hi ? a->clamp_hi : x;
}

/* ---- relative axes -------------------------------------------------------- */

/* f on knot interval j of a relative axis found from u = rel_warp(y):
 * x_0 < y < x_(n-1).  The computed index is corrected against the knots, so
 * rounding in u never picks a wrong interval. */
static CTD__INLINE double ctd__rel_on_interval(const ctd__axis_impl *a, double y, double u)
{
    long last = (long)a->rel_n - 2, j;
    double g = (u - a->rel_u0) * a->rel_inv_du;
    if (!(g > 0.0))
        g = 0.0;
    if (g > (double)last)
        g = (double)last;
    j = (long)g;
    while (j > 0 && y < a->rel_x[j])
        j--;
    while (j < last && y >= a->rel_x[j + 1])
        j++;
    return a->rel_y[j] + a->rel_slope[j] * (y - a->rel_x[j]);
}

/* The factor f(y) of a relative axis (rel_n > 0): piecewise linear through
 * its knots, constant beyond the ends; O(1) through the knot buckets
 * (table.c). */
double ctd__rel_factor(const ctd__axis_impl *a, double y);

/* ---- cell ----------------------------------------------------------------- */

/* Bisection: the last k in [lo, hi) with v[k] <= x, for v[lo] <= x < v[hi]
 * (or k = lo when x < v[lo]; hi - 1 when x >= v[hi]). */
static CTD__INLINE size_t ctd__bisect(const double *v, size_t lo, size_t hi, double x)
{
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (v[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* The fraction s = (w - w_i)/(w_{i+1} - w_i) of w in cell i, limited to
 * [0, 1] (rounding of the warp never makes the rule extrapolate). */
static CTD__INLINE double ctd__cell_frac(const ctd__axis_impl *a, size_t i, double w)
{
    double s = (w - a->wnodes[i]) / (a->wnodes[i + 1] - a->wnodes[i]);
    if (!(s >= 0.0))
        s = 0.0;
    return s > 1.0 ? 1.0 : s;
}

/* Cell and fraction on a uniform axis from the warped coordinate w:
 * g = (w - w_0)/dw, i = floor(g) limited to the last cell, s = g - i. */
static CTD__INLINE size_t ctd__uniform_cell(const ctd__axis_impl *a, double w, double *frac)
{
    double g = (w - a->w0) * a->inv_dw;
    long last = (long)a->n - 2, i;
    if (!(g > 0.0))
        g = 0.0;
    if (g > a->gmax)
        g = a->gmax;
    i = (long)g;
    if (i > last)
        i = last;
    *frac = g - (double)i; /* in [0, 1]: g was limited to [0, n - 1] */
    return (size_t)i;
}

/* The cell of x (warped: w) on an axis without uniform spacing: the last
 * node <= x, limited to the last cell.  The bucket of w gives a first
 * guess; on a fine bucketing (cell_fine) one conditional step, without a
 * branch, makes it right, and a walk over the nodes (taken only when
 * rounding put w in a neighbouring bucket, or the bucketing is coarse)
 * checks it, so the result is that of a bisection over the nodes, in O(1). */
static CTD__INLINE size_t ctd__search_cell(const ctd__axis_impl *a, double x, double w)
{
    size_t i, last = a->n - 2;
    if (a->cell_nb > 0) {
        double g = (w - a->wnodes[0]) * a->cell_inv_bw;
        g = g > 0.0 ? g : 0.0; /* also NaN */
        g = g < a->cell_bmax ? g : a->cell_bmax;
        i = a->cell_bucket[(long)g];
        i += (size_t)((i < last) & (a->nodes[i + 1] <= x));
        if (CTD__UNLIKELY(a->nodes[i] > x || (a->nodes[i + 1] <= x && i < last) ||
                          !a->cell_fine)) {
            while (i > 0 && a->nodes[i] > x)
                i--;
            while (i < last && a->nodes[i + 1] <= x)
                i++;
        }
        return i;
    }
    return ctd__bisect(a->nodes, 0, a->n - 1, x);
}

/* On an axis with cell_next (cubic, fine buckets): the bucket's cell or
 * the next, in w, without a branch.  Exact on cell_exact axes; elsewhere
 * checked by ctd__cubic_weights against the nodes it reads anyway. */
static CTD__INLINE size_t ctd__bucket_cell(const ctd__axis_impl *a, double w)
{
    double g = (w - a->wnodes[0]) * a->cell_inv_bw;
    long b;
    g = g > 0.0 ? g : 0.0;
    g = g < a->cell_bmax ? g : a->cell_bmax;
    b = (long)g;
    return a->cell_bucket[b] + (size_t)(w >= a->cell_next[b]);
}

/* The cell i, w_i <= w < w_{i+1} (the last cell from the last node on),
 * from a guess i that rounding may have put one bucket off. */
static CTD__INLINE size_t ctd__walk_cell(const ctd__axis_impl *a, size_t i, double w)
{
    size_t last = a->n - 2;
    while (i > 0 && a->wnodes[i] > w)
        i--;
    while (i < last && a->wnodes[i + 1] <= w)
        i++;
    return i;
}

/* How the cubic lookups find the cell of a clamped x, warped w (limited to
 * the nodes'), on an axis of n >= 2 nodes (ctd__cell_kind_of): computed on
 * uniform axes, from buckets with cell_next, else ctd__search_cell. */
enum { CTD__C_UNIFORM, CTD__C_BUCKET, CTD__C_SEARCH };

static CTD__INLINE int ctd__cell_kind_of(const ctd__axis_impl *a)
{
    return a->uniform ? CTD__C_UNIFORM : a->cell_next != NULL ? CTD__C_BUCKET : CTD__C_SEARCH;
}

static CTD__INLINE size_t ctd__cell_k(const ctd__axis_impl *a, double x, double w, const int kind)
{
    double s;
    if (kind == CTD__C_UNIFORM)
        return ctd__uniform_cell(a, w, &s); /* (s: its fraction, unused) */
    if (kind == CTD__C_BUCKET)
        return ctd__bucket_cell(a, w);
    return ctd__search_cell(a, x, w);
}

static CTD__INLINE size_t ctd__cell_at(const ctd__axis_impl *a, double x, double w)
{
    return ctd__cell_k(a, x, w, ctd__cell_kind_of(a));
}

/* The cell of a warped coordinate w alone (no x: brdf.c's slices, whose
 * callers compute w directly), within the nodes: computed on uniform axes,
 * else the bucket's guess walked to the right cell, else bisection in w. */
static CTD__INLINE size_t ctd__cell_of_w(const ctd__axis_impl *a, double w, double *frac)
{
    size_t i;
    *frac = 0.0;
    if (a->uniform)
        return ctd__uniform_cell(a, w, frac);
    if (a->cell_nb > 0) {
        double g = (w - a->wnodes[0]) * a->cell_inv_bw;
        g = g > 0.0 ? g : 0.0;
        g = g < a->cell_bmax ? g : a->cell_bmax;
        i = a->cell_bucket[(long)g];
        return ctd__walk_cell(a, i, w);
    }
    return ctd__bisect(a->wnodes, 0, a->n - 1, w);
}

/* Cell index i and fraction s of the multilinear rule for a clamped
 * coordinate x on axis a, and its warped coordinate *wout: computed on
 * uniform axes, searched on the others, s = (w - w_i)/(w_{i+1} - w_i)
 * limited to [0, 1]. */
static CTD__INLINE void ctd__locate(const ctd__axis_impl *a, double x, size_t *idx,
                                    double *frac, double *wout)
{
    double w;
    if (a->n == 1) {
        *idx = 0;
        *frac = 0.0;
        *wout = 0.0;
        return;
    }
    *wout = w = ctd__axis_warp(a, x);
    if (a->uniform) {
        *idx = ctd__uniform_cell(a, w, frac);
        return;
    }
    *idx = ctd__search_cell(a, x, w);
    *frac = ctd__cell_frac(a, *idx, w);
}

/* ---- stencil -------------------------------------------------------------- */

/* The weights of one axis at a clamped coordinate (spec 7.2): m = 1 node
 * on a one-node axis, the 4-node Lagrange stencil from j0 on a cubic axis
 * (cell: the index in the stencil of the cell's first node), else the 2
 * nodes of the cell (cell 0). */
typedef struct ctd__stencil {
    size_t j0;
    int m;
    int cell;
    double wt[4];
} ctd__stencil;

/* The cubic Lagrange weights on equally spaced nodes 0, 1, 2, 3 at u: no
 * divisions, exact (0 or 1) at the nodes. */
static CTD__INLINE void ctd__lagrange4_uniform(double u, double *wt)
{
    double u1 = u - 1.0, u2 = u - 2.0, u3 = u - 3.0;
    wt[0] = -(u1 * u2 * u3) * (1.0 / 6.0);
    wt[1] = u * u2 * u3 * 0.5;
    wt[2] = -(u * u1 * u3) * 0.5;
    wt[3] = u * u1 * u2 * (1.0 / 6.0);
}

/* The first node j0 = min(max(i - 1, 0), n - 4) of the 4-node stencil of
 * cell i of n >= 4 nodes. */
static CTD__INLINE size_t ctd__stencil_j0_n(size_t n, size_t i)
{
    size_t j0 = i - (i > 0), jmax = n - 4;
    return j0 < jmax ? j0 : jmax;
}

/* The 4-point Lagrange rule on values v[0..n-1] at equally spaced nodes
 * (n >= 4) at fractional index y in [0, n - 1]: the stencil of y's cell,
 * shifted inwards at the ends, as the tables' cubic rule on a uniform axis
 * (generators and probes that interpolate node values of their own). */
static CTD__INLINE double ctd__lagrange4_at(const double *v, size_t n, double y)
{
    double wt[4];
    size_t j = y > 0.0 ? (size_t)y : 0, a;
    if (j > n - 2)
        j = n - 2;
    a = ctd__stencil_j0_n(n, j);
    ctd__lagrange4_uniform(y - (double)a, wt);
    return wt[0] * v[a] + wt[1] * v[a + 1] + wt[2] * v[a + 2] + wt[3] * v[a + 3];
}

/* The same on axis a: its stencils are shifted inwards at the ends, so the
 * rule stays exact for cubics in w. */
static CTD__INLINE size_t ctd__stencil_j0(const ctd__axis_impl *a, size_t i)
{
    return ctd__stencil_j0_n(a->n, i);
}

/* The Lagrange weights of the stencil from j0 at w on a non-uniform cubic
 * axis, with the reciprocal denominators rden[m] = 1 / prod_{k != m}
 * (wn[m] - wn[k]) (table.c, multiplied in the numerators' order): at a
 * node its weight is 1 to rounding and the others exactly 0.  Returns the
 * count of the stencil's nodes <= w. */
static CTD__INLINE int ctd__lagrange4_rden(const ctd__axis_impl *a, size_t j0, double w,
                                           double *wt)
{
    const double *wn = a->lag_rden + 8 * j0, *rd = wn + 4;
    double d0 = w - wn[0], d1 = w - wn[1], d2 = w - wn[2], d3 = w - wn[3];
    wt[0] = d1 * d2 * d3 * rd[0];
    wt[1] = d0 * d2 * d3 * rd[1];
    wt[2] = d0 * d1 * d3 * rd[2];
    wt[3] = d0 * d1 * d2 * rd[3];
    return (d0 >= 0.0) + (d1 >= 0.0) + (d2 >= 0.0) + (d3 >= 0.0);
}

/* The 4-node stencil of cell i at warped coordinate w on a cubic axis
 * (uniform: a constant where the caller knows it; == a->uniform), and the
 * count of its nodes <= w (cell + 1 where that is known to hold). */
static CTD__INLINE int ctd__cubic_stencil_k(const ctd__axis_impl *a, size_t i, double w,
                                            ctd__stencil *st, const int uniform)
{
    size_t j0 = ctd__stencil_j0(a, i);
    int below;
    st->j0 = j0;
    st->m = 4;
    st->cell = (int)(i - j0);
    if (uniform) {
        /* equally spaced nodes 0, 1, 2, 3 at u = (w - w_j0)/dw */
        ctd__lagrange4_uniform((w - a->w0) * a->inv_dw - (double)j0, st->wt);
        return st->cell + 1;
    }
    below = ctd__lagrange4_rden(a, j0, w, st->wt);
    return a->cell_exact ? st->cell + 1 : below;
}

static CTD__INLINE int ctd__cubic_stencil(const ctd__axis_impl *a, size_t i, double w,
                                          ctd__stencil *st)
{
    return a->uniform ? ctd__cubic_stencil_k(a, i, w, st, 1)
                      : ctd__cubic_stencil_k(a, i, w, st, 0);
}

/* The stencil when the cell guess i was off (w rounded into a neighbouring
 * bucket): that of the cell with w_i <= w < w_{i+1}. */
static CTD__OUTLINE void ctd__cubic_refit(const ctd__axis_impl *a, size_t i, double w,
                                          ctd__stencil *st)
{
    (void)ctd__cubic_stencil(a, ctd__walk_cell(a, i, w), w, st);
}

/* The stencil of cell i (ctd__cell_at) at warped coordinate w (limited to
 * the nodes) on a cubic axis.  On uniform and cell_exact axes i is right
 * by construction.  Elsewhere the nodes <= w among the four say which of
 * their cells holds w: cell + 1 of them, or all 4 at the last node;
 * otherwise (never with ctd__search_cell's exact cells) the stencil is
 * refitted. */
static CTD__INLINE void ctd__cubic_weights(const ctd__axis_impl *a, size_t i, double w,
                                           ctd__stencil *st)
{
    int below = ctd__cubic_stencil(a, i, w, st);
    if (CTD__UNLIKELY(below != st->cell + 1 && !(below == 4 && i == a->n - 2)))
        ctd__cubic_refit(a, i, w, st);
}

/* The stencil of a clamped coordinate x (within the nodes) on axis a: the
 * cubic lookups' per-axis step, and how brdf.c's slices weight their fixed
 * axes. */
static CTD__INLINE void ctd__axis_stencil_inline(const ctd__axis_impl *a, double x,
                                                 ctd__stencil *st)
{
    size_t i;
    double w, s;
    if (a->n == 1) {
        st->j0 = 0;
        st->m = 1;
        st->cell = 0;
        st->wt[0] = 1.0;
        return;
    }
    w = ctd__in_nodes(a, ctd__axis_warp(a, x));
    i = ctd__cell_at(a, x, w);
    if (a->cubic) {
        ctd__cubic_weights(a, i, w, st);
        return;
    }
    s = ctd__cell_frac(a, i, w);
    st->j0 = i;
    st->m = 2;
    st->cell = 0;
    st->wt[0] = 1.0 - s;
    st->wt[1] = s;
}

/* The same out of line (cubic.c). */
void ctd__axis_stencil(const ctd__axis_impl *a, double x, ctd__stencil *st);

#endif
