/*
 * g1.h - what the g1 generator (src/generators/gen_g1.c) shares with the
 * direct evaluator of Smith's Lambda (src/physics/g1.c).  Internal.
 */
#ifndef CTD_PHYSICS_G1_H
#define CTD_PHYSICS_G1_H

#include "ctd.h"

/* The p range of the direct evaluator (and so of every g1 table). */
#define G1_P_MIN 0.05
#define G1_P_MAX 5.0
/* From this t on, Lambda = t M1 - 1/2 (the O(1/t) term is < 1e-16 relative). */
#define G1_T_ASYM 1e8
/* Agreement of successive tanh-sinh levels that ends the quadrature; the
 * convergence is quadratic, so the error left is ~1e-16. */
#define G1_QTOL 1e-8

/* ln M1(p) = ln(Gamma(3/(2p)) / (pi Gamma(1/p))): Lambda ~ t M1 - 1/2 for large t. */
double ctd__g1_ln_m1(double p);

#endif
