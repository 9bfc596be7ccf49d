/*
 * scene.c - the scene file of `ctdgen --scene` (format: docs/scene.md) and
 * the parameter box its materials reach.
 *
 * A scene lists materials (beta, p, sigma_s, b, c and eta/k or albedo) and
 * the wavelengths the renderer samples.  Over all angles and listed
 * wavelengths lambda (docs/physics.md):
 *   g1     is looked up at (p, t = beta tan theta), t in [0, inf);
 *   renorm at (sin theta_d in [0, 1], B = b/lambda, c), only for materials
 *          with sigma_s > 0 (sigma_s = 0 means A_spec = 1: no diffraction);
 *   conv   at (p, beta, c, u = B cos theta_d), u in [0, max B].
 * So the box is: p over every material for g1; B in [min b / max lambda,
 * max b / min lambda], c, p and beta over the diffracting materials.
 */
#include "cli/cli.h"

#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define LINE_MAX_LEN 1024

typedef struct parser {
    const char *fname;
    int line;
    char *err;
    size_t errlen;
} parser;

static int fail(parser *ps, const char *field, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;
static int fail(parser *ps, const char *field, const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (ps->err != NULL && ps->errlen > 0) {
        if (field != NULL)
            snprintf(ps->err, ps->errlen, "%s:%d: field '%s': %s", ps->fname, ps->line,
                     field, msg);
        else
            snprintf(ps->err, ps->errlen, "%s:%d: %s", ps->fname, ps->line, msg);
    }
    return -1;
}

static char *trim(char *s)
{
    char *e;
    while (*s == ' ' || *s == '\t' || *s == '\r')
        s++;
    e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r'))
        *--e = '\0';
    return s;
}

/* One number with an optional length unit: "0.5", "0.5um", "500nm",
 * "500 nm".  is_length allows (and converts) the suffix to micrometres. */
static int parse_num(parser *ps, const char *field, char *tok, int is_length, double *out)
{
    char *t = trim(tok);
    size_t n = strlen(t);
    double scale = 1.0;
    if (n == 0)
        return fail(ps, field, "missing value");
    if (n > 2 && (strcmp(t + n - 2, "nm") == 0 || strcmp(t + n - 2, "um") == 0)) {
        if (!is_length)
            return fail(ps, field, "'%s': this field has no unit", t);
        scale = t[n - 2] == 'n' ? 1e-3 : 1.0;
        t[n - 2] = '\0';
        t = trim(t);
    }
    if (ctdcli_parse_double(t, out) != 0 || !isfinite(*out))
        return fail(ps, field, "'%s' is not a finite number", t);
    *out *= scale;
    return 0;
}

/* "X" or "LO .. HI" into r[2]. */
static int parse_range(parser *ps, const char *field, char *val, int is_length, double r[2])
{
    char *dots = strstr(val, "..");
    if (dots == NULL) {
        if (parse_num(ps, field, val, is_length, &r[0]) != 0)
            return -1;
        r[1] = r[0];
        return 0;
    }
    *dots = '\0';
    if (parse_num(ps, field, val, is_length, &r[0]) != 0 ||
        parse_num(ps, field, dots + 2, is_length, &r[1]) != 0)
        return -1;
    if (!(r[0] <= r[1]))
        return fail(ps, field, "range %g .. %g is empty (lo > hi)", r[0], r[1]);
    return 0;
}

/* Comma- or blank-separated list. */
static int parse_list(parser *ps, const char *field, char *val, int is_length,
                      double *out, size_t max, size_t *count)
{
    size_t n = 0;
    char *p = val;
    for (;;) {
        char *start, *end;
        char saved;
        while (*p == ' ' || *p == '\t' || *p == ',')
            p++;
        if (*p == '\0')
            break;
        start = p;
        while (*p && *p != ',' && *p != ' ' && *p != '\t')
            p++;
        end = p;
        /* "500 nm": a bare unit token belongs to the previous number. */
        if (n > 0 && is_length && (end - start == 2) &&
            (strncmp(start, "nm", 2) == 0 || strncmp(start, "um", 2) == 0)) {
            if (start[0] == 'n')
                out[n - 1] *= 1e-3;
            continue;
        }
        if (n == max)
            return fail(ps, field, "more than %lu values", (unsigned long)max);
        saved = *end;
        *end = '\0';
        if (parse_num(ps, field, start, is_length, &out[n]) != 0)
            return -1;
        *end = saved;
        n++;
    }
    if (n == 0)
        return fail(ps, field, "missing value");
    *count = n;
    return 0;
}

enum {
    F_BETA = 1, F_P = 2, F_SIGMA = 4, F_B = 8, F_C = 16, F_ETA = 32, F_K = 64, F_ALBEDO = 128
};

typedef struct matstate {
    unsigned seen;
    int line[8];
} matstate;

static int bit_index(unsigned bit)
{
    int i = 0;
    while ((bit >> i) != 1u)
        i++;
    return i;
}

/* Checks a finished material: required fields, domains, list lengths. */
static int check_material(parser *ps, const ctdcli_material *m, const matstate *st,
                          size_t n_wl)
{
    static const struct { unsigned bit; const char *name; } req[] = {
        {F_BETA, "beta"}, {F_P, "p"}, {F_SIGMA, "sigma_s"}};
    size_t i;
    int saved = ps->line;
    ps->line = m->line;
    for (i = 0; i < sizeof req / sizeof req[0]; i++)
        if (!(st->seen & req[i].bit))
            return fail(ps, req[i].name, "material '%s' has no %s", m->name, req[i].name);
    if (m->sigma_s[1] > 0.0) {
        if (!(st->seen & F_B))
            return fail(ps, "b", "material '%s' has sigma_s > 0 but no b", m->name);
        if (!(st->seen & F_C))
            return fail(ps, "c", "material '%s' has sigma_s > 0 but no c", m->name);
    }
    if (!(st->seen & (F_ETA | F_ALBEDO)))
        return fail(ps, "eta", "material '%s' needs eta (and k) or albedo", m->name);
    if ((st->seen & F_ALBEDO) && (st->seen & (F_ETA | F_K))) {
        ps->line = st->line[bit_index(F_ALBEDO)];
        return fail(ps, "albedo", "give either eta/k or albedo, not both");
    }
    if ((st->seen & F_K) && !(st->seen & F_ETA)) {
        ps->line = st->line[bit_index(F_K)];
        return fail(ps, "k", "k without eta");
    }
    {
        static const struct { unsigned bit; const char *name; } lists[] = {
            {F_ETA, "eta"}, {F_K, "k"}, {F_ALBEDO, "albedo"}};
        for (i = 0; i < 3; i++) {
            size_t cnt = i == 0 ? m->n_eta : i == 1 ? m->n_k : m->n_albedo;
            if (!(st->seen & lists[i].bit) || cnt == 1)
                continue;
            if (cnt != n_wl) {
                ps->line = st->line[bit_index(lists[i].bit)];
                return fail(ps, lists[i].name,
                            "%lu values but the scene lists %lu wavelengths (give 1 or %lu)",
                            (unsigned long)cnt, (unsigned long)n_wl, (unsigned long)n_wl);
            }
        }
    }
    ps->line = saved;
    return 0;
}

static int set_field(parser *ps, ctdcli_material *m, matstate *st, const char *key, char *val)
{
    static const struct { const char *name; unsigned bit; } fields[] = {
        {"beta", F_BETA}, {"p", F_P}, {"sigma_s", F_SIGMA}, {"b", F_B}, {"c", F_C},
        {"eta", F_ETA}, {"k", F_K}, {"albedo", F_ALBEDO}};
    unsigned bit = 0;
    size_t i, cnt = 0;
    double *r = NULL;
    for (i = 0; i < sizeof fields / sizeof fields[0]; i++)
        if (strcmp(key, fields[i].name) == 0)
            bit = fields[i].bit;
    if (bit == 0)
        return fail(ps, key, "unknown material field (beta, p, sigma_s, b, c, eta, k, albedo)");
    if (st->seen & bit)
        return fail(ps, key, "given twice in material '%s' (first on line %d)", m->name,
                    st->line[bit_index(bit)]);
    st->seen |= bit;
    st->line[bit_index(bit)] = ps->line;
    switch (bit) {
    case F_BETA: r = m->beta; break;
    case F_P: r = m->p; break;
    case F_SIGMA: r = m->sigma_s; break;
    case F_B: r = m->b; break;
    case F_C: r = m->c; break;
    default: break;
    }
    if (r != NULL) {
        int is_len = bit == F_SIGMA || bit == F_B;
        if (parse_range(ps, key, val, is_len, r) != 0)
            return -1;
        switch (bit) {
        case F_BETA:
            if (!(r[0] > 0.0))
                return fail(ps, key, "beta must be > 0");
            break;
        case F_P:
            if (!(r[0] >= 0.05 && r[1] <= 5.0))
                return fail(ps, key, "p must lie in [0.05, 5] (the range ctd's g1 covers)");
            break;
        case F_SIGMA:
            if (!(r[0] >= 0.0))
                return fail(ps, key, "sigma_s must be >= 0");
            break;
        case F_B:
            if (!(r[0] > 0.0))
                return fail(ps, key, "b must be > 0");
            break;
        case F_C:
            if (!(r[0] > 1.0))
                return fail(ps, key, "c must be > 1");
            break;
        default: break;
        }
        return 0;
    }
    if (bit == F_ETA) {
        if (parse_list(ps, key, val, 0, m->eta, CTDCLI_MAX_WAVELENGTHS, &cnt) != 0)
            return -1;
        m->n_eta = cnt;
        for (i = 0; i < cnt; i++)
            if (!(m->eta[i] > 0.0))
                return fail(ps, key, "eta must be > 0");
    } else if (bit == F_K) {
        if (parse_list(ps, key, val, 0, m->k, CTDCLI_MAX_WAVELENGTHS, &cnt) != 0)
            return -1;
        m->n_k = cnt;
        for (i = 0; i < cnt; i++)
            if (!(m->k[i] >= 0.0))
                return fail(ps, key, "k must be >= 0");
    } else {
        if (parse_list(ps, key, val, 0, m->albedo, CTDCLI_MAX_WAVELENGTHS, &cnt) != 0)
            return -1;
        m->n_albedo = cnt;
        for (i = 0; i < cnt; i++)
            if (!(m->albedo[i] >= 0.0 && m->albedo[i] <= 1.0))
                return fail(ps, key, "albedo must lie in [0, 1]");
    }
    return 0;
}

void ctdcli_scene_free(ctdcli_scene *sc)
{
    if (sc == NULL)
        return;
    free(sc->mat);
    memset(sc, 0, sizeof *sc);
}

int ctdcli_scene_parse(const char *text, size_t len, const char *fname,
                       ctdcli_scene *sc, char *err, size_t errlen)
{
    parser ps;
    size_t pos = 0, cap = 0;
    int section = 0; /* 0 none, 1 scene, 2 material */
    int wl_line = 0, scene_seen = 0;
    matstate *st = NULL;
    ctdcli_material *cur = NULL;

    ps.fname = fname ? fname : "<scene>";
    ps.line = 0;
    ps.err = err;
    ps.errlen = errlen;
    if (err != NULL && errlen > 0)
        err[0] = '\0';
    memset(sc, 0, sizeof *sc);
    if (text == NULL)
        return fail(&ps, NULL, "no text");

    while (pos < len) {
        char buf[LINE_MAX_LEN + 2], *line, *hash, *eq;
        size_t e = pos, n;
        while (e < len && text[e] != '\n')
            e++;
        n = e - pos;
        ps.line++;
        if (n > LINE_MAX_LEN) {
            fail(&ps, NULL, "line longer than %d bytes", LINE_MAX_LEN);
            goto bad;
        }
        memcpy(buf, text + pos, n);
        buf[n] = '\0';
        pos = e < len ? e + 1 : e;
        if (memchr(buf, '\0', n) != NULL) {
            fail(&ps, NULL, "NUL byte in line");
            goto bad;
        }
        hash = strchr(buf, '#');
        if (hash != NULL)
            *hash = '\0';
        line = trim(buf);
        if (*line == '\0')
            continue;
        if (*line == '[') {
            char *close = strchr(line, ']'), *word;
            if (close == NULL || trim(close + 1)[0] != '\0') {
                fail(&ps, NULL, "section header must be [scene] or [material NAME]");
                goto bad;
            }
            *close = '\0';
            word = trim(line + 1);
            if (strcmp(word, "scene") == 0) {
                if (scene_seen) {
                    fail(&ps, NULL, "second [scene] section");
                    goto bad;
                }
                scene_seen = 1;
                section = 1;
                continue;
            }
            if (strncmp(word, "material", 8) == 0 && (word[8] == ' ' || word[8] == '\t')) {
                char *name = trim(word + 8);
                size_t i, nl = strlen(name);
                if (nl == 0 || nl >= sizeof cur->name) {
                    fail(&ps, "name", "material name must have 1 to %d characters",
                         (int)sizeof cur->name - 1);
                    goto bad;
                }
                for (i = 0; i < nl; i++) {
                    char ch = name[i];
                    if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') ||
                          (ch >= '0' && ch <= '9') || ch == '_' || ch == '-' || ch == '.')) {
                        fail(&ps, "name", "'%s': use letters, digits, '_', '-', '.'", name);
                        goto bad;
                    }
                }
                for (i = 0; i < sc->n_mat; i++)
                    if (strcmp(sc->mat[i].name, name) == 0) {
                        fail(&ps, "name", "material '%s' already defined on line %d", name,
                             sc->mat[i].line);
                        goto bad;
                    }
                if (sc->n_mat == cap) {
                    size_t ncap = cap ? cap * 2 : 8;
                    ctdcli_material *nm = realloc(sc->mat, ncap * sizeof *nm);
                    matstate *ns = realloc(st, ncap * sizeof *ns);
                    if (nm != NULL)
                        sc->mat = nm;
                    if (ns != NULL)
                        st = ns;
                    if (nm == NULL || ns == NULL) {
                        fail(&ps, NULL, "out of memory");
                        goto bad;
                    }
                    cap = ncap;
                }
                cur = &sc->mat[sc->n_mat];
                memset(cur, 0, sizeof *cur);
                memset(&st[sc->n_mat], 0, sizeof st[0]);
                memcpy(cur->name, name, nl + 1);
                cur->line = ps.line;
                sc->n_mat++;
                section = 2;
                continue;
            }
            fail(&ps, NULL, "unknown section [%s] (expected [scene] or [material NAME])", word);
            goto bad;
        }
        eq = strchr(line, '=');
        if (eq == NULL) {
            fail(&ps, NULL, "expected 'key = value'");
            goto bad;
        }
        *eq = '\0';
        {
            char *key = trim(line), *val = trim(eq + 1);
            if (*key == '\0') {
                fail(&ps, NULL, "missing key before '='");
                goto bad;
            }
            if (*val == '\0') {
                fail(&ps, key, "missing value");
                goto bad;
            }
            if (section == 0) {
                fail(&ps, key, "outside any section (start with [scene] or [material NAME])");
                goto bad;
            }
            if (section == 1) {
                if (strcmp(key, "wavelengths") != 0) {
                    fail(&ps, key, "unknown scene field (wavelengths)");
                    goto bad;
                }
                if (wl_line != 0) {
                    fail(&ps, key, "given twice (first on line %d)", wl_line);
                    goto bad;
                }
                wl_line = ps.line;
                if (parse_list(&ps, key, val, 1, sc->wl, CTDCLI_MAX_WAVELENGTHS, &sc->n_wl) != 0)
                    goto bad;
                {
                    size_t i;
                    for (i = 0; i < sc->n_wl; i++)
                        if (!(sc->wl[i] >= 0.01 && sc->wl[i] <= 100.0)) {
                            fail(&ps, key, "%g um is not a wavelength in [0.01, 100] um",
                                 sc->wl[i]);
                            goto bad;
                        }
                }
                continue;
            }
            if (set_field(&ps, cur, &st[sc->n_mat - 1], key, val) != 0)
                goto bad;
        }
    }
    ps.line++;
    if (sc->n_mat == 0) {
        fail(&ps, NULL, "no [material NAME] section");
        goto bad;
    }
    {
        size_t i;
        int diffracting = 0;
        for (i = 0; i < sc->n_mat; i++) {
            if (check_material(&ps, &sc->mat[i], &st[i], sc->n_wl) != 0)
                goto bad;
            if (sc->mat[i].sigma_s[1] > 0.0)
                diffracting = 1;
        }
        if (sc->n_wl == 0) {
            for (i = 0; i < sc->n_mat; i++)
                if (sc->mat[i].n_eta > 1 || sc->mat[i].n_k > 1 || sc->mat[i].n_albedo > 1)
                    break;
            if (diffracting || i < sc->n_mat) {
                ps.line = 1;
                fail(&ps, "wavelengths",
                     "no [scene] wavelengths, but %s",
                     diffracting ? "a material has sigma_s > 0 (diffraction depends on lambda)"
                                 : "a material lists spectral values");
                goto bad;
            }
        }
    }
    free(st);
    return 0;
bad:
    free(st);
    ctdcli_scene_free(sc);
    return -1;
}

int ctdcli_scene_load(const char *path, ctdcli_scene *sc, char *err, size_t errlen)
{
    FILE *fp = fopen(path, "rb");
    char *text;
    size_t len = 0, cap = 4096;
    int rc;
    memset(sc, 0, sizeof *sc);
    if (fp == NULL) {
        snprintf(err, errlen, "%s: cannot open scene file", path);
        return -1;
    }
    text = malloc(cap);
    while (text != NULL) {
        size_t got = fread(text + len, 1, cap - len, fp);
        len += got;
        if (len < cap)
            break;
        if (cap >= ((size_t)1 << 24)) {
            free(text);
            text = NULL;
            break;
        }
        {
            char *nt = realloc(text, cap * 2);
            if (nt == NULL) {
                free(text);
                text = NULL;
                break;
            }
            text = nt;
            cap *= 2;
        }
    }
    if (text == NULL || ferror(fp)) {
        fclose(fp);
        free(text);
        snprintf(err, errlen, "%s: cannot read scene file (or larger than 16 MiB)", path);
        return -1;
    }
    fclose(fp);
    rc = ctdcli_scene_parse(text, len, path, sc, err, errlen);
    free(text);
    return rc;
}

static void widen(double r[2], double lo, double hi)
{
    if (lo < r[0])
        r[0] = lo;
    if (hi > r[1])
        r[1] = hi;
}

int ctdcli_scene_ranges_of(const ctdcli_scene *sc, ctdcli_scene_ranges *r)
{
    size_t i;
    double wl_min = HUGE_VAL, wl_max = 0.0;
    memset(r, 0, sizeof *r);
    if (sc == NULL || sc->n_mat == 0)
        return -1;
    for (i = 0; i < sc->n_wl; i++) {
        if (sc->wl[i] < wl_min)
            wl_min = sc->wl[i];
        if (sc->wl[i] > wl_max)
            wl_max = sc->wl[i];
    }
    r->g1_p[0] = r->conv_p[0] = r->conv_beta[0] = HUGE_VAL;
    r->renorm_b[0] = r->renorm_c[0] = HUGE_VAL;
    r->g1_p[1] = r->conv_p[1] = r->conv_beta[1] = -HUGE_VAL;
    r->renorm_b[1] = r->renorm_c[1] = -HUGE_VAL;
    for (i = 0; i < sc->n_mat; i++) {
        const ctdcli_material *m = &sc->mat[i];
        widen(r->g1_p, m->p[0], m->p[1]);
        if (!(m->sigma_s[1] > 0.0))
            continue;
        r->n_diffracting++;
        widen(r->conv_p, m->p[0], m->p[1]);
        widen(r->conv_beta, m->beta[0], m->beta[1]);
        widen(r->renorm_c, m->c[0], m->c[1]);
        /* B = b / lambda is smallest for the shortest b at the longest lambda. */
        widen(r->renorm_b, m->b[0] / wl_max, m->b[1] / wl_min);
    }
    r->need_g1 = 1;
    if (r->n_diffracting > 0) {
        r->need_renorm = r->need_conv = 1;
        r->renorm_sin[0] = 0.0;
        r->renorm_sin[1] = 1.0;
        r->conv_c[0] = r->renorm_c[0];
        r->conv_c[1] = r->renorm_c[1];
        /* u = B cos theta_d reaches 0 at grazing theta_d = pi/2. */
        r->conv_u[0] = 0.0;
        r->conv_u[1] = r->renorm_b[1];
    } else {
        r->conv_p[0] = r->conv_p[1] = r->conv_beta[0] = r->conv_beta[1] = 0.0;
        r->renorm_b[0] = r->renorm_b[1] = r->renorm_c[0] = r->renorm_c[1] = 0.0;
    }
    return 0;
}

static size_t put(ctdcli_axis_opt *out, size_t k, size_t max, const char *id,
                  const char *name, const double r[2])
{
    ctdcli_axis_opt *o;
    if (k >= max)
        return k;
    o = &out[k];
    memset(o, 0, sizeof *o);
    snprintf(o->table, sizeof o->table, "%s", id);
    snprintf(o->name, sizeof o->name, "%s", name);
    o->lo = r[0];
    o->hi = r[1];
    o->n = r[0] == r[1] ? 1 : 0; /* a single value needs a single node */
    o->warp = -1;
    o->warp_a = 0.0;
    return k + 1;
}

size_t ctdcli_scene_overrides(const ctdcli_scene_ranges *r, const char *id,
                              ctdcli_axis_opt *out, size_t max)
{
    size_t k = 0;
    if (strcmp(id, "g1") == 0 && r->need_g1) {
        k = put(out, k, max, id, "p", r->g1_p);
    } else if (strcmp(id, "renorm") == 0 && r->need_renorm) {
        k = put(out, k, max, id, "sin_theta", r->renorm_sin);
        k = put(out, k, max, id, "b", r->renorm_b);
        k = put(out, k, max, id, "c", r->renorm_c);
    } else if (strcmp(id, "conv") == 0 && r->need_conv) {
        k = put(out, k, max, id, "p", r->conv_p);
        k = put(out, k, max, id, "beta", r->conv_beta);
        k = put(out, k, max, id, "c", r->conv_c);
        k = put(out, k, max, id, "u", r->conv_u);
    }
    return k;
}
