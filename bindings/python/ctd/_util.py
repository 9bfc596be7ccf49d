"""Input conversion and chunked (multi-threaded) calls into C.

Every array handed to C is a fresh C-contiguous float64 copy made here
(np.ascontiguousarray(..., dtype=np.float64) after a dtype check), so no
caller memory is ever seen by the library, and nothing the library owns is
kept beyond a call.  ctypes releases the GIL around foreign calls, so large
batches are split over a few Python threads, each running the thread-safe
C batch function on its own slice.
"""
import os
import threading

import numpy as np

_REAL_KINDS = "iuf"


def as_real(x, name, copy=True):
    """x as a C-contiguous float64 array (a new one unless copy=False and x
    already is one); TypeError for non-real dtypes (bool, complex, object,
    strings ...), ValueError for NaN or +-inf."""
    a = np.asarray(x)
    if a.dtype.kind not in _REAL_KINDS:
        raise TypeError("%s: expected real numbers, got dtype %s" % (name, a.dtype))
    if copy:
        a = np.array(a, dtype=np.float64, order="C", copy=True)
    else:
        a = np.asarray(a, dtype=np.float64, order="C")  # keeps 0-d shape
    if not np.isfinite(a).all():
        raise ValueError("%s: contains NaN or infinity" % name)
    return a


def default_threads():
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(n, 8))


_MIN_CHUNK = 1 << 16


def run_chunked(n, threads, call):
    """Runs call(start, stop) -> status over [0, n) split into contiguous
    slices on up to `threads` threads (None: the CPUs available, at most 8).
    Returns the first non-zero status in slice order, else 0."""
    if threads is None:
        threads = default_threads()
    threads = int(threads)
    if threads < 1:
        raise ValueError("threads must be >= 1")
    k = min(threads, max(1, n // _MIN_CHUNK))
    if k <= 1:
        return call(0, n)
    bounds = [n * i // k for i in range(k + 1)]
    status = [0] * k

    def work(i):
        status[i] = call(bounds[i], bounds[i + 1])

    ts = [threading.Thread(target=work, args=(i,)) for i in range(1, k)]
    for t in ts:
        t.start()
    work(0)
    for t in ts:
        t.join()
    for s in status:
        if s != 0:
            return s
    return 0
