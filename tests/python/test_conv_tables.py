"""The conv tables in tables/: their lobe certificate (metadata error.lobe_rel.*,
docs/conv.md) against this file's own check at points it draws itself: the
lobe of the table, L = scale (1 + 4 uprime^2 sin^2 theta_h)^(-(c+1)/2), against
the lobe of ctd.conv_fit(method of the table) at the same parameters, by a
scan over theta_h where the fit's lobe is above 1e-3 of its peak."""
import os

import numpy as np
import pytest

import ctd

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FILES = ["ctd-default.ctd", "ctd-compact.ctd"]


def lobe_err(c, s0, u0, s1, u1):
    sh2 = np.linspace(0.0, 1.0, 200001)
    a = (c + 1) / 2
    l0 = s0 * (1 + 4 * u0 * u0 * sh2) ** -a
    l1 = s1 * (1 + 4 * u1 * u1 * sh2) ** -a
    m = l0 >= 1e-3 * s0
    return np.abs(l1[m] / l0[m] - 1).max()


def warp(name, x, inverse=False):
    f = {"p": (lambda v: -1 / v, lambda w: -1 / w),
         "beta": (np.log, np.exp),
         "c": (lambda v: np.log(v - 0.9), lambda w: 0.9 + np.exp(w)),
         "u": (lambda v: np.log(v + 0.5), lambda w: np.exp(w) - 0.5)}[name]
    return f[1](x) if inverse else f[0](x)


@pytest.mark.parametrize("name", FILES)
def test_certificate(name):
    path = os.path.join(ROOT, "tables", name)
    if not os.path.exists(path):
        pytest.skip("%s not generated" % name)
    t = ctd.load(path)["conv"]
    meta = t.meta
    method = meta["method"]
    assert method == "energy"
    assert int(meta["error.points"]) >= 2000
    emax, emed = float(meta["error.lobe_rel.max"]), float(meta["error.lobe_rel.median"])
    assert 0 < emed <= float(meta["error.lobe_rel.p99"]) <= emax
    info = {a["name"]: a for a in t.axis_info}
    rng = np.random.default_rng(2026)
    errs = []
    for _ in range(24):
        x = {}
        for n in ("p", "beta", "c", "u"):
            lo, hi = info[n]["clamp"]
            x[n] = float(warp(n, rng.uniform(warp(n, lo), warp(n, hi)), inverse=True))
        got = np.ravel(t.eval(**x))
        s, up, _ = (float(v) for v in ctd.conv_fit(x["p"], x["beta"], x["c"], x["u"], method=method))
        errs.append(lobe_err(x["c"], s, up, got[0], got[1]))
    errs = np.array(errs)
    # the certificate is a sample statistic: 24 other points must not be far off it
    assert errs.max() <= 2 * emax, (errs.max(), emax)
    assert np.median(errs) <= 4 * emed, (np.median(errs), emed)
