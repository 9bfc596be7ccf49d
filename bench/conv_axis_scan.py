"""Convergence of cubic interpolation of the energy fit along one axis: at 81
points uniform in the axis's warped coordinate (the others fixed at a base
point), ctd.conv_fit(energy); every (80/(n-1))-th point is a node, cubic
Lagrange interpolation (4 nodes, shifted at the ends, spec 7.2) of ln scale and
uprime gives the others, and their relative lobe error (docs/conv.md) is
summarised as max / median per node count n.

    CTD_LIB=build/libctd.so /usr/bin/python3 bench/conv_axis_scan.py beta 0.5 0.02 2 7
    (axis p (in 1/p), beta (ln), c (ln(c - 0.9)) or u (ln(u + 0.5)); base p beta c u)
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "bindings", "python"))
import ctd  # noqa: E402
from conv_regions import lobe_err  # noqa: E402

AXES = {"p": (0, 0, lambda x: -1 / x, lambda w: -1 / w, 0.2, 5.0),
        "beta": (1, 0, np.log, np.exp, 0.002, 0.5),
        "c": (2, 0, lambda x: np.log(x - 0.9), lambda w: 0.9 + np.exp(w), 1.01, 7.0),
        "u": (3, 0, lambda x: np.log(x + 0.5), lambda w: np.exp(w) - 0.5, 0.0, 100.0)}


def cubic(wn, vn, w):
    n, out = len(wn), np.zeros_like(w)
    for k, x in enumerate(w):
        i = min(max(np.searchsorted(wn, x) - 1, 0), n - 2)
        j = min(max(i - 1, 0), n - 4)
        xs, ys = wn[j:j + 4], vn[j:j + 4]
        out[k] = sum(ys[a] * np.prod([(x - xs[b]) / (xs[a] - xs[b]) for b in range(4) if b != a])
                     for a in range(4))
    return out


def main():
    name, base = sys.argv[1], [float(v) for v in sys.argv[2:6]]
    d, _, f, finv, lo, hi = AXES[name]
    M = 81
    wf = np.linspace(f(lo), f(hi), M)
    xf = finv(wf)
    xf[0], xf[-1] = lo, hi
    vals = []
    for x in xf:
        pt = list(base)
        pt[d] = x
        vals.append([float(v) for v in ctd.conv_fit(*pt, method="energy")[:2]])
    vals = np.array(vals)
    cc = xf if d == 2 else np.full(M, base[2])
    out = []
    for n in (6, 9, 11, 17, 21, 41):
        idx = np.arange(0, M, (M - 1) // (n - 1))
        mask = np.ones(M, bool)
        mask[idx] = False
        ls = cubic(wf[idx], np.log(vals[idx, 0]), wf[mask])
        up = cubic(wf[idx], vals[idx, 1], wf[mask])
        e = [lobe_err(c, s0, u0, np.exp(a), b) for c, s0, u0, a, b in
             zip(cc[mask], vals[mask, 0], vals[mask, 1], ls, up)]
        out.append("n=%d max %.2e median %.1e" % (n, max(e), np.median(e)))
    print(name, base, "; ".join(out))


if __name__ == "__main__":
    main()
