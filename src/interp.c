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
 * At a node the weights are 0 and 1: exactly on non-uniform axes (the
 * Lagrange factors vanish), to rounding of the computed position u on
 * uniform ones.  No allocation, no locks.
 */
#include "table_impl.h"

#include <math.h>


/* Lagrange weights at w for the nodes wn[0..3], with the denominators
 * den[m] = prod_{k != m} (wn[m] - wn[k]) precomputed (table.c,
 * prepare_lookup) in the order the numerators are multiplied, so that at a
 * node the weight is exactly 1 (and the others exactly 0). */
static void lagrange4_den(const double *wn, const double *den, double w, double *wt)
{
    double d0 = w - wn[0], d1 = w - wn[1], d2 = w - wn[2], d3 = w - wn[3];
    wt[0] = d1 * d2 * d3 / den[0];
    wt[1] = d0 * d2 * d3 / den[1];
    wt[2] = d0 * d1 * d3 / den[2];
    wt[3] = d0 * d1 * d2 / den[3];
}

/* The stencil of a clamped coordinate x on axis a (x within the nodes). */
void ctd__axis_stencil(const ctd__axis_impl *a, double x, ctd__stencil *st)
{
    size_t n = a->n, i;
    double w, s;
    if (n == 1) {
        st->j0 = 0;
        st->m = 1;
        st->cell = 0;
        st->wt[0] = 1.0;
        return;
    }
    switch (a->warp) { /* the common warps inline; all as ctd__warp */
    case CTD_WARP_LINEAR:
        w = x;
        break;
    case CTD_WARP_LOG:
        w = log(x + a->warp_a);
        break;
    case CTD_WARP_POW:
        w = a->warp_a == 2.0 ? x * x : ctd__warp(a->warp, a->warp_a, x);
        break;
    default:
        w = ctd__warp(a->warp, a->warp_a, x);
    }
    i = ctd__axis_cell(a, x, w);
    /* w stays inside [w_0, w_{n-1}] (x was clamped to the nodes); guard
     * rounding of the warp so the weights never extrapolate. */
    if (w < a->wnodes[0])
        w = a->wnodes[0];
    if (w > a->wnodes[n - 1])
        w = a->wnodes[n - 1];
    if (a->interp == 3 && n >= 4) {
        size_t j0 = i >= 1 ? i - 1 : 0;
        if (j0 > n - 4)
            j0 = n - 4;
        st->j0 = j0;
        st->m = 4;
        st->cell = (int)(i - j0);
        if (a->uniform) {
            /* Equally spaced nodes 0, 1, 2, 3 at u = (w - w_j0)/dw: the
             * weights without divisions, exact (0 or 1) at the nodes. */
            double u = (w - a->w0) * a->inv_dw - (double)j0;
            double u1 = u - 1.0, u2 = u - 2.0, u3 = u - 3.0;
            st->wt[0] = -(u1 * u2 * u3) * (1.0 / 6.0);
            st->wt[1] = u * u2 * u3 * 0.5;
            st->wt[2] = -(u * u1 * u3) * 0.5;
            st->wt[3] = u * u1 * u2 * (1.0 / 6.0);
        } else {
            lagrange4_den(a->wnodes + j0, a->lag_den + 4 * j0, w, st->wt);
        }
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


/* The limiter, the channel's decoding and the no-NaN rule. */
static double finish(int encoding, double sum, double lo, double hi)
{
    double r;
    if (!(sum >= lo)) /* also NaN */
        sum = lo;
    if (sum > hi)
        sum = hi;
    r = encoding != CTD_ENC_IDENTITY ? ctd__decode(encoding, sum) : sum;
    return isfinite(r) ? r : 0.0;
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
        ctd__axis_stencil(a, x, &st[d]);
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
                /* every axis cubic: the 64 terms with constant bounds */
                const double *w1 = st[1].wt, *w2 = st[2].wt;
                for (i0 = 0; i0 < 4; i0++) {
                    const double *v = vb + (size_t)i0 * s0;
                    double a1 = 0.0;
                    for (i1 = 0; i1 < 4; i1++, v += s1)
                        a1 += w1[i1] * (w2[0] * v[0] + w2[1] * v[s2] + w2[2] * v[2 * s2] +
                                        w2[3] * v[3 * s2]);
                    sum += st[0].wt[i0] * a1;
                }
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
