/*
 * fallback.c - the typed lookups with flags (ctd_g1_eval, ctd_renorm_eval,
 * ctd_conv_eval): the runtime's table lookups, answered by the direct
 * evaluators where the query clamps and CTD_FALLBACK_DIRECT asks for it;
 * and ctd_direct_evaluators(), the table of direct evaluators that the
 * runtime's BRDF uses when it is handed one.
 */
#include "ctd.h"

#include <stddef.h>

int ctd_g1_eval(const ctd_table *g1, double p, double t, unsigned flags, double *out,
                unsigned *clamped)
{
    unsigned cl = 0;
    int rc = ctd_g1_lookup(g1, p, t, out, &cl);
    if (clamped != NULL)
        *clamped = cl;
    if (rc == CTD_OK && cl != 0 && (flags & CTD_FALLBACK_DIRECT) != 0) {
        rc = ctd_g1_direct(t, p, out);
        if (rc != CTD_OK)
            *out = 0.0;
    }
    return rc;
}

int ctd_renorm_eval(const ctd_table *renorm, double sin_theta, double b_over_lambda,
                    double c, unsigned flags, double *out, unsigned *clamped)
{
    unsigned cl = 0;
    int rc = ctd_renorm_lookup(renorm, sin_theta, b_over_lambda, c, out, &cl);
    if (clamped != NULL)
        *clamped = cl;
    if (rc == CTD_OK && cl != 0 && (flags & CTD_FALLBACK_DIRECT) != 0)
        return ctd_sigma_rel2(sin_theta, b_over_lambda, c, 0.0, out);
    return rc;
}

int ctd_conv_eval(const ctd_table *conv, double p, double beta, double c, double u,
                  unsigned flags, double out[3], unsigned *clamped)
{
    unsigned cl = 0;
    int rc = ctd_conv_lookup(conv, p, beta, c, u, out, &cl);
    if (clamped != NULL)
        *clamped = cl;
    if (rc == CTD_OK && cl != 0 && (flags & CTD_FALLBACK_DIRECT) != 0) {
        double r = 0.0;
        int has_resid = ctd_table_channel_index(conv, "resid") >= 0;
        /* the fit the table holds (its "method"; tables without one: exact) */
        const char *method = ctd_table_meta_get(conv, "method");
        rc = ctd_conv_fit(p, beta, c, u, method != NULL ? method : "exact", &out[0], &out[1], &r);
        if (rc != CTD_OK) {
            out[0] = out[1] = out[2] = 0.0;
            return rc;
        }
        out[2] = has_resid ? r : 0.0;
    }
    return rc;
}

static const ctd_direct direct_evaluators = {
    sizeof(ctd_direct), ctd_g1_direct, ctd_g1_lambda, ctd_sigma_rel2,
    ctd_conv_direct,    ctd_conv_fit,
};

const ctd_direct *ctd_direct_evaluators(void)
{
    return &direct_evaluators;
}
