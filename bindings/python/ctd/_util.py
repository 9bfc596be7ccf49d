"""Input conversion and chunked (multi-threaded) calls into C.

Inputs: every array handed to C is C-contiguous float64, checked to be
finite (by Table.eval in each thread, on its slice, before its C call).  Arrays that already are (the common numpy case) are passed without
a copy and only read by C during the call; anything else is converted into a
fresh array here.  Outputs are fresh numpy arrays (or a caller's `out`
array, checked for dtype, layout and shape).  Nothing the library owns is
kept beyond a call.  ctypes releases the GIL around foreign calls, so large
batches are split over a few Python threads, each running the thread-safe C
batch function on its own slice.
"""
import math
import os
import threading

import numpy as np

_REAL_KINDS = "iuf"


def as_real(x, name, copy=True, check=True):
    """x as a C-contiguous float64 array (a new one unless copy=False and x
    already is one); TypeError for non-real dtypes (bool, complex, object,
    strings ...), ValueError for NaN or +-inf (unless check=False: the
    caller then checks, e.g. each thread its slice)."""
    a = np.asarray(x)
    if a.dtype.kind not in _REAL_KINDS:
        raise TypeError("%s: expected real numbers, got dtype %s" % (name, a.dtype))
    if copy:
        a = np.array(a, dtype=np.float64, order="C", copy=True)
    else:
        a = np.asarray(a, dtype=np.float64, order="C")  # keeps 0-d shape
    if check and not all_finite(a):
        raise ValueError("%s: contains NaN or infinity" % name)
    return a


def all_finite(a):
    """True when the float64 array a holds no NaN and no +-inf.  The sum is
    finite when every element is, unless it overflows: one pass, and only a
    non-finite sum needs the exact test (min() is NaN as soon as one element
    is, numpy propagating NaN, and an infinity is the min or the max)."""
    if a.size == 0:
        return True
    if a.size < 4096:
        return bool(np.isfinite(a).all())
    with np.errstate(over="ignore", invalid="ignore"):
        if math.isfinite(np.add.reduce(a, axis=None)):
            return True
    lo, hi = a.min(), a.max()
    return bool(np.isfinite(lo) and np.isfinite(hi))


def column(a, shape):
    """a (float64, C-contiguous) broadcast to `shape` as a flat contiguous
    array: a view of a when it already has that shape, else a copy."""
    if a.shape == shape:
        return a.reshape(-1)
    return np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1)


def out_array(out, shape, name="out"):
    """A fresh float64 array of `shape`, or the caller's `out` after checking
    that C may write shape's elements into it in row-major order."""
    if out is None:
        return np.empty(shape, dtype=np.float64)
    if not isinstance(out, np.ndarray):
        raise TypeError("%s must be a numpy array" % name)
    if out.dtype != np.float64 or not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("%s must be a writeable C-contiguous float64 array" % name)
    if out.shape != tuple(shape):
        raise ValueError("%s has shape %s, expected %s" % (name, out.shape, tuple(shape)))
    return out


_threads = None  # set_threads(); None: CTD_THREADS, else the CPUs


def set_threads(n):
    """Sets, for the whole process, how many threads a call splits its work
    over when it is not given threads= (None: back to the default).  A
    renderer that runs its own threads calls ctd.set_threads(1) once (or sets
    the environment variable CTD_THREADS=1 before importing ctd): every call
    then runs on the calling thread alone."""
    global _threads
    if n is not None and int(n) < 1:
        raise ValueError("threads must be >= 1")
    _threads = None if n is None else int(n)


def default_threads():
    """set_threads()'s value, else $CTD_THREADS, else the CPUs available
    (at most 8)."""
    if _threads is not None:
        return _threads
    env = os.environ.get("CTD_THREADS", "")
    if env.strip():
        try:
            return max(1, int(env))
        except ValueError:
            pass
    try:
        n = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        n = os.cpu_count() or 1
    return max(1, min(n, 8))


_MIN_CHUNK = 1 << 16


def run_chunked(n, threads, call):
    """Runs call(start, stop) -> status over [0, n) split into contiguous
    slices on up to `threads` threads (None or 0: default_threads(), as
    threads=0 means in generate()).  Returns the first non-zero status in
    slice order, else 0."""
    if threads is None or (not isinstance(threads, bool) and threads == 0):
        threads = default_threads()
    threads = int(threads)
    if threads < 1:
        raise ValueError("threads must be >= 0 (0 or None: the CPUs available), not %d"
                         % threads)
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
