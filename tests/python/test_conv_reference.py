"""Independent check of ctd_conv_direct (src/physics/conv.c) with scipy.

C(theta_h) = int S(h.m) Dn(m) d omega_m (PHYSICS.md 4) is integrated here by
nested scipy.integrate.quad in spherical coordinates about n, written from
the definitions alone, and compared with the C library through ctypes.
"""
import ctypes
import math
import os

import numpy as np
import pytest
from scipy import integrate

LIB = os.environ.get("CTD_LIB", os.path.join(os.path.dirname(__file__), "..", "..", "build", "libctd.so"))


@pytest.fixture(scope="module")
def lib():
    if not os.path.exists(LIB):
        pytest.skip("libctd.so not built")
    lib = ctypes.CDLL(LIB)
    lib.ctd_conv_direct.argtypes = [ctypes.c_double] * 5 + [ctypes.POINTER(ctypes.c_double)]
    lib.ctd_conv_direct.restype = ctypes.c_int
    return lib


def S(x, c, u):
    if x <= 0:
        return 0.0
    return (1 + 4 * u * u * (1 - x * x)) ** (-(c + 1) / 2) * x * x


def Dn(t, p, b):
    tt = math.tan(t)
    return math.exp(-((tt * tt / (b * b)) ** p)) / math.cos(t) ** 4


def conv_scipy(th, p, b, c, u):
    def inner(t):
        A, B = math.cos(th) * math.cos(t), math.sin(th) * math.sin(t)
        if B == 0.0:
            return 2 * math.pi * S(A, c, u)
        top = math.pi if A >= B else math.acos(-A / B)
        w = math.sqrt((0.25 / max(u, 1e-9) ** 2 + (t - th) ** 2) / B) if u > 0 else top
        pts = [q for q in (w / 4, w, 4 * w) if q < top]
        v, _ = integrate.quad(lambda ph: S(A + B * math.cos(ph), c, u), 0, top,
                              points=pts or None, limit=400, epsabs=0, epsrel=1e-12)
        return 2 * v

    hi = min(math.pi / 2 - 1e-12, th + 40 * b + (20.0 / u if u > 0 else 1.0))
    pts = sorted({q for q in (b / 4, b / 2, b, 2 * b, th, th - 0.5 / max(u, 1e-9),
                              th + 0.5 / max(u, 1e-9)) if 0 < q < hi})
    v, _ = integrate.quad(lambda t: math.sin(t) * Dn(t, p, b) * inner(t), 0, hi,
                          points=pts, limit=2000, epsabs=0, epsrel=1e-11)
    return v


CASES = [
    (0.003, 5.0, 0.0029, 3.02, 100.0),  # both lobes narrow: the hard corner
    (0.0, 1.0, 0.003, 2.0, 100.0),
    (0.3, 2.0, 0.2, 1.5, 1.0),
    (0.8, 0.5, 0.3, 2.5, 0.0),           # heavy-tailed D, cusp at the pole
    (1.2, 1.3, 0.1, 1.1, 4.0),
]


@pytest.mark.parametrize("th,p,b,c,u", CASES)
def test_direct_matches_scipy(lib, th, p, b, c, u):
    out = ctypes.c_double()
    assert lib.ctd_conv_direct(th, p, b, c, u, ctypes.byref(out)) == 0
    want = conv_scipy(th, p, b, c, u)
    assert out.value == pytest.approx(want, rel=1e-8)
