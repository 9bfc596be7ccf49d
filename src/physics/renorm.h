/*
 * renorm.h - what the renorm generator (src/generators/gen_renorm.c)
 * shares with the direct evaluator ctd_sigma_rel2 (src/physics/renorm.c).
 * Internal.
 */
#ifndef CTD_PHYSICS_RENORM_H
#define CTD_PHYSICS_RENORM_H

#include "ctd.h"

/* Midpoint in phi when the singularity is at least this far from the real
 * axis (s <= 1/cosh(A_SWITCH) ~ 0.89), where it is the cheaper rule. */
#define A_SWITCH 0.5

#endif
