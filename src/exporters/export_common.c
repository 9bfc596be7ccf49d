/*
 * export_common.c - what every exporter (and ctdgen's --info) needs from a
 * table beyond the public API: decoded channel values, absolute node
 * coordinates of relative axes, names of warps and encodings, number
 * formatting that never prints "nan", and the temporary name of an atomic
 * write.  Uses only the public API of ctd.h.
 */
#include "exporters/export.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

double ctdexp_decode(int encoding, double v)
{
    switch (encoding) {
    case CTD_ENC_LOG1M: return -expm1(-v);
    case CTD_ENC_LOG: return exp(v);
    default: return v;
    }
}

const char *ctdexp_encoding_name(int encoding)
{
    switch (encoding) {
    case CTD_ENC_IDENTITY: return "identity";
    case CTD_ENC_LOG1M: return "log1m";
    case CTD_ENC_LOG: return "log";
    default: return "unknown";
    }
}

double *ctdexp_channel_values(const ctd_table *t)
{
    size_t n = ctd_table_value_count(t), k;
    int nch = ctd_table_nchannels(t), c;
    double *x = malloc((n ? n : 1) * sizeof *x);
    if (x == NULL)
        return NULL;
    if (ctd_table_values_copy(t, 0, n, x) != CTD_OK) { /* the stored values, as double */
        free(x);
        return NULL;
    }
    for (k = 0; k < n; k++) {
        c = (int)(k % (size_t)nch);
        x[k] = ctdexp_decode(ctd_table_encoding(t, c), x[k]);
    }
    return x;
}

static double rel_factor(const ctd_axis *a, double x)
{
    size_t j;
    if (a->rel_n == 0)
        return 1.0;
    if (!(x > a->rel_x[0]))
        return a->rel_y[0];
    if (!(x < a->rel_x[a->rel_n - 1]))
        return a->rel_y[a->rel_n - 1];
    for (j = 0; j + 1 < a->rel_n && a->rel_x[j + 1] < x; j++)
        ;
    return a->rel_y[j] +
           (a->rel_y[j + 1] - a->rel_y[j]) * (x - a->rel_x[j]) / (a->rel_x[j + 1] - a->rel_x[j]);
}

void ctdexp_node_coords(const ctd_table *t, const size_t *idx, double *coords)
{
    int d, rank = ctd_table_rank(t);
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    for (d = 0; d < rank; d++) {
        ctd_table_axis(t, d, &ax[d]);
        coords[d] = ax[d].nodes[idx[d]];
    }
    for (d = 0; d < rank; d++)
        if (ax[d].rel_n > 0 && ax[d].rel_axis >= 0 && ax[d].rel_axis < rank)
            coords[d] *= rel_factor(&ax[d], ax[ax[d].rel_axis].nodes[idx[ax[d].rel_axis]]);
}

/* Indexed by enum ctd_warp. */
static const char *const warp_names[] = {"linear",    "log", "reciprocal", "rational",
                                         "expinvpow", "pow", "log1psq",    "neglog"};

const char *ctdexp_warp_name(int warp)
{
    if (warp < 0 || warp >= CTDEXP_WARP_COUNT)
        return "unknown";
    return warp_names[warp];
}

void ctdexp_fmt_double(char *buf, size_t len, double x, int digits)
{
    if (isnan(x))
        snprintf(buf, len, "nan");
    else if (isinf(x))
        snprintf(buf, len, x > 0 ? "inf" : "-inf");
    else
        snprintf(buf, len, "%.*g", digits, x);
}

char *ctdexp_temp_name(const char *path)
{
    const char *slash = strrchr(path, '/');
    size_t dirlen = slash ? (size_t)(slash - path + 1) : 0;
    const char *base = path + dirlen;
    size_t n = strlen(path) + 48;
    char *t = malloc(n);
    if (t == NULL)
        return NULL;
    snprintf(t, n, "%.*s.%s.tmp.%ld", (int)dirlen, path, base, (long)getpid());
    return t;
}
