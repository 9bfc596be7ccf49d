/*
 * table_impl.h - the layout of ctd_table and ctd_file, shared by table.c
 * (creation, lookup), format.c (encoding, decoding) and generate.c.
 */
#ifndef CTD_TABLE_IMPL_H
#define CTD_TABLE_IMPL_H

#include "ctd.h"
#include "runtime/axis.h"
#include "runtime/fastmath.h"

#include <math.h>

#define CTD__MAX_NAME 255u          /* bytes in an id, name, unit or key  */
#define CTD__MAX_VALUE 65535u       /* bytes in a metadata value           */
#define CTD__MAX_META 4096u         /* metadata entries per table          */
#define CTD__MAX_KNOTS 65536u       /* knots of a relative axis            */
#define CTD__DEFAULT_MAX_VALUES ((uint64_t)1 << 31)

typedef struct ctd__meta {
    char *key, *value;
} ctd__meta;

struct ctd_table {
    char *id;
    int dtype, rank, nch;
    char *channels[CTD_MAX_CHANNELS];
    int enc[CTD_MAX_CHANNELS]; /* enum ctd_encoding per channel */
    int any_cubic;   /* some axis has interp 3 (format 1.1)          */
    /* The lookup kernel (CTD__KERN_*), chosen from the layout alone (rank,
     * interpolation orders, uniformity, relative axes) when the table is
     * made or loaded; every lookup, generic or typed, runs it. */
    int kern;
    /* Typed lookups (ctd_g1_eval, ...): kind is CTD__KIND_* when the id,
     * rank and channels are those the typed lookup needs; kch[] are the
     * channels it returns, in its order (-1: absent, reads 0).  Only the
     * typed API's argument check uses it, never the kernel choice. */
    int kind;
    int kch[3];
    /* Set with kind and kern (table.c prepare_lookup), so that no lookup
     * works them out: typed = kind when ctd__typed_eval accepts the table
     * (its kind's channels present), else -1; tnk > 0 when
     * the kind's present channels are kch[0], kch[0] + 1, ... (tnk of
     * them: conv without resid 2), all unencoded, so that the kernel reads
     * them from kch[0] without the channel indirection (0 otherwise).
     * urel = 1 on LIN_U rank 2 with axis 0 absolute and axis 1 relative to
     * axis 0 (g1's layout); wsig the axes' warp kinds CTD__W_*, 4 bits an
     * axis (axis d at bit 4 d), for the instances with them constant. */
    int typed, tnk, urel, wsig;
    int tkern; /* the typed lookup's instance, with typed (table.c TI_*) */
    ctd__axis_impl axes[CTD_MAX_RANK];
    size_t stride[CTD_MAX_RANK]; /* in values, channel stride 1 */
    size_t coff[1u << CTD_MAX_RANK]; /* offset of cell corner k: bit d = axis d (0 for 1-node axes) */
    size_t nvalues;
    /* The nvalues values, as float when vf32, else as double.  An f32
     * table is held as float once its values are those of a file: loaded,
     * or rounded by ctd__table_quantize; while it is being filled (from
     * ctd_table_create) it is held as double, as f64 tables always are.
     * Lookups widen each value as they load it (ctd__ld: exact), so their
     * results do not depend on it; f32 halves the memory they read. */
    void *values;
    int vf32;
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
 * what a file holds, and holds them as float (vf32) when every one is
 * finite and within float's range (else they stay double, and the writer
 * rejects the table, as it always did).  Values are owned through a const
 * handle by design: only generators, before sharing, call it.  Out of
 * memory for the float copy, the rounded values stay double. */
void ctd__table_quantize(const ctd_table *t);

/* Replaces the values of table t by zeroed storage of its element type
 * (float for an f32 table): the reader, which then fills it.  0 or
 * CTD_E_NOMEM (the table unchanged). */
int ctd__table_hold_native(ctd_table *t);

/* Value i of storage v held as float (f32, a constant where the caller is
 * specialised) or double, widened to double: exact, so that a kernel's
 * arithmetic, and its result, is the same for either. */
static CTD__INLINE double ctd__ld(const void *v, size_t i, const int f32)
{
    return f32 ? (double)((const float *)v)[i] : ((const double *)v)[i];
}

/* Value i of a table, as double. */
static CTD__INLINE double ctd__value(const ctd_table *t, size_t i)
{
    return t->vf32 ? ctd__ld(t->values, i, 1) : ctd__ld(t->values, i, 0);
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

/* Lookup kernels, by layout (table.c prepare_lookup):
 *   CUBIC3   rank 3, every axis cubic with >= 4 nodes, none relative:
 *            ctd__eval_cubic3 and its blocks (cubic.c);
 *   CUBIC    some other axis cubic: ctd__eval_cubic (cubic.c);
 *   LIN_UABS multilinear, every axis uniform in w with >= 2 nodes and
 *            absolute: cells computed, no search, no relative factors;
 *   LIN_U    ... every axis uniform with >= 2 nodes, some relative;
 *   LIN      any other multilinear table.
 * The LIN kernels are one source (table.c eval_lin) instantiated per
 * layout, rank and element type. */
enum { CTD__KERN_LIN = 0, CTD__KERN_LIN_U, CTD__KERN_LIN_UABS, CTD__KERN_CUBIC,
       CTD__KERN_CUBIC3 };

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

/* The typed lookup behind ctd_g1_eval, ctd_renorm_eval and ctd_conv_eval.
 * A table has a kind when its id and rank are those of the typed lookup
 * ("g1" rank 2, "renorm" rank 3, "conv" rank 4).  Returns CTD_E_INVAL
 * unless the table has this kind, CTD_E_NOTFOUND without the channels it
 * needs; out[] receives the kind's channels in its order (g1; sigma_rel2;
 * scale, uprime, resid or 0), zeroed on failure. */
enum { CTD__KIND_NONE = 0, CTD__KIND_G1, CTD__KIND_RENORM, CTD__KIND_CONV };
int ctd__typed_eval(const ctd_table *t, int kind, const double *coords, double *out,
                    unsigned *clamped);
/* Sets t->typed and t->tnk from kind, kch and the encodings: when a table
 * is made (prepare_lookup) and whenever an encoding changes. */
void ctd__typed_prepare(ctd_table *t);

/* For tests (src/runtime/brdf.c): the plan's wavelength count when it runs the
 * straight-line path of common plans (eval_quick1..4), 0 when it runs the
 * general one. */
int ctd__brdf_plan_quick(const ctd_brdf_plan *plan);

#endif
