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
        return REJECT(CTD_E_INVAL, "NULL table id (use \"g1\", \"renorm\" or \"conv\")");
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
    if (strcmp(id, "g1") == 0)
        rc = ctd__gen_g1(&o, out);
    else if (strcmp(id, "renorm") == 0)
        rc = ctd__gen_renorm(&o, out);
    else if (strcmp(id, "conv") == 0)
        rc = ctd__gen_conv(&o, out);
    else
        return REJECT(CTD_E_NOTFOUND, "no table \"%s\" (use \"g1\", \"renorm\" or \"conv\")",
                      id);
    if (rc != CTD_OK && o.detail != NULL && o.detail_size > 0 && o.detail[0] == '\0')
        ctd__gen_say(&o, "%s", ctd_strerror(rc));
    return rc;
}
#undef REJECT
