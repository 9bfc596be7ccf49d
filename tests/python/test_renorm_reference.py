"""Independent checks of ctd_sigma_rel2 (table renorm, PHYSICS.md section 3).

1. The disc definition integrated in two dimensions by scipy, in polar
   coordinates about the disc's centre (rho, alpha), a rectangle:
       T = B^2 (c-1)/(2 pi) * 2 int_0^pi int_0^1
           rho (1 + B^2 (s^2 + rho^2 + 2 s rho cos alpha))^(-(c+1)/2) drho dalpha
   at points the C code was never tuned on.
2. The hard corner s -> 1 with large B, where 2-D quadrature is hopeless,
   through the stereographic closed form at c = 3 (T = sin^2(alpha/2),
   alpha = atan(B(1+s)) + atan(B(1-s))) in 40-digit mpmath, and through
   mpmath's tanh-sinh on the 1-D ray form split at log-spaced breakpoints
   around the kink for other c.
"""
import ctypes
import math
import os

import mpmath as mp
import pytest
from scipy import integrate

LIB = ctypes.CDLL(os.environ.get("CTD_LIB", "build/libctd.so"))
LIB.ctd_sigma_rel2.argtypes = [ctypes.c_double] * 4 + [ctypes.POINTER(ctypes.c_double)]
LIB.ctd_sigma_rel2.restype = ctypes.c_int


def sigma_rel2(s, b, c, tol=0.0):
    out = ctypes.c_double(-1.0)
    rc = LIB.ctd_sigma_rel2(s, b, c, tol, ctypes.byref(out))
    assert rc == 0, rc
    return out.value


def disc_2d(s, b, c):
    def g(rho, alpha):
        return rho * (1.0 + b * b * (s * s + rho * rho + 2.0 * s * rho * math.cos(alpha))) ** (
            -(c + 1.0) / 2.0)
    # The integrand peaks at the origin of the frequency plane, (rho, alpha) = (s, pi).
    pts = [s] if 0.0 < s < 1.0 else None
    def inner(alpha):
        return integrate.quad(g, 0.0, 1.0, args=(alpha,), points=pts, epsabs=0.0,
                              epsrel=1e-13, limit=200)[0]
    val = integrate.quad(inner, 0.0, math.pi, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return b * b * (c - 1.0) / (2.0 * math.pi) * 2.0 * val


POINTS_2D = [
    (0.05, 0.8, 1.37), (0.23, 3.1, 2.9), (0.38, 0.021, 44.0), (0.47, 12.5, 1.013),
    (0.61, 0.37, 6.6), (0.74, 7.7, 1.8), (0.86, 1.6, 120.0), (0.93, 22.0, 1.25),
    (0.97, 0.55, 3.3), (0.12, 140.0, 1.6),
]


@pytest.mark.parametrize("s,b,c", POINTS_2D)
def test_disc_2d(s, b, c):
    want = disc_2d(s, b, c)
    got = sigma_rel2(s, b, c)
    assert abs(got - want) <= 1e-9 * want, (got, want)


def cap_c3(s, b):
    mp.mp.dps = 40
    s, b = mp.mpf(s), mp.mpf(b)
    a = mp.atan(b * (1 + s)) + mp.atan(b * (1 - s))
    return mp.sin(a / 2) ** 2


@pytest.mark.parametrize("one_minus_s,b", [
    (0.0, 7000.0), (1e-16, 3000.0), (3e-13, 9000.0), (2e-9, 640.0), (7e-7, 1900.0),
    (4e-5, 80.0), (1e-3, 9999.0), (0.02, 0.013)])
def test_corner_c3(one_minus_s, b):
    s = 1.0 - one_minus_s
    want = cap_c3(s, b)
    got = sigma_rel2(s, b, 3.0)
    assert abs(got - want) <= 1e-12 * want, (got, want)


def ray_mp(s, b, c):
    """(1/pi) int over xi = pi/2 - phi in [-pi/2, pi/2] of f(R), tanh-sinh."""
    mp.mp.dps = 20
    s, b, c = mp.mpf(s), mp.mpf(b), mp.mpf(c)
    k = (c - 1) / 2
    d2 = (1 - s) * (1 + s)

    def f(xi):
        q = s * mp.sin(xi)
        sq = mp.sqrt(d2 + q * q)
        r = q + sq if q >= 0 else d2 / (sq - q)
        return -mp.expm1(-k * mp.log1p((b * r) ** 2))

    a = mp.acosh(1 / s) if s < 1 else mp.asinh(1 / (2 * b))
    pts = {mp.mpf(0), mp.pi / 2, -mp.pi / 2}
    for j in range(-30, 12):
        x = a * mp.mpf(10) ** (mp.mpf(j) / 3)
        if x < mp.pi / 2:
            pts.update((x, -x))
    return mp.quad(f, sorted(pts)) / mp.pi


@pytest.mark.parametrize("s,b,c", [
    (1.0 - 3e-11, 4100.0, 1.07), (1.0 - 5e-7, 260.0, 77.0), (1.0, 2.7, 170.0)])
def test_corner_mpmath(s, b, c):
    want = ray_mp(s, b, c)
    got = sigma_rel2(s, b, c)
    assert abs(got - float(want)) <= 1e-12 * float(want), (got, want)


def test_tolerance_1e6():
    for s, b, c in POINTS_2D[:5]:
        want = sigma_rel2(s, b, c, 1e-15)
        assert abs(sigma_rel2(s, b, c, 1e-6) - want) <= 1e-6 * want
