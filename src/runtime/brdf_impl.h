/*
 * brdf_impl.h - what src/runtime/sample.c (importance sampling, pdf and
 * albedo of a BRDF plan) needs from a plan's internals, which stay private
 * to src/runtime/brdf.c.  The accessors are defined in the block
 * "accessors for sample.c" at the end of brdf.c; names start with ctd__.
 */
#ifndef CTD_BRDF_IMPL_H
#define CTD_BRDF_IMPL_H

#include "ctd.h"

#include <stddef.h>

/* The sampling tables of a plan (sample.c), built when the plan is created
 * with CTD_PLAN_SAMPLING.  sample.c sits above brdf.c: its public
 * ctd_brdf_plan_create makes the plan with ctd__brdf_plan_make, then builds
 * the tables and attaches them with their destructor, which
 * ctd_brdf_plan_free calls; brdf.c never calls sample.c. */
typedef struct ctd__sampler ctd__sampler;
int ctd__brdf_plan_make(ctd_brdf_plan **out, const ctd_brdf_tables *tables,
                        const ctd_material *m, size_t n_wavelengths,
                        const double *wavelengths_um, unsigned lobes);
void ctd__brdf_plan_attach(ctd_brdf_plan *plan, ctd__sampler *smp,
                           void (*smp_free)(ctd__sampler *));
const ctd__sampler *ctd__brdf_plan_sampler(const ctd_brdf_plan *plan);

/* A plan's material and lobes, as its evaluation uses them. */
typedef struct ctd__plan_info {
    double beta, p, c;     /* EPD roughness and shape; K-correlation exponent */
    double ln_norm;        /* ln(N(p) / beta^2)                               */
    size_t nw;             /* wavelengths                                     */
    int spec, diffr, diffuse; /* the lobe is selected and not identically 0:
                                 diffraction needs sigma_s > 0, the diffuse
                                 base an albedo > 0                          */
} ctd__plan_info;
void ctd__brdf_plan_info(const ctd_brdf_plan *plan, ctd__plan_info *info);
/* b / lambda_j of wavelength j < nw. */
double ctd__brdf_plan_b_lambda(const ctd_brdf_plan *plan, size_t j);

/* rho of the plan's lobes among `lobes` at unit wi, wo above the horizon
 * (out[nw]); the status of ctd_brdf_plan_eval. */
int ctd__brdf_plan_eval_lobes(const ctd_brdf_plan *plan, const double wi[3],
                              const double wo[3], unsigned lobes, double *out);

/* G1 of a direction with cos theta = c, sin theta = s, as the plan's G uses
 * it (table slice or direct evaluator); 1 when the plan has no G. */
double ctd__brdf_plan_g1(const ctd_brdf_plan *plan, double c, double s);

/* uprime of the plan's conv lookup at u; a negative value when the plan has
 * no conv table (the direct convolution has no uprime). */
double ctd__brdf_plan_uprime(const ctd_brdf_plan *plan, double u);

/* ---- joint value and pdf (sample.c) ---- */
/* rho of the plan's own material at n pairs of directions (rows of 3: wi,
 * wo; normalised as ctd_brdf_plan_eval does), out[n nw], status[n] (may be
 * NULL): ctd_brdf_plan_eval's values and statuses, except that plans with
 * eta and k per wavelength and a diffraction lobe take the straight-line
 * path with the Fresnel factor split off (brdf.c: the same to rounding).
 * Returns the first status that is not CTD_OK. */
int ctd__brdf_plan_eval_units(const ctd_brdf_plan *plan, size_t n, const double *wi,
                              const double *wo, double *out, int *status);
/* Whether the plan's eval_units takes that split path (for tests). */
int ctd__brdf_plan_split_fresnel(const ctd_brdf_plan *plan);

#endif
