/*
 * lobe.c - table "lobe": the diffraction lobe tabulated over theta_h
 * (ctd_lobe_lookup, ctd_lobe_q) and its mesh coordinate (runtime/lobe.h).
 *
 * A conv table holds a two-parameter fit of C(theta_h) per (p, beta, c, u);
 * the lobe table holds C itself, as ln(C N(p)/beta^2) at 48 values of a mesh
 * coordinate q in [0, 1] whose nodes follow C's features (the peak, the
 * NDF's edge, the horizon), read back by the table's cubic rule in
 * (p, beta, c, u, q).  docs/conv.md gives the form's error against the exact
 * convolution and the tables' certificates.
 */
#include "runtime/lobe.h"
#include "runtime/table_impl.h"

#include <math.h>
#include <string.h>

#define HALF_PI 1.57079632679489661923

void ctd__lobe_pbc_make(ctd__lobe_pbc *k, double p, double beta, double c)
{
    double wd = beta * exp(log(log(2.0)) / (2.0 * p));
    k->wd2 = wd * wd;
    k->kc = 0.5 * sqrt(exp2(2.0 / (c + 1.0)) - 1.0);
    k->te = atan(beta);
    k->ae2 = (k->te / (2.0 * p)) * (k->te / (2.0 * p));
}

void ctd__lobe_mesh_make(ctd__lobe_mesh *m, const ctd__lobe_pbc *k, double u)
{
    double s = 0.5 / (u > 1e-9 ? u : 1e-9), ws = s * 2.0 * k->kc, w2 = k->wd2 + ws * ws;
    double fh;
    m->w = sqrt(w2) * (HALF_PI / sqrt(w2 + HALF_PI * HALF_PI));
    m->te = k->te;
    m->we = sqrt(k->ae2 + s * s);
    m->ete = CTD__LOBE_KE * log1p(m->te / m->we) +
             CTD__LOBE_KH * log1p(HALF_PI / CTD__LOBE_WH);
    fh = log1p(HALF_PI / m->w) + CTD__LOBE_KE * log1p((HALF_PI - m->te) / m->we) + m->ete;
    m->ifh = 1.0 / fh;
}

double ctd__lobe_q(const ctd__lobe_mesh *m, double t)
{
    double d = t - m->te, e = CTD__LOBE_KE * log1p(fabs(d) / m->we);
    double f = log1p(t / m->w) - CTD__LOBE_KH * log1p((HALF_PI - t) / CTD__LOBE_WH) + m->ete +
               (d >= 0.0 ? e : -e);
    double q = f * m->ifh;
    return q > 0.0 ? (q < 1.0 ? q : 1.0) : 0.0;
}

double ctd__lobe_theta(const ctd__lobe_mesh *m, double q)
{
    double lo = 0.0, hi = HALF_PI;
    int i;
    for (i = 0; i < 64; i++) {
        double x = 0.5 * (lo + hi);
        if (ctd__lobe_q(m, x) < q)
            lo = x;
        else
            hi = x;
    }
    return 0.5 * (lo + hi);
}

int ctd_lobe_q(double p, double beta, double c, double u, double theta_h, double *q)
{
    ctd__lobe_pbc k;
    ctd__lobe_mesh m;
    if (q == NULL)
        return CTD_E_INVAL;
    *q = 0.0;
    if (!(p > 0.0) || !(beta > 0.0) || !(c > 1.0) || !(u >= 0.0) || !isfinite(p) ||
        !isfinite(beta) || !isfinite(c) || !isfinite(u) || !(theta_h >= 0.0) ||
        !(theta_h <= HALF_PI))
        return CTD_E_DOMAIN;
    ctd__lobe_pbc_make(&k, p, beta, c);
    ctd__lobe_mesh_make(&m, &k, u);
    *q = ctd__lobe_q(&m, theta_h);
    return CTD_OK;
}

int ctd__lobe_table_ok(const ctd_table *t)
{
    return t != NULL && strcmp(t->id, "lobe") == 0 && t->rank == 5 &&
           ctd_table_channel_index(t, CTD__LOBE_CHANNEL) >= 0;
}

int ctd_lobe_lookup(const ctd_table *lobe, double p, double beta, double c, double u,
                    double theta_h, double *out, unsigned *clamped)
{
    double x[5], v[CTD_MAX_CHANNELS];
    unsigned bits = 0, tb = 0;
    ctd__lobe_pbc k;
    ctd__lobe_mesh m;
    int d, rc;

    if (clamped != NULL)
        *clamped = 0;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (!ctd__lobe_table_ok(lobe))
        return lobe == NULL || strcmp(lobe->id, "lobe") != 0 || lobe->rank != 5
                   ? CTD_E_INVAL
                   : CTD_E_NOTFOUND;
    x[0] = p;
    x[1] = beta;
    x[2] = c;
    x[3] = u;
    /* the mesh is that of the clamped point, as the values are */
    for (d = 0; d < 4; d++) {
        const ctd__axis_impl *a = &lobe->axes[d];
        if (!(x[d] >= a->clamp_lo)) {
            x[d] = a->clamp_lo;
            bits |= 1u << d;
        } else if (x[d] > a->clamp_hi) {
            x[d] = a->clamp_hi;
            bits |= 1u << d;
        }
    }
    if (!(theta_h >= 0.0)) {
        theta_h = 0.0;
        bits |= 1u << 4;
    } else if (theta_h > HALF_PI) {
        theta_h = HALF_PI;
        bits |= 1u << 4;
    }
    ctd__lobe_pbc_make(&k, x[0], x[1], x[2]);
    ctd__lobe_mesh_make(&m, &k, x[3]);
    x[4] = ctd__lobe_q(&m, theta_h);
    rc = ctd_table_eval(lobe, x, v, &tb);
    if (rc == CTD_OK) {
        double r = exp(v[ctd_table_channel_index(lobe, CTD__LOBE_CHANNEL)]);
        *out = isfinite(r) ? r : 0.0;
    }
    if (clamped != NULL)
        *clamped = bits | tb;
    return rc;
}
