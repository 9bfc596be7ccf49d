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

unsigned ctd__lobe_clamp(const ctd_table *t, double *x, int n)
{
    unsigned bits = 0;
    int d;
    for (d = 0; d < n; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        if (!(x[d] >= a->clamp_lo)) {
            x[d] = a->clamp_lo;
            bits |= 1u << d;
        } else if (x[d] > a->clamp_hi) {
            x[d] = a->clamp_hi;
            bits |= 1u << d;
        }
    }
    return bits;
}

/* acc[4 a + b] += the (p, beta, c) stencil's weighted values at u node a
 * and q node b of the stencils from base, and the range of those values
 * into *lo, *hi; called with mq = 4, s4 = 1 and F32 constant for the
 * shipped tables' contiguous float32 rows of 4 q values. */
static CTD__INLINE void lobe_rows(const void *values, const double *cw, const size_t *coff,
                                  int n, size_t base, int mu, int mq, size_t s3, size_t s4,
                                  double *acc, double *lo, double *hi, const int F32)
{
    double lo4[4] = {HUGE_VAL, HUGE_VAL, HUGE_VAL, HUGE_VAL};
    double hi4[4] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    int d, a, b;
    for (d = 0; d < n; d++) {
        size_t o = coff[d] + base;
        const double wj = cw[d];
        for (a = 0; a < mu; a++, o += s3) {
            double *ac = acc + 4 * a;
            for (b = 0; b < mq; b++) {
                double y = ctd__ld(values, o + (size_t)b * s4, F32);
                ac[b] += wj * y;
                lo4[b] = y < lo4[b] ? y : lo4[b];
                hi4[b] = y > hi4[b] ? y : hi4[b];
            }
        }
    }
    for (b = 0; b < 4; b++) {
        *lo = lo4[b] < *lo ? lo4[b] : *lo;
        *hi = hi4[b] > *hi ? hi4[b] : *hi;
    }
}

/* The table's cubic rule written out for the lobe table's layout (channel
 * identity-encoded, no relative axis): the (p, beta, c) stencil's up to 64
 * points times the 4 x 4 (u, q) nodes, q the last axis so that each row of
 * 4 q values is contiguous, limited to the range of the stored values over
 * the whole stencil (tables with a cubic axis, spec 7.2).  The value of
 * ctd_table_eval, the sums in another order.  x: p, beta, c, u clamped. */
static double lobe_rule(const ctd_table *t, int ch, const double *x, double q, const int F32)
{
    ctd__stencil st[5];
    double cw[64], acc[16] = {0.0}, vlo = HUGE_VAL, vhi = -HUGE_VAL, r = 0.0;
    size_t coff[64], base;
    const size_t s3 = t->stride[3], s4 = t->stride[4];
    int n = 0, a, b, e, d;
    for (d = 0; d < 4; d++)
        ctd__axis_stencil_inline(&t->axes[d], x[d], &st[d]);
    ctd__axis_stencil_inline(&t->axes[4], q, &st[4]);
    for (a = 0; a < st[0].m; a++)
        for (b = 0; b < st[1].m; b++)
            for (e = 0; e < st[2].m; e++) {
                cw[n] = st[0].wt[a] * st[1].wt[b] * st[2].wt[e];
                coff[n] = (st[0].j0 + (size_t)a) * t->stride[0] +
                          (st[1].j0 + (size_t)b) * t->stride[1] +
                          (st[2].j0 + (size_t)e) * t->stride[2];
                n++;
            }
    base = st[3].j0 * s3 + st[4].j0 * s4 + (size_t)ch;
    if (F32 && st[4].m == 4 && s4 == 1)
        lobe_rows(t->values, cw, coff, n, base, st[3].m, 4, s3, 1, acc, &vlo, &vhi, 1);
    else
        lobe_rows(t->values, cw, coff, n, base, st[3].m, st[4].m, s3, s4, acc, &vlo, &vhi, F32);
    for (a = 0; a < st[3].m; a++)
        for (b = 0; b < st[4].m; b++)
            r += st[3].wt[a] * st[4].wt[b] * acc[4 * a + b];
    if (t->any_cubic) {
        if (!(r >= vlo))
            r = vlo;
        if (r > vhi)
            r = vhi;
    }
    return r;
}

int ctd__lobe_eval(const ctd_table *t, double p, double beta, double c, double u, double theta_h,
                   double *out, unsigned *bits)
{
    double x[5], r;
    ctd__lobe_pbc k;
    ctd__lobe_mesh m;
    int d, rc = CTD_OK, ch = ctd_table_channel_index(t, CTD__LOBE_CHANNEL), plain;
    x[0] = p;
    x[1] = beta;
    x[2] = c;
    x[3] = u;
    /* the mesh is that of the clamped point, as the values are */
    *bits = ctd__lobe_clamp(t, x, 4);
    if (!(theta_h >= 0.0)) {
        theta_h = 0.0;
        *bits |= 1u << 4;
    } else if (theta_h > HALF_PI) {
        theta_h = HALF_PI;
        *bits |= 1u << 4;
    }
    ctd__lobe_pbc_make(&k, x[0], x[1], x[2]);
    ctd__lobe_mesh_make(&m, &k, x[3]);
    x[4] = ctd__lobe_q(&m, theta_h);
    plain = ctd_table_encoding(t, ch) == CTD_ENC_IDENTITY;
    for (d = 0; d < 5; d++)
        plain &= t->axes[d].rel_n == 0;
    if (plain) {
        r = t->vf32 ? lobe_rule(t, ch, x, x[4], 1) : lobe_rule(t, ch, x, x[4], 0);
    } else {
        double v[CTD_MAX_CHANNELS];
        unsigned tb = 0;
        rc = ctd_table_eval(t, x, v, &tb);
        r = rc == CTD_OK ? v[ch] : -HUGE_VAL;
        *bits |= tb;
    }
    r = exp(r);
    *out = isfinite(r) ? r : 0.0;
    return rc;
}

int ctd_lobe_lookup(const ctd_table *lobe, double p, double beta, double c, double u,
                    double theta_h, double *out, unsigned *clamped)
{
    unsigned bits = 0;
    int rc;
    if (clamped != NULL)
        *clamped = 0;
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (!ctd__lobe_table_ok(lobe))
        return lobe == NULL || strcmp(lobe->id, "lobe") != 0 || lobe->rank != 5
                   ? CTD_E_INVAL
                   : CTD_E_NOTFOUND;
    rc = ctd__lobe_eval(lobe, p, beta, c, u, theta_h, out, &bits);
    if (clamped != NULL)
        *clamped = bits;
    return rc;
}
