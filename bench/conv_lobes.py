"""The diffraction lobe C(theta_h) of table conv drawn three ways for a few cells:
the exact convolution, HP17's fit form fitted by unweighted least squares
(method exact), and the energy-preserving fit of the default tables (method
energy); the candidates that change the lobe's form (a free exponent,
evaluated, not shipped); and table "lobe" of tables/ctd-default.ctd, C
itself tabulated over theta_h (docs/lobe.md).  Prints the table of
docs/conv.md and writes docs/conv-lobes.png.

    CTD_LIB=build/libctd.so /usr/bin/python3 bench/conv_lobes.py [out.png]

C is ctd.conv_direct (the direct quadrature, 1e-8) on a grid of 480 theta_h
(geometric from 1e-5 to 0.3, then uniform); the errors are max |fit/C - 1|
where C >= 1e-3 C(0); the energies are ratios of int C sin theta_h cos theta_h
d theta_h (trapezoid on that grid)."""
import os
import sys

import numpy as np
from scipy.optimize import minimize, minimize_scalar

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "bindings", "python"))
import ctd  # noqa: E402

TABLES = os.path.join(HERE, "..", "tables", "ctd-default.ctd")
CELLS = [  # p, beta, c, u: narrow and wide lobes, small and large u
    (2.0, 0.05, 2.0, 11.1), (5.0, 0.0029, 3.02, 100.0), (0.5, 0.02, 2.0, 7.0),
    (1.5, 0.15, 2.5, 3.0), (1.0, 0.3, 1.5, 1.0), (0.3, 0.1, 3.0, 30.0),
    (0.2, 0.01, 1.5, 50.0), (3.0, 0.4, 6.0, 0.3)]


def exact_C(p, beta, c, u, th):
    return np.array([float(ctd.conv_direct(t, p, beta, c, u)) for t in th])


def grid(n=480):
    a = np.concatenate([np.geomspace(1e-5, 0.3, n // 2), np.linspace(0.3, np.pi / 2, n // 2)[1:]])
    th = np.concatenate([[0.0], a])
    w = np.zeros_like(th)
    d = np.diff(th)
    w[:-1] += d / 2
    w[1:] += d / 2
    return th, w


def free_exponent(C, sh2, lw, mu, energy):
    """scale (1 + a sh^2)^(-e), log least squares (weights lw), scale from the
    energy when energy is set."""
    lC = np.log(np.maximum(C, 1e-300))  # weights are 0 where C is below 1e-3 of its peak

    def obj(z):
        g = -np.exp(z[1]) * np.log1p(np.exp(z[0]) * sh2)
        ls = (np.log((C * mu).sum() / (np.exp(g) * mu).sum()) if energy
              else ((lC - g) * lw).sum() / lw.sum())
        return ((ls + g - lC) ** 2 * lw).sum(), ls, g
    best = min((minimize(lambda z: obj(z)[0], [z0, 0.0], method="Nelder-Mead",
                         options={"xatol": 1e-9, "fatol": 1e-14, "maxiter": 4000})
                for z0 in np.linspace(-4, 12, 9)), key=lambda r: r.fun)
    _, ls, g = obj(best.x)
    return np.exp(ls + g)


def table_lobe(lobe, p, b, c, u, th):
    """C from table "lobe": it holds ln(N(p)/beta^2 C) at (p, beta, c, u, q)."""
    q = ctd.lobe_q(p, b, c, u, th)
    v = lobe.eval(p=p, beta=b, c=c, u=u, q=q)[:, 0]
    return np.exp(v) * b * b / ctd.epd_norm(p)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "docs", "conv-lobes.png")
    th, w = grid()
    lobe = ctd.load(TABLES)["lobe"]
    sh2, mu = np.sin(th) ** 2, np.sin(th) * np.cos(th) * w
    rows, curves = [], []
    for (p, b, c, u) in CELLS:
        C = exact_C(p, b, c, u, th)
        reg = C >= 1e-3 * C[0]
        lw = np.sin(th) * w * reg
        a = (c + 1) / 2
        fits = {}
        for m in ("exact", "energy"):
            s, up, _ = (float(v) for v in ctd.conv_fit(p, b, c, u, method=m))
            fits[m] = s * np.exp(-a * np.log1p(4 * up * up * sh2))
        fits["free exponent"] = free_exponent(C, sh2, lw, mu, False)
        fits["free exponent, energy"] = free_exponent(C, sh2, lw, mu, True)
        fits["table lobe"] = table_lobe(lobe, p, b, c, u, th)
        stats = {k: (np.abs(f[reg] / C[reg] - 1).max(), (f * mu).sum() / (C * mu).sum())
                 for k, f in fits.items()}
        rows.append(((p, b, c, u), stats))
        curves.append(((p, b, c, u), C, fits))
    keys = list(rows[0][1])
    print("| p, beta, c, u | " + " | ".join("%s: max rel err, energy" % k for k in keys) + " |")
    print("|---|" + "---|" * len(keys))
    for cell, st in rows:
        print("| %g, %g, %g, %g | " % cell + " | ".join("%.3g, %.3f" % st[k] for k in keys) + " |")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, axs = plt.subplots(2, 4, figsize=(17, 7.5))
    for ax, (cell, C, fits) in zip(axs.ravel(), curves):
        m = C >= 1e-4 * C[0]
        ax.loglog(th[1:][m[1:]], C[1:][m[1:]], "k-", lw=2, label="exact C")
        for k, st, lab in (("exact", "C1--", "HP17-form LSQ fit"), ("energy", "C3-", "energy fit"),
                           ("table lobe", "C2:", "table lobe")):
            e, en = next(s for cc, s in rows if cc == cell)[k]
            ax.loglog(th[1:][m[1:]], fits[k][1:][m[1:]], st,
                      label="%s: err %.2g, energy %.2f" % (lab, e, en))
        ax.axhline(1e-3 * C[0], color="0.7", lw=0.8)
        ax.set_title("p %g, beta %g, c %g, u %g" % cell, fontsize=9)
        ax.set_xlabel("theta_h (rad)")
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print("wrote", out)


if __name__ == "__main__":
    main()
