/*
 * internal.h - declarations shared between libctd's modules, not installed.
 *
 * Owns the contracts between the format/evaluation core (table.c, format.c),
 * the generators (g1.c, renorm.c, conv.c), the dispatcher (generate.c) and
 * the numerical toolkit (quad.c, parallel.c).  Names start with ctd__.
 */
#ifndef CTD_INTERNAL_H
#define CTD_INTERNAL_H

#include "ctd.h"

/* ---- parallel.c ---------------------------------------------------- */

/* Number of CPUs this process may use (sched affinity where available), >= 1. */
int ctd__cpu_count(void);

/* Calls fn(ctx, i) for every i in [0, n) on `threads` threads (0: all CPUs).
 * Work is handed out in fixed chunks by an atomic-free static schedule, so
 * which thread computes an item never affects its value.  Returns CTD_OK, or
 * the first non-zero status returned by fn (remaining items still run).
 * progress (may be NULL) is called from the calling thread only. */
typedef int (*ctd__item_fn)(void *ctx, size_t i);
int ctd__parallel_for(size_t n, int threads, ctd__item_fn fn, void *ctx,
                      ctd_progress_fn progress, void *progress_user,
                      const char *stage);

/* ---- quad.c: numerical quadrature ---------------------------------- */

/* n-point Gauss-Legendre nodes x[n] (ascending) and weights w[n] on [-1, 1].
 * Newton on the three-term recurrence from Tricomi's initial guesses;
 * nodes and weights to a few ulps for n up to 10^5.  Returns CTD_E_INVAL for
 * n == 0. */
int ctd__gauss_legendre(size_t n, double *x, double *w);

/* ---- generate.c: shared generator plumbing -------------------------- */

/* The override for axis `name`, or NULL. */
const ctd_axis_override *ctd__override(const ctd_gen_opts *o, const char *name);

/* Applies an override to an axis description being built: lo/hi/n/warp.
 * Does not allocate; the generator rebuilds its nodes from the result. */
typedef struct ctd__axis_plan {
    double lo, hi;
    size_t n;
    int warp;
    double warp_a;
} ctd__axis_plan;
void ctd__plan_apply(ctd__axis_plan *plan, const ctd_gen_opts *o, const char *name);
/* The interpolation order an override asks for on axis name (its interp,
 * when nonzero), else preset. */
int ctd__plan_interp(const ctd_gen_opts *o, const char *name, int preset);

/* Fills nodes[plan->n] uniformly in the warped coordinate between lo and hi
 * (hi may be +inf for warps that map it to a finite value). */
int ctd__plan_nodes(const ctd__axis_plan *plan, double *nodes);

/* Warp w(x) of enum ctd_warp with parameter a, and its inverse.  Shared by
 * the evaluator (table.c) and the generators. */
double ctd__warp(int warp, double a, double x);
double ctd__warp_inv(int warp, double a, double w);

/* Records writer, library version, format version, range and command. */
int ctd__meta_common(ctd_table *t, const ctd_gen_opts *o, const char *range,
                     const char *method);
/* Sets key to printf-formatted value. */
int ctd__meta_setf(ctd_table *t, const char *key, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* Measures the maximum absolute interpolation error of every channel of t
 * against fn, which computes all channels at a point (same layout as
 * ctd_table_eval), at points between the nodes: the centre, in warped
 * coordinates, of every cell when there are at most max_points cells,
 * otherwise of max_points cells drawn by a fixed-seed generator, each
 * displaced from the centre by a seeded offset in [-1/4, 1/4] of the cell.
 * max_abs[nchannels] receives the maxima, worst[rank] the coordinates of the
 * worst point of channel 0 (may be NULL), *n_points the points used.  Runs
 * on opts' threads; the result does not depend on their number. */
typedef int (*ctd__point_fn)(void *ctx, const double *coords, double *values);
int ctd__measure_error(const ctd_table *t, ctd__point_fn fn, void *ctx,
                       int threads, size_t max_points, double *max_abs,
                       double *worst, size_t *n_points);

/* splitmix64 step: the fixed-seed generator of every sampled point. */
uint64_t ctd__splitmix64(uint64_t *state);

/* Records the result of ctd__measure_error in the standard metadata keys
 * error.max_abs.<channel>, error.points, error.method. */
int ctd__meta_error(ctd_table *t, const double *max_abs, size_t n_points,
                    const char *how);

/* Generators, dispatched from ctd_generate().  opts is never NULL there. */
int ctd__gen_g1(const ctd_gen_opts *o, ctd_table **out);
int ctd__gen_renorm(const ctd_gen_opts *o, ctd_table **out);
int ctd__gen_conv(const ctd_gen_opts *o, ctd_table **out);

/* The typed lookup behind ctd_g1_eval, ctd_renorm_eval and ctd_conv_eval.
 * A table has a kind when its id and rank are those of the typed lookup
 * ("g1" rank 2, "renorm" rank 3, "conv" rank 4).  Returns CTD_E_INVAL
 * unless the table has this kind, CTD_E_NOTFOUND without the channels it
 * needs; out[] receives the kind's channels in its order (g1; sigma_rel2;
 * scale, uprime, resid or 0), zeroed on failure. */
enum { CTD__KIND_NONE = 0, CTD__KIND_G1, CTD__KIND_RENORM, CTD__KIND_CONV };
int ctd__typed_eval(const ctd_table *t, int kind, const double *coords, double *out,
                    unsigned *clamped);

/* For tests (src/brdf.c): the plan's wavelength count when it runs the
 * straight-line path of common plans (quick_core), 0 when it runs the
 * general one. */
int ctd__brdf_plan_quick(const ctd_brdf_plan *plan);

#endif
