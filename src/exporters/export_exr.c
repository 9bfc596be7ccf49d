/*
 * export_exr.c - `ctdgen --format exr` through OpenEXR's C API (OpenEXRCore).
 *
 * One scanline part per table (a multi-part file when there are several,
 * part name = table id), ZIP compression (lossless), f32 or half pixels,
 * one EXR channel per table channel, named like it.  Tables of rank 3 to
 * 5 become an atlas of 2-D slices; with n_d the node count of axis d and
 * i_d a node index, pixel (x, y) holds
 *   rank 1: x = i0,               y = 0
 *   rank 2: x = i1,               y = i0
 *   rank 3: x = i2,               y = i0*n1 + i1   (n0 tiles of n1 x n2, stacked down)
 *   rank 4: x = i1*n3 + i3,       y = i0*n2 + i2   (n0 rows x n1 columns of n2 x n3 tiles)
 *   rank 5: x = i1*n4 + i4,       y = (i0*n2 + i2)*n3 + i3
 *                                 (n0 n2 rows x n1 columns of n3 x n4 tiles)
 * Row origin: y = 0 is the first scanline of the data window (the top of
 * the image as viewers show it) and holds index 0 of the row axes.
 * Pixels hold the channel values (a channel stored with a ctd encoding is
 * decoded; ctd.encodings names the encodings, so that a reader can encode
 * before interpolating to reproduce ctd's lookups between nodes).
 * Everything needed to use the pixels is in string attributes (prefix
 * "ctd."): axes, channels, per-axis records with units, warps, clamp
 * ranges, relative-axis knots and the exact node positions (%.17g), the
 * atlas formula and tile sizes, the row origin, writer, command and every
 * metadata entry of the table.  Written to a temporary file next to the
 * destination and renamed.
 */
#include "exporters/export.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#if defined(CTD_NO_OPENEXR)
const char *ctdexp_exr_missing(void)
{
    return "this ctdgen was built without OpenEXR (install OpenEXRCore and rebuild for "
           "--format exr)";
}

/* Built without OpenEXR (the Makefile found no OpenEXRCore): say so. */
int ctdexp_export_exr(const ctd_file *cf, const char *path, int dtype, const char *command,
                      char *err, size_t errlen)
{
    (void)cf;
    (void)path;
    (void)dtype;
    (void)command;
    if (err != NULL && errlen > 0)
        snprintf(err, errlen, "%s", ctdexp_exr_missing());
    return -1;
}
#else
const char *ctdexp_exr_missing(void)
{
    return NULL;
}

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpedantic" /* OpenEXRCore's headers use C11 anonymous unions */
#endif
#include <openexr.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

typedef struct exr_user {
    char msg[256];
} exr_user;

static void on_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    void *ud = NULL;
    if (exr_get_user_data(ctxt, &ud) == EXR_ERR_SUCCESS && ud != NULL)
        snprintf(((exr_user *)ud)->msg, sizeof((exr_user *)ud)->msg, "%s (%s)",
                 msg ? msg : "", exr_get_error_code_as_string(code));
}

/* The atlas geometry of a table. */
typedef struct atlas {
    int rank;
    size_t n[CTD_MAX_RANK];
    size_t width, height, tile_w, tile_h, tiles_x, tiles_y;
} atlas;

static void atlas_of(const ctd_table *t, atlas *a)
{
    int d;
    memset(a, 0, sizeof *a);
    a->rank = ctd_table_rank(t);
    for (d = 0; d < a->rank; d++) {
        ctd_axis ax = {0};
        ctd_table_axis(t, d, &ax);
        a->n[d] = ax.n;
    }
    switch (a->rank) {
    case 1:
        a->tile_w = a->n[0], a->tile_h = 1, a->tiles_x = 1, a->tiles_y = 1;
        break;
    case 2:
        a->tile_w = a->n[1], a->tile_h = a->n[0], a->tiles_x = 1, a->tiles_y = 1;
        break;
    case 3:
        a->tile_w = a->n[2], a->tile_h = a->n[1], a->tiles_x = 1, a->tiles_y = a->n[0];
        break;
    case 4:
        a->tile_w = a->n[3], a->tile_h = a->n[2], a->tiles_x = a->n[1], a->tiles_y = a->n[0];
        break;
    default:
        a->tile_w = a->n[4], a->tile_h = a->n[3], a->tiles_x = a->n[1],
        a->tiles_y = a->n[0] * a->n[2];
        break;
    }
    a->width = a->tile_w * a->tiles_x;
    a->height = a->tile_h * a->tiles_y;
}

/* Pixel of the point with flat index k (row-major over the axes). */
static void atlas_pixel(const atlas *a, size_t k, size_t *x, size_t *y)
{
    size_t i[CTD_MAX_RANK];
    int d;
    for (d = a->rank - 1; d >= 0; d--) {
        i[d] = k % a->n[d];
        k /= a->n[d];
    }
    switch (a->rank) {
    case 1: *x = i[0], *y = 0; break;
    case 2: *x = i[1], *y = i[0]; break;
    case 3: *x = i[2], *y = i[0] * a->n[1] + i[1]; break;
    case 4: *x = i[1] * a->n[3] + i[3], *y = i[0] * a->n[2] + i[2]; break;
    default:
        *x = i[1] * a->n[4] + i[4], *y = (i[0] * a->n[2] + i[2]) * a->n[3] + i[3];
        break;
    }
}

/* A growable string. */
typedef struct sbuf {
    char *s;
    size_t len, cap;
    int oom;
} sbuf;

static void sb_add(sbuf *b, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
static void sb_add(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    int n;
    if (b->oom)
        return;
    for (;;) {
        size_t room = b->cap - b->len;
        va_start(ap, fmt);
        n = b->s ? vsnprintf(b->s + b->len, room, fmt, ap) : -2;
        va_end(ap);
        if (n >= 0 && (size_t)n < room) {
            b->len += (size_t)n;
            return;
        }
        if (n == -1) {
            b->oom = 1;
            return;
        }
        {
            size_t ncap = b->cap ? b->cap * 2 : 256;
            char *ns;
            while (n >= 0 && ncap < b->len + (size_t)n + 1)
                ncap *= 2;
            ns = realloc(b->s, ncap);
            if (ns == NULL) {
                b->oom = 1;
                return;
            }
            b->s = ns;
            b->cap = ncap;
            if (b->len == 0)
                b->s[0] = '\0';
        }
    }
}

static void sb_num(sbuf *b, double x)
{
    char buf[40];
    ctdexp_fmt_double(buf, sizeof buf, x, 17);
    sb_add(b, "%s", buf);
}

static exr_result_t set_str(exr_context_t f, int part, const char *name, const char *val)
{
    return exr_attr_set_string(f, part, name, val);
}

/* Attribute names longer than 31 bytes need the EXR long-name flag. */
static int needs_longnames(const ctd_table *t)
{
    size_t k;
    int d;
    for (k = 0; k < ctd_table_meta_count(t); k++) {
        const char *key, *val;
        if (ctd_table_meta_at(t, k, &key, &val) == CTD_OK && strlen(key) + 9 > 31)
            return 1;
    }
    for (d = 0; d < ctd_table_rank(t); d++) {
        ctd_axis ax = {0};
        ctd_table_axis(t, d, &ax);
        if (strlen(ax.name) + 10 > 31)
            return 1;
    }
    for (d = 0; d < ctd_table_nchannels(t); d++)
        if (strlen(ctd_table_channel(t, d)) > 31)
            return 1;
    return strlen(ctd_table_id(t)) > 31;
}

static int define_part(exr_context_t f, const ctd_table *t, int ptype, const char *command,
                       int *part_out)
{
    atlas a;
    int part, d, c, rank = ctd_table_rank(t), nch = ctd_table_nchannels(t);
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    sbuf b;
    char name[300];
    size_t k;
    exr_result_t r;

    memset(&b, 0, sizeof b);
    atlas_of(t, &a);
    if (a.width > 0x7fffffff || a.height > 0x7fffffff)
        return -1;
    if (exr_add_part(f, ctd_table_id(t), EXR_STORAGE_SCANLINE, &part) != EXR_ERR_SUCCESS)
        return -1;
    if (exr_initialize_required_attr_simple(f, part, (int32_t)a.width, (int32_t)a.height,
                                            EXR_COMPRESSION_ZIP) != EXR_ERR_SUCCESS)
        return -1;
    for (c = 0; c < nch; c++)
        if (exr_add_channel(f, part, ctd_table_channel(t, c), (exr_pixel_type_t)ptype,
                            EXR_PERCEPTUALLY_LINEAR, 1, 1) != EXR_ERR_SUCCESS)
            return -1;
    for (d = 0; d < rank; d++)
        ctd_table_axis(t, d, &ax[d]);

    r = set_str(f, part, "ctd.id", ctd_table_id(t));
    for (d = 0; d < rank; d++)
        sb_add(&b, "%s%s", d ? "," : "", ax[d].name);
    if (r == EXR_ERR_SUCCESS && !b.oom)
        r = set_str(f, part, "ctd.axes", b.s);
    b.len = 0;
    for (c = 0; c < nch; c++)
        sb_add(&b, "%s%s", c ? "," : "", ctd_table_channel(t, c));
    if (r == EXR_ERR_SUCCESS && !b.oom)
        r = set_str(f, part, "ctd.channels", b.s);
    b.len = 0;
    for (c = 0; c < nch; c++)
        sb_add(&b, "%s%s", c ? "," : "", ctdexp_encoding_name(ctd_table_encoding(t, c)));
    if (r == EXR_ERR_SUCCESS && !b.oom)
        r = set_str(f, part, "ctd.encodings", b.s);
    b.len = 0;
    switch (rank) {
    case 1: sb_add(&b, "x = i0, y = 0"); break;
    case 2: sb_add(&b, "x = i1, y = i0"); break;
    case 3: sb_add(&b, "x = i2, y = i0*%lu + i1", (unsigned long)a.n[1]); break;
    case 4:
        sb_add(&b, "x = i1*%lu + i3, y = i0*%lu + i2", (unsigned long)a.n[3],
               (unsigned long)a.n[2]);
        break;
    default:
        sb_add(&b, "x = i1*%lu + i4, y = (i0*%lu + i2)*%lu + i3", (unsigned long)a.n[4],
               (unsigned long)a.n[2], (unsigned long)a.n[3]);
        break;
    }
    sb_add(&b, " (i_d = node index on axis d of ctd.axes; tiles of %lu x %lu pixels, "
               "%lu across, %lu down)",
           (unsigned long)a.tile_w, (unsigned long)a.tile_h, (unsigned long)a.tiles_x,
           (unsigned long)a.tiles_y);
    if (r == EXR_ERR_SUCCESS && !b.oom)
        r = set_str(f, part, "ctd.atlas", b.s);
    if (r == EXR_ERR_SUCCESS)
        r = exr_attr_set_int(f, part, "ctd.tile_width", (int32_t)a.tile_w);
    if (r == EXR_ERR_SUCCESS)
        r = exr_attr_set_int(f, part, "ctd.tile_height", (int32_t)a.tile_h);
    if (r == EXR_ERR_SUCCESS)
        r = exr_attr_set_int(f, part, "ctd.tiles_x", (int32_t)a.tiles_x);
    if (r == EXR_ERR_SUCCESS)
        r = exr_attr_set_int(f, part, "ctd.tiles_y", (int32_t)a.tiles_y);
    if (r == EXR_ERR_SUCCESS)
        r = set_str(f, part, "ctd.row_origin",
                    "top: scanline y = 0 (the first row of the data window) holds node index 0 "
                    "of the row axes; y grows downwards, x to the right");
    if (r == EXR_ERR_SUCCESS)
        r = set_str(f, part, "ctd.pixels",
                    ptype == EXR_PIXEL_HALF
                        ? "half: table values rounded to binary16 (relative error <= 2^-11 on "
                          "top of the recorded error)"
                        : "float: table values rounded to binary32");
    for (d = 0; d < rank && r == EXR_ERR_SUCCESS; d++) {
        b.len = 0;
        sb_add(&b, "name=%s unit=%s n=%lu warp=%s", ax[d].name, ax[d].unit,
               (unsigned long)ax[d].n, ctdexp_warp_name(ax[d].warp));
        if (ax[d].warp != CTD_WARP_LINEAR) {
            sb_add(&b, ":");
            sb_num(&b, ax[d].warp_a);
        }
        if (ax[d].interp == 3)
            sb_add(&b, " interp=cubic");
        sb_add(&b, " lo=");
        sb_num(&b, ax[d].nodes[0]);
        sb_add(&b, " hi=");
        sb_num(&b, ax[d].nodes[ax[d].n - 1]);
        sb_add(&b, " clamp_lo=");
        sb_num(&b, ax[d].clamp_lo);
        sb_add(&b, " clamp_hi=");
        sb_num(&b, ax[d].clamp_hi);
        if (ax[d].rel_n > 0) {
            sb_add(&b, " relative_to=%s rel_x=", ax[ax[d].rel_axis].name);
            for (k = 0; k < ax[d].rel_n; k++) {
                sb_add(&b, "%s", k ? "," : "");
                sb_num(&b, ax[d].rel_x[k]);
            }
            sb_add(&b, " rel_y=");
            for (k = 0; k < ax[d].rel_n; k++) {
                sb_add(&b, "%s", k ? "," : "");
                sb_num(&b, ax[d].rel_y[k]);
            }
        }
        snprintf(name, sizeof name, "ctd.axis%d", d);
        if (!b.oom)
            r = set_str(f, part, name, b.s);
        b.len = 0;
        for (k = 0; k < ax[d].n; k++) {
            sb_add(&b, "%s", k ? "," : "");
            sb_num(&b, ax[d].nodes[k]);
        }
        snprintf(name, sizeof name, "ctd.nodes.%s", ax[d].name);
        if (r == EXR_ERR_SUCCESS && !b.oom)
            r = set_str(f, part, name, b.s);
    }
    if (r == EXR_ERR_SUCCESS)
        r = set_str(f, part, "ctd.writer", "ctdgen " CTD_VERSION_STRING);
    if (r == EXR_ERR_SUCCESS)
        r = set_str(f, part, "ctd.command", command ? command : "ctdgen");
    for (k = 0; k < ctd_table_meta_count(t) && r == EXR_ERR_SUCCESS; k++) {
        const char *key, *val;
        if (ctd_table_meta_at(t, k, &key, &val) != CTD_OK)
            continue;
        snprintf(name, sizeof name, "ctd.meta.%s", key);
        r = set_str(f, part, name, val);
    }
    free(b.s);
    if (b.oom || r != EXR_ERR_SUCCESS)
        return -1;
    *part_out = part;
    return 0;
}

/* IEEE binary16 bits of x (|x| <= 65504 checked by the caller), rounded to
 * nearest, ties to even, directly from double (no double rounding through
 * float).  The pixels are converted here rather than by OpenEXRCore's
 * default packer, which in 3.1 does not convert float input to half
 * output. */
static uint16_t half_bits(double x)
{
    uint16_t sign = (uint16_t)(signbit(x) ? 0x8000u : 0u);
    double a = fabs(x), m;
    int e;
    if (a == 0.0)
        return sign;
    (void)frexp(a, &e); /* a = f 2^e, f in [0.5, 1): a in [2^(e-1), 2^e) */
    if (e - 1 < -14) {
        /* Subnormal: k 2^-24, k in [0, 1024]; k = 1024 is the smallest normal. */
        m = nearbyint(ldexp(a, 24));
        return (uint16_t)(sign | (uint16_t)m);
    }
    m = nearbyint(ldexp(a, 10 - (e - 1))); /* in [1024, 2048] */
    if (m >= 2048.0) {
        m = 1024.0;
        e++;
    }
    if (e - 1 > 15)
        return (uint16_t)(sign | 0x7bffu); /* unreachable for |x| <= 65504 */
    return (uint16_t)(sign | (uint16_t)((unsigned)(e - 1 + 15) << 10) |
                      (uint16_t)((unsigned)m - 1024u));
}

/* OpenEXRCore 3.1's ZIP compressor transforms the packed buffer in place
 * (byte interleave + predictor) and, when deflate does not make a chunk
 * smaller, stores that transformed buffer as if it were the raw pixels
 * (the format says an incompressible chunk is stored raw).  Small or noisy
 * chunks hit this, so the raw pixels are saved first and put back when the
 * chunk ends up stored uncompressed. */
typedef struct zip_fix {
    exr_result_t (*compress)(exr_encode_pipeline_t *);
    void *saved;
    size_t cap;
} zip_fix;

static exr_result_t compress_keep_raw(exr_encode_pipeline_t *enc)
{
    zip_fix *z = enc->encoding_user_data;
    exr_result_t r;
    size_t n = (size_t)enc->packed_bytes;
    if (n > z->cap) {
        void *ns = realloc(z->saved, n);
        if (ns == NULL)
            return EXR_ERR_OUT_OF_MEMORY;
        z->saved = ns;
        z->cap = n;
    }
    memcpy(z->saved, enc->packed_buffer, n);
    r = z->compress(enc);
    if (r == EXR_ERR_SUCCESS && enc->compressed_bytes == n && enc->compressed_buffer != NULL)
        memcpy(enc->compressed_buffer, z->saved, n);
    return r;
}

static int write_part(exr_context_t f, int part, const ctd_table *t, int ptype, exr_user *user)
{
    atlas a;
    int nch = ctd_table_nchannels(t), c, first = 1, rc = -1;
    size_t npts, k;
    float *planes;
    uint16_t *hplanes;
    size_t esize = ptype == EXR_PIXEL_HALF ? 2 : 4;
    double *v = ctdexp_channel_values(t); /* decoded channel values */
    int32_t lines = 1, y;
    exr_encode_pipeline_t enc;
    zip_fix zf;

    memset(&enc, 0, sizeof enc);
    memset(&zf, 0, sizeof zf);
    atlas_of(t, &a);
    npts = a.width * a.height;
    planes = malloc(npts * (size_t)nch * esize);
    hplanes = (uint16_t *)(void *)planes;
    if (planes == NULL || v == NULL) {
        free(planes);
        free(v);
        return -1;
    }
    for (k = 0; k < npts; k++) {
        size_t x, yy;
        atlas_pixel(&a, k, &x, &yy);
        for (c = 0; c < nch; c++) {
            double val = v[k * (size_t)nch + (size_t)c];
            /* Pixels are never Inf: refuse values outside the pixel type. */
            double big = ptype == EXR_PIXEL_HALF ? 65504.0 : 3.4028234663852886e38;
            if (!(fabs(val) <= big)) {
                snprintf(user->msg, sizeof user->msg,
                         "table %s channel %s holds %g, beyond the range of %s pixels "
                         "(use %s)", ctd_table_id(t), ctd_table_channel(t, c), val,
                         ptype == EXR_PIXEL_HALF ? "half" : "f32",
                         ptype == EXR_PIXEL_HALF ? "--dtype f32" : "--format hdf5");
                goto out;
            }
            if (ptype == EXR_PIXEL_HALF)
                hplanes[(size_t)c * npts + yy * a.width + x] = half_bits(val);
            else
                planes[(size_t)c * npts + yy * a.width + x] = (float)val;
        }
    }
    if (exr_get_scanlines_per_chunk(f, part, &lines) != EXR_ERR_SUCCESS || lines < 1)
        goto out;
    for (y = 0; y < (int32_t)a.height; y += lines) {
        exr_chunk_info_t ci;
        int e;
        if (exr_write_scanline_chunk_info(f, part, y, &ci) != EXR_ERR_SUCCESS)
            goto out;
        if (first) {
            if (exr_encoding_initialize(f, part, &ci, &enc) != EXR_ERR_SUCCESS)
                goto out;
        } else if (exr_encoding_update(f, part, &ci, &enc) != EXR_ERR_SUCCESS) {
            goto out;
        }
        for (e = 0; e < enc.channel_count; e++) {
            int ch = ctd_table_channel_index(t, enc.channels[e].channel_name);
            if (ch < 0)
                goto out;
            enc.channels[e].encode_from_ptr =
                (const uint8_t *)planes +
                ((size_t)ch * npts + (size_t)ci.start_y * a.width) * esize;
            enc.channels[e].user_pixel_stride = (int32_t)esize;
            enc.channels[e].user_line_stride = (int32_t)(esize * a.width);
            enc.channels[e].user_data_type = (uint16_t)ptype;
            enc.channels[e].user_bytes_per_element = (int16_t)esize;
        }
        if (first) {
            if (exr_encoding_choose_default_routines(f, part, &enc) != EXR_ERR_SUCCESS)
                goto out;
            if (enc.compress_fn != NULL) {
                zf.compress = enc.compress_fn;
                enc.compress_fn = compress_keep_raw;
                enc.encoding_user_data = &zf;
            }
        }
        first = 0;
        if (exr_encoding_run(f, part, &enc) != EXR_ERR_SUCCESS)
            goto out;
    }
    rc = 0;
out:
    if (!first)
        exr_encoding_destroy(f, &enc);
    free(planes);
    free(v);
    free(zf.saved);
    return rc;
}

int ctdexp_export_exr(const ctd_file *cf, const char *path, int dtype,
                      const char *command, char *err, size_t errlen)
{
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    exr_context_t f = NULL;
    exr_user user;
    char *tmp = ctdexp_temp_name(path);
    size_t k, n = ctd_file_count(cf);
    int parts[64], longnames = 0, ok = 0;
    int ptype = dtype == CTDEXP_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;

    memset(&user, 0, sizeof user);
    if (tmp == NULL) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    if (n == 0 || n > 64) {
        snprintf(err, errlen, "EXR export needs 1 to 64 tables");
        free(tmp);
        return -1;
    }
    init.error_handler_fn = on_error;
    init.user_data = &user;
    if (exr_start_write(&f, tmp, EXR_WRITE_FILE_DIRECTLY, &init) != EXR_ERR_SUCCESS) {
        snprintf(err, errlen, "OpenEXR: cannot create %s: %s", tmp, user.msg);
        free(tmp);
        return -1;
    }
    for (k = 0; k < n; k++)
        longnames |= needs_longnames(ctd_file_at(cf, k));
    if (longnames && exr_set_longname_support(f, 1) != EXR_ERR_SUCCESS)
        goto out;
    for (k = 0; k < n; k++)
        if (define_part(f, ctd_file_at(cf, k), ptype, command, &parts[k]) != 0)
            goto out;
    /* Multi-part files must share displayWindow: the box holding every
     * part's data window (which starts at (0, 0)). */
    if (n > 1) {
        exr_attr_box2i_t dw;
        atlas a;
        memset(&dw, 0, sizeof dw);
        for (k = 0; k < n; k++) {
            atlas_of(ctd_file_at(cf, k), &a);
            if ((int32_t)a.width - 1 > dw.max.x)
                dw.max.x = (int32_t)a.width - 1;
            if ((int32_t)a.height - 1 > dw.max.y)
                dw.max.y = (int32_t)a.height - 1;
        }
        for (k = 0; k < n; k++)
            if (exr_set_display_window(f, parts[k], &dw) != EXR_ERR_SUCCESS)
                goto out;
    }
    if (exr_write_header(f) != EXR_ERR_SUCCESS)
        goto out;
    for (k = 0; k < n; k++)
        if (write_part(f, parts[k], ctd_file_at(cf, k), ptype, &user) != 0)
            goto out;
    ok = 1;
out:
    if (exr_finish(&f) != EXR_ERR_SUCCESS)
        ok = 0;
    if (ok && rename(tmp, path) != 0) {
        snprintf(user.msg, sizeof user.msg, "cannot rename %s to %s", tmp, path);
        ok = 0;
    }
    if (!ok) {
        snprintf(err, errlen, "OpenEXR export failed: %s", user.msg[0] ? user.msg : "unknown");
        remove(tmp);
    }
    free(tmp);
    return ok ? 0 : -1;
}

#endif /* CTD_NO_OPENEXR */
