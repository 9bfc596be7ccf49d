/*
 * cubic.c - the cubic lookup of format 1.1 (spec/ctd-format.md 7.2).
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


void ctd__axis_stencil(const ctd__axis_impl *a, double x, ctd__stencil *st)
{
    ctd__axis_stencil_inline(a, x, st);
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

/* Values i, i + 1 of storage v as two doubles (widened from float when
 * f32: exact). */
#if CTD__SIMD
static CTD__INLINE __m128d ld2(const void *v, size_t i, const int f32)
{
    if (f32)
        return _mm_cvtps_pd(
            _mm_castsi128_ps(_mm_loadl_epi64((const __m128i *)(const void *)((const float *)v + i))));
    return _mm_loadu_pd((const double *)v + i);
}
#endif

/* The tensor product of three 4-node stencils from value b of v (strides
 * s0, s1, s2), in one fixed order: for each position k of the last axis,
 * a_k(i1) = sum_i0 w0[i0] v[i0][i1][k] and t_k = sum_i1 w1[i1] a_k(i1)
 * (each from 0, terms in index order), then
 * sum = (w2[0] t_0 + w2[2] t_2) + (w2[1] t_1 + w2[3] t_3).
 * The four k are independent lanes: two SSE2 registers where there is SSE2
 * and the rows are contiguous (s2 = 1), the same operations in C
 * otherwise, so the same bits either way, and for either element type. */
static CTD__INLINE double sum444(const void *v, size_t b, size_t s0, size_t s1, size_t s2,
                                 const double *w0, const double *w1, const double *w2,
                                 const int f32)
{
    int i0, i1, k;
#if CTD__SIMD
    if (s2 == 1) {
        __m128d tl = _mm_setzero_pd(), th = _mm_setzero_pd(), p;
        for (i1 = 0; i1 < 4; i1++) {
            __m128d al = _mm_setzero_pd(), ah = _mm_setzero_pd(), wv;
            for (i0 = 0; i0 < 4; i0++) {
                size_t r = b + (size_t)i0 * s0 + (size_t)i1 * s1;
                wv = _mm_set1_pd(w0[i0]);
                al = _mm_add_pd(al, _mm_mul_pd(wv, ld2(v, r, f32)));
                ah = _mm_add_pd(ah, _mm_mul_pd(wv, ld2(v, r + 2, f32)));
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
                size_t r = b + (size_t)i0 * s0 + (size_t)i1 * s1;
                for (k = 0; k < 4; k++)
                    ak[k] = ak[k] + w0[i0] * ctd__ld(v, r + (size_t)k * s2, f32);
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
                                         const size_t s2, const int f32)
{
    const size_t s0 = t->stride[0], s1 = t->stride[1];
    const void *v = t->values;
    const size_t vb = st[0].j0 * s0 + st[1].j0 * s1 + st[2].j0 * s2 + (size_t)k;
    /* the cell's first corner, within the stencil */
    const size_t q =
        vb + (size_t)st[0].cell * s0 + (size_t)st[1].cell * s1 + (size_t)st[2].cell * s2;
    double sum = sum444(v, vb, s0, s1, s2, st[0].wt, st[1].wt, st[2].wt, f32), lo, hi;
    /* the range of the cell's 8 corners (min and max are exact, in any
     * order); the whole stencil's only when the sum leaves it */
#if CTD__SIMD
    if (s2 == 1) {
        __m128d a = ld2(v, q, f32), b = ld2(v, q + s1, f32), c = ld2(v, q + s0, f32),
                d = ld2(v, q + s0 + s1, f32);
        __m128d mn = _mm_min_pd(_mm_min_pd(a, b), _mm_min_pd(c, d));
        __m128d mx = _mm_max_pd(_mm_max_pd(a, b), _mm_max_pd(c, d));
        lo = _mm_cvtsd_f64(_mm_min_sd(mn, _mm_unpackhi_pd(mn, mn)));
        hi = _mm_cvtsd_f64(_mm_max_sd(mx, _mm_unpackhi_pd(mx, mx)));
    } else
#endif
    {
        const size_t off[8] = {0, s2, s1, s1 + s2, s0, s0 + s2, s0 + s1, s0 + s1 + s2};
        int m;
        lo = hi = ctd__ld(v, q, f32);
        for (m = 1; m < 8; m++) {
            double x = ctd__ld(v, q + off[m], f32);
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
                    size_t r = vb + (size_t)j0 * s0 + (size_t)j1 * s1;
                    __m128d a = ld2(v, r, f32), b = ld2(v, r + 2, f32);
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
                        double x = ctd__ld(v, vb + (size_t)j0 * s0 + (size_t)j1 * s1 +
                                                  (size_t)j2 * s2, f32);
                        lo = x < lo ? x : lo;
                        hi = x > hi ? x : hi;
                    }
        sum = limit(sum, lo, hi);
    }
    return sum;
}

/* The channels ch[0..nk-1] (ch NULL: 0..nk-1; ch[c] < 0 reads 0). */
static CTD__INLINE void cubic3_sum(const ctd_table *t, const ctd__stencil *st, const int *ch,
                                   int nk, double *out, const int f32)
{
    int c;
    for (c = 0; c < nk; c++) {
        int k = ch != NULL ? ch[c] : c;
        out[c] = k < 0 ? 0.0
                       : decoded(t->enc[k], cubic3_limited(t, st, k, t->stride[2], f32));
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
        x = ctd__clamp_x(a, x, 1u << d, &flags);
        w = ctd__in_nodes(a, ctd__axis_warp(a, x));
        ctd__cubic_weights(a, ctd__cell_at(a, x, w), w, &st[d]);
    }
    if (t->vf32)
        cubic3_sum(t, st, ch, nk, out, 1);
    else
        cubic3_sum(t, st, ch, nk, out, 0);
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
                                    size_t ostride, unsigned *clamped, const int f32)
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
        xc[p][d] = v = ctd__clamp_x(a, v, 1u << d, &fl[p]);                              \
        w[p][d] = ctd__in_nodes(a, ctd__axis_warp_k(a, v, KIND));                        \
    }
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        const double *xd = by_cols ? cols[d] : x + d;
        const size_t xs = by_cols ? 1 : 3;
        switch (a->wkind) {
        case CTD__W_LINEAR: CUBIC3_CLAMP_WARP(CTD__W_LINEAR) break;
        case CTD__W_LOG: CUBIC3_CLAMP_WARP(CTD__W_LOG) break;
        case CTD__W_SQUARE: CUBIC3_CLAMP_WARP(CTD__W_SQUARE) break;
        case CTD__W_LOG1PSQ: CUBIC3_CLAMP_WARP(CTD__W_LOG1PSQ) break;
        default: CUBIC3_CLAMP_WARP(a->wkind) break;
        }
    }
#undef CUBIC3_CLAMP_WARP
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        switch (ctd__cell_kind_of(a)) {
        case CTD__C_UNIFORM:
            for (p = 0; p < m; p++)
                ci[p][d] = ctd__cell_k(a, xc[p][d], w[p][d], CTD__C_UNIFORM);
            break;
        case CTD__C_BUCKET:
            for (p = 0; p < m; p++)
                ci[p][d] = ctd__cell_k(a, xc[p][d], w[p][d], CTD__C_BUCKET);
            break;
        default:
            for (p = 0; p < m; p++)
                ci[p][d] = ctd__cell_k(a, xc[p][d], w[p][d], CTD__C_SEARCH);
        }
    }
    for (d = 0; d < 3; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        if (a->uniform) /* cells right by construction */
            for (p = 0; p < m; p++)
                (void)ctd__cubic_stencil_k(a, ci[p][d], w[p][d], &st[p][d], 1);
        else if (a->cell_exact)
            for (p = 0; p < m; p++)
                (void)ctd__cubic_stencil_k(a, ci[p][d], w[p][d], &st[p][d], 0);
        else
            for (p = 0; p < m; p++)
                ctd__cubic_weights(a, ci[p][d], w[p][d], &st[p][d]);
    }
#if defined(__GNUC__)
    if (t->nvalues > CTD__PREFETCH_VALUES) {
        /* A table much larger than the caches: ask for the 16 rows of
         * every point of the block before summing any, so that the
         * memory's latencies overlap. */
        const size_t s0 = t->stride[0], s1 = t->stride[1], s2 = t->stride[2];
        const size_t es = f32 ? sizeof(float) : sizeof(double);
        const char *v = t->values;
        for (p = 0; p < m; p++) {
            size_t vb = st[p][0].j0 * s0 + st[p][1].j0 * s1 + st[p][2].j0 * s2;
            int i0, i1;
            for (i0 = 0; i0 < 4; i0++)
                for (i1 = 0; i1 < 4; i1++) {
                    size_t r = vb + (size_t)i0 * s0 + (size_t)i1 * s1;
                    __builtin_prefetch(v + es * r);
                    __builtin_prefetch(v + es * (r + 3 * s2 + (size_t)nk - 1));
                }
        }
    }
#endif
    if (nk == 1) {
        /* the sums, then the decodings: independent calls of exp */
        double r[CTD__CUBIC3_BLOCK];
        for (p = 0; p < m; p++)
            r[p] = cubic3_limited(t, st[p], 0, 1, f32); /* one channel: s2 = 1 */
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
                cubic3_sum(t, st[p], NULL, nk, o, f32);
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

/* A full block, for the table's element type. */
static int cubic3_full(const ctd_table *t, const double *x, const double *const *cols,
                       double *out, size_t ostride, unsigned *clamped)
{
    if (cols != NULL)
        return t->vf32 ? cubic3_block(t, NULL, cols, 1, out, ostride, clamped, 1)
                       : cubic3_block(t, NULL, cols, 1, out, ostride, clamped, 0);
    return t->vf32 ? cubic3_block(t, x, NULL, 0, out, ostride, clamped, 1)
                   : cubic3_block(t, x, NULL, 0, out, ostride, clamped, 0);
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
    rc = cubic3_full(t, xp, NULL, op, (size_t)t->nch, fp);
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
        return cubic3_full(t, x, NULL, out, ostride, clamped);
    return cubic3_partial(t, m, x, NULL, out, ostride, clamped);
}

int ctd__eval_cubic3_cols(const ctd_table *t, int m, const double *const *cols, double *out,
                          size_t ostride, unsigned *clamped)
{
    if (m == CTD__CUBIC3_BLOCK)
        return cubic3_full(t, NULL, cols, out, ostride, clamped);
    return cubic3_partial(t, m, NULL, cols, out, ostride, clamped);
}

/* The tensor products of a table with some cubic axis, its stencils st
 * located (base: the value offset of their first nodes). */
static CTD__INLINE void cubic_sums(const ctd_table *t, const ctd__stencil *st, size_t base,
                                   double *out, const int f32)
{
    const void *vals = t->values;
    int d, c, rank = t->rank, nch = t->nch;
    if (rank == 3) {
        /* Nested sums, last axis innermost: the same tensor product. */
        const size_t s0 = t->stride[0], s1 = t->stride[1], s2 = t->stride[2];
        for (c = 0; c < nch; c++) {
            const size_t vb = base + (size_t)c;
            double sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
            int i0, i1, i2;
            if (st[0].m == 4 && st[1].m == 4 && st[2].m == 4) {
                /* every axis cubic: the 64 terms as cubic3 sums them */
                sum = sum444(vals, vb, s0, s1, s2, st[0].wt, st[1].wt, st[2].wt, f32);
            } else {
                for (i0 = 0; i0 < st[0].m; i0++) {
                    double a1 = 0.0;
                    for (i1 = 0; i1 < st[1].m; i1++) {
                        const size_t r = vb + (size_t)i0 * s0 + (size_t)i1 * s1;
                        double a2 = 0.0;
                        for (i2 = 0; i2 < st[2].m; i2++)
                            a2 += st[2].wt[i2] * ctd__ld(vals, r + (size_t)i2 * s2, f32);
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
                        double x = ctd__ld(vals, vb + (size_t)i0 * s0 + (size_t)i1 * s1 +
                                                     (size_t)i2 * s2, f32);
                        lo = x < lo ? x : lo;
                        hi = x > hi ? x : hi;
                    }
            if (!(sum >= lo && sum <= hi))
                for (i0 = 0; i0 < st[0].m; i0++)
                    for (i1 = 0; i1 < st[1].m; i1++)
                        for (i2 = 0; i2 < st[2].m; i2++) {
                            double x = ctd__ld(vals, vb + (size_t)i0 * s0 +
                                                         (size_t)i1 * s1 + (size_t)i2 * s2,
                                               f32);
                            lo = x < lo ? x : lo;
                            hi = x > hi ? x : hi;
                        }
            out[c] = finish(t->enc[c], sum, lo, hi);
        }
        return;
    }
    if (rank == 4 && st[0].m == 4 && st[1].m == 4 && st[2].m == 4 && st[3].m == 4) {
        /* Every axis cubic (the conv presets): the first axis outermost,
         * over the 64-term sums of the other three as cubic3 sums them, from
         * 0 in index order; the limiter as at rank 3 (the 16 corners first). */
        const size_t s0 = t->stride[0], s1 = t->stride[1], s2 = t->stride[2],
                     s3 = t->stride[3];
        for (c = 0; c < nch; c++) {
            const size_t vb = base + (size_t)c;
            double sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
            int i0, i1, i2, i3, full;
            for (i0 = 0; i0 < 4; i0++)
                sum += st[0].wt[i0] * sum444(vals, vb + (size_t)i0 * s0, s1, s2, s3, st[1].wt,
                                             st[2].wt, st[3].wt, f32);
            for (full = 0; full < 2; full++) {
                const int a0 = full ? 0 : st[0].cell, n0 = full ? 4 : 2;
                const int a1 = full ? 0 : st[1].cell, n1 = full ? 4 : 2;
                const int a2 = full ? 0 : st[2].cell, n2 = full ? 4 : 2;
                const int a3 = full ? 0 : st[3].cell, n3 = full ? 4 : 2;
                for (i0 = a0; i0 < a0 + n0; i0++)
                    for (i1 = a1; i1 < a1 + n1; i1++)
                        for (i2 = a2; i2 < a2 + n2; i2++)
                            for (i3 = a3; i3 < a3 + n3; i3++) {
                                double x = ctd__ld(vals, vb + (size_t)i0 * s0 + (size_t)i1 * s1 +
                                                             (size_t)i2 * s2 + (size_t)i3 * s3,
                                                   f32);
                                lo = x < lo ? x : lo;
                                hi = x > hi ? x : hi;
                            }
                if (sum >= lo && sum <= hi)
                    break;
            }
            out[c] = finish(t->enc[c], sum, lo, hi);
        }
        return;
    }
    for (c = 0; c < nch; c++) {
        /* Tensor product over the stencil, odometer order (last axis
         * fastest); lo/hi track the stencil values for the limiter. */
        int idx[CTD_MAX_RANK] = {0};
        double sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
        for (;;) {
            size_t off = base + (size_t)c;
            double wgt = 1.0, v;
            for (d = 0; d < rank; d++) {
                off += (size_t)idx[d] * t->stride[d];
                wgt *= st[d].wt[idx[d]];
            }
            v = ctd__ld(vals, off, f32);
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
        ctd__axis_stencil_inline(a, x, &st[d]);
        base += st[d].j0 * t->stride[d];
    }
    if (t->vf32)
        cubic_sums(t, st, base, out, 1);
    else
        cubic_sums(t, st, base, out, 0);
    if (clamped)
        *clamped = flags;
    return CTD_OK;
}
