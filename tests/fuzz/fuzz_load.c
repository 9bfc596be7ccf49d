/*
 * fuzz_load.c - libFuzzer target for the loader (`make fuzz`, `make
 * fuzz-run`), also driven by tests/fuzz/replay.c in `make test`.
 *
 * Feeds the input to ctd_file_read_mem.  A rejected input must leave the
 * handle empty with a pinned status code and a detail.  An accepted one must
 * hold consistent tables: every lookup (at the nodes, between them, outside
 * the range, at +-inf and NaN) returns finite values with flags only for
 * existing axes, batch and single lookups agree, and encoding, re-reading and
 * re-encoding reproduce the same tables and the same bytes.  Any violation
 * calls abort(), which the fuzzer and the replay driver report.  Each input
 * is tried twice: as given, and with its CRC-32s recomputed, so that random
 * mutations get past the checksums to the structural checks behind them.
 */
#include "ctd.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAXPTS 64

static void fail(const char *why)
{
    fprintf(stderr, "fuzz_load: invariant violated: %s\n", why);
    abort();
}

static void check(int ok, const char *why)
{
    if (!ok)
        fail(why);
}

/* Lookups at a spread of points; returns nothing, aborts on a violation. */
static void probe(const ctd_table *t)
{
    static double pts[MAXPTS * CTD_MAX_RANK], outs[MAXPTS * CTD_MAX_CHANNELS];
    static unsigned flags[MAXPTS];
    ctd_axis ax[CTD_MAX_RANK] = {{0}};
    int rank = ctd_table_rank(t), nch = ctd_table_nchannels(t), d, c;
    size_t k, npts = 0, prod = 1;
    unsigned allowed;

    check(rank >= 1 && rank <= CTD_MAX_RANK, "rank");
    check(nch >= 1 && nch <= CTD_MAX_CHANNELS, "channel count");
    for (d = 0; d < rank; d++) {
        check(ctd_table_axis(t, d, &ax[d]) == CTD_OK, "axis");
        check(ax[d].n >= 1, "node count");
        check(ax[d].clamp_lo <= ax[d].clamp_hi, "clamp order");
        prod *= ax[d].n;
    }
    check(ctd_table_value_count(t) == prod * (size_t)nch, "value count");
    for (k = 0; k < ctd_table_value_count(t); k++) {
        double v = NAN;
        check(ctd_table_values_copy(t, k, 1, &v) == CTD_OK && isfinite(v),
              "stored value not finite");
    }
    for (c = 0; c < nch; c++) {
        int e = ctd_table_encoding(t, c);
        check(ctd_table_channel(t, c) != NULL &&
                  ctd_table_channel_index(t, ctd_table_channel(t, c)) == c,
              "channel names");
        check(e == CTD_ENC_IDENTITY || e == CTD_ENC_LOG1M || e == CTD_ENC_LOG, "encoding");
    }
    allowed = (1u << rank) - 1u;
    for (k = 0; k < MAXPTS; k++) {
        for (d = 0; d < rank; d++) {
            const double *n = ax[d].nodes;
            size_t m = ax[d].n, j = (k * 7 + (size_t)d * 3) % m;
            double x;
            switch ((k + (size_t)d) % 8) {
            case 0: x = n[j]; break;
            case 1: x = j + 1 < m ? 0.5 * (n[j] + n[j + 1]) : n[j]; break;
            case 2: x = n[0] - 1.0; break;
            case 3: x = n[m - 1] * 2.0 + 1.0; break;
            case 4: x = INFINITY; break;
            case 5: x = -INFINITY; break;
            case 6: x = ax[d].clamp_lo; break;
            default: x = k == 7 ? NAN : ax[d].clamp_hi; break;
            }
            pts[npts * (size_t)rank + (size_t)d] = x;
        }
        npts++;
    }
    (void)ctd_table_eval_batch(t, npts, pts, outs, flags);
    for (k = 0; k < npts; k++) {
        double one[CTD_MAX_CHANNELS];
        unsigned f1 = 0;
        int rc = ctd_table_eval(t, pts + k * (size_t)rank, one, &f1);
        int has_nan = 0;
        for (d = 0; d < rank; d++)
            has_nan |= isnan(pts[k * (size_t)rank + (size_t)d]);
        check(rc == (has_nan ? CTD_E_INVAL : CTD_OK), "eval status");
        check(f1 == flags[k], "batch flags differ from single");
        check(has_nan ? f1 == CTD_CLAMP_INVALID : (f1 & ~allowed) == 0, "flag bits");
        for (c = 0; c < nch; c++) {
            check(isfinite(one[c]), "lookup not finite");
            check(memcmp(&one[c], &outs[k * (size_t)nch + (size_t)c], sizeof one[c]) == 0,
                  "batch value differs from single");
            if (has_nan)
                check(one[c] == 0.0, "NaN point not zeroed");
        }
    }
}

static void same_table(const ctd_table *a, const ctd_table *b)
{
    int d;
    size_t k;
    check(strcmp(ctd_table_id(a), ctd_table_id(b)) == 0, "id");
    check(ctd_table_dtype(a) == ctd_table_dtype(b), "dtype");
    check(ctd_table_rank(a) == ctd_table_rank(b), "rank");
    check(ctd_table_nchannels(a) == ctd_table_nchannels(b), "channels");
    for (d = 0; d < ctd_table_nchannels(a); d++)
        check(ctd_table_encoding(a, d) == ctd_table_encoding(b, d), "encodings");
    check(ctd_table_value_count(a) == ctd_table_value_count(b), "value count");
    for (k = 0; k < ctd_table_value_count(a); k++) {
        double va = NAN, vb = NAN;
        check(ctd_table_values_copy(a, k, 1, &va) == CTD_OK &&
                  ctd_table_values_copy(b, k, 1, &vb) == CTD_OK &&
                  memcmp(&va, &vb, sizeof va) == 0,
              "values");
    }
    for (d = 0; d < ctd_table_rank(a); d++) {
        ctd_axis x = {0}, y = {0};
        ctd_table_axis(a, d, &x);
        ctd_table_axis(b, d, &y);
        check(x.n == y.n && x.warp == y.warp && x.rel_n == y.rel_n &&
                  x.rel_axis == y.rel_axis && strcmp(x.name, y.name) == 0 &&
                  strcmp(x.unit, y.unit) == 0,
              "axis description");
        check(memcmp(x.nodes, y.nodes, x.n * sizeof(double)) == 0, "nodes");
        check(memcmp(&x.clamp_lo, &y.clamp_lo, sizeof(double)) == 0 &&
                  memcmp(&x.clamp_hi, &y.clamp_hi, sizeof(double)) == 0,
              "clamp range");
    }
    check(ctd_table_meta_count(a) == ctd_table_meta_count(b), "metadata count");
    for (k = 0; k < ctd_table_meta_count(a); k++) {
        const char *ka, *va, *kb, *vb;
        ctd_table_meta_at(a, k, &ka, &va);
        ctd_table_meta_at(b, k, &kb, &vb);
        check(strcmp(ka, kb) == 0 && strcmp(va, vb) == 0, "metadata");
    }
}

/* CRC-32 (zlib), bit by bit. */
static uint32_t crc32_of(const unsigned char *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    int k;
    for (i = 0; i < n; i++) {
        c ^= p[i];
        for (k = 0; k < 8; k++)
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
    }
    return ~c;
}

static uint64_t le(const unsigned char *p, int n)
{
    uint64_t v = 0;
    while (n-- > 0)
        v = (v << 8) | p[n];
    return v;
}

static void put_le32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)v;
    p[1] = (unsigned char)(v >> 8);
    p[2] = (unsigned char)(v >> 16);
    p[3] = (unsigned char)(v >> 24);
}

/* Rewrites every CRC whose span lies inside the buffer (spec sections 3-4),
 * so that mutations reach the checks behind the checksums.  Returns 0 if
 * the buffer has no header to fix. */
static int fix_crcs(unsigned char *b, size_t n)
{
    uint64_t count, i;
    if (n < 64)
        return 0;
    count = le(b + 24, 4);
    if (count <= (n - 64) / 48) {
        for (i = 0; i < count; i++) {
            unsigned char *e = b + 64 + 48 * i;
            uint64_t o1 = le(e, 8), s1 = le(e + 8, 8), o2 = le(e + 16, 8), s2 = le(e + 24, 8);
            if (o1 <= n && s1 <= n - o1)
                put_le32(e + 32, crc32_of(b + o1, (size_t)s1));
            if (o2 <= n && s2 <= n - o2)
                put_le32(e + 36, crc32_of(b + o2, (size_t)s2));
        }
        put_le32(b + 44, crc32_of(b + 64, (size_t)(48 * count)));
    }
    put_le32(b + 60, crc32_of(b, 60));
    return 1;
}

static void one_input(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    unsigned char *copy;
    one_input(data, size);
    /* Second pass with consistent checksums. */
    copy = malloc(size ? size : 1);
    if (copy != NULL) {
        memcpy(copy, data, size);
        if (fix_crcs(copy, size) && memcmp(copy, data, size) != 0)
            one_input(copy, size);
        free(copy);
    }
    return 0;
}

static void one_input(const uint8_t *data, size_t size)
{
    ctd_file *f = ctd_file_new(), *g;
    void *b1 = NULL, *b2 = NULL;
    size_t n1 = 0, n2 = 0, i;
    int rc;
    if (f == NULL)
        return;
    rc = ctd_file_read_mem(f, data, size);
    if (rc != CTD_OK) {
        check(rc < 0 && rc >= CTD_E_VALUE && rc != CTD_E_INVAL, "status code");
        check(ctd_file_count(f) == 0, "tables left after a failed read");
        check(ctd_file_detail(f)[0] != '\0' || rc == CTD_E_NOMEM, "no detail");
        ctd_file_free(f);
        return;
    }
    check(ctd_file_count(f) >= 1, "no tables");
    for (i = 0; i < ctd_file_count(f); i++) {
        const ctd_table *t = ctd_file_at(f, i);
        probe(t);
        check(ctd_file_get(f, ctd_table_id(t)) == t, "ids not unique");
    }
    /* Encode, re-read, re-encode: same tables, same bytes. */
    rc = ctd_file_encode(f, &b1, &n1);
    check(rc == CTD_OK, "encode of a file that was read");
    g = ctd_file_new();
    if (g != NULL) {
        check(ctd_file_read_mem(g, b1, n1) == CTD_OK, "re-read of the encoding");
        check(ctd_file_count(g) == ctd_file_count(f), "table count after re-read");
        for (i = 0; i < ctd_file_count(f); i++)
            same_table(ctd_file_at(f, i), ctd_file_at(g, i));
        check(ctd_file_encode(g, &b2, &n2) == CTD_OK, "second encode");
        check(n1 == n2 && memcmp(b1, b2, n1) == 0, "re-encoding not byte-identical");
        ctd_file_free(g);
    }
    free(b1);
    free(b2);
    ctd_file_free(f);
}
