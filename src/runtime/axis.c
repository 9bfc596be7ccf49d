/*
 * axis.c - the out-of-line part of the axis module (axis.h): the warps
 * w(x) of enum ctd_warp and their inverses, and the factor of a relative
 * axis.  Every lookup kernel (table.c's multilinear, cubic.c's cubic, the
 * BRDF's slices) and the generators take them from here, so that none of
 * those files depends on another for them.
 */
#include "runtime/table_impl.h"

#include <math.h>

double ctd__warp(int warp, double a, double x)
{
    switch (warp) {
    case CTD_WARP_LINEAR:
        return x;
    case CTD_WARP_LOG:
        return log(x + a);
    case CTD_WARP_RECIPROCAL:
        return -1.0 / (x + a);
    case CTD_WARP_RATIONAL:
        return isinf(x) && x > 0 ? 1.0 : x / (x + a);
    case CTD_WARP_EXPINVPOW:
        if (x == 0.0)
            return 0.0;
        return isinf(x) && x > 0 ? 1.0 : exp(-pow(x, -1.0 / a));
    case CTD_WARP_POW:
        /* The common squares and square roots without pow(). */
        return a == 2.0 ? x * x : a == 0.5 ? sqrt(x) : pow(x, a);
    case CTD_WARP_LOG1PSQ:
    {
        /* log1p costs 2.5 logs here; above y = 1, 1 + y rounds to within
         * 2^-53 relative, so log(1 + y) is as accurate (<= 1.6e-16
         * relative, the result being >= ln 2). */
        double y = (x / a) * (x / a);
        return y < 1.0 ? log1p(y) : log(1.0 + y);
    }
    case CTD_WARP_NEGLOG:
        return -log(a - x);
    default:
        return NAN;
    }
}

double ctd__warp_inv(int warp, double a, double w)
{
    switch (warp) {
    case CTD_WARP_LINEAR:
        return w;
    case CTD_WARP_LOG:
        return exp(w) - a;
    case CTD_WARP_RECIPROCAL:
        return -1.0 / w - a;
    case CTD_WARP_RATIONAL:
        return w >= 1.0 ? INFINITY : a * w / (1.0 - w);
    case CTD_WARP_EXPINVPOW:
        if (w <= 0.0)
            return 0.0;
        return w >= 1.0 ? INFINITY : pow(-log(w), -a);
    case CTD_WARP_POW:
        return pow(w, 1.0 / a);
    case CTD_WARP_LOG1PSQ:
        return w <= 0.0 ? 0.0 : a * sqrt(expm1(w));
    case CTD_WARP_NEGLOG:
        return a - exp(-w);
    default:
        return NAN;
    }
}

/* Warps that map +inf to a finite value, so +inf may be the last node. */

/* Piecewise-linear f through the knots, constant beyond the ends. */
double ctd__rel_factor(const ctd__axis_impl *a, double y)
{
    size_t lo = 0, hi = a->rel_n - 1;
    if (!(y > a->rel_x[0]))
        return a->rel_y[0];
    if (y >= a->rel_x[hi])
        return a->rel_y[hi];
    if (a->rel_uniform)
        return ctd__rel_on_interval(a, y, ctd__warp(a->rel_warp, a->rel_warp_a, y));
    {
        /* The bucket of y bounds the knot interval: bucket b starts in
         * interval rel_bucket[b] and ends in rel_bucket[b + 1]. */
        size_t b = (size_t)((y - a->rel_x[0]) * a->rel_inv_bw);
        if (b >= a->rel_nb)
            b = a->rel_nb - 1;
        lo = a->rel_bucket[b];
        hi = (size_t)a->rel_bucket[b + 1] + 1;
        if (hi > a->rel_n - 1)
            hi = a->rel_n - 1;
        /* Guard rounding of the bucket index at bucket edges. */
        while (lo > 0 && a->rel_x[lo] > y)
            lo--;
        while (hi < a->rel_n - 1 && a->rel_x[hi] < y)
            hi++;
    }
    lo = ctd__bisect(a->rel_x, lo, hi, y);
    return a->rel_y[lo] + a->rel_slope[lo] * (y - a->rel_x[lo]);
}
