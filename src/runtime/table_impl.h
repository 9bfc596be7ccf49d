/*
 * table_impl.h - the layout of ctd_table and ctd_file, shared by table.c
 * (creation, lookup), format.c (encoding, decoding) and generate.c.
 */
#ifndef CTD_TABLE_IMPL_H
#define CTD_TABLE_IMPL_H

#include "ctd.h"
#include "runtime/fastmath.h"

#include <math.h>

#if defined(__GNUC__)
#define CTD__INLINE __attribute__((always_inline)) inline
#define CTD__NOINLINE __attribute__((noinline))
#define CTD__UNLIKELY(x) __builtin_expect(!!(x), 0)
#define CTD__LIKELY(x) __builtin_expect(!!(x), 1)
#else
#define CTD__INLINE inline
#define CTD__NOINLINE
#define CTD__UNLIKELY(x) (x)
#define CTD__LIKELY(x) (x)
#endif

#define CTD__MAX_NAME 255u          /* bytes in an id, name, unit or key  */
#define CTD__MAX_VALUE 65535u       /* bytes in a metadata value           */
#define CTD__MAX_META 4096u         /* metadata entries per table          */
#define CTD__MAX_KNOTS 65536u       /* knots of a relative axis            */
#define CTD__DEFAULT_MAX_VALUES ((uint64_t)1 << 31)

typedef struct ctd__axis_impl {
    char *name, *unit;
    int warp;
    double warp_a;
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
    int rel_uniform, rel_share, rel_warp;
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
     * (src/runtime/cubic.c); NULL otherwise. */
    double *cell_next;
    int cell_exact;  /* ... and no node near a bucket edge: the cell of w is
                        exactly that, unchecked (table.c cell_exact_count) */
    /* Cubic non-uniform axes: for the stencil starting at node j, its four
     * warped nodes w_j..w_{j+3} at lag_rden[8 j .. 8 j + 3] and their
     * reciprocal Lagrange denominators 1 / prod_{k != m} (w_m - w_k) at
     * lag_rden[8 j + 4 + m - j] (one cache line per stencil, src/runtime/cubic.c);
     * NULL otherwise. */
    double *lag_rden;
    int interp;      /* 1 linear, 3 cubic (format 1.1)            */
    int uniform;     /* wnodes equally spaced: direct cell index  */
    double w0, inv_dw, gmax; /* gmax = n - 1 */
} ctd__axis_impl;

typedef struct ctd__meta {
    char *key, *value;
} ctd__meta;

struct ctd_table {
    char *id;
    int dtype, rank, nch;
    char *channels[CTD_MAX_CHANNELS];
    int enc[CTD_MAX_CHANNELS]; /* enum ctd_encoding per channel */
    int any_cubic;   /* some axis has interp 3: ctd__eval_cubic */
    int cubic3;      /* ... and ctd__eval_cubic3 applies            */
    /* Typed lookups (ctd_g1_eval, ...): kind is CTD__KIND_* when the id,
     * rank and channels are those the typed lookup needs; kch[] are the
     * channels it returns, in its order (-1: absent, reads 0). */
    int kind;
    int kch[3];
    int fast;        /* CTD__KIND_* of the hand-written kernel for the layout, or 0 */
    int fast_all;    /* ... and it returns every channel in order: generic
                        lookups (ctd_table_eval, batch, columns) use it too */
    ctd__axis_impl axes[CTD_MAX_RANK];
    size_t stride[CTD_MAX_RANK]; /* in doubles, channel stride 1 */
    size_t coff[1u << CTD_MAX_RANK]; /* offset of cell corner k: bit d = axis d (0 for 1-node axes) */
    size_t nvalues;
    double *values;
    ctd__meta *meta; /* sorted by key, bytewise */
    size_t nmeta, meta_cap;
};

struct ctd_file {
    ctd_table **tables;
    size_t count, cap;
    ctd_limits limits;
    char detail[256];
};

/* Creation with a value limit and a reason for failure written to why. */
int ctd__table_create(ctd_table **out, const char *id, int dtype, int rank,
                      const ctd_axis *axes, int nchannels,
                      const char *const *channels, uint64_t max_values,
                      char *why, size_t whylen);

/* Rounds the values of an f32 table to float, so that what is measured is
 * what a file holds.  Values are owned through a const handle by design:
 * only generators, before sharing, call it. */
void ctd__table_quantize(const ctd_table *t);

/* The factor f(y) of a relative axis (rel_n > 0): piecewise linear through
 * its knots, constant beyond the ends; O(1) through the knot buckets. */
double ctd__rel_factor(const ctd__axis_impl *a, double y);

/* The weights of one axis at a clamped coordinate x (spec 7.2): m = 1
 * node on a one-node axis, the 4-node Lagrange stencil from j0 on a cubic
 * axis of n >= 4 nodes (cell: the stencil index of the cell's first node),
 * else the 2 nodes of the cell.  src/runtime/cubic.c; src/runtime/brdf.c builds its
 * slices with it. */
typedef struct ctd__stencil {
    size_t j0;
    int m;
    int cell;
    double wt[4];
} ctd__stencil;
void ctd__axis_stencil(const ctd__axis_impl *a, double x, ctd__stencil *st);

/* The cubic Lagrange weights on equally spaced nodes 0, 1, 2, 3 at u: no
 * divisions, exact (0 or 1) at the nodes (src/runtime/cubic.c, src/runtime/brdf.c). */
static CTD__INLINE void ctd__lagrange4_uniform(double u, double *wt)
{
    double u1 = u - 1.0, u2 = u - 2.0, u3 = u - 3.0;
    wt[0] = -(u1 * u2 * u3) * (1.0 / 6.0);
    wt[1] = u * u2 * u3 * 0.5;
    wt[2] = -(u * u1 * u3) * 0.5;
    wt[3] = u * u1 * u2 * (1.0 / 6.0);
}

/* The channel value of stored value v under an encoding (spec 5.6). */
double ctd__decode(int encoding, double v);
static CTD__INLINE double ctd__decode_inline(int encoding, double v)
{
    switch (encoding) {
    case CTD_ENC_LOG1M:
        /* 1 - e^-v: for v >= 0 (channel values in [0, 1)) the inline
         * kernel of fastmath.h, within 2 ulp, at half expm1's cost */
        return v >= 0.0 ? ctd__fomexp(v) : -expm1(-v);
    case CTD_ENC_LOG: return exp(v);
    default: return v;
    }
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
    } else {
        size_t lo = 0, hi = a->n - 1;
        while (hi - lo > 1) {
            size_t mid = lo + (hi - lo) / 2;
            if (a->nodes[mid] <= x)
                lo = mid;
            else
                hi = mid;
        }
        return lo;
    }
}

/* The lookup of a table with some cubic axis (any_cubic), src/runtime/cubic.c:
 * same contract, clamping, flags and NaN handling as the multilinear one. */
int ctd__eval_cubic(const ctd_table *t, const double *coords, double *out,
                    unsigned *clamped);
/* The same for a cubic3 table (rank 3, every axis cubic with >= 4 nodes,
 * none relative), for the channels ch[0..nk-1] (ch NULL: the first nk;
 * ch[c] < 0 reads 0): ctd__eval_cubic's arithmetic, so its bits. */
int ctd__eval_cubic3(const ctd_table *t, const double *coords, double *out,
                     unsigned *clamped, const int *ch, int nk);
/* m <= CTD__CUBIC3_BLOCK points of a cubic3 table at once, all channels:
 * point p at x[3 p .. 3 p + 2], values at out + p * ostride,
 * flags in clamped[p] (may be NULL).  The bits of ctd__eval_cubic3;
 * CTD_E_INVAL when some point had a NaN coordinate (its values 0, its flag
 * CTD_CLAMP_INVALID). */
#define CTD__CUBIC3_BLOCK 16
int ctd__eval_cubic3_block(const ctd_table *t, int m, const double *x, double *out,
                           size_t ostride, unsigned *clamped);
/* The same with coordinate d of point p at cols[d][p]. */
int ctd__eval_cubic3_cols(const ctd_table *t, int m, const double *const *cols, double *out,
                          size_t ostride, unsigned *clamped);

int ctd__name_ok(const char *s, size_t len);
int ctd__utf8_ok(const char *s, size_t len);

/* CRC-32 of the zlib polynomial (Python's zlib.crc32), src/runtime/format.c. */
uint32_t ctd__crc32(const unsigned char *p, size_t n);

/* snprintf into why (if non-NULL); never fails.  src/runtime/table.c. */
void ctd__say(char *why, size_t whylen, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Warp w(x) of enum ctd_warp with parameter a, and its inverse.  Shared by
 * the lookups and the generators. */
double ctd__warp(int warp, double a, double x);
double ctd__warp_inv(int warp, double a, double w);

/* The typed lookup behind ctd_g1_eval, ctd_renorm_eval and ctd_conv_eval.
 * A table has a kind when its id and rank are those of the typed lookup
 * ("g1" rank 2, "renorm" rank 3, "conv" rank 4).  Returns CTD_E_INVAL
 * unless the table has this kind, CTD_E_NOTFOUND without the channels it
 * needs; out[] receives the kind's channels in its order (g1; sigma_rel2;
 * scale, uprime, resid or 0), zeroed on failure. */
enum { CTD__KIND_NONE = 0, CTD__KIND_G1, CTD__KIND_RENORM, CTD__KIND_CONV };
int ctd__typed_eval(const ctd_table *t, int kind, const double *coords, double *out,
                    unsigned *clamped);

/* For tests (src/runtime/brdf.c): the plan's wavelength count when it runs the
 * straight-line path of common plans (eval_quick1..4), 0 when it runs the
 * general one. */
int ctd__brdf_plan_quick(const ctd_brdf_plan *plan);

#endif
