#!/usr/bin/python3
"""Compare HP17's conv recipe with the exact convolution over the HP17 grid.

    CTD_LIB=build/libctd.so /usr/bin/python3 bench/conv_report.py [--reuse]

Generates table conv on range hp17 twice through libctd (ctypes):
--method hp17 (PHYSICS.md 4.1, reproduces the shipped table) and
--method exact (converged convolution, same fit), then writes
docs/conv-report.md (tables) and docs/conv-report.png (figure).
--reuse takes the values from build/conv_report.npz when present.
"""
import ctypes
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LIB = os.environ.get("CTD_LIB", os.path.join(ROOT, "build", "libctd.so"))
CACHE = os.path.join(ROOT, "build", "conv_report.npz")
U = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.75,
     0.8, 0.85, 0.9, 0.95, 1.0, 2, 3, 4, 5, 6, 7, 8, 9, 10, 15, 20, 25, 30, 35, 40, 45, 50,
     60, 70, 80, 90, 100]
P = [(k + 1) / 5 for k in range(25)]
BREL = [(2 * k + 1) / 20 for k in range(10)]
C = [(102 + 20 * k) / 100 for k in range(11)]


class GenOpts(ctypes.Structure):
    _fields_ = [("size", ctypes.c_size_t), ("range", ctypes.c_char_p),
                ("method", ctypes.c_char_p), ("dtype", ctypes.c_int),
                ("threads", ctypes.c_int), ("tol", ctypes.c_double),
                ("n_overrides", ctypes.c_size_t), ("overrides", ctypes.c_void_p),
                ("command", ctypes.c_char_p), ("progress", ctypes.c_void_p),
                ("progress_user", ctypes.c_void_p)]


def generate(lib, method):
    o = GenOpts()
    lib.ctd_gen_opts_init(ctypes.byref(o))
    o.range = b"hp17"
    o.method = method.encode()
    o.dtype = 2
    t = ctypes.c_void_p()
    t0 = time.time()
    rc = lib.ctd_generate(b"conv", ctypes.byref(o), ctypes.byref(t))
    if rc != 0:
        raise SystemExit("ctd_generate(%s) failed: %d" % (method, rc))
    dt = time.time() - t0
    n = lib.ctd_table_value_count(t)
    ptr = lib.ctd_table_values_const(t)
    vals = np.ctypeslib.as_array(ctypes.cast(ptr, ctypes.POINTER(ctypes.c_double)), (n,)).copy()
    meta = lib.ctd_table_meta_get(t, b"zonal_degrees")
    lib.ctd_table_free(t)
    return vals.reshape(25, 10, 11, 43, 3), dt, (meta or b"").decode()


def main():
    reuse = "--reuse" in sys.argv
    if reuse and os.path.exists(CACHE):
        z = np.load(CACHE)
        hp, ex, t_hp, t_ex, deg = z["hp"], z["ex"], float(z["t_hp"]), float(z["t_ex"]), str(z["deg"])
    else:
        lib = ctypes.CDLL(LIB)
        lib.ctd_table_values_const.restype = ctypes.c_void_p
        lib.ctd_table_values_const.argtypes = [ctypes.c_void_p]
        lib.ctd_table_value_count.restype = ctypes.c_size_t
        lib.ctd_table_value_count.argtypes = [ctypes.c_void_p]
        lib.ctd_table_meta_get.restype = ctypes.c_char_p
        lib.ctd_table_meta_get.argtypes = [ctypes.c_void_p, ctypes.c_char_p]
        lib.ctd_table_free.argtypes = [ctypes.c_void_p]
        hp, t_hp, _ = generate(lib, "hp17")
        ex, t_ex, deg = generate(lib, "exact")
        os.makedirs(os.path.dirname(CACHE), exist_ok=True)
        np.savez(CACHE, hp=hp, ex=ex, t_hp=t_hp, t_ex=t_ex, deg=deg)

    up_h, up_e = hp[..., 1], ex[..., 1]
    sc_h, sc_e = hp[..., 0], ex[..., 0]
    res_h, res_e = hp[..., 2], ex[..., 2]
    pos = np.array(U) > 0  # the u = 0 row is uprime = 0 by HP17's rule
    rel_up = np.abs(up_h - up_e) / np.maximum(np.abs(up_e), 1e-300)
    rel_sc = np.abs(sc_h - sc_e) / np.abs(sc_e)

    groups = [("0.05-1", (np.array(U) > 0) & (np.array(U) <= 1)),
              ("2-10", (np.array(U) >= 2) & (np.array(U) <= 10)),
              ("15-50", (np.array(U) >= 15) & (np.array(U) <= 50)),
              ("60-100", np.array(U) >= 60)]
    L = []
    L.append("# conv: HP17's recipe vs the exact convolution on the HP17 grid\n")
    L.append("Made by `CTD_LIB=build/libctd.so /usr/bin/python3 bench/conv_report.py` "
             "(numbers and docs/conv-report.png below come from that run).\n")
    L.append("Both tables are `--range hp17` (25 p x 10 beta_rel x 11 c x 43 u = 118,250 cells) "
             "and are fitted identically (PHYSICS.md 4.1 fit, 1000 samples sh = 1 - q/1000); "
             "they differ only in C: `hp17` = degrees 0..99 with the 600000-step left Riemann "
             "projections, `exact` = converged zonal coefficients (%s).\n" % deg)
    L.append("Generation on this run: hp17 %.0f s, exact %.0f s wall (shared, loaded machine; "
             "see bench/bench_conv.c for the benchmark).\n" % (t_hp, t_ex))
    L.append("## Relative difference |hp17 - exact| / exact, by u range (u > 0)\n")
    L.append("| u | cells | uprime median | uprime 90% | uprime max | scale median | scale max | "
             "cells uprime off > 1% |")
    L.append("|---|---|---|---|---|---|---|---|")
    for name, m in groups:
        a = rel_up[..., m].ravel()
        b = rel_sc[..., m].ravel()
        L.append("| %s | %d | %.2e | %.2e | %.2e | %.2e | %.2e | %d |" % (
            name, a.size, np.median(a), np.quantile(a, 0.9), a.max(), np.median(b), b.max(),
            int((a > 0.01).sum())))
    a = rel_up[..., pos].ravel()
    b = rel_sc[..., pos].ravel()
    L.append("| all u > 0 | %d | %.2e | %.2e | %.2e | %.2e | %.2e | %d |\n" % (
        a.size, np.median(a), np.quantile(a, 0.9), a.max(), np.median(b), b.max(),
        int((a > 0.01).sum())))
    L.append("## By beta_rel (u > 0): median / max relative uprime difference\n")
    L.append("| beta_rel | " + " | ".join("%.2f" % x for x in BREL) + " |")
    L.append("|---|" + "---|" * 10)
    L.append("| median | " + " | ".join("%.1e" % np.median(rel_up[:, i][..., pos]) for i in range(10)) + " |")
    L.append("| max | " + " | ".join("%.1e" % rel_up[:, i][..., pos].max() for i in range(10)) + " |\n")
    L.append("## u = 0 row\n")
    L.append("HP17 stores uprime = 0 and the mean of the samples there; the exact method "
             "fits this row like any other: median exact uprime at u = 0 is %.3g, median "
             "scale ratio hp17/exact %.3g.\n" % (np.median(up_e[..., 0]),
                                                np.median(sc_h[..., 0] / sc_e[..., 0])))
    L.append("## Fit residual (resid channel, max |fit - C| / max C)\n")
    L.append("exact: median %.3f, 90%% %.3f, max %.3f; hp17: median %.3f, max %.3f.\n" % (
        np.median(res_e[..., pos]), np.quantile(res_e[..., pos], 0.9), res_e[..., pos].max(),
        np.median(res_h[..., pos]), res_h[..., pos].max()))
    L.append("## Worst cells (relative uprime difference)\n")
    L.append("| p | beta_rel | beta | c | u | uprime hp17 | uprime exact | scale hp17 | scale exact |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    idx = np.argsort(np.where(pos[None, None, None, :], rel_up, -1).ravel())[::-1][:12]
    bmax = dict(zip([round(p, 2) for p in P], [0.015, 0.261, 0.448, 0.461, 0.348, 0.211, 0.153,
                                              0.127, 0.113, 0.104, 0.098, 0.093, 0.090, 0.087,
                                              0.085, 0.083, 0.078, 0.074, 0.071, 0.068, 0.066,
                                              0.064, 0.062, 0.060, 0.058]))
    for k in idx:
        i, j, c, u = np.unravel_index(k, rel_up.shape)
        L.append("| %.1f | %.2f | %.5f | %.2f | %g | %.4g | %.4g | %.4g | %.4g |" % (
            P[i], BREL[j], BREL[j] * bmax[round(P[i], 2)], C[c], U[u], up_h[i, j, c, u],
            up_e[i, j, c, u], sc_h[i, j, c, u], sc_e[i, j, c, u]))
    i, j, c, u = 24, 0, 10, 42
    L.append("\nThe cell of PHYSICS.md 4.1, p = 5, beta = 0.0029, c = 3.02, u = 100: hp17 uprime "
             "%.4g (the shipped table holds ~18), exact uprime %.4g; scale %.4g vs %.4g.\n" % (
                 up_h[i, j, c, u], up_e[i, j, c, u], sc_h[i, j, c, u], sc_e[i, j, c, u]))
    L.append("An earlier figure of ~98 for the exact fit at this cell came from a 200-sample "
             "fit.  With the definitions of PHYSICS.md 4 the exact C is broader than S alone (D's flat-topped "
             "lobe of radius ~beta = 0.0029 is comparable to S's half-width 1/(2u) = 0.005), and "
             "the least-squares optimum over the 1000 samples is uprime = 84.72: C is checked "
             "against scipy nested quadrature (1e-8) and against the direct quadrature (1e-9), "
             "and the fit against a dense brute-force scan (tests/test_conv.c test_fit_vs_scan, "
             "tests/python/test_conv_reference.py).\n")
    L.append("![hp17 vs exact](conv-report.png)\n")
    L.append("Left: uprime of the two methods, every cell with u > 0, coloured by u. "
             "Right: median over beta_rel and c of the relative uprime difference, per (p, u).\n")
    with open(os.path.join(ROOT, "docs", "conv-report.md"), "w") as f:
        f.write("\n".join(L) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(12, 5))
    uu = np.broadcast_to(np.array(U), up_e.shape)
    m = uu > 0
    sc = ax[0].scatter(up_e[m], up_h[m], c=np.log10(uu[m]), s=2, cmap="viridis")
    lim = [1e-3, 200]
    ax[0].plot(lim, lim, "k--", lw=0.8)
    ax[0].set_xscale("log")
    ax[0].set_yscale("log")
    ax[0].set_xlim(lim)
    ax[0].set_ylim(lim)
    ax[0].set_xlabel("uprime, exact convolution")
    ax[0].set_ylabel("uprime, HP17 recipe")
    fig.colorbar(sc, ax=ax[0], label="log10 u")
    med = np.median(rel_up, axis=(1, 2))[:, pos]
    im = ax[1].imshow(np.log10(np.maximum(med, 1e-8)), aspect="auto", origin="lower",
                      cmap="magma", extent=[-0.5, pos.sum() - 0.5, 0.1, 5.1])
    ticks = [k for k, x in enumerate([x for x in U if x > 0]) if x in (0.05, 0.5, 1, 5, 10, 30, 60, 100)]
    ax[1].set_xticks(ticks)
    ax[1].set_xticklabels(["%g" % [x for x in U if x > 0][k] for k in ticks])
    ax[1].set_xlabel("u (HP17 nodes)")
    ax[1].set_ylabel("p")
    fig.colorbar(im, ax=ax[1], label="log10 median |d uprime| / uprime")
    fig.tight_layout()
    fig.savefig(os.path.join(ROOT, "docs", "conv-report.png"), dpi=110)


if __name__ == "__main__":
    main()
