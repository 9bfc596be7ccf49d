"""Baseline for the generation benchmarks: scipy.integrate.quad on a sample of
cells of each table, computed from the definitions in PHYSICS.md (not from
ctd's code), timed, and extrapolated to the full HP17 grids.

- g1:     Lambda(t, p) by the 1-D polar form of PHYSICS.md 2,
          Lambda = (2k/mu) int_mu^inf exp(-r^(2p)) r (sqrt(r^2 - mu^2) - mu acos(mu/r)) dr,
          k = N(p), mu = 1/t, on cells of HP17's 100 x 1000 layout.
- renorm: T = (1/pi) int_0^pi [1 - (1 + B^2 R(phi)^2)^(-(c-1)/2)] dphi (PHYSICS.md 3), on
          cells of HP17's 100^3 nodes.
- conv:   C(theta_h) = int S(h.m) Dn(m) d omega (PHYSICS.md 4) by nested quad over the
          polar angle and azimuth of m (azimuth folded to [0, pi]), at a few theta_h of
          cells of HP17's 25 x 10 x 11 x 43 grid.  A fit needs C at many theta_h; the
          extrapolation counts NTH_FIT = 64 samples per cell (HP17 used 1000).

Each value is also computed by ctd's direct evaluator (through ctypes on
$CTD_LIB), and the largest relative difference is printed, so the baseline
is also an independent check.  Output lines beginning "baseline " are parsed
by bench/plot.py:
  baseline table cells_sampled s_per_value grid_values extrapolated_s max_rel_diff_vs_ctd
Run: /usr/bin/python3 bench/baseline_scipy.py  (CTD_BENCH_QUICK=1: smaller samples)
"""

import ctypes
import math
import os
import sys
import time
import warnings

import numpy as np
from scipy import integrate, special

QUICK = os.environ.get("CTD_BENCH_QUICK") == "1"
NTH_FIT = 64
rng = np.random.default_rng(20171)

lib = None
if os.environ.get("CTD_LIB") and os.path.exists(os.environ["CTD_LIB"]):
    lib = ctypes.CDLL(os.environ["CTD_LIB"])
    D = ctypes.c_double
    lib.ctd_g1_lambda.argtypes = [D, D, ctypes.POINTER(D)]
    lib.ctd_sigma_rel2.argtypes = [D, D, D, D, ctypes.POINTER(D)]
    lib.ctd_conv_direct.argtypes = [D, D, D, D, D, ctypes.POINTER(D)]


def ctd_call(name, *args):
    if lib is None:
        return float("nan")
    if name == "ctd_sigma_rel2":
        args = args + (1e-13,)
    out = ctypes.c_double()
    rc = getattr(lib, name)(*args, ctypes.byref(out))
    return out.value if rc == 0 else float("nan")


# ---- g1 ---------------------------------------------------------------------

def lambda_quad(t, p):
    """The 1-D form, in y = ln r (the integrand spans r up to 690^(1/(2p)),
    1e23 at p = 0.06, so plain r loses everything to the tails)."""
    mu = 1.0 / t
    lnk = math.log(p) - math.log(math.pi) - special.gammaln(1.0 / p)

    def f(y):
        r = math.exp(y)
        if r <= mu:
            return 0.0
        # sqrt(r^2 - mu^2) - mu acos(mu/r), without cancellation when r >> mu
        q = mu / r
        g = r * (math.sqrt((1.0 - q) * (1.0 + q)) - q * math.acos(q))
        return math.exp(-r ** (2 * p)) * r * g * r

    ylo = math.log(mu)
    yhi = max(ylo + 1.0, math.log(720.0) / (2 * p))
    pts = [0.0] if ylo < 0.0 < yhi else None
    v, _ = integrate.quad(f, ylo, yhi, points=pts, limit=400, epsabs=0, epsrel=1e-10)
    return 2.0 * math.exp(lnk) / mu * v


def g1_cells(n):
    rows = rng.integers(0, 100, n)
    cols = rng.integers(1, 1000, n)  # column 0 is t = inf
    for r, s in zip(rows, cols):
        p = 5.0 / (100 - r)
        t = 1.0 / math.log(1.0 / (1.0 - s / 1000.0)) ** 20
        yield t, p


# ---- renorm -------------------------------------------------------------------

def renorm_quad(s, B, c):
    a = 0.5 * (c - 1.0)

    def f(ph):
        r = s * math.cos(ph) + math.sqrt(1.0 - (s * math.sin(ph)) ** 2)
        return -math.expm1(-a * math.log1p((B * r) ** 2))

    v, _ = integrate.quad(f, 0.0, math.pi, limit=400, epsabs=0, epsrel=1e-10)
    return v / math.pi


def renorm_cells(n):
    for _ in range(n):
        ks, kb, kc = rng.integers(0, 100, 3)
        yield ks / 100.0, 10.0 * (100 - kb) / (kb + 1), 101.0 / (100 - kc)


# ---- conv ------------------------------------------------------------------------

BETAMAX = [0.058, 0.060, 0.062, 0.064, 0.066, 0.068, 0.071, 0.074, 0.078, 0.083, 0.085, 0.087,
           0.090, 0.093, 0.098, 0.104, 0.113, 0.127, 0.153, 0.211, 0.348, 0.461, 0.448, 0.261,
           0.015]
U = [0.05 * i for i in range(21)] + list(range(2, 11)) + list(range(15, 51, 5)) + \
    list(range(60, 101, 10))


def conv_quad(th, p, beta, c, u):
    ch, sh = math.cos(th), math.sin(th)

    def inner(ph, t):
        x = ch * math.cos(t) + sh * math.sin(t) * math.cos(ph)  # h.m
        if x <= 0.0:
            return 0.0
        s2 = max(0.0, 1.0 - x * x)
        return x * x * (1.0 + 4.0 * u * u * s2) ** (-(c + 1) / 2)

    def outer(t):
        tt = math.tan(t)
        dn = math.exp(-(tt * tt / (beta * beta)) ** p) / math.cos(t) ** 4
        if dn == 0.0:
            return 0.0
        v, _ = integrate.quad(inner, 0.0, math.pi, args=(t,), limit=200, epsabs=0,
                              epsrel=1e-9)
        return 2.0 * v * dn * math.sin(t)

    # D is negligible beyond tan t = beta * 750^(1/(2p))
    tmax = min(math.pi / 2, math.atan(beta * 750.0 ** (0.5 / p)))
    pts = [x for x in (beta, th) if 0 < x < tmax]
    v, _ = integrate.quad(outer, 0.0, tmax, points=pts or None, limit=200, epsabs=0,
                          epsrel=1e-9)
    return v


def conv_cells(n):
    for _ in range(n):
        j = int(rng.integers(0, 25))
        i = int(rng.integers(0, 10))
        k = int(rng.integers(0, 11))
        u = U[int(rng.integers(0, len(U)))]
        p = 5.0 - 0.2 * j
        yield p, BETAMAX[j] * (i + 0.5) / 10.0, 3.02 - 0.2 * k, u


# ---- driver ------------------------------------------------------------------------

def run(name, cells, fn, ctd_name, per_cell, grid, budget):
    times, diffs, n = [], [], 0
    t_start = time.perf_counter()
    for args in cells:
        if time.perf_counter() - t_start > budget:
            break
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            v = fn(*args)
            times.append(time.perf_counter() - t0)
        ref = ctd_call(ctd_name, *args)
        if math.isfinite(ref) and ref != 0.0:
            diffs.append(abs(v - ref) / abs(ref))
        n += 1
    per_value = float(np.mean(times))
    med = float(np.median(times))
    total = per_value * per_cell * grid
    print(f"# {name}: {n} values, mean {per_value * 1e3:.3f} ms, median {med * 1e3:.3f} ms, "
          f"min {min(times) * 1e3:.3f} ms, max {max(times) * 1e3:.3f} ms per value")
    print(f"baseline {name:6s} {n:5d} {per_value:.4e} {grid * per_cell:10d} {total:10.1f} "
          f"{max(diffs) if diffs else float('nan'):.2e}")
    sys.stdout.flush()


def main():
    print("# baseline_scipy: scipy", __import__("scipy").__version__, "numpy", np.__version__,
          "- one core, values from PHYSICS.md definitions; extrapolated = mean s/value x grid")
    print("# baseline table cells s_per_value grid_values extrapolated_s max_rel_diff_vs_ctd")
    budget = 5.0 if QUICK else 30.0
    run("g1", g1_cells(50 if QUICK else 400), lambda t, p: lambda_quad(t, p), "ctd_g1_lambda",
        1, 100 * 1000, budget)
    run("renorm", renorm_cells(50 if QUICK else 400), renorm_quad, "ctd_sigma_rel2",
        1, 100 ** 3, budget)

    def conv_cells_th(n):
        for p, beta, c, u in conv_cells(n):
            th = float(rng.uniform(0.0, 0.5))
            yield th, p, beta, c, u

    run("conv", conv_cells_th(6 if QUICK else 60), conv_quad, "ctd_conv_direct",
        NTH_FIT, 25 * 10 * 11 * 43, 10.0 if QUICK else 60.0)


if __name__ == "__main__":
    main()
