/*
 * typed.c - the typed lookups of the runtime: one table of a known kind,
 * named arguments, table values only (ctd_g1_lookup, ctd_renorm_lookup,
 * ctd_conv_lookup).  Built on the generic lookup of table.c
 * (ctd__typed_eval), which checks the table's kind and channels.
 */
#include "runtime/table_impl.h"

#include <stddef.h>

int ctd_g1_lookup(const ctd_table *g1, double p, double t, double *out, unsigned *clamped)
{
    double x[2];
    if (out == NULL) {
        if (clamped != NULL)
            *clamped = 0;
        return CTD_E_INVAL;
    }
    x[0] = p;
    x[1] = t;
    return ctd__typed_eval(g1, CTD__KIND_G1, x, out, clamped);
}

int ctd_renorm_lookup(const ctd_table *renorm, double sin_theta, double b_over_lambda,
                      double c, double *out, unsigned *clamped)
{
    double x[3];
    if (clamped != NULL)
        *clamped = 0;
    if (out == NULL)
        return CTD_E_INVAL;
    x[0] = sin_theta;
    x[1] = b_over_lambda;
    x[2] = c;
    return ctd__typed_eval(renorm, CTD__KIND_RENORM, x, out, clamped);
}

int ctd_conv_lookup(const ctd_table *conv, double p, double beta, double c, double u,
                    double out[3], unsigned *clamped)
{
    double x[4];
    if (clamped != NULL)
        *clamped = 0;
    if (out == NULL)
        return CTD_E_INVAL;
    x[0] = p;
    x[1] = beta;
    x[2] = c;
    x[3] = u;
    return ctd__typed_eval(conv, CTD__KIND_CONV, x, out, clamped);
}
