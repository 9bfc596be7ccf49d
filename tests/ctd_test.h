/*
 * ctd_test.h - shared helpers for the cmocka tests.
 * cmocka 1.1.5 has no assert_double_equal: assert_close() checks
 * |got - want| <= abs_tol + rel_tol * |want| and prints both on failure.
 */
#ifndef CTD_TEST_H
#define CTD_TEST_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "ctd.h"

#define assert_close(got, want, abs_tol, rel_tol)                                   \
    do {                                                                            \
        double g_ = (got), w_ = (want);                                             \
        double tol_ = (abs_tol) + (rel_tol) * fabs(w_);                             \
        if (!(fabs(g_ - w_) <= tol_)) {                                             \
            print_error("%s = %.17g, want %.17g (|diff| %.3g > tol %.3g)\n", #got, \
                        g_, w_, fabs(g_ - w_), tol_);                               \
            fail();                                                                 \
        }                                                                           \
    } while (0)

#define assert_ok(expr)                                                              \
    do {                                                                             \
        int rc_ = (expr);                                                            \
        if (rc_ != CTD_OK) {                                                         \
            print_error("%s returned %d (%s)\n", #expr, rc_, ctd_strerror(rc_));     \
            fail();                                                                  \
        }                                                                            \
    } while (0)

#endif
