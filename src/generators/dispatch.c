/*
 * dispatch.c - ctd_generate: checks the options a caller gives, then hands
 * them to the generator of the table asked for (gen_g1.c, gen_renorm.c,
 * gen_conv.c).  It sits above them and the plumbing of generate.c, so no
 * generator depends on it.
 */
#include "generators/generate.h"

#include <stddef.h>
#include <stdio.h>
#include <string.h>

void ctd_gen_opts_init(ctd_gen_opts *o)
{
    if (o == NULL)
        return;
    memset(o, 0, sizeof *o);
    o->size = sizeof *o;
}

/* Says why on the caller's detail (o may be the caller's own options: its
 * detail buffer is the output) and returns rc. */
#define REJECT(rc, ...) (ctd__gen_say(&o, __VA_ARGS__), (rc))

/* The tables, their axes (every range's) and methods (the default first):
 * the one list that ctd_generate checks overrides against and that
 * ctd_gen_axes / ctd_gen_methods give to the CLI and the bindings. */
static const char *const ids[] = {"g1", "renorm", "conv", "lobe", NULL};
static const struct {
    const char *axes[6];
    const char *methods[4];
} tables[] = {/* in the order of ids */
              {{"p", "t", NULL}, {"direct", NULL}},
              {{"sin_theta", "b", "c", NULL}, {"exact", NULL}},
              {{"p", "beta", "beta_rel", "c", "u", NULL}, {"energy", "exact", "hp17", NULL}},
              {{"p", "beta", "c", "u", "q", NULL}, {"exact", NULL}}};

static int table_index(const char *id)
{
    int i;
    for (i = 0; id != NULL && ids[i] != NULL; i++)
        if (strcmp(ids[i], id) == 0)
            return i;
    return -1;
}

const char *const *ctd_gen_tables(void)
{
    return ids;
}

const char *const *ctd_gen_axes(const char *id)
{
    int i = table_index(id);
    return i < 0 ? NULL : tables[i].axes;
}

const char *const *ctd_gen_methods(const char *id)
{
    int i = table_index(id);
    return i < 0 ? NULL : tables[i].methods;
}

/* Every override must name an axis of the table, once, with an
 * interpolation order the format has: a misspelt name would otherwise leave
 * the preset unchanged without a word.  CTD_E_NOTFOUND for an unknown name,
 * CTD_E_INVAL for the rest; an unknown table id is left to the dispatch. */
static int check_override_names(const char *id, const ctd_gen_opts *op)
{
    ctd_gen_opts o = *op; /* REJECT writes through o's detail buffer */
    size_t j, k;
    int i = table_index(id);
    if (i < 0)
        return CTD_OK;
    for (k = 0; k < o.n_overrides; k++) {
        const ctd_axis_override *ov = ctd__override_at(&o, k);
        for (j = 0; tables[i].axes[j] != NULL; j++)
            if (strcmp(tables[i].axes[j], ov->name) == 0)
                break;
        if (tables[i].axes[j] == NULL) {
            char list[64];
            size_t len = 0;
            list[0] = '\0';
            for (j = 0; tables[i].axes[j] != NULL; j++)
                len += (size_t)snprintf(list + len, sizeof list - len, "%s%s", j ? ", " : "",
                                        tables[i].axes[j]);
            return REJECT(CTD_E_NOTFOUND, "override %zu: table %s has no axis \"%s\" (its axes: "
                          "%s)", k, id, ov->name, list);
        }
        for (j = 0; j < k; j++)
            if (strcmp(ctd__override_at(&o, j)->name, ov->name) == 0)
                return REJECT(CTD_E_INVAL, "overrides %zu and %zu both name axis \"%s\"", j, k,
                              ov->name);
        if (ov->interp != 0 && ov->interp != 1 && ov->interp != 3)
            return REJECT(CTD_E_INVAL, "override of axis \"%s\": interp = %d (use 0, 1 "
                          "linear or 3 cubic)", ov->name, ov->interp);
    }
    return CTD_OK;
}

int ctd_generate(const char *id, const ctd_gen_opts *opts, ctd_table **out)
{
    ctd_gen_opts o;
    size_t i;
    int rc;
    ctd_gen_opts_init(&o);
    if (opts != NULL && opts->size >= offsetof(ctd_gen_opts, detail_size) + sizeof(size_t) &&
        opts->size <= sizeof o) {
        o.detail = opts->detail;
        o.detail_size = opts->detail_size;
        if (o.detail != NULL && o.detail_size > 0)
            o.detail[0] = '\0';
    }
    if (out == NULL)
        return REJECT(CTD_E_INVAL, "NULL output pointer");
    *out = NULL;
    if (id == NULL)
        return REJECT(CTD_E_INVAL, "NULL table id (use \"g1\", \"renorm\", \"conv\" or \"lobe\")");
    if (opts != NULL) {
        if (opts->size < sizeof(size_t) || opts->size > sizeof o)
            return REJECT(CTD_E_INVAL, "opts->size = %zu: set it to sizeof(ctd_gen_opts) (%zu)",
                          opts->size, sizeof o);
        memcpy(&o, opts, opts->size);
        o.size = sizeof o;
    }
    if (o.dtype == 0)
        o.dtype = CTD_F64;
    if (o.dtype != CTD_F32 && o.dtype != CTD_F64)
        return REJECT(CTD_E_INVAL, "dtype %d: use CTD_F32 (1) or CTD_F64 (2)", o.dtype);
    if (o.threads < 0)
        return REJECT(CTD_E_INVAL, "threads = %d: use 0 (every CPU) or a positive count",
                      o.threads);
    if (!(o.tol >= 0.0) || o.tol > 1.0)
        return REJECT(CTD_E_INVAL, "tol = %g: use 0 (the preset's) or a target in (0, 1]", o.tol);
    if ((o.flags & ~CTD_GEN_PLAN) != 0)
        return REJECT(CTD_E_INVAL, "flags = %#x: use 0 or CTD_GEN_PLAN (1)", o.flags);
    if (o.cert_points != 0 && (o.cert_points < CTD__CERT_MIN || o.cert_points > CTD__CERT_MAX))
        return REJECT(CTD_E_INVAL, "cert_points = %zu: use 0 (the table's preset) or %u to %u "
                      "points (conv's and lobe's certificates record a median and a 99th "
                      "percentile, which fewer than %u points do not estimate; every point "
                      "is held in memory)",
                      o.cert_points, CTD__CERT_MIN, CTD__CERT_MAX, CTD__CERT_MIN);
    if (o.n_overrides > 0 && o.overrides == NULL)
        return REJECT(CTD_E_INVAL, "n_overrides = %zu with a NULL overrides array",
                      o.n_overrides);
    if (o.override_size != 0 && o.override_size < sizeof(ctd_axis_override))
        return REJECT(CTD_E_INVAL, "override_size = %zu: use 0 or sizeof(ctd_axis_override)",
                      o.override_size);
    for (i = 0; i < o.n_overrides; i++)
        if (ctd__override_at(&o, i)->name == NULL)
            return REJECT(CTD_E_INVAL, "override %zu has no axis name", i);
    if (o.range != NULL && strcmp(o.range, "hp17") != 0 &&
        strcmp(o.range, "default") != 0 && strcmp(o.range, "compact") != 0)
        return REJECT(CTD_E_INVAL, "range \"%s\": use \"default\", \"compact\" or \"hp17\"",
                      o.range);
    if ((rc = check_override_names(id, &o)) != CTD_OK)
        return rc;
    if (strcmp(id, "g1") == 0)
        rc = ctd__gen_g1(&o, out);
    else if (strcmp(id, "renorm") == 0)
        rc = ctd__gen_renorm(&o, out);
    else if (strcmp(id, "conv") == 0)
        rc = ctd__gen_conv(&o, out);
    else if (strcmp(id, "lobe") == 0)
        rc = ctd__gen_lobe(&o, out);
    else
        return REJECT(CTD_E_NOTFOUND, "no table \"%s\" (use \"g1\", \"renorm\", \"conv\" or \"lobe\")",
                      id);
    if (rc != CTD_OK && o.detail != NULL && o.detail_size > 0 && o.detail[0] == '\0')
        ctd__gen_say(&o, "%s", ctd_strerror(rc));
    return rc;
}
#undef REJECT
