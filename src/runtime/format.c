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
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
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
/* The minor version that introduced rank-5 tables (same rule). */
#define MINOR_RANK5 2u

static const unsigned char MAGIC[8] = {0x89, 'C', 'T', 'D', 0x0D, 0x0A, 0x1A, 0x0A};

/* ---- CRC-32 (zlib polynomial 0xEDB88320, reflected) --------------------- */

/* crc_table[i] = the CRC register after shifting byte i through it eight
 * times: c = c & 1 ? 0xEDB88320 ^ (c >> 1) : c >> 1.  Written out so that
 * it is immutable data, shared by every thread with no initialisation
 * (tests/test_format.c recomputes it from the polynomial). */
static const uint32_t crc_table[256] = {
    0x00000000u, 0x77073096u, 0xEE0E612Cu, 0x990951BAu, 0x076DC419u, 0x706AF48Fu,
    0xE963A535u, 0x9E6495A3u, 0x0EDB8832u, 0x79DCB8A4u, 0xE0D5E91Eu, 0x97D2D988u,
    0x09B64C2Bu, 0x7EB17CBDu, 0xE7B82D07u, 0x90BF1D91u, 0x1DB71064u, 0x6AB020F2u,
    0xF3B97148u, 0x84BE41DEu, 0x1ADAD47Du, 0x6DDDE4EBu, 0xF4D4B551u, 0x83D385C7u,
    0x136C9856u, 0x646BA8C0u, 0xFD62F97Au, 0x8A65C9ECu, 0x14015C4Fu, 0x63066CD9u,
    0xFA0F3D63u, 0x8D080DF5u, 0x3B6E20C8u, 0x4C69105Eu, 0xD56041E4u, 0xA2677172u,
    0x3C03E4D1u, 0x4B04D447u, 0xD20D85FDu, 0xA50AB56Bu, 0x35B5A8FAu, 0x42B2986Cu,
    0xDBBBC9D6u, 0xACBCF940u, 0x32D86CE3u, 0x45DF5C75u, 0xDCD60DCFu, 0xABD13D59u,
    0x26D930ACu, 0x51DE003Au, 0xC8D75180u, 0xBFD06116u, 0x21B4F4B5u, 0x56B3C423u,
    0xCFBA9599u, 0xB8BDA50Fu, 0x2802B89Eu, 0x5F058808u, 0xC60CD9B2u, 0xB10BE924u,
    0x2F6F7C87u, 0x58684C11u, 0xC1611DABu, 0xB6662D3Du, 0x76DC4190u, 0x01DB7106u,
    0x98D220BCu, 0xEFD5102Au, 0x71B18589u, 0x06B6B51Fu, 0x9FBFE4A5u, 0xE8B8D433u,
    0x7807C9A2u, 0x0F00F934u, 0x9609A88Eu, 0xE10E9818u, 0x7F6A0DBBu, 0x086D3D2Du,
    0x91646C97u, 0xE6635C01u, 0x6B6B51F4u, 0x1C6C6162u, 0x856530D8u, 0xF262004Eu,
    0x6C0695EDu, 0x1B01A57Bu, 0x8208F4C1u, 0xF50FC457u, 0x65B0D9C6u, 0x12B7E950u,
    0x8BBEB8EAu, 0xFCB9887Cu, 0x62DD1DDFu, 0x15DA2D49u, 0x8CD37CF3u, 0xFBD44C65u,
    0x4DB26158u, 0x3AB551CEu, 0xA3BC0074u, 0xD4BB30E2u, 0x4ADFA541u, 0x3DD895D7u,
    0xA4D1C46Du, 0xD3D6F4FBu, 0x4369E96Au, 0x346ED9FCu, 0xAD678846u, 0xDA60B8D0u,
    0x44042D73u, 0x33031DE5u, 0xAA0A4C5Fu, 0xDD0D7CC9u, 0x5005713Cu, 0x270241AAu,
    0xBE0B1010u, 0xC90C2086u, 0x5768B525u, 0x206F85B3u, 0xB966D409u, 0xCE61E49Fu,
    0x5EDEF90Eu, 0x29D9C998u, 0xB0D09822u, 0xC7D7A8B4u, 0x59B33D17u, 0x2EB40D81u,
    0xB7BD5C3Bu, 0xC0BA6CADu, 0xEDB88320u, 0x9ABFB3B6u, 0x03B6E20Cu, 0x74B1D29Au,
    0xEAD54739u, 0x9DD277AFu, 0x04DB2615u, 0x73DC1683u, 0xE3630B12u, 0x94643B84u,
    0x0D6D6A3Eu, 0x7A6A5AA8u, 0xE40ECF0Bu, 0x9309FF9Du, 0x0A00AE27u, 0x7D079EB1u,
    0xF00F9344u, 0x8708A3D2u, 0x1E01F268u, 0x6906C2FEu, 0xF762575Du, 0x806567CBu,
    0x196C3671u, 0x6E6B06E7u, 0xFED41B76u, 0x89D32BE0u, 0x10DA7A5Au, 0x67DD4ACCu,
    0xF9B9DF6Fu, 0x8EBEEFF9u, 0x17B7BE43u, 0x60B08ED5u, 0xD6D6A3E8u, 0xA1D1937Eu,
    0x38D8C2C4u, 0x4FDFF252u, 0xD1BB67F1u, 0xA6BC5767u, 0x3FB506DDu, 0x48B2364Bu,
    0xD80D2BDAu, 0xAF0A1B4Cu, 0x36034AF6u, 0x41047A60u, 0xDF60EFC3u, 0xA867DF55u,
    0x316E8EEFu, 0x4669BE79u, 0xCB61B38Cu, 0xBC66831Au, 0x256FD2A0u, 0x5268E236u,
    0xCC0C7795u, 0xBB0B4703u, 0x220216B9u, 0x5505262Fu, 0xC5BA3BBEu, 0xB2BD0B28u,
    0x2BB45A92u, 0x5CB36A04u, 0xC2D7FFA7u, 0xB5D0CF31u, 0x2CD99E8Bu, 0x5BDEAE1Du,
    0x9B64C2B0u, 0xEC63F226u, 0x756AA39Cu, 0x026D930Au, 0x9C0906A9u, 0xEB0E363Fu,
    0x72076785u, 0x05005713u, 0x95BF4A82u, 0xE2B87A14u, 0x7BB12BAEu, 0x0CB61B38u,
    0x92D28E9Bu, 0xE5D5BE0Du, 0x7CDCEFB7u, 0x0BDBDF21u, 0x86D3D2D4u, 0xF1D4E242u,
    0x68DDB3F8u, 0x1FDA836Eu, 0x81BE16CDu, 0xF6B9265Bu, 0x6FB077E1u, 0x18B74777u,
    0x88085AE6u, 0xFF0F6A70u, 0x66063BCAu, 0x11010B5Cu, 0x8F659EFFu, 0xF862AE69u,
    0x616BFFD3u, 0x166CCF45u, 0xA00AE278u, 0xD70DD2EEu, 0x4E048354u, 0x3903B3C2u,
    0xA7672661u, 0xD06016F7u, 0x4969474Du, 0x3E6E77DBu, 0xAED16A4Au, 0xD9D65ADCu,
    0x40DF0B66u, 0x37D83BF0u, 0xA9BCAE53u, 0xDEBB9EC5u, 0x47B2CF7Fu, 0x30B5FFE9u,
    0xBDBDF21Cu, 0xCABAC28Au, 0x53B39330u, 0x24B4A3A6u, 0xBAD03605u, 0xCDD70693u,
    0x54DE5729u, 0x23D967BFu, 0xB3667A2Eu, 0xC4614AB8u, 0x5D681B02u, 0x2A6F2B94u,
    0xB40BBE37u, 0xC30C8EA1u, 0x5A05DF1Bu, 0x2D02EF8Du
};

uint32_t ctd__crc32(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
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
        if (t->rank > 4 && minor < MINOR_RANK5)
            minor = MINOR_RANK5;
        for (k = 0; k < t->nvalues; k++) {
            double v = ctd__value(t, k);
            if (!isfinite(v) || (t->dtype == CTD_F32 && !isfinite((float)v)) ||
                (t->enc[k % (size_t)t->nch] != CTD_ENC_IDENTITY && !(fabs(v) <= ENC_MAX_ABS)))
                return CTD_E_VALUE;
        }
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
                wrf32(pl + 4 * k, (float)ctd__value(t, k));
        else
            for (k = 0; k < t->nvalues; k++)
                wrf64(pl + 8 * k, ctd__value(t, k));
        wr64(de, doff[i]);
        wr64(de + 8, dsz[i]);
        wr64(de + 16, poff[i]);
        wr64(de + 24, psz[i]);
        wr32(de + 32, ctd__crc32(buf + doff[i], dsz[i]));
        wr32(de + 36, ctd__crc32(pl, psz[i]));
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
    wr32(buf + 44, ctd__crc32(buf + HEADER_SIZE, DIRENT_SIZE * f->count));
    wr32(buf + 60, ctd__crc32(buf, 60));
    free(doff);
    *bufp = buf;
    *lenp = total;
    return CTD_OK;
}

/* The system's reason for errno e, thread safe (XSI strerror_r). */
static void sys_reason(int e, char *buf, size_t len)
{
    if (strerror_r(e, buf, len) != 0)
        snprintf(buf, len, "error %d", e);
}

/* The directory part of path for messages ("." when there is none). */
static void dir_of(const char *path, char *buf, size_t len)
{
    const char *slash = strrchr(path, '/');
    if (slash == NULL)
        snprintf(buf, len, ".");
    else if (slash == path)
        snprintf(buf, len, "/");
    else
        snprintf(buf, len, "%.*s", (int)(slash - path), path);
}

/* Creates a new temporary file beside path: path.tmp.PID.TAG.K, opened with
 * O_EXCL and mode 0666 so that the process's umask applies as it would to a
 * plain create (no umask() call: that is process-global state).  TAG is
 * the address of a variable on the calling thread's stack, so threads of
 * one process writing at once pick different names; K counts retries past
 * names left by earlier crashes.  Returns the descriptor or -1 (errno). */
static int open_temp(const char *path, char *tmp, size_t tmplen)
{
    int fd = -1, k, stack_tag = 0;
    for (k = 0; k < 100; k++) {
        snprintf(tmp, tmplen, "%s.tmp.%ld.%lx.%d", path, (long)getpid(),
                 (unsigned long)(uintptr_t)&stack_tag, k);
        fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
        if (fd >= 0 || errno != EEXIST)
            break;
    }
    return fd;
}

int ctd_file_write(const ctd_file *f, const char *path, char *detail, size_t detail_size)
{
    void *buf;
    size_t len, plen, tmplen, off;
    char *tmp, dir[256], why[128];
    const char *step = NULL;
    int fd, rc, e = 0;

    if (detail != NULL && detail_size > 0)
        detail[0] = '\0';
    if (f == NULL || path == NULL || *path == '\0') {
        ctd__say(detail, detail_size, "%s", f == NULL ? "NULL file" : "empty or NULL path");
        return CTD_E_INVAL;
    }
    rc = ctd_file_encode(f, &buf, &len);
    if (rc != CTD_OK) {
        ctd__say(detail, detail_size, "%s: nothing written: the tables do not encode (%s)",
                 path, ctd_strerror(rc));
        return rc;
    }
    plen = strlen(path);
    tmplen = plen + 64;
    tmp = malloc(tmplen);
    if (tmp == NULL) {
        free(buf);
        return CTD_E_NOMEM;
    }
    /* The temporary sits in the destination's directory so rename is atomic. */
    fd = open_temp(path, tmp, tmplen);
    if (fd < 0) {
        e = errno;
        dir_of(path, dir, sizeof dir);
        sys_reason(e, why, sizeof why);
        ctd__say(detail, detail_size, "%s: cannot create a file in directory '%s': %s", path,
                 dir, why);
        free(tmp);
        free(buf);
        return CTD_E_IO;
    }
    for (off = 0; off < len && step == NULL;) {
        ssize_t w = write(fd, (const char *)buf + off, len - off);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0) {
            e = w < 0 ? errno : EIO;
            step = "write";
        } else {
            off += (size_t)w;
        }
    }
    if (step == NULL && fsync(fd) != 0) {
        e = errno;
        step = "fsync";
    }
    if (close(fd) != 0 && step == NULL) {
        e = errno;
        step = "close";
    }
    if (step == NULL && rename(tmp, path) != 0) {
        e = errno;
        step = "rename";
    }
    rc = CTD_OK;
    if (step != NULL) {
        rc = CTD_E_IO;
        sys_reason(e, why, sizeof why);
        ctd__say(detail, detail_size, "%s: %s of %s failed: %s (nothing written)", path, step,
                 strcmp(step, "rename") == 0 ? "the finished temporary" : "the temporary", why);
        unlink(tmp);
    }
    free(tmp);
    free(buf);
    return rc;
}

int ctd_file_check_dir(const char *path, char *detail, size_t detail_size)
{
    char dir[4096], why[128];
    struct stat st;
    if (detail != NULL && detail_size > 0)
        detail[0] = '\0';
    if (path == NULL || *path == '\0') {
        ctd__say(detail, detail_size, "empty or NULL path");
        return CTD_E_INVAL;
    }
    dir_of(path, dir, sizeof dir);
    if (stat(dir, &st) != 0 || (S_ISDIR(st.st_mode) && access(dir, W_OK | X_OK) != 0)) {
        sys_reason(errno, why, sizeof why);
        ctd__say(detail, detail_size, "%s: cannot create a file in directory '%s': %s", path,
                 dir, why);
        return CTD_E_IO;
    }
    if (!S_ISDIR(st.st_mode)) {
        ctd__say(detail, detail_size, "%s: '%s' is not a directory", path, dir);
        return CTD_E_IO;
    }
    return CTD_OK;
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
    ctd_axis axes[CTD_MAX_RANK] = {{0}};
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
    /* Rank 5 is a 1.2 feature (as cubic axes are 1.1's, below). */
    if (rank > 4 && minor < MINOR_RANK5)
        FAIL(CTD_E_FORMAT, "table %d descriptor at 0x%lx: rank %d in a file of minor version "
             "%u (needs 1.%u)", ti, (unsigned long)(doff + 1), rank, minor, MINOR_RANK5);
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
    ctd__typed_prepare(t);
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
    /* The values as the file holds them: float for f32 (half the memory
     * of double, which the lookups' reads are bound by). */
    if ((rc = ctd__table_hold_native(t)) != CTD_OK)
        FAIL(rc, "out of memory");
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
        if (dtype == CTD_F32)
            ((float *)t->values)[k] = (float)v; /* exact: v came from a float */
        else
            ((double *)t->values)[k] = v;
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

/* Padding (section 10): every byte that no structure covers - between the
 * directory and the first descriptor, between a descriptor and its payload,
 * between tables - must be zero.  No CRC covers these bytes, so without this
 * check a damaged or smuggled byte there would go unnoticed.  The spans come
 * from the directory (already checked to lie inside the file), not from the
 * order a writer emits. */
static int check_padding(const unsigned char *b, size_t len, uint64_t dir_end, uint32_t count,
                         char *why, size_t whylen)
{
    uint64_t (*span)[2] = malloc(((size_t)count * 2 + 1) * sizeof *span);
    size_t n = 0, i, j;
    uint64_t pos = 0;
    int rc = CTD_OK;
    if (span == NULL)
        FAIL(CTD_E_NOMEM, "out of memory");
    span[n][0] = 0;
    span[n++][1] = dir_end;
    for (i = 0; i < count; i++) {
        const unsigned char *e = b + HEADER_SIZE + i * DIRENT_SIZE;
        span[n][0] = rd64(e);
        span[n++][1] = rd64(e) + rd64(e + 8);
        span[n][0] = rd64(e + 16);
        span[n++][1] = rd64(e + 16) + rd64(e + 24);
    }
    for (i = 1; i < n; i++) /* insertion sort by start: at most 2 x table count */
        for (j = i; j > 0 && span[j][0] < span[j - 1][0]; j--) {
            uint64_t t0 = span[j][0], t1 = span[j][1];
            span[j][0] = span[j - 1][0];
            span[j][1] = span[j - 1][1];
            span[j - 1][0] = t0;
            span[j - 1][1] = t1;
        }
    for (i = 0; i <= n; i++) {
        uint64_t end = i < n ? span[i][0] : len, k;
        for (k = pos; k < end; k++)
            if (b[k] != 0) {
                free(span);
                FAIL(CTD_E_FORMAT, "padding byte at 0x%llx not zero (no structure covers it)",
                     (unsigned long long)k);
            }
        if (i < n && span[i][1] > pos)
            pos = span[i][1];
    }
    free(span);
out:
    return rc;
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
    if (rd32(b + 60) != ctd__crc32(b, 60))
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
    if (rd32(b + 44) != ctd__crc32(b + doff, (size_t)count * DIRENT_SIZE))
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
        if (rd32(e + 32) != ctd__crc32(b + o1, (size_t)s1))
            FAIL(CTD_E_CRC, "table %u descriptor CRC (entry at 0x%lx) does not match", i,
                 (unsigned long)eoff);
        if (rd32(e + 36) != ctd__crc32(b + o2, (size_t)s2))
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
    if ((rc = check_padding(b, len, doff + (uint64_t)count * DIRENT_SIZE, count, why,
                            whylen)) != CTD_OK)
        goto out;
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
        char why[128];
        sys_reason(errno, why, sizeof why);
        ctd__say(f->detail, sizeof f->detail, "%s: %s", path, why);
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
