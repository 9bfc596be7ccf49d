/*
 * interp.c - the cubic lookup of format 1.1 (spec/ctd-format.md 7.2).
 *
 * Owns ctd__eval_cubic, which ctd_table_eval and friends call for a table
 * with at least one axis of interpolation order 3.  Along such an axis with
 * n >= 4 nodes the value at warped coordinate w in cell [w_i, w_{i+1}] is
 * the cubic Lagrange interpolant through the four nodes j0..j0+3,
 * j0 = min(max(i - 1, 0), n - 4) (the stencil shifted inwards at the ends,
 * so the rule stays exact for cubics in w):
 *     L_j(w) = prod_{k != j} (w - w_k) / (w_j - w_k),   sum_j L_j = 1.
 * Linear axes (and cubic axes with n < 4) use the two weights 1 - s, s of
 * the multilinear rule; a one-node axis the single weight 1.  The value is
 * the tensor product sum_j prod_d L_{j_d}(w_d) v[j], limited to
 * [min, max] of the stored values at the 4^q 2^(r-q) stencil points (so a
 * lookup never leaves the range of the data it was made from: T stays in
 * [0, 1]), then decoded by the channel's encoding.  Clamping, relative axes,
 * NaN handling and the clamp flags are those of eval_rank in table.c.
 * At a node the other weights are 0 and its own is 1 to rounding (of the
 * computed position u on uniform axes, of the reciprocal denominators on
 * the others).  The cell is found in w: w_i <= w < w_{i+1}.
 *
 * Also owns ctd__eval_cubic3 and ctd__eval_cubic3_block, the same lookup
 * written out for "cubic3" tables (rank 3, every axis cubic with n >= 4,
 * none relative: renorm's presets), the latter in stages over blocks of 16
 * points for the batch and column lookups.  Same arithmetic, same bits.
 * No allocation, no locks.
 */
#include "runtime/table_impl.h"

#include <math.h>

#if defined(__SSE2__) && !defined(CTD_NO_SIMD)
#include <emmintrin.h>
#define CTD__SIMD 1
#else
#define CTD__SIMD 0
#endif


/* The warps inline (the same expressions as ctd__warp, so the same values);
 * the rare ones through it.  warp_kind with a constant kind (W_*) is one
 * warp's expression, so that loops over points can be unswitched. */
enum { W_LINEAR, W_LOG, W_SQUARE, W_LOG1PSQ, W_OTHER };

static CTD__INLINE int warp_kind_of(const ctd__axis_impl *a)
{
    switch (a->warp) {
    case CTD_WARP_LINEAR: return W_LINEAR;
    case CTD_WARP_LOG: return W_LOG;
    case CTD_WARP_POW: return a->warp_a == 2.0 ? W_SQUARE : W_OTHER;
    case CTD_WARP_LOG1PSQ: return W_LOG1PSQ;
    default: return W_OTHER;
    }
}

static CTD__INLINE double warp_kind(const ctd__axis_impl *a, double x, const int kind)
{
    switch (kind) {
    case W_LINEAR:
        return x;
    case W_LOG:
        return log(x + a->warp_a);
    case W_SQUARE:
        return x * x;
    case W_LOG1PSQ: {
        double y = (x / a->warp_a) * (x / a->warp_a);
        return y < 1.0 ? log1p(y) : log(1.0 + y);
    }
    default:
        return ctd__warp(a->warp, a->warp_a, x);
    }
}

static CTD__INLINE double warp_inline(const ctd__axis_impl *a, double x)
{
    return warp_kind(a, x, warp_kind_of(a));
}

/* The 4-node stencil from j0 of cell i at warped coordinate w on a cubic
 * axis of n >= 4 nodes, and the count of its nodes <= w. */
static CTD__INLINE int cubic_stencil_k(const ctd__axis_impl *a, size_t i, double w,
                                       ctd__stencil *st, const int uniform)
{
    size_t j0 = i - (i > 0), jmax = a->n - 4;
    j0 = j0 < jmax ? j0 : jmax;
    st->j0 = j0;
    st->m = 4;
    st->cell = (int)(i - j0);
    if (uniform) {
        /* equally spaced nodes 0, 1, 2, 3 at u = (w - w_j0)/dw */
        ctd__lagrange4_uniform((w - a->w0) * a->inv_dw - (double)j0, st->wt);
        return st->cell + 1;
    } else {
        /* Lagrange weights with the reciprocal denominators rden[m] =
         * 1 / prod_{k != m} (wn[m] - wn[k]) (table.c, multiplied in the
         * numerators' order): at a node its weight is 1 to rounding and
         * the others exactly 0. */
        const double *wn = a->lag_rden + 8 * j0, *rd = wn + 4;
        double d0 = w - wn[0], d1 = w - wn[1], d2 = w - wn[2], d3 = w - wn[3];
        st->wt[0] = d1 * d2 * d3 * rd[0];
        st->wt[1] = d0 * d2 * d3 * rd[1];
        st->wt[2] = d0 * d1 * d3 * rd[2];
        st->wt[3] = d0 * d1 * d2 * rd[3];
        if (a->cell_exact)
            return st->cell + 1; /* not needed */
        return (d0 >= 0.0) + (d1 >= 0.0) + (d2 >= 0.0) + (d3 >= 0.0);
    }
}

/* The same for any axis (uniform or not, known at run time). */
static CTD__INLINE int cubic_stencil(const ctd__axis_impl *a, size_t i, double w,
                                     ctd__stencil *st)
{
    return a->uniform ? cubic_stencil_k(a, i, w, st, 1) : cubic_stencil_k(a, i, w, st, 0);
}

/* cubic_weights when the bucket's guess i was off (w rounded into a
 * neighbouring bucket): the cell with wnodes[i] <= w < wnodes[i + 1]. */
static CTD__NOINLINE void cubic_refit(const ctd__axis_impl *a, size_t i, double w,
                                      ctd__stencil *st)
{
    size_t last = a->n - 2;
    while (i > 0 && a->wnodes[i] > w)
        i--;
    while (i < last && a->wnodes[i + 1] <= w)
        i++;
    (void)cubic_stencil(a, i, w, st);
}

/* The stencil of cell i (cell_at) at warped coordinate w (limited to the
 * nodes) on a cubic axis of n >= 4 nodes.  On uniform and cell_exact axes
 * i is right by construction.  Elsewhere the nodes <= w among the four say
 * which of their cells holds w: cell + 1 of them, or all 4 at the last
 * node; otherwise (never with ctd__search_cell's exact cells) the stencil
 * is refitted. */
static CTD__INLINE void cubic_weights(const ctd__axis_impl *a, size_t i, double w,
                                      ctd__stencil *st)
{
    int below = cubic_stencil(a, i, w, st);
    if (CTD__UNLIKELY(below != st->cell + 1 && !(below == 4 && i == a->n - 2)))
        cubic_refit(a, i, w, st);
}

/* The cell of a clamped x, warped w (limited to the nodes'), on an axis of
 * n >= 2 nodes: computed on uniform axes; on others with cell_next, the
 * bucket's cell or the next (exact on cell_exact axes, else checked by
 * cubic_weights against the nodes it reads anyway); else the last
 * node <= x (ctd__search_cell). */
enum { C_UNIFORM, C_BUCKET, C_SEARCH };

static CTD__INLINE int cell_kind_of(const ctd__axis_impl *a)
{
    return a->uniform ? C_UNIFORM : a->cell_next != NULL ? C_BUCKET : C_SEARCH;
}

static CTD__INLINE size_t cell_kind(const ctd__axis_impl *a, double x, double w, const int kind)
{
    double g;
    if (kind == C_UNIFORM)
        return ctd__uniform_cell(a, w, &g); /* (g: its fraction, unused) */
    if (kind == C_BUCKET) {
        long b;
        g = (w - a->wnodes[0]) * a->cell_inv_bw;
        g = g > 0.0 ? g : 0.0;
        g = g < a->cell_bmax ? g : a->cell_bmax;
        b = (long)g;
        return a->cell_bucket[b] + (size_t)(w >= a->cell_next[b]);
    }
    return ctd__search_cell(a, x, w);
}

static CTD__INLINE size_t cell_at(const ctd__axis_impl *a, double x, double w)
{
    return cell_kind(a, x, w, cell_kind_of(a));
}

/* w limited to the nodes' warped range: rounding of the warp never makes
 * the weights extrapolate. */
static CTD__INLINE double in_nodes(const ctd__axis_impl *a, double w)
{
    w = w < a->wnodes[0] ? a->wnodes[0] : w;
    return w > a->wnodes[a->n - 1] ? a->wnodes[a->n - 1] : w;
}

/* Cell of a clamped x on an axis of n >= 2 nodes; *w its warped
 * coordinate, limited to the nodes'. */
static CTD__INLINE size_t cell_of(const ctd__axis_impl *a, double x, double *w)
{
    *w = in_nodes(a, warp_inline(a, x));
    return cell_at(a, x, *w);
}

/* The stencil of a clamped coordinate x (within the nodes) on axis a. */
static CTD__INLINE void stencil(const ctd__axis_impl *a, double x, ctd__stencil *st)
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
    i = cell_of(a, x, &w);
    if (a->interp == 3 && a->n >= 4) {
        cubic_weights(a, i, w, st);
        return;
    }
    s = (w - a->wnodes[i]) / (a->wnodes[i + 1] - a->wnodes[i]);
    if (!(s >= 0.0))
        s = 0.0;
    if (s > 1.0)
        s = 1.0;
    st->j0 = i;
    st->m = 2;
    st->cell = 0;
    st->wt[0] = 1.0 - s;
    st->wt[1] = s;
}

void ctd__axis_stencil(const ctd__axis_impl *a, double x, ctd__stencil *st)
{
    stencil(a, x, st);
}

/* The limiter: sum within [lo, hi] (NaN: lo). */
static CTD__INLINE double limit(double sum, double lo, double hi)
{
    if (!(sum >= lo)) /* also NaN */
        sum = lo;
    return sum > hi ? hi : sum;
}

/* The channel's decoding and the no-NaN rule. */
static CTD__INLINE double decoded(int encoding, double v)
{
    double r = encoding == CTD_ENC_IDENTITY ? v : ctd__decode_inline(encoding, v);
    return isfinite(r) ? r : 0.0;
}

/* The limiter, the channel's decoding and the no-NaN rule. */
static CTD__INLINE double finish(int encoding, double sum, double lo, double hi)
{
    return decoded(encoding, limit(sum, lo, hi));
}

/* ---- cubic3: rank 3, every axis cubic with >= 4 nodes, none relative ---- */

/* Tables of more values than this (8 MB of doubles) are prefetched. */
#define CTD__PREFETCH_VALUES ((size_t)1 << 20)

/* A coordinate that is not NaN clamped to axis a, with bit set in *flags
 * when it was outside: the comparisons of eval_rank, without branches. */
static CTD__INLINE double clamp_x(const ctd__axis_impl *a, double x, unsigned bit,
                                  unsigned *flags)
{
    unsigned out = (unsigned)(x < a->clamp_lo) | (unsigned)(x > a->clamp_hi);
    *flags |= bit & (0u - out);
    x = x < a->clamp_lo ? a->clamp_lo : x;
    return x > a->clamp_hi ? a->clamp_hi : x;
}

/* The tensor product of three 4-node stencils from vb (strides s0, s1,
 * s2), in one fixed order: for each position k of the last axis,
 * a_k(i1) = sum_i0 w0[i0] v[i0][i1][k] and t_k = sum_i1 w1[i1] a_k(i1)
 * (each from 0, terms in index order), then
 * sum = (w2[0] t_0 + w2[2] t_2) + (w2[1] t_1 + w2[3] t_3).
 * The four k are independent lanes: two SSE2 registers where there is SSE2
 * and the rows are contiguous (s2 = 1), the same operations in C
 * otherwise, so the same bits either way. */
static CTD__INLINE double sum444(const double *vb, size_t s0, size_t s1, size_t s2,
                                 const double *w0, const double *w1, const double *w2)
{
    int i0, i1, k;
#if CTD__SIMD
    if (s2 == 1) {
        __m128d tl = _mm_setzero_pd(), th = _mm_setzero_pd(), p;
        for (i1 = 0; i1 < 4; i1++) {
            __m128d al = _mm_setzero_pd(), ah = _mm_setzero_pd(), wv;
            for (i0 = 0; i0 < 4; i0++) {
                const double *r = vb + (size_t)i0 * s0 + (size_t)i1 * s1;
                wv = _mm_set1_pd(w0[i0]);
                al = _mm_add_pd(al, _mm_mul_pd(wv, _mm_loadu_pd(r)));
                ah = _mm_add_pd(ah, _mm_mul_pd(wv, _mm_loadu_pd(r + 2)));
            }
            wv = _mm_set1_pd(w1[i1]);
            tl = _mm_add_pd(tl, _mm_mul_pd(wv, al));
            th = _mm_add_pd(th, _mm_mul_pd(wv, ah));
        }
        p = _mm_add_pd(_mm_mul_pd(_mm_loadu_pd(w2), tl), _mm_mul_pd(_mm_loadu_pd(w2 + 2), th));
        return _mm_cvtsd_f64(p) + _mm_cvtsd_f64(_mm_unpackhi_pd(p, p));
    }
#endif
    {
        double tk[4] = {0.0, 0.0, 0.0, 0.0};
        for (i1 = 0; i1 < 4; i1++) {
            double ak[4] = {0.0, 0.0, 0.0, 0.0};
            for (i0 = 0; i0 < 4; i0++) {
                const double *r = vb + (size_t)i0 * s0 + (size_t)i1 * s1;
                for (k = 0; k < 4; k++)
                    ak[k] = ak[k] + w0[i0] * r[(size_t)k * s2];
            }
            for (k = 0; k < 4; k++)
                tk[k] = tk[k] + w1[i1] * ak[k];
        }
        return (w2[0] * tk[0] + w2[2] * tk[2]) + (w2[1] * tk[1] + w2[3] * tk[3]);
    }
}

/* Channel k's tensor product over the three stencils, limited to the range
 * of the values it was made from (spec 7.2), before decoding.  s2 is the
 * table's last stride (its channel count), a constant 1 where the caller
 * knows it. */
static CTD__INLINE double cubic3_limited(const ctd_table *t, const ctd__stencil *st, int k,
                                         const size_t s2)
{
    const size_t s0 = t->stride[0], s1 = t->stride[1];
    const double *vb = t->values + st[0].j0 * s0 + st[1].j0 * s1 + st[2].j0 * s2 + (size_t)k;
    /* the cell's first corner, within the stencil */
    const double *q =
        vb + (size_t)st[0].cell * s0 + (size_t)st[1].cell * s1 + (size_t)st[2].cell * s2;
    double sum = sum444(vb, s0, s1, s2, st[0].wt, st[1].wt, st[2].wt), lo, hi;
    /* the range of the cell's 8 corners (min and max are exact, in any
     * order); the whole stencil's only when the sum leaves it */
#if CTD__SIMD
    if (s2 == 1) {
        __m128d a = _mm_loadu_pd(q), b = _mm_loadu_pd(q + s1), c = _mm_loadu_pd(q + s0),
                d = _mm_loadu_pd(q + s0 + s1);
        __m128d mn = _mm_min_pd(_mm_min_pd(a, b), _mm_min_pd(c, d));
        __m128d mx = _mm_max_pd(_mm_max_pd(a, b), _mm_max_pd(c, d));
        lo = _mm_cvtsd_f64(_mm_min_sd(mn, _mm_unpackhi_pd(mn, mn)));
        hi = _mm_cvtsd_f64(_mm_max_sd(mx, _mm_unpackhi_pd(mx, mx)));
    } else
#endif
    {
        const size_t off[8] = {0, s2, s1, s1 + s2, s0, s0 + s2, s0 + s1, s0 + s1 + s2};
        int m;
        lo = hi = q[0];
        for (m = 1; m < 8; m++) {
            double x = q[off[m]];
            lo = x < lo ? x : lo;
            hi = x > hi ? x : hi;
        }
    }
    if (!(sum >= lo && sum <= hi)) {
        /* Common where the data are flat (the corners agree to rounding
         * and the sum differs from them by an ulp): the whole stencil. */
        int j0, j1, j2;
#if CTD__SIMD
        if (s2 == 1) {
            __m128d mn = _mm_set1_pd(lo), mx = _mm_set1_pd(hi);
            for (j0 = 0; j0 < 4; j0++)
                for (j1 = 0; j1 < 4; j1++) {
                    const double *r = vb + (size_t)j0 * s0 + (size_t)j1 * s1;
                    __m128d a = _mm_loadu_pd(r), b = _mm_loadu_pd(r + 2);
                    mn = _mm_min_pd(mn, _mm_min_pd(a, b));
                    mx = _mm_max_pd(mx, _mm_max_pd(a, b));
                }
            lo = _mm_cvtsd_f64(_mm_min_sd(mn, _mm_unpackhi_pd(mn, mn)));
            hi = _mm_cvtsd_f64(_mm_max_sd(mx, _mm_unpackhi_pd(mx, mx)));
        } else
#endif
            for (j0 = 0; j0 < 4; j0++)
                for (j1 = 0; j1 < 4; j1++)
                    for (j2 = 0; j2 < 4; j2++) {
                        double x = vb[(size_t)j0 * s0 + (size_t)j1 * s1 + (size_t)j2 * s2];
                        lo = x < lo ? x : lo;
                        hi = x > hi ? x : hi;
                    }
        sum = limit(sum, lo, hi);
    }
    return sum;
}

/* The channels ch[0..nk-1] (ch NULL: 0..nk-1; ch[c] < 0 reads 0). */
static CTD__INLINE void cubic3_sum(const ctd_table *t, const ctd__stencil *st, const int *ch,
                                   int nk, double *out)
{
    int c;
    for (c = 0; c < nk; c++) {
        int k = ch != NULL ? ch[c] : c;
        out[c] = k < 0 ? 0.0 : decoded(t->enc[k], cubic3_limited(t, st, k, t->stride[2]));
    }
}

int ctd__eval_cubic3(const ctd_table *t, const double *coords, double *out,
                     unsigned *clamped, const int *ch, int nk)
{
    ctd__stencil st[3];
    unsigned flags = 0;
    int d, c;
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        double x = coords[d], w;
        if (CTD__UNLIKELY(isnan(x))) {
            for (c = 0; c < nk; c++)
                out[c] = 0.0;
            if (clamped)
                *clamped = CTD_CLAMP_INVALID;
            return CTD_E_INVAL;
        }
        x = clamp_x(a, x, 1u << d, &flags);
        w = in_nodes(a, warp_inline(a, x));
        cubic_weights(a, cell_at(a, x, w), w, &st[d]);
    }
    cubic3_sum(t, st, ch, nk, out);
    if (clamped)
        *clamped = flags;
    return CTD_OK;
}

/* A block of CTD__CUBIC3_BLOCK points in stages (clamp, warp, cell,
 * weights, sums), each a loop of independent iterations (constant trip
 * counts: they unroll).  One point's
 * steps form a long chain of dependent loads and calls (warp, bucket,
 * node, weights, 64 values, decode) that is longer than the processor's
 * window; in stages, the points' chains overlap.  Point p's coordinate d
 * is x[3 p + d], or cols[d][p] with by_cols; its values go to
 * out + p * ostride.  Each point's
 * arithmetic is ctd__eval_cubic3's: the same bits.  Returns CTD_E_INVAL
 * if some point had a NaN coordinate. */
static CTD__INLINE int cubic3_block(const ctd_table *t, const double *x,
                                    const double *const *cols, const int by_cols, double *out,
                                    size_t ostride, unsigned *clamped)
{
    const int m = CTD__CUBIC3_BLOCK;
    ctd__stencil st[CTD__CUBIC3_BLOCK][3];
    double xc[CTD__CUBIC3_BLOCK][3], w[CTD__CUBIC3_BLOCK][3];
    size_t ci[CTD__CUBIC3_BLOCK][3];
    unsigned fl[CTD__CUBIC3_BLOCK];
    int bad[CTD__CUBIC3_BLOCK], p, d, c, status = CTD_OK, nk = t->nch;
    for (p = 0; p < m; p++) {
        fl[p] = 0;
        bad[p] = 0;
    }
    /* Each stage's loop over the points, once per kind of axis (the
     * compiler does not unswitch loops at -O2). */
#define CUBIC3_CLAMP_WARP(KIND)                                                          \
    for (p = 0; p < m; p++) {                                                            \
        double v = xd[(size_t)p * xs];                                                   \
        if (CTD__UNLIKELY(isnan(v))) {                                                   \
            bad[p] = 1;                                                                  \
            v = a->clamp_lo;                                                             \
        }                                                                                \
        xc[p][d] = v = clamp_x(a, v, 1u << d, &fl[p]);                                   \
        w[p][d] = in_nodes(a, warp_kind(a, v, KIND));                                    \
    }
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        const double *xd = by_cols ? cols[d] : x + d;
        const size_t xs = by_cols ? 1 : 3;
        switch (warp_kind_of(a)) {
        case W_LINEAR: CUBIC3_CLAMP_WARP(W_LINEAR) break;
        case W_LOG: CUBIC3_CLAMP_WARP(W_LOG) break;
        case W_SQUARE: CUBIC3_CLAMP_WARP(W_SQUARE) break;
        case W_LOG1PSQ: CUBIC3_CLAMP_WARP(W_LOG1PSQ) break;
        default: CUBIC3_CLAMP_WARP(W_OTHER) break;
        }
    }
#undef CUBIC3_CLAMP_WARP
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        switch (cell_kind_of(a)) {
        case C_UNIFORM:
            for (p = 0; p < m; p++)
                ci[p][d] = cell_kind(a, xc[p][d], w[p][d], C_UNIFORM);
            break;
        case C_BUCKET:
            for (p = 0; p < m; p++)
                ci[p][d] = cell_kind(a, xc[p][d], w[p][d], C_BUCKET);
            break;
        default:
            for (p = 0; p < m; p++)
                ci[p][d] = cell_kind(a, xc[p][d], w[p][d], C_SEARCH);
        }
    }
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        if (a->uniform) /* cells right by construction */
            for (p = 0; p < m; p++)
                (void)cubic_stencil_k(a, ci[p][d], w[p][d], &st[p][d], 1);
        else if (a->cell_exact)
            for (p = 0; p < m; p++)
                (void)cubic_stencil_k(a, ci[p][d], w[p][d], &st[p][d], 0);
        else
            for (p = 0; p < m; p++)
                cubic_weights(a, ci[p][d], w[p][d], &st[p][d]);
    }
#if defined(__GNUC__)
    if (t->nvalues > CTD__PREFETCH_VALUES) {
        /* A table much larger than the caches: ask for the 16 rows of
         * every point of the block before summing any, so that the
         * memory's latencies overlap. */
        const size_t s0 = t->stride[0], s1 = t->stride[1], s2 = t->stride[2];
        for (p = 0; p < m; p++) {
            const double *vb = t->values + st[p][0].j0 * s0 + st[p][1].j0 * s1 +
                               st[p][2].j0 * s2;
            int i0, i1;
            for (i0 = 0; i0 < 4; i0++)
                for (i1 = 0; i1 < 4; i1++) {
                    const double *r = vb + (size_t)i0 * s0 + (size_t)i1 * s1;
                    __builtin_prefetch(r);
                    __builtin_prefetch(r + 3 * s2 + (size_t)nk - 1);
                }
        }
    }
#endif
    if (nk == 1) {
        /* the sums, then the decodings: independent calls of exp */
        double r[CTD__CUBIC3_BLOCK];
        for (p = 0; p < m; p++)
            r[p] = cubic3_limited(t, st[p], 0, 1); /* one channel: s2 = 1 */
        if (t->enc[0] == CTD_ENC_IDENTITY)
            for (p = 0; p < m; p++)
                out[(size_t)p * ostride] = bad[p] ? 0.0 : decoded(CTD_ENC_IDENTITY, r[p]);
        else if (t->enc[0] == CTD_ENC_LOG1M)
            for (p = 0; p < m; p++)
                out[(size_t)p * ostride] = bad[p] ? 0.0 : decoded(CTD_ENC_LOG1M, r[p]);
        else
            for (p = 0; p < m; p++)
                out[(size_t)p * ostride] = bad[p] ? 0.0 : decoded(t->enc[0], r[p]);
    } else {
        for (p = 0; p < m; p++) {
            double *o = out + (size_t)p * ostride;
            if (bad[p])
                for (c = 0; c < nk; c++)
                    o[c] = 0.0;
            else
                cubic3_sum(t, st[p], NULL, nk, o);
        }
    }
    for (p = 0; p < m; p++) {
        if (bad[p]) {
            fl[p] = CTD_CLAMP_INVALID;
            status = CTD_E_INVAL;
        }
        if (clamped)
            clamped[p] = fl[p];
    }
    return status;
}

/* A partial block of m points through a padded copy of a full one. */
static int cubic3_partial(const ctd_table *t, int m, const double *x,
                          const double *const *cols, double *out, size_t ostride,
                          unsigned *clamped)
{
    double xp[3 * CTD__CUBIC3_BLOCK], op[CTD__CUBIC3_BLOCK * CTD_MAX_CHANNELS];
    unsigned fp[CTD__CUBIC3_BLOCK];
    int p, c, d, rc;
    for (p = 0; p < CTD__CUBIC3_BLOCK; p++)
        for (d = 0; d < 3; d++) {
            int q = p < m ? p : 0;
            xp[3 * p + d] = cols != NULL ? cols[d][q] : x[3 * q + d];
        }
    rc = cubic3_block(t, xp, NULL, 0, op, (size_t)t->nch, fp);
    for (p = 0; p < m; p++) {
        for (c = 0; c < t->nch; c++)
            out[(size_t)p * ostride + (size_t)c] = op[p * t->nch + c];
        if (clamped)
            clamped[p] = fp[p];
    }
    return rc;
}

int ctd__eval_cubic3_block(const ctd_table *t, int m, const double *x, double *out,
                           size_t ostride, unsigned *clamped)
{
    if (m == CTD__CUBIC3_BLOCK)
        return cubic3_block(t, x, NULL, 0, out, ostride, clamped);
    return cubic3_partial(t, m, x, NULL, out, ostride, clamped);
}

int ctd__eval_cubic3_cols(const ctd_table *t, int m, const double *const *cols, double *out,
                          size_t ostride, unsigned *clamped)
{
    if (m == CTD__CUBIC3_BLOCK)
        return cubic3_block(t, NULL, cols, 1, out, ostride, clamped);
    return cubic3_partial(t, m, NULL, cols, out, ostride, clamped);
}

int ctd__eval_cubic(const ctd_table *t, const double *coords, double *out,
                    unsigned *clamped)
{
    ctd__stencil st[CTD_MAX_RANK];
    size_t base = 0;
    unsigned flags = 0;
    int d, c, rank = t->rank, nch = t->nch;

    for (d = 0; d < rank; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        double x = coords[d];
        if (a->rel_n > 0) {
            double y = coords[a->rel_axis];
            x = isnan(y) ? x / a->rel_y[0] : x / ctd__rel_factor(a, y);
        }
        if (!(x >= a->clamp_lo)) {
            if (isnan(coords[d])) {
                for (c = 0; c < nch; c++)
                    out[c] = 0.0;
                if (clamped)
                    *clamped = CTD_CLAMP_INVALID;
                return CTD_E_INVAL;
            }
            x = isnan(x) ? a->clamp_hi : a->clamp_lo;
            flags |= 1u << d;
        } else if (x > a->clamp_hi) {
            x = a->clamp_hi;
            flags |= 1u << d;
        }
        stencil(a, x, &st[d]);
        base += st[d].j0 * t->stride[d];
    }
    if (rank == 3) {
        /* Nested sums, last axis innermost: the same tensor product. */
        const size_t s0 = t->stride[0], s1 = t->stride[1], s2 = t->stride[2];
        for (c = 0; c < nch; c++) {
            const double *vb = t->values + base + (size_t)c;
            double sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
            int i0, i1, i2;
            if (st[0].m == 4 && st[1].m == 4 && st[2].m == 4) {
                /* every axis cubic: the 64 terms as cubic3 sums them */
                sum = sum444(vb, s0, s1, s2, st[0].wt, st[1].wt, st[2].wt);
            } else {
                for (i0 = 0; i0 < st[0].m; i0++) {
                    double a1 = 0.0;
                    for (i1 = 0; i1 < st[1].m; i1++) {
                        const double *v = vb + (size_t)i0 * s0 + (size_t)i1 * s1;
                        double a2 = 0.0;
                        for (i2 = 0; i2 < st[2].m; i2++)
                            a2 += st[2].wt[i2] * v[(size_t)i2 * s2];
                        a1 += st[1].wt[i1] * a2;
                    }
                    sum += st[0].wt[i0] * a1;
                }
            }
            /* The limiter's range is that of all stencil values; the cell's
             * corners are among them, so a sum inside the corners' range is
             * inside it too and is kept as it is.  Only other sums need the
             * whole stencil's range. */
            for (i0 = st[0].cell; i0 < st[0].cell + (st[0].m > 1 ? 2 : 1); i0++)
                for (i1 = st[1].cell; i1 < st[1].cell + (st[1].m > 1 ? 2 : 1); i1++)
                    for (i2 = st[2].cell; i2 < st[2].cell + (st[2].m > 1 ? 2 : 1); i2++) {
                        double x = vb[(size_t)i0 * s0 + (size_t)i1 * s1 + (size_t)i2 * s2];
                        lo = x < lo ? x : lo;
                        hi = x > hi ? x : hi;
                    }
            if (!(sum >= lo && sum <= hi))
                for (i0 = 0; i0 < st[0].m; i0++)
                    for (i1 = 0; i1 < st[1].m; i1++)
                        for (i2 = 0; i2 < st[2].m; i2++) {
                            double x =
                                vb[(size_t)i0 * s0 + (size_t)i1 * s1 + (size_t)i2 * s2];
                            lo = x < lo ? x : lo;
                            hi = x > hi ? x : hi;
                        }
            out[c] = finish(t->enc[c], sum, lo, hi);
        }
        if (clamped)
            *clamped = flags;
        return CTD_OK;
    }
    for (c = 0; c < nch; c++) {
        /* Tensor product over the stencil, odometer order (last axis
         * fastest); lo/hi track the stencil values for the limiter. */
        int idx[CTD_MAX_RANK] = {0, 0, 0, 0};
        double sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
        for (;;) {
            size_t off = base + (size_t)c;
            double wgt = 1.0, v;
            for (d = 0; d < rank; d++) {
                off += (size_t)idx[d] * t->stride[d];
                wgt *= st[d].wt[idx[d]];
            }
            v = t->values[off];
            sum += wgt * v;
            if (v < lo)
                lo = v;
            if (v > hi)
                hi = v;
            for (d = rank - 1; d >= 0; d--) {
                if (++idx[d] < st[d].m)
                    break;
                idx[d] = 0;
            }
            if (d < 0)
                break;
        }
        out[c] = finish(t->enc[c], sum, lo, hi);
    }
    if (clamped)
        *clamped = flags;
    return CTD_OK;
}
