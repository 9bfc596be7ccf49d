/*
 * generate.c - the plumbing every generator shares: presets with per-axis
 * overrides, node placement on a warp, provenance metadata, error details
 * and the measurement of interpolation error between the nodes.  The
 * public entry point ctd_generate is src/generators/dispatch.c.
 */
#include "generators/generate.h"
#include "runtime/table_impl.h"

#include <math.h>
#include <stddef.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void ctd__gen_say(const ctd_gen_opts *o, const char *fmt, ...)
{
    va_list ap;
    if (o == NULL || o->detail == NULL || o->detail_size == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(o->detail, o->detail_size, fmt, ap);
    va_end(ap);
}

const ctd_axis_override *ctd__override_at(const ctd_gen_opts *o, size_t i)
{
    size_t stride = o->override_size ? o->override_size : sizeof(ctd_axis_override);
    return (const ctd_axis_override *)(const void *)((const char *)o->overrides + i * stride);
}

const ctd_axis_override *ctd__override(const ctd_gen_opts *o, const char *name)
{
    size_t i;
    if (o == NULL || name == NULL)
        return NULL;
    for (i = 0; i < o->n_overrides; i++) {
        const ctd_axis_override *ov = ctd__override_at(o, i);
        if (ov->name != NULL && strcmp(ov->name, name) == 0)
            return ov;
    }
    return NULL;
}

void ctd__plan_apply(ctd__axis_plan *plan, const ctd_gen_opts *o, const char *name)
{
    const ctd_axis_override *ov = ctd__override(o, name);
    if (ov == NULL)
        return;
    if (!isnan(ov->lo))
        plan->lo = ov->lo;
    if (!isnan(ov->hi))
        plan->hi = ov->hi;
    if (ov->n > 0)
        plan->n = ov->n;
    if (ov->warp >= 0) {
        plan->warp = ov->warp;
        plan->warp_a = ov->warp_a;
    }
}

int ctd__plan_interp(const ctd_gen_opts *o, const char *name, int preset)
{
    const ctd_axis_override *ov = ctd__override(o, name);
    return ov != NULL && ov->interp != 0 ? ov->interp : preset;
}

int ctd__plan_nodes(const ctd__axis_plan *plan, double *nodes)
{
    double w0, w1;
    size_t i;
    if (plan == NULL || nodes == NULL || plan->n == 0 || !(plan->lo <= plan->hi))
        return CTD_E_INVAL;
    if (plan->n == 1) {
        if (plan->lo != plan->hi)
            return CTD_E_INVAL;
        nodes[0] = plan->lo;
        return CTD_OK;
    }
    if (!(plan->lo < plan->hi))
        return CTD_E_INVAL;
    w0 = ctd__warp(plan->warp, plan->warp_a, plan->lo);
    w1 = ctd__warp(plan->warp, plan->warp_a, plan->hi);
    if (!isfinite(w0) || !isfinite(w1) || !(w0 < w1))
        return CTD_E_DOMAIN;
    for (i = 0; i < plan->n; i++) {
        double w = w0 + (w1 - w0) * (double)i / (double)(plan->n - 1);
        nodes[i] = ctd__warp_inv(plan->warp, plan->warp_a, w);
    }
    nodes[0] = plan->lo;
    nodes[plan->n - 1] = plan->hi;
    for (i = 1; i < plan->n; i++)
        if (!(nodes[i] > nodes[i - 1]))
            return CTD_E_NODES;
    return CTD_OK;
}

int ctd__meta_setf(ctd_table *t, const char *key, const char *fmt, ...)
{
    char buf[1024];
    va_list ap;
    int n;
    va_start(ap, fmt);
    n = vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= sizeof buf)
        return CTD_E_LIMIT;
    return ctd_table_meta_set(t, key, buf);
}

int ctd__meta_common(ctd_table *t, const ctd_gen_opts *o, const char *range,
                     const char *method)
{
    int rc;
    if ((rc = ctd_table_meta_set(t, "writer", "libctd " CTD_VERSION_STRING)) != 0)
        return rc;
    if ((rc = ctd_table_meta_set(t, "range", range ? range : "default")) != 0)
        return rc;
    if ((rc = ctd_table_meta_set(t, "method", method ? method : "")) != 0)
        return rc;
    if (o != NULL && o->command != NULL &&
        (rc = ctd_table_meta_set(t, "command", o->command)) != 0)
        return rc;
    return CTD_OK;
}

int ctd__meta_plan(ctd_table *t)
{
    return ctd_table_meta_set(t, "plan", "axes only (CTD_GEN_PLAN): the values are zeros, not "
                                         "computed, and no error was measured");
}

size_t ctd__cert_points(const ctd_gen_opts *o, size_t preset)
{
    return o != NULL && o->cert_points > 0 ? o->cert_points : preset;
}

/* splitmix64: the fixed-seed generator for sample points. */
uint64_t ctd__splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double unit01(uint64_t *s)
{
    return (double)(ctd__splitmix64(s) >> 11) * (1.0 / 9007199254740992.0);
}

typedef struct err_ctx {
    const ctd_table *t;
    ctd__point_fn fn;
    void *ctx;
    size_t cells, npts;
    int rank, nch;
    ctd_axis ax[CTD_MAX_RANK];
    double *err;    /* npts x nch */
    double *coords; /* npts x rank */
} err_ctx;

static int err_item(void *vctx, size_t k)
{
    err_ctx *e = vctx;
    double x[CTD_MAX_RANK], ref[CTD_MAX_CHANNELS], got[CTD_MAX_CHANNELS];
    uint64_t seed = 0x43544431ull + (uint64_t)k * 0x100000001B3ull;
    size_t cell;
    int d, c, rc;

    if (e->npts < e->cells)
        cell = (size_t)(ctd__splitmix64(&seed) % e->cells);
    else
        cell = k;
    for (d = e->rank - 1; d >= 0; d--) {
        const ctd_axis *a = &e->ax[d];
        size_t ncell = a->n > 1 ? a->n - 1 : 1;
        size_t i = cell % ncell;
        double off = e->npts < e->cells ? unit01(&seed) * 0.5 - 0.25 : 0.0;
        cell /= ncell;
        if (a->n == 1) {
            x[d] = a->nodes[0];
        } else {
            double w0 = ctd__warp(a->warp, a->warp_a, a->nodes[i]);
            double w1 = ctd__warp(a->warp, a->warp_a, a->nodes[i + 1]);
            x[d] = ctd__warp_inv(a->warp, a->warp_a, w0 + (0.5 + off) * (w1 - w0));
            if (!(x[d] >= a->nodes[i]))
                x[d] = a->nodes[i];
            if (!(x[d] <= a->nodes[i + 1]))
                x[d] = a->nodes[i + 1];
        }
    }
    /* Relative axes: the table takes absolute coordinates. */
    for (d = 0; d < e->rank; d++)
        if (e->ax[d].rel_n > 0)
            x[d] *= ctd__rel_factor(&e->t->axes[d], x[e->ax[d].rel_axis]);
    if ((rc = e->fn(e->ctx, x, ref)) != CTD_OK)
        return rc;
    if ((rc = ctd_table_eval(e->t, x, got, NULL)) != CTD_OK)
        return rc;
    for (c = 0; c < e->nch; c++)
        e->err[k * (size_t)e->nch + (size_t)c] = fabs(got[c] - ref[c]);
    for (d = 0; d < e->rank; d++)
        e->coords[k * (size_t)e->rank + (size_t)d] = x[d];
    return CTD_OK;
}

int ctd__measure_error(const ctd_table *t, ctd__point_fn fn, void *ctx,
                       int threads, size_t max_points, double *max_abs,
                       double *worst, size_t *n_points)
{
    err_ctx e;
    size_t k, kworst = 0;
    int d, c, rc;

    if (t == NULL || fn == NULL || max_abs == NULL || max_points == 0)
        return CTD_E_INVAL;
    memset(&e, 0, sizeof e);
    e.t = t;
    e.fn = fn;
    e.ctx = ctx;
    e.rank = ctd_table_rank(t);
    e.nch = ctd_table_nchannels(t);
    e.cells = 1;
    for (d = 0; d < e.rank; d++) {
        ctd_table_axis(t, d, &e.ax[d]);
        e.cells *= e.ax[d].n > 1 ? e.ax[d].n - 1 : 1;
    }
    ctd__table_quantize(t); /* measure what the file will hold */
    e.npts = e.cells <= max_points ? e.cells : max_points;
    e.err = calloc(e.npts * (size_t)e.nch, sizeof(double));
    e.coords = calloc(e.npts * (size_t)e.rank, sizeof(double));
    if (e.err == NULL || e.coords == NULL) {
        free(e.err);
        free(e.coords);
        return CTD_E_NOMEM;
    }
    rc = ctd__parallel_for(e.npts, threads, err_item, &e, NULL, NULL, NULL);
    for (c = 0; c < e.nch; c++)
        max_abs[c] = 0.0;
    for (k = 0; k < e.npts; k++)
        for (c = 0; c < e.nch; c++) {
            double v = e.err[k * (size_t)e.nch + (size_t)c];
            if (v > max_abs[c]) {
                max_abs[c] = v;
                if (c == 0)
                    kworst = k;
            }
        }
    if (worst != NULL)
        for (d = 0; d < e.rank; d++)
            worst[d] = e.coords[kworst * (size_t)e.rank + (size_t)d];
    if (n_points != NULL)
        *n_points = e.npts;
    free(e.err);
    free(e.coords);
    return rc;
}

int ctd__meta_error(ctd_table *t, const double *max_abs, size_t n_points,
                    const char *how)
{
    int c, rc;
    for (c = 0; c < ctd_table_nchannels(t); c++) {
        char key[96];
        snprintf(key, sizeof key, "error.max_abs.%s", ctd_table_channel(t, c));
        if ((rc = ctd__meta_setf(t, key, "%.3e", max_abs[c])) != 0)
            return rc;
    }
    if ((rc = ctd__meta_setf(t, "error.points", "%lu", (unsigned long)n_points)) != 0)
        return rc;
    return ctd_table_meta_set(t, "error.method", how ? how : "");
}
