"""bench_python.py - batch table lookups per second from Python (Table.eval
over 1e6 points, i.e. numpy conversion + ctd_table_eval_batch), per table,
with 1 thread and with the default thread count; also ctd.brdf per point.
Prints medians of repeats.  Target: >= 2e7 lookups/s per table.
Usage: CTD_LIB=build/libctd.so PYTHONPATH=bindings/python python3 bench/bench_python.py [file.ctd]
(default: tables generated in-process: compact g1 and renorm, a small conv)."""
import statistics
import sys
import time

import numpy as np

import ctd

N = 1_000_000
REPS = int(sys.argv[2]) if len(sys.argv) > 2 else 7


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


def median_time(f):
    ts = []
    for _ in range(REPS):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def main():
    tabs, where = tables()
    rng = np.random.default_rng(1)
    print("bench_python: %d points, median of %d repeats, tables %s" % (N, REPS, where))
    for tid in ("g1", "renorm", "conv"):
        t = tabs.get(tid)
        if t is None:
            continue
        pts = points(t, rng)
        for threads in (1, None):
            dt = median_time(lambda: t.eval(threads=threads, **pts))
            print("  %-7s threads=%-4s %8.2f ms  %10.3e lookups/s  (target >= 2e7)"
                  % (tid, threads or "auto", dt * 1e3, N / dt))
    m = ctd.Material(beta=0.15, p=1.5, sigma_s=0.02, b=1.5, c=2.5, eta=1.98, k=3.74)
    n = 200_000
    ct = rng.uniform(0.05, 1, (2, n))
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    st = np.sqrt(1 - ct * ct)
    w = np.stack([st * np.cos(ph), st * np.sin(ph), ct], axis=-1)
    for threads in (1, None):
        dt = median_time(lambda: ctd.brdf(tabs, m, w[0], w[1], [0.645, 0.526, 0.444],
                                          threads=threads))
        print("  brdf    threads=%-4s %8.2f ms  %10.3e evals/s (3 wavelengths, all lobes)"
              % (threads or "auto", dt * 1e3, n / dt))


if __name__ == "__main__":
    main()
