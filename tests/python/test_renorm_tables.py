"""The compact renorm table as a file, checked without libctd's lookup.

ctdgen writes the compact preset (f32, cubic, format 1.1); the spec-only
reader tests/tools/ctdread.py decodes it and interpolates it by
spec/ctd-format.md section 7; the reference is scipy's adaptive quadrature
of the 1-D ray form of PHYSICS.md section 3,
    T = (1/pi) int_{-pi/2}^{pi/2} f(R(xi)) dxi,  f(R) = 1 - (1 + B^2 R^2)^(-(c-1)/2),
with R(xi) = s sin(xi) + sqrt(1 - s^2 cos^2 xi) (xi = pi/2 - phi), split at
log-spaced breakpoints around the kink at xi = 0 that forms as s -> 1.
Neither the lookup nor the quadrature is libctd's, so the test measures the
file's interpolation error at random points (not the generator's cell
centres) against issue 4's target of 1e-5, with the corners of the range and
the grazing corner s -> 1 sampled densely.
"""
import math
import os
import random
import subprocess
import sys
import warnings

import pytest
from scipy import integrate

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tools"))
import ctdread as cr  # noqa: E402

CTDGEN = os.environ.get("CTDGEN", "build/ctdgen")


def ray_quad(s, b, c):
    k = 0.5 * (c - 1.0)
    d2 = (1.0 - s) * (1.0 + s)

    def f(xi):
        q = s * math.sin(xi)
        sq = math.sqrt(d2 + q * q)
        r = q + sq if q >= 0.0 else d2 / (sq - q)   # no cancellation on the near side
        return -math.expm1(-k * math.log1p((b * r) ** 2))

    # Width of the kink: a = acosh(1/s) (the square root's branch point), or
    # at s = 1 f's own scale asinh(1/(2B)).  Breakpoints also at absolute
    # scales 1e-10 .. 1: for large B and c the transition of f lies at
    # B R ~ 1/sqrt(k), far beyond a when s -> 1, and one interval over it
    # loses 1e-5 (tests/python/test_routes.py checks the corner with mpmath).
    a = math.acosh(1.0 / s) if 0.0 < s < 1.0 else (math.asinh(0.5 / b) if s == 1.0 else 1.0)
    pts = {a * 10.0 ** (j / 3.0) for j in range(-27, 4)} | {10.0 ** (j / 4.0) for j in range(-40, 1)}
    pts = sorted(x for x in pts if x < 0.5 * math.pi)
    pts = [-x for x in reversed(pts)] + [0.0] + pts
    edges = [-0.5 * math.pi] + pts + [0.5 * math.pi]
    total = 0.0
    with warnings.catch_warnings():
        # QUADPACK flags roundoff on a few sub-intervals right at the kink
        # (s = 1 - 7e-9): the sum still agrees with mpmath to 1e-15 there,
        # and test_reference_quadrature checks the corner.
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        for lo, hi in zip(edges[:-1], edges[1:]):
            total += integrate.quad(f, lo, hi, epsabs=1e-12, epsrel=1e-10, limit=200)[0]
    return total / math.pi


@pytest.fixture(scope="module")
def compact(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("renorm") / "compact.ctd")
    subprocess.run([CTDGEN, "--table", "renorm", "--range", "compact", "--dtype", "f32",
                    "-o", path], check=True, capture_output=True)
    with open(path, "rb") as fh:
        data = fh.read()
    return data, cr.decode(data).tables[0]


def test_compact_file_shape(compact):
    data, t = compact
    # Format 1.1 (cubic axes) declared in the header; every axis cubic.
    assert int.from_bytes(data[10:12], "little") == 1
    assert all(a.cubic for a in t.axes)
    # 1/50 of HP17's 8.9 MB header: at most 178,000 bytes of payload.
    assert len(t.values) * 4 <= 178000
    assert [a.nodes[0] for a in t.axes] == [0.0, 0.05, 1.01]
    assert t.axes[0].nodes[-1] == 1.0
    recorded = float(dict((k.decode() if isinstance(k, bytes) else k,
                           v.decode() if isinstance(v, bytes) else v)
                          for k, v in t.meta)["error.max_abs.sigma_rel2"])
    assert 0.0 < recorded <= 1e-5


def test_compact_between_nodes(compact):
    _, t = compact
    rng = random.Random(20261213)
    worst = (0.0, None)
    for i in range(160):
        u = rng.random()
        if i % 8 == 0:
            s = 1.0
        elif u < 0.5:
            s = 1.0 - 10.0 ** rng.uniform(-9.0, -1.0)
        else:
            s = rng.random()
        b = (0.05, 300.0)[i % 2] if i % 6 == 0 else 0.05 * 6000.0 ** rng.random()
        c = (1.01, 3.1)[i % 2] if i % 5 == 0 else rng.uniform(1.01, 3.1)
        got, flags = cr.evaluate(t, [s, b, c])
        assert flags == 0
        err = abs(got[0] - ray_quad(s, b, c))
        if err > worst[0]:
            worst = (err, (s, b, c))
    print("compact f32 via ctdread: worst %.3e at %s" % worst)
    assert worst[0] <= 1e-5, worst


def test_reference_quadrature():
    # The quadrature itself against PHYSICS.md's reference values and the
    # c = 3 cap form at the corner, so that a pass above means something.
    for (s, b, c), want in [((0.5, 10.0, 1.5), 0.655314542343), ((0.9, 100.0, 3.0), 0.997249856143),
                            ((0.99, 1000.0, 1.01), 0.0480805259344)]:
        assert abs(ray_quad(s, b, c) - want) <= 1e-11
    for s, b in [(1.0 - 1e-7, 250.0), (1.0, 40.0)]:
        a = math.atan(b * (1.0 + s)) + math.atan(b * (1.0 - s))
        assert abs(ray_quad(s, b, 3.0) - math.sin(0.5 * a) ** 2) <= 1e-10
