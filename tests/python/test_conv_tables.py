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


def test_default_tables_cover_fitted_materials():
    """Materials as people fit them (beta 0.005-0.4, p 0.3-4, c 1.5-4, b 0.5-20 um)
    at uniformly random direction pairs, RGB wavelengths: no lookup of the default
    tables clamps (with conv limited to c <= 3.02, as before, most of these clamped
    in conv; with renorm's sin_theta limited to 0.99, grazing pairs did)."""
    path = os.path.join(ROOT, "tables", "ctd-default.ctd")
    tabs = ctd.load(path)
    rng = np.random.default_rng(18)

    def dirs(n):
        z = rng.uniform(0.0, 1.0, n)
        ph = rng.uniform(0.0, 2 * np.pi, n)
        r = np.sqrt(1 - z * z)
        return np.stack([r * np.cos(ph), r * np.sin(ph), z], -1)
    high_c = 0
    for _ in range(40):
        m = dict(beta=float(np.exp(rng.uniform(np.log(0.005), np.log(0.4)))),
                 p=float(rng.uniform(0.3, 4.0)), sigma_s=float(rng.uniform(0.01, 0.3)),
                 b=float(np.exp(rng.uniform(np.log(0.5), np.log(20.0)))),
                 c=float(rng.uniform(1.5, 4.0)), eta=0.2, k=3.0)
        high_c += m["c"] > 3.02
        _, cl = ctd.brdf(tabs, ctd.Material(**m), dirs(2000), dirs(2000), [0.645, 0.526, 0.444],
                         return_clamped=True)
        assert not np.any(cl), (m, np.unique(cl))
    assert high_c >= 10  # the draw does reach past HP17's c range
