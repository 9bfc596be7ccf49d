/*
 * generate.h - the generators' shared plumbing (src/generators), not
 * installed: threads, axis plans from presets and overrides, metadata, and
 * the measurement of a table's interpolation error.  Names start with ctd__.
 */
#ifndef CTD_GENERATE_H
#define CTD_GENERATE_H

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


/* ---- generate.c: shared generator plumbing -------------------------- */

/* Writes one sentence into the caller's opts->detail (when given): which
 * argument, axis or field was wrong and why.  Generators call it before
 * returning a failure; ctd_generate adds a generic one when they did not. */
void ctd__gen_say(const ctd_gen_opts *o, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* Override i of opts (its array's stride is opts->override_size). */
const ctd_axis_override *ctd__override_at(const ctd_gen_opts *o, size_t i);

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


/* Records writer, library version, format version, range and command. */
int ctd__meta_common(ctd_table *t, const ctd_gen_opts *o, const char *range,
                     const char *method);
/* Sets key to printf-formatted value. */
int ctd__meta_setf(ctd_table *t, const char *key, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/* With CTD_GEN_PLAN: records metadata "plan" (the values were not
 * computed) on a table that stops at its axes. */
int ctd__meta_plan(ctd_table *t);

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

/* The number of points of a table's error certificate: opts->cert_points
 * when set (ctd_generate has checked it is in [CTD__CERT_MIN,
 * CTD__CERT_MAX]), else preset, so that cert_points = 0 is exactly the
 * preset's measurement. */
#define CTD__CERT_MIN 16u
#define CTD__CERT_MAX 1000000u
size_t ctd__cert_points(const ctd_gen_opts *o, size_t preset);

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
int ctd__gen_lobe(const ctd_gen_opts *o, ctd_table **out);



#endif
