/*
 * bench_util.h - what several benchmarks share: this thread's CPU time (robust
 * against a loaded machine for single-threaded loops), a comparison for
 * qsort of doubles (medians), and a xorshift64 generator uniform in [0, 1)
 * whose state each caller keeps (so its points are the same in every build).
 */
#ifndef CTD_BENCH_UTIL_H
#define CTD_BENCH_UTIL_H

#include <stdint.h>
#include <time.h>

static inline double bench_cpu(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline int bench_cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static inline double bench_rnd(uint64_t *state)
{
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    return (double)(*state >> 11) * (1.0 / 9007199254740992.0);
}

#endif
