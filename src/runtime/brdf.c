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
 *             conv at u = B cos theta_d, or C itself from table "lobe" when one
 *             is given (ctd_lobe_lookup: the convolution tabulated over
 *             theta_h, within 2% of the exact one; plans slice it over
 *             (u, q) at their (p, beta, c), lslice), or ctd_conv_direct()
 *             without a table.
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
 * Cost.  Per direction pair the model needs G1 at wi and at wo (independent
 * of the wavelength), and per wavelength one renorm lookup (b/lambda
 * changes) and one conv lookup (u = b/lambda cos theta_d changes), each only
 * when a selected lobe uses it.  Everything that depends on the material,
 * the wavelengths and the lobes alone (N(p)/beta^2, b/lambda,
 * (4 pi sigma_s/lambda)^2, the diffraction constant
 * q_scale N(p)/beta^2 B^2 (c-1)/(2 pi), the Fresnel constants eta^2 - k^2 and
 * 4 eta^2 k^2) is computed once per call, or once per plan.
 *
 * Plans (ctd_brdf_plan_create) also reduce each table lookup to one
 * dimension.  A multilinear table with all axes but one held fixed is
 * piecewise linear in the warped coordinate w of the free axis, with node
 * values V_k = sum over the corners of the fixed axes' cells of the product
 * of their weights times the stored value (spec/ctd-format.md 7), then
 * decoded.  So g1 at the material's p is a slice along t, renorm at
 * (b/lambda_j, c) one slice along sin theta per wavelength, and conv at the
 * material's (p, beta, c) one slice along u; a lookup is then one warp, one
 * cell index and one interpolation, located on the table's own axis
 * through runtime/axis.h, as the table's lookups locate it.  The cubic rule of spec 7.2 factors the
 * same way: the tensor sum over the fixed axes' Lagrange stencils gives V_k,
 * the free axis keeps its four-node stencil, and the limiter's range (min
 * and max of the stored values over the whole stencil) is precomputed per
 * cell of the free axis.  In exact arithmetic a slice returns what
 * ctd_table_eval returns; in floating point the sums are taken in another
 * order, so the two agree to rounding (tests/test_brdf_plan.c checks 1e-11
 * on whole BRDF values, linear and cubic tables).  The conv slice of the
 * shipped tables (cubic u on log(u + 0.5), uniform) also holds each cell's
 * cubic in the cell's own coordinate, so that the straight-line path takes
 * a value in one Horner evaluation (slice_poly).  Layouts a slice cannot
 * reproduce (a fixed axis relative to the free one, more than 64 stencil
 * points) and queries that clamp under CTD_FALLBACK_DIRECT go through the
 * typed lookups instead.
 *
 * Elementary functions: x^p and the conv lobe's power are e^(p ln x) (a few
 * ulps, cheaper than pow), 1 - e^-x is src/runtime/fastmath.h's (a polynomial below
 * ln 2, 1 - e^-x above, within 1.5 ulp), also for decoding LOG1M tables;
 * plans take the conv axis's log warp and the lobe power's exp from
 * src/runtime/fastmath.h too (within 0.7 ulp); so values differ from the previous
 * implementation, and from pow()-based references, at rounding level only.  phi, the azimuth difference in G, is
 * atan2(|a x b|, a . b) of the azimuth vectors: acos(a . b) lost half the
 * digits at mirror pairs (phi = pi), a 1e-11 wobble in G there.
 *
 * The model is written once, in model(); ctd_brdf_eval, the plans' general
 * path and their straight-line paths are its specialisations by constant
 * arguments (how the tables are reached, the number of wavelengths), as
 * libdeflate builds its decoders from one template.  Plans whose lookups
 * are all slices (s->fast: no CTD_FALLBACK_DIRECT, one Fresnel index) take
 * fewer operations, each the same to rounding: directions unit to 1e-8 are
 * normalised without a square root (1/|v| = 1.5 - |v|^2/2 to 0.4 ulp,
 * unit()); G1's argument and its rational warp share one division
 * (w = X / (X + a cos theta), X = beta sin theta / f); a renorm axis warped
 * by x^2 takes sin^2 theta_d = (1 - cos)(1 + cos) without a square root;
 * axes uniform in w to 1e-12 of a step give the cell position as
 * (w - w0)/dw - i without loading nodes; D is 0 without any call when
 * tan^2/beta^2 exceeds 746^(1/p) (1 + 1e-6), where e^-y = 0.  Common plans
 * (at most 4 wavelengths, every table of the kind the default and compact
 * sets have) run the straight-line specialisation for their wavelength
 * count, which leaves the rare edge-case pairs to the general one.
 * tests/test_brdf_plan.c checks plans against the plain per-call path
 * (typed lookups) to 1e-11, the straight-line paths against the general
 * plan path to 1e-12, and both against the model written with libm (pow,
 * expm1, acos-free phi, sqrt normalisation) to 1e-13, on generated and on
 * the committed tables.
 *
 * Speed of ctd_brdf_plan_eval (build/bench/bench_brdf [file], 3
 * wavelengths, all lobes, nickel-like; 2-core AMD EPYC (Zen 1) VM at 2 GHz
 * shared with other jobs, median thread CPU time, +-5 ns from run to run
 * and from one build to the next, code layout included): with
 * the then-default tables (multilinear conv) 415 -> 314 -> 257 ns (the
 * straight-line path), generated tables 455 -> 351 -> 290 ns, the compact
 * file 344 -> 282 ns (the compact and generated renorm tables are
 * LOG1M-encoded: one more 1 - e^-v per wavelength, ~30 ns); with the cubic
 * conv tables see docs/conv.md.  Where the rest goes, measured by
 * replacing one part of the straight-line path at a time with a cheap
 * stand-in (a throw-away build, not a command in the repo; default file):
 * the 3 lobe-power logs 22 ns, the 3 conv-warp logs 26 ns, the 3 renorm
 * values 26 ns (generated tables: 58 ns, of which the 3 decodes 28 ns),
 * the 3 1 - A_spec 16 ns, the 3 lobe exps 12 ns, D's log and two exps
 * 18 ns, Fresnel 5-11 ns, normalising the two directions 12 ns; entry,
 * normalisation and half vector alone 13 ns.  valgrind --tool=callgrind on
 * a driver calling ctd_brdf_plan_eval counts about 1750 instructions per
 * evaluation, so 3.3 per cycle at 2 GHz: each remaining part costs about
 * its instruction count.  Measured and not kept (slower or equal):
 * inline log/exp kernels for D and the lobe, pow(), Fresnel inlined, the
 * libm calls grouped first, renorm or D moved before G1, one division for
 * both G1 warps (also less accurate near the horizon) or for the three 1/T.
 *
 * D is computed in logarithms near the horizon so that tiny cosines neither
 * overflow nor produce 0/0; every output is checked to be finite.  The
 * evaluation path allocates nothing and is thread safe; a plan is immutable
 * once created.
 */
#include "ctd.h"
#include "runtime/fastmath.h"   /* inline exp, log, pow, 1 - e^-x */
#include "runtime/table_impl.h" /* ctd__warp, ctd__rel_factor, ctd__axis_stencil: the lookup's own */
#include "runtime/brdf_impl.h"  /* the accessors for sample.c, at the end */
#include "runtime/lobe.h"       /* table "lobe": its mesh coordinate */

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846
#define HALF_PI 1.57079632679489661923

/* Small hot helpers inlined at each call site, so that each site's
 * branches (axis kind, clamping) are predicted on their own. */
#if defined(__GNUC__)
#define HOT_INLINE static inline __attribute__((always_inline))
#else
#define HOT_INLINE static inline
#endif

/* ---- Fresnel ------------------------------------------------------------ */

/* Unpolarised reflectance of the complex index eta + i k from a medium of
 * index 1, in real arithmetic.  With e = eta^2 - k^2 and f = 4 eta^2 k^2
 * (constants of the material), a^2 + b^2 = sqrt((e - sin^2)^2 + f) and
 * a = sqrt((a^2 + b^2 + e - sin^2) / 2):
 *   Rs = (a2b2 + cos^2 - 2 a cos) / (a2b2 + cos^2 + 2 a cos)
 *   Rp = Rs (cos^2 a2b2 + sin^4 - 2 a cos sin^2) / (cos^2 a2b2 + sin^4 + 2 a cos sin^2)
 * F = (Rs + Rp) / 2.  Total internal reflection (k = 0, eta < sin) gives a = 0,
 * so Rs = Rp = 1. */
static double fresnel_ef(double c, double e, double f4)
{
    double c2, s2, t0, a2b2, a, ac2, rs, rp, num, den, t3, t4, f;
    if (c > 1.0)
        c = 1.0;
    if (!(c > 0.0))
        return 1.0;
    c2 = c * c;
    s2 = 1.0 - c2;
    t0 = e - s2;
    a2b2 = sqrt(t0 * t0 + f4);
    a = (a2b2 + t0) * 0.5;
    a = a > 0.0 ? sqrt(a) : 0.0;
    ac2 = 2.0 * a * c;
    num = a2b2 + c2 - ac2;
    den = a2b2 + c2 + ac2;
    t3 = c2 * a2b2 + s2 * s2;
    t4 = ac2 * s2;
    /* (Rs + Rp)/2 = Rs (1 + (t3 - t4)/(t3 + t4))/2 = num t3 / (den (t3 + t4)):
     * one division */
    if (den > 0.0 && t3 + t4 > 0.0)
        f = (num * t3) / (den * (t3 + t4));
    else {
        rs = den > 0.0 ? num / den : 1.0;
        rp = (t3 + t4) > 0.0 ? rs * (t3 - t4) / (t3 + t4) : rs;
        f = 0.5 * (rs + rp);
    }
    if (!(f >= 0.0))
        f = 0.0;
    if (f > 1.0)
        f = 1.0;
    return f;
}

static double fresnel_e(double eta, double k) { return eta * eta - k * k; }
static double fresnel_f4(double eta, double k) { return 4.0 * eta * eta * k * k; }

int ctd_fresnel(double cos_theta, double eta, double k, double *out)
{
    if (out == NULL)
        return CTD_E_INVAL;
    *out = 0.0;
    if (!(cos_theta >= 0.0 && cos_theta <= 1.0) || !(eta > 0.0) || !isfinite(eta) ||
        !(k >= 0.0) || !isfinite(k))
        return CTD_E_INVAL;
    *out = fresnel_ef(cos_theta, fresnel_e(eta, k), fresnel_f4(eta, k));
    return CTD_OK;
}

/* ---- argument handling ---------------------------------------------------- */

/* Smallest material / table struct accepted: everything before the
 * optional spectral arrays (resp. the three table pointers). */
#define MAT_MIN_SIZE offsetof(ctd_material, eta_wl)
#define TAB_MIN_SIZE offsetof(ctd_brdf_tables, flags)

static int fin(double x) { return isfinite(x) != 0; }

/* Elementary functions on the evaluation path. */

/* 1 - e^-x for x >= 0 (src/runtime/fastmath.h: within about 1.5 ulp; a polynomial
 * below ln 2, where glibc's expm1 costs twice its exp). */
static inline double one_minus_exp_neg(double x) { return ctd__fomexp(x); }

/* x^e for x >= 0 as e^(e ln x): relative error a few ulps times
 * max(1, |e ln x|) (pow is within 1 ulp). */
static inline double pow_el(double x, double e)
{
    return exp(e * log(x));
}

static int load_material(const ctd_material *src, ctd_material *m)
{
    if (src == NULL || src->size < MAT_MIN_SIZE || src->size > sizeof *m)
        return CTD_E_INVAL;
    if (src->size == sizeof *m) {
        *m = *src;
        return CTD_OK;
    }
    memset(m, 0, sizeof *m);
    memcpy(m, src, src->size);
    return CTD_OK;
}

/* The first field of m outside its domain, as ctd_material_problem words
 * it, or NULL. */
static const char *material_problem(const ctd_material *m, size_t nw)
{
    size_t j;
    if (!(m->beta > 0.0) || !fin(m->beta))
        return "beta must be finite and > 0";
    if (!(m->p > 0.0) || !fin(m->p))
        return "p must be finite and > 0";
    if (!(m->sigma_s >= 0.0) || !fin(m->sigma_s))
        return "sigma_s must be finite and >= 0";
    if (m->sigma_s > 0.0 && (!(m->b > 0.0) || !fin(m->b)))
        return "b must be finite and > 0 when sigma_s > 0";
    if (m->sigma_s > 0.0 && (!(m->c > 1.0) || !fin(m->c)))
        return "c must be finite and > 1 when sigma_s > 0";
    if (!(m->q_scale >= 0.0) || !fin(m->q_scale))
        return "q_scale must be finite and >= 0";
    if (m->eta_wl == NULL && (!(m->eta > 0.0) || !fin(m->eta)))
        return "eta must be finite and > 0";
    if (m->k_wl == NULL && (!(m->k >= 0.0) || !fin(m->k)))
        return "k must be finite and >= 0";
    if (m->albedo_wl == NULL && !(m->albedo >= 0.0 && m->albedo <= 1.0))
        return "albedo must be in [0, 1]";
    for (j = 0; j < nw; j++) {
        if (m->eta_wl != NULL && (!(m->eta_wl[j] > 0.0) || !fin(m->eta_wl[j])))
            return "every eta_wl[j] must be finite and > 0";
        if (m->k_wl != NULL && (!(m->k_wl[j] >= 0.0) || !fin(m->k_wl[j])))
            return "every k_wl[j] must be finite and >= 0";
        if (m->albedo_wl != NULL && !(m->albedo_wl[j] >= 0.0 && m->albedo_wl[j] <= 1.0))
            return "every albedo_wl[j] must be in [0, 1]";
    }
    return NULL;
}

static int check_material(const ctd_material *m, size_t nw)
{
    return material_problem(m, nw) != NULL ? CTD_E_INVAL : CTD_OK;
}

int ctd_material_check(const ctd_material *src, size_t n_wavelengths)
{
    ctd_material m;
    int rc = load_material(src, &m);
    if (rc != CTD_OK)
        return rc;
    return check_material(&m, n_wavelengths);
}

const char *ctd_material_problem(const ctd_material *src, size_t n_wavelengths)
{
    ctd_material m;
    if (src == NULL)
        return "the material is NULL";
    if (load_material(src, &m) != CTD_OK)
        return "the material's size field is not a size this library knows";
    return material_problem(&m, n_wavelengths);
}

/* Copies the caller's tables.  A table the selected lobes need may be
 * missing only when direct evaluators are given (and CTD_FALLBACK_DIRECT
 * needs them too): the runtime never reaches the physics layer on its own. */
static int load_tables(const ctd_brdf_tables *src, ctd_brdf_tables *t, int need_g,
                       int need_t, int need_conv)
{
    memset(t, 0, sizeof *t);
    t->size = sizeof *t;
    if (src != NULL) {
        if (src->size < TAB_MIN_SIZE || src->size > sizeof *t)
            return CTD_E_INVAL;
        memcpy(t, src, src->size);
    }
    if (t->direct != NULL && t->direct->size < sizeof(ctd_direct))
        return CTD_E_INVAL;
    if (t->lobe != NULL && !ctd__lobe_table_ok(t->lobe))
        return CTD_E_INVAL;
    if (t->direct == NULL) {
        if ((t->flags & CTD_FALLBACK_DIRECT) != 0)
            return CTD_E_INVAL;
        if ((need_g && t->g1 == NULL) || (need_t && t->renorm == NULL) ||
            (need_conv && t->conv == NULL))
            return CTD_E_NOTFOUND;
    }
    return CTD_OK;
}

/* ---- one-dimensional slices of a table ------------------------------------ */

/* The free axis of a slice: the table's own axis (runtime/axis.h: warped
 * nodes, cells, stencils; the plan's tables outlive it), the clamp range of
 * its stored coordinate and, for a relative axis, the fixed 1/f; a few of
 * the axis's fields copied, for the paths that test them on every call. */
typedef struct sax {
    const ctd__axis_impl *ax;
    size_t n;
    int warp;
    double warp_a;
    double lo, hi;     /* clamp range of the stored coordinate          */
    int rel;           /* relative axis: stored coordinate = x / f      */
    double inv_rel_f;  /* 1 / f                                         */
    int exact;         /* ax->uniform: nodes uniform in w to 1e-12 of a
                          step, cell and weights computed from w        */
    unsigned bit;      /* clamp bit of this axis in the table           */
    int cubic;         /* ax->cubic: order 3 with n >= 4 nodes          */
} sax;

/* Position on a slice's axis: stencil of m nodes from j0 with weights wt,
 * in cell i. */
typedef struct sloc {
    size_t i, j0;
    int m;
    double wt[4];
} sloc;

typedef struct slice {
    sax ax;
    int nch;           /* channels kept (1 or 2)                        */
    int enc[2];        /* their encodings                               */
    unsigned fixed_bits; /* clamp bits of the fixed coordinates         */
    double *v;         /* n x nch stored (encoded) node values          */
    int limit;         /* a table with a cubic axis: ctd__eval_cubic's  */
    double *clo, *chi; /* limiter, per cell x channel: min / max stored
                          value over the cell's full stencil            */
    int pos;           /* channel 0 interpolates to >= 0: its node values
                          (linear) or its limiter's minima (cubic) are    */
    double *pc;        /* 2-channel slices on an exact uniform axis (conv,
                          slice_poly), or NULL: per cell 12 values, the
                          cubic in t = g - i of each channel (4
                          coefficients, constant first), then the
                          limiter's lo, hi of each (+-inf: none)          */
    int pc_lim;        /* some cell's cubic leaves its limiter's range    */
} slice;

#define MAX_COMBOS 64 /* 4^3 stencil points of three fixed cubic axes */

/* Every combination of the stencils of table t's axes other than sd and
 * those in skip (bit d: axis d) at coords (absolute coordinates, as for
 * ctd_table_eval; clamped as in a lookup, relative axes divided by their
 * factor): the products of the weights cw[q] and the value offsets
 * coff[q] (node j of axis d at j stride[d]: the table's strides, or a
 * pre-summed array's, psum), q < *nc, the last axis fastest, and the clamp
 * bits of those coordinates (*bits).  CTD_E_UNSUPPORTED for what a slice
 * along sd cannot reproduce (a fixed axis relative to sd) and for more
 * than MAX_COMBOS points. */
static int fixed_stencils(const ctd_table *t, int sd, unsigned skip, const size_t *stride,
                          const double *coords, double *cw, size_t *coff, int *nc,
                          unsigned *bits)
{
    ctd__stencil st[CTD_MAX_RANK];
    int d, n = 1;
    *bits = 0;
    for (d = 0; d < t->rank; d++) {
        const ctd__axis_impl *a = &t->axes[d];
        double x = coords[d];
        if (d == sd || (skip >> d & 1u))
            continue;
        if (a->rel_n > 0) {
            if (a->rel_axis == sd)
                return CTD_E_UNSUPPORTED;
            x /= ctd__rel_factor(a, coords[a->rel_axis]);
        }
        if (!(x >= a->clamp_lo)) {
            x = a->clamp_lo;
            *bits |= 1u << d;
        } else if (x > a->clamp_hi) {
            x = a->clamp_hi;
            *bits |= 1u << d;
        }
        ctd__axis_stencil(a, x, &st[d]);
        n *= st[d].m;
    }
    if (n > MAX_COMBOS)
        return CTD_E_UNSUPPORTED;
    /* the tensor product, one axis at a time from the last (no divisions):
     * cw = ((1 wt_(rank-1)) wt_(rank-2)) ... */
    cw[0] = 1.0;
    coff[0] = 0;
    n = 1;
    for (d = t->rank - 1; d >= 0; d--) {
        int e, k, n0 = n;
        if (d == sd || (skip >> d & 1u))
            continue;
        for (e = st[d].m - 1; e >= 0; e--)
            for (k = 0; k < n0; k++) {
                cw[e * n0 + k] = cw[k] * st[d].wt[e];
                coff[e * n0 + k] = coff[k] + (st[d].j0 + (size_t)e) * stride[d];
            }
        n = n0 * st[d].m;
    }
    *nc = n;
    return CTD_OK;
}

/* Slice axis a of table axis x (axis d of its table), inv_rel_f its 1/f
 * at the slice's fixed coordinates (1 when not relative). */
static void sax_init(sax *a, const ctd__axis_impl *x, int d, double inv_rel_f)
{
    a->ax = x;
    a->n = x->n;
    a->warp = x->warp;
    a->warp_a = x->warp_a;
    a->lo = x->clamp_lo;
    a->hi = x->clamp_hi;
    a->bit = 1u << d;
    a->rel = x->rel_n > 0;
    a->inv_rel_f = inv_rel_f;
    a->cubic = x->cubic;
    a->exact = x->uniform && x->n >= 2;
}

/* Builds the slice of table t along axis sd with every other axis d at
 * coords[d] (absolute coordinates, as for ctd_table_eval), keeping the
 * channels ch[0..nch-1].  CTD_E_UNSUPPORTED when the table is not one the
 * slice reproduces (fixed_stencils). */
static int slice_build(slice *s, const ctd_table *t, int sd, const double *coords,
                       const int *ch, int nch)
{
    const ctd__axis_impl *x;
    size_t coff[MAX_COMBOS], n, k, ncell, stride;
    double cw[MAX_COMBOS], *cmin, *cmax;
    int nc, q, c, rc;
    sax *a = &s->ax;

    memset(s, 0, sizeof *s);
    if (sd < 0 || sd >= t->rank || nch < 1 || nch > 2)
        return CTD_E_UNSUPPORTED;
    for (c = 0; c < nch; c++) {
        if (ch[c] < 0 || ch[c] >= t->nch || (s->enc[c] = ctd_table_encoding(t, ch[c])) < 0)
            return CTD_E_UNSUPPORTED;
    }
    if ((rc = fixed_stencils(t, sd, 0, t->stride, coords, cw, coff, &nc, &s->fixed_bits)) !=
        CTD_OK)
        return rc;
    x = &t->axes[sd];
    stride = t->stride[sd];
    n = x->n;
    ncell = n > 1 ? n - 1 : 1;
    s->limit = t->any_cubic;
    /* v[n nch], clo/chi[n nch] each (per node, then per cell) */
    s->v = malloc(sizeof(double) * 3 * n * (size_t)nch);
    cmin = malloc(sizeof(double) * 2 * ncell * (size_t)nch);
    if (s->v == NULL || cmin == NULL) {
        free(cmin);
        return CTD_E_NOMEM;
    }
    cmax = cmin + ncell * (size_t)nch;
    s->clo = s->v + n * (size_t)nch;
    s->chi = s->clo + n * (size_t)nch;
    s->nch = nch;
    sax_init(a, x, sd, x->rel_n > 0 ? 1.0 / ctd__rel_factor(x, coords[x->rel_axis]) : 1.0);
    for (k = 0; k < n; k++) {
        for (c = 0; c < nch; c++) {
            double sum = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
            for (q = 0; q < nc; q++) {
                double v = ctd__value(t, coff[q] + k * stride + (size_t)ch[c]);
                sum += cw[q] * v;
                lo = v < lo ? v : lo;
                hi = v > hi ? v : hi;
            }
            s->v[k * (size_t)nch + (size_t)c] = sum;
            s->clo[k * (size_t)nch + (size_t)c] = lo; /* min / max over the fixed stencil */
            s->chi[k * (size_t)nch + (size_t)c] = hi;
        }
    }
    /* Per cell: the limiter range over its whole stencil (free x fixed). */
    for (k = 0; k < ncell; k++) {
        size_t j0 = a->cubic ? ctd__stencil_j0(x, k) : k, m = a->cubic ? 4 : (n > 1 ? 2 : 1), j;
        for (c = 0; c < nch; c++) {
            double lo = HUGE_VAL, hi = -HUGE_VAL;
            for (j = j0; j < j0 + m; j++) {
                size_t at = j * (size_t)nch + (size_t)c;
                lo = s->clo[at] < lo ? s->clo[at] : lo;
                hi = s->chi[at] > hi ? s->chi[at] : hi;
            }
            cmin[k * (size_t)nch + (size_t)c] = lo;
            cmax[k * (size_t)nch + (size_t)c] = hi;
        }
    }
    memcpy(s->clo, cmin, sizeof(double) * ncell * (size_t)nch);
    memcpy(s->chi, cmax, sizeof(double) * ncell * (size_t)nch);
    free(cmin);
    s->pos = 1;
    for (k = 0; k < (s->limit ? ncell : n); k++)
        if (!((s->limit ? s->clo : s->v)[k * (size_t)nch] >= 0.0))
            s->pos = 0;
    return CTD_OK;
}

/* The cubic of every cell of a two-channel slice on an exact uniform axis,
 * in the cell's own coordinate t = g - i in [0, 1] (g = (w - w0)/dw), with
 * the cell's limiter range (none: +-inf): a value is then one Horner
 * evaluation and two comparisons (slice_cub2).  A linear axis gives
 * v_i + t (v_(i+1) - v_i).  On a cubic axis the stencil's
 * Lagrange weights at u = t + s (s = i - j0: 0, 1 or 2, the cell's place in
 * its stencil) are L_j(u) = prod_{e != j} (t + s - e) / prod_{e != j} (j - e),
 * so the coefficient of t^k is sum_j y_j P_jk / den_j with P_jk the
 * (integer) coefficients of the product of the three linear factors:
 * the same polynomial as slice_value's weights, summed in another order
 * (they agree to a few ulps of the stencil's largest |value|). */
static int poly_within(const double *c, double lo, double hi);

static int slice_poly(slice *s)
{
    const sax *a = &s->ax;
    size_t n = a->n, i, j, e;
    int c, k;
    if (s->nch != 2 || !a->exact || n < 2)
        return CTD_OK;
    s->pc = malloc(sizeof(double) * 12 * (n - 1));
    if (s->pc == NULL)
        return CTD_E_NOMEM;
    for (i = 0; i + 1 < n; i++) {
        double *pc = s->pc + 12 * i;
        size_t j0 = i >= 1 ? i - 1 : 0;
        double sh;
        if (j0 > n - 4)
            j0 = n - 4;
        sh = (double)(i - j0);
        for (k = 0; k < 8; k++)
            pc[k] = 0.0;
        for (c = 0; c < 2 && !a->cubic; c++) {
            pc[4 * c] = s->v[i * 2 + (size_t)c];
            pc[4 * c + 1] = s->v[(i + 1) * 2 + (size_t)c] - s->v[i * 2 + (size_t)c];
        }
        for (j = 0; j < 4 && a->cubic; j++) {
            /* P_j(t) = prod_{e != j} (t + sh - e) = t^3 + b2 t^2 + b1 t + b0 */
            double r[3], den = 1.0, b[4];
            int m = 0;
            for (e = 0; e < 4; e++)
                if (e != j) {
                    r[m++] = sh - (double)e;
                    den *= (double)j - (double)e;
                }
            b[3] = 1.0;
            b[2] = r[0] + r[1] + r[2];
            b[1] = r[0] * r[1] + r[1] * r[2] + r[0] * r[2];
            b[0] = r[0] * r[1] * r[2];
            for (c = 0; c < 2; c++) {
                double y = s->v[(j0 + j) * 2 + (size_t)c] / den;
                for (k = 0; k < 4; k++)
                    pc[4 * c + k] += y * b[k];
            }
        }
        for (c = 0; c < 2; c++) {
            pc[8 + 2 * c] = s->limit ? s->clo[i * 2 + (size_t)c] : -HUGE_VAL;
            pc[9 + 2 * c] = s->limit ? s->chi[i * 2 + (size_t)c] : HUGE_VAL;
            if (!poly_within(pc + 4 * c, pc[8 + 2 * c], pc[9 + 2 * c]))
                s->pc_lim = 1;
        }
    }
    return CTD_OK;
}

/* Whether c0 + c1 t + c2 t^2 + c3 t^3 stays in [lo, hi] for t in [0, 1]:
 * its values at the ends and at the roots of its derivative in (0, 1).
 * Where every cell's do, the limiter never acts on the slice and the
 * straight-line path skips it; an extremum that rounding put inside the
 * range by a few ulps leaves a value outside by as little. */
static int poly_within(const double *c, double lo, double hi)
{
    double t[4], qa = 3.0 * c[3], qb = 2.0 * c[2], qc = c[1];
    int nt = 2, k;
    t[0] = 0.0;
    t[1] = 1.0;
    if (qa != 0.0) {
        double disc = qb * qb - 4.0 * qa * qc;
        if (disc >= 0.0) {
            /* the roots without cancellation: q = -(b + sign(b) sqrt(disc))/2 */
            double sq = sqrt(disc), qq = -0.5 * (qb + (qb >= 0.0 ? sq : -sq));
            t[nt++] = qq / qa;
            if (qq != 0.0)
                t[nt++] = qc / qq;
        }
    } else if (qb != 0.0) {
        t[nt++] = -qc / qb;
    }
    for (k = 0; k < nt; k++) {
        double x = t[k], v;
        if (!(x >= 0.0 && x <= 1.0))
            continue;
        v = ((c[3] * x + c[2]) * x + c[1]) * x + c[0];
        if (!(v >= lo && v <= hi))
            return 0;
    }
    return 1;
}

static void slice_free(slice *s)
{
    if (s != NULL) {
        free(s->pc);
        free(s->v);
        s->pc = s->v = s->clo = s->chi = NULL;
    }
}

/* Absolute coordinate x on a slice's axis, made relative if the axis is,
 * and clamped; sets the axis's clamp bit in *bits when it was clamped. */
HOT_INLINE double sax_clamp(const sax *a, double x, unsigned *bits)
{
    if (a->rel)
        x *= a->inv_rel_f;
    if (!(x >= a->lo)) {
        x = a->lo;
        *bits |= a->bit;
    } else if (x > a->hi) {
        x = a->hi;
        *bits |= a->bit;
    }
    return x;
}

/* On an exact uniform axis: the cell i of warped coordinate w and the
 * fraction g - i, g = (w - w0)/dw (axis.h's ctd__uniform_cell). */
HOT_INLINE size_t sax_ucell(const sax *a, double w, double *frac)
{
    return ctd__uniform_cell(a->ax, w, frac);
}

/* The stencil at warped coordinate w of a clamped x on an axis of n >= 2
 * nodes, through axis.h: on exact uniform axes the cell and the weights
 * from g = (w - w0)/dw (no loads of the nodes); elsewhere w limited to the
 * nodes, its cell (buckets, or bisection) and the fraction, or the cubic
 * stencil with its reciprocal Lagrange denominators.  L->i is the cell
 * (the limiter's), L->j0 the stencil's first node. */
HOT_INLINE void sax_place(const sax *a, double w, sloc *L)
{
    const ctd__axis_impl *x = a->ax;
    size_t i;
    double f;
    if (a->exact) {
        i = sax_ucell(a, w, &f);
        if (a->cubic) {
            size_t j0 = ctd__stencil_j0(x, i);
            /* Lagrange weights on the nodes 0, 1, 2, 3 at u = g - j0 =
             * f + (i - j0), exactly (g - j0 is a multiple of ulp(g) below g) */
            L->i = i;
            L->j0 = j0;
            L->m = 4;
            ctd__lagrange4_uniform(f + (double)(i - j0), L->wt);
            return;
        }
    } else {
        w = ctd__in_nodes(x, w);
        i = ctd__cell_of_w(x, w, &f);
        if (a->cubic) {
            /* i is w's cell (walked to it): no refit to check for */
            ctd__stencil st;
            (void)ctd__cubic_stencil_k(x, i, w, &st, 0);
            L->i = st.j0 + (size_t)st.cell;
            L->j0 = st.j0;
            L->m = 4;
            memcpy(L->wt, st.wt, sizeof L->wt);
            return;
        }
        f = ctd__cell_frac(x, i, w);
    }
    L->i = L->j0 = i;
    L->m = 2;
    L->wt[0] = 1.0 - f;
    L->wt[1] = f;
    L->wt[2] = L->wt[3] = 0.0; /* unused; keeps every weight defined */
}

/* Stencil of absolute coordinate x on a slice's axis; sets the axis's clamp
 * bit in *bits when x was clamped. */
HOT_INLINE void sax_locate(const sax *a, double x, sloc *L, unsigned *bits)
{
    x = sax_clamp(a, x, bits);
    if (a->n == 1) {
        L->i = L->j0 = 0;
        L->m = 1;
        L->wt[0] = 1.0;
        L->wt[1] = L->wt[2] = L->wt[3] = 0.0;
        return;
    }
    sax_place(a, ctd__axis_warp(a->ax, x), L);
}

/* The channel's decoding, the lookup's own (ctd__decode_inline: LOG1M
 * through fastmath's 1 - e^-v), finite. */
HOT_INLINE double decode(int enc, double r)
{
    r = ctd__decode_inline(enc, r);
    return fin(r) ? r : 0.0;
}

/* Channel c of a slice at a located stencil: interpolate, limit (tables
 * with a cubic axis), decode.  Stored values are finite and linear weights
 * convex, so only the limiter (cubic) and the decoding can leave the range
 * of the data; the decoded value is checked. */
HOT_INLINE double slice_value(const slice *s, const sloc *L, int c)
{
    const double *v = s->v + L->j0 * (size_t)s->nch + c;
    double r;
    if (L->m == 2) {
        r = L->wt[0] * v[0] + L->wt[1] * v[s->nch];
    } else if (L->m == 4) {
        int k = s->nch;
        r = L->wt[0] * v[0] + L->wt[1] * v[k] + L->wt[2] * v[2 * k] + L->wt[3] * v[3 * k];
    } else {
        r = v[0];
    }
    if (s->limit) {
        size_t cell = L->i * (size_t)s->nch + c;
        if (!(r >= s->clo[cell]))
            r = s->clo[cell];
        if (r > s->chi[cell])
            r = s->chi[cell];
    }
    return s->enc[c] == CTD_ENC_IDENTITY ? r : decode(s->enc[c], r);
}

/* ---- the lobe table's slice ----------------------------------------------- */

/* Table "lobe" at a plan's (p, beta, c): a two-dimensional slice over
 * (u, q), values V[ju][jq] = the tensor sum over the fixed axes' stencils
 * (as slice_build's), and per stencil position (j0 of u, j0 of q) the
 * limiter's range over the whole stencil (free x fixed).  A value is the
 * 4 x 4 (or 2 x 2) sum, limited, then C = e^(V + lnb) with lnb =
 * -ln(N(p)/beta^2) of the material (the table holds the lobe of the
 * normalised NDF; model()'s constants carry N(p)/beta^2). */
typedef struct lslice {
    const ctd__axis_impl *ua, *qa;
    sax su, sq;              /* the same as slice axes (sax_place) */
    size_t nu, nq, mu, mq;   /* nodes, stencil sizes */
    unsigned fixed_bits;
    int limit;
    double *v, *lo, *hi;     /* nu x nq; (nu - mu + 1) x (nq - mq + 1) each */
    double lnb;
    ctd__lobe_pbc k;         /* mesh constants at the clamped (p, beta, c) */
    double hk;               /* KH ln(1 + (pi/2)/WH) */
    /* CTD_PLAN_LANES: the table summed over c's stencil at the plan's c, for
     * lanes that keep c (lpsum_build): per (p, beta) node, at pv + ip psp +
     * ib psb, the nu x nq sums, and at the same offsets from plo and phi,
     * per (u, q) stencil position, the minimum and maximum of the stored
     * values over (c, u, q)'s stencil: a lane then sums its 4 x 4 (p, beta)
     * points and takes the limiter's range of the whole stencil from 16
     * minima and maxima.  pv NULL when not made. */
    double *pv, *plo, *phi;
    size_t psp, psb;
    unsigned pbits;          /* c's clamp bit at the plan's c */
} lslice;

/* A lane's (p, beta) on a plan's lslice pre-summed over c (lane_prep):
 * the stencil's weights and offsets into pv, their clamp bits (with c's)
 * and the mesh constants at the lane's clamped (p, beta) and the plan's c. */
typedef struct llane {
    double cw[16];
    size_t coff[16];
    int nc;
    unsigned bits;
    ctd__lobe_pbc k;
} llane;

static void lslice_free(lslice *L)
{
    free(L->v);
    free(L->pv);
    memset(L, 0, sizeof *L);
}

static size_t stencil_m(const ctd__axis_impl *a)
{
    return a->n == 1 ? 1 : a->cubic ? 4 : 2;
}

/* The sum of the stored values at v + coff[j] weighted by cw[j], j < nc,
 * and their minimum and maximum (values float32 when F32). */
HOT_INLINE double stencil_sum(const void *values, size_t v, const double *cw, const size_t *coff,
                              int nc, double *lo, double *hi, const int F32)
{
    double sum = 0.0, mn = HUGE_VAL, mx = -HUGE_VAL;
    int j;
    for (j = 0; j < nc; j++) {
        double y = ctd__ld(values, v + coff[j], F32);
        sum += cw[j] * y;
        mn = y < mn ? y : mn;
        mx = y > mx ? y : mx;
    }
    *lo = mn;
    *hi = mx;
    return sum;
}

/* The range of the stored values over each (u, q) stencil position of a
 * lobe slice: mn, mx (nu x nq, the minima and maxima over the fixed axes'
 * stencil at each node; overwritten) give lo, hi at iu ostride + iq for
 * the (nu - mu + 1) x (nq - mq + 1) positions, along q then along u. */
static void window_range(double *mn, double *mx, size_t nu, size_t nq, size_t mu, size_t mq,
                         double *lo, double *hi, size_t ostride)
{
    size_t iu, iq, a;
    for (iu = 0; iu < nu; iu++)
        for (iq = 0; iq + mq <= nq; iq++) {
            double l = mn[iu * nq + iq], h = mx[iu * nq + iq];
            for (a = 1; a < mq; a++) {
                l = mn[iu * nq + iq + a] < l ? mn[iu * nq + iq + a] : l;
                h = mx[iu * nq + iq + a] > h ? mx[iu * nq + iq + a] : h;
            }
            mn[iu * nq + iq] = l;
            mx[iu * nq + iq] = h;
        }
    for (iu = 0; iu + mu <= nu; iu++)
        for (iq = 0; iq + mq <= nq; iq++) {
            double l = mn[iu * nq + iq], h = mx[iu * nq + iq];
            for (a = 1; a < mu; a++) {
                l = mn[(iu + a) * nq + iq] < l ? mn[(iu + a) * nq + iq] : l;
                h = mx[(iu + a) * nq + iq] > h ? mx[(iu + a) * nq + iq] : h;
            }
            lo[iu * ostride + iq] = l;
            hi[iu * ostride + iq] = h;
        }
}

/* CTD_E_UNSUPPORTED when t is not a lobe table a slice reproduces (its
 * channel encoded, a relative axis). */
static int lslice_build(lslice *L, const ctd_table *t, double p, double beta, double c,
                        double ln_norm)
{
    size_t coff[MAX_COMBOS], iu, iq, ntu, ntq;
    double cw[MAX_COMBOS], x[5], *fmin, *fmax;
    int nc, ch, rc, d;

    memset(L, 0, sizeof *L);
    ch = ctd_table_channel_index(t, CTD__LOBE_CHANNEL);
    if (ch < 0 || ctd_table_encoding(t, ch) != CTD_ENC_IDENTITY)
        return CTD_E_UNSUPPORTED;
    for (d = 0; d < 5; d++)
        if (t->axes[d].rel_n > 0)
            return CTD_E_UNSUPPORTED;
    if (t->axes[3].n < 2 || t->axes[4].n < 2) /* (one-node u or q: the typed lookups) */
        return CTD_E_UNSUPPORTED;
    x[0] = p;
    x[1] = beta;
    x[2] = c;
    x[3] = x[4] = 0.0;
    if ((rc = fixed_stencils(t, 3, 1u << 4, t->stride, x, cw, coff, &nc, &L->fixed_bits)) !=
        CTD_OK)
        return rc;
    L->ua = &t->axes[3];
    L->qa = &t->axes[4];
    L->nu = L->ua->n;
    L->nq = L->qa->n;
    L->mu = stencil_m(L->ua);
    L->mq = stencil_m(L->qa);
    sax_init(&L->su, L->ua, 3, 1.0); /* (not relative: checked above) */
    sax_init(&L->sq, L->qa, 4, 1.0);
    L->limit = t->any_cubic;
    ntu = L->nu - L->mu + 1;
    ntq = L->nq - L->mq + 1;
    L->v = malloc(sizeof(double) * (3 * L->nu * L->nq + 2 * ntu * ntq));
    if (L->v == NULL)
        return CTD_E_NOMEM;
    fmin = L->v + L->nu * L->nq;
    fmax = fmin + L->nu * L->nq;
    L->lo = fmax + L->nu * L->nq;
    L->hi = L->lo + ntu * ntq;
    for (iu = 0; iu < L->nu; iu++)
        for (iq = 0; iq < L->nq; iq++) {
            const size_t at = iu * L->nq + iq,
                         v = iu * t->stride[3] + iq * t->stride[4] + (size_t)ch;
            L->v[at] = t->vf32 ? stencil_sum(t->values, v, cw, coff, nc, &fmin[at], &fmax[at], 1)
                               : stencil_sum(t->values, v, cw, coff, nc, &fmin[at], &fmax[at], 0);
        }
    window_range(fmin, fmax, L->nu, L->nq, L->mu, L->mq, L->lo, L->hi, ntq);
    /* the mesh is that of the clamped (p, beta, c), as ctd_lobe_lookup's */
    (void)ctd__lobe_clamp(t, x, 3);
    ctd__lobe_pbc_make(&L->k, x[0], x[1], x[2]);
    L->hk = CTD__LOBE_KH * log1p(HALF_PI / CTD__LOBE_WH);
    L->lnb = -ln_norm;
    return CTD_OK;
}

/* The horizon term KH ln(1 + (pi/2 - theta_h)/WH) of the mesh coordinate
 * (the same for every wavelength of a pair). */
HOT_INLINE double lobe_horizon(double th)
{
    return CTD__LOBE_KH * ctd__flog(1.0 + (HALF_PI - th) * (1.0 / CTD__LOBE_WH));
}

/* The mesh coordinate q at (u, theta_h) for mesh constants k, h =
 * lobe_horizon(theta_h), hk = KH ln(1 + (pi/2)/WH): ctd__lobe_mesh_make and
 * ctd__lobe_q's formula with fastmath's ln(1 + x) (x >= 0: within an ulp of
 * its value, so q within ~1e-16 of ctd_lobe_lookup's and C to rounding),
 * the logarithms of the edge term's two factors taken as one. */
HOT_INLINE double lobe_mesh_q(const ctd__lobe_pbc *k, double hk, double u, double th, double h)
{
    double s, ws, w2, w, iwe, te1, f, fh, d, e, q;
    s = 0.5 / (u > 1e-9 ? u : 1e-9);
    ws = s * 2.0 * k->kc;
    w2 = k->wd2 + ws * ws;
    w = sqrt(w2) * (HALF_PI / sqrt(w2 + HALF_PI * HALF_PI));
    iwe = 1.0 / sqrt(k->ae2 + s * s);
    te1 = 1.0 + k->te * iwe;
    fh = ctd__flog(1.0 + HALF_PI / w) +
         CTD__LOBE_KE * ctd__flog((1.0 + (HALF_PI - k->te) * iwe) * te1) + hk;
    d = th - k->te;
    e = 1.0 + fabs(d) * iwe;
    f = ctd__flog(1.0 + th / w) - h + hk + CTD__LOBE_KE * ctd__flog(d >= 0.0 ? e * te1 : te1 / e);
    q = f / fh;
    return q > 0.0 ? (q < 1.0 ? q : 1.0) : 0.0;
}

/* The (u, q) stencils of a lobe slice at u (clamped, its bit into *bits)
 * and theta_h for mesh constants k. */
HOT_INLINE void lslice_place(const lslice *L, const ctd__lobe_pbc *k, double u, double th,
                             double h, sloc *su, sloc *sq, unsigned *bits)
{
    double q, x;
    u = sax_clamp(&L->su, u, bits);
    q = lobe_mesh_q(k, L->hk, u, th, h);
    x = L->su.warp == CTD_WARP_LOG ? ctd__flog(u + L->su.warp_a) : ctd__axis_warp(L->ua, u);
    sax_place(&L->su, x, su);
    sax_place(&L->sq, L->sq.warp == CTD_WARP_LINEAR ? q : ctd__axis_warp(L->qa, q), sq);
}

/* C from the sum r of a lobe stencil limited to [lo, hi] (tables with a
 * cubic axis), lnb = -ln(N(p)/beta^2). */
HOT_INLINE double lobe_finish(int limit, double r, double lo, double hi, double lnb)
{
    if (limit) {
        if (!(r >= lo))
            r = lo;
        if (r > hi)
            r = hi;
    }
    r = ctd__fexp(r + lnb);
    return fin(r) ? r : 0.0;
}

/* C(theta_h) at u from a lobe slice, h = lobe_horizon(theta_h); u's clamp
 * bit into *bits. */
HOT_INLINE double lslice_C(const lslice *L, double u, double th, double h, unsigned *bits)
{
    sloc su, sq;
    const double *v;
    double r = 0.0;
    size_t at;
    int a, b;
    lslice_place(L, &L->k, u, th, h, &su, &sq, bits);
    v = L->v + su.j0 * L->nq + sq.j0;
    if (su.m == 4 && sq.m == 4) {
        /* the shipped tables' stencils, written out (the same sums) */
        const size_t nq = L->nq;
        for (a = 0; a < 4; a++) {
            const double *va = v + (size_t)a * nq;
            r += su.wt[a] * (((sq.wt[0] * va[0] + sq.wt[1] * va[1]) + sq.wt[2] * va[2]) + sq.wt[3] * va[3]);
        }
    } else {
        for (a = 0; a < su.m; a++) {
            double ra = 0.0;
            for (b = 0; b < sq.m; b++)
                ra += sq.wt[b] * v[(size_t)a * L->nq + (size_t)b];
            r += su.wt[a] * ra;
        }
    }
    at = su.j0 * (L->nq - L->mq + 1) + sq.j0;
    return lobe_finish(L->limit, r, L->limit ? L->lo[at] : 0.0, L->limit ? L->hi[at] : 0.0,
                       L->lnb);
}

/* C(theta_h) at u for a lane's (p, beta) f on a lobe slice pre-summed over
 * c, lnb = -ln(N(p)/beta^2) of the lane; u's clamp bit into *bits (the
 * fixed axes' are f->bits).  The value and limiter of ctd__lobe_eval
 * (runtime/lobe.c), the sums in another order. */
HOT_INLINE double llane_C(const lslice *L, const llane *f, double lnb, double u, double th,
                          double h, unsigned *bits)
{
    sloc su, sq;
    double r = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL, acc[16] = {0.0};
    size_t base, nq = L->nq;
    int a, b, j;
    lslice_place(L, &f->k, u, th, h, &su, &sq, bits);
    base = su.j0 * nq + sq.j0;
    /* 4 x 4 (u, q) stencils (lpsum_build): the (p, beta) points' weights on
     * each node first (rows of 4 contiguous values), then (u, q)'s */
    for (j = 0; j < f->nc; j++) {
        const size_t o = f->coff[j] + base;
        const double *v = L->pv + o, wj = f->cw[j];
        for (a = 0; a < 4; a++)
            for (b = 0; b < 4; b++)
                acc[4 * a + b] += wj * v[(size_t)a * nq + (size_t)b];
        lo = L->plo[o] < lo ? L->plo[o] : lo;
        hi = L->phi[o] > hi ? L->phi[o] : hi;
    }
    for (a = 0; a < 4; a++)
        r += su.wt[a] * (sq.wt[0] * acc[4 * a] + sq.wt[1] * acc[4 * a + 1] +
                         sq.wt[2] * acc[4 * a + 2] + sq.wt[3] * acc[4 * a + 3]);
    return lobe_finish(L->limit, r, lo, hi, lnb);
}

/* ---- per-call / per-plan state ------------------------------------------------ */

/* Constants of one wavelength. */
typedef struct wlc {
    double B;      /* b / lambda                                        */
    double kx;     /* (4 pi sigma_s / lambda)^2                         */
    double kd;     /* q N(p)/beta^2 B^2 (c - 1) / (2 pi)                */
    double fe, f4; /* Fresnel constants eta^2 - k^2, 4 eta^2 k^2        */
    double alb;    /* diffuse albedo                                    */
} wlc;

/* Everything that does not change from one direction pair to the next. */
typedef struct prep {
    ctd_material m;
    ctd_brdf_tables t;
    double norm;      /* N(p) / beta^2                                  */
    double ln_norm;   /* ln(N(p) / beta^2)                              */
    double q;         /* q_scale (0 means 1)                            */
    double inv_beta2; /* 1 / beta^2                                     */
    double cexp;      /* -(c + 1) / 2                                   */
    double fe, f4;    /* Fresnel constants of the scalar eta + i k      */
    size_t nw;
    const double *wl;
    const wlc *wc;    /* per-wavelength constants (plans), else NULL    */
    unsigned lobes;
    int need_g, need_t, need_conv, need_diffuse, spectral_ior;
    const slice *g1s; /* plans: 1-D slices, or NULL for typed lookups   */
    const slice *rns; /* nw slices                                      */
    const slice *cvs;
    const struct lslice *lbs; /* plans: table "lobe" at (p, beta, c), or NULL */
    /* lanes that keep the plan's c but not its (p, beta): their stencil on
     * the plan's lobe slice pre-summed over c (lbp), or NULL */
    const struct lslice *lbp;
    const struct llane *lbx;
    /* Lanes (ctd_brdf_plan_eval_lanes) whose p (g1), or p, beta, c (conv)
     * differ from the plan's: the table at the lane's fixed coordinates
     * along the plan's slice axis, or NULL */
    const struct lfix *g1x, *cvx;
    const struct lfix *rnx; /* ... renorm at the lane's b/lambda_j and the
                               plan's c (a psum): nw of them, or NULL    */
    int g1_fused;     /* g1 slice on a rational warp, exact uniform, n >= 2 */
    double g1_xs;     /* beta / f: X = g1_xs sin theta                  */
    int fast;         /* plan whose lookups are all slices: eval_slice() */
    int p_gen;        /* p not 1, 2, 1/2: x^p = e^(p ln x) (epd_pow)      */
    double dx_cut;    /* (tan^2/beta^2) beyond which (.)^p > 746: D = 0 */
    int cv_lin2;      /* conv slice: 2 channels, linear, exact uniform,
                         no limiter, identity encodings                 */
    int cv_cub2;      /* else: 2 channels, exact uniform, per-cell
                         cubics (slice_poly), uprime identity,
                         scale identity or ln (cv_ln)                    */
    int cv_ln;        /* ... scale stored as its ln: the straight-line
                         path folds it into the lobe's exp              */
    int rn_sq;        /* renorm slices on the warp w = x^2, x >= 0      */
    double rn_lo2, rn_hi2; /* their clamp range, squared                */
    int rn_pos;       /* every renorm slice's pos                       */
    /* Plans of the common kind (ctd_brdf_plan_create): the straight-line
     * specialisation of model() for the plan's number of wavelengths, which
     * returns DEFER when it leaves the pair to the general one; NULL
     * otherwise. */
    int (*quick)(const struct prep *s, const double *wi, const double *wo, double *out,
                 unsigned *clamped);
} prep;

/* sin^2 theta_d clamped to the range of the renorm slices of an rn_sq plan
 * (their axis warped by x^2), with the axis's clamp bit added to *bits
 * when it was clamped. */
HOT_INLINE double rn_w2(const prep *s, double sd2, unsigned *bits)
{
    if (!(sd2 >= s->rn_lo2)) {
        *bits |= s->rns[0].ax.bit;
        return s->rn_lo2;
    }
    if (sd2 > s->rn_hi2) {
        *bits |= s->rns[0].ax.bit;
        return s->rn_hi2;
    }
    return sd2;
}

static int prepare(prep *s, const ctd_brdf_tables *tables, const ctd_material *mat,
                   size_t nw, const double *wl, unsigned lobes)
{
    size_t j;
    double ln_n;
    int rc;
    if ((rc = load_material(mat, &s->m)) != CTD_OK)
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
    s->inv_beta2 = 1.0 / (s->m.beta * s->m.beta);
    s->cexp = -0.5 * (s->m.c + 1.0);
    s->fe = fresnel_e(s->m.eta, s->m.k);
    s->f4 = fresnel_f4(s->m.eta, s->m.k);
    s->nw = nw;
    s->wl = wl;
    s->wc = NULL;
    s->lobes = lobes;
    s->need_g = (lobes & (CTD_LOBE_SPECULAR | CTD_LOBE_DIFFRACTION)) != 0;
    s->need_t = s->need_g && s->m.sigma_s > 0.0;
    s->need_conv = (lobes & CTD_LOBE_DIFFRACTION) != 0 && s->m.sigma_s > 0.0;
    s->need_diffuse = (lobes & CTD_LOBE_DIFFUSE) != 0 &&
                      (s->m.albedo_wl != NULL || s->m.albedo > 0.0);
    s->spectral_ior = s->m.eta_wl != NULL || s->m.k_wl != NULL;
    if ((rc = load_tables(tables, &s->t, s->need_g, s->need_t, s->need_conv)) != CTD_OK)
        return rc;
    s->g1s = s->rns = s->cvs = NULL;
    s->lbs = s->lbp = NULL;
    s->lbx = NULL;
    s->g1x = s->cvx = s->rnx = NULL;
    s->g1_fused = s->rn_sq = s->fast = s->cv_lin2 = s->cv_cub2 = s->cv_ln = 0;
    s->rn_pos = 0;
    s->quick = NULL;
    s->p_gen = s->m.p != 1.0 && s->m.p != 2.0 && s->m.p != 0.5;
    s->dx_cut = HUGE_VAL; /* plans: where e^-y = 0 (ctd_brdf_plan_create) */
    return CTD_OK;
}

static void wl_const(const prep *s, size_t j, wlc *w)
{
    const ctd_material *m = &s->m;
    double lambda = s->wl[j], x;
    w->B = m->b / lambda;
    x = 4.0 * PI * m->sigma_s / lambda;
    w->kx = x * x;
    w->kd = s->q * s->norm * w->B * w->B * (m->c - 1.0) / (2.0 * PI);
    if (s->spectral_ior) {
        double eta = m->eta_wl ? m->eta_wl[j] : m->eta;
        double k = m->k_wl ? m->k_wl[j] : m->k;
        w->fe = fresnel_e(eta, k);
        w->f4 = fresnel_f4(eta, k);
    } else {
        w->fe = s->fe;
        w->f4 = s->f4;
    }
    w->alb = m->albedo_wl ? m->albedo_wl[j] : m->albedo;
}

/* ---- the pieces ------------------------------------------------------------- */

/* A table pre-summed over one fixed axis pc of a plan's slice (conv and
 * renorm along c, which textures and spectral renderers rarely vary) at the
 * plan's coordinate on pc, for every node of the free axis sd and of the
 * other fixed axes (plans made with CTD_PLAN_LANES): per node of the other
 * fixed axes (the last fastest), three runs of n_sd x nch values (per node
 * of sd, per channel): the sums of pc's stencil weights times the stored
 * values, the minima and the maxima of those stored values.  A lane that keeps the plan's coordinate
 * on pc then sums the other fixed axes' stencils only (conv: the 16 (p,
 * beta) points per u node instead of 64; renorm: the 4 b/lambda points
 * instead of 16), and the minimum over its stencil of these minima (the
 * maximum of the maxima) is the minimum over the table's whole stencil: the
 * value and the limiter's range of the table path, the sums in another
 * order. */
typedef struct psum {
    double *a;
    size_t stride[CTD_MAX_RANK]; /* of each axis's nodes in a: sd nch, pc 0 */
    size_t moff;       /* n_sd nch: the minima follow the sums at moff, the
                          maxima at 2 moff                               */
    unsigned bits;     /* clamp bit of pc at the plan's coordinate        */
    int pc;
    size_t bytes;
} psum;

/* Larger pre-summed arrays are not made (the lanes then read the table). */
#define PSUM_MAX_BYTES ((size_t)32 << 20)

/* One point's runs of a psum (psum_build): node k of sd, channel c of the
 * table's values from tb, pc's stencil (cw, coff, nc), values float32 when
 * F32 (a constant after inlining, as nc for a cubic pc). */
HOT_INLINE void psum_point(const ctd_table *t, size_t tb, int sd, const int *ch, int nch,
                           const double *cw, const size_t *coff, int nc, double *dst,
                           size_t moff, const int F32)
{
    const size_t ns = t->axes[sd].n, ks = t->stride[sd];
    size_t k;
    int c;
    for (k = 0; k < ns; k++)
        for (c = 0; c < nch; c++) {
            const size_t at = k * (size_t)nch + (size_t)c;
            dst[at] = stencil_sum(t->values, tb + k * ks + (size_t)ch[c], cw, coff, nc,
                                  &dst[moff + at], &dst[2 * moff + at], F32);
        }
}

/* The psum of table t along sd, summed over pc at coords[pc], for the
 * channels ch[0..nch-1]; CTD_E_UNSUPPORTED where the lanes' table path has
 * to stay (pc relative to another axis: its stencil would depend on the
 * lane; more than PSUM_MAX_BYTES), CTD_E_NOMEM. */
static int psum_build(psum *ps, const ctd_table *t, int sd, int pc, const double *coords,
                      const int *ch, int nch)
{
    double cw[MAX_COMBOS];
    size_t coff[MAX_COMBOS], n, nsd, npts, q;
    unsigned skip = 0;
    int d, nc, rc;
    memset(ps, 0, sizeof *ps);
    if (pc == sd || pc < 0 || pc >= t->rank || sd < 0 || sd >= t->rank ||
        t->axes[pc].rel_n > 0 || nch < 1 || nch > 2)
        return CTD_E_UNSUPPORTED;
    for (d = 0; d < t->rank; d++)
        if (d != sd && d != pc)
            skip |= 1u << d;
    /* pc's stencil alone, on the table's strides */
    if ((rc = fixed_stencils(t, sd, skip, t->stride, coords, cw, coff, &nc, &ps->bits)) !=
        CTD_OK)
        return rc;
    ps->moff = t->axes[sd].n * (size_t)nch;
    nsd = 3 * ps->moff;
    ps->stride[sd] = (size_t)nch;
    ps->pc = pc;
    n = nsd;
    for (d = t->rank - 1; d >= 0; d--) {
        if (d == sd)
            continue;
        if (d == pc) {
            ps->stride[d] = 0;
            continue;
        }
        if (t->axes[d].n > PSUM_MAX_BYTES / sizeof(double) / n)
            return CTD_E_UNSUPPORTED;
        ps->stride[d] = n;
        n *= t->axes[d].n;
    }
    ps->a = malloc(sizeof(double) * n);
    if (ps->a == NULL)
        return CTD_E_NOMEM;
    ps->bytes = sizeof(double) * n;
    npts = n / nsd;
    for (q = 0; q < npts; q++) {
        size_t r = q, tb = 0;
        double *dst = ps->a + q * nsd;
        for (d = t->rank - 1; d >= 0; d--)
            if (d != sd && d != pc) {
                tb += (r % t->axes[d].n) * t->stride[d];
                r /= t->axes[d].n;
            }
        if (t->vf32 && nc == 4)
            psum_point(t, tb, sd, ch, nch, cw, coff, 4, dst, ps->moff, 1);
        else if (t->vf32)
            psum_point(t, tb, sd, ch, nch, cw, coff, nc, dst, ps->moff, 1);
        else
            psum_point(t, tb, sd, ch, nch, cw, coff, nc, dst, ps->moff, 0);
    }
    return CTD_OK;
}

static void psum_free(psum *ps)
{
    free(ps->a);
    ps->a = NULL;
    ps->bytes = 0;
}

/* One (p, beta) node's runs of an lslice's pre-summed arrays (lpsum_build):
 * the table's values from tb (channel included), c's stencil (cw, coff,
 * nc); mn, mx scratch of nu nq. */
HOT_INLINE void lpsum_node(const ctd_table *t, size_t tb, const double *cw, const size_t *coff,
                           int nc, const lslice *L, size_t at, double *mn, double *mx,
                           const int F32)
{
    const size_t nu = L->nu, nq = L->nq, s3 = t->stride[3], s4 = t->stride[4];
    size_t iu, iq;
    for (iu = 0; iu < nu; iu++)
        for (iq = 0; iq < nq; iq++)
            L->pv[at + iu * nq + iq] = stencil_sum(t->values, tb + iu * s3 + iq * s4, cw, coff,
                                                   nc, &mn[iu * nq + iq], &mx[iu * nq + iq], F32);
    window_range(mn, mx, nu, nq, L->mu, L->mq, L->plo + at, L->phi + at, nq);
}

/* The lobe slice's arrays pre-summed over c at the plan's c (CTD_PLAN_LANES;
 * lslice's pv): CTD_E_UNSUPPORTED above PSUM_MAX_BYTES, for u or q not
 * cubic (4-point stencils: the shipped tables') or for a layout
 * fixed_stencils does not take (the lanes then read the table),
 * CTD_E_NOMEM. */
static int lpsum_build(lslice *L, const ctd_table *t, double c)
{
    size_t coff[MAX_COMBOS], n, ip, ib, np = t->axes[0].n, nb = t->axes[1].n;
    double cw[MAX_COMBOS], x[5], *mn;
    int nc, rc, ch = ctd_table_channel_index(t, CTD__LOBE_CHANNEL);
    x[0] = x[1] = x[3] = x[4] = 0.0;
    x[2] = c;
    if ((rc = fixed_stencils(t, 3, 1u << 0 | 1u << 1 | 1u << 4, t->stride, x, cw, coff, &nc,
                             &L->pbits)) != CTD_OK)
        return rc;
    L->psb = L->nu * L->nq;
    L->psp = nb * L->psb;
    if (L->mu != 4 || L->mq != 4 || np * nb > PSUM_MAX_BYTES / (3 * sizeof(double)) / L->psb)
        return CTD_E_UNSUPPORTED;
    n = np * L->psp;
    L->pv = malloc(sizeof(double) * 3 * n);
    mn = malloc(sizeof(double) * 2 * L->psb);
    if (L->pv == NULL || mn == NULL) {
        free(mn);
        free(L->pv);
        L->pv = NULL;
        return CTD_E_NOMEM;
    }
    L->plo = L->pv + n;
    L->phi = L->plo + n;
    for (ip = 0; ip < np; ip++)
        for (ib = 0; ib < nb; ib++) {
            size_t tb = ip * t->stride[0] + ib * t->stride[1] + (size_t)ch,
                   at = ip * L->psp + ib * L->psb;
            if (t->vf32 && nc == 4)
                lpsum_node(t, tb, cw, coff, 4, L, at, mn, mn + L->psb, 1);
            else if (t->vf32)
                lpsum_node(t, tb, cw, coff, nc, L, at, mn, mn + L->psb, 1);
            else
                lpsum_node(t, tb, cw, coff, nc, L, at, mn, mn + L->psb, 0);
        }
    free(mn);
    return CTD_OK;
}

/* A lane's llane at (p, beta) on L (its pv made); CTD_E_UNSUPPORTED as
 * fixed_stencils. */
static int llane_build(llane *f, const lslice *L, const ctd_table *t, double p, double beta,
                       double c)
{
    size_t st[5];
    double x[5];
    int rc;
    st[0] = L->psp;
    st[1] = L->psb;
    st[2] = 0;
    st[3] = L->nq;
    st[4] = 1;
    x[0] = p;
    x[1] = beta;
    x[2] = c;
    x[3] = x[4] = 0.0;
    if ((rc = fixed_stencils(t, 3, 1u << 2 | 1u << 4, st, x, f->cw, f->coff, &f->nc, &f->bits)) !=
        CTD_OK)
        return rc;
    if (f->nc > 16)
        return CTD_E_UNSUPPORTED;
    f->bits |= L->pbits;
    (void)ctd__lobe_clamp(t, x, 3);
    ctd__lobe_pbc_make(&f->k, x[0], x[1], x[2]);
    return CTD_OK;
}

/* A table at a lane's fixed coordinates along the free axis of one of the
 * plan's slices, without building the slice: every combination of the
 * fixed axes' stencils (weight cw, offset coff), clamped as in a lookup,
 * and the free axis's 1/f when it is relative to a fixed one.  A value is
 * then the sum over the combinations of the free axis's stencil (the
 * slice's sax_locate) on the stored values, limited over the whole stencil
 * (tables with a cubic axis, spec 7.2) and decoded: what ctd_table_eval
 * computes, the sums in another order.  On a psum (ps not NULL) the
 * combinations are those of the fixed axes but pc, their offsets into the
 * psum's array, channel c at c: each reads a sum, a minimum (moff further)
 * and a maximum (2 moff). */
typedef struct lfix {
    const slice *sl;   /* the plan's slice: free axis, encodings, limiter */
    const ctd_table *t; /* the table (its values as float or double: ctd__value) */
    const double *ps;  /* or a psum's array (NULL: the table)             */
    size_t moff;       /* the psum's moff                                */
    size_t stride;     /* of the free axis                               */
    int nc;
    double rel_scale;  /* the lane's 1/f over the plan's (relative axis) */
    unsigned bits;     /* clamp bits of the fixed coordinates            */
    int ch[2];         /* the slice's channels in the table              */
    double cw[MAX_COMBOS];
    size_t coff[MAX_COMBOS];
} lfix;

/* The lfix of table t (sliced along axis sd by sl, channels ch) at coords,
 * read from ps (built at coords[ps->pc]) when not NULL; CTD_E_UNSUPPORTED
 * for what slice_build would not slice either. */
static int lfix_build(lfix *f, const slice *sl, const ctd_table *t, int sd,
                      const double *coords, const int *ch, const psum *ps)
{
    int rc;
    f->sl = sl;
    f->t = t;
    f->ps = ps != NULL ? ps->a : NULL;
    f->moff = ps != NULL ? ps->moff : 0;
    f->stride = ps != NULL ? ps->stride[sd] : t->stride[sd];
    f->ch[0] = ps != NULL ? 0 : ch[0];
    f->ch[1] = sl->nch > 1 ? (ps != NULL ? 1 : ch[1]) : f->ch[0];
    f->rel_scale = 1.0;
    if (t->axes[sd].rel_n > 0)
        f->rel_scale = 1.0 / ctd__rel_factor(&t->axes[sd], coords[t->axes[sd].rel_axis]) /
                       sl->ax.inv_rel_f;
    if (!fin(f->rel_scale))
        return CTD_E_UNSUPPORTED;
    if (ps == NULL)
        return fixed_stencils(t, sd, 0, t->stride, coords, f->cw, f->coff, &f->nc, &f->bits);
    rc = fixed_stencils(t, sd, 1u << ps->pc, ps->stride, coords, f->cw, f->coff, &f->nc,
                        &f->bits);
    f->bits |= ps->bits;
    return rc;
}

/* Node value at offset v (node k of the free axis k stride + ch[c]) of a
 * psum lfix: the combinations' weights on the sums, and the minimum and
 * maximum of their stored values. */
HOT_INLINE void psum_node(const lfix *f, size_t v, double *sum, double *lo, double *hi)
{
    const double *a = f->ps + v;
    const size_t mo = f->moff;
    double r = 0.0, mn = HUGE_VAL, mx = -HUGE_VAL;
    int j;
    for (j = 0; j < f->nc; j++) {
        const double *y = a + f->coff[j];
        r += f->cw[j] * y[0];
        mn = y[mo] < mn ? y[mo] : mn;
        mx = y[2 * mo] > mx ? y[2 * mo] : mx;
    }
    *sum = r;
    *lo = mn;
    *hi = mx;
}


/* Channel c's value r of slice sl's table limited to [lo, hi] (tables
 * with a cubic axis) and decoded. */
HOT_INLINE double limit_decode(const slice *sl, int c, double r, double lo, double hi)
{
    if (sl->limit) {
        if (!(r >= lo))
            r = lo;
        if (r > hi)
            r = hi;
    }
    return sl->enc[c] == CTD_ENC_IDENTITY ? r : decode(sl->enc[c], r);
}

/* Channel c of a psum lfix at a located stencil L of the free axis (its
 * slice's sax_locate; the free axis not relative, or at the plan's 1/f):
 * L's weights on the node values, limited to the stencil's range, decoded. */
HOT_INLINE double lfix_at(const lfix *f, const sloc *L, int c)
{
    const size_t v = L->j0 * f->stride + (size_t)f->ch[c];
    double r = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
    int e;
    for (e = 0; e < L->m; e++) {
        double y, a, b;
        psum_node(f, v + (size_t)e * f->stride, &y, &a, &b);
        r += L->wt[e] * y;
        lo = a < lo ? a : lo;
        hi = b > hi ? b : hi;
    }
    return limit_decode(f->sl, c, r, lo, hi);
}

/* The slice's channels (1 or 2) of an lfix at absolute coordinate x of
 * the free axis, into out; the free axis's clamp bit added to *bits. */
static void lfix_values(const lfix *f, double x, double *out, unsigned *bits)
{
    const slice *sl = f->sl;
    sloc L;
    int q, e, c;
    sax_locate(&sl->ax, x * f->rel_scale, &L, bits);
    if (f->ps != NULL) {
        for (c = 0; c < sl->nch; c++)
            out[c] = lfix_at(f, &L, c);
        return;
    }
    if (L.m == 2 && !sl->limit) {
        /* linear along the free axis, no limiter: the common layouts */
        const size_t st = f->stride;
        const double w0 = L.wt[0], w1 = L.wt[1];
        for (c = 0; c < sl->nch; c++) {
            const size_t v = L.j0 * st + (size_t)f->ch[c];
            double r = 0.0;
            for (q = 0; q < f->nc; q++)
                r += f->cw[q] * (w0 * ctd__value(f->t, v + f->coff[q]) +
                                 w1 * ctd__value(f->t, v + f->coff[q] + st));
            out[c] = sl->enc[c] == CTD_ENC_IDENTITY ? r : decode(sl->enc[c], r);
        }
        return;
    }
    for (c = 0; c < sl->nch; c++) {
        const size_t v = L.j0 * f->stride + (size_t)f->ch[c];
        double r = 0.0, lo = HUGE_VAL, hi = -HUGE_VAL;
        for (q = 0; q < f->nc; q++) {
            const size_t vq = v + f->coff[q];
            double part = 0.0;
            for (e = 0; e < L.m; e++) {
                double y = ctd__value(f->t, vq + (size_t)e * f->stride);
                part += L.wt[e] * y;
                lo = y < lo ? y : lo;
                hi = y > hi ? y : hi;
            }
            r += f->cw[q] * part;
        }
        out[c] = limit_decode(sl, c, r, lo, hi);
    }
}

/* Wavelengths per block of the per-wavelength phases. */
#define WB 8

/* Channels 0 and 1 of a two-channel lfix (conv's) at the coordinates x[q]
 * with use[q] set, q < nb <= WB, into r0[q], r1[q]; the free axis's clamp
 * bit added to *bits.  The wavelengths' stencils along the free axis
 * overlap (u = B_j cos theta_d, B_j = b/lambda_j), so the node values
 * V_k = sum of the combinations' weights times the stored values, and their
 * minima and maxima, are formed once for the nodes of all the stencils
 * together (at most LFIX_SPAN of them; beyond, lfix_values per
 * coordinate); each value is then its stencil's weights on V, limited to
 * the stencil's range and decoded: the plan's slice rule (slice_value) at
 * the lane's coordinates. */
#define LFIX_SPAN 8
static void lfix_values2(const lfix *f, const double *x, const int *use, size_t nb, double *r0,
                         double *r1, unsigned *bits)
{
    const slice *sl = f->sl;
    sloc L[WB];
    double V[LFIX_SPAN][2], mn[LFIX_SPAN][2], mx[LFIX_SPAN][2];
    size_t lo = (size_t)-1, hi = 0, k, q;
    int c, e, j;
    for (q = 0; q < nb; q++)
        if (use[q]) {
            sax_locate(&sl->ax, x[q] * f->rel_scale, &L[q], bits);
            lo = L[q].j0 < lo ? L[q].j0 : lo;
            hi = L[q].j0 + (size_t)L[q].m > hi ? L[q].j0 + (size_t)L[q].m : hi;
        }
    if (hi <= lo)
        return;
    if (hi - lo > LFIX_SPAN) {
        for (q = 0; q < nb; q++)
            if (use[q]) {
                double r[2];
                lfix_values(f, x[q], r, bits);
                r0[q] = r[0];
                r1[q] = r[1];
            }
        return;
    }
    if (f->ps != NULL) {
        /* point by point, each point's sums, minima and maxima contiguous
         * over kk = 2 (k - lo) + c (an even count: two at a time) */
        const size_t nkk = 2 * (hi - lo), mo = f->moff;
        double *Vf = &V[0][0], *mnf = &mn[0][0], *mxf = &mx[0][0];
        for (k = 0; k < nkk; k++) {
            Vf[k] = 0.0;
            mnf[k] = HUGE_VAL;
            mxf[k] = -HUGE_VAL;
        }
        for (j = 0; j < f->nc; j++) {
            const double *a = f->ps + lo * f->stride + f->coff[j], *am = a + mo,
                         *ax = a + 2 * mo, w = f->cw[j];
            for (k = 0; k < nkk; k += 2) {
                Vf[k] += w * a[k];
                Vf[k + 1] += w * a[k + 1];
                mnf[k] = am[k] < mnf[k] ? am[k] : mnf[k];
                mnf[k + 1] = am[k + 1] < mnf[k + 1] ? am[k + 1] : mnf[k + 1];
                mxf[k] = ax[k] > mxf[k] ? ax[k] : mxf[k];
                mxf[k + 1] = ax[k + 1] > mxf[k + 1] ? ax[k + 1] : mxf[k + 1];
            }
        }
    }
    for (k = lo; k < hi && f->ps == NULL; k++)
        for (c = 0; c < 2; c++) {
            const size_t v = k * f->stride + (size_t)f->ch[c];
            double sum = 0.0, a = HUGE_VAL, b = -HUGE_VAL;
            for (j = 0; j < f->nc; j++) {
                double y = ctd__value(f->t, v + f->coff[j]);
                sum += f->cw[j] * y;
                a = y < a ? y : a;
                b = y > b ? y : b;
            }
            V[k - lo][c] = sum;
            mn[k - lo][c] = a;
            mx[k - lo][c] = b;
        }
    for (q = 0; q < nb; q++) {
        double r[2];
        if (!use[q])
            continue;
        for (c = 0; c < 2; c++) {
            double a = HUGE_VAL, b = -HUGE_VAL, t = 0.0;
            for (e = 0; e < L[q].m; e++) {
                size_t at = L[q].j0 + (size_t)e - lo;
                t += L[q].wt[e] * V[at][c];
                a = mn[at][c] < a ? mn[at][c] : a;
                b = mx[at][c] > b ? mx[at][c] : b;
            }
            r[c] = limit_decode(sl, c, t, a, b);
        }
        r0[q] = r[0];
        r1[q] = r[1];
    }
}

static int g1_of(const prep *s, double c, double sn, double *g1, unsigned *cl)
{
    double t, g;
    unsigned bits = 0;
    int rc;
    *g1 = 1.0;
    if (sn <= 0.0)
        return CTD_OK;                     /* t = 0: no masking at all */
    t = s->m.beta * sn / c;
    if (!fin(t)) {
        *g1 = 0.0;                         /* at the horizon: G1 = 0, so G = 0 */
        return CTD_OK;
    }
    if (s->g1x != NULL) {
        lfix_values(s->g1x, t, &g, &bits);
        bits |= s->g1x->bits;
        goto have_g;
    }
    if (s->t.g1 == NULL) {
        double lam;
        if ((rc = s->t.direct->g1_lambda(t, s->m.p, &lam)) != CTD_OK)
            return rc;
        *g1 = 1.0 / (1.0 + lam);
        return CTD_OK;
    }
    if (s->g1s != NULL) {
        sloc L;
        sax_locate(&s->g1s->ax, t, &L, &bits);
        bits |= s->g1s->fixed_bits;
        if (bits == 0 || !(s->t.flags & CTD_FALLBACK_DIRECT)) {
            g = slice_value(s->g1s, &L, 0);
            goto have_g;
        }
        bits = 0;
    }
    rc = ctd_g1_lookup(s->t.g1, s->m.p, t, &g, &bits);
    if (rc == CTD_OK && bits != 0 && (s->t.flags & CTD_FALLBACK_DIRECT))
        rc = s->t.direct->g1_direct(t, s->m.p, &g);
    if (rc != CTD_OK)
        return rc;
have_g:
    if (bits != 0)
        *cl |= CTD_BRDF_G1;
    /* an interpolated G1 slightly above 1 is 1 (Lambda >= 0) */
    *g1 = g > 1.0 ? 1.0 : (g > 0.0 ? g : 0.0);
    return CTD_OK;
}

/* g1_of for a plan with a g1 slice and no CTD_FALLBACK_DIRECT. */
HOT_INLINE double g1_slice(const prep *s, double c, double sn, unsigned *cl)
{
    double t, g;
    unsigned bits = s->g1s->fixed_bits;
    sloc L;
    if (sn <= 0.0)
        return 1.0;
    if (s->g1_fused && c > 1e-300) {
        /* t = beta sn / c on the rational warp w = x / (x + a) of the
         * relative coordinate x = t / f: w = X / (X + a c), X = beta sn / f,
         * one division for two; clamping compared as X against lo c, hi c */
        const sax *a = &s->g1s->ax;
        double X = s->g1_xs * sn, w;
        if (X >= a->lo * c && X <= a->hi * c) {
            w = X / (X + a->warp_a * c);
            sax_place(a, w, &L);
            if (bits != 0)
                *cl |= CTD_BRDF_G1;
            g = slice_value(s->g1s, &L, 0);
            return g > 1.0 ? 1.0 : (g > 0.0 ? g : 0.0);
        }
    }
    t = s->m.beta * sn / c;
    if (!fin(t))
        return 0.0;
    sax_locate(&s->g1s->ax, t, &L, &bits);
    if (bits != 0)
        *cl |= CTD_BRDF_G1;
    g = slice_value(s->g1s, &L, 0);
    return g > 1.0 ? 1.0 : (g > 0.0 ? g : 0.0);
}

/* T at (sin theta_d = sd, B, c) for wavelength j; *loc caches the cell of sd
 * on the renorm slices (shared by every wavelength). */
typedef struct rloc {
    int done;
    sloc L;
    unsigned bits;
} rloc;

static int renorm_of(const prep *s, size_t j, double sd, double B, rloc *loc, double *T,
                     unsigned *cl)
{
    unsigned bits = 0;
    int rc;
    if (s->t.renorm == NULL)
        return s->t.direct->sigma_rel2(sd, B, s->m.c, 0.0, T);
    if (s->rnx != NULL) {
        /* a lane's b/lambda_j at the plan's c (lane_prep), the cell of sd
         * located once on the plan's first slice (the psums' free axis) */
        if (!loc->done) {
            loc->bits = 0;
            sax_locate(&s->rnx[0].sl->ax, sd, &loc->L, &loc->bits);
            loc->done = 1;
        }
        *T = lfix_at(&s->rnx[j], &loc->L, 0);
        if ((loc->bits | s->rnx[j].bits) != 0)
            *cl |= CTD_BRDF_RENORM;
        return CTD_OK;
    }
    if (s->rns != NULL) {
        const slice *r = &s->rns[j];
        if (!loc->done) {
            loc->bits = 0;
            sax_locate(&r->ax, sd, &loc->L, &loc->bits);
            loc->done = 1;
        }
        bits = loc->bits | r->fixed_bits;
        if (bits == 0 || !(s->t.flags & CTD_FALLBACK_DIRECT)) {
            *T = slice_value(r, &loc->L, 0);
            if (bits != 0)
                *cl |= CTD_BRDF_RENORM;
            return CTD_OK;
        }
        bits = 0;
    }
    rc = ctd_renorm_lookup(s->t.renorm, sd, B, s->m.c, T, &bits);
    if (rc == CTD_OK && bits != 0 && (s->t.flags & CTD_FALLBACK_DIRECT))
        rc = s->t.direct->sigma_rel2(sd, B, s->m.c, 0.0, T);
    if (bits != 0)
        *cl |= CTD_BRDF_RENORM;
    return rc;
}

/* The conv table's (scale, uprime) at u = B cos theta_d; without a table
 * C(theta_h) itself from the direct convolution, flagged by *direct. */
static int conv_pair(const prep *s, double u, double sh2, double ch, double *r0, double *r1,
                     int *direct, unsigned *cl)
{
    unsigned bits = 0;
    int rc;
    *direct = 0;
    if (s->t.conv == NULL) {
        *direct = 1;
        *r1 = 0.0;
        return s->t.direct->conv_direct(atan2(sqrt(sh2), ch), s->m.p, s->m.beta, s->m.c, u, r0);
    }
    if (s->cvx != NULL) {
        double r[2];
        lfix_values(s->cvx, u, r, &bits);
        bits |= s->cvx->bits;
        *r0 = r[0];
        *r1 = r[1];
        goto have_r;
    }
    if (s->cvs != NULL) {
        sloc L;
        sax_locate(&s->cvs->ax, u, &L, &bits);
        bits |= s->cvs->fixed_bits;
        if (bits == 0 || !(s->t.flags & CTD_FALLBACK_DIRECT)) {
            *r0 = slice_value(s->cvs, &L, 0);
            *r1 = slice_value(s->cvs, &L, 1);
            goto have_r;
        }
        bits = 0;
    }
    {
        double r[3];
        rc = ctd_conv_lookup(s->t.conv, s->m.p, s->m.beta, s->m.c, u, r, &bits);
        if (rc == CTD_OK && bits != 0 && (s->t.flags & CTD_FALLBACK_DIRECT)) {
            /* the fit the table holds: its "method" metadata (none: exact) */
            const char *mth = ctd_table_meta_get(s->t.conv, "method");
            rc = s->t.direct->conv_fit(s->m.p, s->m.beta, s->m.c, u, mth != NULL ? mth : "exact",
                                       &r[0], &r[1], &r[2]);
        }
        if (rc != CTD_OK)
            return rc;
        *r0 = r[0];
        *r1 = r[1];
    }
have_r:
    if (bits != 0)
        *cl |= CTD_BRDF_CONV;
    return CTD_OK;
}

/* C(theta_h) at u from table "lobe" (C = the table's normalised lobe /
 * (N(p)/beta^2)); under CTD_FALLBACK_DIRECT a lookup that clamps is answered
 * by the direct convolution. */
static int lobe_of(const prep *s, double u, double th, double *C, unsigned *cl)
{
    unsigned bits = 0;
    double v;
    int rc = ctd__lobe_eval(s->t.lobe, s->m.p, s->m.beta, s->m.c, u, th, &v, &bits);
    if (rc == CTD_OK && bits != 0 && (s->t.flags & CTD_FALLBACK_DIRECT))
        rc = s->t.direct->conv_direct(th, s->m.p, s->m.beta, s->m.c, u, C);
    else
        *C = v / s->norm;
    if (bits != 0)
        *cl |= CTD_BRDF_CONV;
    if (!fin(*C))
        *C = 0.0;
    return rc;
}

/* (tan^2 theta / beta^2)^p with the common shapes p = 1, 2, 1/2 spelled out. */
static double epd_pow(double x, double p)
{
    if (p == 1.0)
        return x;
    if (p == 2.0)
        return x * x;
    if (p == 0.5)
        return sqrt(x);
    return pow_el(x, p);
}

/* The warped coordinate on a slice's axis of absolute coordinate x,
 * clamped (the axis's bit set in *bits when it was). */
HOT_INLINE double sax_warp(const sax *a, double x, unsigned *bits)
{
    x = sax_clamp(a, x, bits);
    return a->warp == CTD_WARP_LOG ? ctd__flog(x + a->warp_a) : ctd__axis_warp(a->ax, x);
}

/* Channels 0 and 1 of a two-channel linear slice (cv_lin2) at warped
 * coordinate w (sax_warp). */
HOT_INLINE void slice_lin2(const slice *s, double w, double *r0, double *r1)
{
    const double *v;
    double f;
    size_t i = sax_ucell(&s->ax, w, &f);
    v = s->v + 2 * i;
    *r0 = (1.0 - f) * v[0] + f * v[2];
    *r1 = (1.0 - f) * v[1] + f * v[3];
}

/* Channels 0 and 1 of a slice with per-cell cubics (slice_poly, cv_cub2)
 * at warped coordinate w (sax_warp): the cell and t = g - i as in
 * sax_place's exact branch, Horner, the limiter where some cell needs it
 * (lim: the slice's pc_lim, held in a local by the caller). */
HOT_INLINE void slice_cub2(const slice *s, double w, double *r0, double *r1, int lim)
{
    const double *pc;
    double t, x0, x1;
    size_t i = sax_ucell(&s->ax, w, &t);
    pc = s->pc + 12 * i;
    x0 = ((pc[3] * t + pc[2]) * t + pc[1]) * t + pc[0];
    x1 = ((pc[7] * t + pc[6]) * t + pc[5]) * t + pc[4];
    if (lim) {
        x0 = x0 >= pc[8] ? x0 : pc[8];
        x0 = x0 <= pc[9] ? x0 : pc[9];
        x1 = x1 >= pc[10] ? x1 : pc[10];
        x1 = x1 <= pc[11] ? x1 : pc[11];
    }
    *r0 = x0;
    *r1 = x1;
}

/* slice_value for a one-channel slice (channel 0) on an axis of n >= 2
 * nodes, with the slice's kind passed in (plan constants held in locals, so
 * that they stay in registers across libm calls): cubic (4 weights) or
 * linear, limiter, encoding; pos: every stored value >= 0, so that a
 * LOG1M value (convex weights, or limited) needs no check. */
HOT_INLINE double q_value1(const slice *r, const sloc *L, int cubic, int limit, int enc, int pos)
{
    const double *v = r->v + L->j0;
    double x = cubic ? (L->wt[0] * v[0] + L->wt[1] * v[1]) + (L->wt[2] * v[2] + L->wt[3] * v[3])
                     : L->wt[0] * v[0] + L->wt[1] * v[1];
    if (limit) {
        if (!(x >= r->clo[L->i]))
            x = r->clo[L->i];
        if (x > r->chi[L->i])
            x = r->chi[L->i];
    }
    if (enc == CTD_ENC_IDENTITY)
        return x;
    if (enc == CTD_ENC_LOG1M && pos)
        return ctd__fomexp(x);
    return decode(enc, x);
}

/* ---- the model, written once ---------------------------------------------------- */

/* At most this many wavelengths for the straight-line specialisations; their
 * loops over the wavelengths unroll completely. */
#define QUICK_MAX 4
#if defined(__GNUC__) && !defined(__clang__)
#define QUICK_UNROLL _Pragma("GCC unroll 4")
#elif defined(__clang__)
#define QUICK_UNROLL _Pragma("unroll")
#else
#define QUICK_UNROLL
#endif

/* How a specialisation of model() reaches the tables (its constant argument
 * LK):
 *  LK_ANY   g1_of, renorm_of, conv_pair: slices where the plan has them,
 *           else the typed lookups or the direct evaluators, with
 *           CTD_FALLBACK_DIRECT; one Fresnel index or one per wavelength;
 *  LK_SLICE every lookup a slice, or for a lane an lfix along a slice's
 *           axis (g1x, cvx, rnx), no fallback, one Fresnel index (s->fast);
 *  LK_QUICK LK_SLICE on the layouts of the default and compact sets: G1 on
 *           the fused rational warp, renorm on the x^2 warp when sigma_s > 0,
 *           a conv slice on an exact uniform axis when diffraction is asked
 *           for (cv_lin2, or per-cell cubics cv_cub2 with the ln scale folded
 *           into the lobe's exp).  Such a
 *           specialisation leaves the rare pairs of the edge cases to the
 *           others (returns DEFER, having written nothing): a direction along
 *           the normal, a G1 argument outside the fused range, |h| tiny,
 *           cos theta_h < 1e-3, G = 0, or a wavelength with 1 - A_spec = 0
 *           (cos theta_d = 0) or T = 0 under diffraction. */
enum { LK_ANY, LK_SLICE, LK_QUICK };
#define DEFER 1

/* One direction pair: out[nw], for unit wi, wo above the horizon.  The one
 * source of the model; ctd_brdf_eval, the plans' general path and their
 * straight-line paths are its specialisations (eval_any, eval_slice,
 * eval_quick1..4), with LK and NWC (the number of wavelengths, or 0 for
 * s->nw) constants after inlining, so that the branches on them vanish and,
 * for NWC = 1..4, the wavelength loops unroll (QUICK_UNROLL: GCC -O2 does not
 * peel them).  The plan's constants (table kinds, lobes) are tested once per
 * call and always go the same way.  Algebra, the same as the formulas of the
 * file's head to rounding, with little work:
 *  - cos theta_d = |h|/2 (for unit wi, wo: i.h = 1 + i.o = |i + o|^2 / 2),
 *    one square root; relative error ~ 1e-16/|h|, where (i.h)/|h| had
 *    1e-16/|h|^2 from the rounding of |wi|^2 - |wo|^2;
 *  - 1/hz^2 and 1/|h|^2 from one division q = 1/(hz^2 |h|^2), so
 *    tan^2 theta_h = hxy^2/hz^2, 1/cos^2 theta_h = |h|^2/hz^2 and
 *    sin^2 theta_h = hxy^2/|h|^2 need no square root (D's chain starts
 *    without waiting for one); below cos theta_h = 1e-3 D is taken in logs;
 *  - phi = atan2(|a x b|, a . b) of the unnormalised azimuth vectors (well
 *    conditioned at 0 and pi, no division, no square root);
 *  - D G / (4 cos theta_i cos theta_o) = dk e^-y, y = dx^p, 0 without any
 *    call beyond dx_cut (plans: y > 746);
 *  - the per-wavelength work in blocks and phases (renorm values, 1 - A_spec,
 *    conv warps and cells, the lobes' logs, their exps, sums), so that the
 *    independent libm chains of the wavelengths overlap in the CPU; slice
 *    values of the straight-line paths through q_value1 (each slice's kind
 *    in locals).
 * Returns CTD_OK, the status of a failed lookup or direct evaluation
 * (LK_ANY), or DEFER (LK_QUICK). */
HOT_INLINE int model(const prep *s, const double *wi, const double *wo, double *out,
                     unsigned *clamped, const size_t NWC, const int LK)
{
    const int quick = LK == LK_QUICK, slices = LK != LK_ANY;
    const int spectral = LK == LK_ANY && s->spectral_ior, need_t = s->need_t;
    const size_t nw = NWC ? NWC : s->nw;
    const wlc *wc = s->wc;
    double ix = wi[0], iy = wi[1], ci = wi[2], ox = wo[0], oy = wo[1], co = wo[2];
    double hx = ix + ox, hy = iy + oy, hz = ci + co;
    double hxy2 = hx * hx + hy * hy, hz2 = hz * hz, hl2 = hxy2 + hz2;
    double si2 = ix * ix + iy * iy, so2 = ox * ox + oy * oy;
    double sh2, ch = 0.0, dic2 = 0.0, dx = 0.0, cd, cd2, sd2, sd = 0.0;
    double G = 0.0, F = 0.0, FG, ct_geom = 0.0, spec, dif = 0.0;
    /* |h|^2 > 1e-100 and cos^2 theta_h >= 1e-6 keep hz^2 |h|^2 >= 1e-206 */
    const int near = hl2 > 1e-100 && hz2 >= 1e-6 * hl2;
    unsigned cl = 0, rb = 0, cb = 0, c_any = 0;
    size_t j0, q;
    rloc loc;
    int rc, conv;

    if (quick && (!near || !(si2 > 0.0) || !(so2 > 0.0) || !(ci > 1e-150) || !(co > 1e-150)))
        return DEFER;
    loc.done = 0;
    if (near) {
        double qd = 1.0 / (hz2 * hl2), rz2 = hl2 * qd; /* rz2 = 1 / hz^2 */
        sh2 = hxy2 * (hz2 * qd);
        dic2 = hl2 * rz2;
        dx = hxy2 * rz2 * s->inv_beta2;
        if (LK == LK_ANY && s->need_conv && s->t.conv == NULL)
            ch = sqrt(hz2 * (hz2 * qd)); /* for the direct convolution only */
    } else {
        /* cos theta_h < 1e-3 or |h| tiny: h scaled so that its square does
         * not underflow (wi, wo above the horizon: hz > 0) */
        double sc = hl2 < 1e-200 ? 0x1p500 : 1.0, ax = hx * sc, ay = hy * sc, az = hz * sc;
        double a2 = ax * ax + ay * ay + az * az;
        ch = a2 > 0.0 ? az / sqrt(a2) : 0.0;
        sh2 = a2 > 0.0 ? (ax * ax + ay * ay) / a2 : 0.0;
    }
    cd = 0.5 * sqrt(hl2);
    if (cd > 1.0)
        cd = 1.0;
    cd2 = cd * cd;
    sd2 = (1.0 - cd) * (1.0 + cd);

    if (quick || s->need_g) {
        /* G = 1 / (1 + La + lam Lb) with La = 1/ga - 1 >= Lb = 1/gb - 1,
         *   = ga gb / (gb + lam ga (1 - gb)): one division. */
        double si = sqrt(si2), so = sqrt(so2), gi, go, ga, gb, lam = 0.0;
        if (quick) {
            /* t = beta sin / cos on the rational warp of t / f */
            const sax *ax = &s->g1s->ax;
            const int g_cub = ax->cubic, g_lim = s->g1s->limit, g_enc = s->g1s->enc[0],
                      g_pos = s->g1s->pos;
            double Xi = s->g1_xs * si, Xo = s->g1_xs * so;
            sloc L;
            if (!(Xi >= ax->lo * ci && Xi <= ax->hi * ci && Xo >= ax->lo * co &&
                  Xo <= ax->hi * co))
                return DEFER;
            /* two divisions, not one for both: near the horizon w -> 1 and G1
             * is proportional to 1 - w, so w's rounding must be the lookup's */
            sax_place(ax, Xi / (Xi + ax->warp_a * ci), &L);
            gi = q_value1(s->g1s, &L, g_cub, g_lim, g_enc, g_pos);
            sax_place(ax, Xo / (Xo + ax->warp_a * co), &L);
            go = q_value1(s->g1s, &L, g_cub, g_lim, g_enc, g_pos);
            gi = gi > 1.0 ? 1.0 : (gi > 0.0 ? gi : 0.0);
            go = go > 1.0 ? 1.0 : (go > 0.0 ? go : 0.0);
            if (s->g1s->fixed_bits != 0)
                cl |= CTD_BRDF_G1;
        } else if (s->g1x == NULL &&
                   (slices || (s->g1s != NULL && !(s->t.flags & CTD_FALLBACK_DIRECT)))) {
            gi = g1_slice(s, ci, si, &cl);
            go = g1_slice(s, co, so, &cl);
        } else {
            if ((rc = g1_of(s, ci, si, &gi, &cl)) != CTD_OK)
                return rc;
            if ((rc = g1_of(s, co, so, &go, &cl)) != CTD_OK)
                return rc;
        }
        ga = gi < go ? gi : go;
        gb = gi < go ? go : gi;
        if (quick && !(ga > 0.0))
            return DEFER;
        if (gb < 1.0 && ga > 0.0) {
            /* both masked, so both tilted */
            double phi = atan2(fabs(ix * oy - iy * ox), ix * ox + iy * oy);
            lam = 4.41 * phi / (4.41 * phi + 1.0);
        }
        G = ga > 0.0 ? ga * gb / (gb + lam * ga * (1.0 - gb)) : 0.0;
        if (!quick && !fin(G))
            G = 0.0;
        if (!spectral)
            F = fresnel_ef(cd, s->fe, s->f4);
    }
    FG = F * G;
    conv = s->need_conv && (quick || G > 0.0); /* need_conv implies need_t */

    if ((s->lobes & CTD_LOBE_SPECULAR) && (quick || G > 0.0)) {
        double ctg = 0.0;
        if (quick || near) {
            /* D G / (4 ci co) = dk e^-y, y = dx^p; 0 beyond dx_cut (y > 746);
             * e^-y is 0 beyond y = 745.2: skipping exp there avoids its slow
             * underflow path (far lobe tails, most random directions) */
            if (dx < s->dx_cut) {
                double dk = s->norm * (dic2 * dic2) * G / (4.0 * ci * co), y;
                y = s->p_gen ? exp(s->m.p * log(dx)) : epd_pow(dx, s->m.p);
                ctg = y < 746.0 ? dk * exp(-y) : 0.0;
            }
        } else {
            /* ln D = ln(N/beta^2) - (tan^2/beta^2)^p - 4 ln cos theta_h, so
             * that tiny cosines give exp(-huge) = 0 rather than 0/0 */
            double lnd = s->ln_norm - 4.0 * log(ch);
            if (sh2 > 0.0)
                lnd -= exp(s->m.p * (log(sh2 / (ch * ch)) - 2.0 * log(s->m.beta)));
            ctg = exp(lnd) * G / (4.0 * ci * co);
        }
        ct_geom = fin(ctg) ? ctg : 0.0;
    }
    spec = F * ct_geom;
    if (s->need_diffuse && !spectral)
        dif = (1.0 - fresnel_ef(ci, s->fe, s->f4)) * (1.0 - fresnel_ef(co, s->fe, s->f4)) / PI;
    if (LK == LK_ANY && need_t)
        sd = sqrt(sd2);
    /* the cell of sin theta_d once, on the first renorm slice (renorm_of:
     * when first needed); sax_place sets every field */
    if (!quick) {
        loc.L.i = loc.L.j0 = 0;
        loc.L.m = 1;
        loc.L.wt[0] = 1.0;
        loc.L.wt[1] = loc.L.wt[2] = loc.L.wt[3] = 0.0;
    }
    if (slices && need_t) {
        if (quick || s->rn_sq) {
            /* w = sin^2 theta_d = (1 - cd)(1 + cd): no square root */
            double w2 = rn_w2(s, sd2, &rb);
            if (quick || s->rns[0].ax.n >= 2)
                sax_place(&s->rns[0].ax, w2, &loc.L);
        } else {
            sax_locate(&s->rns[0].ax, sqrt(sd2), &loc.L, &rb);
        }
    }

    for (j0 = 0; j0 < nw; j0 += NWC ? NWC : WB) {
        const size_t nb = NWC ? NWC : (nw - j0 < WB ? nw - j0 : WB);
        double T[WB], oma[WB], iT[WB], C[WB], Fs[WB], difs[WB];
        int dv[WB], direct[WB];
        const wlc *w;
        wlc wtmp[WB];
        if (LK == LK_ANY && wc == NULL) {
            for (q = 0; q < nb; q++)
                wl_const(s, j0 + q, &wtmp[q]);
            w = wtmp;
        } else {
            w = wc + j0;
        }
        /* over the whole arrays: GCC turns a loop of run-time length nb
         * into rep stos, slow to start */
        for (q = 0; q < (NWC ? NWC : WB); q++) {
            T[q] = 1.0;
            oma[q] = 0.0;
            C[q] = 0.0;
            iT[q] = 0.0;
            direct[q] = 0;
        }
        if (spectral)
            for (q = 0; q < nb; q++) {
                Fs[q] = s->need_g ? fresnel_ef(cd, w[q].fe, w[q].f4) : 0.0;
                difs[q] = s->need_diffuse ? (1.0 - fresnel_ef(ci, w[q].fe, w[q].f4)) *
                                                (1.0 - fresnel_ef(co, w[q].fe, w[q].f4)) / PI
                                          : 0.0;
            }
        if (need_t) {
            if (slices && s->rnx != NULL) {
                /* a lane's own b/lambda_j (lane_prep): at the plan's
                 * location of sin theta_d on the psums' free axis */
                const lfix *rx = s->rnx + j0;
                QUICK_UNROLL for (q = 0; q < nb; q++) {
                    T[q] = lfix_at(&rx[q], &loc.L, 0);
                    rb |= rx[q].bits;
                }
            } else if (slices) {
                const slice *r = s->rns + j0;
                if (quick) {
                    const int r_cub = s->rns[0].ax.cubic, r_lim = s->rns[0].limit,
                              r_enc = s->rns[0].enc[0], r_pos = s->rn_pos;
                    QUICK_UNROLL for (q = 0; q < nb; q++)
                        T[q] = q_value1(&r[q], &loc.L, r_cub, r_lim, r_enc, r_pos);
                } else {
                    for (q = 0; q < nb; q++)
                        T[q] = slice_value(&r[q], &loc.L, 0);
                }
                QUICK_UNROLL for (q = 0; q < nb; q++)
                    rb |= r[q].fixed_bits;
            } else {
                for (q = 0; q < nb; q++)
                    if ((rc = renorm_of(s, j0 + q, sd, w[q].B, &loc, &T[q], &cl)) != CTD_OK)
                        return rc;
            }
            QUICK_UNROLL for (q = 0; q < nb; q++)
                oma[q] = one_minus_exp_neg((w[q].kx * cd2) * T[q]);
        }
        if (conv) {
            QUICK_UNROLL for (q = 0; q < nb; q++)
                dv[q] = oma[q] > 0.0 && T[q] > 0.0;
            if (quick) {
                QUICK_UNROLL for (q = 0; q < nb; q++)
                    if (!dv[q])
                        return DEFER;
            }
            if (s->t.lobe != NULL) {
                /* table "lobe": C itself at (u, theta_h) */
                double th = near ? atan2(sqrt(hxy2), hz) : atan2(sqrt(sh2), ch);
                double hh = s->lbs != NULL || s->lbx != NULL ? lobe_horizon(th) : 0.0;
                for (q = 0; q < nb; q++) {
                    C[q] = 0.0;
                    if (!dv[q])
                        continue;
                    if (s->lbs != NULL) {
                        unsigned lb = s->lbs->fixed_bits;
                        C[q] = lslice_C(s->lbs, w[q].B * cd, th, hh, &lb);
                        if (lb != 0)
                            cl |= CTD_BRDF_CONV;
                    } else if (s->lbx != NULL) {
                        unsigned lb = s->lbx->bits;
                        C[q] = llane_C(s->lbp, s->lbx, -s->ln_norm, w[q].B * cd, th, hh, &lb);
                        if (lb != 0)
                            cl |= CTD_BRDF_CONV;
                    } else if ((rc = lobe_of(s, w[q].B * cd, th, &C[q], &cl)) != CTD_OK) {
                        return rc;
                    }
                }
                QUICK_UNROLL for (q = 0; q < nb; q++)
                    iT[q] = quick || dv[q] ? 1.0 / T[q] : 0.0;
            } else {
                const slice *cv = s->cvs;
                double r0[WB], r1[WB];
                if (!quick && s->cvx != NULL) {
                    /* a lane's (p, beta, c): the block's wavelengths at once */
                    double u[WB];
                    unsigned lb = 0;
                    for (q = 0; q < nb; q++)
                        u[q] = w[q].B * cd;
                    lfix_values2(s->cvx, u, dv, nb, r0, r1, &lb);
                    for (q = 0; q < nb; q++)
                        if (dv[q] && (lb | s->cvx->bits) != 0)
                            cl |= CTD_BRDF_CONV;
                } else if (quick || (slices && s->cv_lin2)) {
                    /* quick: cv_lin2 or cv_cub2 (choose_paths) */
                    const int cub = quick && s->cv_cub2, clim = cv->pc_lim;
                    double wv[WB];
                    QUICK_UNROLL for (q = 0; q < nb; q++)
                        wv[q] = quick || dv[q] ? sax_warp(&cv->ax, w[q].B * cd, &cb) : 0.0;
                    QUICK_UNROLL for (q = 0; q < nb; q++)
                        if (quick || dv[q]) {
                            c_any = 1;
                            if (cub)
                                slice_cub2(cv, wv[q], &r0[q], &r1[q], clim);
                            else
                                slice_lin2(cv, wv[q], &r0[q], &r1[q]);
                        }
                } else if (slices) {
                    for (q = 0; q < nb; q++)
                        if (dv[q]) {
                            sloc Lc;
                            c_any = 1;
                            sax_locate(&cv->ax, w[q].B * cd, &Lc, &cb);
                            r0[q] = slice_value(cv, &Lc, 0);
                            r1[q] = slice_value(cv, &Lc, 1);
                        }
                } else {
                    for (q = 0; q < nb; q++) {
                        int dq = 0;
                        if (dv[q] && (rc = conv_pair(s, w[q].B * cd, sh2, ch, &r0[q], &r1[q], &dq,
                                                     &cl)) != CTD_OK)
                            return rc;
                        direct[q] = dq;
                    }
                }
                QUICK_UNROLL for (q = 0; q < nb; q++)
                    iT[q] = quick || dv[q] ? 1.0 / T[q] : 0.0;
                /* (1 + 4 uprime^2 sin^2 theta_h)^cexp as e^(cexp ln(.)), in two
                 * phases (the direct convolution gives C itself); the
                 * straight-line path on a scale stored as ln s takes
                 * C = e^(ln s + cexp ln(.)), one exp for the decoding and the
                 * power (the same to rounding: a few ulps of |ln C|) */
                QUICK_UNROLL for (q = 0; q < nb; q++)
                    C[q] = (quick || dv[q]) && (slices || !direct[q])
                               ? s->cexp * log(1.0 + 4.0 * r1[q] * r1[q] * sh2)
                               : (dv[q] ? r0[q] : 0.0);
                if (quick && s->cv_ln) {
                    QUICK_UNROLL for (q = 0; q < nb; q++)
                        C[q] = ctd__fexp(r0[q] + C[q]);
                } else {
                    QUICK_UNROLL for (q = 0; q < nb; q++)
                        if ((quick || dv[q]) && (slices || !direct[q]))
                            C[q] = r0[q] * ctd__fexp(C[q]);
                }
            }
        }
        QUICK_UNROLL for (q = 0; q < nb; q++) {
            double Fq = spectral ? Fs[q] : F, v, d;
            v = (1.0 - oma[q]) * (spectral ? Fq * ct_geom : spec);
            d = oma[q] * (spectral ? Fq * G : FG) * C[q] * w[q].kd * iT[q];
            if (C[q] > 0.0 && fin(d))
                v += d;
            v += w[q].alb * (spectral ? difs[q] : dif);
            out[j0 + q] = fin(v) && v > 0.0 ? v : 0.0;
        }
    }
    if (rb != 0)
        cl |= CTD_BRDF_RENORM;
    if (c_any && (cb | s->cvs->fixed_bits) != 0)
        cl |= CTD_BRDF_CONV;
    if (clamped != NULL)
        *clamped = cl;
    return CTD_OK;
}

/* The specialisations: every plan's straight-line path (ctd_brdf_plan_create
 * picks one for its number of wavelengths), the general path of plans whose
 * lookups are all slices, and the general path of everything else
 * (ctd_brdf_eval, plans with typed lookups or direct evaluators). */
#define SPECIALISE(name, nwc, lk)                                                        \
    static int name(const prep *s, const double *wi, const double *wo, double *out,       \
                    unsigned *clamped)                                                    \
    {                                                                                     \
        return model(s, wi, wo, out, clamped, nwc, lk);                                   \
    }
SPECIALISE(eval_quick1, 1, LK_QUICK)
SPECIALISE(eval_quick2, 2, LK_QUICK)
SPECIALISE(eval_quick3, 3, LK_QUICK)
SPECIALISE(eval_quick4, 4, LK_QUICK)
SPECIALISE(eval_slice, 0, LK_SLICE)
SPECIALISE(eval_any, 0, LK_ANY)
#undef SPECIALISE

/* Which specialisation of model() a plan (or a lane) runs, from its slices
 * and flags: s->fast (every lookup a slice, or a lane's lfix along one:
 * eval_slice) and s->quick (the straight-line path for its wavelength
 * count; plan slices for g1 and conv, renorm from slices or rnx). */
static void choose_paths(prep *s)
{
    static int (*const quick[QUICK_MAX])(const prep *, const double *, const double *,
                                         double *, unsigned *) = {eval_quick1, eval_quick2,
                                                                  eval_quick3, eval_quick4};
    s->fast = !(s->t.flags & CTD_FALLBACK_DIRECT) && !s->spectral_ior && s->need_g &&
              (s->g1s != NULL || s->g1x != NULL) &&
              (!s->need_t || (s->rns != NULL && s->t.renorm != NULL)) &&
              (!s->need_conv || ((s->cvs != NULL || s->cvx != NULL) && s->t.conv != NULL)) &&
              (!s->need_conv || s->t.lobe == NULL || s->lbs != NULL || s->lbx != NULL);
    s->quick = s->fast && s->g1_fused && (!s->need_t || (s->rn_sq && s->rns[0].ax.n >= 2)) &&
                       (!s->need_conv ||
                        (s->t.lobe != NULL ? s->lbs != NULL : s->cv_lin2 || s->cv_cub2)) &&
                       s->nw <= QUICK_MAX &&
                       s->wc != NULL
                   ? quick[s->nw - 1]
                   : NULL;
}

/* Normalises v into u; returns 0 for a zero, NaN or infinite vector.
 * Inputs already unit to 1e-8 (the common case) skip the square root and
 * the division: with d = |v|^2 - 1, 1/|v| = 1 - d/2 + 3d^2/8 - O(d^3), and
 * 3d^2/8 < 3.8e-17 is below half an ulp of 1, so 1/|v| = 1.5 - |v|^2/2 (one
 * multiplication and one subtraction on the critical path) gives u the
 * same to rounding.  Unit vectors rounded to float32 (|d| up to ~4e-7) take
 * the next term: below |d| = 4e-6 the rest, 5|d|^3/16 < 2e-17, is below half
 * an ulp too. */
HOT_INLINE int unit(const double *v, double *u)
{
    double l, il, n2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2], d = n2 - 1.0;
    if (fabs(d) < 1e-8) {
        il = 1.5 - 0.5 * n2;
        u[0] = v[0] * il;
        u[1] = v[1] * il;
        u[2] = v[2] * il;
        return 1;
    }
    if (fabs(d) < 4e-6) {
        il = 1.0 + d * (0.375 * d - 0.5);
        u[0] = v[0] * il;
        u[1] = v[1] * il;
        u[2] = v[2] * il;
        return 1;
    }
    if (!fin(v[0]) || !fin(v[1]) || !fin(v[2]))
        return 0;
    l = sqrt(n2);
    if (!(l > 0.0) || !fin(l) || l < 1e-150) {
        /* Rescale tiny or huge vectors before normalising. */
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
    il = 1.0 / l;
    u[0] = v[0] * il;
    u[1] = v[1] * il;
    u[2] = v[2] * il;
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
    if (!unit(wi_raw, wi) || !unit(wo_raw, wo)) {
        for (j = 0; j < s->nw; j++)
            out[j] = 0.0;
        return CTD_E_INVAL;
    }
    if (!(wi[2] > 0.0) || !(wo[2] > 0.0)) {
        for (j = 0; j < s->nw; j++)
            out[j] = 0.0;
        return CTD_OK;                 /* at or below the horizon */
    }
    if (s->quick != NULL && s->quick(s, wi, wo, out, clamped) == CTD_OK)
        return CTD_OK;
    rc = s->fast ? eval_slice(s, wi, wo, out, clamped) : eval_any(s, wi, wo, out, clamped);
    if (rc != CTD_OK) {
        for (j = 0; j < s->nw; j++)
            out[j] = 0.0;
        if (clamped != NULL)
            *clamped = 0;
    }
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
    if (wi == NULL || wo == NULL)
        rc = CTD_E_INVAL;
    else
        rc = prepare(&s, tables, m, n_wavelengths, wavelengths_um, lobes);
    if (rc != CTD_OK) {
        for (j = 0; j < n_wavelengths; j++)
            out[j] = 0.0;
        return rc;
    }
    return eval_point(&s, wi, wo, out, clamped);
}

/* ---- plans ------------------------------------------------------------------ */

struct ctd_brdf_plan {
    prep s;
    double *wl;          /* copies: wavelengths, spectral arrays         */
    double *eta_wl, *k_wl, *albedo_wl;
    wlc *wc;
    slice g1s, *rns, cvs;
    size_t n_rns;        /* renorm slices built                          */
    psum cvp, rnp;       /* CTD_PLAN_LANES: conv and renorm pre-summed
                            over c (a: NULL when not made)              */
    int have_g1s, have_cvs;
    lslice lbs;          /* table "lobe" at (p, beta, c) (v: NULL when none) */
    ctd__sampler *smp;   /* sampling and albedo tables (sample.c)        */
    void (*smp_free)(ctd__sampler *); /* ... and their destructor, set by
                                         sample.c with them (brdf.c does not
                                         call into sample.c)             */
    int g1_ch, cv_ch[2]; /* the slices' channels in their tables          */
};

void ctd_brdf_plan_free(ctd_brdf_plan *p)
{
    size_t j;
    if (p == NULL)
        return;
    if (p->smp_free != NULL)
        p->smp_free(p->smp);
    slice_free(&p->g1s);
    slice_free(&p->cvs);
    lslice_free(&p->lbs);
    psum_free(&p->cvp);
    psum_free(&p->rnp);
    for (j = 0; j < p->n_rns; j++)
        slice_free(&p->rns[j]);
    free(p->rns);
    free(p->wc);
    free(p->wl);
    free(p->eta_wl);
    free(p->k_wl);
    free(p->albedo_wl);
    free(p);
}

static double *dup_doubles(const double *src, size_t n, int *fail)
{
    double *d;
    if (src == NULL)
        return NULL;
    d = malloc(sizeof(double) * n);
    if (d == NULL) {
        *fail = 1;
        return NULL;
    }
    memcpy(d, src, sizeof(double) * n);
    return d;
}

/* A slice, or none (typed lookups) when the table is not one a slice
 * reproduces; only allocation failure is an error. */
static int try_slice(slice *s, int *have, const ctd_table *t, int sd, const double *coords,
                     const int *ch, int nch)
{
    int rc = slice_build(s, t, sd, coords, ch, nch);
    *have = rc == CTD_OK;
    if (rc != CTD_OK)
        slice_free(s);
    return rc == CTD_E_NOMEM ? rc : CTD_OK;
}

/* A psum, or none (the lanes read the table) when psum_build does not
 * make one; only allocation failure is an error. */
static int try_psum(psum *ps, const ctd_table *t, int sd, int pc, const double *coords,
                    const int *ch, int nch)
{
    int rc = psum_build(ps, t, sd, pc, coords, ch, nch);
    if (rc != CTD_OK)
        psum_free(ps);
    return rc == CTD_E_NOMEM ? rc : CTD_OK;
}

/* ctd_brdf_plan_create without the sampling tables: sample.c's public
 * ctd_brdf_plan_create calls it, then builds and attaches those when
 * CTD_PLAN_SAMPLING asks for them. */
int ctd__brdf_plan_make(ctd_brdf_plan **out, const ctd_brdf_tables *tables,
                        const ctd_material *m, size_t n_wavelengths,
                        const double *wavelengths_um, unsigned lobes)
{
    ctd_brdf_plan *p;
    prep *s;
    size_t j, nw = n_wavelengths;
    int rc, fail = 0;

    if (out == NULL)
        return CTD_E_INVAL;
    *out = NULL;
    if (nw == 0 || nw > (size_t)-1 / sizeof(wlc))
        return CTD_E_INVAL;
    p = calloc(1, sizeof *p);
    if (p == NULL)
        return CTD_E_NOMEM;
    s = &p->s;
    if ((rc = prepare(s, tables, m, nw, wavelengths_um, lobes & ~CTD_PLAN_LANES)) != CTD_OK)
        goto fail;
    /* Own copies of everything the caller's pointers refer to. */
    p->wl = dup_doubles(wavelengths_um, nw, &fail);
    p->eta_wl = dup_doubles(s->m.eta_wl, nw, &fail);
    p->k_wl = dup_doubles(s->m.k_wl, nw, &fail);
    p->albedo_wl = dup_doubles(s->m.albedo_wl, nw, &fail);
    p->wc = malloc(sizeof(wlc) * nw);
    if (fail || p->wc == NULL) {
        rc = CTD_E_NOMEM;
        goto fail;
    }
    s->wl = p->wl;
    s->m.eta_wl = p->eta_wl;
    s->m.k_wl = p->k_wl;
    s->m.albedo_wl = p->albedo_wl;
    for (j = 0; j < nw; j++)
        wl_const(s, j, &p->wc[j]);
    s->wc = p->wc;

    /* Check once that every table the lobes use answers a lookup (same
     * statuses as ctd_brdf_eval would return per point), then slice it. */
    if (s->need_g && s->t.g1 != NULL) {
        double g, x[2];
        int ch;
        if ((rc = ctd_g1_lookup(s->t.g1, s->m.p, 1.0, &g, NULL)) != CTD_OK)
            goto fail;
        ch = ctd_table_channel_index(s->t.g1, "g1");
        x[0] = s->m.p;
        x[1] = 0.0;
        if (ch >= 0 && (rc = try_slice(&p->g1s, &p->have_g1s, s->t.g1, 1, x, &ch, 1)) != CTD_OK)
            goto fail;
        p->g1_ch = ch;
        if (p->have_g1s) {
            const sax *a = &p->g1s.ax;
            s->g1s = &p->g1s;
            s->g1_fused = a->warp == CTD_WARP_RATIONAL && a->exact && a->n >= 2 &&
                          a->warp_a > 0.0 && a->lo >= 0.0;
            s->g1_xs = s->m.beta * a->inv_rel_f;
        }
    }
    if (s->need_t && s->t.renorm != NULL) {
        double T, x[3];
        int ch = 0, ok = 1;
        if ((rc = ctd_renorm_lookup(s->t.renorm, 0.5, p->wc[0].B, s->m.c, &T, NULL)) != CTD_OK)
            goto fail;
        if (ctd_table_nchannels(s->t.renorm) > 1)
            ch = ctd_table_channel_index(s->t.renorm, "sigma_rel2");
        p->rns = calloc(nw, sizeof(slice));
        if (p->rns == NULL) {
            rc = CTD_E_NOMEM;
            goto fail;
        }
        for (j = 0; j < nw && ok && ch >= 0; j++) {
            int have = 0;
            x[0] = 0.0;
            x[1] = p->wc[j].B;
            x[2] = s->m.c;
            if ((rc = try_slice(&p->rns[j], &have, s->t.renorm, 0, x, &ch, 1)) != CTD_OK)
                goto fail;
            if (have)
                p->n_rns = j + 1;
            ok = have;
        }
        if (ok && ch >= 0) {
            const sax *a = &p->rns[0].ax;
            s->rn_pos = 1;
            for (j = 0; j < nw; j++)
                s->rn_pos &= p->rns[j].pos;
            s->rns = p->rns;
            s->rn_sq = a->warp == CTD_WARP_POW && a->warp_a == 2.0 && !a->rel && a->n >= 2 &&
                       a->lo >= 0.0;
            s->rn_lo2 = a->lo * a->lo;
            s->rn_hi2 = a->hi * a->hi;
            if ((lobes & CTD_PLAN_LANES) && !(s->t.flags & CTD_FALLBACK_DIRECT) &&
                (rc = try_psum(&p->rnp, s->t.renorm, 0, 2, x, &ch, 1)) != CTD_OK)
                goto fail;
        }
    }
    if (s->need_conv && s->t.conv != NULL) {
        double r[3], x[4];
        int ch[2];
        if ((rc = ctd_conv_lookup(s->t.conv, s->m.p, s->m.beta, s->m.c, 1.0, r, NULL)) !=
            CTD_OK)
            goto fail;
        ch[0] = ctd_table_channel_index(s->t.conv, "scale");
        ch[1] = ctd_table_channel_index(s->t.conv, "uprime");
        x[0] = s->m.p;
        x[1] = s->m.beta;
        x[2] = s->m.c;
        x[3] = 0.0;
        if (ch[0] >= 0 && ch[1] >= 0 &&
            (rc = try_slice(&p->cvs, &p->have_cvs, s->t.conv, 3, x, ch, 2)) != CTD_OK)
            goto fail;
        p->cv_ch[0] = ch[0];
        p->cv_ch[1] = ch[1];
        if (p->have_cvs) {
            const slice *c = &p->cvs;
            s->cvs = c;
            s->cv_lin2 = c->nch == 2 && !c->limit && c->enc[0] == CTD_ENC_IDENTITY &&
                         c->enc[1] == CTD_ENC_IDENTITY && c->ax.exact && !c->ax.cubic &&
                         c->ax.n >= 2;
            /* the shipped tables' kind (cubic u uniform in log(u + a), the
             * limiter, ln scale), or any other exact uniform u axis */
            if (!s->cv_lin2 && (rc = slice_poly(&p->cvs)) != CTD_OK)
                goto fail;
            s->cv_cub2 = !s->cv_lin2 && c->pc != NULL && c->enc[1] == CTD_ENC_IDENTITY &&
                         (c->enc[0] == CTD_ENC_IDENTITY || c->enc[0] == CTD_ENC_LOG);
            s->cv_ln = s->cv_cub2 && c->enc[0] == CTD_ENC_LOG;
            if ((lobes & CTD_PLAN_LANES) && !(s->t.flags & CTD_FALLBACK_DIRECT) &&
                (rc = try_psum(&p->cvp, s->t.conv, 3, 2, x, ch, 2)) != CTD_OK)
                goto fail;
        }
    }
    if (s->need_conv && s->t.lobe != NULL && !(s->t.flags & CTD_FALLBACK_DIRECT)) {
        double Cv;
        if ((rc = ctd_lobe_lookup(s->t.lobe, s->m.p, s->m.beta, s->m.c, 1.0, 0.0, &Cv, NULL)) !=
            CTD_OK)
            goto fail;
        rc = lslice_build(&p->lbs, s->t.lobe, s->m.p, s->m.beta, s->m.c, s->ln_norm);
        if (rc == CTD_E_NOMEM)
            goto fail;
        if (rc == CTD_OK && (lobes & CTD_PLAN_LANES) &&
            (rc = lpsum_build(&p->lbs, s->t.lobe, s->m.c)) == CTD_E_NOMEM)
            goto fail;
        if (rc == CTD_OK || p->lbs.v != NULL)
            s->lbs = &p->lbs;
        else
            lslice_free(&p->lbs);
    }
    /* x >= 746^(1/p) (1 + 1e-6) gives x^p >= 746 (1 + 1e-6)^p, above 746
     * by far more than the rounding of e^(p ln x) for the p a table holds */
    s->dx_cut = pow(746.0, 1.0 / s->m.p) * (1.0 + 1e-6);
    if (!(s->dx_cut < HUGE_VAL))
        s->dx_cut = HUGE_VAL;
    choose_paths(s);
    *out = p;
    return CTD_OK;
fail:
    ctd_brdf_plan_free(p);
    return rc;
}

size_t ctd_brdf_plan_wavelengths(const ctd_brdf_plan *plan)
{
    return plan != NULL ? plan->s.nw : 0;
}

/* For tests (src/generators/generate.h). */
int ctd__brdf_plan_quick(const ctd_brdf_plan *plan)
{
    return plan != NULL && plan->s.quick != NULL ? (int)plan->s.nw : 0;
}

/* ---- per-lane evaluation ------------------------------------------------------ */

/* At most this many wavelengths get per-lane constants on the stack (the
 * straight-line paths need them); beyond, model() derives them per block. */
#define LANE_WC 16

/* Everything a lane changes in a copy of the plan's prep, compared with the
 * plan so that the slices (and the constants) that still apply are kept:
 * g1's slice is at the plan's p, renorm's at its (b/lambda_j, c), conv's at
 * its (p, beta, c).  g1 and conv at a lane's own fixed coordinates are read
 * along the same slice axes (lfix: g1x, cvx; conv from the plan's psum
 * over c when the lane keeps the plan's c), renorm at a lane's own
 * b/lambda_j from the plan's psum over c when it keeps c (rnx), else
 * through its typed lookup (LK_ANY).  Lanes whose lookups are all slices or
 * lfixes run eval_slice, and those with only rnx the straight-line path.
 * *cache holds N(p) and the D cut-off of the last p seen (textures repeat
 * values) and the lfixes of the last coordinates seen.  Returns CTD_OK or
 * CTD_LANE_BAD_MATERIAL / CTD_E_NOTFOUND (a table the lane needs and the
 * plan did not). */
typedef struct lane_cache {
    double p, ln_n, dx_cut;
    double g1_p, cv_p, cv_beta, cv_c; /* where g1x, cvx were built (NaN: not) */
    lfix g1x, cvx;
    double lb_p, lb_beta;             /* where lbx was built (NaN: not) */
    llane lbx;
    double rn_B[LANE_WC];             /* where rnx[j] was built (NaN: not) */
    lfix rnx[LANE_WC];
} lane_cache;

static int lane_prep(prep *s, const ctd_brdf_plan *plan, const ctd_material *m,
                     const double *wl, wlc *wbuf, lane_cache *cache)
{
    const prep *P = &plan->s;
    size_t j, nw = P->nw;
    int same_p = m->p == P->m.p, same_beta = m->beta == P->m.beta, same_c = m->c == P->m.c;
    int same_wl = wl == P->wl, same_bl;
    if (material_problem(m, nw) != NULL)
        return CTD_LANE_BAD_MATERIAL;
    for (j = 0; j < nw && !same_wl; j++)
        if (!(wl[j] > 0.0) || !fin(wl[j]))
            return CTD_LANE_BAD_MATERIAL;
    if (!same_wl) {
        same_wl = 1;
        for (j = 0; j < nw; j++)
            same_wl &= wl[j] == P->wl[j];
    }
    same_bl = same_wl && m->b == P->m.b;
    s->m = *m;
    s->wl = wl;
    s->q = m->q_scale > 0.0 ? m->q_scale : 1.0;
    if (same_p && same_beta) {
        s->norm = P->norm;
        s->ln_norm = P->ln_norm;
        s->inv_beta2 = P->inv_beta2;
    } else {
        if (m->p != cache->p) {
            double ln_n;
            if (ctd_epd_log_norm(m->p, &ln_n) != CTD_OK)
                return CTD_LANE_BAD_MATERIAL;
            cache->p = m->p;
            cache->ln_n = ln_n;
            /* where (.)^p > 746 (1 + 1e-6)^p: D = 0 without the calls */
            cache->dx_cut = exp(log(746.0) / m->p) * (1.0 + 1e-6);
            if (!(cache->dx_cut < HUGE_VAL))
                cache->dx_cut = HUGE_VAL;
        }
        s->ln_norm = cache->ln_n - 2.0 * log(m->beta);
        s->norm = exp(s->ln_norm);
        s->inv_beta2 = 1.0 / (m->beta * m->beta);
        if (!fin(s->norm) || !fin(s->inv_beta2))
            return CTD_LANE_BAD_MATERIAL;
    }
    s->p_gen = m->p != 1.0 && m->p != 2.0 && m->p != 0.5;
    s->dx_cut = same_p ? P->dx_cut : cache->dx_cut;
    s->cexp = -0.5 * (m->c + 1.0);
    s->fe = fresnel_e(m->eta, m->k);
    s->f4 = fresnel_f4(m->eta, m->k);
    s->need_t = s->need_g && m->sigma_s > 0.0;
    s->need_conv = (s->lobes & CTD_LOBE_DIFFRACTION) != 0 && m->sigma_s > 0.0;
    s->need_diffuse = (s->lobes & CTD_LOBE_DIFFUSE) != 0 &&
                      (m->albedo_wl != NULL || m->albedo > 0.0);
    s->spectral_ior = m->eta_wl != NULL || m->k_wl != NULL;
    if (s->t.direct == NULL && ((s->need_t && s->t.renorm == NULL) ||
                                (s->need_conv && s->t.conv == NULL)))
        return CTD_E_NOTFOUND;
    /* the plan's slices where the lane keeps their fixed coordinates */
    s->g1s = same_p ? P->g1s : NULL;
    s->g1_fused = s->g1s != NULL && P->g1_fused;
    if (s->g1s != NULL)
        s->g1_xs = m->beta * s->g1s->ax.inv_rel_f;
    s->rns = same_bl && same_c ? P->rns : NULL;
    s->cvs = same_p && same_beta && same_c ? P->cvs : NULL;
    s->lbs = same_p && same_beta && same_c ? P->lbs : NULL;
    s->lbp = NULL;
    s->lbx = NULL;
    s->cv_lin2 = s->cvs != NULL && P->cv_lin2;
    s->cv_cub2 = s->cvs != NULL && P->cv_cub2;
    s->cv_ln = s->cv_cub2 && P->cv_ln;
    /* the others at the lane's coordinates along the plan's slice axes
     * (none under CTD_FALLBACK_DIRECT: the typed lookups then) */
    s->g1x = s->cvx = s->rnx = NULL;
    if (!(s->t.flags & CTD_FALLBACK_DIRECT)) {
        if (s->g1s == NULL && P->g1s != NULL && s->need_g) {
            if (cache->g1_p != m->p) {
                double x[2];
                x[0] = m->p;
                x[1] = 0.0;
                cache->g1_p = lfix_build(&cache->g1x, P->g1s, s->t.g1, 1, x, &plan->g1_ch,
                                         NULL) == CTD_OK
                                  ? m->p
                                  : NAN;
            }
            if (cache->g1_p == m->p)
                s->g1x = &cache->g1x;
        }
        if (s->cvs == NULL && P->cvs != NULL && s->need_conv) {
            if (cache->cv_p != m->p || cache->cv_beta != m->beta || cache->cv_c != m->c) {
                double x[4];
                x[0] = m->p;
                x[1] = m->beta;
                x[2] = m->c;
                x[3] = 0.0;
                /* the plan's c: from conv pre-summed over c (CTD_PLAN_LANES) */
                if (lfix_build(&cache->cvx, P->cvs, s->t.conv, 3, x, plan->cv_ch,
                               same_c && plan->cvp.a != NULL ? &plan->cvp : NULL) == CTD_OK) {
                    cache->cv_p = m->p;
                    cache->cv_beta = m->beta;
                    cache->cv_c = m->c;
                } else {
                    cache->cv_p = NAN;
                }
            }
            if (cache->cv_p == m->p && cache->cv_beta == m->beta && cache->cv_c == m->c)
                s->cvx = &cache->cvx;
        }
        if (s->lbs == NULL && P->lbs != NULL && P->lbs->pv != NULL && same_c && s->need_conv) {
            /* the lobe at the plan's c: the lobe slice pre-summed over c */
            if (cache->lb_p != m->p || cache->lb_beta != m->beta) {
                if (llane_build(&cache->lbx, P->lbs, s->t.lobe, m->p, m->beta, m->c) == CTD_OK) {
                    cache->lb_p = m->p;
                    cache->lb_beta = m->beta;
                } else {
                    cache->lb_p = NAN;
                }
            }
            if (cache->lb_p == m->p && cache->lb_beta == m->beta) {
                s->lbp = P->lbs;
                s->lbx = &cache->lbx;
            }
        }
        if (s->rns == NULL && P->rns != NULL && s->need_t && same_c && plan->rnp.a != NULL &&
            nw <= LANE_WC) {
            /* the lane's b/lambda_j at the plan's c: renorm pre-summed over c */
            int ok = 1;
            for (j = 0; j < nw && ok; j++) {
                double B = m->b / wl[j];
                if (cache->rn_B[j] != B) {
                    double x[3];
                    x[0] = 0.0;
                    x[1] = B;
                    x[2] = m->c;
                    cache->rn_B[j] = lfix_build(&cache->rnx[j], &P->rns[0], s->t.renorm, 0, x,
                                                NULL, &plan->rnp) == CTD_OK
                                         ? B
                                         : NAN;
                }
                ok = cache->rn_B[j] == B;
            }
            for (j = 0; j < nw && ok; j++)
                ok = cache->rnx[j].rel_scale == 1.0;
            if (ok) {
                /* the plan's slices give the axis of sin theta_d (and the
                 * specialisation), rnx the values */
                s->rnx = cache->rnx;
                s->rns = P->rns;
            }
        }
    }
    if (nw <= LANE_WC) {
        s->wc = wbuf;
        for (j = 0; j < nw; j++)
            wl_const(s, j, &wbuf[j]);
    } else {
        s->wc = NULL;
    }
    choose_paths(s);
    return CTD_OK;
}

/* Component c of direction array a at lane i. */
HOT_INLINE double lane_comp(const void *a, int f32, size_t at)
{
    return f32 ? (double)((const float *)a)[at] : ((const double *)a)[at];
}

/* A lane's parameter: its array's element, or the material's field. */
HOT_INLINE double lane_param(const double *a, size_t at, double field)
{
    return a != NULL ? a[at] : field;
}

/* The lanes of ctd_brdf_plan_eval_lanes with checked arguments, for one
 * element type of the directions (F32 a constant after inlining). */
HOT_INLINE int eval_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes, double *out,
                          int *status, unsigned *clamped, const int F32);

int ctd_brdf_plan_eval_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes,
                             double *out, int *status, unsigned *clamped)
{
    size_t i;
    int bad = plan == NULL || lanes == NULL || out == NULL || lanes->size != sizeof *lanes;
    if (!bad)
        bad = (lanes->dtype != CTD_F32 && lanes->dtype != CTD_F64) ||
              lanes->n > (size_t)-1 / plan->s.nw || lanes->wi[0] == NULL ||
              lanes->wi[1] == NULL || lanes->wi[2] == NULL || lanes->wo[0] == NULL ||
              lanes->wo[1] == NULL || lanes->wo[2] == NULL ||
              (lanes->materials != NULL && lanes->material == NULL &&
               lanes->n_materials < lanes->n);
    if (bad) {
        if (plan != NULL && lanes != NULL && lanes->size == sizeof *lanes &&
            lanes->n <= (size_t)-1 / plan->s.nw) {
            for (i = 0; out != NULL && i < lanes->n * plan->s.nw; i++)
                out[i] = 0.0;
            for (i = 0; i < lanes->n; i++) {
                if (status != NULL)
                    status[i] = CTD_E_INVAL;
                if (clamped != NULL)
                    clamped[i] = 0;
            }
        }
        return CTD_E_INVAL;
    }
    return lanes->dtype == CTD_F32 ? eval_lanes(plan, lanes, out, status, clamped, 1)
                                   : eval_lanes(plan, lanes, out, status, clamped, 0);
}

HOT_INLINE int eval_lanes(const ctd_brdf_plan *plan, const ctd_brdf_lanes *lanes, double *out,
                          int *status, unsigned *clamped, const int F32)
{
    const prep *P;
    ctd_brdf_lanes L;
    prep s;
    wlc wbuf[LANE_WC];
    lane_cache cache;
    const ctd_material *last = NULL;
    ctd_material mb, prev;
    const double *prev_wl = NULL;
    size_t i, j, nw = plan->s.nw, ds, ps, ws;
    int first = CTD_OK, prev_rc = CTD_OK, have_prev = 0, varies;

    L = *lanes;
    P = &plan->s;
    s = *P;
    cache.p = cache.g1_p = cache.cv_p = cache.cv_beta = cache.cv_c = NAN;
    cache.lb_p = cache.lb_beta = NAN;
    for (j = 0; j < LANE_WC; j++)
        cache.rn_B[j] = NAN;
    cache.ln_n = cache.dx_cut = 0.0;
    ds = L.dir_stride ? L.dir_stride : 1;
    ps = L.param_stride ? L.param_stride : 1;
    ws = L.wl_stride ? L.wl_stride : nw;
    /* nothing per lane but the directions: the plan's own prep (quick) */
    varies = L.materials != NULL || L.wavelength != NULL || L.beta != NULL || L.p != NULL ||
             L.sigma_s != NULL || L.b != NULL || L.c != NULL || L.eta != NULL || L.k != NULL ||
             L.albedo != NULL;
    for (i = 0; i < L.n; i++) {
        double *o = out + i * nw, vi[3], vo[3], wi[3], wo[3];
        size_t d;
        unsigned cl = 0;
        int rc = CTD_OK;
        for (d = 0; d < 3; d++) {
            vi[d] = lane_comp(L.wi[d], F32, i * ds);
            vo[d] = lane_comp(L.wo[d], F32, i * ds);
        }
        if (varies) {
            /* the lane's material: its entry of materials (or the plan's),
             * then the per-lane parameters over it */
            const ctd_material *src = &P->m;
            const double *wl = L.wavelength != NULL ? L.wavelength + i * ws : P->wl;
            size_t at = i * ps;
            ctd_material m;
            if (L.materials != NULL) {
                size_t k = L.material != NULL ? L.material[i] : i;
                src = k < L.n_materials ? &L.materials[k] : NULL;
            }
            if (src != last) {
                /* a caller's material of another size (or the plan's own) */
                last = src != NULL && load_material(src, &mb) == CTD_OK ? src : NULL;
            }
            if (last == NULL) {
                rc = CTD_LANE_BAD_MATERIAL;
            } else {
                m = mb;
                m.beta = lane_param(L.beta, at, m.beta);
                m.p = lane_param(L.p, at, m.p);
                m.sigma_s = lane_param(L.sigma_s, at, m.sigma_s);
                m.b = lane_param(L.b, at, m.b);
                m.c = lane_param(L.c, at, m.c);
                if (L.eta != NULL) {
                    m.eta = L.eta[at];
                    m.eta_wl = NULL;
                }
                if (L.k != NULL) {
                    m.k = L.k[at];
                    m.k_wl = NULL;
                }
                if (L.albedo != NULL) {
                    m.albedo = L.albedo[at];
                    m.albedo_wl = NULL;
                }
                /* a lane with the previous lane's material and wavelengths
                 * (a texture's flat regions) keeps its prep */
                if (have_prev && memcmp(&m, &prev, sizeof m) == 0 &&
                    (wl == prev_wl || memcmp(wl, prev_wl, sizeof(double) * nw) == 0)) {
                    rc = prev_rc;
                } else {
                    rc = lane_prep(&s, plan, &m, wl, wbuf, &cache);
                    prev = m;
                    prev_wl = wl;
                    prev_rc = rc;
                    have_prev = 1;
                }
            }
        }
        if (rc == CTD_OK && (!unit(vi, wi) || !unit(vo, wo)))
            rc = CTD_LANE_BAD_DIRECTION;
        if (rc == CTD_OK) {
            if (!(wi[2] > 0.0) || !(wo[2] > 0.0)) {
                for (j = 0; j < nw; j++)
                    o[j] = 0.0;
                cl = CTD_BRDF_HORIZON;
            } else if (s.quick == NULL || s.quick(&s, wi, wo, o, &cl) != CTD_OK) {
                rc = s.fast ? eval_slice(&s, wi, wo, o, &cl) : eval_any(&s, wi, wo, o, &cl);
            }
        }
        if (rc != CTD_OK) {
            for (j = 0; j < nw; j++)
                o[j] = 0.0;
            cl = 0;
            if (first == CTD_OK)
                first = rc;
        }
        if (status != NULL)
            status[i] = rc;
        if (clamped != NULL)
            clamped[i] = cl;
    }
    return first;
}

int ctd_brdf_plan_eval(const ctd_brdf_plan *plan, const double wi[3], const double wo[3],
                       double *out, unsigned *clamped)
{
    size_t j;
    if (clamped != NULL)
        *clamped = 0;
    if (plan == NULL || out == NULL)
        return CTD_E_INVAL;
    if (wi == NULL || wo == NULL) {
        for (j = 0; j < plan->s.nw; j++)
            out[j] = 0.0;
        return CTD_E_INVAL;
    }
    return eval_point(&plan->s, wi, wo, out, clamped);
}

int ctd_brdf_plan_eval_batch(const ctd_brdf_plan *plan, size_t n, const double *wi,
                             const double *wo, double *out, unsigned *clamped)
{
    size_t i, nw;
    int rc, first = CTD_OK;
    if (n == 0)
        return CTD_OK;
    if (plan == NULL || out == NULL)
        return CTD_E_INVAL;
    nw = plan->s.nw;
    if (n > (size_t)-1 / nw)
        return CTD_E_INVAL;
    if (wi == NULL || wo == NULL) {
        for (i = 0; i < n * nw; i++)
            out[i] = 0.0;
        if (clamped != NULL)
            for (i = 0; i < n; i++)
                clamped[i] = 0;
        return CTD_E_INVAL;
    }
    for (i = 0; i < n; i++) {
        rc = eval_point(&plan->s, wi + 3 * i, wo + 3 * i, out + i * nw,
                        clamped != NULL ? clamped + i : NULL);
        if (rc != CTD_OK && first == CTD_OK)
            first = rc;
    }
    return first;
}

int ctd_brdf_eval_batch(const ctd_brdf_tables *tables, const ctd_material *m,
                        size_t n, const double *wi, const double *wo,
                        size_t n_wavelengths, const double *wavelengths_um,
                        unsigned lobes, double *out, unsigned *clamped)
{
    ctd_brdf_plan *plan = NULL;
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
    rc = ctd__brdf_plan_make(&plan, tables, m, n_wavelengths, wavelengths_um, lobes);
    if (rc == CTD_OK) {
        rc = ctd_brdf_plan_eval_batch(plan, n, wi, wo, out, clamped);
        ctd_brdf_plan_free(plan);
        return rc;
    }
    if (rc != CTD_E_NOMEM)
        return rc;
    /* No memory for a plan: the same values (to rounding) point by point. */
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

/* ---- accessors for sample.c ---- */
/* What src/runtime/sample.c (sampling, pdf, albedo) reads of a plan;
 * declared in src/runtime/brdf_impl.h.  The sampler itself hangs off the
 * plan (struct ctd_brdf_plan's smp, built and attached by sample.c's
 * ctd_brdf_plan_create). */

const ctd__sampler *ctd__brdf_plan_sampler(const ctd_brdf_plan *plan)
{
    return plan != NULL ? plan->smp : NULL;
}

void ctd__brdf_plan_attach(ctd_brdf_plan *plan, ctd__sampler *smp,
                           void (*smp_free)(ctd__sampler *))
{
    plan->smp = smp;
    plan->smp_free = smp_free;
}

void ctd__brdf_plan_info(const ctd_brdf_plan *plan, ctd__plan_info *info)
{
    const prep *s = &plan->s;
    info->beta = s->m.beta;
    info->p = s->m.p;
    info->c = s->m.c;
    info->ln_norm = s->ln_norm;
    info->nw = s->nw;
    info->spec = (s->lobes & CTD_LOBE_SPECULAR) != 0;
    info->diffr = s->need_conv;
    info->diffuse = s->need_diffuse;
}

double ctd__brdf_plan_b_lambda(const ctd_brdf_plan *plan, size_t j)
{
    return plan->s.wc[j].B;
}

int ctd__brdf_plan_eval_lobes(const ctd_brdf_plan *plan, const double wi[3],
                              const double wo[3], unsigned lobes, double *out)
{
    /* the plan's state with fewer lobes: every need_* only shrinks, so the
     * plan's slices and its quick path still apply */
    prep s = plan->s;
    s.lobes &= lobes;
    s.need_conv = s.need_conv && (s.lobes & CTD_LOBE_DIFFRACTION) != 0;
    s.need_diffuse = s.need_diffuse && (s.lobes & CTD_LOBE_DIFFUSE) != 0;
    if ((s.lobes & (CTD_LOBE_SPECULAR | CTD_LOBE_DIFFRACTION)) == 0)
        s.quick = NULL;
    return eval_point(&s, wi, wo, out, NULL);
}

double ctd__brdf_plan_g1(const ctd_brdf_plan *plan, double c, double sn)
{
    double g = 1.0;
    unsigned cl = 0;
    if (!plan->s.need_g || g1_of(&plan->s, c, sn, &g, &cl) != CTD_OK)
        return 1.0;
    return g;
}

double ctd__brdf_plan_uprime(const ctd_brdf_plan *plan, double u)
{
    double r0 = 0.0, r1 = 0.0;
    int direct = 0;
    unsigned cl = 0;
    if (!plan->s.need_conv || plan->s.t.conv == NULL ||
        conv_pair(&plan->s, u, 0.0, 1.0, &r0, &r1, &direct, &cl) != CTD_OK || direct)
        return -1.0;
    return r1;
}

/* ---- joint value and pdf (sample.c) ---- */
/* What ctd_brdf_plan_eval_pdf_lanes and ctd_brdf_plan_sample_lanes
 * (src/runtime/sample.c) evaluate for lanes of the plan's own material;
 * declared in src/runtime/brdf_impl.h.
 *
 * Plans with eta or k per wavelength run the general path of model() (one
 * Fresnel index per wavelength: no straight-line specialisation).  Their
 * specular and diffraction terms are both F_j(cos theta_d) times a part that
 * does not depend on eta and k, so the straight-line path of the same plan
 * with wavelength 0's index, scaled by F_j / F_0 at each wavelength j, gives
 * them: rho_j = F_j / F_0 rho_j(F_0), plus the diffuse base with wavelength
 * j's transmissions (1 - F_j(cos theta_i)) (1 - F_j(cos theta_o)).  The same
 * formulas by other algebra: the general path's values to rounding
 * (tests/test_sample_lanes.c).  Pairs the straight-line path defers, and
 * F_0 = 0, take the general path. */

/* The plan's state for the split: *s a copy of the plan's with one index
 * and no diffuse term, and its straight-line path; 0 when the plan has no
 * such path (then the plan's own path is used as it is). */
static int split_prep(const ctd_brdf_plan *plan, prep *s)
{
    const prep *P = &plan->s;
    if (!P->spectral_ior || !P->need_conv || P->quick != NULL || P->wc == NULL ||
        P->nw > QUICK_MAX)
        return 0;
    *s = *P;
    s->spectral_ior = 0;
    s->fe = P->wc[0].fe;
    s->f4 = P->wc[0].f4;
    s->need_diffuse = 0;
    choose_paths(s);
    return s->quick != NULL;
}

int ctd__brdf_plan_split_fresnel(const ctd_brdf_plan *plan)
{
    prep s;
    return plan != NULL && split_prep(plan, &s);
}

/* One pair of unit directions above the horizon on the split path; DEFER
 * when the general path must take it. */
static int split_pair(const prep *P, const prep *s, const double *wi, const double *wo,
                      double *out)
{
    const size_t nw = P->nw;
    double hx = wi[0] + wo[0], hy = wi[1] + wo[1], hz = wi[2] + wo[2], cd, f0, r;
    size_t j;
    unsigned cl = 0;
    if (s->quick(s, wi, wo, out, &cl) != CTD_OK)
        return DEFER;
    /* cos theta_d as model() takes it */
    cd = 0.5 * sqrt((hx * hx + hy * hy) + hz * hz);
    if (cd > 1.0)
        cd = 1.0;
    f0 = fresnel_ef(cd, s->fe, s->f4);
    if (!(f0 > 0.0))
        return DEFER;
    r = 1.0 / f0;
    for (j = 0; j < nw; j++) {
        const wlc *w = &P->wc[j];
        double v = out[j] * (fresnel_ef(cd, w->fe, w->f4) * r);
        if (P->need_diffuse)
            v += w->alb * ((1.0 - fresnel_ef(wi[2], w->fe, w->f4)) *
                           (1.0 - fresnel_ef(wo[2], w->fe, w->f4)) / PI);
        out[j] = fin(v) && v > 0.0 ? v : 0.0;
    }
    return CTD_OK;
}

int ctd__brdf_plan_eval_units(const ctd_brdf_plan *plan, size_t n, const double *wi,
                              const double *wo, double *out, int *status)
{
    const prep *P = &plan->s;
    prep s;
    const int split = split_prep(plan, &s);
    size_t i, nw = P->nw;
    int first = CTD_OK;
    for (i = 0; i < n; i++) {
        const double *a = wi + 3 * i, *b = wo + 3 * i;
        double *o = out + i * nw, ua[3], ub[3];
        int rc;
        /* unit as eval_point makes them (a no-op to rounding here) */
        if (split && unit(a, ua) && unit(b, ub) && ua[2] > 0.0 && ub[2] > 0.0 &&
            split_pair(P, &s, ua, ub, o) == CTD_OK)
            rc = CTD_OK;
        else
            rc = eval_point(P, a, b, o, NULL);
        if (rc != CTD_OK && first == CTD_OK)
            first = rc;
        if (status != NULL)
            status[i] = rc;
    }
    return first;
}
