/*
 * format.c - the ctd file format v1.1 (spec/ctd-format.md): encoding,
 * validating decoding, and atomic writing of a set of tables.
 *
 * Every field is read and written byte by byte in little-endian order, so
 * the code is independent of host byte order and alignment.  The reader
 * treats its input as hostile: each length, offset and shape product is
 * checked for overflow and bounded by the input size before anything is
 * allocated, and nothing becomes visible on the handle until the whole file
 * has been validated.
 */
#include "runtime/table_impl.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define HEADER_SIZE 64u
#define DIRENT_SIZE 48u
#define ALIGN 64u
/* Stored values of an encoded channel must decode to finite numbers:
 * |v| <= ln(DBL_MAX) (spec 5.6). */
#define ENC_MAX_ABS 709.78
/* Axis record flags (spec 5.3): bit 0 relative axis, bit 1 cubic (1.1). */
#define AXF_RELATIVE 1u
#define AXF_CUBIC 2u
/* The minor version that introduced cubic axes; a writer emits it only for
 * files that use them, so files without cubic axes stay 1.0 byte for byte. */
#define MINOR_CUBIC 1u

static const unsigned char MAGIC[8] = {0x89, 'C', 'T', 'D', 0x0D, 0x0A, 0x1A, 0x0A};

void ctd__say(char *why, size_t whylen, const char *fmt, ...)
{
    va_list ap;
    if (why == NULL || whylen == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(why, whylen, fmt, ap);
    va_end(ap);
}

/* ---- CRC-32 (zlib polynomial 0xEDB88320, reflected) --------------------- */

static uint32_t crc_table[256];
static volatile int crc_ready;

static void crc_init(void)
{
    /* Idempotent: concurrent first calls compute identical entries. */
    uint32_t i, k;
    if (crc_ready)
        return;
    for (i = 0; i < 256; i++) {
        uint32_t c = i;
        for (k = 0; k < 8; k++)
            c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        crc_table[i] = c;
    }
    crc_ready = 1;
}

static uint32_t crc32_of(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    crc_init();
    for (i = 0; i < n; i++)
        c = crc_table[(c ^ p[i]) & 0xFFu] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

/* ---- little-endian helpers ------------------------------------------------ */

static uint16_t rd16(const unsigned char *p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t rd32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
static uint64_t rd64(const unsigned char *p)
{
    return (uint64_t)rd32(p) | ((uint64_t)rd32(p + 4) << 32);
}
static double rdf64(const unsigned char *p)
{
    uint64_t u = rd64(p);
    double d;
    memcpy(&d, &u, sizeof d);
    return d;
}
static float rdf32(const unsigned char *p)
{
    uint32_t u = rd32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}
static void wr16(unsigned char *p, uint32_t v) { p[0] = (unsigned char)v; p[1] = (unsigned char)(v >> 8); }
static void wr32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v; p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16); p[3] = (unsigned char)(v >> 24);
}
static void wr64(unsigned char *p, uint64_t v) { wr32(p, (uint32_t)v); wr32(p + 4, (uint32_t)(v >> 32)); }
static void wrf64(unsigned char *p, double d)
{
    uint64_t u;
    memcpy(&u, &d, sizeof u);
    wr64(p, u);
}
static void wrf32(unsigned char *p, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    wr32(p, u);
}

/* ---- file handle ------------------------------------------------------------- */

ctd_file *ctd_file_new(void)
{
    ctd_file *f = calloc(1, sizeof *f);
    if (f != NULL)
        f->limits.size = sizeof f->limits;
    return f;
}

static void file_clear(ctd_file *f)
{
    size_t i;
    for (i = 0; i < f->count; i++)
        ctd_table_free(f->tables[i]);
    free(f->tables);
    f->tables = NULL;
    f->count = f->cap = 0;
}

void ctd_file_free(ctd_file *f)
{
    if (f == NULL)
        return;
    file_clear(f);
    free(f);
}

int ctd_file_set_limits(ctd_file *f, const ctd_limits *lim)
{
    ctd_limits l;
    if (f == NULL || lim == NULL || lim->size < sizeof(size_t) || lim->size > sizeof l)
        return CTD_E_INVAL;
    memset(&l, 0, sizeof l);
    memcpy(&l, lim, lim->size);
    l.size = sizeof l;
    f->limits = l;
    return CTD_OK;
}

const char *ctd_file_detail(const ctd_file *f)
{
    return f ? f->detail : "";
}

size_t ctd_file_count(const ctd_file *f) { return f ? f->count : 0; }

const ctd_table *ctd_file_at(const ctd_file *f, size_t i)
{
    return (f != NULL && i < f->count) ? f->tables[i] : NULL;
}

const ctd_table *ctd_file_get(const ctd_file *f, const char *id)
{
    size_t i;
    if (f == NULL || id == NULL)
        return NULL;
    for (i = 0; i < f->count; i++)
        if (strcmp(f->tables[i]->id, id) == 0)
            return f->tables[i];
    return NULL;
}

static int file_push(ctd_file *f, ctd_table *t)
{
    if (f->count == f->cap) {
        size_t cap = f->cap ? 2 * f->cap : 4;
        ctd_table **n = realloc(f->tables, cap * sizeof *n);
        if (n == NULL)
            return CTD_E_NOMEM;
        f->tables = n;
        f->cap = cap;
    }
    f->tables[f->count++] = t;
    return CTD_OK;
}

int ctd_file_add(ctd_file *f, ctd_table *t)
{
    size_t i;
    int rc;
    if (f == NULL || t == NULL) {
        ctd_table_free(t);
        return CTD_E_INVAL;
    }
    for (i = 0; i < f->count; i++)
        if (strcmp(f->tables[i]->id, t->id) == 0) {
            ctd_table_free(f->tables[i]);
            f->tables[i] = t;
            return CTD_OK;
        }
    rc = file_push(f, t);
    if (rc != CTD_OK)
        ctd_table_free(t);
    return rc;
}

/* ---- encoding ---------------------------------------------------------------- */

static size_t str_size(const char *s) { return 2 + strlen(s); }

static size_t desc_size(const ctd_table *t)
{
    size_t s = 16 + str_size(t->id), k;
    int i;
    for (i = 0; i < t->nch; i++)
        s += str_size(t->channels[i]) + 1;
    for (i = 0; i < t->rank; i++) {
        const ctd__axis_impl *a = &t->axes[i];
        s += str_size(a->name) + str_size(a->unit) + 8 + 24 + 8 * a->n;
        if (a->rel_n > 0)
            s += 4 + 16 * a->rel_n;
    }
    for (k = 0; k < t->nmeta; k++)
        s += str_size(t->meta[k].key) + str_size(t->meta[k].value);
    return s;
}

static unsigned char *put_str(unsigned char *p, const char *s)
{
    size_t n = strlen(s);
    wr16(p, (uint32_t)n);
    memcpy(p + 2, s, n);
    return p + 2 + n;
}

static size_t align_up(size_t x) { return (x + (ALIGN - 1)) & ~(size_t)(ALIGN - 1); }

static void put_desc(unsigned char *p0, const ctd_table *t, size_t size)
{
    unsigned char *p = p0;
    size_t k;
    int i;
    p[0] = (unsigned char)t->dtype;
    p[1] = (unsigned char)t->rank;
    wr16(p + 2, (uint32_t)t->nch);
    wr32(p + 4, (uint32_t)t->nmeta);
    wr64(p + 8, (uint64_t)t->nvalues);
    p = put_str(p + 16, t->id);
    for (i = 0; i < t->nch; i++) {
        p = put_str(p, t->channels[i]);
        *p++ = (unsigned char)t->enc[i];
    }
    for (i = 0; i < t->rank; i++) {
        const ctd__axis_impl *a = &t->axes[i];
        p = put_str(p, a->name);
        p = put_str(p, a->unit);
        p[0] = (unsigned char)a->warp;
        p[1] = (unsigned char)((a->rel_n > 0 ? AXF_RELATIVE : 0u) |
                               (a->interp == 3 ? AXF_CUBIC : 0u));
        wr16(p + 2, a->rel_n > 0 ? (uint32_t)a->rel_axis : 0);
        wr32(p + 4, (uint32_t)a->n);
        wrf64(p + 8, a->warp_a);
        wrf64(p + 16, a->clamp_lo);
        wrf64(p + 24, a->clamp_hi);
        p += 32;
        for (k = 0; k < a->n; k++, p += 8)
            wrf64(p, a->nodes[k]);
        if (a->rel_n > 0) {
            wr32(p, (uint32_t)a->rel_n);
            p += 4;
            for (k = 0; k < a->rel_n; k++, p += 8)
                wrf64(p, a->rel_x[k]);
            for (k = 0; k < a->rel_n; k++, p += 8)
                wrf64(p, a->rel_y[k]);
        }
    }
    for (k = 0; k < t->nmeta; k++) {
        p = put_str(p, t->meta[k].key);
        p = put_str(p, t->meta[k].value);
    }
    (void)size;
}

int ctd_file_encode(const ctd_file *f, void **bufp, size_t *lenp)
{
    size_t pos, i, total, dir_end;
    size_t *doff, *dsz, *poff, *psz;
    unsigned char *buf;
    unsigned minor = 0; /* raised to what the tables need */

    if (f == NULL || bufp == NULL || lenp == NULL)
        return CTD_E_INVAL;
    *bufp = NULL;
    *lenp = 0;
    if (f->count == 0 || f->count > UINT32_MAX)
        return CTD_E_INVAL;
    for (i = 0; i < f->count; i++) {
        const ctd_table *t = f->tables[i];
        size_t k;
        if (t->any_cubic && minor < MINOR_CUBIC)
            minor = MINOR_CUBIC;
        for (k = 0; k < t->nvalues; k++)
            if (!isfinite(t->values[k]) ||
                (t->dtype == CTD_F32 && !isfinite((float)t->values[k])) ||
                (t->enc[k % (size_t)t->nch] != CTD_ENC_IDENTITY &&
                 !(fabs(t->values[k]) <= ENC_MAX_ABS)))
                return CTD_E_VALUE;
    }
    doff = calloc(4 * f->count, sizeof(size_t));
    if (doff == NULL)
        return CTD_E_NOMEM;
    dsz = doff + f->count;
    poff = dsz + f->count;
    psz = poff + f->count;
    dir_end = HEADER_SIZE + DIRENT_SIZE * f->count;
    pos = align_up(dir_end);
    for (i = 0; i < f->count; i++) {
        const ctd_table *t = f->tables[i];
        doff[i] = pos;
        dsz[i] = desc_size(t);
        pos = align_up(pos + dsz[i]);
        poff[i] = pos;
        psz[i] = t->nvalues * (t->dtype == CTD_F32 ? 4u : 8u);
        pos = align_up(pos + psz[i]);
    }
    /* The file ends right after the last payload; no trailing padding. */
    total = poff[f->count - 1] + psz[f->count - 1];
    buf = calloc(total, 1);
    if (buf == NULL) {
        free(doff);
        return CTD_E_NOMEM;
    }
    for (i = 0; i < f->count; i++) {
        const ctd_table *t = f->tables[i];
        unsigned char *pl = buf + poff[i], *de = buf + HEADER_SIZE + DIRENT_SIZE * i;
        size_t k;
        put_desc(buf + doff[i], t, dsz[i]);
        if (t->dtype == CTD_F32)
            for (k = 0; k < t->nvalues; k++)
                wrf32(pl + 4 * k, (float)t->values[k]);
        else
            for (k = 0; k < t->nvalues; k++)
                wrf64(pl + 8 * k, t->values[k]);
        wr64(de, doff[i]);
        wr64(de + 8, dsz[i]);
        wr64(de + 16, poff[i]);
        wr64(de + 24, psz[i]);
        wr32(de + 32, crc32_of(buf + doff[i], dsz[i]));
        wr32(de + 36, crc32_of(pl, psz[i]));
    }
    memcpy(buf, MAGIC, 8);
    wr16(buf + 8, CTD_FORMAT_MAJOR);
    wr16(buf + 10, minor);
    wr32(buf + 12, HEADER_SIZE);
    wr64(buf + 16, total);
    wr32(buf + 24, (uint32_t)f->count);
    wr32(buf + 28, 0);
    wr64(buf + 32, HEADER_SIZE);
    wr32(buf + 40, DIRENT_SIZE);
    wr32(buf + 44, crc32_of(buf + HEADER_SIZE, DIRENT_SIZE * f->count));
    wr32(buf + 60, crc32_of(buf, 60));
    free(doff);
    *bufp = buf;
    *lenp = total;
    return CTD_OK;
}

int ctd_file_write(const ctd_file *f, const char *path)
{
    void *buf;
    size_t len, plen;
    char *tmp;
    int fd, rc;
    FILE *fp;

    if (f == NULL || path == NULL || *path == '\0')
        return CTD_E_INVAL;
    rc = ctd_file_encode(f, &buf, &len);
    if (rc != CTD_OK)
        return rc;
    plen = strlen(path);
    tmp = malloc(plen + 16);
    if (tmp == NULL) {
        free(buf);
        return CTD_E_NOMEM;
    }
    /* The temporary sits in the destination's directory so rename is atomic. */
    memcpy(tmp, path, plen);
    memcpy(tmp + plen, ".tmp.XXXXXX", 12);
    fd = mkstemp(tmp);
    if (fd < 0) {
        free(tmp);
        free(buf);
        return CTD_E_IO;
    }
    fp = fdopen(fd, "wb");
    if (fp == NULL) {
        close(fd);
        unlink(tmp);
        free(tmp);
        free(buf);
        return CTD_E_IO;
    }
    rc = CTD_OK;
    if (fwrite(buf, 1, len, fp) != len || fflush(fp) != 0 || fsync(fileno(fp)) != 0)
        rc = CTD_E_IO;
    if (fclose(fp) != 0)
        rc = CTD_E_IO;
    /* mkstemp makes 0600; tables are for sharing, as a plain create would be. */
    if (rc == CTD_OK) {
        mode_t um = umask(0);
        umask(um);
        chmod(tmp, 0666 & ~um);
    }
    if (rc == CTD_OK && rename(tmp, path) != 0)
        rc = CTD_E_IO;
    if (rc != CTD_OK)
        unlink(tmp);
    free(tmp);
    free(buf);
    return rc;
}

/* ---- decoding ------------------------------------------------------------------- */

typedef struct reader {
    const unsigned char *p;
    size_t len, pos; /* within one descriptor */
    size_t base;     /* file offset of p, for messages */
} reader;

static int need(reader *r, size_t n)
{
    return r->len - r->pos >= n;
}

/* Reads a length-prefixed string; checks printable-name or UTF-8 rules. */
static int get_str(reader *r, char *dst, size_t cap, int utf8, const char **start, size_t *n)
{
    size_t len;
    if (!need(r, 2))
        return CTD_E_FORMAT;
    len = rd16(r->p + r->pos);
    r->pos += 2;
    if (!need(r, len))
        return CTD_E_FORMAT;
    if (utf8 ? !ctd__utf8_ok((const char *)r->p + r->pos, len)
             : !ctd__name_ok((const char *)r->p + r->pos, len))
        return CTD_E_FORMAT;
    if (dst != NULL) {
        if (len >= cap)
            return CTD_E_FORMAT;
        memcpy(dst, r->p + r->pos, len);
        dst[len] = '\0';
    }
    if (start)
        *start = (const char *)r->p + r->pos;
    if (n)
        *n = len;
    r->pos += len;
    return CTD_OK;
}

#define FAIL(code, ...)                                          \
    do {                                                         \
        ctd__say(why, whylen, __VA_ARGS__);                      \
        rc = (code);                                             \
        goto out;                                                \
    } while (0)

/* Parses one descriptor + payload into a new table. */
static int decode_table(const unsigned char *file, size_t doff, size_t dsz,
                        size_t poff, size_t psz, const ctd_limits *lim, int ti,
                        unsigned minor, ctd_table **out, char *why, size_t whylen)
{
    reader r;
    char id[CTD__MAX_NAME + 1];
    char chname[CTD_MAX_CHANNELS][CTD__MAX_NAME + 1];
    char axname[CTD_MAX_RANK][CTD__MAX_NAME + 1], axunit[CTD_MAX_RANK][CTD__MAX_NAME + 1];
    const char *chptr[CTD_MAX_CHANNELS];
    int enc[CTD_MAX_CHANNELS];
    ctd_axis axes[CTD_MAX_RANK];
    double *nodebuf[CTD_MAX_RANK] = {0}, *relbuf[CTD_MAX_RANK] = {0};
    ctd_table *t = NULL;
    int dtype, rank, nch, i, rc = CTD_OK;
    uint32_t nmeta, m;
    uint64_t nvalues, esize;
    size_t k;
    char sub[200];

    *out = NULL;
    r.p = file + doff;
    r.len = dsz;
    r.pos = 0;
    r.base = doff;
    if (dsz < 16)
        FAIL(CTD_E_FORMAT, "table %d descriptor at 0x%lx: size %lu too small", ti,
             (unsigned long)doff, (unsigned long)dsz);
    dtype = r.p[0];
    rank = r.p[1];
    nch = rd16(r.p + 2);
    nmeta = rd32(r.p + 4);
    nvalues = rd64(r.p + 8);
    r.pos = 16;
    if (dtype != CTD_F32 && dtype != CTD_F64)
        FAIL(CTD_E_FORMAT, "table %d descriptor at 0x%lx: unknown element type %d", ti,
             (unsigned long)doff, dtype);
    if (rank < 1 || rank > CTD_MAX_RANK)
        FAIL(CTD_E_FORMAT, "table %d descriptor at 0x%lx: rank %d outside 1..%d", ti,
             (unsigned long)(doff + 1), rank, CTD_MAX_RANK);
    if (nch < 1 || nch > CTD_MAX_CHANNELS)
        FAIL(CTD_E_FORMAT, "table %d descriptor at 0x%lx: channel count %d outside 1..%d", ti,
             (unsigned long)(doff + 2), nch, CTD_MAX_CHANNELS);
    if (nmeta > (lim->max_meta ? lim->max_meta : CTD__MAX_META))
        FAIL(CTD_E_LIMIT, "table %d descriptor at 0x%lx: %lu metadata entries above the limit",
             ti, (unsigned long)(doff + 4), (unsigned long)nmeta);
    if (get_str(&r, id, sizeof id, 0, NULL, NULL) != CTD_OK)
        FAIL(CTD_E_FORMAT, "table %d: bad id string at 0x%lx", ti, (unsigned long)(doff + r.pos));
    for (i = 0; i < nch; i++) {
        if (get_str(&r, chname[i], sizeof chname[i], 0, NULL, NULL) != CTD_OK)
            FAIL(CTD_E_FORMAT, "table '%s': bad channel %d name at 0x%lx", id, i,
                 (unsigned long)(doff + r.pos));
        chptr[i] = chname[i];
        if (!need(&r, 1) || r.p[r.pos] > CTD_ENC_LOG)
            FAIL(CTD_E_FORMAT, "table '%s': channel %d encoding at 0x%lx missing or unknown",
                 id, i, (unsigned long)(doff + r.pos));
        enc[i] = r.p[r.pos++];
    }
    for (i = 0; i < rank; i++) {
        ctd_axis *a = &axes[i];
        const unsigned char *q;
        uint32_t n;
        memset(a, 0, sizeof *a);
        if (get_str(&r, axname[i], sizeof axname[i], 0, NULL, NULL) != CTD_OK ||
            get_str(&r, axunit[i], sizeof axunit[i], 0, NULL, NULL) != CTD_OK)
            FAIL(CTD_E_FORMAT, "table '%s': bad axis %d name/unit at 0x%lx", id, i,
                 (unsigned long)(doff + r.pos));
        a->name = axname[i];
        a->unit = axunit[i];
        if (!need(&r, 32))
            FAIL(CTD_E_FORMAT, "table '%s': axis %d record overruns the descriptor at 0x%lx",
                 id, i, (unsigned long)(doff + r.pos));
        q = r.p + r.pos;
        a->warp = q[0];
        if ((q[1] & ~(AXF_RELATIVE | AXF_CUBIC)) != 0)
            FAIL(CTD_E_FORMAT, "table '%s': axis %d flags 0x%02x at 0x%lx (only bits 0, 1 "
                 "defined)", id, i, q[1], (unsigned long)(doff + r.pos + 1));
        /* Cubic axes are a 1.1 feature: a file claiming minor 0 that uses
         * them is inconsistent (spec 11), whatever a newer reader could do. */
        if ((q[1] & AXF_CUBIC) != 0 && minor < MINOR_CUBIC)
            FAIL(CTD_E_FORMAT, "table '%s': axis %d flags 0x%02x at 0x%lx: cubic axis in a "
                 "file of minor version %u (needs 1.%u)", id, i, q[1],
                 (unsigned long)(doff + r.pos + 1), minor, MINOR_CUBIC);
        a->interp = (q[1] & AXF_CUBIC) != 0 ? 3 : 1;
        a->rel_axis = (q[1] & AXF_RELATIVE) ? rd16(q + 2) : -1;
        if (!(q[1] & AXF_RELATIVE) && rd16(q + 2) != 0)
            FAIL(CTD_E_FORMAT, "table '%s': axis %d reserved field not zero at 0x%lx", id, i,
                 (unsigned long)(doff + r.pos + 2));
        n = rd32(q + 4);
        a->warp_a = rdf64(q + 8);
        a->clamp_lo = rdf64(q + 16);
        a->clamp_hi = rdf64(q + 24);
        r.pos += 32;
        if (n == 0)
            FAIL(CTD_E_FORMAT, "table '%s': axis %d (%s) has zero nodes (offset 0x%lx)", id, i,
                 a->name, (unsigned long)(doff + r.pos - 28));
        if ((r.len - r.pos) / 8 < n)
            FAIL(CTD_E_FORMAT, "table '%s': axis %d node array (%lu) overruns the descriptor",
                 id, i, (unsigned long)n);
        nodebuf[i] = malloc((size_t)n * sizeof(double));
        if (nodebuf[i] == NULL)
            FAIL(CTD_E_NOMEM, "out of memory");
        for (k = 0; k < n; k++)
            nodebuf[i][k] = rdf64(r.p + r.pos + 8 * k);
        r.pos += 8 * (size_t)n;
        a->n = n;
        a->nodes = nodebuf[i];
        if (q[1] & AXF_RELATIVE) {
            uint32_t kn;
            if (!need(&r, 4))
                FAIL(CTD_E_FORMAT, "table '%s': axis %d knot count overruns the descriptor", id, i);
            kn = rd32(r.p + r.pos);
            r.pos += 4;
            if (kn == 0 || kn > CTD__MAX_KNOTS || (r.len - r.pos) / 16 < kn)
                FAIL(CTD_E_FORMAT, "table '%s': axis %d relative knots (%lu) invalid or overrun",
                     id, i, (unsigned long)kn);
            relbuf[i] = malloc(2 * (size_t)kn * sizeof(double));
            if (relbuf[i] == NULL)
                FAIL(CTD_E_NOMEM, "out of memory");
            for (k = 0; k < 2 * (size_t)kn; k++)
                relbuf[i][k] = rdf64(r.p + r.pos + 8 * k);
            r.pos += 16 * (size_t)kn;
            a->rel_n = kn;
            a->rel_x = relbuf[i];
            a->rel_y = relbuf[i] + kn;
        }
    }
    /* The shape product must match the declared count and the payload size. */
    {
        uint64_t prod = (uint64_t)nch;
        for (i = 0; i < rank; i++) {
            if (prod > UINT64_MAX / axes[i].n)
                FAIL(CTD_E_LIMIT, "table '%s': shape product overflows", id);
            prod *= axes[i].n;
        }
        if (prod != nvalues)
            FAIL(CTD_E_FORMAT, "table '%s': value count %llu at 0x%lx differs from the shape "
                 "product %llu", id, (unsigned long long)nvalues, (unsigned long)(doff + 8),
                 (unsigned long long)prod);
    }
    esize = dtype == CTD_F32 ? 4 : 8;
    if (nvalues > (lim->max_values ? lim->max_values : CTD__DEFAULT_MAX_VALUES))
        FAIL(CTD_E_LIMIT, "table '%s': %llu values above the limit", id,
             (unsigned long long)nvalues);
    if (nvalues > UINT64_MAX / esize || nvalues * esize != psz)
        FAIL(CTD_E_FORMAT, "table '%s': payload size %lu does not match %llu values", id,
             (unsigned long)psz, (unsigned long long)nvalues);
    rc = ctd__table_create(&t, id, dtype, rank, axes, nch, chptr, nvalues, sub, sizeof sub);
    if (rc != CTD_OK)
        FAIL(rc, "table '%s': %s", id, sub);
    for (i = 0; i < nch; i++)
        t->enc[i] = enc[i];
    /* ctd_axis treats a NaN or 0/0 clamp as "the node range"; in the file the
     * range is explicit (spec 5.3), so take it verbatim and check it. */
    for (i = 0; i < rank; i++) {
        ctd__axis_impl *ai = &t->axes[i];
        double lo = axes[i].clamp_lo, hi = axes[i].clamp_hi;
        if (!(lo >= ai->nodes[0] && lo <= hi && hi <= ai->nodes[ai->n - 1]))
            FAIL(CTD_E_FORMAT, "table '%s': axis %d (%s) clamp range outside the nodes", id, i,
                 ai->name);
        ai->clamp_lo = lo;
        ai->clamp_hi = hi;
    }
    /* Metadata: keys strictly increasing bytewise (sorted, no duplicates). */
    {
        const char *prev = NULL;
        size_t prevn = 0;
        for (m = 0; m < nmeta; m++) {
            const char *ks, *vs;
            size_t kn, vn;
            char *kbuf, *vbuf;
            size_t keyoff = doff + r.pos;
            if (get_str(&r, NULL, 0, 0, &ks, &kn) != CTD_OK ||
                get_str(&r, NULL, 0, 1, &vs, &vn) != CTD_OK)
                FAIL(CTD_E_FORMAT, "table '%s': bad metadata entry %lu at 0x%lx", id,
                     (unsigned long)m, (unsigned long)keyoff);
            if (prev != NULL) {
                size_t mn = prevn < kn ? prevn : kn;
                int cmp = memcmp(prev, ks, mn);
                if (cmp > 0 || (cmp == 0 && prevn >= kn))
                    FAIL(CTD_E_FORMAT, "table '%s': metadata key %lu at 0x%lx not in strictly "
                         "increasing order", id, (unsigned long)m, (unsigned long)keyoff);
            }
            prev = ks;
            prevn = kn;
            kbuf = malloc(kn + 1);
            vbuf = malloc(vn + 1);
            if (kbuf == NULL || vbuf == NULL) {
                free(kbuf);
                free(vbuf);
                FAIL(CTD_E_NOMEM, "out of memory");
            }
            memcpy(kbuf, ks, kn);
            kbuf[kn] = '\0';
            memcpy(vbuf, vs, vn);
            vbuf[vn] = '\0';
            rc = ctd_table_meta_set(t, kbuf, vbuf);
            free(kbuf);
            free(vbuf);
            if (rc != CTD_OK)
                FAIL(rc, "table '%s': metadata entry %lu rejected", id, (unsigned long)m);
        }
    }
    if (r.pos != r.len)
        FAIL(CTD_E_FORMAT, "table '%s': %lu unexplained bytes at the end of the descriptor "
             "(offset 0x%lx)", id, (unsigned long)(r.len - r.pos), (unsigned long)(doff + r.pos));
    for (k = 0; k < (size_t)nvalues; k++) {
        const unsigned char *q = file + poff + esize * k;
        double v = dtype == CTD_F32 ? (double)rdf32(q) : rdf64(q);
        if (!isfinite(v))
            FAIL(CTD_E_VALUE, "table '%s': value %lu (offset 0x%lx) is not finite", id,
                 (unsigned long)k, (unsigned long)(poff + esize * k));
        if (enc[k % (size_t)nch] != CTD_ENC_IDENTITY && !(fabs(v) <= ENC_MAX_ABS))
            FAIL(CTD_E_VALUE, "table '%s': value %lu (offset 0x%lx) outside +-%.2f, where its "
                 "encoding would overflow", id, (unsigned long)k,
                 (unsigned long)(poff + esize * k), ENC_MAX_ABS);
        t->values[k] = v;
    }
out:
    for (i = 0; i < CTD_MAX_RANK; i++) {
        free(nodebuf[i]);
        free(relbuf[i]);
    }
    if (rc != CTD_OK) {
        ctd_table_free(t);
        return rc;
    }
    *out = t;
    return CTD_OK;
}

/* Checks that [off, off+size) lies inside [lo, len) without overflow. */
static int span_ok(uint64_t off, uint64_t size, uint64_t lo, uint64_t len)
{
    return off >= lo && off <= len && size <= len - off;
}

static int decode(ctd_file *f, const unsigned char *b, size_t len)
{
    char *why = f->detail;
    size_t whylen = sizeof f->detail;
    const ctd_limits *lim = &f->limits;
    uint32_t major, minor, count, hsize, dsize, i;
    uint64_t fsize, doff, maxb;
    ctd_table **tabs = NULL;
    int rc = CTD_OK;

    maxb = lim->max_file_bytes ? lim->max_file_bytes : ((uint64_t)4 << 30);
    if (len > maxb)
        FAIL(CTD_E_LIMIT, "input of %lu bytes above the limit %llu", (unsigned long)len,
             (unsigned long long)maxb);
    if (memcmp(b, MAGIC, len < 8 ? len : 8) != 0) {
        if (len >= 4 && memcmp(b, MAGIC, 4) == 0)
            FAIL(CTD_E_MAGIC, "magic at 0x4: line-ending bytes altered (file transferred in "
                 "text mode?)");
        FAIL(CTD_E_MAGIC, "magic at 0x0: not a ctd file");
    }
    if (len < HEADER_SIZE)
        FAIL(CTD_E_TRUNCATED, "file of %lu bytes ends inside the 64-byte header",
             (unsigned long)len);
    major = rd16(b + 8);
    minor = rd16(b + 10);
    if (major != CTD_FORMAT_MAJOR)
        FAIL(CTD_E_VERSION, "format version %u.%u at 0x8: this reader knows major %d",
             major, minor, CTD_FORMAT_MAJOR);
    if (rd32(b + 60) != crc32_of(b, 60))
        FAIL(CTD_E_CRC, "header CRC at 0x3c does not match");
    hsize = rd32(b + 12);
    fsize = rd64(b + 16);
    count = rd32(b + 24);
    doff = rd64(b + 32);
    dsize = rd32(b + 40);
    if (hsize != HEADER_SIZE)
        FAIL(CTD_E_FORMAT, "header size %u at 0xc, want 64", hsize);
    if (fsize > len)
        FAIL(CTD_E_TRUNCATED, "file size field says %llu bytes, input has %lu",
             (unsigned long long)fsize, (unsigned long)len);
    if (fsize < len)
        FAIL(CTD_E_FORMAT, "%lu bytes after the end the file size field (0x10) declares",
             (unsigned long)(len - fsize));
    if (rd32(b + 28) != 0)
        FAIL(CTD_E_FORMAT, "header flags at 0x1c: unknown bits 0x%08x", rd32(b + 28));
    for (i = 48; i < 60; i++)
        if (b[i] != 0)
            FAIL(CTD_E_FORMAT, "reserved header byte at 0x%x not zero", i);
    if (count == 0)
        FAIL(CTD_E_FORMAT, "table count at 0x18 is zero");
    if (count > (lim->max_tables ? lim->max_tables : 64u))
        FAIL(CTD_E_LIMIT, "table count %u at 0x18 above the limit", count);
    if (dsize != DIRENT_SIZE)
        FAIL(CTD_E_FORMAT, "directory entry size %u at 0x28, want 48", dsize);
    if (doff != HEADER_SIZE || !span_ok(doff, (uint64_t)count * DIRENT_SIZE, HEADER_SIZE, len))
        FAIL(CTD_E_FORMAT, "directory at 0x%llx with %u entries does not fit the file",
             (unsigned long long)doff, count);
    if (rd32(b + 44) != crc32_of(b + doff, (size_t)count * DIRENT_SIZE))
        FAIL(CTD_E_CRC, "directory CRC at 0x2c does not match");
    tabs = calloc(count, sizeof *tabs);
    if (tabs == NULL)
        FAIL(CTD_E_NOMEM, "out of memory");
    for (i = 0; i < count; i++) {
        const unsigned char *e = b + doff + (size_t)i * DIRENT_SIZE;
        uint64_t o1 = rd64(e), s1 = rd64(e + 8), o2 = rd64(e + 16), s2 = rd64(e + 24);
        uint64_t dir_end = doff + (uint64_t)count * DIRENT_SIZE;
        size_t eoff = (size_t)(doff + (uint64_t)i * DIRENT_SIZE);
        size_t j;
        if (rd64(e + 40) != 0)
            FAIL(CTD_E_FORMAT, "directory entry %u reserved field at 0x%lx not zero", i,
                 (unsigned long)(eoff + 40));
        if (!span_ok(o1, s1, dir_end, len) || !span_ok(o2, s2, dir_end, len))
            FAIL(CTD_E_FORMAT, "directory entry %u at 0x%lx: descriptor or payload outside the "
                 "file", i, (unsigned long)eoff);
        if (o1 % ALIGN != 0 || o2 % ALIGN != 0)
            FAIL(CTD_E_FORMAT, "directory entry %u at 0x%lx: offsets not 64-byte aligned", i,
                 (unsigned long)eoff);
        if (o2 < o1 + s1 && o1 < o2 + s2)
            FAIL(CTD_E_FORMAT, "directory entry %u at 0x%lx: descriptor and payload overlap", i,
                 (unsigned long)eoff);
        if (rd32(e + 32) != crc32_of(b + o1, (size_t)s1))
            FAIL(CTD_E_CRC, "table %u descriptor CRC (entry at 0x%lx) does not match", i,
                 (unsigned long)eoff);
        if (rd32(e + 36) != crc32_of(b + o2, (size_t)s2))
            FAIL(CTD_E_CRC, "table %u payload CRC (entry at 0x%lx) does not match", i,
                 (unsigned long)eoff);
        rc = decode_table(b, (size_t)o1, (size_t)s1, (size_t)o2, (size_t)s2, lim, (int)i,
                          minor, &tabs[i], why, whylen);
        if (rc != CTD_OK)
            goto out;
        for (j = 0; j < i; j++)
            if (strcmp(tabs[j]->id, tabs[i]->id) == 0)
                FAIL(CTD_E_FORMAT, "tables %lu and %u share the id '%s'", (unsigned long)j, i,
                     tabs[i]->id);
    }
    file_clear(f);
    f->tables = tabs;
    f->count = f->cap = count;
    f->detail[0] = '\0';
    return CTD_OK;
out:
    if (tabs != NULL) {
        size_t j;
        for (j = 0; j < count; j++)
            ctd_table_free(tabs[j]);
        free(tabs);
    }
    return rc;
}

int ctd_file_read_mem(ctd_file *f, const void *buf, size_t len)
{
    if (f == NULL)
        return CTD_E_INVAL;
    file_clear(f); /* ctd.h: on error the handle holds no tables */
    f->detail[0] = '\0';
    if (buf == NULL && len > 0) {
        ctd__say(f->detail, sizeof f->detail, "NULL buffer");
        return CTD_E_INVAL;
    }
    if (len == 0) {
        ctd__say(f->detail, sizeof f->detail, "empty input");
        return CTD_E_TRUNCATED;
    }
    return decode(f, buf, len);
}

int ctd_file_read(ctd_file *f, const char *path)
{
    FILE *fp;
    struct stat st;
    unsigned char *buf;
    uint64_t maxb;
    size_t len;
    int rc;
    if (f == NULL || path == NULL)
        return CTD_E_INVAL;
    file_clear(f);
    f->detail[0] = '\0';
    fp = fopen(path, "rb");
    if (fp == NULL) {
        ctd__say(f->detail, sizeof f->detail, "%s: %s", path, strerror(errno));
        return CTD_E_IO;
    }
    if (fstat(fileno(fp), &st) != 0 || !S_ISREG(st.st_mode)) {
        ctd__say(f->detail, sizeof f->detail, "%s: not a regular file", path);
        fclose(fp);
        return CTD_E_IO;
    }
    maxb = f->limits.max_file_bytes ? f->limits.max_file_bytes : ((uint64_t)4 << 30);
    if ((uint64_t)st.st_size > maxb || (uint64_t)st.st_size > SIZE_MAX) {
        ctd__say(f->detail, sizeof f->detail, "%s: %lld bytes above the limit", path,
                 (long long)st.st_size);
        fclose(fp);
        return CTD_E_LIMIT;
    }
    len = (size_t)st.st_size;
    if (len == 0) {
        fclose(fp);
        ctd__say(f->detail, sizeof f->detail, "%s: empty file", path);
        return CTD_E_TRUNCATED;
    }
    buf = malloc(len);
    if (buf == NULL) {
        fclose(fp);
        return CTD_E_NOMEM;
    }
    if (fread(buf, 1, len, fp) != len) {
        ctd__say(f->detail, sizeof f->detail, "%s: read error", path);
        free(buf);
        fclose(fp);
        return CTD_E_IO;
    }
    fclose(fp);
    rc = decode(f, buf, len);
    free(buf);
    return rc;
}
