"""Relative lobe error of a conv table by region of its parameters: at N points
uniform in every axis's warped coordinate over its clamp range (seeded), the
lobe of the table against the lobe of ctd.conv_fit (the table's method) at the
same point, max over theta_h where the fit's lobe is above 1e-3 of its peak
(the generator's certificate, docs/conv.md), then median / p90 / max per range
of p, beta, c and u, and inside and outside HP17's roughness bound betamax(p).

    CTD_LIB=build/libctd.so /usr/bin/python3 bench/conv_regions.py tables/ctd-compact.ctd 400
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "bindings", "python"))
import ctd  # noqa: E402

WARP = {"linear": (lambda x, a: x, lambda w, a: w),
        "log": (lambda x, a: np.log(x + a), lambda w, a: np.exp(w) - a),
        "reciprocal": (lambda x, a: -1 / (x + a), lambda w, a: -1 / w - a)}


def lobe_err(c, s0, u0, s1, u1):
    a = (c + 1) / 2
    xm = min(1.0, np.expm1(np.log(1e3) / a) / (4 * u0 * u0)) if u0 > 0 else 1.0
    lr = np.log(s1 / s0)
    return max(abs(np.expm1(lr)), abs(np.expm1(lr - a * (np.log1p(4 * u1 * u1 * xm) - np.log1p(4 * u0 * u0 * xm)))))


def main():
    path, n = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 400
    t = ctd.load(path)["conv"]
    method = t.meta.get("method", "exact")
    info = {a["name"]: a for a in t.axis_info}
    rng = np.random.default_rng(19)
    pts, err = [], []
    for _ in range(n):
        x = {}
        for name in ("p", "beta", "c", "u"):
            a = info[name]
            f, fi = WARP[a["warp"]]
            lo, hi = a["clamp"]
            x[name] = float(np.clip(fi(rng.uniform(f(lo, a["warp_a"]), f(hi, a["warp_a"])), a["warp_a"]), lo, hi))
        got = np.ravel(t.eval(**x))
        s, up, _ = (float(v) for v in ctd.conv_fit(x["p"], x["beta"], x["c"], x["u"], method=method))
        pts.append([x["p"], x["beta"], x["c"], x["u"]])
        err.append(lobe_err(x["c"], s, up, got[0], got[1]))
    pts, err = np.array(pts), np.array(err)
    # HP17's upper roughness bound betamax(p) (docs/betamax.tsv): the range its fits
    # to measured materials came from
    bm = np.loadtxt(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "betamax.tsv"))
    bm = bm[np.argsort(bm[:, 0])]
    rel = pts[:, 1] / np.interp(pts[:, 0], bm[:, 0], bm[:, 1])
    print("%s: %d points, median %.2e, p90 %.2e, max %.2e" % (path, n, np.median(err), np.quantile(err, 0.9), err.max()))
    edges = {"p": [0.2, 0.3, 0.5, 1, 2, 5], "beta": [0.002, 0.01, 0.05, 0.1, 0.5],
             "c": [1.01, 1.5, 3, 7], "u": [0, 0.5, 2, 10, 30, 100]}
    print("| axis | range | points | median | p90 | max |\n|---|---|---|---|---|---|")
    for label, m in (("<= 1", rel <= 1), ("> 1", rel > 1)):
        if m.any():
            print("| beta / betamax(p) | %s | %d | %.2e | %.2e | %.2e |" % (
                label, m.sum(), np.median(err[m]), np.quantile(err[m], 0.9), err[m].max()))
    for d, name in enumerate(("p", "beta", "c", "u")):
        for lo, hi in zip(edges[name][:-1], edges[name][1:]):
            m = (pts[:, d] >= lo) & (pts[:, d] <= hi)
            if m.any():
                print("| %s | %g .. %g | %d | %.2e | %.2e | %.2e |" % (
                    name, lo, hi, m.sum(), np.median(err[m]), np.quantile(err[m], 0.9), err[m].max()))


if __name__ == "__main__":
    main()
