"""bench_python.py - batch table lookups per second from Python: Table.eval
over 1e6 points per table (input checks + ctd_table_eval_columns), with 1
thread and with the default thread count; the bare C call on the same
points (so the Python share is visible); and ctd.brdf per point.

Timing: medians of repeats.  threads=1 runs in the calling thread, so it is
timed by that thread's CPU time (time.thread_time: robust on a loaded
machine); threads=auto is timed by wall clock (the only meaningful measure
of a parallel call; noisy when other jobs share the cores) and also shows the
process CPU time.  min/max give the spread; a checksum of the results shows
the work was done.  Target: >= 2e7 lookups/s per table.
Usage: CTD_LIB=build/libctd.so PYTHONPATH=bindings/python python3 bench/bench_python.py [file.ctd|-] [repeats]
(repeats default: $CTD_BENCH_REPS, else 7)
(default: tables generated in-process: compact g1 and renorm, a small conv)."""
import ctypes
import os
import statistics
import sys
import time

import numpy as np

import ctd
from ctd import _lib as L

N = 1_000_000
REPS = int(sys.argv[2]) if len(sys.argv) > 2 else int(os.environ.get("CTD_BENCH_REPS", "7"))


def tables():
    if len(sys.argv) > 1 and sys.argv[1] != "-":
        return ctd.load(sys.argv[1]), sys.argv[1]
    return {
        "g1": ctd.generate("g1", range="compact"),
        "renorm": ctd.generate("renorm", range="compact"),
        "conv": ctd.generate("conv", range="compact",
                             overrides={"p": (1.4, 1.6, 2), "beta": (0.1, 0.2, 2),
                                        "c": (2.4, 2.6, 2), "u": (0.0, 10.0, 8)}),
    }, "generated (compact g1, renorm; small conv)"


def points(t, rng):
    out = {}
    for name, nodes in t.axes.items():
        lo, hi = nodes[0], nodes[-1]
        if not np.isfinite(hi):
            hi = nodes[-2]
        out[name] = rng.uniform(lo, hi, N)
    if t.id == "conv" and "beta_rel" in out:
        out["beta"] = out.pop("beta_rel") * 0.05
    return out


def timed(f, clock):
    """(median, min, max) seconds of f() over REPS runs, and f's last result."""
    ts, r = [], None
    for _ in range(REPS):
        t0 = clock()
        r = f()
        ts.append(clock() - t0)
    return (statistics.median(ts), min(ts), max(ts)), r


def line(label, n, st, unit, extra=""):
    med, lo, hi = st
    print("  %-30s %8.2f ms (min %7.2f, max %7.2f)  %10.3e %s%s"
          % (label, med * 1e3, lo * 1e3, hi * 1e3, n / med, unit, extra))


def main():
    tabs, where = tables()
    rng = np.random.default_rng(1)
    print("bench_python: %d points, median of %d repeats, tables %s" % (N, REPS, where))
    print("  (threads=1 and 'C call': thread CPU time; threads=auto: wall clock)")
    for tid in ("g1", "renorm", "conv"):
        t = tabs.get(tid)
        if t is None:
            continue
        pts = points(t, rng)
        out = np.empty((N, len(t.channels)))
        st, r = timed(lambda: t.eval(threads=1, **pts), time.thread_time)
        line("%s eval threads=1" % tid, N, st, "lookups/s", "  (target >= 2e7)")
        st, _ = timed(lambda: t.eval(threads=1, out=out, **pts), time.thread_time)
        line("%s eval threads=1 out=" % tid, N, st, "lookups/s")
        c0 = time.process_time()
        st, _ = timed(lambda: t.eval(**pts), time.perf_counter)
        cpu = (time.process_time() - c0) / REPS
        line("%s eval threads=auto" % tid, N, st, "lookups/s",
             "  (process CPU %.1f ms/run)" % (cpu * 1e3))
        if L.ctd_table_eval_columns is not None:
            cols = [pts[name] for name in t.axis_names]
            cp = (ctypes.c_void_p * len(cols))(*[c.ctypes.data for c in cols])
            po = out.ctypes.data
            st, _ = timed(lambda: L.ctd_table_eval_columns(t._ptr, N, cp, po, None),
                          time.thread_time)
            line("%s C call only" % tid, N, st, "lookups/s")
        print("    checksum %.9g" % float(r[:, 0].sum()))
    m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.02, b=1.5, c=2.5, eta=1.98, k=3.74)
    n = 200_000
    ct = rng.uniform(0.05, 1, (2, n))
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    st_ = np.sqrt(1 - ct * ct)
    w = np.stack([st_ * np.cos(ph), st_ * np.sin(ph), ct], axis=-1)
    wl = [0.645, 0.526, 0.444]
    st, r = timed(lambda: ctd.brdf(tabs, m, w[0], w[1], wl, threads=1), time.thread_time)
    line("brdf threads=1", n, st, "evals/s", "  (3 wavelengths, all lobes)")
    st, _ = timed(lambda: ctd.brdf(tabs, m, w[0], w[1], wl), time.perf_counter)
    line("brdf threads=auto", n, st, "evals/s")
    print("    checksum %.9g" % float(r.sum()))


if __name__ == "__main__":
    main()
