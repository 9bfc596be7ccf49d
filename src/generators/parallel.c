/*
 * parallel.c - the thread pool behind table generation.
 *
 * Items are independent (every table cell is computed from its coordinates
 * alone), so determinism only needs each item's value to be a pure function
 * of its index; the schedule below hands item i to thread i mod T in a fixed
 * interleaved pattern, which also balances cost gradients along an axis.
 */
#define _GNU_SOURCE 1
#include "generators/generate.h"

#include <pthread.h>
#include <sched.h>
#include <stdlib.h>
#include <unistd.h>

int ctd__cpu_count(void)
{
#if defined(__linux__) && defined(CPU_COUNT)
    cpu_set_t set;
    if (sched_getaffinity(0, sizeof set, &set) == 0) {
        int n = CPU_COUNT(&set);
        if (n > 0)
            return n;
    }
#endif
    {
        long n = sysconf(_SC_NPROCESSORS_ONLN);
        return n > 0 ? (int)n : 1;
    }
}

typedef struct worker {
    pthread_t th;
    size_t first, stride, n;
    ctd__item_fn fn;
    void *ctx;
    int status;
    pthread_mutex_t *lock; /* guards done, which the progress loop reads */
    size_t done;
} worker;

static void *worker_main(void *arg)
{
    worker *w = arg;
    size_t i;
    for (i = w->first; i < w->n; i += w->stride) {
        int rc = w->fn(w->ctx, i);
        if (rc != CTD_OK && w->status == CTD_OK)
            w->status = rc;
        pthread_mutex_lock(w->lock);
        w->done++;
        pthread_mutex_unlock(w->lock);
    }
    return NULL;
}

int ctd__parallel_for(size_t n, int threads, ctd__item_fn fn, void *ctx,
                      ctd_progress_fn progress, void *progress_user,
                      const char *stage)
{
    worker *ws;
    pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
    int t, started = 0, status = CTD_OK;

    if (fn == NULL)
        return CTD_E_INVAL;
    if (threads <= 0)
        threads = ctd__cpu_count();
    if ((size_t)threads > n)
        threads = n > 0 ? (int)n : 1;
    if (threads > 256)
        threads = 256;
    ws = calloc((size_t)threads, sizeof *ws);
    if (ws == NULL)
        return CTD_E_NOMEM;
    for (t = 0; t < threads; t++) {
        ws[t].first = (size_t)t;
        ws[t].stride = (size_t)threads;
        ws[t].n = n;
        ws[t].fn = fn;
        ws[t].ctx = ctx;
        ws[t].lock = &lock;
    }
    /* Thread 0's share runs on the calling thread when there is one thread. */
    if (threads == 1) {
        worker_main(&ws[0]);
        started = 0;
    } else {
        for (t = 0; t < threads; t++) {
            if (pthread_create(&ws[t].th, NULL, worker_main, &ws[t]) != 0)
                break;
            started++;
        }
        if (started < threads) {
            /* Run the shares of threads that could not start here. */
            for (t = started; t < threads; t++)
                worker_main(&ws[t]);
        }
        if (progress != NULL) {
            for (;;) {
                size_t done = 0;
                pthread_mutex_lock(&lock);
                for (t = 0; t < threads; t++)
                    done += ws[t].done;
                pthread_mutex_unlock(&lock);
                progress(progress_user, stage, n ? (double)done / (double)n : 1.0);
                if (done >= n)
                    break;
                usleep(100000);
            }
        }
        for (t = 0; t < started; t++)
            pthread_join(ws[t].th, NULL);
    }
    if (progress != NULL)
        progress(progress_user, stage, 1.0);
    for (t = 0; t < threads; t++)
        if (ws[t].status != CTD_OK) {
            status = ws[t].status;
            break;
        }
    free(ws);
    return status;
}
