/*
 * inspect.c - `ctdgen --info FILE` and `ctdgen --compare A B`.
 *
 * --info prints everything a file says about itself: its size, every table
 * with its element type, axes (name, unit, node count, node range, warp,
 * clamp range, relative-axis knots), channels with their value ranges, and
 * all metadata in stored (bytewise key) order.
 *
 * --compare reports, per table id present in both files and per channel
 * name present in both tables, the maximum and RMS of |A - B| and the
 * absolute coordinates of the maximum.  When the grids are identical (same
 * axes, same nodes bit for bit) the values are compared node by node;
 * otherwise B is evaluated (multilinear, clamped) at every node of A and
 * the number of A nodes outside B's range is reported.
 */
#include "cli/cli.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char *dtype_name(int dt)
{
    return dt == CTD_F32 ? "f32" : dt == CTD_F64 ? "f64" : "?";
}

static int open_file(const char *path, ctd_file **out, FILE *err)
{
    ctd_file *f = ctd_file_new();
    int rc;
    *out = NULL;
    if (f == NULL) {
        fprintf(err, "ctdgen: out of memory\n");
        return 1;
    }
    rc = ctd_file_read(f, path);
    if (rc != CTD_OK) {
        const char *detail = ctd_file_detail(f);
        fprintf(err, "ctdgen: %s: %s%s%s%s\n", path, ctd_strerror(rc),
                detail[0] ? " (" : "", detail, detail[0] ? ")" : "");
        ctd_file_free(f);
        return 1;
    }
    *out = f;
    return 0;
}

static void print_axis(FILE *out, int d, const ctd_axis *a, const ctd_table *t)
{
    char lo[32], hi[32], clo[32], chi[32];
    ctdexp_fmt_double(lo, sizeof lo, a->nodes[0], 9);
    ctdexp_fmt_double(hi, sizeof hi, a->nodes[a->n - 1], 9);
    ctdexp_fmt_double(clo, sizeof clo, a->clamp_lo, 9);
    ctdexp_fmt_double(chi, sizeof chi, a->clamp_hi, 9);
    fprintf(out, "  axis %d %-10s unit %-3s n %-6lu nodes [%s, %s]  warp %s", d, a->name,
            a->unit, (unsigned long)a->n, lo, hi, ctdexp_warp_name(a->warp));
    if (a->warp != CTD_WARP_LINEAR)
        fprintf(out, ":%.9g", a->warp_a);
    fprintf(out, "  clamp [%s, %s]%s\n", clo, chi, a->interp == 3 ? "  interp cubic" : "");
    if (a->rel_n > 0) {
        ctd_axis ref = {0};
        const char *refname = "?";
        if (ctd_table_axis(t, a->rel_axis, &ref) == CTD_OK)
            refname = ref.name;
        fprintf(out,
                "         relative: stored value = absolute / f(%s), f piecewise linear "
                "through %lu knots, %s in [%.9g, %.9g], f in [%.9g .. %.9g]\n",
                refname, (unsigned long)a->rel_n, refname, a->rel_x[0],
                a->rel_x[a->rel_n - 1], a->rel_y[0], a->rel_y[a->rel_n - 1]);
    }
}

int ctdcli_info(const char *path, FILE *out, FILE *err)
{
    ctd_file *f;
    struct stat stbuf;
    size_t i;
    if (open_file(path, &f, err) != 0)
        return 1;
    if (stat(path, &stbuf) == 0)
        fprintf(out, "file %s: %lld bytes, format ctd, %lu table%s\n", path,
                (long long)stbuf.st_size, (unsigned long)ctd_file_count(f),
                ctd_file_count(f) == 1 ? "" : "s");
    for (i = 0; i < ctd_file_count(f); i++) {
        const ctd_table *t = ctd_file_at(f, i);
        int d, c, rank = ctd_table_rank(t), nch = ctd_table_nchannels(t);
        size_t k, nval = ctd_table_value_count(t), npts = nval / (size_t)nch;
        double *v = ctdexp_channel_values(t);
        size_t elem = ctd_table_dtype(t) == CTD_F32 ? 4 : 8;
        fprintf(out, "\ntable %s: rank %d, %d channel%s, %s, %lu values (%lu bytes of payload)\n",
                ctd_table_id(t), rank, nch, nch == 1 ? "" : "s", dtype_name(ctd_table_dtype(t)),
                (unsigned long)nval, (unsigned long)(nval * elem));
        for (d = 0; d < rank; d++) {
            ctd_axis a = {0};
            if (ctd_table_axis(t, d, &a) == CTD_OK)
                print_axis(out, d, &a, t);
        }
        for (c = 0; c < nch; c++) {
            double mn = HUGE_VAL, mx = -HUGE_VAL;
            for (k = 0; k < npts; k++) {
                double x = v != NULL ? v[k * (size_t)nch + (size_t)c] : 0.0;
                if (x < mn)
                    mn = x;
                if (x > mx)
                    mx = x;
            }
            fprintf(out, "  channel %d %-10s values [%.9g, %.9g]", c, ctd_table_channel(t, c),
                    mn, mx);
            if (ctd_table_encoding(t, c) != CTD_ENC_IDENTITY)
                fprintf(out, "  stored with encoding %s",
                        ctdexp_encoding_name(ctd_table_encoding(t, c)));
            fputc('\n', out);
        }
        free(v);
        fprintf(out, "  metadata (%lu entries):\n", (unsigned long)ctd_table_meta_count(t));
        for (k = 0; k < ctd_table_meta_count(t); k++) {
            const char *key, *val;
            if (ctd_table_meta_at(t, k, &key, &val) == CTD_OK)
                fprintf(out, "    %s = %s\n", key, val);
        }
    }
    ctd_file_free(f);
    return 0;
}

/* Same axes (names, counts, nodes bit for bit, relative knots). */
static int same_grid(const ctd_table *a, const ctd_table *b)
{
    int d;
    if (ctd_table_rank(a) != ctd_table_rank(b))
        return 0;
    for (d = 0; d < ctd_table_rank(a); d++) {
        ctd_axis x = {0}, y = {0};
        ctd_table_axis(a, d, &x);
        ctd_table_axis(b, d, &y);
        if (strcmp(x.name, y.name) != 0 || x.n != y.n || x.rel_n != y.rel_n ||
            memcmp(x.nodes, y.nodes, x.n * sizeof(double)) != 0)
            return 0;
        if (x.rel_n > 0 && (x.rel_axis != y.rel_axis ||
                            memcmp(x.rel_x, y.rel_x, x.rel_n * sizeof(double)) != 0 ||
                            memcmp(x.rel_y, y.rel_y, x.rel_n * sizeof(double)) != 0))
            return 0;
    }
    return 1;
}

/* Axis names agree up to relative/absolute beta ("beta" vs "beta_rel"). */
static int same_meaning(const char *x, const char *y)
{
    size_t lx = strlen(x), ly = strlen(y);
    if (strcmp(x, y) == 0)
        return 1;
    if (lx > 4 && strcmp(x + lx - 4, "_rel") == 0 && lx - 4 == ly && strncmp(x, y, ly) == 0)
        return 1;
    if (ly > 4 && strcmp(y + ly - 4, "_rel") == 0 && ly - 4 == lx && strncmp(x, y, lx) == 0)
        return 1;
    return 0;
}

static void print_where(FILE *out, const ctd_table *t, const double *x)
{
    int d;
    for (d = 0; d < ctd_table_rank(t); d++) {
        ctd_axis a = {0};
        char buf[32];
        ctd_table_axis(t, d, &a);
        ctdexp_fmt_double(buf, sizeof buf, x[d], 9);
        /* Coordinates are absolute: a relative axis is named by its meaning. */
        if (a.rel_n > 0 && strlen(a.name) > 4 &&
            strcmp(a.name + strlen(a.name) - 4, "_rel") == 0)
            fprintf(out, "%s%.*s=%s", d ? ", " : "", (int)(strlen(a.name) - 4), a.name, buf);
        else
            fprintf(out, "%s%s=%s", d ? ", " : "", a.name, buf);
    }
}

static int compare_table(const ctd_table *a, const ctd_table *b, FILE *out, FILE *err)
{
    int rank = ctd_table_rank(a), nca = ctd_table_nchannels(a), ncb = ctd_table_nchannels(b);
    int d, c, grid = same_grid(a, b);
    size_t n = ctd_table_value_count(a) / (size_t)nca, k, nclamped = 0;
    int map[CTD_MAX_CHANNELS];
    double *maxd, *sum2;
    size_t *argmax;
    double *va = NULL, *vb = NULL;

    if (!grid) {
        if (ctd_table_rank(b) != rank) {
            fprintf(out, "table %s: ranks differ (%d vs %d); not compared\n", ctd_table_id(a),
                    rank, ctd_table_rank(b));
            return 1;
        }
        for (d = 0; d < rank; d++) {
            ctd_axis x = {0}, y = {0};
            ctd_table_axis(a, d, &x);
            ctd_table_axis(b, d, &y);
            if (!same_meaning(x.name, y.name)) {
                fprintf(out, "table %s: axis %d is '%s' in A but '%s' in B; not compared\n",
                        ctd_table_id(a), d, x.name, y.name);
                return 1;
            }
        }
    }
    for (c = 0; c < nca; c++)
        map[c] = ctd_table_channel_index(b, ctd_table_channel(a, c));
    /* Channel values, decoded: the files may store them differently. */
    va = ctdexp_channel_values(a);
    vb = ctdexp_channel_values(b);
    maxd = calloc((size_t)nca * 3, sizeof(double));
    argmax = calloc((size_t)nca, sizeof(size_t));
    if (maxd == NULL || argmax == NULL || va == NULL || vb == NULL) {
        free(maxd);
        free(argmax);
        free(va);
        free(vb);
        fprintf(err, "ctdgen: out of memory\n");
        return 1;
    }
    sum2 = maxd + nca;
    fprintf(out, "table %s: ", ctd_table_id(a));
    if (grid)
        fprintf(out, "same grid, %lu nodes compared one to one\n", (unsigned long)n);
    else
        fprintf(out, "grids differ, B evaluated at A's %lu nodes\n", (unsigned long)n);
    for (k = 0; k < n; k++) {
        size_t idx[CTD_MAX_RANK], rem = k;
        double x[CTD_MAX_RANK], got[CTD_MAX_CHANNELS];
        const double *bv;
        for (d = rank - 1; d >= 0; d--) {
            ctd_axis ax = {0};
            ctd_table_axis(a, d, &ax);
            idx[d] = rem % ax.n;
            rem /= ax.n;
        }
        if (grid) {
            bv = vb + k * (size_t)ncb;
        } else {
            unsigned cl = 0;
            ctdexp_node_coords(a, idx, x);
            if (ctd_table_eval(b, x, got, &cl) != CTD_OK) {
                for (c = 0; c < ncb; c++)
                    got[c] = 0.0;
            }
            if (cl != 0)
                nclamped++;
            bv = got;
        }
        for (c = 0; c < nca; c++) {
            double diff;
            if (map[c] < 0)
                continue;
            diff = fabs(va[k * (size_t)nca + (size_t)c] - bv[map[c]]);
            sum2[c] += diff * diff;
            if (diff > maxd[c] || k == 0) {
                maxd[c] = diff;
                argmax[c] = k;
            }
        }
    }
    for (c = 0; c < nca; c++) {
        size_t idx[CTD_MAX_RANK], rem = argmax[c];
        double x[CTD_MAX_RANK], bvalue;
        if (map[c] < 0) {
            fprintf(out, "  channel %-10s only in A\n", ctd_table_channel(a, c));
            continue;
        }
        for (d = rank - 1; d >= 0; d--) {
            ctd_axis ax = {0};
            ctd_table_axis(a, d, &ax);
            idx[d] = rem % ax.n;
            rem /= ax.n;
        }
        ctdexp_node_coords(a, idx, x);
        if (grid) {
            bvalue = vb[argmax[c] * (size_t)ncb + (size_t)map[c]];
        } else {
            double got[CTD_MAX_CHANNELS];
            if (ctd_table_eval(b, x, got, NULL) != CTD_OK)
                got[map[c]] = 0.0;
            bvalue = got[map[c]];
        }
        fprintf(out, "  channel %-10s max |A-B| %.6e  rms %.6e  max at (", ctd_table_channel(a, c),
                maxd[c], sqrt(sum2[c] / (double)n));
        print_where(out, a, x);
        fprintf(out, ") A=%.17g B=%.17g\n", va[argmax[c] * (size_t)nca + (size_t)c], bvalue);
    }
    for (c = 0; c < ncb; c++)
        if (ctd_table_channel_index(a, ctd_table_channel(b, c)) < 0)
            fprintf(out, "  channel %-10s only in B\n", ctd_table_channel(b, c));
    if (!grid && nclamped > 0)
        fprintf(out, "  %lu of A's nodes lie outside B's range (B clamped there)\n",
                (unsigned long)nclamped);
    free(maxd);
    free(argmax);
    free(va);
    free(vb);
    return 0;
}

int ctdcli_compare(const char *path_a, const char *path_b, FILE *out, FILE *err)
{
    ctd_file *fa, *fb;
    size_t i, common = 0;
    int status = 0;
    if (open_file(path_a, &fa, err) != 0)
        return 1;
    if (open_file(path_b, &fb, err) != 0) {
        ctd_file_free(fa);
        return 1;
    }
    fprintf(out, "compare A=%s B=%s\n", path_a, path_b);
    for (i = 0; i < ctd_file_count(fa); i++) {
        const ctd_table *a = ctd_file_at(fa, i);
        const ctd_table *b = ctd_file_get(fb, ctd_table_id(a));
        if (b == NULL) {
            fprintf(out, "table %s: only in A\n", ctd_table_id(a));
            continue;
        }
        common++;
        if (compare_table(a, b, out, err) != 0)
            status = 1;
    }
    for (i = 0; i < ctd_file_count(fb); i++) {
        const ctd_table *b = ctd_file_at(fb, i);
        if (ctd_file_get(fa, ctd_table_id(b)) == NULL)
            fprintf(out, "table %s: only in B\n", ctd_table_id(b));
    }
    if (common == 0) {
        fprintf(err, "ctdgen: %s and %s have no table id in common\n", path_a, path_b);
        status = 1;
    }
    ctd_file_free(fa);
    ctd_file_free(fb);
    return status;
}
