"""Independent check of ctd_g1_lambda / ctd_g1_direct (src/physics/g1.c).

The library integrates the polar form of PHYSICS.md 2 in l = ln(r^2p / mu^2p)
by tanh-sinh.  This test uses a different formula, obtained by integrating
that form by parts:  with F(r) = int_r^inf exp(-s^2p) s ds = Gamma(1/p, r^2p)/(2p)
and r = mu cosh(v),

    Lambda(t, p) = (N(p)/p) int_0^inf Gamma(1/p, (mu cosh v)^(2p)) sinh(v)^2 / cosh(v) dv,

evaluated with mpmath (upper incomplete gamma, tanh-sinh with breakpoints)
at points drawn afresh from a seeded generator, i.e. not the points the
library's quadrature settings were chosen on.  scipy checks p = 1 against the
closed form.  Runs in a few seconds.
"""
import ctypes
import os
import random

import mpmath as mp
import pytest

LIB = ctypes.CDLL(os.environ["CTD_LIB"])
for name in ("ctd_g1_lambda", "ctd_g1_direct"):
    f = getattr(LIB, name)
    f.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.POINTER(ctypes.c_double)]
    f.restype = ctypes.c_int


def call(name, t, p):
    out = ctypes.c_double(-1.0)
    rc = getattr(LIB, name)(t, p, ctypes.byref(out))
    return rc, out.value


def lambda_mpmath(t, p):
    with mp.workdps(20):
        t = mp.mpf(t)
        p = mp.mpf(p)
        mu = 1 / t
        w0 = mu ** (2 * p)
        # scaled by exp(w0) so that mpmath's absolute error test is meaningful
        ew = mp.exp(w0)
        f = lambda v: ew * mp.gammainc(1 / p, (mu * mp.cosh(v)) ** (2 * p)) * mp.sinh(v) ** 2 / mp.cosh(v)
        vmax = mp.acosh(max(mp.mpf(2), (200 / p + 200) ** (1 / (2 * p)) / mu)) + 2
        vw = 1 / mp.sqrt(2 * p * w0 + 1)
        near = [vw * x for x in (0.15, 1, 4, 16) if vw * x < vmax]
        far = [vmax * x for x in (0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0)]
        pts = sorted(set([mp.mpf(0)] + near + [x for x in far if x > near[-1]]))
        k = 1 / (mp.pi * mp.gamma(1 + 1 / p))
        return k / p * mp.quad(f, pts) / ew


def points():
    # p < 0.08 makes mpmath's incomplete gamma slow (seconds per point);
    # p down to 0.05 is covered by tests/test_g1.c against the polar form.
    rng = random.Random(20260613)
    out = []
    for _ in range(9):
        p = 0.08 * (5 / 0.08) ** rng.random()  # p in [0.08, 5], log-uniform
        t = 10 ** rng.uniform(-0.3, 5.0)       # t in [0.5, 1e5]
        out.append((t, p))
    return out


@pytest.mark.parametrize("t,p", points())
def test_lambda_against_mpmath(t, p):
    ref = lambda_mpmath(t, p)
    rc, got = call("ctd_g1_lambda", t, p)
    assert rc == 0
    assert abs(got - float(ref)) <= 1e-12 * float(ref)
    rc, g = call("ctd_g1_direct", t, p)
    assert rc == 0
    assert abs(g - float(1 / (1 + ref))) <= 1e-12 * float(1 / (1 + ref))


def test_beckmann_scipy():
    scipy_special = pytest.importorskip("scipy.special")
    import numpy as np
    rng = np.random.default_rng(5)
    for t in 10 ** rng.uniform(-0.4, 6, 20):
        nu = 1 / t
        ref = np.exp(-nu * nu) / (2 * nu * np.sqrt(np.pi)) - 0.5 * scipy_special.erfc(nu)
        rc, got = call("ctd_g1_lambda", float(t), 1.0)
        assert rc == 0
        assert abs(got - ref) <= 1e-12 * ref + 1e-17


def test_bad_input_never_nan():
    for t, p in ((float("nan"), 1.0), (-1.0, 1.0), (1.0, 0.0), (1.0, float("nan")),
                 (1.0, -3.0), (1.0, 0.01), (1.0, 9.0), (float("inf"), 1.0)):
        rc, v = call("ctd_g1_lambda", t, p)
        assert rc < 0 and v == 0.0
    rc, v = call("ctd_g1_direct", float("inf"), 2.0)
    assert rc == 0 and v == 0.0
