/*
 * table.c - the in-memory table: creation and validation of its
 * description, metadata, axis warps, and the multilinear lookup.
 *
 * A table is a rank-r grid (r <= CTD_MAX_RANK) of nch channels.  Each axis
 * has physical node positions x_0 < ... < x_{n-1} and a warp w(x); lookups
 * are multilinear in the warped coordinates:
 *     f(x) = sum over corners c of  prod_d (c_d ? s_d : 1 - s_d) * v[i + c],
 *     s_d = (w(x_d) - w(x_{i_d})) / (w(x_{i_d + 1}) - w(x_{i_d})),
 * with x_d first clamped to the axis clamp range.  A relative axis stores
 * x / f(y), f piecewise linear in the coordinate y of another axis.
 * Values of an f32 table are held as float once rounded (generated:
 * ctd__table_quantize, or loaded), else as double; the kernels are
 * instantiated for either (a constant f32 argument) and compute in double.
 */
#include "runtime/table_impl.h"

#include <float.h>
#include <stdint.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void ctd__say(char *why, size_t whylen, const char *fmt, ...)
{
    va_list ap;
    if (why == NULL || whylen == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(why, whylen, fmt, ap);
    va_end(ap);
}

const char *ctd_strerror(int status)
{
    switch (status) {
    case CTD_OK: return "ok";
    case CTD_E_INVAL: return "invalid argument";
    case CTD_E_NOMEM: return "out of memory";
    case CTD_E_IO: return "input/output error";
    case CTD_E_TRUNCATED: return "truncated file";
    case CTD_E_MAGIC: return "not a ctd file (bad magic)";
    case CTD_E_VERSION: return "unsupported format major version";
    case CTD_E_CRC: return "CRC-32 mismatch";
    case CTD_E_FORMAT: return "malformed file structure";
    case CTD_E_LIMIT: return "limit exceeded";
    case CTD_E_NODES: return "axis nodes not finite and strictly increasing";
    case CTD_E_NOTFOUND: return "not found";
    case CTD_E_DOMAIN: return "argument outside the domain";
    case CTD_E_UNSUPPORTED: return "unsupported";
    case CTD_E_NOCONV: return "numerical method did not converge";
    case CTD_E_VALUE: return "non-finite value";
    default: return "unknown status";
    }
}

const char *ctd_version(void)
{
    return CTD_VERSION_STRING;
}

unsigned ctd_version_number(void)
{
    return CTD_VERSION_NUMBER;
}

/* ---- warps ------------------------------------------------------------ */

static int warp_has_inf(int warp)
{
    return warp == CTD_WARP_RATIONAL || warp == CTD_WARP_EXPINVPOW;
}

/* Domain of each warp's parameter and argument. */
static int warp_param_ok(int warp, double a)
{
    if (!isfinite(a))
        return 0;
    switch (warp) {
    case CTD_WARP_LINEAR: return a == 0.0;
    case CTD_WARP_LOG:
    case CTD_WARP_RECIPROCAL: return 1;
    case CTD_WARP_RATIONAL:
    case CTD_WARP_EXPINVPOW:
    case CTD_WARP_POW:
    case CTD_WARP_LOG1PSQ: return a > 0.0;
    case CTD_WARP_NEGLOG: return 1;
    default: return 0;
    }
}

static int warp_arg_ok(int warp, double a, double x)
{
    switch (warp) {
    case CTD_WARP_LINEAR: return isfinite(x);
    case CTD_WARP_LOG:
    case CTD_WARP_RECIPROCAL: return isfinite(x) && x + a > 0.0;
    case CTD_WARP_RATIONAL:
    case CTD_WARP_EXPINVPOW: return x >= 0.0;
    case CTD_WARP_POW:
    case CTD_WARP_LOG1PSQ: return isfinite(x) && x >= 0.0;
    case CTD_WARP_NEGLOG: return isfinite(x) && x < a;
    default: return 0;
    }
}

/* ---- names ------------------------------------------------------------- */

int ctd__name_ok(const char *s, size_t len)
{
    size_t i;
    if (s == NULL || len == 0 || len > CTD__MAX_NAME)
        return 0;
    for (i = 0; i < len; i++) {
        unsigned char ch = (unsigned char)s[i];
        if (ch < 0x21 || ch > 0x7E)
            return 0;
    }
    return 1;
}

int ctd__utf8_ok(const char *s, size_t len)
{
    const unsigned char *p = (const unsigned char *)s;
    size_t i = 0;
    while (i < len) {
        unsigned char c = p[i];
        size_t k, need;
        uint32_t cp;
        if (c == 0)
            return 0;
        if (c < 0x80) {
            i++;
            continue;
        }
        if (c >= 0xC2 && c <= 0xDF) { need = 1; cp = c & 0x1Fu; }
        else if (c >= 0xE0 && c <= 0xEF) { need = 2; cp = c & 0x0Fu; }
        else if (c >= 0xF0 && c <= 0xF4) { need = 3; cp = c & 0x07u; }
        else return 0;
        if (len - i - 1 < need)
            return 0;
        for (k = 1; k <= need; k++) {
            if ((p[i + k] & 0xC0) != 0x80)
                return 0;
            cp = (cp << 6) | (p[i + k] & 0x3Fu);
        }
        if ((need == 2 && cp < 0x800) || (need == 3 && (cp < 0x10000 || cp > 0x10FFFF)) ||
            (cp >= 0xD800 && cp <= 0xDFFF))
            return 0;
        i += need + 1;
    }
    return 1;
}

static char *dup_n(const char *s, size_t n)
{
    char *d = malloc(n + 1);
    if (d != NULL) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

/* ---- creation ------------------------------------------------------------ */

static int prepare_lookup(ctd_table *t);

void ctd_table_free(ctd_table *t)
{
    int i;
    size_t k;
    if (t == NULL)
        return;
    free(t->id);
    for (i = 0; i < t->nch; i++)
        free(t->channels[i]);
    for (i = 0; i < t->rank; i++) {
        ctd__axis_impl *a = &t->axes[i];
        free(a->name);
        free(a->unit);
        free(a->nodes);
        free(a->wnodes);
        free(a->rel_x);
        free(a->rel_y);
        free(a->rel_bucket);
        free(a->rel_slope);
        free(a->cell_bucket);
        free(a->cell_next);
        free(a->lag_rden);
    }
    for (k = 0; k < t->nmeta; k++) {
        free(t->meta[k].key);
        free(t->meta[k].value);
    }
    free(t->meta);
    free(t->values);
    free(t);
}

/* The clamp range of an axis description: NaN (or both bounds zero, the
 * value of a zero-initialised struct) means the node range. */
static void clamp_range(const ctd_axis *a, double *lo, double *hi)
{
    int unset = a->clamp_lo == 0.0 && a->clamp_hi == 0.0;
    *lo = isnan(a->clamp_lo) || unset ? a->nodes[0] : a->clamp_lo;
    *hi = isnan(a->clamp_hi) || unset ? a->nodes[a->n - 1] : a->clamp_hi;
}

/* Validates one axis description; writes a reason into why on failure. */
static int axis_check(const ctd_axis *a, int d, int rank, char *why, size_t whylen)
{
    size_t i;
    double lo, hi;
    if (a->name == NULL || !ctd__name_ok(a->name, strlen(a->name)) ||
        a->unit == NULL || !ctd__name_ok(a->unit, strlen(a->unit))) {
        ctd__say(why, whylen, "axis %d: name/unit must be 1..255 printable ASCII bytes", d);
        return CTD_E_INVAL;
    }
    if (!warp_param_ok(a->warp, a->warp_a)) {
        ctd__say(why, whylen, "axis %d (%s): unknown warp %d or bad parameter", d, a->name, a->warp);
        return CTD_E_FORMAT;
    }
    if (a->n == 0 || a->nodes == NULL) {
        ctd__say(why, whylen, "axis %d (%s): zero nodes", d, a->name);
        return CTD_E_FORMAT;
    }
    for (i = 0; i < a->n; i++) {
        double x = a->nodes[i];
        int last_inf = i == a->n - 1 && i > 0 && isinf(x) && x > 0 && warp_has_inf(a->warp);
        if ((!isfinite(x) && !last_inf) || !warp_arg_ok(a->warp, a->warp_a, x)) {
            ctd__say(why, whylen, "axis %d (%s): node %lu is not finite or outside the warp's domain",
                     d, a->name, (unsigned long)i);
            return CTD_E_NODES;
        }
        if (i > 0) {
            double w0 = ctd__warp(a->warp, a->warp_a, a->nodes[i - 1]);
            double w1 = ctd__warp(a->warp, a->warp_a, x);
            if (!(x > a->nodes[i - 1]) || !(w1 > w0) || !isfinite(w1 - w0)) {
                ctd__say(why, whylen, "axis %d (%s): nodes %lu and %lu not strictly increasing",
                         d, a->name, (unsigned long)(i - 1), (unsigned long)i);
                return CTD_E_NODES;
            }
        }
    }
    if (a->interp != 0 && a->interp != 1 && a->interp != 3) {
        ctd__say(why, whylen, "axis %d (%s): interpolation order %d (0/1 linear, 3 cubic)", d,
                 a->name, a->interp);
        return CTD_E_FORMAT;
    }
    clamp_range(a, &lo, &hi);
    if (!(lo >= a->nodes[0]) || !(hi <= a->nodes[a->n - 1]) || !(lo <= hi)) {
        ctd__say(why, whylen, "axis %d (%s): clamp range outside the node range", d, a->name);
        return CTD_E_FORMAT;
    }
    if (a->rel_n > 0) {
        if (a->rel_axis < 0 || a->rel_axis >= rank || a->rel_axis == d || a->rel_x == NULL ||
            a->rel_y == NULL || a->rel_n > CTD__MAX_KNOTS) {
            ctd__say(why, whylen, "axis %d (%s): bad relative-axis description", d, a->name);
            return CTD_E_FORMAT;
        }
        for (i = 0; i < a->rel_n; i++) {
            if (!isfinite(a->rel_x[i]) || !isfinite(a->rel_y[i]) || !(a->rel_y[i] > 0.0) ||
                (i > 0 && !(a->rel_x[i] > a->rel_x[i - 1]))) {
                ctd__say(why, whylen, "axis %d (%s): relative knot %lu not finite, "
                         "increasing and positive", d, a->name, (unsigned long)i);
                return CTD_E_NODES;
            }
        }
    }
    return CTD_OK;
}

int ctd__table_create(ctd_table **out, const char *id, int dtype, int rank,
                      const ctd_axis *axes, int nchannels,
                      const char *const *channels, uint64_t max_values,
                      char *why, size_t whylen)
{
    ctd_table *t;
    uint64_t count = 1;
    int d, c;
    ctd_axis copy[CTD_MAX_RANK];
    if (out == NULL)
        return CTD_E_INVAL;
    *out = NULL;
    if (id == NULL || !ctd__name_ok(id, strlen(id))) {
        ctd__say(why, whylen, "table id must be 1..255 printable ASCII bytes");
        return CTD_E_INVAL;
    }
    if (dtype != CTD_F32 && dtype != CTD_F64) {
        ctd__say(why, whylen, "unknown element type %d", dtype);
        return CTD_E_FORMAT;
    }
    if (rank < 1 || rank > CTD_MAX_RANK || axes == NULL) {
        ctd__say(why, whylen, "rank %d outside 1..%d", rank, CTD_MAX_RANK);
        return CTD_E_FORMAT;
    }
    {
        /* The array's stride is the caller's sizeof(ctd_axis) (axes[0].size,
         * 0 = this layout), so callers built against a later, larger struct
         * are read correctly; fields this version does not know are refused. */
        size_t stride = axes[0].size ? axes[0].size : sizeof(ctd_axis);
        if (stride != sizeof(ctd_axis)) {
            ctd__say(why, whylen, "axes[0].size = %lu: set it to sizeof(ctd_axis) = %lu (or 0)",
                     (unsigned long)axes[0].size, (unsigned long)sizeof(ctd_axis));
            return CTD_E_INVAL;
        }
        for (d = 0; d < rank; d++) {
            memcpy(&copy[d], (const char *)axes + (size_t)d * stride, sizeof copy[d]);
            if (copy[d].size != 0 && copy[d].size != stride) {
                ctd__say(why, whylen, "axis %d: size %lu differs from axes[0].size", d,
                         (unsigned long)copy[d].size);
                return CTD_E_INVAL;
            }
        }
        axes = copy;
    }
    if (nchannels < 1 || nchannels > CTD_MAX_CHANNELS || channels == NULL) {
        ctd__say(why, whylen, "channel count %d outside 1..%d", nchannels, CTD_MAX_CHANNELS);
        return CTD_E_FORMAT;
    }
    for (c = 0; c < nchannels; c++) {
        int c2;
        if (channels[c] == NULL || !ctd__name_ok(channels[c], strlen(channels[c]))) {
            ctd__say(why, whylen, "channel %d: name must be 1..255 printable ASCII bytes", c);
            return CTD_E_INVAL;
        }
        for (c2 = 0; c2 < c; c2++)
            if (strcmp(channels[c], channels[c2]) == 0) {
                ctd__say(why, whylen, "channel %d: duplicate name '%s'", c, channels[c]);
                return CTD_E_FORMAT;
            }
    }
    for (d = 0; d < rank; d++) {
        int rc = axis_check(&axes[d], d, rank, why, whylen);
        if (rc != CTD_OK)
            return rc;
        if (axes[d].n > UINT32_MAX || count > UINT64_MAX / axes[d].n) {
            ctd__say(why, whylen, "shape product overflows");
            return CTD_E_LIMIT;
        }
        count *= axes[d].n;
    }
    for (d = 0; d < rank; d++)
        if (axes[d].rel_n > 0 && axes[axes[d].rel_axis].rel_n > 0) {
            ctd__say(why, whylen, "axis %d: relative to axis %d, which is itself relative", d,
                     axes[d].rel_axis);
            return CTD_E_FORMAT;
        }
    if (count > UINT64_MAX / (uint64_t)nchannels) {
        ctd__say(why, whylen, "shape product overflows");
        return CTD_E_LIMIT;
    }
    count *= (uint64_t)nchannels;
    if (max_values == 0)
        max_values = CTD__DEFAULT_MAX_VALUES;
    if (count > max_values || count > SIZE_MAX / sizeof(double)) {
        ctd__say(why, whylen, "table has %llu values, above the limit %llu",
                 (unsigned long long)count, (unsigned long long)max_values);
        return CTD_E_LIMIT;
    }

    t = calloc(1, sizeof *t);
    if (t == NULL)
        return CTD_E_NOMEM;
    t->dtype = dtype;
    t->rank = rank;
    t->nch = nchannels;
    t->nvalues = (size_t)count;
    t->id = dup_n(id, strlen(id));
    t->values = calloc(t->nvalues, sizeof(double));
    if (t->id == NULL || t->values == NULL)
        goto nomem;
    for (c = 0; c < nchannels; c++)
        if ((t->channels[c] = dup_n(channels[c], strlen(channels[c]))) == NULL)
            goto nomem;
    for (d = 0; d < rank; d++) {
        const ctd_axis *a = &axes[d];
        ctd__axis_impl *ai = &t->axes[d];
        size_t i;
        double w0, dw, maxdev = 0.0;
        ai->name = dup_n(a->name, strlen(a->name));
        ai->unit = dup_n(a->unit, strlen(a->unit));
        ai->nodes = malloc(a->n * sizeof(double));
        ai->wnodes = malloc(a->n * sizeof(double));
        if (ai->name == NULL || ai->unit == NULL || ai->nodes == NULL || ai->wnodes == NULL)
            goto nomem;
        ai->warp = a->warp;
        ai->warp_a = a->warp_a;
        ai->wkind = ctd__warp_kind_of(a->warp, a->warp_a);
        ai->n = a->n;
        ai->interp = a->interp == 3 ? 3 : 1;
        ai->cubic = ai->interp == 3 && a->n >= 4;
        if (ai->interp == 3)
            t->any_cubic = 1;
        memcpy(ai->nodes, a->nodes, a->n * sizeof(double));
        for (i = 0; i < a->n; i++)
            ai->wnodes[i] = ctd__warp(a->warp, a->warp_a, a->nodes[i]);
        clamp_range(a, &ai->clamp_lo, &ai->clamp_hi);
        ai->rel_axis = a->rel_n > 0 ? a->rel_axis : -1;
        ai->rel_n = a->rel_n;
        if (a->rel_n > 0) {
            ai->rel_x = malloc(a->rel_n * sizeof(double));
            ai->rel_y = malloc(a->rel_n * sizeof(double));
            if (ai->rel_x == NULL || ai->rel_y == NULL)
                goto nomem;
            memcpy(ai->rel_x, a->rel_x, a->rel_n * sizeof(double));
            memcpy(ai->rel_y, a->rel_y, a->rel_n * sizeof(double));
            if (a->rel_n >= 2) {
                size_t nb = 4 * a->rel_n, b, j = 0;
                double x0 = a->rel_x[0], span = a->rel_x[a->rel_n - 1] - x0;
                if (nb > ((size_t)1 << 18))
                    nb = (size_t)1 << 18;
                ai->rel_bucket = malloc((nb + 1) * sizeof *ai->rel_bucket);
                if (ai->rel_bucket == NULL)
                    goto nomem;
                ai->rel_nb = nb;
                ai->rel_inv_bw = (double)nb / span;
                for (b = 0; b <= nb; b++) {
                    double xb = x0 + span * (double)b / (double)nb;
                    while (j + 2 < a->rel_n && a->rel_x[j + 1] <= xb)
                        j++;
                    ai->rel_bucket[b] = (uint32_t)j;
                }
            }
        }
        /* Uniform spacing in w allows a direct cell index instead of a search. */
        ai->uniform = 0;
        if (a->n >= 2) {
            w0 = ai->wnodes[0];
            dw = (ai->wnodes[a->n - 1] - w0) / (double)(a->n - 1);
            for (i = 0; i < a->n; i++) {
                double dev = fabs(ai->wnodes[i] - (w0 + dw * (double)i));
                if (dev > maxdev)
                    maxdev = dev;
            }
            if (maxdev <= 1e-12 * dw) {
                ai->uniform = 1;
                ai->w0 = w0;
                ai->inv_dw = 1.0 / dw;
                ai->gmax = (double)(a->n - 1);
            }
        }
    }
    {
        size_t s = (size_t)nchannels;
        unsigned k;
        for (d = rank - 1; d >= 0; d--) {
            t->stride[d] = s;
            s *= t->axes[d].n;
        }
        for (k = 0; k < (1u << rank); k++) {
            t->coff[k] = 0;
            for (d = 0; d < rank; d++)
                if ((k >> d) & 1u && t->axes[d].n > 1)
                    t->coff[k] += t->stride[d];
        }
    }
    if (prepare_lookup(t) != CTD_OK)
        goto nomem;
    *out = t;
    return CTD_OK;
nomem:
    ctd_table_free(t);
    return CTD_E_NOMEM;
}

int ctd_table_create(ctd_table **out, const char *id, int dtype, int rank,
                     const ctd_axis *axes, int nchannels, const char *const *channels)
{
    return ctd__table_create(out, id, dtype, rank, axes, nchannels, channels, 0, NULL, 0);
}

void ctd__table_quantize(const ctd_table *t)
{
    size_t i;
    int fits = 1;
    double *v;
    float *f;
    if (t == NULL || t->dtype != CTD_F32 || t->vf32)
        return;
    v = t->values;
    for (i = 0; i < t->nvalues; i++) {
        if (isfinite(v[i]) && fabs(v[i]) <= FLT_MAX)
            v[i] = (double)(float)v[i];
        else
            fits = 0;
    }
    /* Held as float from here on: the same numbers, half the bytes.  A
     * value float cannot hold keeps the table double, for the writer to
     * reject as before.  (The handle is const by design, see above.) */
    if (!fits || (f = malloc(t->nvalues * sizeof *f)) == NULL)
        return;
    for (i = 0; i < t->nvalues; i++)
        f[i] = (float)v[i];
    free(v);
    ((ctd_table *)(uintptr_t)t)->values = f;
    ((ctd_table *)(uintptr_t)t)->vf32 = 1;
}

int ctd__table_hold_native(ctd_table *t)
{
    void *v;
    int f32 = t->dtype == CTD_F32;
    v = calloc(t->nvalues, f32 ? sizeof(float) : sizeof(double));
    if (v == NULL)
        return CTD_E_NOMEM;
    free(t->values);
    t->values = v;
    t->vf32 = f32;
    return CTD_OK;
}

/* ---- channel encodings --------------------------------------------------- */

/* Largest v with 1 - exp(-v) != 1 is about 36.7; past it x rounds to 1.  A
 * saturated channel stores this cap, so the decoded value is 1 to rounding. */
#define LOG1M_CAP 40.0

int ctd_encode_value(int encoding, double x, double *v)
{
    if (v == NULL)
        return CTD_E_INVAL;
    *v = 0.0;
    if (isnan(x))
        return CTD_E_INVAL;
    switch (encoding) {
    case CTD_ENC_IDENTITY:
        if (!isfinite(x))
            return CTD_E_DOMAIN;
        *v = x;
        return CTD_OK;
    case CTD_ENC_LOG1M:
        if (x >= 1.0) {
            *v = LOG1M_CAP;
            return x == 1.0 ? CTD_OK : CTD_E_DOMAIN;
        }
        *v = -log1p(-x);
        if (*v > LOG1M_CAP)
            *v = LOG1M_CAP;
        return isfinite(*v) ? CTD_OK : (*v = 0.0, CTD_E_DOMAIN);
    case CTD_ENC_LOG:
        if (!(x > 0.0) || !isfinite(x))
            return CTD_E_DOMAIN;
        *v = log(x);
        return CTD_OK;
    default:
        return CTD_E_INVAL;
    }
}

double ctd__decode(int encoding, double v)
{
    return ctd__decode_inline(encoding, v);
}

int ctd_table_set_encoding(ctd_table *t, int ch, int encoding)
{
    if (t == NULL || ch < 0 || ch >= t->nch || encoding < CTD_ENC_IDENTITY ||
        encoding > CTD_ENC_LOG)
        return CTD_E_INVAL;
    t->enc[ch] = encoding;
    ctd__typed_prepare(t); /* (the typed lookup's channels: tnk) */
    return CTD_OK;
}

int ctd_table_encoding(const ctd_table *t, int ch)
{
    if (t == NULL || ch < 0 || ch >= t->nch)
        return CTD_E_INVAL;
    return t->enc[ch];
}

/* ---- accessors ------------------------------------------------------------ */

double *ctd_table_values(ctd_table *t) { return t && !t->vf32 ? t->values : NULL; }
const double *ctd_table_values_const(const ctd_table *t) { return t && !t->vf32 ? t->values : NULL; }

int ctd_table_values_copy(const ctd_table *t, size_t first, size_t count, double *out)
{
    size_t i;
    if (t == NULL || first > t->nvalues || count > t->nvalues - first ||
        (count > 0 && out == NULL))
        return CTD_E_INVAL;
    if (t->vf32)
        for (i = 0; i < count; i++)
            out[i] = ctd__ld(t->values, first + i, 1);
    else if (count > 0)
        memcpy(out, (const double *)t->values + first, count * sizeof *out);
    return CTD_OK;
}
size_t ctd_table_value_count(const ctd_table *t) { return t ? t->nvalues : 0; }
const char *ctd_table_id(const ctd_table *t) { return t ? t->id : NULL; }
int ctd_table_dtype(const ctd_table *t) { return t ? t->dtype : CTD_E_INVAL; }
int ctd_table_rank(const ctd_table *t) { return t ? t->rank : CTD_E_INVAL; }
int ctd_table_nchannels(const ctd_table *t) { return t ? t->nch : CTD_E_INVAL; }

const char *ctd_table_channel(const ctd_table *t, int i)
{
    return (t != NULL && i >= 0 && i < t->nch) ? t->channels[i] : NULL;
}

int ctd_table_channel_index(const ctd_table *t, const char *name)
{
    int i;
    if (t == NULL || name == NULL)
        return CTD_E_INVAL;
    for (i = 0; i < t->nch; i++)
        if (strcmp(t->channels[i], name) == 0)
            return i;
    return CTD_E_NOTFOUND;
}

int ctd_table_axis(const ctd_table *t, int i, ctd_axis *axis)
{
    const ctd__axis_impl *a;
    if (t == NULL || axis == NULL || i < 0 || i >= t->rank)
        return CTD_E_INVAL;
    /* The caller's struct is at least this version's (0: this layout); a
     * later version fills only the fields of the size it is given. */
    if (axis->size != 0 && axis->size < sizeof(ctd_axis))
        return CTD_E_INVAL;
    a = &t->axes[i];
    axis->size = sizeof(ctd_axis);
    axis->name = a->name;
    axis->unit = a->unit;
    axis->warp = a->warp;
    axis->warp_a = a->warp_a;
    axis->n = a->n;
    axis->nodes = a->nodes;
    axis->clamp_lo = a->clamp_lo;
    axis->clamp_hi = a->clamp_hi;
    axis->rel_axis = a->rel_axis;
    axis->rel_n = a->rel_n;
    axis->rel_x = a->rel_x;
    axis->rel_y = a->rel_y;
    axis->interp = a->interp;
    return CTD_OK;
}

/* ---- metadata --------------------------------------------------------------- */

static size_t meta_find(const ctd_table *t, const char *key, int *found)
{
    size_t lo = 0, hi = t->nmeta;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        int cmp = strcmp(t->meta[mid].key, key);
        if (cmp == 0) {
            *found = 1;
            return mid;
        }
        if (cmp < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    *found = 0;
    return lo;
}

int ctd_table_meta_set(ctd_table *t, const char *key, const char *value)
{
    size_t pos, klen, vlen;
    int found;
    char *v;
    if (t == NULL || key == NULL || value == NULL)
        return CTD_E_INVAL;
    klen = strlen(key);
    vlen = strlen(value);
    if (!ctd__name_ok(key, klen) || vlen > CTD__MAX_VALUE || !ctd__utf8_ok(value, vlen))
        return CTD_E_INVAL;
    pos = meta_find(t, key, &found);
    v = dup_n(value, vlen);
    if (v == NULL)
        return CTD_E_NOMEM;
    if (found) {
        free(t->meta[pos].value);
        t->meta[pos].value = v;
        return CTD_OK;
    }
    if (t->nmeta >= CTD__MAX_META) {
        free(v);
        return CTD_E_LIMIT;
    }
    if (t->nmeta == t->meta_cap) {
        size_t cap = t->meta_cap ? 2 * t->meta_cap : 16;
        ctd__meta *m = realloc(t->meta, cap * sizeof *m);
        if (m == NULL) {
            free(v);
            return CTD_E_NOMEM;
        }
        t->meta = m;
        t->meta_cap = cap;
    }
    {
        char *k = dup_n(key, klen);
        if (k == NULL) {
            free(v);
            return CTD_E_NOMEM;
        }
        memmove(&t->meta[pos + 1], &t->meta[pos], (t->nmeta - pos) * sizeof *t->meta);
        t->meta[pos].key = k;
        t->meta[pos].value = v;
        t->nmeta++;
    }
    return CTD_OK;
}

const char *ctd_table_meta_get(const ctd_table *t, const char *key)
{
    int found;
    size_t pos;
    if (t == NULL || key == NULL)
        return NULL;
    pos = meta_find(t, key, &found);
    return found ? t->meta[pos].value : NULL;
}

size_t ctd_table_meta_count(const ctd_table *t)
{
    return t ? t->nmeta : 0;
}

int ctd_table_meta_at(const ctd_table *t, size_t i, const char **key, const char **value)
{
    if (t == NULL || i >= t->nmeta)
        return CTD_E_INVAL;
    if (key)
        *key = t->meta[i].key;
    if (value)
        *value = t->meta[i].value;
    return CTD_OK;
}

/* ---- lookup --------------------------------------------------------------------- */

/* A bucket count of at least nb for the cubic one-step search (src/runtime/cubic.c,
 * cell_at) under which every interior node lies at least 1e-6 of a bucket
 * from the bucket edges, its position g = (w_j - w_0) nb / span computed as
 * the lookup computes it.  The rounding of g is below 1e-9 of a bucket
 * (2^20 buckets at most, relative error 2^-51), so then the bucket of any w
 * holds w's cell or its predecessor, exactly, and the lookup need not check
 * the cell against the nodes (cell_exact).  0 when none of nb .. nb + 255
 * does (the check stays). */
static size_t cell_exact_count(const ctd__axis_impl *a, size_t nb)
{
    size_t k, j, n = a->n;
    double w0 = a->wnodes[0], span = a->wnodes[n - 1] - w0;
    for (k = 0; k < 256 && nb + k <= ((size_t)1 << 20); k++) {
        double inv_bw = (double)(nb + k) / span;
        for (j = 1; j + 1 < n; j++) {
            double g = (a->wnodes[j] - w0) * inv_bw, f = g - floor(g);
            if (f < 1e-6 || f > 1.0 - 1e-6)
                break;
        }
        if (j + 1 >= n)
            return nb + k;
    }
    return 0;
}


/* Are x[0..n-1] equally spaced in the warp (warp, a)?  Then *u0 is the
 * first warped knot and *inv the inverse spacing.  Only an index hint: the
 * lookup checks the interval against the knots themselves. */
static int uniform_in(const double *x, size_t n, int warp, double a, double *u0, double *inv)
{
    double w0, w1, du, dev = 0.0;
    size_t i;
    if (n < 2)
        return 0;
    for (i = 0; i < n; i++)
        if (!isfinite(x[i]) || !warp_arg_ok(warp, a, x[i]))
            return 0;
    w0 = ctd__warp(warp, a, x[0]);
    w1 = ctd__warp(warp, a, x[n - 1]);
    if (!isfinite(w0) || !isfinite(w1) || !(w1 > w0))
        return 0;
    du = (w1 - w0) / (double)(n - 1);
    for (i = 0; i < n; i++) {
        double e = fabs(ctd__warp(warp, a, x[i]) - (w0 + du * (double)i));
        if (e > dev)
            dev = e;
    }
    if (!(dev <= 1e-9 * du))
        return 0;
    *u0 = w0;
    *inv = 1.0 / du;
    return 1;
}

/* Every axis uniform in w with >= 2 nodes (and, with absolute, none
 * relative): the layouts of the LIN_U and LIN_UABS kernels. */
static int all_uniform(const ctd_table *t, int absolute)
{
    int d;
    for (d = 0; d < t->rank; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        if (a->n < 2 || !a->uniform || (absolute && a->rel_n != 0))
            return 0;
    }
    return 1;
}

/* Lookup accelerators that depend only on the axes and channels: slopes and
 * a direct interval index for relative knots, and the typed-lookup kind. */
static int prepare_lookup(ctd_table *t)
{
    static const int try_warp[3] = {CTD_WARP_LINEAR, CTD_WARP_RECIPROCAL, CTD_WARP_LOG};
    int d, k;
    for (d = 0; d < t->rank; d++) {
        ctd__axis_impl *a = &t->axes[d];
        const ctd__axis_impl *r;
        size_t j, n = a->rel_n;
        if (n < 2)
            continue;
        r = &t->axes[a->rel_axis];
        a->rel_slope = malloc((n - 1) * sizeof(double));
        if (a->rel_slope == NULL)
            return CTD_E_NOMEM;
        for (j = 0; j + 1 < n; j++)
            a->rel_slope[j] = (a->rel_y[j + 1] - a->rel_y[j]) / (a->rel_x[j + 1] - a->rel_x[j]);
        if (uniform_in(a->rel_x, n, r->warp, r->warp_a, &a->rel_u0, &a->rel_inv_du)) {
            a->rel_uniform = 1;
            a->rel_warp = r->warp;
            a->rel_warp_a = r->warp_a;
            a->rel_share = a->rel_axis < d && r->n >= 2 && a->rel_x[0] == r->clamp_lo &&
                           a->rel_x[n - 1] == r->clamp_hi;
            a->rel_wkind = ctd__warp_kind_of(a->rel_warp, a->rel_warp_a);
            continue;
        }
        for (k = 0; k < 3; k++)
            if (uniform_in(a->rel_x, n, try_warp[k], 0.0, &a->rel_u0, &a->rel_inv_du)) {
                a->rel_uniform = 1;
                a->rel_warp = try_warp[k];
                a->rel_warp_a = 0.0;
                a->rel_wkind = ctd__warp_kind_of(a->rel_warp, 0.0);
                break;
            }
    }
    for (d = 0; d < t->rank; d++) {
        /* Reciprocal Lagrange denominators of cubic non-uniform axes,
         * multiplied in the order axis.h multiplies the numerators
         * (k ascending), so that at a node its weight is 1 to rounding and
         * the others are exactly 0.  A multiplication where a division
         * was: 12 fewer divisions in a rank-3 cubic lookup. */
        ctd__axis_impl *a = &t->axes[d];
        size_t j;
        if (a->interp != 3 || a->uniform || a->n < 4)
            continue;
        a->lag_rden = malloc(8 * (a->n - 3) * sizeof(double));
        if (a->lag_rden == NULL)
            return CTD_E_NOMEM;
        for (j = 0; j + 3 < a->n; j++) {
            const double *w = a->wnodes + j;
            int m, q;
            for (m = 0; m < 4; m++) {
                double den = 1.0;
                for (q = 0; q < 4; q++)
                    if (q != m)
                        den *= w[m] - w[q];
                a->lag_rden[8 * j + (size_t)m] = w[m];
                a->lag_rden[8 * j + 4 + (size_t)m] = 1.0 / den;
            }
        }
    }
    for (d = 0; d < t->rank; d++) {
        /* Cell buckets of non-uniform axes with finite warped ends. */
        ctd__axis_impl *a = &t->axes[d];
        size_t n = a->n, nb, b, i = 0;
        double w0, span, minw;
        if (a->uniform || n < 3)
            continue;
        w0 = a->wnodes[0];
        span = a->wnodes[n - 1] - w0;
        if (!isfinite(span) || !(span > 0.0))
            continue;
        /* At least 4 buckets a cell on average, and enough that none is
         * wider than the narrowest cell (cell_fine), up to 2^20. */
        minw = span;
        {
            double want;
            for (b = 0; b + 1 < n; b++)
                if (a->wnodes[b + 1] - a->wnodes[b] < minw)
                    minw = a->wnodes[b + 1] - a->wnodes[b];
            want = minw > 0.0 ? ceil(span / minw * 1.001) + 1.0 : HUGE_VAL;
            nb = 4 * n;
            if (want > (double)nb)
                nb = want < (double)((size_t)1 << 20) ? (size_t)want : (size_t)1 << 20;
            if (nb > ((size_t)1 << 20))
                nb = (size_t)1 << 20;
        }
        a->cell_fine = span / (double)nb <= minw;
        if (a->interp == 3 && n >= 4 && a->cell_fine) {
            /* The cubic lookup's one-step search in w (src/runtime/cubic.c) is
             * exact by construction with a bucket count that keeps every
             * node away from the bucket edges (cell_exact); a finer count
             * keeps cell_fine. */
            size_t nb2 = cell_exact_count(a, nb);
            if (nb2 != 0)
                nb = nb2;
            a->cell_exact = nb2 != 0;
        }
        a->cell_bucket = malloc(nb * sizeof *a->cell_bucket);
        if (a->cell_bucket == NULL)
            return CTD_E_NOMEM;
        a->cell_nb = nb;
        a->cell_inv_bw = (double)nb / span;
        a->cell_bmax = (double)(nb - 1);
        for (b = 0; b < nb; b++) {
            double wb = w0 + span * (double)b / (double)nb;
            while (i + 2 < n && a->wnodes[i + 1] <= wb)
                i++;
            a->cell_bucket[b] = (uint32_t)i;
        }
        if (a->interp == 3 && n >= 4 && a->cell_fine) {
            /* In bucket b the cell is cell_bucket[b], or the next one from
             * w >= cell_next[b], the one node inside the bucket (+inf when
             * there is none, or it is the last node). */
            a->cell_next = malloc(nb * sizeof *a->cell_next);
            if (a->cell_next == NULL)
                return CTD_E_NOMEM;
            for (b = 0; b < nb; b++) {
                size_t j = a->cell_bucket[b] + 1;
                double we = w0 + span * (double)(b + 1) / (double)nb;
                a->cell_next[b] = j <= n - 2 && a->wnodes[j] < we ? a->wnodes[j] : HUGE_VAL;
            }
        }
    }
    t->kind = CTD__KIND_NONE;
    t->kch[0] = t->kch[1] = t->kch[2] = -1;
    if (strcmp(t->id, "g1") == 0 && t->rank == 2) {
        t->kind = CTD__KIND_G1;
        t->kch[0] = ctd_table_channel_index(t, "g1");
    } else if (strcmp(t->id, "renorm") == 0 && t->rank == 3) {
        t->kind = CTD__KIND_RENORM;
        t->kch[0] = t->nch == 1 ? 0 : ctd_table_channel_index(t, "sigma_rel2");
    } else if (strcmp(t->id, "conv") == 0 && t->rank == 4) {
        t->kind = CTD__KIND_CONV;
        t->kch[0] = ctd_table_channel_index(t, "scale");
        t->kch[1] = ctd_table_channel_index(t, "uprime");
        t->kch[2] = ctd_table_channel_index(t, "resid");
    }
    /* The kernel, by layout only: a table under any id with renorm's
     * layout runs renorm's kernel. */
    if (t->any_cubic) {
        t->kern = t->rank == 3 ? CTD__KERN_CUBIC3 : CTD__KERN_CUBIC;
        for (d = 0; d < t->rank; d++)
            if (!t->axes[d].cubic || t->axes[d].rel_n > 0)
                t->kern = CTD__KERN_CUBIC;
    } else if (all_uniform(t, 1)) {
        t->kern = CTD__KERN_LIN_UABS;
    } else if (all_uniform(t, 0)) {
        t->kern = CTD__KERN_LIN_U;
    } else {
        t->kern = CTD__KERN_LIN;
    }
    t->urel = t->kern == CTD__KERN_LIN_U && t->rank == 2 && t->axes[0].rel_n == 0 &&
              t->axes[1].rel_n > 0 && t->axes[1].rel_axis == 0;
    t->wsig = 0;
    for (d = 0; d < t->rank; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        t->wsig |= a->wkind << (4 * d);
        if (a->rel_n > 0 && a->rel_uniform)
            t->wsig |= a->rel_wkind << (16 + 4 * d);
    }
    ctd__typed_prepare(t);
    return CTD_OK;
}

static int typed_instance(const ctd_table *t);

void ctd__typed_prepare(ctd_table *t)
{
    int k;
    t->typed = -1; /* (never a kind, CTD__KIND_NONE included) */
    t->tnk = 0;
    if (t->kind != CTD__KIND_NONE && t->kch[0] >= 0 &&
        (t->kind != CTD__KIND_CONV || t->kch[1] >= 0)) {
        int nk = t->kind != CTD__KIND_CONV ? 1 : t->kch[2] >= 0 ? 3 : 2;
        t->typed = t->kind;
        t->tnk = nk;
        for (k = 0; k < nk; k++)
            if (t->kch[k] != t->kch[0] + k || t->enc[t->kch[k]] != CTD_ENC_IDENTITY)
                t->tnk = 0;
    }
    t->tkern = typed_instance(t);
}

/* eval_lin's arrays (fractions, coordinates) are not zeroed: an element
 * is read only after it is set (s[d] for d < rank; xc, wv at a relative
 * axis's reference, located first), which GCC cannot always prove. */
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

/* lerp, exact at s = 0 and s = 1 */
#define CTD__L(x, y, s) ((1.0 - (s)) * (x) + (s) * (y))

/* The multilinear value from the 2^rank corner values of a cell, written
 * out per rank: along the last axis first (corner bit rank-1), then the
 * one before, ...  The cell's first corner is value b of v (held as float
 * when f32), coff[k] the offset of corner k. */
#define VB(o) (f32 ? (double)fb[o] : db[o])
static CTD__INLINE double reduce(const void *v, size_t b, const size_t *coff, const double *s,
                                 const int rank, const int f32)
{
    /* the cell's first corner as a pointer of the element type, so that
     * each corner is one load at its offset (and, for float, one exact
     * widening) */
    const float *fb = (const float *)v + b;
    const double *db = (const double *)v + b;
    if (rank == 1)
        return CTD__L(VB(0), VB(coff[1]), s[0]);
    if (rank == 2) {
        double a0 = CTD__L(VB(0), VB(coff[2]), s[1]);
        double a1 = CTD__L(VB(coff[1]), VB(coff[3]), s[1]);
        return CTD__L(a0, a1, s[0]);
    }
    if (rank == 3) {
        double a0 = CTD__L(VB(0), VB(coff[4]), s[2]);
        double a1 = CTD__L(VB(coff[1]), VB(coff[5]), s[2]);
        double a2 = CTD__L(VB(coff[2]), VB(coff[6]), s[2]);
        double a3 = CTD__L(VB(coff[3]), VB(coff[7]), s[2]);
        double b0 = CTD__L(a0, a2, s[1]), b1 = CTD__L(a1, a3, s[1]);
        return CTD__L(b0, b1, s[0]);
    }
    {
        double a0 = CTD__L(VB(0), VB(coff[8]), s[3]);
        double a1 = CTD__L(VB(coff[1]), VB(coff[9]), s[3]);
        double a2 = CTD__L(VB(coff[2]), VB(coff[10]), s[3]);
        double a3 = CTD__L(VB(coff[3]), VB(coff[11]), s[3]);
        double a4 = CTD__L(VB(coff[4]), VB(coff[12]), s[3]);
        double a5 = CTD__L(VB(coff[5]), VB(coff[13]), s[3]);
        double a6 = CTD__L(VB(coff[6]), VB(coff[14]), s[3]);
        double a7 = CTD__L(VB(coff[7]), VB(coff[15]), s[3]);
        double b0 = CTD__L(a0, a4, s[2]), b1 = CTD__L(a1, a5, s[2]);
        double b2 = CTD__L(a2, a6, s[2]), b3 = CTD__L(a3, a7, s[2]);
        return CTD__L(CTD__L(b0, b2, s[1]), CTD__L(b1, b3, s[1]), s[0]);
    }
}

/* Rank 5: along the last axis first (corner bit 4), then as at rank 4. */
static double reduce5(const void *v, size_t b, const size_t *coff, const double *s,
                      const int f32)
{
    const float *fb = (const float *)v + b;
    const double *db = (const double *)v + b;
    double a[16], c[8];
    int k;
    for (k = 0; k < 16; k++)
        a[k] = CTD__L(VB(coff[k]), VB(coff[k + 16]), s[4]); /* coff[0] = 0 */
    for (k = 0; k < 8; k++)
        c[k] = CTD__L(a[k], a[k + 8], s[3]);
    for (k = 0; k < 4; k++)
        a[k] = CTD__L(c[k], c[k + 4], s[2]);
    return CTD__L(CTD__L(a[0], a[2], s[1]), CTD__L(a[1], a[3], s[1]), s[0]);
}
#undef VB

/* How much of the layout a LIN kernel instance knows (a constant): LAY_ANY
 * nothing; LAY_U every axis uniform with >= 2 nodes; LAY_UABS that and
 * none relative; LAY_UREL that of LAY_U at rank 2 with axis 0 absolute and
 * axis 1 relative to axis 0 (urel: g1's layout), so that the reference
 * axis is a constant (prepare_lookup picks the instance from the table's
 * kern and urel). */
enum { LAY_ANY, LAY_U, LAY_UABS, LAY_UREL };

/* The axes' warp kinds an instance knows (a constant, wsig's packing:
 * CTD__W_* of axis d at bit 4 d, of its uniform relative knots at bit
 * 16 + 4 d), or WK_DYN: each axis's wkind and rel_wkind, read at run time.
 * The instances with constant kinds are those of ctd's presets: g1
 * (default, compact: rational p and t, t's knots uniform in 1/p) and
 * conv. */
#define WK_DYN (-1)
#define WK2(a, b) ((a) | (b) << 4)
#define WK4(a, b, c, d) (WK2(a, b) | WK2(c, d) << 8)
#define WK_G1 (WK2(CTD__W_RATIONAL, CTD__W_RATIONAL) | WK2(0, CTD__W_RECIPROCAL) << 16)
#define WK_CONV WK4(CTD__W_LINEAR, CTD__W_LOG, CTD__W_LINEAR, CTD__W_LOG)

/* Locates coordinate d: the clamp flag, the cell offset and fraction.
 * Returns 0, or -1 for a NaN coordinate. */
static CTD__INLINE int axis_cell(const ctd_table *t, const int d, const double *coords,
                                 double *xc, double *wv, size_t *base, double *s,
                                 unsigned *flags, const int lay, const int wk)
{
    const ctd__axis_impl *a = &t->axes[d];
    double x = coords[d];
    size_t i;
    /* relative (a constant on LAY_UABS and LAY_UREL), and to which axis */
    const int rel = lay == LAY_UABS ? 0 : lay == LAY_UREL ? d == 1 : a->rel_n > 0;
    if (rel) {
        const int ra = lay == LAY_UREL ? 0 : a->rel_axis;
        double f;
        if (a->rel_share) {
            /* The reference axis, already located, spans the knots:
             * its clamped coordinate and warp give the interval. */
            double y = xc[ra];
            f = !(y > a->rel_x[0])             ? a->rel_y[0]
                : y >= a->rel_x[a->rel_n - 1] ? a->rel_y[a->rel_n - 1]
                                               : ctd__rel_on_interval(a, y, wv[ra]);
        } else {
            double y = coords[ra];
            if (isnan(y))
                f = a->rel_y[0];
            else if (!(y > a->rel_x[0]))
                f = a->rel_y[0];
            else if (y >= a->rel_x[a->rel_n - 1])
                f = a->rel_y[a->rel_n - 1];
            else if (a->rel_uniform)
                f = ctd__rel_on_interval(
                    a, y,
                    ctd__warp_k(a->rel_warp, a->rel_warp_a, y,
                                wk == WK_DYN ? a->rel_wkind : (wk >> (16 + 4 * d)) & 15));
            else
                f = ctd__rel_factor(a, y);
        }
        x /= f;
    }
    /* One comparison in the common case; NaN fails it too. */
    if (!(x >= a->clamp_lo)) {
        if (isnan(coords[d]))
            return -1;
        /* below the range, or inf/inf from a relative axis */
        x = isnan(x) ? a->clamp_hi : a->clamp_lo;
        *flags |= 1u << d;
    } else if (x > a->clamp_hi) {
        x = a->clamp_hi;
        *flags |= 1u << d;
    }
    xc[d] = x;
    if (lay == LAY_ANY)
        ctd__locate(a, x, &i, &s[d], &wv[d]);
    else
        i = ctd__uniform_cell(
            a, wv[d] = ctd__axis_warp_k(a, x, wk == WK_DYN ? a->wkind : (wk >> (4 * d)) & 15),
            &s[d]);
    *base += i * t->stride[d];
    return 0;
}

/* The multilinear lookup of channels ch[0..nk-1] (all channels when ch is
 * NULL; ch[c] < 0 reads 0; plain: channels ch[0] + c, unencoded, the
 * table's tnk): the one source of every LIN kernel, one instance per rank,
 * layout (lay), warp kinds (wk), channels (plain) and element type (f32),
 * so that the loops over axes and corners unroll and what the layout
 * settles costs nothing.  Every instance does the same arithmetic in the
 * same order, so they agree bit for bit (tests/test_table.c). */
static CTD__INLINE int eval_lin(const ctd_table *t, const double *coords, double *out,
                                unsigned *clamped, const int rank, const int *ch, int nk,
                                const int plain, const int f32, const int lay, const int wk)
{
    /* Not zeroed: axis_cell sets s[d], xc[d] and wv[d] for each d < rank,
     * and reads xc, wv only at a reference axis, located before. */
    double s[CTD_MAX_RANK], xc[CTD_MAX_RANK], wv[CTD_MAX_RANK];
    size_t base = 0;
    unsigned flags = 0;
    int c, bad;
    const int k0 = plain ? ch[0] : 0;

    bad = axis_cell(t, 0, coords, xc, wv, &base, s, &flags, lay, wk);
    if (rank > 1)
        bad |= axis_cell(t, 1, coords, xc, wv, &base, s, &flags, lay, wk);
    if (rank > 2)
        bad |= axis_cell(t, 2, coords, xc, wv, &base, s, &flags, lay, wk);
    if (rank > 3)
        bad |= axis_cell(t, 3, coords, xc, wv, &base, s, &flags, lay, wk);
    if (rank > 4)
        bad |= axis_cell(t, 4, coords, xc, wv, &base, s, &flags, lay, wk);
    if (bad) {
        for (c = 0; c < nk; c++)
            out[c] = 0.0;
        if (clamped)
            *clamped = CTD_CLAMP_INVALID;
        return CTD_E_INVAL;
    }
    for (c = 0; c < nk; c++) {
        int k = plain ? k0 + c : ch != NULL ? ch[c] : c;
        double r;
        if (!plain && k < 0) {
            out[c] = 0.0;
            continue;
        }
        r = rank == 5 ? reduce5(t->values, base + (size_t)k, t->coff, s, f32)
                      : reduce(t->values, base + (size_t)k, t->coff, s, rank, f32);
        if (!plain && t->enc[k] != CTD_ENC_IDENTITY)
            r = ctd__decode(t->enc[k], r);
        out[c] = isfinite(r) ? r : 0.0;
    }
    if (clamped)
        *clamped = flags;
    return CTD_OK;
}

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

/* The LIN instance of the table's kernel at rank RANK: by kern, urel and
 * the warp kinds (wsig) of the instances that have them constant. */
#define LIN_KERN(RANK, CH, NK, PLAIN, F32)                                                \
    switch (t->kern) {                                                                    \
    case CTD__KERN_LIN_UABS:                                                              \
        if ((RANK) == 4 && t->wsig == WK_CONV)                                            \
            return eval_lin(t, coords, out, clamped, RANK, CH, NK, PLAIN, F32, LAY_UABS,  \
                            WK_CONV);                                                     \
        return eval_lin(t, coords, out, clamped, RANK, CH, NK, PLAIN, F32, LAY_UABS,      \
                        WK_DYN);                                                          \
    case CTD__KERN_LIN_U:                                                                 \
        if ((RANK) == 2 && t->urel) {                                                     \
            if (t->wsig == WK_G1)                                                         \
                return eval_lin(t, coords, out, clamped, RANK, CH, NK, PLAIN, F32,        \
                                LAY_UREL, WK_G1);                                         \
            return eval_lin(t, coords, out, clamped, RANK, CH, NK, PLAIN, F32, LAY_UREL,  \
                            WK_DYN);                                                      \
        }                                                                                 \
        return eval_lin(t, coords, out, clamped, RANK, CH, NK, PLAIN, F32, LAY_U, WK_DYN); \
    default:                                                                              \
        return eval_lin(t, coords, out, clamped, RANK, CH, NK, PLAIN, F32, LAY_ANY,       \
                        WK_DYN);                                                          \
    }

/* Every channel of one point through the table's kernel. */
static CTD__INLINE int eval_one(const ctd_table *t, const double *coords, double *out,
                                unsigned *clamped, const int f32)
{
    if (t->kern == CTD__KERN_CUBIC3)
        return ctd__eval_cubic3(t, coords, out, clamped, NULL, t->nch);
    if (t->kern == CTD__KERN_CUBIC)
        return ctd__eval_cubic(t, coords, out, clamped);
    switch (t->rank) {
    case 1:
        /* (rank 1 has no relative axis: LIN_U is LIN_UABS) */
        if (t->kern == CTD__KERN_LIN_UABS)
            return eval_lin(t, coords, out, clamped, 1, NULL, t->nch, 0, f32, LAY_UABS,
                            WK_DYN);
        return eval_lin(t, coords, out, clamped, 1, NULL, t->nch, 0, f32, LAY_ANY, WK_DYN);
    case 2: LIN_KERN(2, NULL, t->nch, 0, f32)
    case 3: LIN_KERN(3, NULL, t->nch, 0, f32)
    case 4: LIN_KERN(4, NULL, t->nch, 0, f32)
    default:
        return eval_lin(t, coords, out, clamped, 5, NULL, t->nch, 0, f32, LAY_ANY, WK_DYN);
    }
}

int ctd_table_eval(const ctd_table *t, const double *coords, double *out,
                   unsigned *clamped)
{
    if (t == NULL || coords == NULL || out == NULL)
        return CTD_E_INVAL;
    return t->vf32 ? eval_one(t, coords, out, clamped, 1) : eval_one(t, coords, out, clamped, 0);
}

/* Points k = 0..n-1 at coords + k rank, or (cols) coordinate d of point k
 * at cols[d][k]. */
static CTD__INLINE int eval_many(const ctd_table *t, size_t n, const double *coords,
                                 const double *const *cols, double *out, unsigned *clamped,
                                 const int f32)
{
    size_t k;
    int d, rank = t->rank, status = CTD_OK;
    for (k = 0; k < n; k++) {
        double x[CTD_MAX_RANK];
        const double *xk = coords + k * (size_t)rank;
        unsigned f;
        if (cols != NULL) {
            for (d = 0; d < rank; d++)
                x[d] = cols[d][k];
            xk = x;
        }
        if (eval_one(t, xk, out + k * (size_t)t->nch, &f, f32) != CTD_OK)
            status = CTD_E_INVAL;
        if (clamped)
            clamped[k] = f;
    }
    return status;
}

int ctd_table_eval_batch(const ctd_table *t, size_t n, const double *coords,
                         double *out, unsigned *clamped)
{
    size_t k;
    int status = CTD_OK;
    if (t == NULL || (n > 0 && (coords == NULL || out == NULL)))
        return CTD_E_INVAL;
    if (t->kern == CTD__KERN_CUBIC3) {
        for (k = 0; k < n; k += CTD__CUBIC3_BLOCK) {
            int m = n - k < CTD__CUBIC3_BLOCK ? (int)(n - k) : CTD__CUBIC3_BLOCK;
            if (ctd__eval_cubic3_block(t, m, coords + 3 * k, out + k * (size_t)t->nch,
                                       (size_t)t->nch, clamped ? clamped + k : NULL) != CTD_OK)
                status = CTD_E_INVAL;
        }
        return status;
    }
    return t->vf32 ? eval_many(t, n, coords, NULL, out, clamped, 1)
                   : eval_many(t, n, coords, NULL, out, clamped, 0);
}

int ctd_table_eval_columns(const ctd_table *t, size_t n, const double *const *cols,
                           double *out, unsigned *clamped)
{
    size_t k;
    int d, rank, status = CTD_OK;
    if (t == NULL || (n > 0 && (cols == NULL || out == NULL)))
        return CTD_E_INVAL;
    rank = t->rank;
    for (d = 0; d < rank && n > 0; d++)
        if (cols[d] == NULL)
            return CTD_E_INVAL;
    if (t->kern == CTD__KERN_CUBIC3) {
        for (k = 0; k < n; k += CTD__CUBIC3_BLOCK) {
            int m = n - k < CTD__CUBIC3_BLOCK ? (int)(n - k) : CTD__CUBIC3_BLOCK;
            const double *x[3];
            for (d = 0; d < 3; d++)
                x[d] = cols[d] + k;
            if (ctd__eval_cubic3_cols(t, m, x, out + k * (size_t)t->nch, (size_t)t->nch,
                                      clamped ? clamped + k : NULL) != CTD_OK)
                status = CTD_E_INVAL;
        }
        return status;
    }
    return t->vf32 ? eval_many(t, n, NULL, cols, out, clamped, 1)
                   : eval_many(t, n, NULL, cols, out, clamped, 0);
}

/* The typed lookup of a table of its kind (t->typed) with a LIN kernel:
 * the table's kernel for the kind's channels (the kinds fix the rank: one
 * instance each, and one for the channels of tnk). */
static CTD__INLINE int typed_kern(const ctd_table *t, int kind, const double *coords,
                                  double *out, unsigned *clamped, const int f32)
{
    if (kind == CTD__KIND_G1) {
        if (t->tnk)
            LIN_KERN(2, t->kch, 1, 1, f32)
        LIN_KERN(2, t->kch, 1, 0, f32)
    }
    if (kind == CTD__KIND_RENORM) {
        if (t->tnk)
            LIN_KERN(3, t->kch, 1, 1, f32)
        LIN_KERN(3, t->kch, 1, 0, f32)
    }
    if (t->tnk == 3)
        LIN_KERN(4, t->kch, 3, 1, f32)
    if (t->tnk == 2) {
        /* conv without resid: two adjacent channels, resid reads 0 */
        int rc;
        out[2] = 0.0;
        switch (t->kern) {
        case CTD__KERN_LIN_UABS:
            rc = t->wsig == WK_CONV
                     ? eval_lin(t, coords, out, clamped, 4, t->kch, 2, 1, f32, LAY_UABS, WK_CONV)
                     : eval_lin(t, coords, out, clamped, 4, t->kch, 2, 1, f32, LAY_UABS, WK_DYN);
            break;
        case CTD__KERN_LIN_U:
            rc = eval_lin(t, coords, out, clamped, 4, t->kch, 2, 1, f32, LAY_U, WK_DYN);
            break;
        default:
            rc = eval_lin(t, coords, out, clamped, 4, t->kch, 2, 1, f32, LAY_ANY, WK_DYN);
        }
        return rc;
    }
    LIN_KERN(4, t->kch, 3, 0, f32)
}

/* The typed lookups no LIN kernel covers: a table not of the kind, or
 * without its channels (the error), and the cubic kernels.  Kept out of
 * line, so that the common path stays straight. */
static CTD__NOINLINE int typed_other(const ctd_table *t, int kind, const double *coords,
                                     double *out, unsigned *clamped)
{
    int k, nk = kind == CTD__KIND_CONV ? 3 : 1;
    if (t == NULL || t->typed != kind) {
        for (k = 0; k < nk; k++)
            out[k] = 0.0;
        if (clamped)
            *clamped = 0;
        return t == NULL || t->kind != kind ? CTD_E_INVAL : CTD_E_NOTFOUND;
    }
    if (t->kern == CTD__KERN_CUBIC3)
        return ctd__eval_cubic3(t, coords, out, clamped, t->kch, nk);
    {
        double v[CTD_MAX_CHANNELS];
        int rc = ctd__eval_cubic(t, coords, v, clamped);
        for (k = 0; k < nk; k++)
            out[k] = rc == CTD_OK && t->kch[k] >= 0 ? v[t->kch[k]] : 0.0;
        return rc;
    }
}

/* The typed instance of a table (tkern), chosen with typed and tnk so that
 * the common typed lookups take one switch to their instance: TI_G1 for
 * g1's layout and warps (LIN_U, urel, WK_G1) with its channel unencoded;
 * TI_CONV for conv's (LIN_UABS, WK_CONV) with its three channels adjacent
 * and unencoded; TI_NONE otherwise (typed_kern chooses). */
enum { TI_NONE = 0, TI_G1, TI_CONV };

static int typed_instance(const ctd_table *t)
{
    if (t->typed == CTD__KIND_G1 && t->tnk == 1 && t->kern == CTD__KERN_LIN_U && t->urel &&
        t->wsig == WK_G1)
        return TI_G1;
    if (t->typed == CTD__KIND_CONV && t->tnk == 3 && t->kern == CTD__KERN_LIN_UABS &&
        t->wsig == WK_CONV)
        return TI_CONV;
    return TI_NONE;
}

int ctd__typed_eval(const ctd_table *t, int kind, const double *coords, double *out,
                    unsigned *clamped)
{
    /* typed: the kind and its channels, checked when the table was made */
    if (CTD__LIKELY(t != NULL && t->typed == kind)) {
        switch (2 * t->tkern + (t->vf32 != 0)) {
        case 2 * TI_G1 + 1:
            return eval_lin(t, coords, out, clamped, 2, t->kch, 1, 1, 1, LAY_UREL, WK_G1);
        case 2 * TI_G1:
            return eval_lin(t, coords, out, clamped, 2, t->kch, 1, 1, 0, LAY_UREL, WK_G1);
        case 2 * TI_CONV + 1:
            return eval_lin(t, coords, out, clamped, 4, t->kch, 3, 1, 1, LAY_UABS, WK_CONV);
        case 2 * TI_CONV:
            return eval_lin(t, coords, out, clamped, 4, t->kch, 3, 1, 0, LAY_UABS, WK_CONV);
        default:
            if (t->kern < CTD__KERN_CUBIC)
                return t->vf32 ? typed_kern(t, kind, coords, out, clamped, 1)
                               : typed_kern(t, kind, coords, out, clamped, 0);
        }
    }
    return typed_other(t, kind, coords, out, clamped);
}
