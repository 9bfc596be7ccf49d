/*
 * table_impl.h - the layout of ctd_table and ctd_file, shared by table.c
 * (creation, lookup), format.c (encoding, decoding) and generate.c.
 */
#ifndef CTD_TABLE_IMPL_H
#define CTD_TABLE_IMPL_H

#include "internal.h"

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
     * wnodes[0] starts in cell cell_bucket[b]; cell_nb buckets (table.c). */
    uint32_t *cell_bucket;
    size_t cell_nb;
    double cell_inv_bw;
    /* Cubic non-uniform axes: the Lagrange denominators of the stencil
     * starting at node j, prod_{k != m} (w_m - w_k) for m = j..j+3, at
     * lag_den[4 j + m - j] (src/interp.c); NULL otherwise. */
    double *lag_den;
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
 * else the 2 nodes of the cell.  src/interp.c; src/brdf.c builds its
 * slices with it. */
typedef struct ctd__stencil {
    size_t j0;
    int m;
    int cell;
    double wt[4];
} ctd__stencil;
void ctd__axis_stencil(const ctd__axis_impl *a, double x, ctd__stencil *st);

/* The channel value of stored value v under an encoding (spec 5.6). */
double ctd__decode(int encoding, double v);

/* The cell [node i, node i+1] holding clamped coordinate x (warped: w) on
 * an axis of n >= 2 nodes: computed on uniform axes, else bisected. */
size_t ctd__axis_cell(const ctd__axis_impl *a, double x, double w);

/* The lookup of a table with some cubic axis (any_cubic), src/interp.c:
 * same contract, clamping, flags and NaN handling as the multilinear one. */
int ctd__eval_cubic(const ctd_table *t, const double *coords, double *out,
                    unsigned *clamped);

int ctd__name_ok(const char *s, size_t len);
int ctd__utf8_ok(const char *s, size_t len);

/* snprintf into why (if non-NULL); never fails. */
void ctd__say(char *why, size_t whylen, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

#endif
