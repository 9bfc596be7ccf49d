/*
 * args.c - the small parsers behind ctdgen's options: numbers (with inf),
 * counts, warps "NAME[:A]", per-axis overrides
 * "[TABLE.]AXIS:lo=X,hi=Y,n=N,warp=NAME[:A]", and POSIX shell quoting of the
 * command line recorded in a table's metadata.  Everything here is pure
 * string work so it can be unit-tested (tests/test_cli_args.c).
 */
#include "cli/cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int ieq(const char *a, const char *b)
{
    for (; *a && *b; a++, b++) {
        char x = *a, y = *b;
        if (x >= 'A' && x <= 'Z')
            x = (char)(x - 'A' + 'a');
        if (y >= 'A' && y <= 'Z')
            y = (char)(y - 'A' + 'a');
        if (x != y)
            return 0;
    }
    return *a == *b;
}

int ctdcli_parse_double(const char *s, double *out)
{
    char *end;
    double v;
    if (s == NULL || out == NULL || *s == '\0')
        return -1;
    if (ieq(s, "inf") || ieq(s, "+inf") || ieq(s, "infinity") || ieq(s, "+infinity")) {
        *out = HUGE_VAL;
        return 0;
    }
    if (ieq(s, "-inf") || ieq(s, "-infinity")) {
        *out = -HUGE_VAL;
        return 0;
    }
    errno = 0;
    v = strtod(s, &end);
    if (end == s || *end != '\0' || isnan(v) || (errno == ERANGE && isinf(v)))
        return -1;
    *out = v;
    return 0;
}

int ctdcli_parse_size(const char *s, size_t *out)
{
    size_t v = 0;
    if (s == NULL || out == NULL || *s == '\0')
        return -1;
    for (; *s; s++) {
        size_t d;
        if (*s < '0' || *s > '9')
            return -1;
        d = (size_t)(*s - '0');
        if (v > ((size_t)-1 - d) / 10)
            return -1;
        v = v * 10 + d;
    }
    *out = v;
    return 0;
}

int ctdcli_parse_warp(const char *s, int *warp, double *a)
{
    char name[32];
    const char *colon;
    size_t len;
    int i;
    if (s == NULL || warp == NULL || a == NULL)
        return -1;
    colon = strchr(s, ':');
    len = colon ? (size_t)(colon - s) : strlen(s);
    if (len == 0 || len >= sizeof name)
        return -1;
    memcpy(name, s, len);
    name[len] = '\0';
    for (i = 0; i < (int)(CTDEXP_WARP_COUNT); i++) {
        if (!ieq(name, ctdexp_warp_name(i)))
            continue;
        if (i == CTD_WARP_LINEAR) {
            if (colon != NULL)
                return -1;
            *warp = i;
            *a = 0.0;
            return 0;
        }
        if (colon == NULL || ctdcli_parse_double(colon + 1, a) != 0 || !isfinite(*a))
            return -1;
        /* Domain of the parameter (ctd.h): rational, expinvpow, pow need a > 0. */
        if ((i == CTD_WARP_RATIONAL || i == CTD_WARP_EXPINVPOW || i == CTD_WARP_POW ||
             i == CTD_WARP_LOG1PSQ) &&
            !(*a > 0.0))
            return -1;
        *warp = i;
        return 0;
    }
    return -1;
}

static void errf(char *err, size_t errlen, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static void errf(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    if (err == NULL || errlen == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

static int valid_ident(const char *s, size_t len)
{
    size_t i;
    if (len == 0)
        return 0;
    for (i = 0; i < len; i++) {
        char ch = s[i];
        if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
              (ch >= '0' && ch <= '9') || ch == '_'))
            return 0;
    }
    return 1;
}

int ctdcli_parse_axis(const char *spec, ctdcli_axis_opt *out, char *err, size_t errlen)
{
    const char *colon, *dot, *p;
    size_t nlen;
    unsigned seen = 0;
    ctdcli_axis_opt o;

    memset(&o, 0, sizeof o);
    o.lo = o.hi = NAN;
    o.n = 0;
    o.warp = -1;
    o.warp_a = 0.0;
    if (spec == NULL || out == NULL) {
        errf(err, errlen, "missing --axis value");
        return -1;
    }
    colon = strchr(spec, ':');
    if (colon == NULL || colon[1] == '\0') {
        errf(err, errlen, "--axis '%s': expected [TABLE.]AXIS:key=value,...", spec);
        return -1;
    }
    dot = memchr(spec, '.', (size_t)(colon - spec));
    if (dot != NULL) {
        size_t tlen = (size_t)(dot - spec);
        if (!valid_ident(spec, tlen) || tlen >= sizeof o.table) {
            errf(err, errlen, "--axis '%s': bad table name", spec);
            return -1;
        }
        memcpy(o.table, spec, tlen);
        o.table[tlen] = '\0';
        spec = dot + 1;
    }
    nlen = (size_t)(colon - spec);
    if (!valid_ident(spec, nlen) || nlen >= sizeof o.name) {
        errf(err, errlen, "--axis: bad axis name '%.*s'", (int)nlen, spec);
        return -1;
    }
    memcpy(o.name, spec, nlen);
    o.name[nlen] = '\0';

    p = colon + 1;
    while (*p) {
        static const char *const keys[] = {"lo", "hi", "n", "warp", "interp"};
        char key[16], val[64];
        const char *eq = strchr(p, '='), *comma;
        size_t klen, vlen, ki;
        if (eq == NULL) {
            errf(err, errlen, "--axis %s: expected key=value at '%s'", o.name, p);
            return -1;
        }
        klen = (size_t)(eq - p);
        comma = strchr(eq + 1, ',');
        vlen = comma ? (size_t)(comma - eq - 1) : strlen(eq + 1);
        if (klen == 0 || klen >= sizeof key || vlen == 0 || vlen >= sizeof val) {
            errf(err, errlen, "--axis %s: bad key=value at '%s'", o.name, p);
            return -1;
        }
        memcpy(key, p, klen);
        key[klen] = '\0';
        memcpy(val, eq + 1, vlen);
        val[vlen] = '\0';
        /* A key given twice is a mistake: keeping the last would hide it. */
        for (ki = 0; ki < sizeof keys / sizeof keys[0]; ki++)
            if (strcmp(key, keys[ki]) == 0) {
                if (seen & (1u << ki)) {
                    errf(err, errlen, "--axis %s: %s given twice", o.name, key);
                    return -1;
                }
                seen |= 1u << ki;
            }
        if (strcmp(key, "lo") == 0 || strcmp(key, "hi") == 0) {
            double v;
            if (ctdcli_parse_double(val, &v) != 0) {
                errf(err, errlen, "--axis %s: %s='%s' is not a number", o.name, key, val);
                return -1;
            }
            if (key[0] == 'l')
                o.lo = v;
            else
                o.hi = v;
        } else if (strcmp(key, "n") == 0) {
            if (ctdcli_parse_size(val, &o.n) != 0 || o.n == 0) {
                errf(err, errlen, "--axis %s: n='%s' is not a positive count", o.name, val);
                return -1;
            }
        } else if (strcmp(key, "warp") == 0) {
            if (ctdcli_parse_warp(val, &o.warp, &o.warp_a) != 0) {
                errf(err, errlen,
                     "--axis %s: bad warp '%s' (linear, log:A, reciprocal:A, rational:A, "
                     "expinvpow:A, pow:A, log1psq:A, neglog:A)", o.name, val);
                return -1;
            }
        } else if (strcmp(key, "interp") == 0) {
            if (strcmp(val, "linear") == 0)
                o.interp = 1;
            else if (strcmp(val, "cubic") == 0)
                o.interp = 3;
            else {
                errf(err, errlen, "--axis %s: interp='%s' (linear or cubic)", o.name, val);
                return -1;
            }
        } else {
            errf(err, errlen, "--axis %s: unknown key '%s' (lo, hi, n, warp, interp)", o.name,
                 key);
            return -1;
        }
        p = comma ? comma + 1 : eq + 1 + vlen;
        if (comma != NULL && *p == '\0') {
            errf(err, errlen, "--axis %s: trailing ','", o.name);
            return -1;
        }
    }
    if (!isnan(o.lo) && !isnan(o.hi) && !(o.lo <= o.hi)) {
        errf(err, errlen, "--axis %s: lo > hi", o.name);
        return -1;
    }
    if (!isnan(o.lo) && !isnan(o.hi) && o.lo == o.hi && o.n > 1) {
        errf(err, errlen, "--axis %s: lo == hi needs n=1", o.name);
        return -1;
    }
    if (isinf(o.lo) && o.lo > 0) {
        errf(err, errlen, "--axis %s: lo cannot be +inf", o.name);
        return -1;
    }
    *out = o;
    return 0;
}

void ctdcli_axis_merge(ctdcli_axis_opt *dst, const ctdcli_axis_opt *src)
{
    if (!isnan(src->lo))
        dst->lo = src->lo;
    if (!isnan(src->hi))
        dst->hi = src->hi;
    if (src->n > 0)
        dst->n = src->n;
    if (src->warp >= 0) {
        dst->warp = src->warp;
        dst->warp_a = src->warp_a;
    }
    if (src->interp != 0)
        dst->interp = src->interp;
}

static int append(char **buf, size_t *len, size_t *cap, const char *s, size_t n)
{
    if (*len + n + 1 > *cap) {
        size_t ncap = *cap ? *cap : 64;
        char *nb;
        while (*len + n + 1 > ncap)
            ncap *= 2;
        nb = realloc(*buf, ncap);
        if (nb == NULL)
            return -1;
        *buf = nb;
        *cap = ncap;
    }
    memcpy(*buf + *len, s, n);
    *len += n;
    (*buf)[*len] = '\0';
    return 0;
}

int ctdcli_append(char **buf, size_t *len, size_t *cap, const char *s)
{
    return append(buf, len, cap, s, strlen(s));
}

int ctdcli_append_quoted(char **buf, size_t *len, size_t *cap, const char *s)
{
    const char *q;
    int safe = *s != '\0';
    for (q = s; *q; q++) {
        char ch = *q;
        if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
              (ch >= '0' && ch <= '9') || strchr("_@%+=:,./-", ch) != NULL)) {
            safe = 0;
            break;
        }
    }
    if (safe)
        return append(buf, len, cap, s, strlen(s));
    if (append(buf, len, cap, "'", 1) != 0)
        return -1;
    for (q = s; *q; q++) {
        if (*q == '\'') {
            if (append(buf, len, cap, "'\\''", 4) != 0)
                return -1;
        } else if (append(buf, len, cap, q, 1) != 0) {
            return -1;
        }
    }
    return append(buf, len, cap, "'", 1);
}
