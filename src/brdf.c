/*
 * brdf.c - the two-scale CTD BRDF of PHYSICS.md section 1, assembled from
 * the three tables (or their direct evaluators) and the closed-form parts:
 *
 *   rho(i,o) = A_spec rho_CT(i,o)                          (CTD_LOBE_SPECULAR)
 *            + (1 - A_spec) Q G (S*D)(theta_h) K           (CTD_LOBE_DIFFRACTION)
 *            + albedo/pi (1 - F(cos theta_i)) (1 - F(cos theta_o))  (CTD_LOBE_DIFFUSE)
 *
 *   rho_CT  = F(cos theta_d) D(h) G(i,o) / (4 cos theta_i cos theta_o)
 *   D(m)    = N(p)/beta^2 exp(-(tan^2 theta_m / beta^2)^p) / cos^4 theta_m
 *   A_spec  = exp(-(4 pi sigma_s cos theta_d / lambda)^2 T),
 *             T = renorm(sin theta_d, B = b/lambda, c)
 *   G       = 1 / (1 + max(Li, Lo) + lam(phi) min(Li, Lo)),  Lx = Lambda(beta tan theta_x, p),
 *             lam(phi) = 4.41 phi / (4.41 phi + 1), phi = |azimuth difference| in [0, pi]
 *   diffraction = (1 - A_spec) Q G N(p)/beta^2 C(theta_h) B^2 (c-1)/(2 pi) / T,
 *             C(theta_h) = scale (1 + 4 uprime^2 sin^2 theta_h)^(-(c+1)/2) from table
 *             conv at u = B cos theta_d, or ctd_conv_direct() without a table.
 *   Q       = q_scale F(cos theta_d), q_scale = 1 by default.
 *
 * With a flat large scale the diffraction term integrates (times cos theta_o,
 * over the hemisphere) to exactly (1 - A_spec) Q G: the factor
 * B^2 (c-1)/(2 pi) (1 + B^2 g^2)^(-(c+1)/2) is the normalised PSD in units
 * g = lambda f, g = (i + o)_xy ranges over the unit disc of propagating
 * directions, and T is precisely the PSD mass on that disc.  So with q_scale
 * = 1 the lobe carries the energy the specular lobe loses.  The diffuse base
 * of a plastic is the light the interface transmits twice.
 *
 * D is computed in logarithms so that tiny cosines near the horizon neither
 * overflow nor produce 0/0; every output is checked to be finite.  The
 * evaluation path allocates nothing and is thread safe.
 */
#include "ctd.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#define PI 3.14159265358979323846

/* ---- Fresnel ------------------------------------------------------------ */

/* Unpolarised reflectance of the complex index eta + i k from a medium of
 * index 1.  With a^2 + b^2 = sqrt((eta^2 - k^2 - sin^2)^2 + 4 eta^2 k^2) and
 * a = sqrt((a^2 + b^2 + eta^2 - k^2 - sin^2) / 2):
 *   Rs = (a2b2 + cos^2 - 2 a cos) / (a2b2 + cos^2 + 2 a cos)
 *   Rp = Rs (cos^2 a2b2 + sin^4 - 2 a cos sin^2) / (cos^2 a2b2 + sin^4 + 2 a cos sin^2)
 * F = (Rs + Rp) / 2.  Total internal reflection (k = 0, eta < sin) gives a = 0,
 * so Rs = Rp = 1. */
static double fresnel(double c, double eta, double k)
{
    double s2, t0, a2b2, a, rs, rp, num, den, t3, t4, f;
    if (c > 1.0)
        c = 1.0;
    if (!(c > 0.0))
        return 1.0;
    s2 = 1.0 - c * c;
    t0 = eta * eta - k * k - s2;
    a2b2 = sqrt(t0 * t0 + 4.0 * eta * eta * k * k);
    a = (a2b2 + t0) * 0.5;
    a = a > 0.0 ? sqrt(a) : 0.0;
    num = a2b2 + c * c - 2.0 * a * c;
    den = a2b2 + c * c + 2.0 * a * c;
    rs = den > 0.0 ? num / den : 1.0;
    t3 = c * c * a2b2 + s2 * s2;
    t4 = 2.0 * a * c * s2;
    rp = (t3 + t4) > 0.0 ? rs * (t3 - t4) / (t3 + t4) : rs;
    f = 0.5 * (rs + rp);
    if (!(f >= 0.0))
        f = 0.0;
    if (f > 1.0)
        f = 1.0;
    return f;
}

int ctd_fresnel(double cos_theta, double eta, double k, double *out)
{
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (!(cos_theta >= 0.0 && cos_theta <= 1.0) || !(eta > 0.0) || !isfinite(eta) ||
        !(k >= 0.0) || !isfinite(k))
        return CTD_E_INVAL;
    *out = fresnel(cos_theta, eta, k);
    return CTD_OK;
}

/* ---- argument handling ---------------------------------------------------- */

/* Smallest material / table struct accepted: everything before the
 * optional spectral arrays (resp. the three table pointers). */
#define MAT_MIN_SIZE offsetof(ctd_material, eta_wl)
#define TAB_MIN_SIZE offsetof(ctd_brdf_tables, flags)

static int fin(double x) { return isfinite(x) != 0; }

static int load_material(const ctd_material *src, ctd_material *m)
{
    if (src == NULL || src->size < MAT_MIN_SIZE || src->size > sizeof *m)
        return CTD_E_INVAL;
    memset(m, 0, sizeof *m);
    memcpy(m, src, src->size);
    return CTD_OK;
}

static int check_material(const ctd_material *m, size_t nw)
{
    size_t j;
    if (!(m->beta > 0.0) || !fin(m->beta) || !(m->p > 0.0) || !fin(m->p))
        return CTD_E_INVAL;
    if (!(m->sigma_s >= 0.0) || !fin(m->sigma_s))
        return CTD_E_INVAL;
    if (m->sigma_s > 0.0 &&
        (!(m->b > 0.0) || !fin(m->b) || !(m->c > 1.0) || !fin(m->c)))
        return CTD_E_INVAL;
    if (!(m->q_scale >= 0.0) || !fin(m->q_scale))
        return CTD_E_INVAL;
    if (m->eta_wl == NULL && (!(m->eta > 0.0) || !fin(m->eta)))
        return CTD_E_INVAL;
    if (m->k_wl == NULL && (!(m->k >= 0.0) || !fin(m->k)))
        return CTD_E_INVAL;
    if (m->albedo_wl == NULL && !(m->albedo >= 0.0 && m->albedo <= 1.0))
        return CTD_E_INVAL;
    for (j = 0; j < nw; j++) {
        if (m->eta_wl != NULL && (!(m->eta_wl[j] > 0.0) || !fin(m->eta_wl[j])))
            return CTD_E_INVAL;
        if (m->k_wl != NULL && (!(m->k_wl[j] >= 0.0) || !fin(m->k_wl[j])))
            return CTD_E_INVAL;
        if (m->albedo_wl != NULL && !(m->albedo_wl[j] >= 0.0 && m->albedo_wl[j] <= 1.0))
            return CTD_E_INVAL;
    }
    return CTD_OK;
}

int ctd_material_check(const ctd_material *src, size_t n_wavelengths)
{
    ctd_material m;
    int rc = load_material(src, &m);
    if (rc != CTD_OK)
        return rc;
    return check_material(&m, n_wavelengths);
}

static int load_tables(const ctd_brdf_tables *src, ctd_brdf_tables *t)
{
    memset(t, 0, sizeof *t);
    t->size = sizeof *t;
    if (src == NULL)
        return CTD_OK;
    if (src->size < TAB_MIN_SIZE || src->size > sizeof *t)
        return CTD_E_INVAL;
    memcpy(t, src, src->size);
    return CTD_OK;
}

/* Everything that does not change from one direction pair to the next. */
typedef struct prep {
    ctd_material m;
    ctd_brdf_tables t;
    double norm;     /* N(p) / beta^2                        */
    double ln_norm;  /* ln(N(p) / beta^2)                     */
    double q;        /* q_scale                              */
    double beta2;    /* beta^2                               */
    size_t nw;
    const double *wl;
    unsigned lobes;
} prep;

static int prepare(prep *s, const ctd_brdf_tables *tables, const ctd_material *mat,
                   size_t nw, const double *wl, unsigned lobes)
{
    size_t j;
    double ln_n;
    int rc;
    if ((rc = load_material(mat, &s->m)) != CTD_OK)
        return rc;
    if ((rc = load_tables(tables, &s->t)) != CTD_OK)
        return rc;
    if ((rc = check_material(&s->m, nw)) != CTD_OK)
        return rc;
    if (nw == 0 || wl == NULL || (lobes & ~CTD_LOBE_ALL) != 0)
        return CTD_E_INVAL;
    for (j = 0; j < nw; j++)
        if (!(wl[j] > 0.0) || !fin(wl[j]))
            return CTD_E_INVAL;
    if ((rc = ctd_epd_log_norm(s->m.p, &ln_n)) != CTD_OK)
        return rc;
    s->ln_norm = ln_n - 2.0 * log(s->m.beta);
    s->norm = exp(s->ln_norm);
    if (!fin(s->norm))
        return CTD_E_DOMAIN;
    s->q = s->m.q_scale > 0.0 ? s->m.q_scale : 1.0;
    s->beta2 = s->m.beta * s->m.beta;
    s->nw = nw;
    s->wl = wl;
    s->lobes = lobes;
    return CTD_OK;
}

/* ---- the pieces ------------------------------------------------------------- */

/* Lambda(beta tan theta, p) for a direction with cos theta = c > 0 and
 * sin theta = sn, from the g1 table (Lambda = 1/G1 - 1) or directly. */
static int lambda_of(const prep *s, double c, double sn, double *lam, unsigned *cl)
{
    double t, g;
    unsigned bits = 0;
    int rc;
    *lam = 0.0;
    if (sn <= 0.0)
        return CTD_OK;                     /* t = 0: no masking at all */
    t = s->m.beta * sn / c;
    if (!fin(t)) {
        *lam = HUGE_VAL;                   /* at the horizon: G1 = 0, so G = 0 */
        return CTD_OK;
    }
    if (s->t.g1 == NULL)
        return ctd_g1_lambda(t, s->m.p, lam);
    rc = ctd_g1_eval(s->t.g1, s->m.p, t, s->t.flags, &g, &bits);
    if (rc != CTD_OK)
        return rc;
    if (bits != 0)
        *cl |= CTD_BRDF_G1;
    *lam = g > 0.0 ? 1.0 / g - 1.0 : HUGE_VAL;
    if (*lam < 0.0)
        *lam = 0.0;                        /* interpolated G1 slightly above 1 */
    return CTD_OK;
}

/* One direction pair: out[nw].  wi, wo already unit vectors above the horizon. */
static int eval_one(const prep *s, const double *wi, const double *wo, double *out,
                    unsigned *clamped)
{
    const ctd_material *m = &s->m;
    double h[3], hl, ci = wi[2], co = wo[2], si, so, ch, sh2, sh, cd, sd;
    double G = 0.0, D = 0.0, ct_geom = 0.0;
    double f_d = 0.0, f_i = 0.0, f_o = 0.0;
    unsigned cl = 0;
    int need_g = (s->lobes & (CTD_LOBE_SPECULAR | CTD_LOBE_DIFFRACTION)) != 0;
    int need_t = need_g && m->sigma_s > 0.0;
    int need_conv = (s->lobes & CTD_LOBE_DIFFRACTION) && m->sigma_s > 0.0;
    int need_diffuse = (s->lobes & CTD_LOBE_DIFFUSE) != 0 &&
                       (m->albedo_wl != NULL || m->albedo > 0.0);
    int spectral_ior = m->eta_wl != NULL || m->k_wl != NULL;
    size_t j;
    int rc;

    for (j = 0; j < s->nw; j++)
        out[j] = 0.0;
    si = sqrt(wi[0] * wi[0] + wi[1] * wi[1]);
    so = sqrt(wo[0] * wo[0] + wo[1] * wo[1]);
    h[0] = wi[0] + wo[0];
    h[1] = wi[1] + wo[1];
    h[2] = ci + co;
    hl = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]); /* > 0: both above horizon */
    h[0] /= hl;
    h[1] /= hl;
    h[2] /= hl;
    ch = h[2];
    sh2 = h[0] * h[0] + h[1] * h[1];
    sh = sqrt(sh2);
    cd = wi[0] * h[0] + wi[1] * h[1] + wi[2] * h[2];
    if (cd > 1.0)
        cd = 1.0;
    if (cd < 0.0)
        cd = 0.0;
    sd = sqrt(fmax(0.0, (1.0 - cd) * (1.0 + cd)));

    if (need_g) {
        double li, lo, lmax, lmin, cphi, phi, lam;
        if ((rc = lambda_of(s, ci, si, &li, &cl)) != CTD_OK)
            return rc;
        if ((rc = lambda_of(s, co, so, &lo, &cl)) != CTD_OK)
            return rc;
        lmax = li > lo ? li : lo;
        lmin = li > lo ? lo : li;
        if (lmin > 0.0) {
            /* Both tilted (si, so > 0): phi = angle between the azimuths. */
            cphi = (wi[0] * wo[0] + wi[1] * wo[1]) / (si * so);
            cphi = cphi > 1.0 ? 1.0 : (cphi < -1.0 ? -1.0 : cphi);
            phi = acos(cphi);
            lam = 4.41 * phi / (4.41 * phi + 1.0);
        } else {
            lam = 0.0;
        }
        G = 1.0 / (1.0 + lmax + lam * lmin);  /* lmax = inf gives 0 */
        if (!fin(G))
            G = 0.0;
        if (!spectral_ior)
            f_d = fresnel(cd, m->eta, m->k);
    }
    if ((s->lobes & CTD_LOBE_SPECULAR) && G > 0.0) {
        if (ch >= 1e-3) {
            /* D = N/beta^2 exp(-(tan^2/beta^2)^p) / cos^4: no overflow here */
            double c2 = ch * ch;
            D = s->norm * exp(-pow(sh2 / (c2 * s->beta2), m->p)) / (c2 * c2);
        } else {
            /* ln D = ln(N/beta^2) - (tan^2/beta^2)^p - 4 ln cos theta_h, so
             * that tiny cosines give exp(-huge) = 0 rather than 0/0 */
            double lnd = s->ln_norm - 4.0 * log(ch);
            if (sh2 > 0.0)
                lnd -= exp(m->p * (log(sh2 / (ch * ch)) - 2.0 * log(m->beta)));
            D = exp(lnd);
        }
        ct_geom = D * G / (4.0 * ci * co);
        if (!fin(ct_geom))
            ct_geom = 0.0;
    }
    if (need_diffuse && !spectral_ior) {
        f_i = fresnel(ci, m->eta, m->k);
        f_o = fresnel(co, m->eta, m->k);
    }

    for (j = 0; j < s->nw; j++) {
        double lambda = s->wl[j], A = 1.0, one_minus_a = 0.0, T = 1.0, v = 0.0, F = f_d;
        double B = m->b / lambda;
        if (spectral_ior && (need_g || need_diffuse)) {
            double eta = m->eta_wl ? m->eta_wl[j] : m->eta;
            double k = m->k_wl ? m->k_wl[j] : m->k;
            F = fresnel(cd, eta, k);
            if (need_diffuse) {
                f_i = fresnel(ci, eta, k);
                f_o = fresnel(co, eta, k);
            }
        }
        if (need_t) {
            double x;
            unsigned bits = 0;
            if (s->t.renorm != NULL) {
                rc = ctd_renorm_eval(s->t.renorm, sd, B, m->c, s->t.flags, &T, &bits);
                if (bits != 0)
                    cl |= CTD_BRDF_RENORM;
            } else {
                rc = ctd_sigma_rel2(sd, B, m->c, 0.0, &T);
            }
            if (rc != CTD_OK)
                return rc;
            x = 4.0 * PI * m->sigma_s * cd / lambda;
            x = x * x * T;
            one_minus_a = -expm1(-x);
            A = 1.0 - one_minus_a;
        }
        if (s->lobes & CTD_LOBE_SPECULAR)
            v += A * F * ct_geom;
        if (need_conv && one_minus_a > 0.0 && G > 0.0 && T > 0.0) {
            double C, u = B * cd;
            if (s->t.conv != NULL) {
                double r[3];
                unsigned bits = 0;
                rc = ctd_conv_eval(s->t.conv, m->p, m->beta, m->c, u, s->t.flags, r, &bits);
                if (rc != CTD_OK)
                    return rc;
                if (bits != 0)
                    cl |= CTD_BRDF_CONV;
                C = r[0] * pow(1.0 + 4.0 * r[1] * r[1] * sh2, -0.5 * (m->c + 1.0));
            } else {
                rc = ctd_conv_direct(atan2(sh, ch), m->p, m->beta, m->c, u, &C);
                if (rc != CTD_OK)
                    return rc;
            }
            if (C > 0.0) {
                double dif = one_minus_a * s->q * F * G * s->norm * C * B * B *
                             (m->c - 1.0) / (2.0 * PI) / T;
                if (fin(dif))
                    v += dif;
            }
        }
        if (need_diffuse) {
            double alb = m->albedo_wl ? m->albedo_wl[j] : m->albedo;
            v += alb / PI * (1.0 - f_i) * (1.0 - f_o);
        }
        out[j] = fin(v) && v > 0.0 ? v : 0.0;
    }
    if (clamped != NULL)
        *clamped = cl;
    return CTD_OK;
}

/* Normalises v into u; returns 0 for a zero, NaN or infinite vector. */
static int unit(const double *v, double *u)
{
    double l;
    if (!fin(v[0]) || !fin(v[1]) || !fin(v[2]))
        return 0;
    l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(l > 0.0) || !fin(l)) {
        /* Rescale tiny or huge vectors before giving up. */
        double mx = fmax(fabs(v[0]), fmax(fabs(v[1]), fabs(v[2])));
        if (!(mx > 0.0))
            return 0;
        u[0] = v[0] / mx;
        u[1] = v[1] / mx;
        u[2] = v[2] / mx;
        l = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
        u[0] /= l;
        u[1] /= l;
        u[2] /= l;
        return 1;
    }
    u[0] = v[0] / l;
    u[1] = v[1] / l;
    u[2] = v[2] / l;
    return 1;
}

static int eval_point(const prep *s, const double *wi_raw, const double *wo_raw,
                      double *out, unsigned *clamped)
{
    double wi[3], wo[3];
    size_t j;
    int rc;
    if (clamped != NULL)
        *clamped = 0;
    for (j = 0; j < s->nw; j++)
        out[j] = 0.0;
    if (!unit(wi_raw, wi) || !unit(wo_raw, wo))
        return CTD_E_INVAL;
    if (!(wi[2] > 0.0) || !(wo[2] > 0.0))
        return CTD_OK;                 /* at or below the horizon */
    rc = eval_one(s, wi, wo, out, clamped);
    if (rc != CTD_OK)
        for (j = 0; j < s->nw; j++)
            out[j] = 0.0;
    return rc;
}

int ctd_brdf_eval(const ctd_brdf_tables *tables, const ctd_material *m,
                  const double wi[3], const double wo[3],
                  size_t n_wavelengths, const double *wavelengths_um,
                  unsigned lobes, double *out, unsigned *clamped)
{
    prep s;
    size_t j;
    int rc;
    if (out == NULL)
        return CTD_E_INVAL;
    if (clamped != NULL)
        *clamped = 0;
    if (n_wavelengths == 0)
        return CTD_E_INVAL;
    for (j = 0; j < n_wavelengths; j++)
        out[j] = 0.0;
    if (wi == NULL || wo == NULL)
        return CTD_E_INVAL;
    if ((rc = prepare(&s, tables, m, n_wavelengths, wavelengths_um, lobes)) != CTD_OK)
        return rc;
    return eval_point(&s, wi, wo, out, clamped);
}

int ctd_brdf_eval_batch(const ctd_brdf_tables *tables, const ctd_material *m,
                        size_t n, const double *wi, const double *wo,
                        size_t n_wavelengths, const double *wavelengths_um,
                        unsigned lobes, double *out, unsigned *clamped)
{
    prep s;
    size_t i;
    int rc, first = CTD_OK;
    if (n == 0)
        return CTD_OK;
    if (out == NULL || n_wavelengths == 0 || n > (size_t)-1 / n_wavelengths)
        return CTD_E_INVAL;
    for (i = 0; i < n * n_wavelengths; i++)
        out[i] = 0.0;
    if (clamped != NULL)
        for (i = 0; i < n; i++)
            clamped[i] = 0;
    if (wi == NULL || wo == NULL)
        return CTD_E_INVAL;
    if ((rc = prepare(&s, tables, m, n_wavelengths, wavelengths_um, lobes)) != CTD_OK)
        return rc;
    for (i = 0; i < n; i++) {
        rc = eval_point(&s, wi + 3 * i, wo + 3 * i, out + i * n_wavelengths,
                        clamped != NULL ? clamped + i : NULL);
        if (rc != CTD_OK && first == CTD_OK)
            first = rc;
    }
    return first;
}
